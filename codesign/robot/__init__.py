"""The recorded robot: its logs (format, reader, periods), the exporter of simulated runs as logs,
and the calibration of the simulator's noise model from logs.

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.robot.calibrate import (
    checked_fragment_toml,
    fragment_toml,
)
from codesign.robot.export import (
    export_recording,
)
from codesign.robot.identify import (
    ACF_LAGS,
    KINDS,
    Identification,
    measured_toml,
    prepare_runs,
    read_log_folders,
)
from codesign.robot.logs import (
    log_design,
    read_logs,
    to_recording,
)
from codesign.robot.protocol import (
    COMMISSIONING,
    RECORD,
    SHORT,
    ProtocolStep,
    protocol_duration_s,
    protocol_rows,
    simulate_protocol,
    step_design,
    step_postures_deg,
)
from codesign.robot.scoring import (
    COMPARED_KEYS,
    MAX_RATE_HZ,
    LogsComparison,
    LogsScore,
    compare_logs,
    logs_info,
    score_logs,
    training_fidelity,
)

__all__ = [
    "ACF_LAGS",
    "COMMISSIONING",
    "Identification",
    "KINDS",
    "ProtocolStep",
    "RECORD",
    "SHORT",
    "calibrate",
    "COMPARED_KEYS",
    "MAX_RATE_HZ",
    "LogsComparison",
    "LogsScore",
    "compare_logs",
    "logs_info",
    "score_logs",
    "training_fidelity",
    "export_recording",
    "fragment_toml",
    "checked_fragment_toml",
    "identify",
    "log_design",
    "measured_toml",
    "prepare_runs",
    "protocol_duration_s",
    "protocol_rows",
    "read_log_folders",
    "read_logs",
    "simulate_protocol",
    "step_design",
    "step_postures_deg",
    "to_recording",
]
