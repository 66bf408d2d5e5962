"""Critical time steps and natural frequencies of bond springs (physics reference §2.4)."""

from __future__ import annotations

import math

import numpy as np

from .bond_model import B_AREA, B_INERTIA, B_POLAR, B_SN, B_ST, Bonds

__all__ = ["bond_critical_time_step", "dimer_frequencies"]


def bond_critical_time_step(radius, mass, inertia, bonds: Bonds, intact_only: bool = True) -> dict:
    """PFC-style critical time steps of the bond springs (physics §2.4) [s].

    Per particle p, summed over its (intact) bonds: translational stiffness
    sum max(S_n A, S_t A); rotational stiffness sum max(S_n I, S_t J) + S_t A l_p^2, with l_p the
    lever arm at the touching distance (l_p = r_p, the shear-rotation mode).  Returns
    ``translational = min_p sqrt(m_p / k_tran)``, ``rotational = min_p sqrt(I_p / k_rot)`` and
    ``critical`` = the smaller.  Multiply by a safety factor (0.1-0.2 in dense packings, §6.1).
    These ignore contacts (add their stiffness separately).
    """
    radius = np.asarray(radius, dtype=np.float64)
    mass = np.asarray(mass, dtype=np.float64)
    inertia = np.asarray(inertia, dtype=np.float64)
    t = bonds.per_bond_table(radius)
    sel = bonds.intact != 0 if intact_only else np.ones(bonds.n_bonds, bool)
    k_tran = np.maximum(t[:, B_SN], t[:, B_ST]) * t[:, B_AREA]
    k_mom = np.maximum(t[:, B_SN] * t[:, B_INERTIA], t[:, B_ST] * t[:, B_POLAR])
    k_shear = t[:, B_ST] * t[:, B_AREA]
    n = radius.shape[0]
    kt = np.zeros(n)
    kr = np.zeros(n)
    for side in (bonds.i, bonds.j):
        np.add.at(kt, side[sel], k_tran[sel])
        np.add.at(kr, side[sel], k_mom[sel] + k_shear[sel] * radius[side[sel]] ** 2)
    with np.errstate(divide="ignore"):
        tr = np.where(kt > 0, np.sqrt(mass / np.where(kt > 0, kt, 1.0)), np.inf)
        rot = np.where(kr > 0, np.sqrt(inertia / np.where(kr > 0, kr, 1.0)), np.inf)
    out = {"translational": float(tr.min()) if n else math.inf,
           "rotational": float(rot.min()) if n else math.inf}  # fmt: skip
    out["critical"] = min(out["translational"], out["rotational"])
    return out


def dimer_frequencies(radius: float, mass: float, normal_stiffness: float, shear_stiffness: float,
                      radius_multiplier: float = 1.0) -> dict:  # fmt: skip
    """Angular frequencies [rad s-1] of two equal bonded spheres (physics §2.4, I_p = 0.4 m R^2):
    normal sqrt(2 S_n pi lambda^2 R^2 / m), bending sqrt(1.25 S_n pi lambda^4 R^2 / m),
    shear-rotation sqrt(5 S_t pi lambda^2 R^2 / m)."""
    lam2 = radius_multiplier**2
    r2 = radius**2
    return {
        "normal": math.sqrt(2.0 * normal_stiffness * math.pi * lam2 * r2 / mass),
        "bending": math.sqrt(1.25 * normal_stiffness * math.pi * lam2 * lam2 * r2 / mass),
        "shear_rotation": math.sqrt(5.0 * shear_stiffness * math.pi * lam2 * r2 / mass),
    }

