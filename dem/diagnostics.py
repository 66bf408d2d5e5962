"""Diagnostics outside the force loop: contact counts, overlaps and the stiffest contact.

Run every ``check_interval`` steps by :class:`dem.simulation.Simulation`; nothing here runs in
the step loop.
"""

import math

from numba import prange

from .contact_laws import NORMAL_EEPA
from .jit import kernel, parallel_kernel
from .materials import P_EFF_SHEAR, P_EFF_YOUNG, P_PLASTICITY, P_SLOPE_EXP
from .wall_contact import wall_gap


@kernel
def contact_stiffness(table, a, b, delta, r_eff, normal_model):
    """Upper bound of the normal tangent stiffness and the tangential stiffness [N m-1]."""
    sq = math.sqrt(r_eff * delta)
    kt = 8.0 * table[a, b, P_EFF_SHEAR] * sq
    if normal_model == NORMAL_EEPA:
        n = table[a, b, P_SLOPE_EXP]
        if n == 1.0:
            k1 = 2.0 * table[a, b, P_EFF_YOUNG] * r_eff
        else:
            k1 = (4.0 / 3.0) * table[a, b, P_EFF_YOUNG] * math.sqrt(r_eff)
        kn = n * k1 / (1.0 - table[a, b, P_PLASTICITY]) * delta ** (n - 1.0)
        if n == 1.0:
            kt = k1
    else:
        kn = 2.0 * table[a, b, P_EFF_YOUNG] * sq
    return kn, kt


@parallel_kernel
def pair_stats(pos, radius, mass, species, row_start, pair_j, table, normal_model,
               count, overlap_ratio, omega2):  # fmt: skip
    """Per row i: contacts (i-side), largest overlap / smaller radius, largest w^2 [s-2].

    ``w^2 = max(k_n, 3.5 k_t) / m*`` covers the normal and the shear-rotation mode of two
    spheres (physics §2.4, §6.1).
    """
    n = pos.shape[0]
    for i in prange(n):
        c = 0
        ratio = 0.0
        w2 = 0.0
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            d = math.sqrt((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2
                          + (pos[i, 2] - pos[j, 2]) ** 2)  # fmt: skip
            delta = radius[i] + radius[j] - d
            if delta <= 0.0:
                continue
            c += 1
            r = delta / min(radius[i], radius[j])
            if r > ratio:
                ratio = r
            r_eff = radius[i] * radius[j] / (radius[i] + radius[j])
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            kn, kt = contact_stiffness(table, species[i], species[j], delta, r_eff, normal_model)
            v = max(kn, 3.5 * kt) / m_eff
            if v > w2:
                w2 = v
        count[i] = c
        overlap_ratio[i] = ratio
        omega2[i] = w2


@kernel
def wall_stats(pos, radius, mass, species, wall_kind, wall_origin, wall_geom, wall_table,
               normal_model, overlap_ratio, omega2, wall_count):  # fmt: skip
    """Fold particle-wall contacts into the per-particle overlap and w^2; count per wall."""
    for p in range(pos.shape[0]):
        for w in range(wall_kind.shape[0]):
            dist, _, _, _, valid = wall_gap(wall_kind, wall_origin, wall_geom, w,
                                            pos[p, 0], pos[p, 1], pos[p, 2], radius[p])  # fmt: skip
            if not valid or dist >= radius[p]:
                continue
            wall_count[w] += 1
            delta = radius[p] - dist
            r = delta / radius[p]
            if r > overlap_ratio[p]:
                overlap_ratio[p] = r
            kn, kt = contact_stiffness(wall_table, w, species[p], delta, radius[p], normal_model)
            v = max(kn, 3.5 * kt) / mass[p]
            if v > omega2[p]:
                omega2[p] = v

