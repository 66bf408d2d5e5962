"""Bonds inside the engine's step loop (``Simulation(bonds=...)``), physics reference §2.

Bond forces act alongside the contact law (EDEM's overlay), are integrated by the same
velocity-Verlet loop, break for good, survive checkpoints bitwise, and enter the set-up time
step check.
"""

import math

import numpy as np
import pytest

from dem.bonds import BREAK_TENSION, make_bonds
from dem.materials import Interaction, Material
from dem.simulation import Simulation, SimulationError

R = 50e-6  # [m] primary sphere of the source study
RHO = 1500.0  # [kg m-3]
SN, ST = 2.42e9, 7.95e9  # [N m-3] the source study's PGS bond stiffness per unit area
MASS = RHO * 4.0 / 3.0 * math.pi * R**3


def material(**kw):
    it = Interaction(restitution=1.0, static_friction=0.0, **kw)  # no contact damping
    return Material("pgs", RHO, 1.0e7, 0.257, it)  # G reduced so dt = 1e-7 s is 24 % of Rayleigh


def dimer(gap=0.0, v=0.0, sigma_c=1e12, tau_c=1e12, dt=1e-7, sn=SN, **kw):
    pos = [[0.0, 0.0, 0.0], [2 * R + gap, 0.0, 0.0]]
    radii = [R, R]
    bonds = make_bonds([0], [1], radii, sn, ST, sigma_c, tau_c)
    vel = [[-v, 0.0, 0.0], [v, 0.0, 0.0]]
    return Simulation(pos, radii, [0, 0], [material()], time_step=dt, gravity=(0, 0, 0),
                      velocities=vel, bonds=bonds, **kw)  # fmt: skip


def test_bonded_dimer_oscillates_at_the_bond_frequency():
    """Separated spheres (no contact): omega = sqrt(S_n A / m*), A = pi R_B^2 (R_B = R)."""
    omega = math.sqrt(SN * math.pi * R**2 / (MASS / 2))
    sim = dimer(gap=0.2 * R, v=1e-3)
    period = 2 * math.pi / omega
    assert period / sim.dt > 200  # Verlet's frequency error (omega dt)^2 / 24 < 1e-4
    d = []
    for _ in range(int(round(3.2 * period / sim.dt))):
        sim.run(1)
        d.append(sim.positions[1, 0] - sim.positions[0, 0] - 2.2 * R)
    d = np.array(d)
    crossings = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0))  # downward zero crossings
    measured = (crossings[-1] - crossings[0]) * sim.dt / (len(crossings) - 1)
    assert len(crossings) >= 3
    assert measured == pytest.approx(period, rel=0.01)
    # amplitude v_rel / omega (v_rel = 2 v)
    assert (d.max() - d.min()) / 2 == pytest.approx(2e-3 / omega, rel=0.02)


def test_bond_and_contact_forces_overlay():
    """Bonded spheres pushed together: force = bond S_n A (d0 - d) + Hertz (4/3) E* sqrt(R*) delta^1.5."""
    sim = dimer(gap=0.0, v=-0.02)  # approaching, start exactly touching
    sim.run(20)  # 2e-6 s: well inside the first half of the ~1e-5 s Hertz contact
    d = sim.positions[1, 0] - sim.positions[0, 0]
    delta = 2 * R - d
    assert delta > 0
    mat = material()
    e_eff = 1.0 / (2 * (1 - mat.poisson_ratio**2) / mat.youngs_modulus)
    hertz = (4.0 / 3.0) * e_eff * math.sqrt(R / 2) * delta**1.5
    bond = SN * math.pi * R**2 * (2 * R - d)
    # force on particle 1 (the right one) pushes it to +x
    assert sim.force[1, 0] == pytest.approx(hertz + bond, rel=1e-6)
    assert sim.force[0, 0] == pytest.approx(-(hertz + bond), rel=1e-6)


def test_bond_breaks_in_tension_and_never_acts_again():
    sigma_c = 1.21e3  # [Pa]: breaks at a stretch sigma_c / S_n = 1 % of R
    sim = dimer(gap=0.0, v=0.5, sigma_c=sigma_c, dt=1e-9)  # 1 m/s apart: ~50 steps to break
    sim.run(2000, record_every=100)
    brk = sim.bond_breaks()
    assert list(brk["mode"]) == [BREAK_TENSION]
    assert sim.history()["intact_bonds"][0] == 1 and sim.history()["intact_bonds"][-1] == 0
    # at break the stretch was sigma_c A / (S_n A) = sigma_c / S_n (within one step of travel)
    stretch = sigma_c / SN
    v_step = 2 * 0.5 * sim.dt
    step = int(brk["step"][0])
    assert step * v_step == pytest.approx(stretch, abs=2 * v_step + 0.02 * stretch)
    # afterwards the spheres fly apart freely: no force
    assert np.allclose(sim.force, 0.0)
    # the bond centre divides the centre distance by r_i : r_j; the motion is symmetric about x = R
    np.testing.assert_allclose(brk["position"][0], [R, 0.0, 0.0], atol=1e-9 * R)
    assert sim.bonds.fn[0] == 0.0


def test_checkpoint_resume_with_bonds_is_bitwise(tmp_path):
    pos = [[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0], [R, 1.7 * R, 0.0]]
    radii = [R, R, R]
    bonds = make_bonds([0, 0, 1], [1, 2, 2], radii, SN, ST, 4e6, 4e6)
    rng = np.random.default_rng(3)
    vel = rng.normal(0, 0.3, (3, 3))
    omega = rng.normal(0, 3e3, (3, 3))

    def build():
        return Simulation(pos, radii, [0] * 3, [material()], time_step=1e-7, gravity=(0, 0, 0),
                          velocities=vel, angular_velocities=omega,
                          bonds=make_bonds([0, 0, 1], [1, 2, 2], radii, SN, ST, 4e6, 4e6))  # fmt: skip

    a = build()
    a.run(3000, record_every=500)
    b = build()
    b.run(1500, record_every=500)
    b.save_checkpoint(tmp_path / "ck.nc")
    c = Simulation.load_checkpoint(tmp_path / "ck.nc")
    c.run(1500, record_every=500)
    assert bonds.n_bonds == 3
    for name in ("fn", "fs", "mt", "mb", "intact", "break_step"):
        np.testing.assert_array_equal(getattr(a.bonds, name), getattr(c.bonds, name))
    np.testing.assert_array_equal(a.positions, c.positions)
    np.testing.assert_array_equal(a.angular_velocities, c.angular_velocities)
    assert a.records["intact_bonds"] == c.records["intact_bonds"]


def _rewrite_in_table_layout(src, dst, sim):
    """Rewrite a checkpoint's bonds in the layout before the compact one (a 9-column parameter
    table per bond, the twisting moment as a vector along n, a separate break log)."""
    import xarray as xr

    with xr.open_dataset(src) as f:
        ds = f.load()
    with xr.open_dataset(src, group="records") as g:
        rec = g.load()
    b = sim.bonds
    d = sim.positions[b.i] - sim.positions[b.j]
    nrm = d / np.sqrt((d * d).sum(1))[:, None]
    ds = ds.drop_vars([v for v in ds.data_vars if v.startswith("bond_") and v not in ("bond_i", "bond_j")])
    xyz = ("bond", "xyz")
    ds = ds.assign(bond_table=(("bond", "bond_param"), b.per_bond_table(sim.radii)),
                   bond_fn=(("bond",), b.fn), bond_fs=(xyz, b.fs), bond_mt=(xyz, b.mt[:, None] * nrm),
                   bond_mb=(xyz, b.mb), bond_intact=(("bond",), b.intact),
                   bond_break_step=(("bond",), b.break_step), bond_break_mode=(("bond",), b.break_mode),
                   bond_break_pos=(xyz, b.break_pos))  # fmt: skip
    ds.encoding.pop("unlimited_dims", None)
    ds.to_netcdf(dst)
    rec.to_netcdf(dst, mode="a", group="records")


def test_checkpoint_in_the_old_bond_layout_is_converted(tmp_path):
    """A checkpoint written with the per-bond parameter table layout loads into the compact
    one: same parameters, state (the twist as the signed scalar along n, to rounding) and
    break log, and the run continues as the original (not bitwise: the arithmetic differs)."""
    pos = [[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0], [R, 1.7 * R, 0.0], [R, 0.6 * R, 1.6 * R]]
    radii = [R, R, 0.9 * R, 1.1 * R]
    rng = np.random.default_rng(5)
    bonds = make_bonds([0, 0, 1, 0, 1, 2], [1, 2, 2, 3, 3, 3], radii, SN, ST,
                       [4e6, 4e6, 4e6, 4e6, 4e6, 1e3], 4e6, damping_ratio=0.1)  # fmt: skip
    sim = Simulation(pos, radii, [0] * 4, [material()], time_step=1e-7, gravity=(0, 0, 0),
                     velocities=rng.normal(0, 0.3, (4, 3)),
                     angular_velocities=rng.normal(0, 3e3, (4, 3)), bonds=bonds)  # fmt: skip
    sim.run(1500)
    assert 0 < sim.bonds.intact.sum() < 6  # some broke, some did not
    sim.save_checkpoint(tmp_path / "new.nc")
    _rewrite_in_table_layout(tmp_path / "new.nc", tmp_path / "old.nc", sim)
    old = Simulation.load_checkpoint(tmp_path / "old.nc")
    a, b = sim.bonds, old.bonds
    np.testing.assert_allclose(b.per_bond_table(sim.radii), a.per_bond_table(sim.radii), rtol=1e-15)
    for name in ("intact", "fn", "fs", "mb", "break_step", "break_mode", "break_pos"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    np.testing.assert_allclose(b.mt, a.mt, rtol=1e-15)
    sim.run(500)
    old.run(500)
    np.testing.assert_allclose(old.positions, sim.positions, rtol=0, atol=1e-12 * R)
    np.testing.assert_array_equal(old.bonds.intact, sim.bonds.intact)


def test_bond_memory_is_at_most_a_contact_history_row():
    """'Bonds must not cost more than the contacts they replace': the per-bond arrays take at
    most the 144 B of a contact-history row (16 floats + pair_j + jt_pair), with one strength
    per parameter set and with Weibull-scattered strengths kept per bond."""
    n = 1000
    rng = np.random.default_rng(0)
    i = rng.integers(0, n, 4000)
    j = (i + rng.integers(1, n, 4000)) % n
    key = np.unique(np.sort(np.stack([i, j], 1), 1), axis=0)
    radii = np.full(n, R)

    def bytes_per_bond(b):
        per_bond = (b.j, b.j_bond, b.set_index, b.strength, b.state, b.intact, b.out)
        return sum(a.nbytes for a in per_bond) / b.n_bonds

    uniform = make_bonds(key[:, 0], key[:, 1], radii, SN, ST, 3e3, 1e4, damping_ratio=0.1)
    assert uniform.sets.shape[0] == 1 and uniform.strength.shape == (0, 2)
    assert bytes_per_bond(uniform) <= 144
    sig = rng.weibull(5.0, len(key)) * 3e3
    scattered = make_bonds(key[:, 0], key[:, 1], radii, SN, ST, sig, 1e4, damping_ratio=0.1)
    assert scattered.strength.shape == (len(key), 2)
    assert bytes_per_bond(scattered) <= 144
    np.testing.assert_array_equal(scattered.sigma_tau()[0], sig[np.lexsort((key[:, 1], key[:, 0]))])


def test_time_step_above_the_bond_limit_is_refused():
    """A step above sqrt(m / (S_n A)) (physics §2.4) is refused at set-up with a suggestion
    (a stiff bond, S_n = 1e14 N m-3, so that the bond and not the Rayleigh time limits)."""
    sn = 1e14
    limit = math.sqrt(MASS / (sn * math.pi * R**2))
    with pytest.raises(SimulationError, match="bond springs"):
        dimer(gap=0.1 * R, dt=1.5 * limit, sn=sn)
    dimer(gap=0.1 * R, dt=0.3 * limit, sn=sn)


def test_bonds_elsewhere_leave_other_particles_bitwise_unchanged():
    """A colliding pair evolves bitwise identically whether or not two far-away spheres are
    bonded to each other: the bond pass touches only its own particles."""
    pos = [[0.0, 0.0, 0.0], [2 * R * 0.999, 0.0, 0.0], [0.0, 20 * R, 0.0], [2.1 * R, 20 * R, 0.0]]
    vel = [[0.1, 0.0, 0.0], [-0.1, 0.02, 0.0], [0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]
    kw = dict(time_step=1e-7, gravity=(0, 0, 0), velocities=vel)
    plain = Simulation(pos, [R] * 4, [0] * 4, [material()], **kw)
    bonded = Simulation(pos, [R] * 4, [0] * 4, [material()],
                        bonds=make_bonds([2], [3], [R] * 4, SN, ST, 1e12, 1e12), **kw)  # fmt: skip
    plain.run(500)
    bonded.run(500)
    np.testing.assert_array_equal(bonded.positions[:2], plain.positions[:2])
    np.testing.assert_array_equal(bonded.velocities[:2], plain.velocities[:2])
    assert not np.array_equal(bonded.positions[2:], plain.positions[2:])  # the bond did act


def test_bonded_chain_cantilever_deflects_as_euler_bernoulli():
    """A straight chain of 11 bonded spheres, the first two clamped (10^12 times heavier), a tip
    load P across the chain.  Bond k carries the moment M_k = P d_k (d_k: distance from the bond
    point to the load) and rotates by M_k / k_b, k_b = S_n pi R_B^4 / 4; its shear spring
    S_t pi R_B^2 adds P / k_s.  Tip deflection of the discrete chain:
    delta = P (sum_k d_k^2 / k_b + (N - 2) / k_s).  Euler-Bernoulli for the same beam:
    P L^3 / (3 EI) with EI = k_b s (s: sphere spacing) and L = (N - 2) s."""
    n, s = 11, 2.02 * R  # a small gap: no contact forces join in when the chain bends
    sn, st = 1e12, 1e13  # [N m-3]; shear 10x stiffer so the shear term stays ~1e-4 of bending
    light = material()
    clamp = Material("clamp", RHO * 1e12, light.shear_modulus, light.poisson_ratio, light.interaction)
    pos = np.zeros((n, 3))
    pos[:, 0] = s * np.arange(n)
    species = [1, 1] + [0] * (n - 2)
    bonds = make_bonds(np.arange(n - 1), np.arange(1, n), [R] * n, sn, st, 1e12, 1e12)
    sim = Simulation(pos, [R] * n, species, [light, clamp], time_step=1e-8, gravity=(0, 0, 0),
                     bonds=bonds)  # fmt: skip
    load = 2e-6  # [N]
    sim.external_force[n - 1, 1] = -load
    k_b = sn * math.pi * R**4 / 4
    k_s = st * math.pi * R**2
    d = s * (n - 1) - s * (np.arange(1, n - 1) + 0.5)  # bond k joins spheres k, k+1 (k >= 1)
    discrete = load * ((d**2).sum() / k_b + (n - 2) / k_s)
    length = (n - 2) * s
    euler_bernoulli = load * length**3 / (3 * k_b * s)
    # Undamped, the suddenly loaded chain oscillates about its static shape; the time average
    # over many periods of the first bending mode (2 pi / (3.52 sqrt(EI / (mu L^4))), mu = m / s)
    # is the static deflection to within ~1 / (2 pi x periods) of the amplitude.
    mu = MASS / s
    period = 2 * math.pi / (3.52 * math.sqrt(k_b * s / (mu * length**4)))
    chunk = 50
    samples = []
    for _ in range(int(20 * period / sim.dt) // chunk):
        sim.run(chunk)
        samples.append(-(sim.positions[n - 1, 1] - pos[n - 1, 1]))
    samples = np.array(samples)
    assert samples.max() > 1.5 * discrete  # it did oscillate (the peak of a step response is ~2x)
    tip = samples.mean()
    assert tip == pytest.approx(discrete, rel=0.02)
    assert tip == pytest.approx(euler_bernoulli, rel=0.05)
    assert discrete / length < 1e-2  # small deflection, as both formulas assume
