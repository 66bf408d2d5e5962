"""Rigid multisphere bodies in the engine: free rotation, contacts acting on bodies, bonds
joining bodies, the one-member-body limit and checkpoints (physics.md §5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.bonds import make_bonds
from dem.materials import Interaction, Material
from dem.multisphere import MultisphereShape, quaternion_to_matrix
from dem.rigid_bodies import RigidBodies
from dem.simulation import Simulation
from dem.walls import Plane

DENSITY = 1500.0  # [kg m-3]


def material(restitution=0.5, friction=0.0):
    return Material("m", DENSITY, 4e6, 0.3, Interaction(restitution=restitution, static_friction=friction))


def asymmetric_shape():
    """Three unequal members: three distinct principal moments."""
    return MultisphereShape([[0, 0, 0], [1.5e-3, 0, 0], [0, 0.8e-3, 0.3e-3]], [1e-3, 0.7e-3, 0.5e-3])


def free_body(shape, omega, dt, resolution=20):
    rb = RigidBodies.from_shapes([shape], [0], [[0.0, 0.0, 0.0]], [[1.0, 0, 0, 0]], [0], [DENSITY],
                                 angular_velocities=[omega], resolution=resolution)  # fmt: skip
    sim = Simulation.from_bodies(rb, [material()], gravity=(0, 0, 0), time_step=dt, check_time_step=False)
    return rb, sim


def test_torque_free_asymmetric_body_conserves_momentum_and_energy():
    """Over ~80 turns of a body with three distinct moments: the world angular momentum is
    conserved exactly (the splitting never touches it) and the kinetic energy oscillates within
    1e-4 without drift (symplectic splitting: mean of the last tenth vs the first tenth < 2e-5);
    member distances stay rigid to 1e-12 relative."""
    rb, sim = free_body(asymmetric_shape(), [3.0, 20.0, 1.0], 4e-4)
    assert len(set(np.round(rb.moments[0] / rb.moments[0].max(), 3))) == 3
    l0 = rb.angular_momentum.copy()
    e0 = sim.kinetic_energy()
    d0 = np.linalg.norm(sim.positions[:, None] - sim.positions[None], axis=-1)
    energies = []
    for _ in range(200):
        sim.run(300)
        energies.append(sim.kinetic_energy() / e0 - 1.0)
    energies = np.array(energies)
    turns = np.linalg.norm(rb.angular_velocity()[0]) * sim.time / (2 * math.pi)
    assert turns > 60
    assert np.array_equal(rb.angular_momentum, l0)
    assert np.abs(energies).max() < 1e-4
    assert abs(energies[-20:].mean() - energies[:20].mean()) < 2e-5
    d = np.linalg.norm(sim.positions[:, None] - sim.positions[None], axis=-1)
    assert np.allclose(d, d0, rtol=1e-12, atol=1e-15)
    assert abs(np.linalg.norm(rb.quaternion[0]) - 1.0) < 1e-14


def test_symmetric_top_precesses_at_the_analytic_rate():
    """Dual body (I1 < I2 = I3; the symmetry axis is the x axis, the smallest moment): the
    body-frame angular velocity turns about the symmetry axis at Omega = (I1 - I2) w1 / I2
    (Euler's equations, torque-free).  Measured from the body-frame w over ~3 precession
    periods, within 0.5 %; w1 (constant in the exact solution) stays within 1e-6 relative (the
    splitting's bounded O(dt^2) error; touching members: exact, equal I2 = I3)."""
    shape = MultisphereShape.dual(radius=1e-3, overlap_ratio=0.0)
    rb, sim = free_body(shape, [0.0, 0.0, 0.0], 2e-4)
    i1, i2, i3 = rb.moments[0]
    assert i2 == i3 and i1 < 0.9 * i2
    w_body = np.array([30.0, 4.0, 0.0])  # principal frame = world frame at q = 1
    rb.angular_momentum[0] = rb.moments[0] * w_body
    omega = (i1 - i2) * w_body[0] / i2  # precession rate of (w2, w3) in the body frame [rad s-1]
    period = 2 * math.pi / abs(omega)
    n_rec = 300
    steps = int(3 * period / sim.dt / n_rec) + 1
    t, ang, w1 = [], [], []
    for _ in range(n_rec):
        sim.run(steps)
        r = quaternion_to_matrix(rb.quaternion[0])
        wb = r.T @ rb.angular_velocity()[0]
        t.append(sim.time)
        ang.append(math.atan2(wb[2], wb[1]))
        w1.append(wb[0])
    phase = np.unwrap(ang)
    rate = np.polyfit(t, phase, 1)[0]
    assert rate == pytest.approx(omega, rel=5e-3)
    assert np.ptp(w1) < 1e-6 * w_body[0]


def drop_body(orientation, restitution=0.5, v_in=0.2):
    """A dual body falling on a plane at ``v_in`` [m s-1] with its axis along ``orientation``."""
    shape = MultisphereShape.dual(radius=1e-3, overlap_ratio=0.0)
    axis = np.asarray(orientation, float) / np.linalg.norm(orientation)
    # quaternion turning the body x axis (symmetry axis) onto ``axis``
    x = np.array([1.0, 0, 0])
    half = (x + axis) / np.linalg.norm(x + axis)
    q = np.concatenate([[np.dot(x, half)], np.cross(x, half)])
    rb = RigidBodies.from_shapes([shape], [0], [[0, 0, 2.01e-3]], [q], [0], [DENSITY],
                                 velocities=[[0, 0, -v_in]])  # fmt: skip
    mat = material(restitution)
    sim = Simulation.from_bodies(rb, [mat], walls=[Plane("floor", mat, point=(0, 0, 0), normal=(0, 0, 1))],
                                 gravity=(0, 0, 0), time_step=2e-7)  # fmt: skip
    return rb, sim


@pytest.mark.parametrize("restitution", [0.3, 0.8])
def test_end_on_impact_uses_the_body_mass(restitution):
    """A dual body falling end-on touches the floor with one member: the contact's m* is the
    body mass, so the rebound follows the nominal restitution within 1 % (with the member's own
    sphere mass the damping would be wrong by sqrt(2)) and no rotation is induced."""
    rb, sim = drop_body([0, 0, 1], restitution)
    sim.run(3000)
    assert sim.wall_force("floor")[2] == 0.0  # left the floor
    assert rb.velocity[0, 2] / 0.2 == pytest.approx(restitution, rel=1e-2)
    assert np.abs(rb.angular_velocity()).max() < 1e-9


def test_off_centre_collision_conserves_momentum():
    """Two asymmetric bodies hit off-centre with friction: total linear and angular momentum
    (about the origin, sum of M x cross v + L) are conserved to 1e-9 relative, energy is lost,
    and both bodies spin afterwards."""
    shape = asymmetric_shape()
    mat = Material("m", DENSITY, 4e6, 0.3, Interaction(restitution=0.6, static_friction=0.4))
    rb = RigidBodies.from_shapes([shape], [0, 0], [[-3.5e-3, 0.6e-3, 0], [3.5e-3, -0.4e-3, 0.2e-3]],
                                 [[1, 0, 0, 0], [0.8, 0.1, 0.5, 0.3]], [0, 0], [DENSITY],
                                 velocities=[[0.5, 0, 0], [-0.5, 0.05, 0]],
                                 angular_velocities=[[0, 0, 5.0], [2.0, 0, 0]])  # fmt: skip
    sim = Simulation.from_bodies(rb, [mat], gravity=(0, 0, 0), time_step=2e-7)

    def momenta():
        p = (rb.mass[:, None] * rb.velocity).sum(0)
        lam = (np.cross(rb.centre, rb.mass[:, None] * rb.velocity) + rb.angular_momentum).sum(0)
        return p, lam

    p0, l0 = momenta()
    e0 = sim.kinetic_energy()
    w0 = rb.angular_velocity().copy()
    touched = False
    for _ in range(60):
        sim.run(500)
        touched |= sim.contact_count() > 0
    p1, l1 = momenta()
    assert touched and sim.contact_count() == 0
    scale_p = np.linalg.norm(rb.mass[0] * 0.5)
    scale_l = np.linalg.norm(l0) + scale_p * 3e-3
    assert np.linalg.norm(p1 - p0) < 1e-9 * scale_p
    assert np.linalg.norm(l1 - l0) < 1e-9 * scale_l
    assert sim.kinetic_energy() < 0.95 * e0
    assert np.all(np.linalg.norm(rb.angular_velocity() - w0, axis=1) > 1.0)


def test_members_of_one_body_never_interact():
    """A dual body of overlapping members at rest feels no force and is never in the pair list."""
    rb = RigidBodies.from_shapes([MultisphereShape.dual(1e-3, 0.4)], [0], [[0, 0, 0]], [[1, 0, 0, 0]],
                                 [0], [DENSITY])  # fmt: skip
    sim = Simulation.from_bodies(rb, [material()], gravity=(0, 0, 0), time_step=1e-6)
    sim.run(100)
    assert sim.nl.n_pairs == 0
    assert np.abs(rb.velocity).max() == 0.0 and np.abs(rb.angular_momentum).max() == 0.0


def test_one_member_bodies_reproduce_plain_spheres():
    """Spheres as one-member bodies follow the plain-sphere integrator's trajectories within
    1e-9 relative (a bouncing, rolling pair on a frictional floor under gravity)."""
    mat = Material("m", DENSITY, 4e6, 0.3, Interaction(restitution=0.5, static_friction=0.5))
    pos = np.array([[0, 0, 1.05e-3], [1.5e-3, 0.3e-3, 2.6e-3]])
    vel = np.array([[0.05, 0.0, -0.1], [0.0, 0.02, -0.2]])
    rad = np.array([1e-3, 0.8e-3])
    floor = Plane("floor", mat, point=(0, 0, 0), normal=(0, 0, 1))
    ref = Simulation(pos, rad, [0, 0], [mat], walls=[floor], velocities=vel, time_step=2e-7)
    rb = RigidBodies.spheres(pos, rad, [0, 0], [DENSITY], velocities=vel)
    body = Simulation.from_bodies(rb, [mat], walls=[Plane("floor", mat, point=(0, 0, 0), normal=(0, 0, 1))],
                                  time_step=2e-7)  # fmt: skip
    for _ in range(20):
        ref.run(1000)
        body.run(1000)
        assert np.allclose(body.positions, ref.positions, rtol=0, atol=1e-9 * 1e-3)
        assert np.allclose(body.velocities, ref.velocities, rtol=0, atol=1e-9 * 0.2)
        assert np.allclose(body.angular_velocities, ref.angular_velocities, rtol=0, atol=1e-9 * 200)
    assert np.abs(ref.angular_velocities).max() > 1.0  # friction made them spin


def test_bond_between_bodies_breaks_at_critical_stress():
    """Two dual bodies bonded end to end through a member pair and pulled apart by a slowly
    rising force: the bond breaks in tension when the force reaches sigma_c A (within 1 %)."""
    shape = MultisphereShape.dual(radius=0.5e-3, overlap_ratio=0.0)
    rb = RigidBodies.from_shapes([shape], [0, 0], [[-1e-3, 0, 0], [1e-3, 0, 0]],
                                 [[1, 0, 0, 0]] * 2, [0, 0], [DENSITY])  # fmt: skip
    pos, _, _ = rb.member_state()
    inner = int(np.argmax(pos[:2, 0])), 2 + int(np.argmin(pos[2:, 0]))
    sigma_c = 2e5  # [Pa]
    bonds = make_bonds([inner[0]], [inner[1]], rb.member_radius, 1e12, 1e12, sigma_c, 10 * sigma_c)
    sim = Simulation.from_bodies(rb, [material()], gravity=(0, 0, 0), time_step=5e-8, bonds=bonds)
    area = math.pi * 0.5e-3**2
    f_crit = sigma_c * area
    rate = f_crit / 4e-3  # [N s-1]: the load ramps over ~4 ms, slow against the bond period
    broke_at = None
    for _ in range(2000):
        load = rate * sim.time  # held for 100 steps (0.12 % of the ramp)
        f = np.zeros((4, 3))
        f[[0, 1], 0] = -0.5 * load
        f[[2, 3], 0] = 0.5 * load
        sim.external_force[:] = f
        sim.run(100)
        if not bonds.intact[0]:
            broke_at = load
            break
    assert broke_at is not None and sim.bond_breaks()["mode"][0] == 1
    assert broke_at == pytest.approx(f_crit, rel=1e-2)


def test_checkpoint_with_bodies_resumes_bitwise(tmp_path):
    rb, sim = drop_body([1, 0, 1])
    sim.run(700)
    path = tmp_path / "bodies.nc"
    sim.save_checkpoint(path)
    sim.run(900)
    again = Simulation.load_checkpoint(path)
    again.run(900)
    assert np.array_equal(again.positions, sim.positions)
    assert np.array_equal(again.bodies.quaternion, sim.bodies.quaternion)
    assert np.array_equal(again.bodies.angular_momentum, sim.bodies.angular_momentum)
