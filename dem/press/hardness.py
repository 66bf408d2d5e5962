"""Diametrical compression (hardness test) of an ejected tablet (physics.md §7.1).

The tablet is turned so its axis is horizontal (the die axis z becomes x), centred, and set on
a fixed lower plate; the upper plate comes down at a constant speed until the tablet breaks: the
plate force drops by ``drop_fraction`` of its peak and stays down over ``min_drop_span`` of
plate travel (``dem.analysis.break_detection.detect_break``).
Hardness is the peak force; the tensile strength follows Fell & Newton (flat faces) or Pitt et
al. (convex faces) with the tablet's measured diameter, overall and band thickness.  The crack
span (fraction of the loaded diameter crossed by bonds broken in the test, within 0.1 D of the
loading plane) tells a central tensile crack (near 1) from local crushing at the plates.
"""

from __future__ import annotations

import numpy as np

from ..analysis.break_detection import crack_span_fraction, detect_break
from ..analysis.tablet_strength import fell_newton_tensile_strength, pitt_tensile_strength
from ..transform import transformed_copy
from ..walls import Plane, Prescribed
from .stages import ProtocolError, tablet_extent
from .tooling import Tooling

LOWER_PLATE, UPPER_PLATE = "lower_plate", "upper_plate"
AXIS_TO_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z -> x, x -> -z


def tester(sim, tool: Tooling, plate_speed: float, interactions=None):
    """The tablet of ``sim`` turned onto its side (axis along x, loading along z, centre at the
    origin) between two plates, the upper one moving down at ``plate_speed`` [m s-1]; returns the
    new simulation and the tablet extent of ``sim`` (:func:`tablet_extent`)."""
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
    return transformed_copy(sim, AXIS_TO_X, shift, [lower, upper]), ext


def hardness_test(sim, tool: Tooling, plate_speed: float, max_travel: float | None = None,
                  drop_fraction: float = 0.25, sample_every: int = 20, interactions=None,
                  min_drop_span: float | None = None) -> dict:  # fmt: skip
    """Turn the tablet of ``sim`` and crush it; returns the curve and the results.

    ``plate_speed`` [m s-1]; ``max_travel`` [m] of the upper plate (default half the tablet
    diameter); ``sample_every`` steps between force samples; ``min_drop_span`` [m] of travel
    over which the drop must last (default 1 % of the diameter: contact flicker is no break).
    Raises ProtocolError (with the curve in ``error.curve``) when the tablet does not break
    within the travel.
    """
    if not plate_speed > 0:
        raise ProtocolError(f"hardness plate_speed must be > 0 m/s, got {plate_speed!r}")
    test, ext = tester(sim, tool, plate_speed, interactions)
    travel = float(max_travel if max_travel is not None else 0.5 * ext["diameter"])
    span = float(min_drop_span if min_drop_span is not None else 0.01 * ext["diameter"])
    z0 = float(test.wall_position(UPPER_PLATE)[2])
    start_step = test.step
    times, disp, force, bonds = [], [], [], []
    while True:
        test.run(sample_every)
        d = z0 - float(test.wall_position(UPPER_PLATE)[2])
        times.append(test.time)
        disp.append(d)
        force.append(float(test.wall_force(UPPER_PLATE)[2]))
        bonds.append(int(test.bonds.intact.sum()))
        brk = detect_break(force, disp, drop_fraction, min_drop_span=span) if len(force) > 1 else None
        if brk is not None:
            break
        if d > travel:
            err = ProtocolError(f"hardness: the tablet did not break within {travel:g} m of plate "
                                f"travel (peak {max(force):.4g} N); raise hardness.max_travel or "
                                "check the bonds and adhesion")  # fmt: skip
            err.curve = {"time": np.array(times), "displacement": np.array(disp), "force": np.array(force)}
            raise err
    f_peak = brk.peak_force
    b = test.bonds
    new_breaks = (b.intact == 0) & (b.break_step > start_step)
    crack = crack_span_fraction(b.break_pos[new_breaks], (0.0, 0.0, 0.0), ext["diameter"], (0, 0, 1),
                                (1, 0, 0), 0.1 * ext["diameter"], 2.0 * float(sim.radii.mean()))  # fmt: skip
    if tool.cup_depth > 0:
        sigma = pitt_tensile_strength(f_peak, ext["diameter"], ext["thickness"], ext["band_thickness"])
    else:
        sigma = fell_newton_tensile_strength(f_peak, ext["diameter"], ext["thickness"])
    return {"time": np.array(times), "displacement": np.array(disp), "force": np.array(force),
            "intact_bonds": np.array(bonds), "hardness": f_peak, "peak_displacement": brk.peak_position,
            "tensile_strength": sigma, "crack_span": crack, "simulation": test,
            **{f"tablet_{a}": v for a, v in ext.items()}}  # fmt: skip
