"""Where trials live: the storage (URL, heartbeat, artifact store) and what a trial records.

The package's API: the names the other packages of codesign, the notebooks and the docs'
scripts use; ``tests/test_architecture.py`` checks that every import from another package names
one of them (``__all__``). Anything else is the package's own.

The package's API: the names the other packages of codesign, the notebooks and the docs'
scripts use; ``tests/test_architecture.py`` checks that every import from another package names
one of them (``__all__``). Anything else is the package's own.
"""

from __future__ import (
    annotations,
)

from codesign.store.record import (
    CHANCE,
    COLLISION_TIME,
    CONTACT_FRACTION,
    ESP_INDEX,
    EVALUATION_KEY,
    HARDWARE_KEYS,
    HARDWARE_PAD_STRAIN,
    HM,
    HM_PRECONTACT,
    INFORMATION_OBJECTIVE,
    LP,
    MODES,
    OBJECTIVE,
    OBJECTIVE_SE,
    PAD_STRAIN,
    PEAK_FORCE,
    PER_JOINT,
    REALTIME,
    SECONDS_SIMULATION,
    SILHOUETTE_MAX,
    STUDY_FILE_ATTR,
    WASHOUT_PERIODS,
    TrialRecord,
    fail_reason,
    pruned_at_rung,
)
from codesign.store.storage import (
    MAX_RETRIES,
    RUNS_DIR,
    STUDY_NAME,
    artifact_store,
    check_study_name,
    default_url,
    grace_s,
    heartbeat_s,
    open_storage,
    read_storage,
    redact_url,
)

__all__ = [
    "CHANCE",
    "COLLISION_TIME",
    "CONTACT_FRACTION",
    "ESP_INDEX",
    "EVALUATION_KEY",
    "HARDWARE_KEYS",
    "HARDWARE_PAD_STRAIN",
    "HM",
    "HM_PRECONTACT",
    "INFORMATION_OBJECTIVE",
    "LP",
    "MAX_RETRIES",
    "MODES",
    "OBJECTIVE",
    "OBJECTIVE_SE",
    "PAD_STRAIN",
    "PEAK_FORCE",
    "PER_JOINT",
    "REALTIME",
    "RUNS_DIR",
    "SECONDS_SIMULATION",
    "SILHOUETTE_MAX",
    "STUDY_FILE_ATTR",
    "STUDY_NAME",
    "TrialRecord",
    "WASHOUT_PERIODS",
    "annotations",
    "artifact_store",
    "check_study_name",
    "default_url",
    "fail_reason",
    "grace_s",
    "heartbeat_s",
    "open_storage",
    "pruned_at_rung",
    "read_storage",
    "redact_url",
]
