"""Parts a joint or the head carries besides pads, springs and brake (``data/electronics.toml``):
the encoder board and its magnet at every joint, the beak's force sensor at the head; and the
structure they are mounted on (``data/structure.toml``): the vertebra itself, the head and the
beak. They matter to the as-built model through their mass
(:func:`codesign.parts.mapping.part_masses`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from codesign.exceptions import SpecError
from codesign.parts._data import Sourced, data_path, read_data_toml, sourced

__all__ = ["load_fixed_parts", "load_structure"]

#: Where a fixed part sits: on every joint's vertebra, on the head, or on the beak (part of the
#: head, carried by the model's beak geoms, :mod:`codesign.sim.model`, not by
#: ``geometry.head_mass_kg``).
PLACES = ("joint", "head", "beak")


@dataclass(frozen=True)
class FixedPart:
    """One part of ``data/electronics.toml``: ``quantity`` of it on each joint's vertebra or on the
    head (``per``), each of ``mass_kg`` [kg]; ``provenance`` holds the sourced values."""

    key: str
    name: str
    maker: str
    part_number: str
    per: str
    quantity: int
    mass_kg: float
    dimensions: str
    provenance: dict[str, Sourced]

    @property
    def mass(self) -> Sourced:
        return self.provenance["mass_kg"]


@cache
def load_fixed_parts() -> tuple[FixedPart, ...]:
    """Every part of ``data/electronics.toml``, in file order.

    Raises:
      SpecError: a value without a known source or status, an unknown place, a bad quantity.
    """
    return _read_parts("electronics.toml")


@cache
def load_structure() -> tuple[FixedPart, ...]:
    """Every part of ``data/structure.toml`` (the vertebra's and the head's own structure, the
    beak), in file order; read like :func:`load_fixed_parts`.

    Raises:
      SpecError: as :func:`load_fixed_parts`.
    """
    return _read_parts("structure.toml")


def _read_parts(name: str) -> tuple[FixedPart, ...]:
    data = read_data_toml(name)
    where, src = data_path(name), data["sources"]
    out = []
    for i, table in enumerate(data["part"]):
        field = f"part[{i}]"
        prov = {k: sourced(where, f"{field}.{k}", v, src) for k, v in table.items() if isinstance(v, dict)}
        if "mass_kg" not in prov:
            raise SpecError(where, f"{field}.mass_kg", None, "expected a table {value, source, status}")
        if table.get("per") not in PLACES:
            raise SpecError(where, f"{field}.per", table.get("per"), f"expected one of: {', '.join(PLACES)}")
        quantity = table.get("quantity")
        if not isinstance(quantity, int) or quantity < 1:
            raise SpecError(where, f"{field}.quantity", quantity, "expected an integer >= 1")
        mass = prov["mass_kg"].value
        if not isinstance(mass, (int, float)) or mass < 0:
            raise SpecError(where, f"{field}.mass_kg", mass, "expected a mass >= 0 [kg]")
        out.append(
            FixedPart(
                key=str(table["key"]),
                name=str(table["name"]),
                maker=str(table.get("maker", "")),
                part_number=str(table.get("part_number", "")),
                per=str(table["per"]),
                quantity=quantity,
                mass_kg=float(mass),
                dimensions=str(prov["dimensions"].value) if "dimensions" in prov else "",
                provenance=prov,
            )
        )
    return tuple(out)
