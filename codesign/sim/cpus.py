"""How many CPUs this process may use: the rollout threads' default and the most parallel jobs.

Its own module, without MuJoCo, so that validating a fidelity (``n_jobs``) starts fast."""

from __future__ import annotations

import os

__all__ = ["usable_cpus"]


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity: ``taskset``, a container's cpuset), or
    the machine's count where the system does not say."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1
