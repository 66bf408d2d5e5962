"""A bonded cluster of rigid multisphere primaries crushed between two plates: bonds join the
bodies through their member spheres, member contacts act on the bodies (physics.md §2, §5).

Same set-up as ``test_cluster_crush.py`` (cube cluster, bond-dominated regime, quasi-static
plate speed) with dual-sphere primaries (overlap ratio 0.3) instead of spheres.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from crushing import crush_until_broken
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dem.bonds import bond_critical_time_step, make_bonds
from dem.materials import Interaction, Material
from dem.multisphere import MultisphereShape
from dem.multisphere_clusters import build_multisphere_cluster
from dem.rigid_bodies import RigidBodies
from dem.simulation import Simulation
from dem.walls import Plane, Prescribed

R = 25e-6  # [m] member radius
RHO = 1500.0  # [kg m-3]
SN = ST = 1e12  # [N m-3]
SIGMA_C = TAU_C = 2.5e5  # [Pa]
SPEED = 0.06  # [m s-1]
CONTACT = Interaction(restitution=0.1, static_friction=0.3)


@functools.cache
def cluster():
    return build_multisphere_cluster(MultisphereShape.dual(R, 0.3), "cube", 11 * R, 0.42, seed=2)


@functools.cache
def crush(strength_factor: float) -> dict:
    c = cluster()
    bodies = RigidBodies.from_cluster(c, [RHO])
    r = bodies.member_radius
    bonds = make_bonds(c.bonds[:, 0], c.bonds[:, 1], r, SN, ST, strength_factor * SIGMA_C,
                       strength_factor * TAU_C, damping_ratio=0.5)  # fmt: skip
    mass = bodies.mass[bodies.member_body]
    dt = 0.2 * bond_critical_time_step(r, mass, 0.4 * mass * r**2, bonds)["critical"]
    x = c.positions
    z_lo, z_hi = float((x[:, 2] - r).min()), float((x[:, 2] + r).max())
    steel = Material("steel", 7800.0, 7.9e10, 0.3, CONTACT)
    walls = [Plane("lower", steel, point=(0.0, 0.0, z_lo), normal=(0.0, 0.0, 1.0)),
             Plane("upper", steel, point=(0.0, 0.0, z_hi + 0.002 * R), normal=(0.0, 0.0, -1.0),
                   motion=Prescribed.constant((0.0, 0.0, -SPEED)))]  # fmt: skip
    sim = Simulation.from_bodies(bodies, [Material("p", RHO, 1e7, 0.3, CONTACT)], walls=walls,
                                 time_step=dt, gravity=(0.0, 0.0, 0.0), bonds=bonds, check_interval=200,
                                 max_overlap_fraction=0.5)  # fmt: skip
    assert np.allclose(sim.positions, x, rtol=0, atol=1e-12 * R)
    n_steps = int(0.08 * (z_hi - z_lo) / SPEED / dt)
    every = max(1, n_steps // 400)
    crush_until_broken(sim, n_steps, every, bonds.n_bonds)  # stop once crushed
    h = sim.history()
    on = sim.bonds.intact != 0
    nb = bodies.n_bodies
    body = bodies.member_body
    graph = coo_matrix((np.ones(on.sum()), (body[sim.bonds.i[on]], body[sim.bonds.j[on]])), shape=(nb, nb))
    _, label = connected_components(graph, directed=False)
    return {"upper": h["wall_force"][:, 1, 2], "lower": -h["wall_force"][:, 0, 2],
            "intact": h["intact_bonds"], "n_bonds": bonds.n_bonds, "sizes": np.bincount(label)}  # fmt: skip


def test_multisphere_cluster_breaks_into_fragments():
    """The plate force rises to a peak carried equally by both plates (within 5 %), falls
    below 20 % of it, bonds break and never re-form, and the bodies end in several fragments
    of two or more bodies."""
    run = crush(1.0)
    f = run["upper"]
    k = int(np.argmax(f))
    assert f[k] > 1e-3 and run["intact"][k] >= 0.9 * run["n_bonds"]
    assert abs(f[k] - run["lower"][k]) < 0.05 * f[k]
    assert f[-1] < 0.2 * f[k]
    assert np.all(np.diff(run["intact"]) <= 0) and run["intact"][-1] < 0.8 * run["n_bonds"]
    assert (run["sizes"] >= 2).sum() >= 2


def test_multisphere_crushing_force_scales_with_bond_strength():
    """Doubling sigma_c and tau_c doubles the peak force (band [1.6, 2.4], as for spheres)."""
    ratio = crush(2.0)["upper"].max() / crush(1.0)["upper"].max()
    assert ratio == pytest.approx(2.0, abs=0.4)
