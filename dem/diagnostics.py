"""Diagnostics outside the force loop: contact counts, overlaps and the stiffest contact.

Run every ``check_interval`` steps by :class:`dem.simulation.Simulation`; nothing here runs in
the step loop.
"""

import math

from .contact_laws import NORMAL_EEPA
from .jit import kernel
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


@kernel
def pair_stats(pos, radius, mass, species, row_start, pair_j, table, normal_model,
               count, overlap_ratio, omega2):  # fmt: skip
    """Per particle: contacts, largest overlap / smaller radius, and ``omega2`` [s-2].

    ``omega2[p] = 1/2 sum_c max(k_n, 3.5 k_t) / m*_c`` over the contacts c of p: each term is
    the normal or shear-rotation mode of one contact of two spheres (physics §2.4, §6.1); the
    sum is a Gershgorin-type estimate of the fastest mode of a particle with several contacts
    (the factor 1/2 makes it exact for a particle held between fixed neighbours).  Serial, so
    both members of a pair can be updated; run only at check intervals.  The outputs must be
    zeroed by the caller.
    """
    n = pos.shape[0]
    for i in range(n):
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            d = math.sqrt((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2
                          + (pos[i, 2] - pos[j, 2]) ** 2)  # fmt: skip
            delta = radius[i] + radius[j] - d
            if not delta > 0.0:
                continue
            count[i] += 1
            count[j] += 1
            r = delta / min(radius[i], radius[j])
            overlap_ratio[i] = max(overlap_ratio[i], r)
            overlap_ratio[j] = max(overlap_ratio[j], r)
            r_eff = radius[i] * radius[j] / (radius[i] + radius[j])
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            kn, kt = contact_stiffness(table, species[i], species[j], delta, r_eff, normal_model)
            v = 0.5 * max(kn, 3.5 * kt) / m_eff
            omega2[i] += v
            omega2[j] += v


@kernel
def wall_stats(pos, radius, mass, species, wall_kind, wall_origin, wall_geom, wall_table,
               normal_model, overlap_ratio, omega2, wall_count):  # fmt: skip
    """Add particle-wall contacts to the per-particle overlap and ``omega2``; count per wall."""
    for p in range(pos.shape[0]):
        for w in range(wall_kind.shape[0]):
            dist, _, _, _, valid = wall_gap(wall_kind, wall_origin, wall_geom, w,
                                            pos[p, 0], pos[p, 1], pos[p, 2], radius[p])  # fmt: skip
            if not valid or not dist < radius[p]:
                continue
            wall_count[w] += 1
            delta = radius[p] - dist
            r = delta / radius[p]
            if r > overlap_ratio[p]:
                overlap_ratio[p] = r
            kn, kt = contact_stiffness(wall_table, w, species[p], delta, radius[p], normal_model)
            omega2[p] += 0.5 * max(kn, 3.5 * kt) / mass[p]

