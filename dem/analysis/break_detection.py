"""Break of a tablet in diametral compression (physics.md §7.1): the first peak of the platen
force followed by a sustained drop, and a crack-spanning check from broken-bond positions.

Forces [N] are compression-positive (platen pushing on the tablet); the abscissa is the platen
displacement [m] or the time [s], increasing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from ._checks import curve, in_range, odd_window, positive


@dataclass(frozen=True)
class Break:
    """The detected break: the peak (``peak_index``, ``peak_position``, ``peak_force``: the largest
    raw sample within half a smoothing window of the smoothed peak and before the drop;
    ``smoothed_peak_force`` the smoothed maximum) and the first sample of the sustained drop
    (``break_index``, ``break_position``)."""

    peak_index: int
    peak_position: float
    peak_force: float
    smoothed_peak_force: float
    break_index: int
    break_position: float


def smooth(force, window: int) -> np.ndarray:
    """Centred running median over ``window`` (odd) samples, edges padded with the end value.

    A median keeps a fracture's step drop sharp and ignores single-sample spikes."""
    f = curve("force", force, min_points=1)
    return f.copy() if window == 1 else median_filter(f, size=odd_window("window", window), mode="nearest")


def detect_break(force, position=None, drop_fraction=0.25, smoothing_window=5, min_drop_samples=3,
                 min_drop_span=0.0, min_peak_fraction=0.1, min_peak_force=0.0) -> Break | None:  # fmt: skip
    """First peak followed by a drop of at least ``drop_fraction`` of it that persists.

    On the smoothed force s (:func:`smooth`) with running maximum M(k) = max s[:k+1], a sample is
    *dropped* when s <= (1 - drop_fraction) M.  The break is the first run of consecutive dropped
    samples at least ``min_drop_samples`` long and spanning at least ``min_drop_span`` (units of
    ``position``) whose M reaches ``max(min_peak_force, min_peak_fraction * max(s))`` (so noise
    before loading is no peak).  A drop that is cut off by the end of the record before it
    persists is not a break.  Returns None when there is no break ("the tablet never broke
    within the plate travel").

    Parameters
    ----------
    force : (n,) platen force [N].
    position : (n,) non-decreasing displacement [m] or time [s]; default the sample index.
    drop_fraction : relative drop below the peak, in (0, 1).
    smoothing_window : odd number of samples of the running median (1: none).
    """
    f = curve("force", force, min_points=2)
    x = np.arange(f.size, dtype=float) if position is None else curve("position", position, f.size)
    if np.any(np.diff(x) < 0):
        raise ValueError("position must be non-decreasing")
    frac = float(in_range("drop_fraction", drop_fraction, 0.0, 1.0, low_open=True, high_open=True))
    in_range("min_peak_fraction", min_peak_fraction, 0.0, 1.0)
    positive("min_drop_span", min_drop_span, allow_zero=True)
    if int(min_drop_samples) != min_drop_samples or min_drop_samples < 1:
        raise ValueError(f"min_drop_samples must be an integer >= 1, got {min_drop_samples!r}")
    s = smooth(f, smoothing_window)
    running = np.maximum.accumulate(s)
    floor = max(float(min_peak_force), min_peak_fraction * float(s.max()))
    dropped = (s <= (1.0 - frac) * running) & (running > 0) & (running >= floor)
    edges = np.diff(np.r_[0, dropped.astype(np.int8), 0])
    for start, stop in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if stop - start >= min_drop_samples and x[stop - 1] - x[start] >= min_drop_span:
            k = int(np.argmax(s[:start]))
            lo = max(k - smoothing_window // 2, 0)
            m = lo + int(np.argmax(f[lo:min(k + smoothing_window // 2 + 1, start)]))
            return Break(m, float(x[m]), float(f[m]), float(s[k]), int(start), float(x[start]))
    return None


def crack_span_fraction(broken_bond_points, centre, diameter, loading_axis, tablet_axis, band_half_width,
                        bin_width) -> float:  # fmt: skip
    """Fraction [1] of the loaded diameter spanned by broken bonds near the loading plane.

    The loading plane holds the centre, the loading direction (platen normal) and the tablet's
    cylinder axis.  Broken-bond points within ``band_half_width`` [m] of it are projected on the
    loading diameter [-D/2, D/2], cut into bins of ``bin_width`` [m] (e.g. a primary diameter);
    the result is the fraction of bins holding at least one broken bond (1: a crack from platen to
    platen, the valid central tensile failure of §7.1).
    """
    p = np.asarray(broken_bond_points, dtype=float).reshape(-1, 3)
    c = np.asarray(centre, dtype=float)
    d = float(positive("diameter", diameter))
    load = np.asarray(loading_axis, dtype=float)
    load = load / np.linalg.norm(load)
    normal = np.cross(load, np.asarray(tablet_axis, dtype=float))
    if np.linalg.norm(normal) < 1e-12:
        raise ValueError("tablet_axis must not be parallel to loading_axis")
    normal /= np.linalg.norm(normal)
    half = float(positive("band_half_width", band_half_width))
    n_bins = max(int(np.ceil(d / float(positive("bin_width", bin_width)))), 1)
    along, off = (p - c) @ load, (p - c) @ normal
    keep = (np.abs(off) <= half) & (np.abs(along) <= d / 2)
    bins = np.minimum(((along[keep] + d / 2) / d * n_bins).astype(np.int64), n_bins - 1)
    return np.unique(bins).size / n_bins
