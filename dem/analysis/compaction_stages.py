"""The three stages of die compaction of bonded granules: particle rearrangement, granule
breakage (fragmentation) and elastic-plastic deformation, found from the loading curves.

Rules (on curves smoothed by a centred running mean over ``smoothing_window`` samples; only the
loading part up to the pressure maximum, sample L, is staged):

1. **Rearrangement ends** at the first sample b1 from which the punch pressure stays at or above
   ``pressure_fraction`` of its maximum until L (the packing starts to carry load; the usual
   "pressure leaves the noise floor" criterion).
2. **Breakage** uses the bond-breakage rate r = -dN_b/dt of the intact-bond count N_b(t): it
   ends at the first sample b2 after the rate peak from which r stays below ``rate_fraction`` of
   its peak until L (b2 = b1 when not one bond breaks).  Its onset (first r >= rate_fraction *
   peak) is reported too.  Without bond counts, b2 is the breakpoint of a two-segment
   least-squares line fit of the Heckel plot ln(1/(1 - D)) against P over [b1, L] (the slope
   change from fragmentation to yield).
3. **Elastic-plastic deformation** is [b2, L].

Pressure [Pa] is compression-positive, time [s] (or any increasing abscissa), D [1] solid fraction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ._checks import curve, in_range, odd_window


@dataclass(frozen=True)
class CompactionStages:
    """Stage boundaries as sample indices (and their times [s]): rearrangement [0, b1), breakage
    [b1, b2), elastic-plastic [b2, loading_end] (b2 = loading_end + 1, timed at loading_end, when
    breakage lasts to the pressure peak); ``breakage_onset`` (None without bond counts or without
    breakage) and the ``method`` used for b2 ("bond_rate" or "heckel_bilinear")."""

    rearrangement_end: int
    breakage_end: int
    loading_end: int
    rearrangement_end_time: float
    breakage_end_time: float
    loading_end_time: float
    breakage_onset: int | None
    method: str


def _smooth(y, window):
    return y.copy() if window == 1 else uniform_filter1d(y, window, mode="nearest")


def _first_of_final_run(mask_bad, start, stop):
    """First index in [start, stop] after the last index where ``mask_bad`` holds (start if none)."""
    bad = np.flatnonzero(mask_bad[start:stop + 1])
    return start if bad.size == 0 else start + int(bad[-1]) + 1


def bilinear_breakpoint(x, y) -> int:
    """Index k (2 <= k <= n - 3) minimising the summed squared residuals of separate least-squares
    lines through samples [0, k] and [k, n - 1] (cumulative sums, O(n))."""
    n = x.size
    if n < 5:
        raise ValueError(f"a two-segment fit needs at least 5 samples, got {n}")
    xs = (x - x.mean()) / (np.ptp(x) or 1.0)
    ys = (y - y.mean()) / (np.ptp(y) or 1.0)

    def sse(c, lo, hi):  # SSE of the line fit of samples lo..hi (inclusive), c = cumulative sums
        m = hi - lo + 1
        s = [ci[hi + 1] - ci[lo] for ci in c]
        sx, sy, sxx, sxy, syy = s
        vxx, vxy, vyy = sxx - sx * sx / m, sxy - sx * sy / m, syy - sy * sy / m
        return vyy - np.where(vxx > 0, vxy * vxy / np.where(vxx > 0, vxx, 1.0), 0.0)

    c = [np.r_[0.0, np.cumsum(v)] for v in (xs, ys, xs * xs, xs * ys, ys * ys)]
    k = np.arange(2, n - 2)
    total = sse(c, np.zeros_like(k), k) + sse(c, k, np.full_like(k, n - 1))
    return int(k[np.argmin(total)])


def compaction_stages(time, pressure, solid_fraction=None, intact_bonds=None, pressure_fraction=0.02,
                      rate_fraction=0.1, smoothing_window=11) -> CompactionStages:  # fmt: skip
    """Stage boundaries of a compaction record (rules in the module docstring).

    Parameters
    ----------
    time : (n,) increasing time [s].
    pressure : (n,) punch pressure [Pa], compression-positive.
    solid_fraction : (n,) in-die solid fraction D [1], used when ``intact_bonds`` is None.
    intact_bonds : (n,) number of intact bonds.
    pressure_fraction, rate_fraction : thresholds in (0, 1).
    smoothing_window : odd running-mean window [samples].
    """
    t = curve("time", time, min_points=5)
    if np.any(np.diff(t) <= 0):
        raise ValueError("time must be strictly increasing")
    p = curve("pressure", pressure, t.size)
    pf = float(in_range("pressure_fraction", pressure_fraction, 0.0, 1.0, True, True))
    rf = float(in_range("rate_fraction", rate_fraction, 0.0, 1.0, True, True))
    w = odd_window("smoothing_window", smoothing_window)
    ps = _smooth(p, w)
    last = int(np.argmax(ps))
    if ps[last] <= 0:
        raise ValueError("pressure must become positive")
    b1 = _first_of_final_run(ps < pf * ps[last], 0, last)
    onset = None
    if intact_bonds is not None:
        nb = _smooth(curve("intact_bonds", intact_bonds, t.size), w)
        rate = -np.gradient(nb, t)
        k = int(np.argmax(rate[:last + 1]))
        if rate[k] > 0 and nb[:last + 1].max() - nb[:last + 1].min() >= 0.5:  # >= one bond broke
            onset = int(np.argmax(rate >= rf * rate[k]))
            b2 = _first_of_final_run(rate >= rf * rate[k], k, last)
        else:
            b2 = b1
        method = "bond_rate"
    elif solid_fraction is not None:
        d = in_range("solid_fraction", curve("solid_fraction", solid_fraction, t.size), 0.0, 1.0,
                     high_open=True)  # fmt: skip
        if last - b1 + 1 < 5:
            raise ValueError("fewer than 5 samples between the end of rearrangement and the pressure peak")
        b2 = b1 + bilinear_breakpoint(ps[b1:last + 1], -np.log1p(-_smooth(d, w)[b1:last + 1]))
        method = "heckel_bilinear"
    else:
        raise ValueError("give intact_bonds or solid_fraction to find the end of breakage")
    b2 = max(b2, b1)
    return CompactionStages(b1, b2, last, float(t[b1]), float(t[min(b2, t.size - 1)]), float(t[last]),
                            onset, method)  # fmt: skip
