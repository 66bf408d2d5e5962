"""Shared builders of the analysis tests: hand-made arrangements of spheres with known contact
forces (the fields of dem.contacts.ContactNetwork as plain arrays)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

R = 1e-3  # [m]
F = 10.0  # [N]


def column(n=6, radius=R, force=F, origin=(0.0, 0.0, 0.0), walls=True):
    """``n`` touching spheres stacked along z from ``origin`` between a floor and a lid, each
    contact carrying ``force`` [N] along the column (force on the lower sphere i = -force z)."""
    o = np.asarray(origin, float)
    pos = o + np.c_[np.zeros(n), np.zeros(n), radius * (1 + 2 * np.arange(n))]
    k = np.arange(n - 1)
    arr = dict(i=k, j=k + 1, force=np.tile([0.0, 0.0, -force], (n - 1, 1)),
               point=o + np.c_[np.zeros(n - 1), np.zeros(n - 1), 2 * radius * (k + 1)])  # fmt: skip
    if walls:
        arr.update(wall_particle=np.array([0, n - 1]),
                   wall_force=np.array([[0, 0, force], [0, 0, -force]], float),
                   wall_point=o + np.array([[0, 0, 0], [0, 0, 2 * radius * n]], float))  # fmt: skip
    return SimpleNamespace(positions=pos, radii=np.full(n, radius), contacts=arr)


def merge(*parts):
    """One arrangement from several, particle indices of later parts shifted."""
    pos, rad, arr, shift = [], [], {}, 0
    for p in parts:
        pos.append(p.positions)
        rad.append(p.radii)
        for key, val in p.contacts.items():
            val = np.asarray(val)
            if key in ("i", "j", "wall_particle", "bond_i", "bond_j"):
                val = val + shift
            arr.setdefault(key, []).append(val)
        shift += p.positions.shape[0]
    arr = {k: np.concatenate(v) for k, v in arr.items()}
    return SimpleNamespace(positions=np.concatenate(pos), radii=np.concatenate(rad), contacts=arr)


def free_spheres(positions, radius=R):
    """Spheres with no contacts."""
    p = np.asarray(positions, float).reshape(-1, 3)
    return SimpleNamespace(positions=p, radii=np.full(p.shape[0], radius), contacts={})


@pytest.fixture
def arrangements():
    """The builders of this file: ``column``, ``merge``, ``free_spheres``, and R, F."""
    return SimpleNamespace(column=column, merge=merge, free_spheres=free_spheres, R=R, F=F)
