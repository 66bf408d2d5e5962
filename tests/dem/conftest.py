"""Shared fixtures of the physics tests: a material factory, analytic Hertz helpers and a
two-sphere (or sphere-on-plane) head-on impact builder.

The default material is soft (E = 10 MPa, nu = 0.3, rho = 1500 kg m-3) and the spheres are 1 mm
in radius, so a Hertz impact lasts ~0.1-0.3 ms and a fine step (t_c / 400) still means only a few
hundred steps per contact.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.walls import Plane

RADIUS = 1e-3  # [m]
DENSITY = 1500.0  # [kg m-3]
YOUNG = 1e7  # [Pa]
POISSON = 0.3  # [1]
G = 9.81  # [m s-2]


def make_material(
    name="p",
    restitution=1.0,
    static_friction=0.0,
    rolling_friction=0.0,
    rolling_damping=0.0,
    youngs=YOUNG,
    poisson=POISSON,
    density=DENSITY,
    **interaction,
) -> Material:
    """A Hertz-Mindlin material given by E and nu (the interaction defaults: e = 1, no friction)."""
    it = Interaction(
        restitution=restitution,
        static_friction=static_friction,
        rolling_friction=rolling_friction,
        rolling_damping=rolling_damping,
        **interaction,
    )
    return Material.from_youngs(name, density, youngs, poisson, interaction=it)


def sphere_mass(radius, density=DENSITY) -> float:
    return density * 4.0 / 3.0 * math.pi * radius**3


def e_star(e1, nu1, e2, nu2) -> float:
    """1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2, written out here independently of dem.materials."""
    return 1.0 / ((1 - nu1**2) / e1 + (1 - nu2**2) / e2)


def hertz_tc(m_eff, r_eff, es, v0) -> float:
    """Undamped Hertz contact duration t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5) [s]."""
    return 2.868 * (m_eff**2 / (r_eff * es**2 * v0)) ** 0.2


def hertz_dmax(m_eff, r_eff, es, v0) -> float:
    """Undamped Hertz largest overlap (15 m* v0^2 / (16 E* sqrt R*))^(2/5) [m]."""
    return (15.0 * m_eff * v0**2 / (16.0 * es * math.sqrt(r_eff))) ** 0.4


def hertz_energy(es, r_eff, delta) -> float:
    """Elastic energy of a Hertz contact, int (4/3) E* sqrt(R*) d^(3/2) dd = (2/5) k d^(5/2)."""
    return 0.4 * (4.0 / 3.0) * es * math.sqrt(r_eff) * delta**2.5


def resting_overlap(mass, radius, es, g=G) -> float:
    """Static Hertz overlap of a sphere of weight m g on a plane: (m g / ((4/3) E* sqrt R))^(2/3)."""
    return (mass * g / ((4.0 / 3.0) * es * math.sqrt(radius))) ** (2.0 / 3.0)


@pytest.fixture
def material():
    """Factory ``material(restitution=..., static_friction=..., ...) -> Material``."""
    return make_material


@pytest.fixture
def two_spheres():
    """Factory of a head-on impact along x with gravity 0.

    ``two_spheres(v0, mat_a, mat_b=None, r_a=R, r_b=r_a, steps_per_contact=400, gap_steps=5,
    time_step=None, **sim_kw)`` returns ``(sim, info)``: sphere 0 moves at +v0 m_b/(m_a+m_b),
    sphere 1 at -v0 m_a/(m_a+m_b) (relative approach speed v0, zero total momentum), initially
    ``gap_steps`` steps of approach apart.  ``info`` has m_eff, r_eff, E*, t_c, delta_max, dt.
    """

    def build(v0, mat_a, mat_b=None, r_a=RADIUS, r_b=None, steps_per_contact=400, gap_steps=5,
              time_step=None, **sim_kw):  # fmt: skip
        mat_b = mat_a if mat_b is None else mat_b
        r_b = r_a if r_b is None else r_b
        m_a, m_b = sphere_mass(r_a, mat_a.density), sphere_mass(r_b, mat_b.density)
        m_eff = m_a * m_b / (m_a + m_b)
        r_eff = r_a * r_b / (r_a + r_b)
        es = e_star(mat_a.youngs_modulus, mat_a.poisson_ratio, mat_b.youngs_modulus, mat_b.poisson_ratio)
        tc = hertz_tc(m_eff, r_eff, es, v0)
        dt = tc / steps_per_contact if time_step is None else time_step
        gap = gap_steps * dt * v0
        pos = [[-r_a - 0.5 * gap, 0.0, 0.0], [r_b + 0.5 * gap, 0.0, 0.0]]
        vel = [[v0 * m_b / (m_a + m_b), 0.0, 0.0], [-v0 * m_a / (m_a + m_b), 0.0, 0.0]]
        mats = [mat_a] if mat_b is mat_a else [mat_a, mat_b]
        species = [0, 0] if mat_b is mat_a else [0, 1]
        sim = Simulation(pos, [r_a, r_b], species, mats, time_step=dt, gravity=(0.0, 0.0, 0.0),
                         velocities=vel, **sim_kw)  # fmt: skip
        info = dict(m_eff=m_eff, r_eff=r_eff, e_star=es, tc=tc,
                    delta_max=hertz_dmax(m_eff, r_eff, es, v0), dt=dt)  # fmt: skip
        return sim, info

    return build


@pytest.fixture
def sphere_on_plane():
    """Factory of a sphere falling on a fixed floor ``Plane`` (normal +z) at speed v0, gravity 0.

    ``sphere_on_plane(v0, mat, wall_mat=None, radius=R, steps_per_contact=400, gap_steps=5,
    time_step=None, **sim_kw)`` returns ``(sim, info)`` as :func:`two_spheres` (R* = R, m* = m).
    """

    def build(v0, mat, wall_mat=None, radius=RADIUS, steps_per_contact=400, gap_steps=5,
              time_step=None, **sim_kw):  # fmt: skip
        wall_mat = mat if wall_mat is None else wall_mat
        m = sphere_mass(radius, mat.density)
        es = e_star(mat.youngs_modulus, mat.poisson_ratio, wall_mat.youngs_modulus, wall_mat.poisson_ratio)
        tc = hertz_tc(m, radius, es, v0)
        dt = tc / steps_per_contact if time_step is None else time_step
        gap = gap_steps * dt * v0
        sim = Simulation([[0.0, 0.0, radius + gap]], [radius], [0], [mat],
                         walls=[Plane("floor", wall_mat)], time_step=dt, gravity=(0.0, 0.0, 0.0),
                         velocities=[[0.0, 0.0, -v0]], **sim_kw)  # fmt: skip
        info = dict(m_eff=m, r_eff=radius, e_star=es, tc=tc,
                    delta_max=hertz_dmax(m, radius, es, v0), dt=dt)  # fmt: skip
        return sim, info

    return build


def box_walls(mat, half_width):
    """Six Planes bounding the cube |x|, |y|, |z| <= half_width, normals pointing inwards."""
    normals = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    return [
        Plane(f"wall{k}", mat, point=tuple(-half_width * np.asarray(nrm, float)), normal=nrm)
        for k, nrm in enumerate(normals)
    ]


@pytest.fixture
def box():
    """Factory ``box(mat, half_width) -> list[Plane]`` of a closed cubic box."""
    return box_walls


@pytest.fixture
def helpers():
    """The analytic helpers and default constants of this file as one namespace."""
    return SimpleNamespace(
        RADIUS=RADIUS, DENSITY=DENSITY, YOUNG=YOUNG, POISSON=POISSON, G=G,
        make_material=make_material, sphere_mass=sphere_mass, e_star=e_star, hertz_tc=hertz_tc,
        hertz_dmax=hertz_dmax, hertz_energy=hertz_energy, resting_overlap=resting_overlap,
        box_walls=box_walls,
    )  # fmt: skip

