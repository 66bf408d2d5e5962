"""Critical time-step estimates (physics reference §4.1 and §6.1)."""

from __future__ import annotations

import math

import numpy as np

from .materials import P_EFF_YOUNG, P_PLASTICITY


def rayleigh_time_step(radius: float, density: float, shear_modulus: float, poisson: float) -> float:
    """Rayleigh time dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766) [s]."""
    return math.pi * radius * math.sqrt(density / shear_modulus) / (0.1631 * poisson + 0.8766)


def hertz_contact_time(m_eff: float, r_eff: float, e_eff: float, v0: float) -> float:
    """Duration of an undamped Hertz impact t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5) [s]."""
    return 2.868 * (m_eff**2 / (r_eff * e_eff**2 * v0)) ** 0.2


def hertz_max_overlap(m_eff: float, r_eff: float, e_eff: float, v0: float) -> float:
    """Largest overlap of an undamped Hertz impact (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5) [m]."""
    return (15.0 * m_eff * v0**2 / (16.0 * e_eff * math.sqrt(r_eff))) ** 0.4


def linear_stability_limit(omega: float, zeta: float = 0.0) -> float:
    """Largest stable step of a damped linear oscillator under central differences [s]:
    (2 / omega) (sqrt(1 + zeta^2) - zeta)."""
    if omega <= 0:
        return math.inf
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)


def estimates(radii, species, materials, pair_table, v0: float, eepa: bool = False) -> dict:
    """Time-step estimates of a particle set [s].

    ``rayleigh``: smallest Rayleigh time over species and their smallest radius;
    ``hertz``: smallest Hertz contact time of a head-on impact at ``v0`` [m s-1] between the
    two smallest particles of each species pair;
    ``eepa_unloading`` (with ``eepa``): the same contact times scaled by sqrt(1 - lambda_p),
    since EEPA unloads on the stiffer k2 = k1 / (1 - lambda_p) (physics §6.1).
    """
    radii = np.asarray(radii)
    species = np.asarray(species)
    out = {"rayleigh": math.inf, "hertz": math.inf}
    if eepa:
        out["eepa_unloading"] = math.inf
    rmin = {}
    for s, mat in enumerate(materials):
        sel = radii[species == s]
        if sel.size == 0:
            continue
        rmin[s] = float(sel.min())
        out["rayleigh"] = min(out["rayleigh"], rayleigh_time_step(
            rmin[s], mat.density, mat.shear_modulus, mat.poisson_ratio))
    for a in rmin:
        for b in rmin:
            ra, rb = rmin[a], rmin[b]
            ma = materials[a].density * 4.0 / 3.0 * math.pi * ra**3
            mb = materials[b].density * 4.0 / 3.0 * math.pi * rb**3
            e_eff = pair_table[a, b, P_EFF_YOUNG]
            t_c = hertz_contact_time(ma * mb / (ma + mb), ra * rb / (ra + rb), e_eff, max(v0, 1e-6))
            out["hertz"] = min(out["hertz"], t_c)
            if eepa:
                scaled = t_c * math.sqrt(1.0 - pair_table[a, b, P_PLASTICITY])
                out["eepa_unloading"] = min(out["eepa_unloading"], scaled)
    return out
