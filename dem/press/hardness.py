"""Diametrical compression (hardness test) of an ejected tablet (physics.md §7.1).

The tablet is turned so its axis is horizontal (the die axis z becomes x), centred, and set on
a fixed lower plate; the upper plate comes down at a constant speed until the tablet breaks: the
plate force drops by ``drop_fraction`` of its peak and stays down (``persist`` samples).
Hardness is the peak force; the tensile strength follows Fell & Newton (flat faces) or Pitt et
al. (convex faces) with the tablet's measured diameter, overall and band thickness.
"""

from __future__ import annotations

import math

import numpy as np

from ..transform import transformed_copy
from ..walls import Plane, Prescribed
from .stages import ProtocolError, tablet_extent
from .tooling import Tooling

LOWER_PLATE, UPPER_PLATE = "lower_plate", "upper_plate"
AXIS_TO_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z -> x, x -> -z


def fell_newton(force: float, diameter: float, thickness: float) -> float:
    """Flat-faced tablet: sigma_t = 2 F / (pi D t) [Pa]."""
    return 2.0 * force / (math.pi * diameter * thickness)


def pitt(force: float, diameter: float, thickness: float, band: float) -> float:
    """Convex-faced tablet (Pitt et al. 1988): sigma_t = 10 F / (pi D^2) /
    (2.84 t / D - 0.126 t / W + 3.15 W / D + 0.01) [Pa]; t overall, W band thickness."""
    d, t, w = diameter, thickness, band
    return 10.0 * force / (math.pi * d * d) / (2.84 * t / d - 0.126 * t / w + 3.15 * w / d + 0.01)


def find_break(force, drop_fraction: float = 0.25, persist: int = 3):
    """Index of the peak before the first sustained drop below (1 - drop_fraction) x the running
    peak (``persist`` consecutive samples), or None."""
    f = np.asarray(force, float)
    peak_i, below = 0, 0
    for k in range(len(f)):
        if f[k] > f[peak_i]:
            peak_i, below = k, 0
        elif f[peak_i] > 0 and f[k] < (1.0 - drop_fraction) * f[peak_i]:
            below += 1
            if below >= persist:
                return peak_i
        else:
            below = 0
    return None


def hardness_test(sim, tool: Tooling, plate_speed: float, max_travel: float | None = None,
                  drop_fraction: float = 0.25, sample_every: int = 20,
                  interactions=None) -> dict:  # fmt: skip
    """Turn the tablet of ``sim`` and crush it; returns the curve and the results.

    ``plate_speed`` [m s-1]; ``max_travel`` [m] of the upper plate (default half the tablet
    diameter); ``sample_every`` steps between force samples.  Raises ProtocolError (with the
    curve in ``error.curve``) when the tablet does not break within the travel.
    """
    if not plate_speed > 0:
        raise ProtocolError(f"hardness plate_speed must be > 0 m/s, got {plate_speed!r}")
    lo = (sim.positions - sim.radii[:, None]).min(0)
    hi = (sim.positions + sim.radii[:, None]).max(0)
    centre = 0.5 * (lo + hi)
    ext = tablet_extent(sim, tool)
    turned = sim.positions @ AXIS_TO_X.T
    gap = 0.05 * float(sim.radii.min())
    zmin = float((turned[:, 2] - sim.radii).min())
    zmax = float((turned[:, 2] + sim.radii).max())
    shift = -(AXIS_TO_X @ centre)
    inter = dict(interactions if interactions is not None else (tool.interactions or {}))
    down = Prescribed.constant((0, 0, -plate_speed), sim.time)
    lower = Plane(LOWER_PLATE, tool.material, inter, Prescribed.fixed(),
                  point=(0, 0, zmin + shift[2] - gap), normal=(0, 0, 1))  # fmt: skip
    upper = Plane(UPPER_PLATE, tool.material, inter, down, point=(0, 0, zmax + shift[2] + gap),
                  normal=(0, 0, -1))  # fmt: skip
    test = transformed_copy(sim, AXIS_TO_X, shift, [lower, upper])
    travel = float(max_travel if max_travel is not None else 0.5 * ext["diameter"])
    z0 = float(test.wall_position(UPPER_PLATE)[2])
    times, disp, force, bonds = [], [], [], []
    while True:
        test.run(sample_every)
        d = z0 - float(test.wall_position(UPPER_PLATE)[2])
        times.append(test.time)
        disp.append(d)
        force.append(float(test.wall_force(UPPER_PLATE)[2]))
        bonds.append(int(test.bonds.intact.sum()))
        k = find_break(force, drop_fraction)
        if k is not None:
            break
        if d > travel:
            err = ProtocolError(f"hardness: the tablet did not break within {travel:g} m of plate "
                                f"travel (peak {max(force):.4g} N); raise hardness.max_travel or "
                                "check the bonds and adhesion")  # fmt: skip
            err.curve = {"time": np.array(times), "displacement": np.array(disp), "force": np.array(force)}
            raise err
    f_peak = force[k]
    if tool.cup_depth > 0:
        sigma = pitt(f_peak, ext["diameter"], ext["thickness"], ext["band_thickness"])
    else:
        sigma = fell_newton(f_peak, ext["diameter"], ext["thickness"])
    return {"time": np.array(times), "displacement": np.array(disp), "force": np.array(force),
            "intact_bonds": np.array(bonds), "hardness": f_peak, "peak_displacement": disp[k],
            "tensile_strength": sigma, "simulation": test,
            **{f"tablet_{a}": v for a, v in ext.items()}}  # fmt: skip
