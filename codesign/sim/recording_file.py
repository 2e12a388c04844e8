"""The recording folder ``codesign simulate --out`` writes: ``recording.npz`` and ``summary.json``.

``recording.npz`` (numpy's compressed archive) holds a :class:`~codesign.sim.simulate.Recording`'s
arrays under these names:

- ``data`` ``(n_class, n_initial_state, n_period, n_sample, n_channel)``: the sensor data,
  washout removed (joint angles [rad], beak force [N]);
- ``time_s`` ``(n_sample,)``: the time within a period [s];
- ``channels`` ``(n_channel,)``: the channel names;
- ``labels`` ``(n_class, n_initial_state, n_period)``: the plate class of every period;
- ``contact_damping_per_s`` ``(n_class,)``: the plate classes' contact damping [1/s];
- ``initial_qpos_rad`` ``(n_initial_state, 17)``: the initial joint angles [rad], cranial first;
- ``diag_<name>``: each of the recording's ``diagnostics`` (same leading shape as ``data``).

``summary.json`` is :func:`codesign.sim.simulate.summarize`'s summary (:func:`json_text`, indent 2).
The format is defined here only: :func:`write_recording` writes it, :func:`read_recording` reads
it back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from codesign.serialize import json_text

if TYPE_CHECKING:
    from codesign.sim.simulate import Recording

__all__ = ["RECORDING_FILE", "SUMMARY_FILE", "RecordingFile", "read_recording", "write_recording"]

#: The arrays' file and the summary's, inside the folder.
RECORDING_FILE = "recording.npz"
SUMMARY_FILE = "summary.json"
#: The prefix of a diagnostic's array name.
_DIAGNOSTIC = "diag_"


@dataclass(frozen=True)
class RecordingFile:
    """A recording folder read back: the arrays of the module's docstring and the summary."""

    data: np.ndarray
    time_s: np.ndarray
    channels: tuple[str, ...]
    labels: np.ndarray
    contact_damping_per_s: np.ndarray
    initial_qpos_rad: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(repr=False)
    summary: dict[str, Any] = field(repr=False)


def write_recording(folder: str | Path, rec: Recording, summary: dict[str, object]) -> list[Path]:
    """Write ``rec`` as ``recording.npz`` and ``summary`` as ``summary.json`` into ``folder``
    (made if missing; the caller stages it). Returns the two paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {
        "data": rec.data,
        "time_s": rec.time_s,
        "channels": np.array(rec.channels),
        "labels": rec.labels,
        "contact_damping_per_s": np.array(
            rec.morphology.environment.contact_damping_per_s[: rec.data.shape[0]]
        ),
        "initial_qpos_rad": rec.initial_qpos_rad,
        **{f"{_DIAGNOSTIC}{k}": v for k, v in rec.diagnostics.items()},
    }
    paths = [folder / RECORDING_FILE, folder / SUMMARY_FILE]
    np.savez_compressed(paths[0], **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle
    paths[1].write_text(json_text(summary, indent=2))
    return paths


def read_recording(folder: str | Path) -> RecordingFile:
    """The recording folder ``folder`` (:func:`write_recording`) read back."""
    folder = Path(folder)
    with np.load(folder / RECORDING_FILE) as z:
        arrays = {name: z[name] for name in z.files}
    return RecordingFile(
        data=arrays["data"],
        time_s=arrays["time_s"],
        channels=tuple(str(c) for c in arrays["channels"]),
        labels=arrays["labels"],
        contact_damping_per_s=arrays["contact_damping_per_s"],
        initial_qpos_rad=arrays["initial_qpos_rad"],
        diagnostics={k[len(_DIAGNOSTIC) :]: v for k, v in arrays.items() if k.startswith(_DIAGNOSTIC)},
        summary=json.loads((folder / SUMMARY_FILE).read_text()),
    )
