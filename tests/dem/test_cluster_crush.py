"""Crushing one bonded cluster between two plates (bonds in the engine, physics §2.2-§2.3).

A cube-shaped cluster from :func:`dem.clusters.build_cluster` (edge 11 primary radii, 153
primaries of radius 25 um, 382 bonds) sits on a fixed lower Plane; the upper Plane descends at
a constant 0.06 m/s (``Prescribed``).  Hertz contacts (particle-particle and particle-plate)
act alongside the parallel bonds; gravity is off.

Why a cube and not a sphere: its flat faces put ~20 primaries on each plate at once, so the
cluster fails brittly in one well-defined peak (few bonds break before it, most in the drop).
A sphere is loaded through one or two pole primaries: its force curve is a saw-tooth of local
pole crushing whose highest tooth depends on which primary happens to fail (peak ratios
1.4-2.9 for doubled strength measured across seeds; see ``test_sphere_cluster_crushes``).

Bond-dominated regime: bond normal stiffness S_n pi R^2 = 1963 N/m against a Hertz pair
stiffness 2 E* sqrt(R* delta) = 50 N/m at an overlap of 1 % of R (G = 1e7 Pa): the bond network
carries the cluster's deformation and contacts carry no tension, so the strength is the bonds'.

Quasi-static (inertial) checks: at the peak the upper and lower plate forces agree within 5 %
(the cluster's momentum change is a small part of the load; asserted below); the inertial
number gamma_dot d sqrt(rho / p) = (0.06 / 2.75e-4 s-1)(50 um) sqrt(1500 / 1.3e5) = 1.2e-3 at the
peak; and doubling the speed to 0.12 m/s changed the peak forces by <= 2 % (measured, 3 seeds).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from crushing import crush_until_broken
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dem.bonds import BREAK_SHEAR, BREAK_TENSION, bond_critical_time_step, make_bonds
from dem.clusters import build_cluster
from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.walls import Plane, Prescribed

R = 25e-6  # [m] primary radius
RHO = 1500.0  # [kg m-3]
SHEAR_MODULUS = 1e7  # [Pa], soft contacts: the bond-dominated regime
SN = ST = 1e12  # [N m-3] bond stiffness per unit area
SIGMA_C = TAU_C = 2.5e5  # [Pa]: a bond breaks in pure tension at a stretch sigma_c / S_n = 1 % of R
BOND_DAMPING = 0.5  # [1]
SPEED = 0.06  # [m s-1] upper plate
STRAIN = 0.07  # plate travel / cluster height at the end (the 2x cluster peaks at ~0.035)
CONTACT = Interaction(restitution=0.1, static_friction=0.3)


@functools.cache
def cluster(shape="cube"):
    if shape == "cube":
        return build_cluster("cube", 11 * R, R, 0.48, seed=0)
    return build_cluster("sphere", 6.5 * R, R, 0.5, seed=0)


@functools.cache
def crush(strength_factor: float, shape: str = "cube", strain: float = STRAIN) -> dict:
    """Compress the cluster; strengths sigma_c, tau_c times ``strength_factor``."""
    c = cluster(shape)
    x, r = c.positions, c.radii
    n = len(r)
    bonds = make_bonds(c.bonds[:, 0], c.bonds[:, 1], r, SN, ST, strength_factor * SIGMA_C,
                       strength_factor * TAU_C, damping_ratio=BOND_DAMPING)  # fmt: skip
    mass = RHO * 4.0 / 3.0 * math.pi * r**3
    dt = 0.2 * bond_critical_time_step(r, mass, 0.4 * mass * r**2, bonds)["critical"]
    z_lo, z_hi = float((x[:, 2] - r).min()), float((x[:, 2] + r).max())
    height = z_hi - z_lo
    steel = Material("steel", 7800.0, 7.9e10, 0.3, CONTACT)
    walls = [Plane("lower", steel, point=(0.0, 0.0, z_lo), normal=(0.0, 0.0, 1.0)),
             Plane("upper", steel, point=(0.0, 0.0, z_hi + 0.002 * R), normal=(0.0, 0.0, -1.0),
                   motion=Prescribed.constant((0.0, 0.0, -SPEED)))]  # fmt: skip
    sim = Simulation(x, r, np.zeros(n, int), [Material("p", RHO, SHEAR_MODULUS, 0.3, CONTACT)],
                     walls=walls, time_step=dt, gravity=(0.0, 0.0, 0.0), bonds=bonds,
                     check_interval=200, max_overlap_fraction=0.5)  # fmt: skip
    n_steps = int(strain * height / SPEED / dt)
    every = max(1, n_steps // 500)
    crush_until_broken(sim, n_steps, every, bonds.n_bonds)  # stop once crushed
    h = sim.history()
    on = sim.bonds.intact != 0
    graph = coo_matrix((np.ones(on.sum()), (sim.bonds.i[on], sim.bonds.j[on])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return dict(
        strain=h["time"] * SPEED / height,
        upper=h["wall_force"][:, 1, 2],  # force of the particles on the upper plate, +z [N]
        lower=-h["wall_force"][:, 0, 2],  # on the lower plate, -z, as a positive load [N]
        upper_z=h["wall_position"][:, 1, 2],
        intact=h["intact_bonds"],
        breaks=sim.bond_breaks(),
        sizes=np.bincount(label),
        z_lo=z_lo,
        dt=dt,
        n_bonds=bonds.n_bonds,
        cluster=c,
    )


def peak(run) -> tuple[int, float]:
    k = int(np.argmax(run["upper"]))
    return k, float(run["upper"][k])


def test_plate_force_rises_then_the_cluster_breaks_into_fragments():
    run = crush(1.0)
    k, f_peak = peak(run)
    f = run["upper"]
    # the force rises through the loading phase, brittle: few bonds break before the peak
    assert run["strain"][k] > 0.005 and f_peak > 1e-3
    rise = f[: k + 1]
    assert np.all(np.diff(rise[rise > 0.05 * f_peak][:10]) > 0)
    assert run["intact"][0] == run["n_bonds"] == 382
    assert run["intact"][k] >= 0.95 * run["n_bonds"]
    # quasi-static: both plates carry the same load at the peak
    assert abs(run["upper"][k] - run["lower"][k]) < 0.05 * f_peak
    # after the peak the load collapses and many bonds break
    assert f[-1] < 0.2 * f_peak
    assert run["intact"][-1] < 0.8 * run["n_bonds"]
    assert np.all(np.diff(run["intact"]) <= 0)  # bonds never re-form
    brk = run["breaks"]
    assert len(brk["i"]) == run["n_bonds"] - run["intact"][-1]
    modes = set(brk["mode"].tolist())
    assert modes <= {BREAK_TENSION, BREAK_SHEAR} and modes  # both occur here, at least one must
    # break positions lie inside the cluster: between the plates at the break time, laterally
    # within the cube (half edge 5.5 R) plus the lateral spread of a compressed cube
    pos = brk["position"]
    t_upper = run["upper_z"][0] - SPEED * brk["time"]
    assert np.all(pos[:, 2] > run["z_lo"]) and np.all(pos[:, 2] < t_upper)
    assert np.abs(pos[:, :2]).max() < 5.5 * R + 3 * R
    # fragments: connected components of the intact-bond graph
    assert np.sum(run["sizes"] >= 2) > 1


def test_peak_force_scales_with_the_bond_strength():
    """Doubling sigma_c and tau_c doubles the crushing force.  Exactly so for a linear elastic
    bond network loaded quasi-statically (all forces and displacements of the failure sequence
    scale with the strength); Hertz contacts (stiffness ~ F^(1/3)) and friction make it
    approximate.  Measured over 3 clusters (seeds) and 2 plate speeds: 1.99-2.10 per doubling.
    Tolerance [1.6, 2.4] (2 +- 20 %, twice the largest deviation seen); the fitted exponent of
    F_peak ~ sigma_c^b over the three strengths must be 1 +- 0.1."""
    factors = (0.5, 1.0, 2.0)
    peaks = np.array([peak(crush(f))[1] for f in factors])
    ratios = peaks[1:] / peaks[:-1]
    assert np.all((ratios >= 1.6) & (ratios <= 2.4)), ratios
    slope = np.polyfit(np.log(factors), np.log(peaks), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.1)


@pytest.mark.slow
def test_sphere_cluster_crushes():
    """A spherical cluster (137 primaries, 350 bonds): force rises, bonds break, fragments form
    (pole crushing, then splitting; needs more travel than the cube)."""
    run = crush(1.0, "sphere", strain=0.15)
    k, f_peak = peak(run)
    assert f_peak > 1e-3 and run["intact"][-1] < 0.9 * run["n_bonds"]
    assert np.sum(run["sizes"] >= 2) > 1
