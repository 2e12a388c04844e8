"""The registry :data:`KINDS` of the kinds of part a joint is built from.

Each kind is one module implementing :class:`codesign.parts.kind.PartKind`: the silicone pads
(:mod:`codesign.parts.pad_kind`: stiffness and hysteretic damping, one casting batch per region,
chosen with what the brake will make up), the friction brake (:mod:`codesign.parts.brake_kind`:
the damping the pads leave, as Coulomb friction) and the ligament springs
(:mod:`codesign.parts.spring_kind`: a stock spring, several side by side, or a made-to-order
one). A new kind is a module implementing the protocol and one entry here: the mapping, the
Monte Carlo, the masses, the as-built design, the build sheet and a part-space study's
parameters iterate over the registry.
"""

from __future__ import annotations

from codesign.parts.brake_kind import BrakeKind
from codesign.parts.kind import PartKind
from codesign.parts.pad_kind import PadKind
from codesign.parts.spring_kind import SpringKind

__all__ = ["KINDS"]

#: The kinds every joint is built from, in the order they are chosen (a pad knows what the
#: brake will make up), drawn in the Monte Carlo's one stream and shown on the build sheet: a
#: new kind goes last, or every kind after it draws other numbers.
KINDS: dict[str, PartKind] = {k.name: k for k in (PadKind(), BrakeKind(), SpringKind())}
