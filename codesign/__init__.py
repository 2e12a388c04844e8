"""codesign: co-design the body of a tendon-driven neck with what that body computes."""

from codesign.design.changes import with_changes
from codesign.design.spec import (
    JOINT_NAMES,
    Morphology,
    default_morphology,
    load_morphology,
    morphology_from_dict,
)
from codesign.exceptions import CodesignError, ModelError, SimulationDiverged, SpecError
from codesign.sim.model import BuiltModel, build, build_spec, export_mjcf
from codesign.sim.simulate import Recording, acquire, simulate_reference, summarize

__all__ = [
    "CodesignError",
    "ModelError",
    "SimulationDiverged",
    "SpecError",
    "BuiltModel",
    "build",
    "build_spec",
    "export_mjcf",
    "Recording",
    "acquire",
    "simulate_reference",
    "summarize",
    "JOINT_NAMES",
    "Morphology",
    "load_morphology",
    "default_morphology",
    "morphology_from_dict",
    "with_changes",
]
__version__ = "0.1.0"
