"""Structural properties every correct DEM step must have, independent of the contact law:
Newton's third law (forces and torques), momentum and angular momentum conservation,
objectivity (invariance under a rigid rotation), a complete and well-formed neighbour list,
dissipative damping and bitwise reproducibility.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from dem import contact_laws
from dem.contact_laws import H_ACTIVE, N_HIST, eepa_normal, hertz_normal
from dem.materials import P_DAMPING_RATIO, pair_table
from dem.neighbour import NeighbourList
from dem.simulation import Simulation
from dem.walls import Plane

ROLLING = ["none", "constant_torque", "elastic_plastic"]
GRAVITY = np.array([0.0, 0.0, -9.81])


def _frictional(material):
    return material(restitution=0.5, static_friction=0.5, rolling_friction=0.1, rolling_damping=0.3)


def _cluster(rng, radius, n=30, spacing=2.0, jitter=0.03):
    """n spheres on a jittered simple-cubic 4 x 4 x 2 lattice (spacing in radii) about the
    origin, polydisperse +-5 %: many initial overlaps of ~0-8 % of a radius."""
    sites = np.array([[i, j, k] for i in range(4) for j in range(4) for k in range(2)], float)[:n]
    pos = sites * spacing * radius + rng.uniform(-jitter, jitter, (n, 3)) * radius
    pos -= pos.mean(0)
    radii = radius * rng.uniform(0.95, 1.05, n)
    return pos, radii


def _imploding(rng, pos):
    """Velocities towards the centre (keeps the cluster in contact for a while) plus noise, and
    random spins (so the tangential springs and the rolling models are loaded)."""
    vel = -2.0 * pos + rng.normal(0.0, 0.01, pos.shape)  # -2 s-1 x position [m]: mm/s
    omega = rng.normal(0.0, 20.0, pos.shape)
    return vel, omega


def _angular_momentum(sim):
    return (sim.masses[:, None] * np.cross(sim.positions, sim.velocities)).sum(0) + (
        sim.inertia[:, None] * sim.angular_velocities
    ).sum(0)


# ------------------------------------------------------------------ Newton's third law
def _box_sim(material, helpers, rolling_model, seed=3):
    mat = _frictional(material)
    rng = np.random.default_rng(seed)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    r = helpers.RADIUS
    pos = 1.05 * r * corners + rng.uniform(-0.03, 0.03, corners.shape) * r
    radii = r * rng.uniform(0.9, 1.0, len(pos))
    walls = helpers.box_walls(mat, 2.1 * r)
    sim = Simulation(pos, radii, np.zeros(len(pos), int), [mat], walls=walls, time_step=2e-6,
                     gravity=GRAVITY, velocities=rng.normal(0.0, 0.1, pos.shape),
                     angular_velocities=rng.normal(0.0, 50.0, pos.shape),
                     rolling_model=rolling_model)  # fmt: skip
    return sim


@pytest.mark.parametrize("rolling_model", ROLLING)
def test_forces_balance_with_walls_and_gravity(material, helpers, rolling_model):
    """sum_i F_i (gravity included) + sum_w (force of the particles on w) = sum_i m_i g.

    Every pair force enters once with each sign and every wall contact once on the particle
    and once (negated) on the wall, so the residual is pure round-off (~1e-16 of the force
    scale); 1e-12 allows for summation order only.
    """
    sim = _box_sim(material, helpers, rolling_model)
    weight = sim.masses.sum() * GRAVITY
    wall_contacts = 0
    for _ in range(30):
        sim.run(100)
        f_walls = sum(sim.wall_force(w) for w in sim.wall_names)
        wall_contacts += int(np.any(f_walls != 0.0))
        scale = np.abs(sim.force).sum() + np.abs(weight).sum()
        residual = sim.force.sum(0) + f_walls - weight
        assert np.abs(residual).max() <= 1e-12 * scale
    assert wall_contacts > 5  # the walls were loaded


@pytest.mark.parametrize("rolling_model", ROLLING)
def test_torques_balance_with_walls(material, helpers, rolling_model):
    """Angular-momentum balance about the global origin, contact loads only (no gravity):
    sum_i (x_i x F_i + T_i) + sum_w (o_w x F_w + T_w) = 0, where F_w, T_w are the force and the
    torque about its origin o_w that the particles exert on wall w.  The rolling-resistance
    moment is a couple the particle and the wall exert on each other, so it must appear, with
    opposite signs, in T_i and in T_w (as it does for particle pairs).
    """
    sim = _box_sim(material, helpers, rolling_model)
    sim.gravity[:] = 0.0
    loaded = 0
    for _ in range(30):
        sim.run(100)
        t_walls = np.zeros(3)
        for w in sim.wall_names:
            t_walls += sim.wall_torque(w) + np.cross(sim.wall_position(w), sim.wall_force(w))
        t_particles = np.cross(sim.positions, sim.force) + sim.torque
        scale = np.abs(t_particles).sum()
        if scale == 0.0:
            continue
        loaded += 1
        residual = t_particles.sum(0) + t_walls
        assert np.abs(residual).max() <= 1e-10 * scale, (
            f"torque residual {residual} N m vs scale {scale:.3e} N m"
        )
    assert loaded > 5


@pytest.mark.parametrize("rolling_model", ROLLING)
def test_free_cluster_conserves_momenta(material, helpers, rolling_model):
    """30 overlapping, spinning spheres with friction and rolling resistance, no walls, no
    gravity: total force and total torque about the origin vanish at every step (pair loads
    are equal and opposite with lever arms R - delta/2 that meet at one contact point), so linear
    and angular momentum are conserved.  Velocity Verlet conserves both exactly for such forces
    (each half kick adds dt/2 sum(x x F + T) = 0 and the drift adds dt sum m v x v = 0), so the
    tolerance is round-off: 1e-10 of the sum of |m x x v| + |I w|.
    """
    rng = np.random.default_rng(7)
    pos, radii = _cluster(rng, helpers.RADIUS)
    vel, omega = _imploding(rng, pos)
    sim = Simulation(pos, radii, np.zeros(len(pos), int), [_frictional(material)], time_step=2e-6,
                     gravity=(0.0, 0.0, 0.0), velocities=vel, angular_velocities=omega,
                     rolling_model=rolling_model)  # fmt: skip
    assert sim.contact_count() > 20
    p0 = (sim.masses[:, None] * sim.velocities).sum(0)
    l0 = _angular_momentum(sim)
    p_scale = (sim.masses * np.linalg.norm(sim.velocities, axis=1)).sum()
    l_scale = (sim.masses * np.linalg.norm(np.cross(sim.positions, sim.velocities), axis=1)).sum() + (
        sim.inertia * np.linalg.norm(sim.angular_velocities, axis=1)
    ).sum()
    sampled = 0
    for _ in range(60):
        sim.run(10)
        if sim.contact_count() == 0:
            continue
        sampled += 1
        f_scale = np.abs(sim.force).sum()
        assert np.abs(sim.force.sum(0)).max() <= 1e-12 * f_scale
        t = np.cross(sim.positions, sim.force) + sim.torque
        t_scale = np.abs(np.cross(sim.positions, sim.force)).sum() + np.abs(sim.torque).sum()
        assert np.abs(t.sum(0)).max() <= 1e-12 * t_scale
    assert sampled > 10
    p1 = (sim.masses[:, None] * sim.velocities).sum(0)
    assert np.abs(p1 - p0).max() <= 1e-10 * p_scale
    assert np.abs(_angular_momentum(sim) - l0).max() <= 1e-10 * l_scale
    assert np.abs(sim.angular_velocities - omega).max() > 1.0  # the contacts did work on the spins


# ------------------------------------------------------------------ objectivity
def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1.0
    return q


@pytest.mark.parametrize("with_floor", [False, True])
@pytest.mark.parametrize("rolling_model", ROLLING)
def test_rigid_rotation_invariance(material, helpers, rolling_model, with_floor):
    """Rotating the whole system (positions, velocities, spins, gravity and the floor) by Q
    must give the rotated trajectory.  Everything in the laws is built from vectors (n, v_rel,
    w_rel, the tangential and rolling springs projected on the tangent plane), so only round-off
    differs: measured ~1e-12 R after 2000 steps; tolerance 1e-9 R on positions and 1e-9 of the
    largest speed on velocities.
    """
    rng = np.random.default_rng(11)
    r = helpers.RADIUS
    pos, radii = _cluster(rng, r)
    vel, omega = _imploding(rng, pos)
    q = _random_rotation(rng)
    mat = _frictional(material)
    floor_z = pos[:, 2].min() - 0.98 * r  # the lowest spheres start slightly pressed in

    def build(rot):
        walls = []
        if with_floor:
            walls = [Plane("floor", mat, point=tuple(rot @ np.array([0.0, 0.0, floor_z])),
                           normal=tuple(rot @ np.array([0.0, 0.0, 1.0])))]  # fmt: skip
        grav = rot @ GRAVITY if with_floor else np.zeros(3)
        return Simulation(pos @ rot.T, radii, np.zeros(len(pos), int), [mat], walls=walls,
                          time_step=2e-6, gravity=grav, velocities=vel @ rot.T,
                          angular_velocities=omega @ rot.T, rolling_model=rolling_model)  # fmt: skip

    a, b = build(np.eye(3)), build(q)
    assert a.contact_count() == b.contact_count() > 20
    for _ in range(4):
        a.run(500)
        b.run(500)
        assert np.abs(a.positions @ q.T - b.positions).max() <= 1e-9 * r
        v_scale = np.abs(a.velocities).max()
        assert np.abs(a.velocities @ q.T - b.velocities).max() <= 1e-9 * v_scale
        w_scale = np.abs(a.angular_velocities).max()
        assert np.abs(a.angular_velocities @ q.T - b.angular_velocities).max() <= 1e-9 * w_scale
        if with_floor:
            fa, fb = a.wall_force("floor"), b.wall_force("floor")
            assert np.abs(q @ fa - fb).max() <= 1e-9 * max(np.abs(fa).max(), 1e-30)


# ------------------------------------------------------------------ neighbour search
def _brute_pairs(pos, radii, skin):
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d < radii[:, None] + radii[None, :] + skin, 1))
    return set(zip(i.tolist(), j.tolist(), strict=True))


def _check_list(nl, pos, radii, skin):
    n = len(pos)
    rs, npairs = nl.row_start, nl.n_pairs
    pj = nl.pair_j[:npairs]
    assert rs[0] == 0 and np.all(np.diff(rs) >= 0) and rs[-1] == npairs
    listed = set()
    for i in range(n):
        row = pj[rs[i] : rs[i + 1]]
        assert np.all(row > i), f"row {i} lists j <= i"
        assert np.all(np.diff(row) > 0), f"row {i} is not strictly ascending"
        listed |= {(i, int(j)) for j in row}
    assert listed == _brute_pairs(pos, radii, skin)
    # j-side index: a permutation of the pair indices, each particle's pairs ascending
    js, jp = nl.jt_start, nl.jt_pair[:npairs]
    assert js[0] == 0 and js[-1] == npairs and np.all(np.diff(js) >= 0)
    assert np.array_equal(np.sort(jp), np.arange(npairs))
    for p in range(n):
        ks = jp[js[p] : js[p + 1]]
        assert np.all(pj[ks] == p)
        assert np.all(np.diff(ks) > 0)
    assert np.array_equal(np.diff(js), np.bincount(pj, minlength=n))


@pytest.mark.parametrize(
    "n, box, r_min, r_max, skin_factor",
    [
        (400, 12.0, 0.1, 0.5, 0.25),  # polydisperse 1:5, moderately dense
        (60, 2.0, 0.2, 0.4, 1.0),  # dense with a big skin: more than 8 n pairs, the buffers grow
        (1500, 300.0, 0.05, 1.0, 0.1),  # sparse, huge box: the cell edge is enlarged
        (300, 6.0, 0.02, 1.0, 0.01),  # polydisperse 1:50, tiny skin
        (2, 1.0, 0.6, 0.6, 0.1),
        (1, 1.0, 0.5, 0.5, 0.1),
    ],
)
def test_neighbour_list_matches_brute_force(n, box, r_min, r_max, skin_factor):
    rng = np.random.default_rng(n)
    pos = rng.uniform(0.0, box, (n, 3))
    radii = rng.uniform(r_min, r_max, n)
    skin = skin_factor * 2.0 * r_max
    nl = NeighbourList(n, skin, float(radii.max()))
    nl.build(pos, radii)
    _check_list(nl, pos, radii, skin)
    # a rebuild after a random displacement (history carried over) is just as complete
    pos2 = pos + rng.normal(0.0, 0.2 * r_max, pos.shape)
    nl.build(pos2, radii)
    _check_list(nl, pos2, radii, skin)


def test_neighbour_rebuild_carries_active_history():
    """The history of a listed, active pair follows its (i, j) key through a rebuild; pairs that
    were inactive or are new start from zero (state columns; output columns, if the layout has
    any, are rewritten every step and not checked)."""
    n_state = getattr(contact_laws, "N_STATE", N_HIST)
    rng = np.random.default_rng(5)
    n = 200
    pos = rng.uniform(0.0, 5.0, (n, 3))
    radii = rng.uniform(0.2, 0.4, n)
    nl = NeighbourList(n, 0.2, float(radii.max()))
    nl.build(pos, radii)
    owner = np.repeat(np.arange(n), np.diff(nl.row_start))
    tags = {}
    for k in range(nl.n_pairs):
        i, j = int(owner[k]), int(nl.pair_j[k])
        if (i + j) % 2 == 0:  # half of the pairs are "active" with a tag
            nl.hist[k, :n_state] = 1000.0 * i + j
            nl.hist[k, H_ACTIVE] = 1.0
            tags[(i, j)] = 1000.0 * i + j
    nl.build(pos + rng.normal(0.0, 0.05, pos.shape), radii)
    owner = np.repeat(np.arange(n), np.diff(nl.row_start))
    kept = 0
    for k in range(nl.n_pairs):
        key = (int(owner[k]), int(nl.pair_j[k]))
        row = nl.hist[k, :n_state]
        if key in tags:
            kept += 1
            assert row[H_ACTIVE] == 1.0
            assert np.all(np.delete(row, H_ACTIVE) == tags[key])
        else:
            assert np.all(row == 0.0)
    assert kept > 0.5 * len(tags)
    assert nl.hist.shape[1] == N_HIST


# ------------------------------------------------------------------ damping is dissipative
@pytest.mark.parametrize("e", [0.1, 0.5, 0.9, 1.0])
def test_damping_power_is_never_positive(material, e):
    """Normal damping force F_d = -gamma v_n with gamma >= 0: its power F_d v_n on the relative
    normal motion is <= 0 for every overlap and approach/separation speed (Hertz and EEPA)."""
    mat = material(restitution=e, plasticity_ratio=0.5, slope_exponent=1.5)
    table = pair_table([mat])
    assert table[0, 0, P_DAMPING_RATIO] >= 0.0
    rng = np.random.default_rng(2)
    hist = np.zeros((1, N_HIST))
    for _ in range(200):
        delta = 10 ** rng.uniform(-8, -4)
        vn = rng.normal(0.0, 1.0)
        # (f_elastic, f_damping, tangent stiffness, ...)
        out = hertz_normal(table, 0, 0, delta, vn, 5e-4, 3e-6)
        assert out[2] > 0.0 and out[1] * vn <= 0.0
        # one history row, so the random overlaps walk through loading, unloading and the
        # (here force-free, Delta gamma = 0) adhesive branch, where the stiffness is 0
        out = eepa_normal(table, 0, 0, hist, 0, delta, vn, 5e-4, 3e-6)
        assert out[2] >= 0.0 and out[1] * vn <= 0.0


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_damped_head_on_impact_never_gains_energy(two_spheres, material, helpers, e):
    """KE + Hertz elastic energy may only decrease during a damped, frictionless impact (up to
    the O((omega dt)^2) ~ 1e-5 relative wobble of velocity Verlet at t_c/400), and the final KE
    is e^2 (within the restitution tolerance) below the start."""
    mat = material(restitution=e)
    v0 = 0.5
    sim, info = two_spheres(v0, mat)
    r = sim.radii.copy()
    e0 = sim.kinetic_energy()
    energies = []
    for _ in range(int(3 * 400)):
        sim.run(1)
        delta = max(0.0, r[0] + r[1] - float(np.linalg.norm(sim.positions[0] - sim.positions[1])))
        energies.append(sim.kinetic_energy() + helpers.hertz_energy(info["e_star"], info["r_eff"], delta))
    energies = np.array(energies)
    assert sim.contact_count() == 0
    assert energies.max() <= e0 * (1.0 + 1e-4)
    # monotone: no later energy exceeds an earlier one by more than the Verlet wobble
    assert np.all(energies - np.minimum.accumulate(energies) <= 1e-4 * e0)
    assert sim.kinetic_energy() / e0 == pytest.approx(e * e, rel=0.04)


def test_oblique_impacts_with_friction_never_gain_energy(two_spheres, material):
    """Random oblique impacts of spinning spheres with friction, rolling resistance and damping:
    the kinetic energy after separation never exceeds the energy before."""
    rng = np.random.default_rng(4)
    for trial in range(12):
        e = rng.uniform(0.2, 0.95)
        mat = material(restitution=e, static_friction=rng.uniform(0.1, 0.8),
                       rolling_friction=rng.uniform(0.0, 0.2), rolling_damping=0.3)  # fmt: skip
        model = ROLLING[trial % 3]
        v0 = 1.0
        sim, info = two_spheres(v0, mat, rolling_model=model)
        # offset sideways (impact parameter) and add random spins and tangential velocity
        b = rng.uniform(0.0, 0.8) * sim.radii[0]
        sim.positions[1, 1] += b
        contact_x = math.sqrt((2 * sim.radii[0]) ** 2 - b * b)
        sim.positions[1, 0] = sim.positions[0, 0] + contact_x + 5 * info["dt"] * v0
        sim.velocities[:, 1:] += rng.normal(0.0, 0.3, (2, 2))
        sim.angular_velocities[:] = rng.normal(0.0, 300.0, (2, 3))
        sim.nl.build(sim.positions, sim.radii)
        ke0 = sim.kinetic_energy()
        sim.run(int(4 * 400))
        assert sim.contact_count() == 0
        assert sim.kinetic_energy() <= ke0 * (1.0 + 1e-6), f"trial {trial}"


# ------------------------------------------------------------------ reproducibility
def _state(sim):
    return [sim.positions, sim.velocities, sim.angular_velocities, sim.force, sim.torque,
            sim.wall_load, sim.nl.hist, sim.wall_hist]  # fmt: skip


def _box_run(material, helpers, threads):
    sim = _box_sim(material, helpers, "elastic_plastic", seed=9)
    sim.threads = threads
    sim.run(1500)
    return sim


def test_bitwise_reproducible(material, helpers):
    a = _box_run(material, helpers, 1)
    b = _box_run(material, helpers, 1)
    assert a.step == b.step == 1500
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads")
def test_bitwise_identical_across_thread_counts(material, helpers):
    """The kernels never reduce into shared memory (dem/forces.py), so 1 and 2 threads must
    give the same bits."""
    a = _box_run(material, helpers, 1)
    b = _box_run(material, helpers, 2)
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)
