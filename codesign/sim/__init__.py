"""Where a design is simulated: the MuJoCo model, the batched acquisition and the robot's noise.

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import annotations

from codesign.sim import (
    replay,  # the module (its replay() shares the name: reach it there)
    strikes,  # the module (its strikes() shares the name: reach it there)
)
from codesign.sim.cpus import (
    usable_cpus,
)
from codesign.sim.model import (
    BuiltModel,
    build,
    check_plate_class,
    export_mjcf,
    ligament_spans,
)
from codesign.sim.noise import (
    control_sequence,
    motor_knots,
)
from codesign.sim.recording_file import (
    RECORDING_FILE,
    SUMMARY_FILE,
    RecordingFile,
    read_recording,
    write_recording,
)
from codesign.sim.replay import (
    rest_state,
)
from codesign.sim.rest import (
    rest_posture,
)
from codesign.sim.simulate import (
    STRIKE_GAP_S,
    Recording,
    acquire,
    acquire_driven,
    acquire_switching,
    acquisition_memory_bytes,
    check_memory,
    control_signal,
    driven_memory_bytes,
    free_modes,
    initial_states,
    summarize,
)

__all__ = [
    "BuiltModel",
    "Recording",
    "STRIKE_GAP_S",
    "acquire",
    "acquire_driven",
    "acquire_switching",
    "acquisition_memory_bytes",
    "build",
    "check_memory",
    "control_sequence",
    "control_signal",
    "driven_memory_bytes",
    "check_plate_class",
    "export_mjcf",
    "free_modes",
    "initial_states",
    "ligament_spans",
    "motor_knots",
    "replay",
    "rest_posture",
    "rest_state",
    "strikes",
    "summarize",
    "RECORDING_FILE",
    "SUMMARY_FILE",
    "RecordingFile",
    "read_recording",
    "write_recording",
    "usable_cpus",
]
