"""Silicone library: datasheet properties, moduli across sources and loss factors.

Measured moduli of one silicone differ between sources by up to about 3x (strain at the
crosshead vs optical; HARDWARE-NOTES.md), so a material carries a *nominal* initial Young's
modulus and a *band* for the Monte Carlo, both from :func:`fit_source_biases`:

    log E[m, s] = a[m] + b[s] + residual,   sum_s b[s] = 0

(a two-way additive model in log space, least squares by alternation): ``exp(a[m])`` is the
nominal modulus of material ``m`` on the sources' common scale, ``b[s]`` how high source ``s``
reads. The band of ``m`` spans its own values and what every source would read for it
(``exp(a[m] + b[s])``), so a material measured by one source still carries the spread between
sources.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from codesign.exceptions import SpecError
from codesign.parts._data import Sourced, data_path, read_data_toml, sourced

__all__ = ["Material", "load_materials", "tan_delta", "sample_moduli_Pa", "sample_tan_delta"]

_FILE = "materials.toml"
_DATASHEET_KEYS = (
    "shore",
    "modulus_100_kPa",
    "tensile_MPa",
    "elongation_pct",
    "mixed_viscosity_Pa_s",
    "specific_gravity",
    "mix_ratio",
    "pot_life_min",
    "cure_time_h",
    "demould_time_h",
)

#: What a casting plan needs of a material: without all of them it is not chosen by default.
CASTING_KEYS = ("mix_ratio", "pot_life_min", "cure_time_h", "specific_gravity")


@dataclass(frozen=True)
class Material:
    """One silicone. ``datasheet`` maps the keys of :data:`_DATASHEET_KEYS` that were sourced;
    ``moduli_kPa`` the initial Young's moduli by source; ``nominal_modulus_Pa`` and
    ``modulus_band_Pa`` (low, high) come from :func:`fit_source_biases` over the library;
    ``tan_delta_1Hz`` (with ``tan_delta_band``) and ``tan_delta_10Hz`` the loss factor."""

    key: str
    name: str
    datasheet: Mapping[str, Sourced]
    moduli_kPa: tuple[Sourced, ...]
    tan_delta_1Hz: Sourced
    tan_delta_band: tuple[float, float]
    tan_delta_10Hz: Sourced | None
    nominal_modulus_Pa: float
    modulus_band_Pa: tuple[float, float]

    @property
    def castable(self) -> bool:
        """Whether the library holds every value of :data:`CASTING_KEYS` (sourced or assumed)."""
        return all(k in self.datasheet for k in CASTING_KEYS)

    def get(self, key: str) -> Any:
        """A datasheet value, or None where it was not sourced."""
        entry = self.datasheet.get(key)
        return None if entry is None else entry.value


def neo_hookean_modulus_from_100_Pa(modulus_100_Pa: float) -> float:
    """Initial Young's modulus [Pa] a neo-Hookean solid would need to carry the datasheet's
    100 % modulus (engineering stress at stretch 2): sigma = (E/3)(lambda - lambda^-2), so
    E = 3 sigma / 1.75. A cross-check only: silicones are not neo-Hookean out to 100 %."""
    stretch = 2.0
    return 3.0 * modulus_100_Pa / (stretch - stretch**-2)


def fit_source_biases(
    values: Mapping[str, Mapping[str, float]], n_iter: int = 500
) -> tuple[dict[str, float], dict[str, float]]:
    """Two-way additive fit in log space: log E[m, s] = a[m] + b[s], biases summing to zero.

    Args:
      values: material -> source -> modulus (any unit, > 0).

    Returns:
      (nominal per material, exp(a[m]) in the input's unit; factor per source, exp(b[s])).
    """
    logs = {m: {s: math.log(v) for s, v in row.items()} for m, row in values.items()}
    sources = sorted({s for row in logs.values() for s in row})
    b = dict.fromkeys(sources, 0.0)
    a = {m: float(np.mean(list(row.values()))) for m, row in logs.items()}
    for _ in range(n_iter):
        a = {m: float(np.mean([y - b[s] for s, y in row.items()])) for m, row in logs.items()}
        for s in sources:
            b[s] = float(np.mean([row[s] - a[m] for m, row in logs.items() if s in row]))
        shift = float(np.mean(list(b.values())))
        b = {s: v - shift for s, v in b.items()}
    a = {m: float(np.mean([y - b[s] for s, y in row.items()])) for m, row in logs.items()}
    return {m: math.exp(v) for m, v in a.items()}, {s: math.exp(v) for s, v in b.items()}


@cache
def load_materials() -> dict[str, Material]:
    """The shipped silicone library, keyed by material key (e.g. ``ecoflex_00_30``).

    Raises:
      SpecError: a value without a known source or status (a broken data file).
    """
    data = read_data_toml(_FILE)
    where = data_path(_FILE)
    sources: dict[str, str] = data["sources"]
    raw: dict[str, dict[str, Any]] = {}  # Material's keyword arguments per material key
    moduli: dict[str, dict[str, float]] = {}
    for i, table in enumerate(data["material"]):
        field = f"material[{i}]"
        key = table["key"]
        sheet = {k: sourced(where, f"{field}.{k}", table[k], sources) for k in _DATASHEET_KEYS if k in table}
        mods = tuple(
            sourced(where, f"{field}.initial_modulus_kPa[{j}]", e, sources)
            for j, e in enumerate(table.get("initial_modulus_kPa", []))
        )
        if not mods:
            raise SpecError(
                where, f"{field}.initial_modulus_kPa", None, "expected at least one sourced modulus"
            )
        td = table["tan_delta_1Hz"]
        band = (float(td["low"]), float(td["high"]))
        if not band[0] <= td["value"] <= band[1]:
            raise SpecError(where, f"{field}.tan_delta_1Hz", td, "expected low <= value <= high")
        raw[key] = {
            "name": str(table["name"]),
            "datasheet": sheet,
            "moduli_kPa": mods,
            "tan_delta_1Hz": sourced(where, f"{field}.tan_delta_1Hz", td, sources),
            "tan_delta_band": band,
            "tan_delta_10Hz": sourced(where, f"{field}.tan_delta_10Hz", table["tan_delta_10Hz"], sources)
            if "tan_delta_10Hz" in table
            else None,
        }
        # The fit keys sources by citation; a material's values from one source are averaged.
        per_source: dict[str, list[float]] = {}
        for m in mods:
            per_source.setdefault(m.source, []).append(float(m.value))
        moduli[key] = {s: float(np.exp(np.mean(np.log(v)))) for s, v in per_source.items()}
    nominal, factor = fit_source_biases(moduli)
    out: dict[str, Material] = {}
    for key, r in raw.items():
        reads = [nominal[key] * f for f in factor.values()] + list(moduli[key].values())
        out[key] = Material(
            key=key,
            **r,
            nominal_modulus_Pa=1e3 * nominal[key],
            modulus_band_Pa=(1e3 * min(reads), 1e3 * max(reads)),
        )
    return out


def tan_delta(material: Material, frequency_Hz: float) -> float:
    """Loss factor at ``frequency_Hz``: a power law through the 1 Hz and 10 Hz values where
    both are given (Ecoflex 00-30 / 00-50: 0.10 and 0.14, exponent log10(1.4) = 0.146), else the
    1 Hz value at every frequency (no frequency data)."""
    t1 = float(material.tan_delta_1Hz.value)
    if material.tan_delta_10Hz is None:
        return t1
    exponent = math.log10(float(material.tan_delta_10Hz.value) / t1)
    return float(t1 * frequency_Hz**exponent)


def sample_moduli_Pa(material: Material, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` moduli [Pa], log-uniform over the material's band (n,)."""
    lo, hi = material.modulus_band_Pa
    return np.exp(rng.uniform(math.log(lo), math.log(hi), size=n))


def sample_tan_delta(material: Material, frequency_Hz: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` loss factors (n,) over the 1 Hz band, scaled like :func:`tan_delta`, with their
    median at the nominal value: half log-uniform between the band's low end and the value, half
    between the value and its high end (log-uniform over the band where the value is its
    geometric centre, as for 0.05-0.2 around 0.1; the moduli are drawn log-uniform too). A
    uniform draw over the whole band would centre the samples on its midpoint: 0.125 for
    0.05-0.2, every sample's pad damping 25 % above the nominal build's on average."""
    value = float(material.tan_delta_1Hz.value)
    scale = tan_delta(material, frequency_Hz) / value
    lo, hi = material.tan_delta_band
    u = rng.uniform(0.0, 1.0, size=n)
    below = lo * (value / lo) ** (2.0 * u)
    above = value * (hi / value) ** (2.0 * u - 1.0)
    drawn: np.ndarray = scale * np.where(u < 0.5, below, above)
    return drawn
