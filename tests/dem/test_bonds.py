"""Parallel-bond model (physics §2.1, §2.2, §2.4): stiffness, strength, conservation, dynamics.

Units are chosen dyadic (R = 2^-10 m, dt = 2^-24 s, speeds powers of two) so that prescribed
positions are exact in floating point and stretch/stiffness ratios can be checked to 1e-9.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from dem.bonds import (
    B_AREA,
    B_INERTIA,
    B_POLAR,
    B_RADIUS,
    B_SIGMA_C,
    BREAK_SHEAR,
    BREAK_TENSION,
    bond_critical_time_step,
    dimer_frequencies,
    integrate_bonded,
    make_bonds,
)

R = 2.0**-10  # [m]
RHO = 1500.0  # [kg m-3]
DT = 2.0**-24  # [s]
SN = 1e13  # [N m-3]
ST = 5e12  # [N m-3]
SIGMA_C = 1e6  # [Pa]
TAU_C = 1e6  # [Pa]
BIG = 1e12  # [Pa], a strength never reached


def sphere(r=R):
    m = RHO * 4.0 / 3.0 * math.pi * r**3
    return m, 0.4 * m * r * r


def dimer(sigma_c=SIGMA_C, tau_c=TAU_C, damping=0.0):
    """Two equal touching spheres on the x axis, i = 0 at +R, j = 1 at -R (n = +x)."""
    m, ip = sphere()
    pos = np.array([[R, 0.0, 0.0], [-R, 0.0, 0.0]])
    radius = np.array([R, R])
    bonds = make_bonds([1], [0], radius, SN, ST, sigma_c, tau_c, damping_ratio=damping)
    return pos, radius, np.full(2, m), np.full(2, ip), bonds


def table(bonds, r=R):
    """The expanded per-bond parameter table (B_* columns) of bonds between spheres of radius r."""
    return bonds.per_bond_table(np.full(bonds.n_particles, r))


def run_prescribed(vel, omega, n_steps, **kw):
    pos, radius, mass, inertia, bonds = dimer(**kw)
    out = integrate_bonded(pos, vel, omega, radius, mass, inertia, bonds, DT, n_steps,
                           fixed=np.ones(2, bool))  # fmt: skip
    return out, bonds


def test_make_bonds_sorted_and_csr():
    radius = np.array([1.0, 2.0, 1.0, 3.0])
    b = make_bonds([3, 1, 0, 2], [0, 0, 2, 1], radius, SN, ST, [1.0, 2.0, 3.0, 4.0], TAU_C,
                   radius_multiplier=0.5)  # fmt: skip
    assert b.i.tolist() == [0, 0, 0, 1] and b.j.tolist() == [1, 2, 3, 2]
    t = b.per_bond_table(radius)
    assert t[:, B_SIGMA_C].tolist() == [2.0, 3.0, 1.0, 4.0]  # sigma_c permuted with the bonds
    assert np.allclose(t[:, B_RADIUS], [0.5, 0.5, 0.5, 0.5])  # R_B = lambda min(r_i, r_j)
    # CSR: i side by ranges of the sorted bonds, j side as a list in bond order
    assert b.i_start.tolist() == [0, 3, 4, 4, 4]
    assert b.j_start.tolist() == [0, 0, 1, 3, 4]
    assert b.j_bond.tolist() == [0, 1, 3, 2]
    with pytest.raises(ValueError):
        make_bonds([0, 1], [1, 0], radius, SN, ST, 1.0, 1.0)


def test_tension_stiffness_and_break():
    u = 2.0**-10  # relative separation speed [m s-1]: u dt / break stretch ~ 6e-4
    vel = np.array([[0.5 * u, 0, 0], [-0.5 * u, 0, 0]])
    out, bonds = run_prescribed(vel, np.zeros((2, 3)), 2000)
    k = SN * table(bonds)[0, B_AREA]
    f_break = SIGMA_C * table(bonds)[0, B_AREA]
    assert k * u * DT < 1e-3 * f_break
    (ev,) = out.events
    assert ev["mode"] == BREAK_TENSION
    s = ev["step"]
    before = slice(0, s - 1)
    stretch = out.distance[before, 0] - 2 * R
    assert np.all(stretch > 0)
    np.testing.assert_allclose(-out.fn[before, 0] / stretch, k, rtol=1e-9)
    peak = -out.fn[before, 0].min()
    assert abs(peak - f_break) < 1e-2 * f_break and peak < f_break
    assert np.all(out.fn[s - 1 :, 0] == 0) and np.all(out.force_magnitude[s - 1 :, 0] == 0)
    np.testing.assert_allclose(ev["position"], [0, 0, 0], atol=1e-15)  # symmetric pull: centre at 0
    assert bonds.intact[0] == 0 and bonds.break_step[0] == s


def test_shear_stiffness_and_break():
    u = 2.0**-10
    vel = np.array([[0, 0.5 * u, 0], [0, -0.5 * u, 0]])
    out, bonds = run_prescribed(vel, np.zeros((2, 3)), 5000, sigma_c=BIG)
    k = ST * table(bonds)[0, B_AREA]
    f_break = TAU_C * table(bonds)[0, B_AREA]
    (ev,) = out.events
    assert ev["mode"] == BREAK_SHEAR
    s = ev["step"]
    slip = u * DT * np.arange(1, s)
    np.testing.assert_allclose(out.fs[: s - 1, 0] / slip, k, rtol=1e-6)
    peak = out.fs[: s - 1, 0].max()
    assert abs(peak - f_break) < 1e-2 * f_break and peak < f_break
    assert np.all(out.fs[s - 1 :, 0] == 0)


def test_bending_moment_and_tension_break():
    w = 0.5  # [rad s-1]; relative rotation 2 w dt per step
    omega = np.array([[0, 0, w], [0, 0, -w]])
    out, bonds = run_prescribed(np.zeros((2, 3)), omega, 3000, tau_c=BIG)
    ib = table(bonds)[0, B_INERTIA]
    rb = table(bonds)[0, B_RADIUS]
    assert ib == pytest.approx(math.pi * R**4 / 4, rel=1e-15)
    (ev,) = out.events
    assert ev["mode"] == BREAK_TENSION
    s = ev["step"]
    theta = 2 * w * DT * np.arange(1, s)
    np.testing.assert_allclose(out.mb[: s - 1, 0] / theta, SN * ib, rtol=1e-9)
    assert np.all(out.fs[: s - 1, 0] == 0) and np.all(out.mt[: s - 1, 0] == 0)
    peak = out.mb[: s - 1, 0].max() * rb / ib
    assert abs(peak - SIGMA_C) < 1e-2 * SIGMA_C and peak < SIGMA_C


def test_twisting_moment_and_shear_break():
    w = 1.0
    omega = np.array([[w, 0, 0], [-w, 0, 0]])
    pos, radius, mass, inertia, bonds = dimer(sigma_c=BIG)
    out = integrate_bonded(pos, np.zeros((2, 3)), omega, radius, mass, inertia, bonds, DT, 200,
                           fixed=np.ones(2, bool))  # fmt: skip
    jb = table(bonds)[0, B_POLAR]
    assert jb == pytest.approx(math.pi * R**4 / 2, rel=1e-15)
    theta = 2 * w * DT * 200
    # the twisting moment on i along n = +x (a signed scalar) opposes the twist
    np.testing.assert_allclose(bonds.mt[0], -ST * jb * theta, rtol=1e-9)
    # continue to breakage: shear mode when |M_n| R_B / J reaches tau_c
    out = integrate_bonded(out.pos, out.vel, out.omega, radius, mass, inertia, bonds, DT, 5000,
                           fixed=np.ones(2, bool), first_step=201)  # fmt: skip
    (ev,) = out.events
    assert ev["mode"] == BREAK_SHEAR
    s = ev["step"] - 201
    theta = 2 * w * DT * np.arange(201, ev["step"])
    np.testing.assert_allclose(out.mt[:s, 0] / theta, ST * jb, rtol=1e-9)
    peak = out.mt[:s, 0].max() * table(bonds)[0, B_RADIUS] / jb
    assert abs(peak - TAU_C) < 1e-2 * TAU_C and peak < TAU_C


def random_chain(seed=1, n=6, sigma_c=BIG):
    rng = np.random.default_rng(seed)
    radius = R * rng.uniform(0.7, 1.3, n)
    x = np.concatenate([[0.0], np.cumsum(radius[:-1] + radius[1:])])
    pos = np.zeros((n, 3))
    pos[:, 0] = x
    pos[:, 1:] = rng.normal(0, 0.05 * R, (n, 2))
    mass = RHO * 4 / 3 * np.pi * radius**3
    inertia = 0.4 * mass * radius**2
    vel = rng.normal(0, 1e-2, (n, 3))
    omega = rng.normal(0, 10.0, (n, 3))
    ii = np.concatenate([np.arange(n - 1), [0]])
    jj = np.concatenate([np.arange(1, n), [2]])
    bonds = make_bonds(ii, jj, radius, SN, ST, sigma_c, BIG, radius_multiplier=0.8, damping_ratio=0.1)
    return pos, vel, omega, radius, mass, inertia, bonds


def test_newton_third_law_and_angular_momentum():
    pos, vel, omega, radius, mass, inertia, bonds = random_chain()
    first = 1
    for _ in range(4):
        out = integrate_bonded(pos, vel, omega, radius, mass, inertia, bonds, DT, 50, first_step=first)
        first += 50
        pos, vel, omega = out.pos, out.vel, out.omega
        scale_f = np.abs(out.force).sum()
        assert scale_f > 0
        assert np.all(np.abs(out.force.sum(0)) < 1e-12 * scale_f)
        total_t = (np.cross(out.pos, out.force) + out.torque).sum(0)
        scale_t = np.abs(np.cross(out.pos, out.force)).sum() + np.abs(out.torque).sum()
        assert np.all(np.abs(total_t) < 1e-12 * scale_t)
        assert np.all(bonds.intact == 1)


def test_free_dimer_oscillation_frequency():
    pos, radius, mass, inertia, bonds = dimer()
    m_eff = mass[0] / 2
    omega_n = math.sqrt(SN * table(bonds)[0, B_AREA] / m_eff)
    assert omega_n == pytest.approx(dimer_frequencies(R, mass[0], SN, ST)["normal"], rel=1e-12)
    period = 2 * math.pi / omega_n
    dt = period / 400
    v0 = 1e-3
    vel = np.array([[0.5 * v0, 0, 0], [-0.5 * v0, 0, 0]])
    out = integrate_bonded(pos, vel, np.zeros((2, 3)), radius, mass, inertia, bonds, dt, 2000)
    assert not out.events
    f = out.fn[:, 0]
    t = dt * np.arange(1, f.size + 1)
    k = np.flatnonzero((f[:-1] < 0) & (f[1:] >= 0))  # upward zero crossings
    tz = t[k] - f[k] * dt / (f[k + 1] - f[k])
    measured = 2 * math.pi / np.diff(tz).mean()
    assert len(k) >= 4
    assert measured == pytest.approx(omega_n, rel=1e-2)
    assert measured == pytest.approx(omega_n, rel=1e-4)  # velocity Verlet: error ~ (w dt)^2 / 24
    amp = -f.min() / (SN * table(bonds)[0, B_AREA])
    assert amp == pytest.approx(v0 / omega_n, rel=1e-3)


def test_determinism_bitwise_and_thread_count():
    def run():
        pos, vel, omega, radius, mass, inertia, bonds = random_chain(seed=7, n=40)
        out = integrate_bonded(pos, vel, omega, radius, mass, inertia, bonds, DT, 100)
        arrays = (out.pos, out.vel, out.omega, out.force, out.torque, out.fn, bonds.fs, bonds.mb)
        return np.concatenate([a.ravel() for a in arrays])

    a = run()
    b = run()
    assert np.array_equal(a, b)
    nthreads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        c = run()
    finally:
        numba.set_num_threads(nthreads)
    assert np.array_equal(a, c)


def test_break_of_many_bonds_is_deterministic():
    def run():
        # weak in tension
        pos, vel, omega, radius, mass, inertia, bonds = random_chain(seed=3, n=30, sigma_c=2e5)
        out = integrate_bonded(pos, 10 * vel, omega, radius, mass, inertia, bonds, DT, 300)
        return out, bonds

    (o1, b1), (o2, b2) = run(), run()
    assert len(o1.events) > 0
    assert np.array_equal(b1.break_step, b2.break_step) and np.array_equal(b1.break_pos, b2.break_pos)
    assert np.array_equal(o1.pos, o2.pos)
    broken = b1.intact == 0
    assert np.all(b1.out[broken] == 0) and np.all(b1.fn[broken] == 0) and np.all(b1.fs[broken] == 0)
    assert np.all(b1.break_mode[broken] == BREAK_TENSION) and np.all(b1.break_step[~broken] == -1)


def test_bond_critical_time_step():
    pos, radius, mass, inertia, bonds = dimer()
    dts = bond_critical_time_step(radius, mass, inertia, bonds)
    a = table(bonds)[0, B_AREA]
    assert dts["translational"] == pytest.approx(math.sqrt(mass[0] / (SN * a)), rel=1e-12)
    k_rot = max(SN * table(bonds)[0, B_INERTIA], ST * table(bonds)[0, B_POLAR]) + ST * a * R**2
    assert dts["rotational"] == pytest.approx(math.sqrt(inertia[0] / k_rot), rel=1e-12)
    assert dts["critical"] == min(dts["translational"], dts["rotational"])
    # the free-dimer normal mode is stable with a step of 0.2 x the estimate
    assert dimer_frequencies(R, mass[0], SN, ST)["normal"] * 0.2 * dts["critical"] < 2


def test_bond_damping_logarithmic_decrement():
    beta = 0.05
    pos, radius, mass, inertia, bonds = dimer(damping=beta)
    omega_n = math.sqrt(SN * table(bonds)[0, B_AREA] / (mass[0] / 2))
    dt = 2 * math.pi / omega_n / 400
    vel = np.array([[5e-4, 0, 0], [-5e-4, 0, 0]])
    out = integrate_bonded(pos, vel, np.zeros((2, 3)), radius, mass, inertia, bonds, dt, 2000)
    f = -out.fn[:, 0]  # elastic (tensile) force ~ stretch
    peaks = np.flatnonzero((f[1:-1] > f[:-2]) & (f[1:-1] >= f[2:])) + 1
    peaks = peaks[f[peaks] > 0]
    decrement = np.log(f[peaks[:-1]] / f[peaks[1:]]).mean()
    assert decrement == pytest.approx(2 * math.pi * beta / math.sqrt(1 - beta**2), rel=2e-2)
