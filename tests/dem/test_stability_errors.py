"""Set-up and run-time safety checks of :class:`dem.simulation.Simulation` (physics reference §6.1).

(a) a time step above the Rayleigh time is refused at construction, with a usable suggestion;
(b) a stiff EEPA contact (lambda_p = 0.9, unloading stiffness k2 = 10 k1) whose tangent stiffness
    grows with the overlap under a punch stops the run once omega dt passes the limit, naming
    the step, the particle and a time step that then does run stably;
(c) a non-finite velocity stops the run at the next check, naming the particle;
(d) an excessive overlap stops the run with the overlap message.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from dem.materials import Interaction, Material
from dem.simulation import Simulation, SimulationError
from dem.walls import Plane, Prescribed, Punch

R = 1e-3  # [m]
RHO, E, NU = 1500.0, 1e7, 0.3


def _material(**kw):
    return Material.from_youngs("p", RHO, E, NU, interaction=Interaction(**kw))


def _number(pattern, text):
    m = re.search(pattern, text)
    assert m, f"no match for {pattern!r} in: {text}"
    return float(m.group(1))


# ------------------------------------------------------------------ (a) Rayleigh time
def test_time_step_above_rayleigh_refused_with_suggestion():
    """dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766) = 67 us for these spheres; 100 us is
    refused at construction and the message carries a step that is accepted and runs."""
    g = E / (2 * (1 + NU))
    t_r = math.pi * R * math.sqrt(RHO / g) / (0.1631 * NU + 0.8766)
    assert t_r == pytest.approx(6.703e-5, rel=1e-3)
    mat = _material(restitution=0.5)
    pos = [[0.0, 0.0, R], [3 * R, 0.0, R]]
    with pytest.raises(SimulationError) as err:
        Simulation(pos, [R, R], [0, 0], [mat], walls=[Plane("floor", mat)], time_step=1.5 * t_r)
    msg = str(err.value)
    assert "Rayleigh" in msg
    suggested = _number(r"use at most ([0-9.eE+-]+) s", msg)
    assert 0.05 * t_r <= suggested <= 0.4 * t_r  # EDEM's 10-40 % band, the engine says 20 %
    sim = Simulation(pos, [R, R], [0, 0], [mat], walls=[Plane("floor", mat)], time_step=suggested)
    sim.run(200)
    assert np.isfinite(sim.positions).all()


# ------------------------------------------------------------------ (b) stiffening EEPA contact
LAM = 0.9
V_PUNCH = 0.01  # [m s-1]
GAP = 0.01e-3  # [m] punch face above the loaded sphere at the start
DELTA_END = 1.5e-4  # [m] final overlap at each of the two walls (15 % of R)


def _eepa_press(time_step, max_stability_number=0.8):
    """Sphere 1 between the floor and a flat punch that descends at 10 mm/s and stops when each
    contact overlaps by 15 % of R; spheres 0 and 2 lie beside the punch, untouched.

    EEPA tangent stiffness on unloading n k2 delta^(n-1), k2 = k1 / (1 - lambda_p) = 10 k1,
    grows as delta^(1/2), so omega dt grows as delta^(1/4): 2e-5 s (30 % of the Rayleigh time,
    accepted at set-up) passes omega dt = 0.8 at delta ~ 1e-5 m, long before the end.  The
    step suggested then (omega dt = 0.3) reaches only 0.3 (15)^(1/4) ~ 0.6 at delta = 1.5e-4.
    """
    mat = _material(restitution=0.5, static_friction=0.3, plasticity_ratio=LAM)
    travel = GAP + 2 * DELTA_END
    motion = Prescribed([(0.0, (0.0, 0.0, -V_PUNCH)), (travel / V_PUNCH, (0.0, 0.0, 0.0))])
    punch = Punch("punch", mat, diameter=2 * R, face_z=2 * R + GAP, facing="down", motion=motion)
    pos = [[4 * R, 0.0, R], [0.0, 0.0, R], [-4 * R, 0.0, R]]
    return Simulation(pos, [R] * 3, [0] * 3, [mat], walls=[Plane("floor", mat), punch], time_step=time_step,
                      gravity=(0.0, 0.0, 0.0), normal_model="eepa",
                      max_stability_number=max_stability_number)  # fmt: skip


def test_stiffening_eepa_contact_stops_with_suggested_step_that_works():
    dt = 2e-5
    sim = _eepa_press(dt)  # fine at set-up: no contact, impact speed 10 mm/s
    n_total = int(round((GAP + 2 * DELTA_END) / V_PUNCH / dt)) + 500
    with pytest.raises(SimulationError) as err:
        sim.run(n_total)
    msg = str(err.value)
    step = int(_number(r"step (\d+)", msg))
    assert step == sim.step
    assert step % sim.check_interval == 0 and step >= 2 * sim.check_interval  # passed earlier checks
    assert re.search(r"particle 1\b", msg), msg
    delta = R - sim.positions[1, 2]
    assert 0.0 < delta < 0.1 * DELTA_END  # stopped early in the loading, not by the overlap guard
    suggested = _number(r"suggested time_step <= ([0-9.eE+-]+) s", msg)
    assert suggested < 0.5 * dt

    # the suggested step completes the whole loading and a rest, and ends in static equilibrium
    ok = _eepa_press(suggested)
    n = int(round((GAP + 2 * DELTA_END) / V_PUNCH / suggested)) + 2000
    ok.run(n)
    assert ok.stability_number <= ok.max_stability_number
    f_punch, f_floor = ok.wall_force("punch")[2], -ok.wall_force("floor")[2]
    assert f_punch > 0.1 and f_floor == pytest.approx(f_punch, rel=1e-6)
    assert R - ok.positions[1, 2] == pytest.approx(DELTA_END, rel=0.01)
    assert ok.kinetic_energy() < 1e-15


def test_stiffening_eepa_contact_unguarded_step_really_is_unstable():
    """Evidence that the guard is needed: with the check switched off, 2e-5 s loads the sphere
    calmly (KE ~ 1e-10 J) but once the punch stops the k2 branch is unstable and the energy
    grows by orders of magnitude (measured ~3e-6 J) instead of decaying (the stable run ends
    with KE < 1e-30 J), or the run dies on another guard."""
    dt = 2e-5
    sim = _eepa_press(dt, max_stability_number=math.inf)
    stop = int(round((GAP + 2 * DELTA_END) / V_PUNCH / dt))
    ke_load, ke_rest = [], []
    try:
        for _ in range(30):
            sim.run(100)
            (ke_load if sim.step <= stop else ke_rest).append(sim.kinetic_energy())
    except SimulationError:
        return
    assert max(ke_rest) > 100 * max(ke_load)


# ------------------------------------------------------------------ (c) non-finite state
def _free_spheres(**kw):
    """Four spheres far apart (no contact, no common neighbour-list entry), gravity 0."""
    mat = _material(restitution=0.5)
    pos = [[0.0, 0.0, 0.0], [10 * R, 0.0, 0.0], [0.0, 10 * R, 0.0], [0.0, 0.0, 10 * R]]
    vel = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01], [0.01, 0.01, 0.0]]
    return Simulation(pos, [R] * 4, [0] * 4, [mat], time_step=1e-6, gravity=(0.0, 0.0, 0.0),
                      velocities=vel, **kw)  # fmt: skip


def test_nan_velocity_stops_at_next_check_naming_the_particle():
    sim = _free_spheres(check_interval=50)
    sim.run(20)
    sim.velocities[2, 1] = np.nan
    with pytest.raises(SimulationError) as err:
        sim.run(200)
    msg = str(err.value)
    assert sim.step == 50
    assert int(_number(r"step (\d+)", msg)) == 50
    assert re.search(r"particle 2\b", msg), msg
    assert not np.isfinite(sim.positions[2]).all()
    assert np.isfinite(sim.positions[[0, 1, 3]]).all()


def test_nan_velocity_before_a_neighbour_rebuild_is_a_simulation_error():
    """The same when another particle triggers a neighbour-list rebuild before the next check:
    sphere 0 moves at 20 m/s and crosses skin / 2 = 0.25 mm within ~13 steps, so the list is
    rebuilt while sphere 2 already has a NaN position.  The run must still stop with
    SimulationError naming sphere 2 (callers such as ``tabletdem run`` catch that type only),
    not with another exception from the rebuild."""
    sim = _free_spheres(check_interval=100)
    sim.velocities[0] = [20.0, 0.0, 0.0]
    sim.run(10)
    builds = sim.nl.builds
    sim.velocities[2, 1] = np.nan
    with pytest.raises(SimulationError) as err:
        sim.run(200)
    assert re.search(r"particle 2\b", str(err.value)), str(err.value)
    assert sim.nl.builds >= builds  # (the rebuild is what is being exercised)


def test_nan_does_not_spread_to_a_listed_neighbour_before_the_check():
    """Sphere 1 gets a NaN velocity; sphere 0 is 0.2 R away (in the neighbour list, not in
    contact).  A NaN distance must not count as a contact: at the next check sphere 0 is still
    finite and the message names sphere 1, the one that went bad, not the lowest index reached
    by the NaN."""
    mat = _material(restitution=0.5)
    pos = [[0.0, 0.0, 0.0], [2.2 * R, 0.0, 0.0], [10 * R, 0.0, 0.0]]
    sim = Simulation(pos, [R] * 3, [0] * 3, [mat], time_step=1e-6, gravity=(0.0, 0.0, 0.0))
    assert sim.nl.n_pairs == 1  # (0, 1) is listed
    sim.run(20)
    sim.velocities[1, 0] = np.nan
    with pytest.raises(SimulationError) as err:
        sim.run(100)
    assert np.isfinite(sim.positions[0]).all() and np.isfinite(sim.velocities[0]).all()
    assert re.search(r"particle 1\b", str(err.value)), str(err.value)


# ------------------------------------------------------------------ (d) excessive overlap
def test_excessive_overlap_stops_with_overlap_message():
    """Two spheres placed overlapping by 50 % of the radius (check_time_step=False lets the
    set-up through): the first check stops the run, the overlap is reported as a fraction of the
    radius together with the limit."""
    mat = _material(restitution=0.5)
    pos = [[0.0, 0.0, 0.0], [1.5 * R, 0.0, 0.0]]
    sim = Simulation(pos, [R, R], [0, 0], [mat], time_step=1e-7, gravity=(0.0, 0.0, 0.0),
                     check_time_step=False, max_overlap_fraction=0.3)  # fmt: skip
    with pytest.raises(SimulationError) as err:
        sim.run(10)
    msg = str(err.value)
    assert "overlap" in msg
    assert sim.step == 10  # the check at the end of the call
    frac = _number(r"overlaps another particle by ([0-9.]+)\s*%", msg)
    assert frac == pytest.approx(50.0, abs=0.5)
    assert re.search(r"limit 30\s*%", msg), msg
    assert re.search(r"particle [01]\b", msg), msg


def test_excessive_wall_overlap_names_the_particle():
    """The same against a wall: sphere 1 of three sits 50 % of its radius inside the floor; the
    message names the wall as the partner and gives the sphere's position."""
    mat = _material(restitution=0.5)
    pos = [[0.0, 0.0, 2 * R], [5 * R, 0.0, 0.5 * R], [-5 * R, 0.0, 2 * R]]
    sim = Simulation(pos, [R] * 3, [0] * 3, [mat], walls=[Plane("floor", mat)], time_step=1e-7,
                     gravity=(0.0, 0.0, 0.0), check_time_step=False)  # fmt: skip
    with pytest.raises(SimulationError) as err:
        sim.run(5)
    msg = str(err.value)
    assert re.search(r"particle 1\b", msg), msg
    assert _number(r"overlaps a wall by ([0-9.]+)\s*%", msg) == pytest.approx(50.0, abs=0.5)
    assert _number(r"at \([-0-9.e+]+, [-0-9.e+]+, ([-0-9.e+]+)\) m", msg) == pytest.approx(0.5 * R, rel=1e-3)


# ------------------------------------------------------------------ (e) EEPA unloading at set-up
def _hertz_time(v0):
    """Closed-form Hertz contact time of two equal spheres (physics §4.1), independent of dem."""
    m = RHO * 4.0 / 3.0 * math.pi * R**3
    e_eff = 1.0 / (2 * (1 - NU**2) / E)
    return 2.868 * ((m / 2) ** 2 / ((R / 2) * e_eff**2 * v0)) ** 0.2


@pytest.mark.parametrize("lam, refused", [(0.0, False), (0.9, True)])
def test_eepa_unloading_stiffness_checked_at_set_up(lam, refused):
    """EEPA unloads on k2 = k1 / (1 - lambda_p): with lambda_p = 0.9 its contact is sqrt(10)
    ~ 3.2x faster than a Hertz impact, so a step of t_c / 6 (fine for Hertz: >= 5 steps) leaves
    t_c sqrt(0.1) / (t_c / 6) ~ 1.9 steps for unloading and must be refused before running."""
    v = 2.0  # [m s-1] each, head-on: impact speed 2 v
    dt = _hertz_time(2 * v) / 6.0
    mat = _material(restitution=0.5, static_friction=0.3, plasticity_ratio=lam)
    pos = [[0.0, 0.0, 0.0], [2.5 * R, 0.0, 0.0]]
    vel = [[v, 0.0, 0.0], [-v, 0.0, 0.0]]
    t_r = math.pi * R * math.sqrt(RHO / mat.shear_modulus) / (0.1631 * NU + 0.8766)
    assert dt < 0.4 * t_r  # the Rayleigh rule alone accepts this step
    kw = dict(time_step=dt, gravity=(0.0, 0.0, 0.0), normal_model="eepa", velocities=vel)
    if refused:
        with pytest.raises(SimulationError, match="EEPA unloading") as err:
            Simulation(pos, [R, R], [0, 0], [mat], **kw)
        suggested = _number(r"use at most ([0-9.eE+-]+) s", str(err.value))
        assert suggested < dt
        Simulation(pos, [R, R], [0, 0], [mat], **{**kw, "time_step": suggested})
    else:
        Simulation(pos, [R, R], [0, 0], [mat], **kw)
