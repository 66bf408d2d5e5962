"""Curve data (:class:`CurveSet`), the frozen observation layout (:class:`Layout`) and the
``punch_curves.csv`` reader / writer.

Observables (one entry each of the stacked vector, SI units):

===========================  =======  ==========================================================
observable                   segment  value
===========================  =======  ==========================================================
loading_volume_reduction     S1-S3    C [1] at fixed upper pressures on the loading stroke
unloading_volume_reduction   S4       C [1] at fixed upper pressures on the unloading stroke
strength_mean                S5       mean tensile strength [Pa] of one replicate's tablets at a level
strength_log_sd              S5v      ln of the pooled within-replicate sample SD [ln Pa] at a level
transmission_ratio           S6       lower / upper punch pressure [1] on the loading stroke
===========================  =======  ==========================================================

Segment limits are fractions of the *measured* peak pressure ``P_max`` (the smallest replicate
peak, so every replicate covers the grid) and are frozen when the layout is built from the
measured data, before any residual is seen.  Grid points are segment mid-points.

``strength_log_sd`` is a second-moment observable computed across all replicates: the pooled
within-replicate SD ``s`` (dof = tablets - replicates at the level, between-replicate shifts
excluded; with one tablet per level and replicate, as in DEM runs, the SD across replicates),
bias-corrected so that ``E[ln s] = ln sigma`` for Gaussian scatter; the same value is
put in every replicate row, and its variance is the analytic ``psi'(dof / 2) / 4``
(:func:`log_sd_variance`; about ``1 / (2 dof)`` for many dof, 1.6 times that at dof 2) in
:attr:`Layout.fixed_variance`, not a replicate estimate.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import digamma, polygamma

from calibration.measured import (
    _HEADER,
    LEVEL_TOLERANCE,
    TABLETABILITY_FILE,
    MeasuredDataError,
    _delimiter,
    _key,
    _write_csv,
    levels,
    read_table,
    read_tabletability,
    table_cell,
    write_tabletability,
)

PUNCH_CURVES_FILE = "punch_curves.csv"
OBSERVABLES = (
    "loading_volume_reduction",
    "unloading_volume_reduction",
    "strength_mean",
    "strength_log_sd",
    "transmission_ratio",
)
SEGMENTS = ("S1", "S2", "S3", "S4", "S5", "S5v", "S6")
#: noise model of each observable: "absolute" (variance smooth in position) or "relative"
NOISE_KIND = {
    "loading_volume_reduction": "absolute",
    "unloading_volume_reduction": "absolute",
    "strength_mean": "relative",
    "strength_log_sd": "fixed",
    "transmission_ratio": "absolute",
}

LAYOUT_DEFAULTS = {
    "points_per_segment": 16,
    "loading_segments": {"S1": [0.0, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 1.0]},
    "unloading_range": [0.0, 1.0],
    "ratio_range": [0.1, 1.0],
    "block_size": 2,
    "heldout_fraction": 0.2,
    "heldout_level": "highest",  # "highest" | "none" | level index (int)
    "level_tolerance": LEVEL_TOLERANCE,
}


# --------------------------------------------------------------------------- data
@dataclass
class CurveSet:
    """Measured or simulated curves, SI units, one list item per replicate.

    ``loading``: ``[(upper_pressure [Pa], lower_pressure [Pa] or None, volume_reduction [1])]``
    along the loading stroke (upper pressure increasing); ``unloading``: ``[(upper_pressure [Pa],
    volume_reduction [1])]`` from the peak down to zero, or None; ``strength``:
    ``(compaction_pressure [Pa], tensile_strength [Pa], replicate [int])`` tablets, several per
    level and replicate, or None; ``punch_speed`` [m/s] of every curve (one speed)."""

    loading: list
    unloading: list | None = None
    strength: tuple | None = None
    punch_speed: float | None = None

    def __post_init__(self):
        if not self.loading:
            raise ValueError("CurveSet needs at least one loading curve")
        self.loading = [
            (np.asarray(u, float), None if lo is None else np.asarray(lo, float), np.asarray(c, float))
            for u, lo, c in self.loading
        ]
        has_lower = {lo is not None for _, lo, _ in self.loading}
        if len(has_lower) > 1:
            raise ValueError("lower_pressure must be given for every loading replicate or for none")
        if self.unloading is not None:
            self.unloading = [(np.asarray(u, float), np.asarray(c, float)) for u, c in self.unloading]
            if len(self.unloading) != len(self.loading):
                raise ValueError(
                    f"{len(self.unloading)} unloading curves for {len(self.loading)} loading curves"
                )
        if self.strength is not None:
            p, s, r = (np.asarray(a) for a in self.strength)
            self.strength = (p.astype(float), s.astype(float), r.astype(np.int64))
            if len(np.unique(r)) != len(self.loading):
                raise ValueError(
                    f"strength has {len(np.unique(r))} replicates, loading has {len(self.loading)}"
                )

    @property
    def n_replicates(self) -> int:
        return len(self.loading)

    @property
    def has_lower(self) -> bool:
        return self.loading[0][1] is not None


# --------------------------------------------------------------------------- layout
@dataclass
class Layout:
    """Frozen observation vector: per entry ``observable``, ``segment``, ``block`` (int, -1 for
    strength entries), ``condition`` (``"curve"`` or ``"level<k>"``), ``x`` (upper pressure or
    level pressure [Pa]) and ``heldout`` (``""``, ``"block"`` or ``"condition"``)."""

    observable: np.ndarray
    segment: np.ndarray
    block: np.ndarray
    condition: np.ndarray
    x: np.ndarray
    heldout: np.ndarray
    peak_pressure: float
    level_pressure: np.ndarray
    level_tolerance: float
    fixed_variance: np.ndarray  # (n_obs,) analytic variance of the mean, NaN where estimated from rows
    features: frozenset  # segments present, plus "multi_speed" with several speeds
    punch_speed: float | None
    config: dict = field(default_factory=dict)

    @property
    def n_obs(self) -> int:
        return len(self.observable)

    @property
    def train(self) -> np.ndarray:
        return self.heldout == ""

    def labels(self) -> list[dict]:
        return [
            {
                "observable": str(o),
                "segment": str(s),
                "block": int(b),
                "condition": str(c),
                "x": float(x),
                "heldout": str(h),
            }
            for o, s, b, c, x, h in zip(
                self.observable, self.segment, self.block, self.condition, self.x, self.heldout, strict=True
            )
        ]

    def segments_present(self) -> list[str]:
        return [s for s in SEGMENTS if s in set(self.segment.tolist())]

    @classmethod
    def from_measured(cls, measured: CurveSet, config: dict | None = None) -> Layout:
        """Build the layout from the measured data and the ``layout`` config (:data:`LAYOUT_DEFAULTS`)."""
        cfg = check_layout_config(config)
        n = cfg["points_per_segment"]
        pmax = min(float(np.max(u)) for u, _, _ in measured.loading)
        obs, seg, blk, cond, xs, held = [], [], [], [], [], []
        nblock = 0

        def add_curve(observable, segment, lo, hi):
            nonlocal nblock
            grid = pmax * (lo + (hi - lo) * (np.arange(n) + 0.5) / n)
            size = cfg["block_size"]
            nb = max(1, n // size)
            b = np.minimum(np.arange(n) // size, nb - 1)
            nh = max(1, round(cfg["heldout_fraction"] * nb)) if nb >= 3 and cfg["heldout_fraction"] > 0 else 0
            out = {int(round((j + 0.5) * nb / nh - 0.5)) for j in range(nh)} if nh else set()
            for i in range(n):
                obs.append(observable)
                seg.append(segment)
                blk.append(nblock + int(b[i]))
                cond.append("curve")
                xs.append(grid[i])
                held.append("block" if int(b[i]) in out else "")
            nblock += nb

        for s, (lo, hi) in cfg["loading_segments"].items():
            add_curve("loading_volume_reduction", s, lo, hi)
        if measured.unloading is not None:
            add_curve("unloading_volume_reduction", "S4", *cfg["unloading_range"])
        level_p = np.zeros(0)
        fixed = []
        if measured.strength is not None:
            p, s, r = measured.strength
            lev = levels(p, cfg["level_tolerance"])
            level_p = np.array([p[lev == k].mean() for k in range(lev.max() + 1)])
            nl = len(level_p)
            hl = cfg["heldout_level"]
            hold = None if hl == "none" or nl < 3 else (nl - 1 if hl == "highest" else int(hl))
            if hold is not None and not 0 <= hold < nl:
                raise ValueError(
                    f"layout.heldout_level = {hl} but there are {nl} strength levels (0..{nl - 1})"
                )
            for observable, segment in (("strength_mean", "S5"), ("strength_log_sd", "S5v")):
                for k in range(nl):
                    obs.append(observable)
                    seg.append(segment)
                    blk.append(-1)
                    cond.append(f"level{k}")
                    xs.append(level_p[k])
                    held.append("condition" if k == hold else "")
        if measured.has_lower:
            add_curve("transmission_ratio", "S6", *cfg["ratio_range"])
        m = len(obs)
        fixed = np.full(m, math.nan)
        layout = cls(
            np.array(obs),
            np.array(seg),
            np.array(blk, int),
            np.array(cond),
            np.array(xs, float),
            np.array(held),
            pmax,
            level_p,
            cfg["level_tolerance"],
            fixed,
            frozenset(set(seg)),
            measured.punch_speed,
            cfg,
        )
        if measured.strength is not None:
            _, dof = _strength_log_sd(layout, measured)
            sel = layout.observable == "strength_log_sd"
            layout.fixed_variance[sel] = log_sd_variance(dof)
            if np.any(dof < 1):
                raise ValueError(
                    "every strength level needs at least two tablets (in some replicate, or one in "
                    "each of two replicates): the strength SD needs dof >= 1"
                )
        return layout

    # ------------------------------------------------------------------ vectors
    def vectors(self, cs: CurveSet) -> np.ndarray:
        """Observation rows ``(n_rep, n_obs)``: one row per replicate (``strength_log_sd`` is the
        same pooled value in every row)."""
        rows = np.full((cs.n_replicates, self.n_obs), math.nan)
        for r, (up, lo, c) in enumerate(cs.loading):
            sel = self.observable == "loading_volume_reduction"
            rows[r, sel] = _interp(up, c, self.x[sel], f"loading replicate {r + 1}")
            sel = self.observable == "transmission_ratio"
            if sel.any():
                if lo is None:
                    raise ValueError(
                        "the layout has transmission_ratio (S6) but the curves carry no lower_pressure"
                    )
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(up > 0, lo / up, math.nan)
                ok = up > 0
                rows[r, sel] = _interp(up[ok], ratio[ok], self.x[sel], f"loading replicate {r + 1}")
        sel = self.observable == "unloading_volume_reduction"
        if sel.any():
            if cs.unloading is None:
                raise ValueError("the layout has unloading (S4) but the curve set has none")
            for r, (up, c) in enumerate(cs.unloading):
                o = np.argsort(up, kind="stable")
                rows[r, sel] = _interp(up[o], c[o], self.x[sel], f"unloading replicate {r + 1}",
                                       low_tol=RELEASE_TOLERANCE)
        sel = self.observable == "strength_mean"
        if sel.any():
            if cs.strength is None:
                raise ValueError("the layout has strength (S5) but the curve set has none")
            lev, rep_idx = self._assign(cs)
            p, s, _ = cs.strength
            nl = len(self.level_pressure)
            for r in range(cs.n_replicates):
                for k in range(nl):
                    m = (lev == k) & (rep_idx == r)
                    if not m.any():
                        raise ValueError(
                            f"replicate {r + 1} has no tablet at strength level {k} "
                            f"({self.level_pressure[k] / 1e6:.4g} MPa)"
                        )
                    rows[r, np.flatnonzero(sel)[k]] = s[m].mean()
            logsd, _ = _strength_log_sd(self, cs)
            rows[:, self.observable == "strength_log_sd"] = logsd[None, :]
        return rows

    def mean_vector(self, cs: CurveSet) -> np.ndarray:
        """Mean over replicate rows ``(n_obs,)``."""
        return self.vectors(cs).mean(axis=0)

    def log_sd_variance(self, cs: CurveSet) -> np.ndarray:
        """Sampling variance [ln Pa^2] of each ``strength_log_sd`` entry of ``cs`` (level
        order; :func:`log_sd_variance`)."""
        return log_sd_variance(_strength_log_sd(self, cs)[1])

    def _assign(self, cs: CurveSet) -> tuple[np.ndarray, np.ndarray]:
        p, _, rep = cs.strength
        rel = np.abs(p[:, None] / self.level_pressure[None, :] - 1.0)
        lev = np.argmin(rel, axis=1)
        bad = np.flatnonzero(rel[np.arange(len(p)), lev] > self.level_tolerance)
        if bad.size:
            raise ValueError(
                f"tablet at {p[bad[0]] / 1e6:.4g} MPa matches no strength level of the layout "
                f"(levels {np.round(self.level_pressure / 1e6, 3).tolist()} MPa)"
            )
        ids = np.unique(rep)
        return lev, np.searchsorted(ids, rep)


def log_sd_variance(dof) -> np.ndarray:
    """Variance of ``ln s`` for a sample SD ``s`` of Gaussian data with ``dof`` degrees of
    freedom: ``ln s = ln sigma + ln(chi2_dof / dof) / 2``, so ``psi'(dof / 2) / 4`` exactly
    (0.411 at dof 2, where ``1 / (2 dof)`` would say 0.25); NaN where ``dof < 1``."""
    dof = np.asarray(dof, float)
    return np.where(dof >= 1, polygamma(1, np.maximum(dof, 1.0) / 2.0) / 4.0, math.nan)


def _strength_log_sd(layout: Layout, cs: CurveSet) -> tuple[np.ndarray, np.ndarray]:
    """Bias-corrected ln of the pooled within-replicate SD per level, and its dof.

    Where no replicate has two tablets at any level (a DEM run is one packing with one tablet
    per level, and so is a simulator series in which every tablet is its own replicate), the
    SD is taken across the replicates instead (dof = tablets at the level - 1)."""
    lev, rep_idx = layout._assign(cs)
    s = cs.strength[1]
    nl = len(layout.level_pressure)
    within = any(np.sum((lev == k) & (rep_idx == r)) > 1 for k in range(nl) for r in np.unique(rep_idx))
    out, dofs = np.full(nl, math.nan), np.zeros(nl)
    for k in range(nl):
        groups = [s[(lev == k) & (rep_idx == r)] for r in np.unique(rep_idx)] if within else [s[lev == k]]
        ss, dof = 0.0, 0
        for v in groups:
            if len(v) > 1:
                ss += float(np.sum((v - v.mean()) ** 2))
                dof += len(v) - 1
        dofs[k] = dof
        if dof > 0 and ss > 0:
            # E[ln s^2] = ln sigma^2 + psi(dof/2) - ln(dof/2) for Gaussian scatter
            out[k] = 0.5 * (math.log(ss / dof) - (digamma(dof / 2) - math.log(dof / 2)))
    return out, dofs


# How far [fraction of the curve's largest pressure] the layout grid may reach past the ends of a
# run's samples, the end value held: below the lowest sample END_TOLERANCE, above the highest
# TOP_TOLERANCE.  The grid is set by the measured curves; a force-controlled run overshoots its
# target pressure by a run-dependent amount, which must not stop the analysis.  Seen: a model
# run's samples to 0.1276 MPa with the grid to 0.1277 MPa; and data with finer primaries
# overshooting the 0.125 MPa target by 1-5 % (peaks 0.126-0.131 MPa), so the transmission-ratio
# grid (to 0.97 of the smallest measured peak) reached 0.1257 MPa where a model run stopped at
# 0.1250 (2026-12-25: the top limit was 0.5 % then, and that Tier-B cell crashed).  The grid's
# top entries sit where the curves are flat (the ratio, the volume reduction near the peak), so
# the held end value biases them little.
END_TOLERANCE = 5e-3
TOP_TOLERANCE = 0.05
# The same below the lowest sample of an unloading curve: a run's last record before the punch
# leaves the tablet is up to one record interval before the release (seen: a run with plasticity
# ratio 0.85 released between 13.6 kPa and 0 of a 127 kPa peak, the grid from 9.7 kPa); the
# volume reduction at release is held there, at most this fraction of the peak pressure.
RELEASE_TOLERANCE = 0.05


def _interp(x, y, grid, what: str, low_tol: float | None = None) -> np.ndarray:
    """``y(x)`` on ``grid`` (linear); the grid may pass the samples' top by ``TOP_TOLERANCE`` x
    max(x) and their bottom by ``END_TOLERANCE`` x max(x) (``low_tol`` x max(x) where given), the
    end value held; beyond that it is an error that names both ranges [MPa]."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    xm = abs(x.max()) if len(x) else 0.0
    tol_low = END_TOLERANCE * xm if low_tol is None else max(END_TOLERANCE, low_tol) * xm
    if len(x) < 2 or grid.min() < x.min() - tol_low or grid.max() > x.max() + TOP_TOLERANCE * xm:
        raise ValueError(
            f"{what}: samples span [{x.min() / 1e6:.4g}, {x.max() / 1e6:.4g}] MPa, the layout grid "
            f"needs [{grid.min() / 1e6:.4g}, {grid.max() / 1e6:.4g}] MPa"
        )
    if np.any(np.diff(x) <= 0):
        o = np.argsort(x, kind="stable")
        x, y = x[o], y[o]
    return np.interp(grid, x, y)


def check_layout_config(config: dict | None) -> dict:
    """Merged layout config; raises ``ValueError`` naming the key and its allowed range."""
    config = dict(config or {})
    unknown = set(config) - set(LAYOUT_DEFAULTS)
    if unknown:
        raise ValueError(
            f"unknown layout config key(s) {sorted(unknown)}; allowed: {sorted(LAYOUT_DEFAULTS)}"
        )
    cfg = {**LAYOUT_DEFAULTS, **config}
    n = cfg["points_per_segment"]
    if not isinstance(n, int) or not 4 <= n <= 200:
        raise ValueError(f"layout.points_per_segment = {n!r}: must be an integer in [4, 200]")
    b = cfg["block_size"]
    if not isinstance(b, int) or not 2 <= b <= n // 2:
        raise ValueError(
            f"layout.block_size = {b!r}: must be an integer in [2, points_per_segment/2 = {n // 2}] "
            "(held-out blocks are never single points)"
        )
    f = cfg["heldout_fraction"]
    if not 0.0 <= f <= 0.5:
        raise ValueError(f"layout.heldout_fraction = {f!r}: must lie in [0, 0.5]")
    for key in ("unloading_range", "ratio_range"):
        lo, hi = cfg[key]
        if not 0.0 <= lo < hi <= 1.0:
            raise ValueError(f"layout.{key} = {cfg[key]!r}: needs 0 <= low < high <= 1 (fractions of P_max)")
    last = 0.0
    for s, (lo, hi) in cfg["loading_segments"].items():
        if s not in ("S1", "S2", "S3") or not last <= lo < hi <= 1.0:
            raise ValueError(
                f"layout.loading_segments[{s!r}] = {[lo, hi]}: segments S1-S3 with increasing, "
                "non-overlapping fractions of P_max in [0, 1]"
            )
        last = hi
    hl = cfg["heldout_level"]
    if hl not in ("highest", "none") and not isinstance(hl, int):
        raise ValueError(f"layout.heldout_level = {hl!r}: 'highest', 'none' or a level index")
    if not 0.0 < cfg["level_tolerance"] < 1.0:
        raise ValueError(f"layout.level_tolerance = {cfg['level_tolerance']!r}: must lie in (0, 1)")
    return cfg


# --------------------------------------------------------------------------- files
PUNCH_COLUMNS = {"replicate": None, "upper_pressure": "pressure", "volume_reduction": "dimensionless"}
PUNCH_OPTIONAL = {"lower_pressure": "pressure"}
PHASES = ("loading", "unloading")


def _phase_column(path: Path, rows: np.ndarray) -> tuple[list[str], int, str]:
    """The text column ``phase`` of the data rows (spreadsheet rows ``rows``), with its index and header."""
    with open(path, newline="", encoding="utf-8-sig") as fh:
        lines = fh.read().splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#"))
    reader = csv.reader(lines, delimiter=_delimiter(lines[first]))
    by_row, header, j = {}, None, None
    for cells in reader:
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = cells
            keys = [_key(_HEADER.match(c).group("name") or "") if _HEADER.match(c) else "" for c in cells]
            if "phase" not in keys:
                raise MeasuredDataError(
                    "missing column 'phase' (loading | unloading)", path, reader.line_num, "phase"
                )
            j = keys.index("phase")
            continue
        by_row[reader.line_num] = cells[j].strip().lower() if j < len(cells) else ""
    return [by_row[int(r)] for r in rows], j, header[j].strip()


def read_punch_curves(path, punch_speed: float | None = None) -> tuple[list, list | None]:
    """Read ``punch_curves.csv``: columns ``phase`` (loading | unloading), ``replicate``,
    ``upper_pressure [MPa]``, ``volume_reduction [1]``, optional ``lower_pressure [MPa]`` (loading
    rows; ignored on unloading rows, may hold any number there).  Returns ``(loading, unloading)``
    as in :class:`CurveSet`.  Errors name file, row and column (:class:`MeasuredDataError`)."""
    t = read_table(path, PUNCH_COLUMNS, PUNCH_OPTIONAL)
    if len(t.rows) == 0:
        raise MeasuredDataError("no data rows", t.path, t.header_row)
    phase, j, label = _phase_column(t.path, t.rows)
    for k, ph in enumerate(phase):
        if ph not in PHASES:
            raise MeasuredDataError(
                f"phase {ph!r} is not one of {PHASES}", t.path, int(t.rows[k]), label, col_index=j
            )
    phase = np.array(phase)
    rep = t.values["replicate"]
    up, c = t.values["upper_pressure"], t.values["volume_reduction"]
    lower = t.values.get("lower_pressure")
    bad = np.flatnonzero(up < 0)
    if bad.size:
        raise t.error(
            f"value {table_cell(t, 'upper_pressure', int(bad[0]))} must be >= 0",
            "upper_pressure",
            int(bad[0]),
        )
    bad = np.flatnonzero((c < -0.05) | (c >= 1.0))
    if bad.size:
        raise t.error(
            f"value {table_cell(t, 'volume_reduction', int(bad[0]))} must lie in [-0.05, 1)",
            "volume_reduction",
            int(bad[0]),
        )
    ids = list(dict.fromkeys(rep[phase == "loading"].tolist()))
    loading, unloading = [], []
    for r in ids:
        for ph, sign in (("loading", 1), ("unloading", -1)):
            idx = np.flatnonzero((rep == r) & (phase == ph))
            if ph == "unloading" and idx.size == 0:
                continue
            if idx.size < 2:
                k = int(idx[0]) if idx.size else int(np.flatnonzero(rep == r)[0])
                raise t.error(
                    f"replicate {r} has {idx.size} {ph} sample(s); a curve needs at least two", "replicate", k
                )
            step = np.diff(up[idx]) * sign
            if np.any(step <= 0):
                k = int(idx[1 + int(np.argmax(step <= 0))])
                word = "increasing" if sign > 0 else "decreasing"
                raise t.error(f"upper pressure not {word} within {ph} of replicate {r}", "upper_pressure", k)
            if ph == "loading":
                loading.append((up[idx], None if lower is None else lower[idx], c[idx]))
            else:
                unloading.append((up[idx], c[idx]))
    extra = set(rep[phase == "unloading"].tolist()) - set(ids)
    if extra:
        k = int(np.flatnonzero(rep == sorted(extra)[0])[0])
        raise t.error(f"replicate {sorted(extra)[0]} has unloading rows but no loading rows", "replicate", k)
    if unloading and len(unloading) != len(loading):
        raise MeasuredDataError(
            f"{len(unloading)} replicates have unloading rows, {len(loading)} have loading rows "
            "(all or none)",
            t.path,
            t.header_row,
            "phase",
        )
    return loading, (unloading or None)


def read_curveset(directory, punch_speed: float | None = None) -> CurveSet:
    """``punch_curves.csv`` plus ``tabletability.csv`` (if present) of a material folder."""
    d = Path(directory)
    loading, unloading = read_punch_curves(d / PUNCH_CURVES_FILE)
    strength = None
    if (d / TABLETABILITY_FILE).is_file():
        tab = read_tabletability(d / TABLETABILITY_FILE)
        strength = (tab.points_pressure, tab.points_strength, tab.points_replicate)
    return CurveSet(loading, unloading, strength, punch_speed)


def write_punch_curves(path, cs: CurveSet, comment: str | None = None) -> Path:
    """Write ``punch_curves.csv`` (pressures in MPa).  :class:`CurveSet` keeps no lower pressure on
    unloading, so with a ``lower_pressure`` column the unloading rows hold ``0`` there (the reader
    ignores that column on unloading rows)."""
    header = ["phase", "replicate", "upper_pressure [MPa]"]
    if cs.has_lower:
        header.append("lower_pressure [MPa]")
    header.append("volume_reduction [1]")
    rows = []
    for r, (up, lo, c) in enumerate(cs.loading, start=1):
        for i in range(len(up)):
            rows.append(
                ["loading", r, f"{up[i] / 1e6:.9g}"]
                + ([f"{lo[i] / 1e6:.9g}"] if cs.has_lower else [])
                + [f"{c[i]:.9g}"]
            )
    for r, (up, c) in enumerate(cs.unloading or [], start=1):
        for i in range(len(up)):
            rows.append(
                ["unloading", r, f"{up[i] / 1e6:.9g}"] + (["0"] if cs.has_lower else []) + [f"{c[i]:.9g}"]
            )
    return _write_csv(path, header, rows, comment)


def write_curveset(directory, cs: CurveSet, metadata_comment: str | None = None) -> Path:
    """Write ``punch_curves.csv`` and (with strength) ``tabletability.csv`` into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    write_punch_curves(d / PUNCH_CURVES_FILE, cs, metadata_comment)
    if cs.strength is not None:
        p, s, r = cs.strength
        order = np.lexsort((p, r))
        write_tabletability(d / TABLETABILITY_FILE, p[order], s[order], r[order], comment=metadata_comment)
    return d
