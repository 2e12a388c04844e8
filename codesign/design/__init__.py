"""Where a design is described: the morphology spec (read, validated, changed).

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.design.changes import (
    changed_spec,
    parse_assignment,
    with_acquisition,
    with_changes,
)
from codesign.design.channels import (
    ALL_GROUP,
    CHANNEL_KINDS,
    LOG_UNITS,
    SENSOR_CHANNELS,
    ChannelKind,
    channel_groups,
    channel_kind,
    channel_names,
    kind_of_channel,
    kind_slices,
    log_column,
)
from codesign.design.spec import (
    CLASS_SETS,
    JOINT_NAMES,
    MAX_INITIAL_STATES,
    MAX_PERIODS,
    MAX_SAMPLING_RATE_HZ,
    MAX_WASHOUT_TOLERANCE,
    N_JOINTS,
    REGION_LAYOUTS,
    WASHOUT_PERIODS,
    Acquisition,
    Morphology,
    Noise,
    deep_merge,
    default_morphology,
    load_morphology,
    morphology_from_dict,
    read_integer,
    read_number,
    read_text,
    read_toml,
)

__all__ = [
    "ALL_GROUP",
    "Acquisition",
    "CHANNEL_KINDS",
    "CLASS_SETS",
    "ChannelKind",
    "JOINT_NAMES",
    "LOG_UNITS",
    "MAX_INITIAL_STATES",
    "MAX_PERIODS",
    "MAX_SAMPLING_RATE_HZ",
    "MAX_WASHOUT_TOLERANCE",
    "Morphology",
    "N_JOINTS",
    "Noise",
    "REGION_LAYOUTS",
    "SENSOR_CHANNELS",
    "WASHOUT_PERIODS",
    "changed_spec",
    "channel_groups",
    "channel_kind",
    "channel_names",
    "deep_merge",
    "default_morphology",
    "kind_of_channel",
    "kind_slices",
    "load_morphology",
    "log_column",
    "morphology_from_dict",
    "parse_assignment",
    "read_integer",
    "read_number",
    "read_text",
    "read_toml",
    "with_changes",
    "with_acquisition",
]
