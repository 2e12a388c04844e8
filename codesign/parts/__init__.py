"""Real parts: silicone pads, friction brakes, ligament springs and the mapping of a design onto them.

``__all__`` is the package's API (ARCHITECTURE.md, "Using another package").
"""

from __future__ import (
    annotations,
)

from codesign.parts.brake_kind import (
    DEFAULT_BRAKE,
    BrakeSetting,
)
from codesign.parts.brakes import (
    load_brakes,
)
from codesign.parts.electronics import (
    load_fixed_parts,
)
from codesign.parts.kind import (
    SHEET_STAGES,
    Contribution,
    KindSheet,
    MappingJob,
    PartChoice,
    PartKind,
    SheetTable,
    cell,
    total,
)
from codesign.parts.kinds import (
    KINDS,
)
from codesign.parts.mapping import (
    BANDED,
    Build,
    JointBuild,
    JointMotion,
    JointParts,
    MonteCarlo,
    MonteCarloBands,
    as_built_changes,
    as_built_dict,
    as_built_morphology,
    build_from_parts,
    buildability,
    check_strain_as_built,
    given_motion,
    ligament_pretension_N,
    map_design,
    measure_motion,
    monte_carlo_bands,
    monte_carlo_chunks,
    mould_label,
    mould_labels,
    parse_mould_label,
    part_masses,
)
from codesign.parts.materials import (
    load_materials,
    sample_moduli_Pa,
    sample_tan_delta,
)
from codesign.parts.pad_kind import (
    PadPart,
)
from codesign.parts.pads import (
    hysteretic_damping_Nms_per_rad,
    joint_pad_stiffness_Nm_per_rad,
    load_pad_catalog,
)
from codesign.parts.spring_kind import (
    SpringPart,
)
from codesign.parts.springs import (
    Spring,
    design_custom_spring,
    ligament_length_m,
    load_custom_limits,
    load_springs,
    load_wire,
)

__all__ = [
    "BANDED",
    "Build",
    "Contribution",
    "JointBuild",
    "KINDS",
    "MappingJob",
    "PartChoice",
    "PartKind",
    "total",
    "KindSheet",
    "SheetTable",
    "SHEET_STAGES",
    "cell",
    "DEFAULT_BRAKE",
    "BrakeSetting",
    "PadPart",
    "SpringPart",
    "JointMotion",
    "JointParts",
    "MonteCarlo",
    "MonteCarloBands",
    "Spring",
    "as_built_changes",
    "as_built_dict",
    "as_built_morphology",
    "build_from_parts",
    "buildability",
    "check_strain_as_built",
    "design_custom_spring",
    "given_motion",
    "hysteretic_damping_Nms_per_rad",
    "joint_pad_stiffness_Nm_per_rad",
    "ligament_length_m",
    "ligament_pretension_N",
    "load_brakes",
    "load_custom_limits",
    "load_fixed_parts",
    "load_materials",
    "load_pad_catalog",
    "load_springs",
    "load_wire",
    "map_design",
    "measure_motion",
    "monte_carlo_bands",
    "monte_carlo_chunks",
    "mould_label",
    "mould_labels",
    "parse_mould_label",
    "part_masses",
    "sample_moduli_Pa",
    "sample_tan_delta",
]
