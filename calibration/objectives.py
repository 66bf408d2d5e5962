"""Misfit of simulated to measured curves, and the calibration objectives built from it.

The misfit is a normalised root-mean-square error over the grid points of a curve::

    misfit = sqrt( mean_j ((s_j - m_j) / scale_j)^2 )

with ``scale_j`` the measured standard deviation at point ``j`` when given (a chi-like misfit:
1 means "one standard deviation off on average"), otherwise the range ``max(m) - min(m)`` of
the measured curve (``relative=True``), or 1 (``relative=False``, an RMSE in the data's units).
Grid points where the simulated value, the measured mean or the measured std is NaN are left
out of the mean.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def curve_misfit(simulated, measured_mean, measured_std=None, relative: bool = True):
    """Normalised RMSE of ``simulated`` against the measured curve.

    Parameters
    ----------
    simulated : array (m,) or (k, m)
        One curve, or ``k`` curves (e.g. surrogate predictions for a population).
    measured_mean : array (m,)
        Measured curve on the same grid, in the same units.
    measured_std : array (m,) or None
        Measured standard deviation per point (``> 0``); gives the chi-like form.
    relative : bool
        Without ``measured_std``: scale by the measured range (True) or not at all (False).
        ``relative=False`` with a ``measured_std`` is refused as ambiguous.

    Returns
    -------
    float, or ndarray (k,) for a 2-D ``simulated``.

    Raises
    ------
    ValueError
        Shapes disagree, a std is ``<= 0``, the measured range is 0, or a curve has no grid point
        left once NaNs are dropped.
    """
    sim = np.asarray(simulated, dtype=float)
    single = sim.ndim == 1
    sim = np.atleast_2d(sim)
    mean = np.asarray(measured_mean, dtype=float)
    if sim.ndim != 2 or mean.ndim != 1 or sim.shape[1] != mean.shape[0]:
        raise ValueError(f"simulated {np.shape(simulated)} and measured_mean {mean.shape} do not match")
    valid = np.isfinite(mean)
    if measured_std is not None:
        if not relative:
            raise ValueError("relative=False means an unscaled RMSE; do not pass measured_std with it")
        scale = np.asarray(measured_std, dtype=float)
        if scale.shape != mean.shape:
            raise ValueError(f"measured_std {scale.shape} and measured_mean {mean.shape} do not match")
        valid &= np.isfinite(scale)
        if np.any(scale[valid] <= 0.0):
            raise ValueError("measured_std must be > 0 where given")
    elif relative:
        if not np.any(valid):
            raise ValueError("measured_mean has no finite point")
        span = np.ptp(mean[valid])
        if span <= 0.0:
            raise ValueError("measured curve is constant: its range cannot scale the misfit")
        scale = np.full_like(mean, span)
    else:
        scale = np.ones_like(mean)
    use = valid[None, :] & np.isfinite(sim)
    count = use.sum(axis=1)
    if np.any(count == 0):
        raise ValueError("no grid point left where both the simulated and measured curves are finite")
    r = np.where(use, (sim - np.where(valid, mean, 0.0)) / np.where(valid, scale, 1.0), 0.0)
    out = np.sqrt(np.sum(r**2, axis=1) / count)
    return float(out[0]) if single else out


class CurveObjectives:
    """Calibration objectives ``U (k, d) -> F (k, n_obj)``: one :func:`curve_misfit` per curve.

    Parameters
    ----------
    curves : sequence of (predict, measured_mean, measured_std)
        ``predict(U) -> (k, m)`` (e.g. a fitted ``CurveSurrogate.predict``), the measured curve
        ``(m,)`` on the same grid and its std ``(m,)`` or None.  E.g. tabletability (tensile
        strength [Pa] vs pressure) and compressibility (volume reduction [1] vs pressure).
    relative : bool
        Passed to :func:`curve_misfit`.
    """

    def __init__(self, curves: Sequence, relative: bool = True):
        if len(curves) < 1:
            raise ValueError("CurveObjectives needs at least one curve")
        self.curves = [(f, np.asarray(m, float), None if s is None else np.asarray(s, float))
                       for f, m, s in curves]
        self.relative = relative

    @property
    def n_obj(self) -> int:
        return len(self.curves)

    def __call__(self, U) -> np.ndarray:
        U = np.atleast_2d(np.asarray(U, dtype=float))
        return np.column_stack([curve_misfit(np.atleast_2d(f(U)), m, s, self.relative)
                                for f, m, s in self.curves])
