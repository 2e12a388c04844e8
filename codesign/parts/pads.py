"""Silicone pads in a joint: geometry and modulus to rotational stiffness and damping.

Two bonded discs (diameter D_p, thickness t) sit dorsal and ventral of the hinge axle with
their centres at +-r (``data/pads.toml``). Turning the joint by theta compresses one disc and
stretches the other by r theta, and tilts each by theta:

- shape factor of a bonded disc, loaded over free (bulging) area: S_f = D_p / (4 t)
- compression modulus (Gent-Lindley, incompressible rubber): E_c = E (1 + 2 S_f^2)
- the pair about the axle: k_pair = 2 E_c A r^2 / t, A = pi D_p^2 / 4            [Nm/rad]
- each disc's own tilt: k_tilt = E (1 + (2/3) S_f^2) pi D_p^4 / (64 t)            [Nm/rad]
  (HARDWARE-NOTES marks this bending formula "verify"; it adds D_p^2 / (16 r^2) of k_pair
  at most, a few per cent here)
- hysteretic damping as equivalent viscous damping at the pecking angular frequency
  w = 2 pi / T: c_eq = k tan(delta) / w                                            [Nms/rad]

Silicone's bulk modulus (about 1 GPa) is far above E_c here (S_f <= 1: E_c <= 3 E, a few MPa at
most), so the incompressible form holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from codesign.parts._data import Sourced, data_path, read_data_toml, sourced

__all__ = [
    "PadGeometry",
    "load_pad_catalog",
    "joint_pad_stiffness_Nm_per_rad",
    "hysteretic_damping_Nms_per_rad",
    "pad_strain",
    "fits_joint",
    "mould_grid",
]


def shape_factor(diameter_m: float | np.ndarray, thickness_m: float | np.ndarray) -> float | np.ndarray:
    """Loaded area over free area of a bonded disc: (pi D^2/4) / (pi D t) = D / (4 t)."""
    return diameter_m / (4.0 * thickness_m)


def compression_modulus_Pa(youngs_Pa: float | np.ndarray, shape: float | np.ndarray) -> float | np.ndarray:
    """Gent-Lindley compression modulus of a bonded block, E_c = E (1 + 2 S_f^2) [Pa]."""
    return youngs_Pa * (1.0 + 2.0 * shape**2)


def pad_pair_stiffness_Nm_per_rad(
    youngs_Pa: float | np.ndarray, diameter_m: float | np.ndarray, thickness_m: float | np.ndarray,
    offset_m: float | np.ndarray,
) -> float | np.ndarray:  # fmt: skip
    """Two pads at +-r about the axle: k = 2 E_c A r^2 / t [Nm/rad] (HARDWARE-NOTES)."""
    area = math.pi * diameter_m**2 / 4.0
    ec = compression_modulus_Pa(youngs_Pa, shape_factor(diameter_m, thickness_m))
    return 2.0 * ec * area * offset_m**2 / thickness_m


def pad_tilt_stiffness_Nm_per_rad(
    youngs_Pa: float | np.ndarray, diameter_m: float | np.ndarray, thickness_m: float | np.ndarray
) -> float | np.ndarray:
    """One bonded disc tilted about its own diameter: E (1 + (2/3) S_f^2) pi D^4 / (64 t)
    [Nm/rad] (HARDWARE-NOTES, marked "verify")."""
    s = shape_factor(diameter_m, thickness_m)
    return youngs_Pa * (1.0 + (2.0 / 3.0) * s**2) * math.pi * diameter_m**4 / (64.0 * thickness_m)


def joint_pad_stiffness_Nm_per_rad(
    youngs_Pa: float | np.ndarray, diameter_m: float | np.ndarray, thickness_m: float | np.ndarray,
    offset_m: float | np.ndarray,
) -> float | np.ndarray:  # fmt: skip
    """Rotational stiffness of a joint's two pads [Nm/rad]: the pair about the axle plus each
    pad's own tilt."""
    pair = pad_pair_stiffness_Nm_per_rad(youngs_Pa, diameter_m, thickness_m, offset_m)
    return pair + 2.0 * pad_tilt_stiffness_Nm_per_rad(youngs_Pa, diameter_m, thickness_m)


def hysteretic_damping_Nms_per_rad(
    stiffness_Nm_per_rad: float | np.ndarray, loss_factor: float | np.ndarray, omega_rad_per_s: float
) -> float | np.ndarray:
    """Equivalent viscous damping of a hysteretic spring at angular frequency w:
    c_eq = k tan(delta) / w [Nms/rad] (equal energy per cycle, pi k tan(delta) theta0^2)."""
    return stiffness_Nm_per_rad * loss_factor / omega_rad_per_s


def pad_strain(
    offset_m: float | np.ndarray, thickness_m: float | np.ndarray, angle_rad: float
) -> float | np.ndarray:
    """Nominal compressive strain of a pad when the joint turns by ``angle_rad``: r theta / t."""
    return offset_m * abs(angle_rad) / thickness_m


#: Slack of every envelope and strain comparison [m or 1]: a pad exactly at a limit fits.
FIT_TOL = 1e-12


@dataclass(frozen=True)
class PadCatalog:
    """Mould sizes [m] and the joint envelope rules of ``data/pads.toml``."""

    diameters_m: tuple[float, ...]
    thicknesses_m: tuple[float, ...]
    offsets_m: tuple[float, ...]
    pads_per_joint: int
    axle_clearance_m: float
    max_thickness_link_share: float
    max_strain: float
    waste_factor: float
    provenance: dict[str, Sourced]

    def past_strain_limit(self, strain: float) -> bool:
        """Whether a pad strain r theta_peak / t [1] exceeds ``max_strain`` by more than the
        tolerance :func:`fits_joint` allows (:data:`FIT_TOL`)."""
        return bool(strain > self.max_strain + FIT_TOL)


@cache
def load_pad_catalog() -> PadCatalog:
    name = "pads.toml"
    data = read_data_toml(name)
    where, src = data_path(name), data["sources"]
    prov: dict[str, Sourced] = {}
    for table in ("moulds", "envelope", "casting"):
        for key, entry in data[table].items():
            prov[key] = sourced(where, f"{table}.{key}", entry, src)
    mm = 1e-3
    return PadCatalog(
        diameters_m=tuple(mm * float(v) for v in prov["diameters_mm"].value),
        thicknesses_m=tuple(mm * float(v) for v in prov["thicknesses_mm"].value),
        offsets_m=tuple(mm * float(v) for v in prov["offsets_mm"].value),
        pads_per_joint=int(prov["pads_per_joint"].value),
        axle_clearance_m=mm * float(prov["axle_clearance_mm"].value),
        max_thickness_link_share=float(prov["max_thickness_link_share"].value),
        max_strain=float(prov["max_strain"].value),
        waste_factor=float(prov["waste_factor"].value),
        provenance=prov,
    )


@dataclass(frozen=True)
class PadGeometry:
    """Arrays of every pad geometry that fits one joint (n,): diameter, thickness, offset [m]."""

    diameter_m: np.ndarray
    thickness_m: np.ndarray
    offset_m: np.ndarray

    def __len__(self) -> int:
        return len(self.diameter_m)


def fits_joint(
    catalog: PadCatalog, diameter_m: np.ndarray, thickness_m: np.ndarray, offset_m: np.ndarray,
    end_plate_radius_m: float, link_length_m: float, peak_angle_rad: float,
) -> np.ndarray:  # fmt: skip
    """Which pad geometries fit the joint's envelope (bool, same shape): a pad lies between the
    axle clearance and the end plate's rim (r - D/2 >= clearance, r + D/2 <= end plate radius),
    is at most ``max_thickness_link_share`` of the link length thick, and stays inside
    ``max_strain`` at the joint's peak angle."""
    tol = FIT_TOL
    fits: np.ndarray = (
        (offset_m - diameter_m / 2 >= catalog.axle_clearance_m - tol)
        & (offset_m + diameter_m / 2 <= end_plate_radius_m + tol)
        & (thickness_m <= catalog.max_thickness_link_share * link_length_m + tol)
        & (pad_strain(offset_m, thickness_m, peak_angle_rad) <= catalog.max_strain + tol)
    )
    return fits


def mould_grid(catalog: PadCatalog) -> PadGeometry:
    """Every combination of the catalogue's diameters, thicknesses and offsets."""
    d, t, r = np.meshgrid(catalog.diameters_m, catalog.thicknesses_m, catalog.offsets_m, indexing="ij")
    return PadGeometry(d.ravel(), t.ravel(), r.ravel())


def candidate_geometries(
    catalog: PadCatalog, end_plate_radius_m: float, link_length_m: float, peak_angle_rad: float
) -> PadGeometry:
    """The mould combinations that fit one joint (:func:`fits_joint`)."""
    g = mould_grid(catalog)
    ok = fits_joint(
        catalog, g.diameter_m, g.thickness_m, g.offset_m, end_plate_radius_m, link_length_m, peak_angle_rad
    )
    return PadGeometry(g.diameter_m[ok], g.thickness_m[ok], g.offset_m[ok])
