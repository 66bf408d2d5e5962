"""A rigid motion of a whole run (dem.transform) leaves its physics unchanged."""

import numpy as np

from dem.bonds import make_bonds
from dem.clusters import build_cluster
from dem.materials import Interaction, Material
from dem.multisphere import MultisphereShape
from dem.rigid_bodies import RigidBodies
from dem.simulation import Simulation
from dem.transform import transformed_copy

ROT = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]) @ np.array(
    [[np.cos(0.3), -np.sin(0.3), 0], [np.sin(0.3), np.cos(0.3), 0], [0, 0, 1]])
SHIFT = np.array([1e-3, -2e-3, 0.5e-3])


def frictional():
    it = Interaction(restitution=0.5, static_friction=0.5, rolling_friction=0.1)
    return Material("m", 1500.0, 1e7, 0.3, it)


def test_turned_bonded_cluster_follows_the_turned_trajectory():
    """A spinning, colliding bonded cluster (contacts with tangential and rolling history,
    bonds with shear and bending state) turned and shifted mid-run moves on as the turned
    original: positions within 1e-9 of the size, velocities within 1e-9 relative."""
    c = build_cluster("sphere", 0.15e-3, 25e-6, 0.45, seed=3)
    rng = np.random.default_rng(0)
    vel = rng.normal(0, 0.02, (len(c.radii), 3))
    bonds = make_bonds(c.bonds[:, 0], c.bonds[:, 1], c.radii, 1e11, 1e11, 2e4, 2e4, damping_ratio=0.1)
    sim = Simulation(c.positions, c.radii, np.zeros(len(c.radii), int), [frictional()], time_step=2e-8,
                     gravity=(0, 0, 0), velocities=vel, bonds=bonds,
                     rolling_model="elastic_plastic")  # fmt: skip
    sim.run(400)
    assert sim.contact_count() > 0
    copy = transformed_copy(sim, ROT, SHIFT, [])
    sim.run(400)
    copy.run(400)
    assert np.allclose(copy.positions, sim.positions @ ROT.T + SHIFT, rtol=0, atol=1e-9 * 0.3e-3)
    vmax = np.abs(sim.velocities).max()
    assert np.allclose(copy.velocities, sim.velocities @ ROT.T, rtol=0, atol=1e-9 * vmax)
    assert np.array_equal(copy.bonds.intact, sim.bonds.intact)


def test_turned_bodies_keep_their_orientation_relative_to_the_world():
    """Rigid bodies: member positions of the copy are the turned members, and the bodies keep
    spinning about the turned angular momentum."""
    shape = MultisphereShape.dual(0.5e-3, 0.2)
    rb = RigidBodies.from_shapes([shape], [0, 0], [[0, 0, 0], [2e-3, 0, 0]], [[1, 0, 0, 0], [0.6, 0.8, 0, 0]],
                                 [0, 0], [1500.0], angular_velocities=[[0, 5, 1], [3, 0, 0]])  # fmt: skip
    sim = Simulation.from_bodies(rb, [frictional()], gravity=(0, 0, 0), time_step=1e-6)
    copy = transformed_copy(sim, ROT, SHIFT, [])
    assert np.allclose(copy.positions, sim.positions @ ROT.T + SHIFT, atol=1e-15)
    sim.run(500)
    copy.run(500)
    assert np.allclose(copy.positions, sim.positions @ ROT.T + SHIFT, atol=1e-12)
    assert np.allclose(copy.bodies.angular_momentum, sim.bodies.angular_momentum @ ROT.T, rtol=1e-12)
