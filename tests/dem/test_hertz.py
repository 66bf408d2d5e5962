"""Hertz-Mindlin normal contact against the analytic head-on impact (physics reference §4.1).

Undamped (e = 1 gives zeta = 0 exactly) head-on impacts must reproduce the Hertz contact duration
t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5) and the largest overlap (15 m* v0^2 / (16 E* sqrt R*))^(2/5);
damped impacts must give a restitution coefficient independent of the impact speed and close to
the input e; an elastic frictionless gas in a box must conserve energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.simulation import Simulation


def _trace(sim, overlap, n_steps, wall_load=None):
    """Step one at a time; return time [s], overlap [m] and |force on particle 0| [N]
    (and, with ``wall_load``, the list of that wall's loads [N] is filled)."""
    t, d, f = [], [], []
    for _ in range(n_steps):
        sim.run(1)
        t.append(sim.time)
        d.append(overlap(sim))
        f.append(float(np.linalg.norm(sim.force[0])))
        if wall_load is not None:
            wall_load.append(sim.wall_force("floor"))
    return np.array(t), np.array(d), np.array(f)


def _contact_interval(t, d):
    """Start and end of the (single) contact, linearly interpolated where the overlap crosses 0.

    The overlap is ~ v0 (t - t_in) near both ends, so linear interpolation is exact to first
    order and the duration is resolved far better than one step.
    """
    on = np.flatnonzero(d > 0.0)
    assert on.size > 0, "the spheres never touched"
    a, b = on[0], on[-1]
    assert a > 0 and b < d.size - 1, "the trace does not contain the whole contact"
    assert np.all(d[a : b + 1] > 0.0), "more than one contact"
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (0.0 - d[a - 1]) / (d[a] - d[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * (0.0 - d[b]) / (d[b + 1] - d[b])
    return t_in, t_out


def _check_hertz_impact(t, d, f, info, v0):
    t_in, t_out = _contact_interval(t, d)
    # 1 % as asked; with t_c / 400 steps the discretisation error is ~1e-4 (measured 0.01 %).
    assert (t_out - t_in) / info["tc"] == pytest.approx(1.0, abs=0.01)
    assert d.max() / info["delta_max"] == pytest.approx(1.0, abs=0.01)
    # peak force (4/3) E* sqrt(R*) delta_max^(3/2), sampled at the step of largest overlap
    f_max = (4.0 / 3.0) * info["e_star"] * math.sqrt(info["r_eff"]) * info["delta_max"] ** 1.5
    assert f[np.argmax(d)] / f_max == pytest.approx(1.0, abs=0.01)
    # t_c = 2.943 delta_max / v0 (physics §4.1) ties the two together
    assert (t_out - t_in) * v0 / d.max() == pytest.approx(2.943, rel=0.01)


@pytest.mark.parametrize("v0", [0.1, 1.0])
def test_head_on_equal_spheres(two_spheres, material, v0):
    mat = material(restitution=1.0)
    sim, info = two_spheres(v0, mat, steps_per_contact=400)
    r = sim.radii.copy()
    n = 5 + int(1.3 * 400)

    def overlap(s):
        return r[0] + r[1] - float(np.linalg.norm(s.positions[0] - s.positions[1]))

    t, d, f = _trace(sim, overlap, n)
    _check_hertz_impact(t, d, f, info, v0)
    # zeta = 0: the rebound is elastic (the Verlet scheme is time-reversible)
    v_rel = sim.velocities[1, 0] - sim.velocities[0, 0]
    assert v_rel / v0 == pytest.approx(1.0, abs=1e-4)


def test_head_on_unequal_spheres(two_spheres, material):
    """Different radii, densities and moduli: checks R*, m* and the E* mixing rule as well."""
    mat_a = material("a", restitution=1.0)
    mat_b = material("b", restitution=1.0, youngs=3e7, poisson=0.2, density=2500.0)
    v0 = 0.5
    sim, info = two_spheres(v0, mat_a, mat_b, r_a=1e-3, r_b=0.6e-3, steps_per_contact=400)
    r = sim.radii.copy()

    def overlap(s):
        return r[0] + r[1] - float(np.linalg.norm(s.positions[0] - s.positions[1]))

    t, d, f = _trace(sim, overlap, 5 + int(1.3 * 400))
    _check_hertz_impact(t, d, f, info, v0)


@pytest.mark.parametrize("v0", [0.1, 1.0])
def test_sphere_on_plane(sphere_on_plane, material, v0):
    """Sphere on a fixed Plane: R* = R, m* = m; the wall has its own material (E* mixing)."""
    mat = material("p", restitution=1.0)
    wall_mat = material("steel", restitution=1.0, youngs=2e8, poisson=0.29, density=7800.0)
    sim, info = sphere_on_plane(v0, mat, wall_mat, steps_per_contact=400)
    r = float(sim.radii[0])

    def overlap(s):
        return r - float(s.positions[0, 2])

    loads = []
    t, d, f = _trace(sim, overlap, 5 + int(1.3 * 400), loads)
    _check_hertz_impact(t, d, f, info, v0)
    assert sim.velocities[0, 2] / v0 == pytest.approx(1.0, abs=1e-4)
    # the floor is pushed down by exactly the force that pushes the sphere up (no gravity)
    loads = np.array(loads)
    k = int(np.argmax(d))
    assert loads[k, 2] < 0.0
    assert loads[k] == pytest.approx(np.array([0.0, 0.0, -f[k]]), rel=1e-12, abs=1e-12 * f[k])


# Restitution.  Measured (t_c/400 at the faster impact): |e_out/e_in - 1| <= 0.5 % over
# e_in = 0.1 ... 0.9, the largest at e_in = 0.1; the deviation shrinks in proportion to dt
# (the damping force uses the half-step velocity, a first-order error), i.e. the Tsuji/EDEM
# mapping zeta(e) with gamma = 2 sqrt(5/6) zeta sqrt(S_n m*) is itself accurate to < 0.1 % for the
# Hertz law when the (slightly tensile) damped force is kept until the overlap vanishes.  The
# tolerance of 2 % of e_in leaves room for the first-order time error at the slower impact and
# for small legitimate changes of the scheme, and fails if the damping is mis-scaled (a
# missing sqrt(5/6) shifts e by 5-10 %) or if the force is clipped at zero at the end of contact
# (e rises by several % at low e).  Speed independence: Hertz + Tsuji damping is exactly
# scale-free, so e_out at v0 and 10 v0 must agree to 1 % (measured: identical to 1e-5 with the
# same dt, the residual being the time discretisation).
E_IN = [0.1, 0.3, 0.5, 0.7, 0.9]
REL_TOL_E = 0.02


def _pair_restitution(two_spheres, mat, v0, dt, tc):
    sim, _ = two_spheres(v0, mat, time_step=dt)
    sim.run(5 + int(3.0 * tc / dt))
    assert sim.contact_count() == 0, "still in contact"
    return (sim.velocities[1, 0] - sim.velocities[0, 0]) / v0


def _wall_restitution(sphere_on_plane, mat, v0, dt, tc):
    sim, _ = sphere_on_plane(v0, mat, time_step=dt)
    sim.run(5 + int(3.0 * tc / dt))
    assert sim.positions[0, 2] > sim.radii[0], "still in contact"
    return sim.velocities[0, 2] / v0


@pytest.mark.parametrize("e_in", E_IN)
def test_restitution_pair(two_spheres, material, e_in):
    mat = material(restitution=e_in)
    v_slow, v_fast = 0.1, 1.0
    _, fast = two_spheres(v_fast, mat)
    dt = fast["tc"] / 400  # same step for both speeds
    _, slow = two_spheres(v_slow, mat)
    e_fast = _pair_restitution(two_spheres, mat, v_fast, dt, fast["tc"])
    e_slow = _pair_restitution(two_spheres, mat, v_slow, dt, slow["tc"])
    assert e_slow == pytest.approx(e_fast, rel=0.01)
    assert e_fast == pytest.approx(e_in, rel=REL_TOL_E)
    assert e_slow == pytest.approx(e_in, rel=REL_TOL_E)


@pytest.mark.parametrize("e_in", [0.1, 0.5, 0.9])
def test_restitution_wall(sphere_on_plane, material, e_in):
    mat = material(restitution=e_in)
    v_slow, v_fast = 0.1, 1.0
    _, fast = sphere_on_plane(v_fast, mat)
    dt = fast["tc"] / 400
    _, slow = sphere_on_plane(v_slow, mat)
    e_fast = _wall_restitution(sphere_on_plane, mat, v_fast, dt, fast["tc"])
    e_slow = _wall_restitution(sphere_on_plane, mat, v_slow, dt, slow["tc"])
    assert e_slow == pytest.approx(e_fast, rel=0.01)
    assert e_fast == pytest.approx(e_in, rel=REL_TOL_E)
    assert e_slow == pytest.approx(e_in, rel=REL_TOL_E)


def _elastic_energy(sim, walls, helpers, es_pp, es_pw):
    """Hertz elastic energy (2/5) k delta^(5/2), k = (4/3) E* sqrt(R*), of all contacts [J]."""
    x, r = sim.positions, sim.radii
    e = 0.0
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None, :], 1))
    for a, b in zip(i, j, strict=True):
        e += helpers.hertz_energy(es_pp, r[a] * r[b] / (r[a] + r[b]), r[a] + r[b] - d[a, b])
    for w in walls:
        gap = (x - np.asarray(w.point)) @ np.asarray(w.normal, float)
        for p in np.flatnonzero(gap < r):
            e += helpers.hertz_energy(es_pw, r[p], r[p] - gap[p])
    return e


def test_energy_conservation_elastic_gas(material, helpers):
    """8 polydisperse spheres in a box of 6 Planes, e = 1, mu = 0, no gravity, 20 000 steps.

    Without damping or friction the only energies are kinetic and Hertz elastic, so
    KE + sum (2/5) k delta^(5/2) must stay constant; when no contact is active it is the KE alone.
    Tolerance 0.5 % (as specified); velocity Verlet with t_c/100 per impact keeps the error to
    O((omega dt)^2) ~ 1e-4 during a contact and it returns to ~1e-5 afterwards (measured 3e-5).
    """
    mat = material(restitution=1.0, static_friction=0.0)
    rng = np.random.default_rng(1)
    radius = helpers.RADIUS
    half = 3e-3
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    pos = 1.5e-3 * corners + rng.uniform(-2e-4, 2e-4, corners.shape)
    radii = rng.uniform(0.8, 1.0, len(pos)) * radius
    vel = rng.normal(0.0, 0.5, pos.shape)
    walls = helpers.box_walls(mat, half)
    es = helpers.e_star(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio)
    m = helpers.sphere_mass(radii.min())
    v_imp = 2.0 * float(np.linalg.norm(vel, axis=1).max())
    dt = helpers.hertz_tc(0.5 * m, 0.5 * radii.min(), es, v_imp) / 100
    sim = Simulation(pos, radii, np.zeros(len(pos), int), [mat], walls=walls, time_step=dt,
                     gravity=(0.0, 0.0, 0.0), velocities=vel)  # fmt: skip
    ke_particles0 = 0.5 * sim.masses * (vel**2).sum(1)
    e0 = sim.kinetic_energy() + _elastic_energy(sim, walls, helpers, es, es)
    worst, worst_free, in_contact, free = 0.0, 0.0, 0, 0
    for _ in range(100):
        sim.run(200)
        pe = _elastic_energy(sim, walls, helpers, es, es)
        ke = sim.kinetic_energy()
        worst = max(worst, abs((ke + pe) / e0 - 1.0))
        if pe == 0.0:
            worst_free = max(worst_free, abs(ke / e0 - 1.0))
            free += 1
        else:
            in_contact += 1
    assert worst < 5e-3
    assert worst_free < 5e-3
    assert free > 10 and in_contact > 0
    # no friction and head-on-only forces: no spin may appear
    assert np.abs(sim.angular_velocities).max() < 1e-9
    # collisions really happened: energy was redistributed among the particles
    ke_particles = 0.5 * sim.masses * (sim.velocities**2).sum(1)
    assert np.abs(ke_particles - ke_particles0).sum() > 0.2 * e0
