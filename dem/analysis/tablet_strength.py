"""Tablet mechanics of physics.md §7 and §9.1: tensile strength, tablet volume and density,
compaction equations (Heckel, Kawakita), elastic recovery, work terms and die-wall transmission.

SI units: forces [N], lengths [m], pressures [Pa], masses [kg], densities [kg m-3], work [J].
Punch force and pressure are compression-positive; fractions and recoveries are in [1] (not %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._checks import curve, in_range, positive


def fell_newton_tensile_strength(force, diameter, thickness):
    """Flat-faced tablet: sigma_t = 2 F / (pi D t) [Pa] (Fell & Newton 1970)."""
    f, d, t = positive("force", force, True), positive("diameter", diameter), positive("thickness", thickness)
    return 2.0 * f / (math.pi * d * t)


def pitt_tensile_strength(force, diameter, thickness, band_thickness):
    """Convex-faced tablet (Pitt et al. 1988/89) [Pa]:
    sigma_t = 10 F / (pi D^2) [2.84 t/D - 0.126 t/W + 3.15 W/D + 0.01]^-1, t overall thickness,
    W band (cylinder wall) thickness, 0 < W <= t."""
    f, d = positive("force", force, True), positive("diameter", diameter)
    t, w = positive("thickness", thickness), positive("band_thickness", band_thickness)
    if np.any(w > t):
        raise ValueError(f"band_thickness must lie in (0, thickness={thickness!r}], got {band_thickness!r}")
    return 10.0 * f / (math.pi * d**2) / (2.84 * t / d - 0.126 * t / w + 3.15 * w / d + 0.01)


def flat_tablet_volume(diameter, thickness):
    """V = pi D^2 H / 4 [m3]."""
    return math.pi * positive("diameter", diameter) ** 2 * positive("thickness", thickness) / 4.0


def cup_depth_from_radius(diameter, cup_radius):
    """Depth of a spherical cup of radius R_c over a face of diameter D: h = R_c - sqrt(R_c^2 - D^2/4)."""
    d, rc = positive("diameter", diameter), positive("cup_radius", cup_radius)
    if np.any(rc < d / 2):
        raise ValueError(f"cup_radius must be >= diameter / 2 = {d / 2!r}, got {cup_radius!r}")
    return rc - np.sqrt(rc**2 - d**2 / 4.0)


def convex_tablet_volume(diameter, band_thickness, cup_depth=None, cup_radius=None, thickness=None):
    """V = pi D^2 W / 4 + 2 V_cap, V_cap = pi h (3 a^2 + h^2) / 6, a = D/2 [m3].

    Give exactly one of ``cup_depth`` h, ``cup_radius`` R_c (h from :func:`cup_depth_from_radius`)
    or the overall ``thickness`` t (h = (t - W) / 2)."""
    if sum(x is not None for x in (cup_depth, cup_radius, thickness)) != 1:
        raise ValueError("give exactly one of cup_depth, cup_radius or thickness")
    d, w = positive("diameter", diameter), positive("band_thickness", band_thickness, True)
    if cup_radius is not None:
        h = cup_depth_from_radius(d, cup_radius)
    elif thickness is not None:
        t = positive("thickness", thickness)
        if np.any(t < w):
            raise ValueError(f"thickness must be >= band_thickness={band_thickness!r}, got {thickness!r}")
        h = (t - w) / 2.0
    else:
        h = in_range("cup_depth", cup_depth, 0.0, float(np.max(d)) / 2.0)
    a = d / 2.0
    return math.pi * d**2 * w / 4.0 + 2.0 * math.pi * h * (3.0 * a**2 + h**2) / 6.0


def true_density(mass_fractions, densities):
    """True density of a mixture, 1 / rho = sum_k w_k / rho_k [kg m-3]; the w_k must sum to 1."""
    w = np.atleast_1d(in_range("mass_fractions", mass_fractions, 0.0, 1.0))
    rho = np.atleast_1d(positive("densities", densities))
    if w.shape != rho.shape:
        raise ValueError(f"mass_fractions and densities must have the same shape, got {w.shape}, {rho.shape}")
    if abs(w.sum() - 1.0) > 1e-6:
        raise ValueError(f"mass_fractions must sum to 1 (within 1e-6), got {w.sum()!r}")
    return 1.0 / float(np.sum(w / rho))


def relative_density(mass, true_density, volume):
    """Solid fraction D_r = m / (rho_true V) [1] (volume may be a curve, e.g. the in-die V(H))."""
    m, rho = positive("mass", mass), positive("true_density", true_density)
    return m / (rho * positive("volume", volume))


def porosity(relative_density):
    """epsilon = 1 - D_r [1]."""
    return 1.0 - in_range("relative_density", relative_density, 0.0, 1.0)


def volume_reduction(volume, initial_volume):
    """Kawakita engineering strain C = (V0 - V) / V0 [1]."""
    v, v0 = positive("volume", volume), positive("initial_volume", initial_volume)
    return (v0 - v) / v0


def elastic_recovery(thickness, minimum_thickness):
    """ER = (H - H_min) / H_min [1]; in-die with H = H_0 (force back to zero), out-of-die with the
    tablet thickness after ejection (or diameters for the radial recovery (D_t - D_die)/D_die)."""
    h, hmin = positive("thickness", thickness), positive("minimum_thickness", minimum_thickness)
    return (h - hmin) / hmin


def in_die_elastic_recovery(punch_gap, force, zero_force=None):
    """In-die ER = (H_0 - H_min) / H_min [1] from a loading-unloading F(H) record.

    H_min is the gap at the largest force; H_0 the gap where the force first falls to
    ``zero_force`` [N] (default 1e-3 of the peak) after it, interpolated linearly."""
    h = positive("punch_gap", curve("punch_gap", punch_gap))
    f = curve("force", force, len(h))
    k = int(np.argmax(f))
    f0 = 1e-3 * f[k] if zero_force is None else float(positive("zero_force", zero_force, True))
    after = np.flatnonzero(f[k:] <= f0)
    if after.size == 0:
        raise ValueError(f"force never falls to zero_force={f0!r} N after its peak (unloading incomplete)")
    m = k + int(after[0])
    frac = (f[m - 1] - f0) / (f[m - 1] - f[m]) if f[m - 1] != f[m] else 1.0
    h0 = h[m - 1] + frac * (h[m] - h[m - 1])
    return (h0 - h[k]) / h[k]


@dataclass(frozen=True)
class CompactionWork:
    """Work terms [J]: ``compaction`` W_c (loading), ``elastic`` W_e (recovered on unloading),
    ``net`` W_c - W_e; ``plasticity_index`` W_net / (W_net + W_e) [1]."""

    compaction: float
    elastic: float
    net: float
    plasticity_index: float


def compaction_work(punch_gap, force) -> CompactionWork:
    """Work terms of a punch force F(H) record (trapezoid rule), split at the smallest gap.

    W_c = int F (-dH) over the loading branch, W_e = int F dH over the unloading branch."""
    h = curve("punch_gap", punch_gap)
    f = curve("force", force, len(h))
    k = int(np.argmin(h))
    wc = float(np.sum(0.5 * (f[1:k + 1] + f[:k]) * (h[:k] - h[1:k + 1])))
    we = float(np.sum(0.5 * (f[k + 1:] + f[k:-1]) * (h[k + 1:] - h[k:-1])))
    net = wc - we
    return CompactionWork(wc, we, net, net / wc if wc > 0 else float("nan"))


@dataclass(frozen=True)
class HeckelFit:
    """ln(1 / (1 - D_r)) = slope P + intercept: slope K [Pa-1], yield pressure 1 / K [Pa]."""

    slope: float
    intercept: float
    yield_pressure: float
    r_squared: float
    n_points: int


@dataclass(frozen=True)
class KawakitaFit:
    """P / C = slope P + intercept: a = 1 / slope [1], b = slope / intercept [Pa-1]."""

    a: float
    b: float
    slope: float
    intercept: float
    r_squared: float
    n_points: int


def _line_fit(x, y, pressure, pressure_range):
    """Least squares y = s x + c over the samples with pressure in ``pressure_range``: (s, c, R^2, n)."""
    keep = np.ones(len(x), bool)
    if pressure_range is not None:
        lo, hi = pressure_range
        keep = (pressure >= lo) & (pressure <= hi)
    if keep.sum() < 3:
        raise ValueError(f"pressure_range={pressure_range!r} holds {int(keep.sum())} points, needs >= 3")
    slope, intercept = np.polyfit(x[keep], y[keep], 1)
    res = y[keep] - (slope * x[keep] + intercept)
    ss = float(np.sum((y[keep] - y[keep].mean()) ** 2))
    return float(slope), float(intercept), 1.0 - float(res @ res) / ss if ss > 0 else 1.0, int(keep.sum())


def heckel_fit(pressure, relative_density, pressure_range=None) -> HeckelFit:
    """Heckel line ln(1 / (1 - D_r)) = K P + A over ``pressure_range`` = (low, high) [Pa]
    (inclusive; default all samples); mean yield pressure P_y = 1 / K [Pa]."""
    p = curve("pressure", pressure, min_points=3)
    d = in_range("relative_density", curve("relative_density", relative_density, len(p)), 0.0, 1.0,
                 high_open=True)  # fmt: skip
    s, c, r2, n = _line_fit(p, -np.log1p(-d), p, pressure_range)
    return HeckelFit(s, c, 1.0 / s if s > 0 else float("inf"), r2, n)


def kawakita_fit(pressure, volume_reduction, pressure_range=None) -> KawakitaFit:
    """Kawakita line P / C = P / a + 1 / (a b) over the samples with P > 0 and C > 0 (and
    ``pressure_range``): a [1] the limiting volume reduction, 1 / b [Pa] a pressure parameter."""
    p = curve("pressure", pressure, min_points=3)
    c = curve("volume_reduction", volume_reduction, len(p))
    keep = (p > 0) & (c > 0)
    s, i, r2, n = _line_fit(p[keep], p[keep] / c[keep], p[keep], pressure_range)
    return KawakitaFit(1.0 / s, s / i, s, i, r2, n)


def pressure_transmission_ratio(upper_force, lower_force):
    """PTR = F_L / F_U [1]."""
    return positive("lower_force", lower_force, True) / positive("upper_force", upper_force)


def janssen_wall_friction(upper_force, lower_force, diameter, height, stress_ratio):
    """Janssen estimate of the die-wall friction, mu_w = D / (4 K H) ln(F_U / F_L) [1] (§9.1).

    ``stress_ratio`` K = sigma_r / sigma_z [1] (> 0), ``height`` H the powder column [m]."""
    fu, fl = positive("upper_force", upper_force), positive("lower_force", lower_force)
    if np.any(fl > fu):
        raise ValueError(f"lower_force must lie in (0, upper_force={upper_force!r}], got {lower_force!r}")
    d, h = positive("diameter", diameter), positive("height", height)
    k = positive("stress_ratio", stress_ratio)
    return d / (4.0 * k * h) * np.log(fu / fl)
