"""Coulomb friction and rolling resistance of one sphere on a Plane floor under gravity, against
rigid-body mechanics (physics reference §3 and §4).

The sphere (R = 1 mm, soft E = 10 MPa) starts at its static Hertz overlap so that it does not
bounce; e = 0.3 damps what little normal vibration is left, so F_n = m g to < 1e-3 and the
rigid-body results apply up to O(delta/R) ~ 4e-4 (lever arm R - delta/2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.simulation import Simulation
from dem.walls import Plane


def _on_floor(helpers, mat, v0=0.0, omega_y=0.0, gravity=None, dt=1e-5, rolling_model="none"):
    g = np.array([0.0, 0.0, -helpers.G]) if gravity is None else np.asarray(gravity, float)
    r = helpers.RADIUS
    m = helpers.sphere_mass(r)
    es = helpers.e_star(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio)
    d_s = helpers.resting_overlap(m, r, es, g=-g[2])
    sim = Simulation([[0.0, 0.0, r - d_s]], [r], [0], [mat], walls=[Plane("floor", mat)],
                     time_step=dt, gravity=g, velocities=[[v0, 0.0, 0.0]],
                     angular_velocities=[[0.0, omega_y, 0.0]], rolling_model=rolling_model)  # fmt: skip
    return sim, dict(m=m, r=r, e_star=es, d_s=d_s)


def _trace(sim, t_end, every=10):
    """Sample every ``every`` steps: time, x, v_x, omega_y, z."""
    rows = []
    for _ in range(int(round(t_end / sim.dt)) // every):
        sim.run(every)
        rows.append((sim.time, sim.positions[0, 0], sim.velocities[0, 0],
                     sim.angular_velocities[0, 1], sim.positions[0, 2]))  # fmt: skip
    return np.array(rows).T


def _slope(t, y):
    return float(np.polyfit(t, y, 1)[0])


# ------------------------------------------------------------------ Coulomb sliding
def test_sliding_sphere_reaches_rolling_at_five_sevenths(helpers, material):
    """Launched at v0 with no spin: while it slides, friction mu m g decelerates the centre,
    dv/dt = -mu g, and spins it up, I dw/dt = mu m g R (w = +y for motion along +x, contact at
    -R z), i.e. dw/dt = 5 mu g / (2 R).  Slip v - w R ends when v0 - mu g t = (5/2) mu g t:
    t* = 2 v0 / (7 mu g) and v* = (5/7) v0 (angular momentum about the contact point is
    conserved).  Then it rolls on at (5/7) v0 (no rolling resistance).  Tolerance 2 %: the
    sampling (every 1e-4 s vs t* ~ 10 ms) and O(delta/R) lever-arm effects are < 0.5 %.
    """
    mu, v0, g = 0.3, 0.1, helpers.G
    mat = material(restitution=0.3, static_friction=mu)
    sim, p = _on_floor(helpers, mat, v0=v0, dt=5e-6)
    t_star = 2.0 * v0 / (7.0 * mu * g)
    t, x, v, w, z = _trace(sim, 1.6 * t_star, every=10)
    slip = v - w * p["r"]
    sliding = (t > 0.05 * t_star) & (t < 0.9 * t_star)
    assert -_slope(t[sliding], v[sliding]) == pytest.approx(mu * g, rel=0.02)
    assert _slope(t[sliding], w[sliding]) == pytest.approx(2.5 * mu * g / p["r"], rel=0.02)
    k = int(np.argmax(slip < 1e-3 * v0))
    assert slip[k] < 1e-3 * v0, "never stopped slipping"
    assert t[k] == pytest.approx(t_star, rel=0.02)
    assert v[k] == pytest.approx(5.0 / 7.0 * v0, rel=0.02)
    # afterwards: rolling without slip at constant speed
    late = t > 1.1 * t_star
    assert np.abs(slip[late]).max() < 1e-3 * v0
    assert v[late] == pytest.approx(np.full(late.sum(), 5.0 / 7.0 * v0), rel=0.02)
    assert np.ptp(v[late]) < 1e-3 * v0
    # the sphere stayed on the floor at its static overlap
    assert np.abs(z - (p["r"] - p["d_s"])).max() < 0.1 * p["d_s"]


def test_sliding_friction_force_on_floor(helpers, material):
    """While sliding, the floor is pulled along +x by mu m g and pressed by m g (action-reaction)."""
    mu, v0 = 0.3, 0.1
    mat = material(restitution=0.3, static_friction=mu)
    sim, p = _on_floor(helpers, mat, v0=v0, dt=5e-6)
    sim.run(200)
    weight = p["m"] * helpers.G
    f = sim.wall_force("floor")
    assert f[0] == pytest.approx(mu * weight, rel=0.01)
    assert f[2] == pytest.approx(-weight, rel=0.01)
    assert abs(f[1]) < 1e-9 * weight


# ------------------------------------------------------------------ rolling resistance
# Rolling without slip with a resisting moment M (along -w) and the friction force f (along x):
#   m a = f,   I alpha = -f R - M,   a = R alpha  (no slip),   I = (2/5) m R^2
#   => f (1 + m R^2 / I) = -(m R^2 / I) M / R  => f = -M / (1.4 R),   a = -M / (1.4 m R).
# With M = mu_r F_n R* = mu_r m g R (particle-wall R* = R): a = -(5/7) mu_r g, stopping after
# t_s = v0 / a at distance v0^2 / (2 a).  Type C gives the same while its spring is at the
# limit mu_r R |F_n|.  Tolerance 3 % (as specified); the expected errors are O(delta/R) and the
# few-step tangential-spring transient at the start, < 0.1 % measured.
MU_R = 0.1
V0 = 0.05


def _rolling(helpers, material, rolling_model, t_factor=1.3, v0=V0):
    mat = material(restitution=0.3, static_friction=0.5, rolling_friction=MU_R, rolling_damping=0.3)
    sim, p = _on_floor(helpers, mat, v0=v0, omega_y=v0 / helpers.RADIUS, rolling_model=rolling_model)
    a = 5.0 / 7.0 * MU_R * helpers.G
    t_stop = v0 / a
    t, x, v, w, z = _trace(sim, t_factor * t_stop, every=10)
    return sim, p, a, t_stop, (t, x, v, w)


@pytest.mark.parametrize("rolling_model", ["constant_torque", "elastic_plastic"])
def test_rolling_resistance_decelerates_and_stops(helpers, material, rolling_model):
    sim, p, a, t_stop, (t, x, v, w) = _rolling(helpers, material, rolling_model, t_factor=1.5)
    rolling = (t > 0.05 * t_stop) & (t < 0.85 * t_stop)
    assert -_slope(t[rolling], v[rolling]) == pytest.approx(a, rel=0.03)
    # rolls without slip all along
    assert np.abs(v[rolling] - w[rolling] * p["r"]).max() < 1e-3 * V0
    # stops at v0^2 / (2 a) and stays there
    x_stop = V0**2 / (2.0 * a)
    assert x[-1] == pytest.approx(x_stop, rel=0.03)
    stopped = t > 1.3 * t_stop
    assert np.abs(v[stopped]).max() < 1e-3 * V0
    after = t > t_stop
    if rolling_model == "constant_torque":
        # type A: the torque is capped at I_r |w| / dt, so it stops without reversing
        assert np.ptp(x[after]) < 1e-4 * x_stop
    else:
        # type C: the spring holds M = mu_r R m g when the sphere stops; releasing it rocks the
        # sphere back by at most R M / k_r, and the rocking decays (eta_r = 0.3 removes ~86 %
        # of the amplitude per cycle)
        k_n = 2.0 * p["e_star"] * math.sqrt(p["r"] * p["d_s"])
        k_r = 2.25 * k_n * MU_R**2 * p["r"] ** 2
        spring_back = p["r"] * MU_R * p["r"] * p["m"] * helpers.G / k_r
        assert np.abs(x[after] - x[-1]).max() < 2.0 * spring_back
        first = (t > t_stop) & (t < 1.15 * t_stop)
        assert np.abs(v[stopped]).max() < 0.1 * np.abs(v[first]).max()


def test_no_rolling_resistance_keeps_rolling(helpers, material):
    """rolling_model "none": a sphere rolling without slip keeps its speed (the contact point
    does not slide, so neither friction nor tangential damping works on it): loss < 0.5 % over
    the time the type-A sphere needs to stop (measured ~1e-4)."""
    sim, p, a, t_stop, (t, x, v, w) = _rolling(helpers, material, "none")
    assert v[-1] == pytest.approx(V0, rel=5e-3)
    assert v.min() > (1.0 - 5e-3) * V0
    assert x[-1] == pytest.approx(V0 * t[-1], rel=5e-3)


# ------------------------------------------------------------------ on a slope (type C)
# A slope of angle theta is modelled by tilting gravity: g = g (sin theta, 0, -cos theta) on a
# horizontal floor (identical mechanics).  At rest the sphere needs a friction force
# f = m g sin(theta) up the slope, and to keep it from spinning a rolling moment M = f R.
# Type C can supply up to mu_r R m g cos(theta), so it holds for tan(theta) < mu_r (with
# mu_s > tan(theta)).  Then the rolling spring k_r = 2.25 k_n mu_r^2 R^2 (k_n = 2 E* sqrt(R d)
# the tangent normal stiffness) turns by phi = M / k_r and the tangential spring k_t =
# 8 G* sqrt(R d) stretches by f / k_t: the centre creeps down by R phi + f / k_t and stops.
# Above tan(theta) = mu_r the moment is capped and it rolls with a = (5/7) g (sin - mu_r cos);
# with no resistance a = (5/7) g sin(theta).
def _on_slope(helpers, material, theta, rolling_model, t_end=0.05):
    g = helpers.G
    mat = material(restitution=0.3, static_friction=0.5, rolling_friction=MU_R, rolling_damping=0.3)
    grav = (g * math.sin(theta), 0.0, -g * math.cos(theta))
    sim, p = _on_floor(helpers, mat, gravity=grav, rolling_model=rolling_model)
    t, x, v, w, z = _trace(sim, t_end, every=10)
    return sim, p, mat, (t, x, v, w)


def test_type_c_holds_on_gentle_slope(helpers, material):
    theta = 0.5 * math.atan(MU_R)
    sim, p, mat, (t, x, v, w) = _on_slope(helpers, material, theta, "elastic_plastic")
    m, r, d = p["m"], p["r"], p["d_s"]
    k_n = 2.0 * p["e_star"] * math.sqrt(r * d)
    k_r = 2.25 * k_n * MU_R**2 * r**2
    g_star = 1.0 / (2.0 * (2.0 - mat.poisson_ratio) / mat.shear_modulus)
    k_t = 8.0 * g_star * math.sqrt(r * d)
    f = m * helpers.G * math.sin(theta)
    creep = r * f * r / k_r + f / k_t
    late = t > 0.6 * t[-1]
    # at rest (speeds 1e-6 of what the free sphere reaches) at the predicted elastic offset;
    # 10 %: k_n, k_t are evaluated at the nominal static overlap
    v_free = 5.0 / 7.0 * helpers.G * math.sin(theta) * t[-1]
    assert np.abs(v[late]).max() < 1e-4 * v_free
    assert x[-1] == pytest.approx(creep, rel=0.1)
    assert np.ptp(x[late]) < 0.01 * creep


@pytest.mark.parametrize(
    "rolling_model, theta, mu_r",
    [
        ("elastic_plastic", 2.0 * math.atan(MU_R), MU_R),  # steeper than atan(mu_r): rolls
        ("constant_torque", 2.0 * math.atan(MU_R), MU_R),
        ("none", 0.5 * math.atan(MU_R), 0.0),  # no resistance: rolls even on the gentle slope
    ],
)
def test_rolls_down_slope(helpers, material, rolling_model, theta, mu_r):
    """Rolling down with the moment at its limit: a = (5/7) g (sin theta - mu_r cos theta), 3 %."""
    sim, p, mat, (t, x, v, w) = _on_slope(helpers, material, theta, rolling_model)
    a = 5.0 / 7.0 * helpers.G * (math.sin(theta) - mu_r * math.cos(theta))
    sel = t > 0.2 * t[-1]
    assert _slope(t[sel], v[sel]) == pytest.approx(a, rel=0.03)
    assert np.abs(v[sel] - w[sel] * p["r"]).max() < 1e-3 * v[-1]  # no slip (mu_s > tan theta)
