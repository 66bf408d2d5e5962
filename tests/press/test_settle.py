"""Settling after the die fill: the energy scale counts rigid bodies once, and the fill does not
end before particles released at rest have come down."""

from __future__ import annotations

import math

import numpy as np

from dem.materials import Interaction, Material
from dem.multisphere import MultisphereShape
from dem.press.filling import place_spheres
from dem.press.records import PressRecorder
from dem.press.stages import PressRun, bed_top, free_fall_time, lift_energy, settle
from dem.press.tooling import Tooling
from dem.rigid_bodies import RigidBodies
from dem.simulation import Simulation

R, OVERLAP = 0.1e-3, 0.3  # member radius [m], overlap / diameter of the quads
G = 9.81  # [m s-2]


def quad_run(n_bodies=6, z_min=1.5e-3, z_max=3.0e-3, seed=3):
    """Quads at rest, at random poses between ``z_min`` and ``z_max`` [m] in a 1.6 mm die."""
    tool = Tooling(diameter=1.6e-3, die_height=3.5e-3,
                   interactions={"*": Interaction(restitution=0.2, static_friction=0.3)})  # fmt: skip
    shape = MultisphereShape.quad(R, OVERLAP)
    reach = 2.0 * R * (1.0 - OVERLAP) * math.sqrt(6.0) / 4.0 + R  # centroid to vertex + radius
    rng = np.random.default_rng(seed)
    centres = place_spheres(rng, np.full(n_bodies, reach), tool.radius, z_min, z_max)
    quats = rng.normal(size=(n_bodies, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    mat = Material("p", 1500.0, 1e7, 0.3, Interaction(restitution=0.2, static_friction=0.3))
    rb = RigidBodies.from_shapes([shape], np.zeros(n_bodies, int), centres, quats, np.zeros(n_bodies, int),
                                 [mat.density])  # fmt: skip
    sim = Simulation.from_bodies(rb, [mat], walls=tool.walls(3.4e-3), time_step=5e-7, gravity=(0, 0, -G))
    return PressRun(sim, tool, PressRecorder(sim, tool, ["p"]), record_every=100, check_every=20), reach


def test_lift_energy_counts_each_rigid_body_once():
    """sum over bodies of M g d, d the bounding diameter of a regular-tetrahedron quad
    (2 (edge sqrt(6) / 4 + r)); the member sum m g 2 r would count each body four times with
    the member's diameter.  Plain spheres keep sum m g 2 r."""
    run, reach = quad_run()
    bodies = run.sim.bodies
    expected = float((bodies.mass * G * 2.0 * reach).sum())
    assert math.isclose(lift_energy(run.sim, G), expected, rel_tol=1e-12)
    member_sum = float((run.sim.masses * G * 2.0 * run.sim.radii).sum())
    assert not math.isclose(member_sum, expected, rel_tol=0.1)
    pos, rad = np.array([[0.0, 0.0, 1e-3], [0.0, 0.0, 2e-3]]), np.array([1e-4, 2e-4])
    spheres = Simulation(pos, rad, np.zeros(2, int), [Material("p", 1500.0, 1e7, 0.3, Interaction())])
    assert math.isclose(lift_energy(spheres, G), float((spheres.masses * G * 2.0 * rad).sum()), rel_tol=1e-12)


def test_settle_waits_until_bodies_released_at_rest_have_landed():
    """Quads released at rest 1.5-3 mm above the lower punch: settling lasts at least the free fall
    of the highest member (sqrt(2 h / g)), and ends with every body below where the lowest one
    started, at rest (kinetic energy below the criterion).  Before the bodies were counted once
    and the fall waited for, the fill ended after 10 record chunks (0.5 ms) with the bodies
    still at their release heights."""
    run, reach = quad_run()
    sim = run.sim
    z0 = sim.positions[:, 2] - sim.radii
    t_fall = free_fall_time(sim, run.tooling, G)
    assert math.isclose(t_fall, math.sqrt(2.0 * z0.max() / G), rel_tol=1e-12)
    res = settle(run, energy_ratio=1e-2, max_time=0.1)
    assert res["settle_time"] >= t_fall
    assert bed_top(sim) < z0.min()
    assert sim.kinetic_energy() < 1e-2 * lift_energy(sim, G)
