"""Per-particle and assembly stress by the Love-Weber formula (physics.md §8.2).

**Compression-positive**: sigma_p = (1 / V_p) sum_c (x_p - x_c) (x) f_c, symmetrised, where f_c
is the force on p at contact point x_c [m], V_p [m3] (default the sphere volume 4/3 pi r^3), so
two spheres pressed together along x have sigma_xx > 0.  Contacts: pair contacts (force on i
[N], on j the opposite), bonds (same convention, acting at the bond point) and wall contacts
(force on the particle), i.e. the fields of :class:`dem.contacts.ContactNetwork`
(:func:`contact_arrays` turns one into keyword arguments).  Stress [Pa].
"""

from __future__ import annotations

import numpy as np

_KEYS = ("i", "j", "force", "point", "bond_i", "bond_j", "bond_force", "bond_point", "wall_particle",
         "wall_force", "wall_point")  # fmt: skip


def contact_arrays(network) -> dict:
    """The contact fields of a :class:`dem.contacts.ContactNetwork` (or any object with them) as a
    dict of keyword arguments for :func:`particle_stress` and :func:`compressive_force`."""
    return {k: np.asarray(getattr(network, k)) for k in _KEYS}


def _rows(idx, force, point, n, name):
    idx = np.asarray(idx, dtype=np.int64).ravel()
    f = np.asarray(force, dtype=float).reshape(-1, 3)
    x = np.asarray(point, dtype=float).reshape(-1, 3)
    if not (idx.size == f.shape[0] == x.shape[0]):
        raise ValueError(f"{name}: indices, forces and points must have the same length")
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"{name}: particle indices must lie in [0, {n})")
    return idx, f, x


def _sides(n, i=None, j=None, force=None, point=None, bond_i=None, bond_j=None, bond_force=None,
           bond_point=None, wall_particle=None, wall_force=None, wall_point=None):  # fmt: skip
    """Every (particle, force on it, contact point) row: pairs and bonds on both sides, walls."""
    parts = []
    groups = ((i, j, force, point, "pairs"), (bond_i, bond_j, bond_force, bond_point, "bonds"))
    for a, b, f, x, name in groups:
        if a is None:
            continue
        a, f, x = _rows(a, f, x, n, name)
        b, _, _ = _rows(b, f, x, n, name)
        parts += [(a, f, x), (b, -f, x)]
    if wall_particle is not None:
        parts.append(_rows(wall_particle, wall_force, wall_point, n, "walls"))
    if not parts:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))
    return tuple(np.concatenate(c) for c in zip(*parts, strict=True))


def sphere_volumes(radii) -> np.ndarray:
    """4/3 pi r^3 [m3]."""
    return 4.0 / 3.0 * np.pi * np.asarray(radii, dtype=float) ** 3


def particle_stress(positions, radii, volumes=None, **contacts) -> np.ndarray:
    """Love-Weber stress of every particle, ``(n, 3, 3)`` [Pa], compression-positive, symmetric.

    ``contacts``: any of i, j, force, point (pairs), bond_i, bond_j, bond_force, bond_point,
    wall_particle, wall_force, wall_point (shapes as in ContactNetwork); ``volumes (n,)`` [m3]."""
    x = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = x.shape[0]
    p, f, c = _sides(n, **contacts)
    moment = np.zeros((n, 3, 3))
    np.add.at(moment, p, np.einsum("ka,kb->kab", x[p] - c, f))
    v = sphere_volumes(radii) if volumes is None else np.asarray(volumes, dtype=float)
    if v.shape != (n,) or np.any(v <= 0):
        raise ValueError(f"volumes must be ({n},) and > 0")
    return 0.5 * (moment + moment.transpose(0, 2, 1)) / v[:, None, None]


def principal_stresses(stress):
    """Eigen-decomposition of symmetric ``(n, 3, 3)`` stresses: ``values (n, 3)`` in decreasing
    order (column 0 the most compressive, compression-positive) and ``vectors (n, 3, 3)`` with
    ``vectors[:, :, k]`` the unit direction of ``values[:, k]``."""
    s = np.asarray(stress, dtype=float)
    w, v = np.linalg.eigh(0.5 * (s + np.swapaxes(s, -1, -2)))
    return w[..., ::-1], v[..., ::-1]


def most_compressive(stress):
    """``(sigma_1 (n,), e_1 (n, 3))``: the largest compression-positive principal stress [Pa] and
    its direction (sign arbitrary)."""
    w, v = principal_stresses(stress)
    return w[..., 0], v[..., :, 0]


def compressive_force(positions, **contacts) -> np.ndarray:
    """Per particle ``(n,)`` [N]: sum of the normal force magnitudes of its compressive contacts.

    The normal of each contact row is (x_p - x_c)/|x_p - x_c| and the normal force f . n on p is
    compression-positive; rows with f . n <= 0 (tensile bonds, adhesion) are left out."""
    x = np.asarray(positions, dtype=float).reshape(-1, 3)
    p, f, c = _sides(x.shape[0], **contacts)
    arm = x[p] - c
    fn = np.einsum("ka,ka->k", f, arm) / np.maximum(np.linalg.norm(arm, axis=1), 1e-300)
    out = np.zeros(x.shape[0])
    np.add.at(out, p, np.where(fn > 0, fn, 0.0))
    return out


def assembly_stress(stress, volumes, volume, particles=None) -> np.ndarray:
    """Average stress of a region, sum_p sigma_p V_p / V ``(3, 3)`` [Pa] over ``particles`` (an
    index array or boolean mask; default all), V the region volume [m3]."""
    s = np.asarray(stress, dtype=float)
    v = np.asarray(volumes, dtype=float)
    if volume <= 0:
        raise ValueError(f"volume must be > 0, got {volume!r}")
    sel = slice(None) if particles is None else particles
    return np.einsum("kab,k->ab", s[sel], v[sel]) / volume
