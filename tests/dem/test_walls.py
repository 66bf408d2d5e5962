"""Analytic walls (``dem.walls``): flat and concave punches, the die, prescribed and servo motion.

Analytic checks of the sphere-wall geometry (Hertz static overlaps, the concave cup of a convex
tablet punch, the die's inner wall and its height range), exact kinematics of prescribed wall
motion, and two small die-compaction runs: a force-controlled (servo) upper punch and the axial
force balance upper punch = floor + die-wall friction (physics reference §6.2 (i)).

Particle-wall contacts use R* = R (the wall is locally flat) and m* = m (physics §0).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from dem.generators import lattice_in_cylinder
from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.walls import Cylinder, Plane, Prescribed, Punch, Servo


def hertz_wall_force(es, radius, delta):
    """Hertz force of a sphere on a locally flat wall, F = (4/3) E* sqrt(R) delta^(3/2) [N]."""
    return (4.0 / 3.0) * es * math.sqrt(radius) * delta**1.5


def hertz_wall_overlap(es, radius, force):
    """Inverse of :func:`hertz_wall_force`: the static overlap under ``force`` [m]."""
    return (force / ((4.0 / 3.0) * es * math.sqrt(radius))) ** (2.0 / 3.0)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


# ------------------------------------------------------------------ flat punch
def test_flat_punch_presses_resting_sphere_static_hertz_overlaps(helpers):
    """A sphere squeezed between the floor and a fixed flat upper punch under gravity.

    The punch face is placed so that the static overlaps are delta_p = 2 um at the punch and
    delta_f at the floor, with F_p = k delta_p^1.5 and F_f = F_p + m g (k = (4/3) E* sqrt R, R* = R
    for a wall).  The punch load is only ~10 m g, so forgetting gravity or mixing up the two
    contacts changes an overlap by ~6 %.  The sphere starts 1 um off its equilibrium height and
    e = 0.3 damps the vibration (decay time ~0.1 ms << 20 ms run), after which the velocity is
    ~1e-15 m/s and both overlaps match Hertz for the measured loads to ~1e-12 (1 % required).
    """
    mat = helpers.make_material(restitution=0.3)
    r = helpers.RADIUS
    m = helpers.sphere_mass(r)
    es = helpers.e_star(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio)
    d_p = 0.002 * r
    f_p = hertz_wall_force(es, r, d_p)
    d_f = hertz_wall_overlap(es, r, f_p + m * helpers.G)
    face = 2.0 * r - d_p - d_f
    walls = [Plane("floor", mat), Punch("punch", mat, diameter=4e-3, face_z=face, facing="down")]
    sim = Simulation([[0.0, 0.0, r - d_f + 0.5 * d_p]], [r], [0], [mat], walls=walls, time_step=1e-5)
    sim.run(2000)
    z = sim.positions[0, 2]
    load_p = sim.wall_force("punch")
    load_f = sim.wall_force("floor")
    assert abs(sim.velocities[0, 2]) < 1e-9
    # the particles push the punch up and the floor down, nothing sideways
    assert load_p[2] > 0.0 and load_f[2] < 0.0
    assert np.abs(load_p[:2]).max() == 0.0 and np.abs(load_f[:2]).max() == 0.0
    # static balance of the sphere: floor load = punch load + weight
    assert -load_f[2] == pytest.approx(load_p[2] + m * helpers.G, rel=1e-6)
    # each overlap is the Hertz static overlap of the load on that wall (R* = R)
    assert (face - z > 0) and (r - (face - z)) / hertz_wall_overlap(es, r, load_p[2]) == pytest.approx(
        1.0, rel=0.01
    )
    assert (r - z) / hertz_wall_overlap(es, r, -load_f[2]) == pytest.approx(1.0, rel=0.01)
    # and the equilibrium is the one the punch position was chosen for
    assert r - z == pytest.approx(d_f, rel=0.01)
    assert load_p[2] == pytest.approx(f_p, rel=0.01)


# ------------------------------------------------------------------ concave cup punch
# The source study's convex tablet: 2 mm diameter, 2.6 mm cup radius, so h = 0.2 mm exactly.
CUP_D, CUP_RC = 2e-3, 2.6e-3


def test_cup_depth_of_the_source_tablet(helpers):
    mat = helpers.make_material()
    a = 0.5 * CUP_D
    h = CUP_RC - math.sqrt(CUP_RC**2 - a * a)
    assert h == pytest.approx(0.2e-3, rel=1e-12)
    punch = Punch("p", mat, diameter=CUP_D, cup_radius=CUP_RC)
    assert punch.cup_depth == pytest.approx(h, rel=1e-12)
    assert Punch("flat", mat, diameter=CUP_D).cup_depth == 0.0
    # the packed geometry carries facing, a, Rc and h (layout of dem.walls)
    _, geom = punch.packed()
    assert geom[:4] == pytest.approx([-1.0, a, CUP_RC, h], rel=1e-12)
    with pytest.raises(ValueError):
        Punch("bad", mat, diameter=CUP_D, cup_radius=0.9 * a).packed()


def _cup_setup(helpers, facing, polar_deg, delta0, azimuth_deg=30.0, r=0.1e-3):
    """A sphere of radius r whose centre lies on the ray from the cup centre at polar angle
    ``polar_deg`` from the punch axis (towards the cup apex), at distance Rc - r + delta0 from
    the centre: overlap delta0 with the cup's sphere.  Gravity 0, e = 1 (no damping), one step
    of 1e-9 s so that the load is evaluated by a normal step (the sphere moves by < 1e-15 m)."""
    mat = helpers.make_material(restitution=1.0)
    s = -1.0 if facing == "down" else 1.0
    face_z, cx, cy = 1e-3, 0.3e-3, -0.2e-3
    h = CUP_RC - math.sqrt(CUP_RC**2 - (0.5 * CUP_D) ** 2)
    centre = np.array([cx, cy, face_z + s * (CUP_RC - h)])
    th, ph = math.radians(polar_deg), math.radians(azimuth_deg)
    # unit vector from the centre towards the cup surface: -s along the axis at polar angle 0
    u = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), -s * math.cos(th)])
    pos = centre + (CUP_RC - r + delta0) * u
    punch = Punch("cup", mat, diameter=CUP_D, face_z=face_z, facing=facing, cup_radius=CUP_RC,
                  center=(cx, cy))  # fmt: skip
    sim = Simulation([pos], [r], [0], [mat], walls=[punch], time_step=1e-9, gravity=(0.0, 0.0, 0.0))
    sim.run(1)
    es = helpers.e_star(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio)
    return sim, centre, es, r


@pytest.mark.parametrize("facing", ["down", "up"])
def test_cup_on_axis_overlap_and_hertz_force(helpers, facing):
    """On the axis just inside the apex: overlap = r - (Rc - d), d = distance to the cup centre
    at face_z + s (Rc - h).  The concave wall is treated as locally flat (R* = r, as LIGGGHTS'
    primitive walls do): the conforming-contact R* = r Rc / (Rc - r) is NOT used, so
    the force is (4/3) E* sqrt(r) delta^1.5 (the conforming value would be 2 % larger here)."""
    sim, centre, es, r = _cup_setup(helpers, facing, 0.0, 1e-6)
    x = sim.positions[0]
    d = float(np.linalg.norm(x - centre))
    delta = r - (CUP_RC - d)
    assert delta == pytest.approx(1e-6, rel=1e-6)
    load = sim.wall_force("cup")
    # the particle pushes the punch away from the cup centre, along the line through it
    np.testing.assert_allclose(unit(load), unit(x - centre), atol=1e-12)
    assert np.linalg.norm(load) == pytest.approx(hertz_wall_force(es, r, delta), rel=1e-9)
    # on the axis that is straight into the punch: +z for the upper punch, -z for the lower one
    assert np.sign(load[2]) == (1.0 if facing == "down" else -1.0)


@pytest.mark.parametrize("facing", ["down", "up"])
def test_cup_off_axis_force_points_through_cup_centre(helpers, facing):
    """Off the axis (polar angle 15 deg < rim angle asin(a / Rc) = 22.6 deg) the normal is radial
    about the cup centre, not the punch axis: the load is along centre -> sphere."""
    sim, centre, es, r = _cup_setup(helpers, facing, 15.0, 2e-6, azimuth_deg=130.0)
    x = sim.positions[0]
    delta = r - (CUP_RC - float(np.linalg.norm(x - centre)))
    load = sim.wall_force("cup")
    np.testing.assert_allclose(unit(load), unit(x - centre), atol=1e-12)
    assert np.linalg.norm(load) == pytest.approx(hertz_wall_force(es, r, delta), rel=1e-9)
    # a flat-face normal would be purely axial: this one has a clear radial part
    assert np.hypot(load[0], load[1]) > 0.2 * np.linalg.norm(load)
    assert np.abs(sim.force[0] + load).max() < 1e-12 * np.linalg.norm(load)


@pytest.mark.parametrize("facing", ["down", "up"])
def test_cup_no_force_beyond_face_radius(helpers, facing):
    """A sphere overlapping the cup's sphere continued beyond the rim (polar angle 35 deg, its
    surface point at Rc sin 35 = 1.49 mm > a = 1 mm) does not touch the punch, and neither does a
    sphere beside the rim at the face height."""
    sim, _, _, _ = _cup_setup(helpers, facing, 35.0, 5e-6)
    assert np.all(sim.wall_force("cup") == 0.0)
    assert np.all(sim.force[0] == 0.0)
    mat = helpers.make_material(restitution=1.0)
    r = 0.1e-3
    punch = Punch("cup", mat, diameter=CUP_D, face_z=0.0, facing=facing, cup_radius=CUP_RC)
    s = -1.0 if facing == "down" else 1.0
    beside = [0.5 * CUP_D + 0.5 * r, 0.0, s * 0.5 * r]  # centre outside the face, sphere across the rim plane
    sim = Simulation([beside], [r], [0], [mat], walls=[punch], time_step=1e-9, gravity=(0.0, 0.0, 0.0))
    sim.run(1)
    assert np.all(sim.wall_force("cup") == 0.0)


# ------------------------------------------------------------------ die (cylinder)
DIE_R = 3e-3
DIE_CENTRE = (0.2e-3, -0.1e-3)
DIE_Z = (0.0, 2.5e-3)


def _die_shot(helpers, e_in, z_centre, v0=0.1, phi_deg=30.0, start=None):
    """Sphere at height z_centre moving radially outward (azimuth phi) towards the die wall,
    5 steps from contact (or with its centre at ``start`` from the axis), gravity 0, t_c / 400
    per step."""
    mat = helpers.make_material(restitution=e_in)
    r = helpers.RADIUS
    m = helpers.sphere_mass(r)
    es = helpers.e_star(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio)
    tc = helpers.hertz_tc(m, r, es, v0)
    dt = tc / 400
    phi = math.radians(phi_deg)
    u = np.array([math.cos(phi), math.sin(phi), 0.0])
    axis = np.array([DIE_CENTRE[0], DIE_CENTRE[1], z_centre])
    pos = axis + (DIE_R - r - 5 * dt * v0 if start is None else start) * u
    die = Cylinder("die", mat, radius=DIE_R, center=DIE_CENTRE, z_min=DIE_Z[0], z_max=DIE_Z[1])
    sim = Simulation([pos], [r], [0], [mat], walls=[die], time_step=dt, gravity=(0.0, 0.0, 0.0),
                     velocities=[v0 * u])  # fmt: skip
    return sim, u, tc, dt, v0


@pytest.mark.parametrize("e_in", [0.5, 0.9])
def test_die_wall_rebound_radial_force_and_restitution(helpers, e_in):
    """Radial impact on the inner die wall: the rebound speed is e v0 (2 %, the Hertz-Tsuji
    mapping is accurate to < 0.5 % at t_c / 400, as for a Plane in test_hertz), the load on
    the die is radial at every sampled step (outward except at the very end of the contact,
    where the damped Hertz force is slightly tensile, as the engine keeps it until the overlap
    vanishes: see test_hertz) and it vanishes after the rebound."""
    sim, u, tc, dt, v0 = _die_shot(helpers, e_in, 1e-3)
    loads = []
    for _ in range(int(3.0 * tc / dt) // 20):
        sim.run(20)
        loads.append(sim.wall_force("die"))
    loads = np.array(loads)
    mag = np.linalg.norm(loads, axis=1)
    on = mag > 0.0
    assert on.sum() >= 10, "the sphere never touched the die"
    # radial: parallel to u, no z or tangential part; outward while it is large
    assert np.all(loads[on] @ u > -0.2 * mag.max())
    assert loads[np.argmax(mag)] @ u > 0.0
    assert np.abs(np.cross(loads[on], u)).max() < 1e-12 * mag.max()
    assert mag[-1] == 0.0
    v = sim.velocities[0]
    assert v @ u < 0.0
    assert -(v @ u) / v0 == pytest.approx(e_in, rel=0.02)
    assert np.abs(np.cross(v, u)).max() < 1e-12 * v0


@pytest.mark.parametrize("z_centre", [DIE_Z[1] + 1.5e-3, DIE_Z[0] - 1.5e-3])
def test_die_height_range(helpers, z_centre):
    """A sphere wholly above z_max or below z_min moves through the die radius: started where it
    would overlap the die by 40 % of its radius and moving outward, it feels nothing."""
    sim, u, tc, dt, v0 = _die_shot(helpers, 0.5, z_centre, start=DIE_R - 0.6 * helpers.RADIUS)
    axis = np.array([DIE_CENTRE[0], DIE_CENTRE[1], z_centre])
    for _ in range(10):
        sim.run(100)
        assert np.all(sim.wall_force("die") == 0.0)
    x = sim.positions[0] - axis
    assert np.hypot(x[0], x[1]) > DIE_R - 0.6 * helpers.RADIUS + 900 * dt * v0
    np.testing.assert_array_equal(sim.velocities[0], v0 * u)


def test_die_height_range_inside_just_below_z_max(helpers):
    """Just inside the range (centre 0.1 mm below z_max) the sphere does bounce."""
    sim, u, tc, dt, v0 = _die_shot(helpers, 0.5, DIE_Z[1] - 0.1e-3)
    sim.run(int(3.0 * tc / dt))
    assert sim.velocities[0] @ u / v0 == pytest.approx(-0.5, rel=0.02)


# ------------------------------------------------------------------ prescribed motion
PRESCRIBED_DT, PRESCRIBED_T1 = 1e-6, 1.5e-3  # t1 = 1500 steps
V1, V2 = (0.0, 0.0, -0.02), (0.0, 0.0, 0.013)  # upper punch
W1, W2 = (0.004, -0.002, 0.01), (-0.003, 0.001, 0.0)  # a Plane moving in 3-D
PUNCH_Z0 = 5e-3
PLATE_P0 = np.array([1e-3, 2e-3, -4e-3])


def _prescribed_sim(helpers):
    """A Punch and a Plane with two-segment prescribed motion (the Plane's segments listed out of
    order on purpose); one particle far from both, gravity 0."""
    mat = helpers.make_material()
    t1 = PRESCRIBED_T1
    walls = [
        Punch("upper", mat, diameter=2e-3, face_z=PUNCH_Z0, motion=Prescribed([(0.0, V1), (t1, V2)])),
        Plane("plate", mat, point=tuple(PLATE_P0), normal=(0.0, 0.0, 1.0),
              motion=Prescribed([(t1, W2), (0.0, W1)])),  # fmt: skip
    ]
    return Simulation([[0.0, 0.0, 0.0]], [1e-4], [0], [mat], walls=walls, time_step=PRESCRIBED_DT,
                      gravity=(0.0, 0.0, 0.0))  # fmt: skip


def test_prescribed_segments_exact_position(helpers):
    """Piecewise-constant velocity: v1 from t = 0, v2 from t1 = 1.5 ms = 1500 steps of 1 us.

    The wall takes the velocity of the segment in force at the start of each step (a segment
    starting at t1 governs the steps that start at t >= t1), so with t1 on a step boundary the
    position after T = 3000 steps is exactly x0 + v1 t1 + v2 (T - t1), up to the rounding of
    3000 additions (~1e-13 relative; 1e-12 required).  Applying v1 for one step too many (a
    segment start compared against a time accumulated with rounding error, t = 1500 x 1e-6
    summed = 1.4999999999999731e-3 < t1) shifts the punch by (v2 - v1) dt = 33 nm, 7e-6
    relative.  No particle touches either wall.
    """
    sim = _prescribed_sim(helpers)
    n_steps = 3000
    sim.run(n_steps)
    T, t1 = n_steps * PRESCRIBED_DT, PRESCRIBED_T1
    assert sim.step == n_steps
    assert sim.time == pytest.approx(T, rel=1e-12)
    expect = np.array([0.0, 0.0, PUNCH_Z0]) + np.asarray(V1) * t1 + np.asarray(V2) * (T - t1)
    np.testing.assert_allclose(sim.wall_position("upper"), expect, rtol=1e-12, atol=1e-12 * PUNCH_Z0)
    expect = PLATE_P0 + np.asarray(W1) * t1 + np.asarray(W2) * (T - t1)
    np.testing.assert_allclose(sim.wall_position("plate"), expect, rtol=1e-12, atol=1e-12 * 4e-3)
    assert np.all(sim.wall_force("upper") == 0.0) and np.all(sim.wall_force("plate") == 0.0)


def test_prescribed_wall_velocity_reports_current_segment(helpers):
    """sim.wall_velocity is the velocity of the step just taken: v1 up to t1, v2 from the step
    [t1, t1 + dt] on (checked after 1000, 1501 and 3000 steps)."""
    sim = _prescribed_sim(helpers)
    sim.run(1000)
    np.testing.assert_array_equal(sim.wall_velocity("upper"), V1)
    np.testing.assert_array_equal(sim.wall_velocity("plate"), W1)
    sim.run(501)  # the 1501st step runs from t = 1.5 ms to 1.501 ms: second segment
    np.testing.assert_array_equal(sim.wall_velocity("upper"), V2)
    np.testing.assert_array_equal(sim.wall_velocity("plate"), W2)
    sim.run(1499)
    np.testing.assert_array_equal(sim.wall_velocity("upper"), V2)
    np.testing.assert_array_equal(sim.wall_velocity("plate"), W2)


def test_prescribed_segment_start_between_steps(helpers):
    """Off the step grid (t1 = 1500.3 dt) the switch happens at a step boundary next to t1
    (which one is not specified), so after 3000 steps the punch is within |v2 - v1| dt of the
    continuous-time position z0 + v1 t1 + v2 (T - t1)."""
    mat = helpers.make_material()
    dt = PRESCRIBED_DT
    t1 = 1500.3 * dt
    walls = [Punch("upper", mat, diameter=2e-3, face_z=PUNCH_Z0,
                   motion=Prescribed([(0.0, V1), (t1, V2)]))]  # fmt: skip
    sim = Simulation([[0.0, 0.0, 0.0]], [1e-4], [0], [mat], walls=walls, time_step=dt,
                     gravity=(0.0, 0.0, 0.0))  # fmt: skip
    sim.run(3000)
    expect = PUNCH_Z0 + V1[2] * t1 + V2[2] * (3000 * dt - t1)
    assert abs(sim.wall_position("upper")[2] - expect) <= abs(V2[2] - V1[2]) * dt * (1 + 1e-9)


def test_prescribed_records_follow_the_wall(helpers):
    """Records hold the wall's position and the velocity of the step just taken."""
    mat = helpers.make_material()
    dt = 1e-6
    walls = [Punch("upper", mat, diameter=2e-3, face_z=5e-3,
                   motion=Prescribed([(0.0, (0.0, 0.0, -0.01)), (0.5e-3, (0.0, 0.0, 0.0))]))]  # fmt: skip
    sim = Simulation([[0.0, 0.0, 0.0]], [1e-4], [0], [mat], walls=walls, time_step=dt,
                     gravity=(0.0, 0.0, 0.0))  # fmt: skip
    sim.run(1000, record_every=100)
    rec = sim.history()
    assert rec["wall_position"].shape == (11, 1, 3)
    k = np.arange(11) * 100
    z = 5e-3 - 0.01 * dt * np.minimum(k, 500)
    np.testing.assert_allclose(rec["wall_position"][:, 0, 2], z, rtol=1e-12)
    np.testing.assert_allclose(rec["time"], k * dt, rtol=1e-12, atol=1e-18)
    assert np.all(rec["wall_velocity"][1:6, 0, 2] == -0.01)
    assert np.all(rec["wall_velocity"][6:, 0, 2] == 0.0)


# ------------------------------------------------------------------ small die compaction
# 40 spheres (r = 0.9-1 mm, soft E = 10 MPa) in a die of radius 4.3 mm on a floor Plane, under
# gravity, with an upper punch covering the die: about three layers.  mu = 0.3 between
# particles and 0.5 against the die (so the die wall carries a clear share of the punch load),
# e = 0.3.  With these proportions the settled bed is calm (KE ~1e-11 J after 90 ms for seeds
# 1-8) and compaction to 0.05 N takes 2-3k steps; a narrower die (3.6 mm) arches and collapses
# repeatedly, which makes any load-controlled check depend on the seed.
#
# Time step 1e-5 s = 17 % of the Rayleigh time (EDEM's 20 % for dense packings).  Measured on
# the 3.6 mm die at 2e-5 s (33 %, accepted at set-up): once the engine's estimate of omega dt
# passes ~0.75 (its limit is 0.8) the loaded bed chatters at the Nyquist frequency (the die-wall
# friction flips sign every step with +-30-40 % of the punch load) and the servo does not settle;
# at 1.5e-5 s (omega dt 0.52) and 1e-5 s it is quiet.
BED_DT = 1e-5
BED_R, BED_DIE = 1e-3, 4.3e-3


@pytest.fixture(scope="module")
def relaxed_bed():
    """The bed after 0.09 s of settling under gravity, the punch fixed 0.1 mm above the initial
    lattice.  Tests take a deep copy."""
    mat = Material.from_youngs("p", 1500.0, 1e7, 0.3,
                               interaction=Interaction(restitution=0.3, static_friction=0.3))  # fmt: skip
    die_it = Interaction(restitution=0.3, static_friction=0.5)
    rng = np.random.default_rng(3)
    pos, radii = lattice_in_cylinder(rng, 40, 0.9 * BED_R, BED_R, BED_DIE, 0.0, arrangement="fcc",
                                     spacing_factor=1.02, jitter=0.01)  # fmt: skip
    top = float((pos[:, 2] + radii).max())
    walls = [
        Plane("floor", mat),
        Cylinder("die", mat, interactions={"*": die_it}, radius=BED_DIE, z_min=-1e-3, z_max=0.03),
        Punch("punch", mat, diameter=2 * BED_DIE, face_z=top + 0.1e-3, facing="down"),
    ]
    sim = Simulation(pos, radii, np.zeros(len(pos), int), [mat], walls=walls, time_step=BED_DT)
    sim.run(9000)
    return sim


def _bring_punch_down(sim, gap=0.05e-3, speed=0.5):
    """Move the punch quickly to ``gap`` above the highest sphere and stop it there."""
    top = float((sim.positions[:, 2] + sim.radii).max())
    travel = sim.wall_position("punch")[2] - top - gap
    n = int(round(travel / (speed * sim.dt)))
    t0 = sim.time
    # the stop is placed mid-step so that it does not depend on how a segment start that falls
    # exactly on a step boundary is rounded (see test_prescribed_*)
    sim.set_wall_motion("punch", Prescribed([(t0, (0.0, 0.0, -speed)),
                                             (t0 + (n - 0.5) * sim.dt, (0.0, 0.0, 0.0))]))  # fmt: skip
    sim.run(n)
    assert np.all(sim.wall_force("punch") == 0.0)
    return top


def test_bed_is_relaxed(relaxed_bed):
    sim = relaxed_bed
    weight = float(sim.masses.sum()) * 9.81
    assert sim.kinetic_energy() < 1e-9  # J; the elastic energy of the bed under the punch is ~1e-6 J
    assert -sim.wall_force("floor")[2] - sim.wall_force("die")[2] == pytest.approx(weight, rel=0.02)
    assert np.all(sim.wall_force("punch") == 0.0)


def test_servo_punch_reaches_and_holds_target_load(relaxed_bed):
    """Servo(target 0.05 N ~ 20 x the bed weight, max speed 20 mm/s, gain 2) from 50 um above the
    bed.

    The law is v = v_max clip(g (F_t - F) / F_t, -1, 1): full speed until F > F_t (1 - 1/g), then
    F approaches F_t at the rate K v_max g / F_t, K ~ 300 N/m the bed stiffness near F_t, i.e. a
    time constant of a few ms, longer than the bed's ~3 ms vibration period, so the bed follows
    quasi-statically and the load hardly overshoots (measured peak 1.000-1.001 F_t for seeds
    1-8; required < 1.5 F_t).  A higher gain (5-10) makes the punch chase the vibration of the
    few contacts under it.  Measured: the load is at F_t to 1e-4 for the last 15 ms of the 70 ms
    run for seeds 1-8; required: mean within 5 % and every sample within 5 %.
    """
    sim = copy.deepcopy(relaxed_bed)
    target = 0.05
    _bring_punch_down(sim)
    sim.set_wall_motion("punch", Servo(target_force=target, max_speed=0.02, gain=2.0))
    loads, z = [], []
    for _ in range(70):
        sim.run(100)
        loads.append(sim.wall_force("punch")[2])
        z.append(sim.wall_position("punch")[2])
    loads = np.array(loads)
    assert loads.max() < 1.5 * target
    last = loads[-15:]
    assert last.mean() == pytest.approx(target, rel=0.05)
    assert np.abs(last / target - 1.0).max() < 0.05
    # holding: the punch has (nearly) stopped, and its velocity is the servo law's
    assert abs(z[-1] - z[-5]) < 1e-3 * BED_R
    v = sim.wall_velocity("punch")
    f = sim.wall_force("punch")[2]
    assert np.all(v[:2] == 0.0)
    assert v[2] == pytest.approx(-0.02 * float(np.clip(2.0 * (target - f) / target, -1, 1)), abs=2e-3 * 0.02)


def test_die_force_balance_quasi_static(relaxed_bed):
    """Upper punch load + bed weight = floor load + die-wall axial load (physics §6.2 (i)).

    The punch compresses the bed at 10 mm/s to 0.05 N (~20 x the weight) and stops; after 8 ms of
    rest the z-forces on the three walls must sum to -M g, i.e. the inertia term sum(m a_z)
    vanishes: its mean over the next 10 ms within 1 % of the punch load (measured < 2e-4 for
    seeds 1-10) and every sample within 3 % (measured < 1.1 %: a rattler's impacts).  The die
    wall takes a clear share through friction (measured 23-36 %, required > 10 %).

    At every sample also the exact bookkeeping identity sum(wall loads) + sum(particle forces)
    = M g (pair forces cancel; the wall load is minus the wall force on the particles).
    """
    sim = copy.deepcopy(relaxed_bed)
    weight = float(sim.masses.sum()) * 9.81
    _bring_punch_down(sim)
    sim.set_wall_motion("punch", Prescribed([(sim.time, (0.0, 0.0, -0.01))]))
    for _ in range(400):
        sim.run(20)
        if sim.wall_force("punch")[2] > 0.05:
            break
    assert sim.wall_force("punch")[2] > 0.05
    sim.set_wall_motion("punch", Prescribed([(sim.time, (0.0, 0.0, 0.0))]))
    sim.run(800)
    res, share = [], []
    for _ in range(50):
        sim.run(20)
        loads = {n: sim.wall_force(n) for n in sim.wall_names}
        total = sum(loads.values()) + sim.force.sum(axis=0)
        np.testing.assert_allclose(total, [0.0, 0.0, -weight], rtol=0, atol=1e-9 * loads["punch"][2])
        upper, lower, die = loads["punch"][2], -loads["floor"][2], -loads["die"][2]
        res.append((upper + weight - lower - die) / upper)
        share.append(die / upper)
    res = np.array(res)
    assert abs(res.mean()) < 0.01
    assert np.abs(res).max() < 0.03
    assert min(share) > 0.1
