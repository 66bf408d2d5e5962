"""The punch curves and tablets of one press run, as the discrepancy workflow reads them.

:func:`run_curves` takes an open press run dataset (``tabletdem press ... -o RUN.nc``) and gives,
in SI units:

- ``loading``: ``(upper_pressure [Pa], lower_pressure [Pa], volume_reduction [1])`` on the
  loading envelope of the compaction stage (records where the upper punch pressure reaches a
  new maximum), C = (V0 - V) / V0 with V0 the cavity volume at the first loaded record
  (:func:`dem.press.figures.volume_reduction`), so the curve rises monotonically in pressure;
- ``unloading``: ``(upper_pressure [Pa], volume_reduction [1])`` of the unloading stage on its
  envelope (records where the pressure reaches a new minimum, so it falls strictly), from the
  peak down to the last record with load, C against the same V0 (its fall is the in-die
  elastic recovery);
- ``strength``: ``(compaction_pressure [Pa], tensile_strength [Pa])`` of every tablet with a
  strength (:func:`calibration.responses.tabletability_points`, first breaks included).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from dem.press.figures import volume_reduction
from dem.press.records import STAGES

from .responses import tabletability_points

__all__ = ["run_curves"]


def run_curves(ds: xr.Dataset) -> dict:
    """``{"loading": (pu, pl, C), "unloading": (pu, C) or None, "strength": (p, s)}`` (module
    docstring); raises ValueError when the run has no loaded compaction record."""
    idx, c = volume_reduction(ds)
    if idx.size < 3:
        raise ValueError("press run without a loaded compaction stage (fewer than 3 loaded records)")
    pu = ds["upper_punch_pressure"].values.astype(float)
    pl = ds["lower_punch_pressure"].values.astype(float)
    p = pu[idx]
    new_max = np.r_[True, p[1:] > np.maximum.accumulate(p)[:-1]]
    loading = (p[new_max], pl[idx][new_max], np.asarray(c, float)[new_max])
    stage = ds["stage"].values.astype(int)
    unl = np.flatnonzero(stage == STAGES.index("unloading"))
    unloading = None
    if unl.size >= 3:
        v = ds["tablet_volume"].values.astype(float)
        v0 = v[idx[0]]
        loaded = np.r_[idx[-1], unl[pu[unl] > 0]]  # from the peak: the last compaction record
        if loaded.size:
            q = pu[loaded]
            new_min = np.r_[True, q[1:] < np.minimum.accumulate(q)[:-1]]
            loaded = loaded[new_min]
        if loaded.size >= 3:
            unloading = (pu[loaded], (v0 - v[loaded]) / v0)
    tab = tabletability_points(ds)
    return {"loading": loading, "unloading": unloading,
            "strength": (np.asarray(tab["pressure"], float), np.asarray(tab["tensile_strength"], float))}
