"""The six findings of the source study computed from the study runs (issue #7), and the
study variables for the collected dataset.

Each finding is one or more table rows: ``finding``, ``statistic``, ``value`` with its
``low``/``high`` interval (95 % Student-t over the replicate seeds unless stated), the study's
claim and ``agrees`` (``yes``, ``no`` or ``inconclusive``: the sign agrees but the interval
includes the null, or too few replicates for an interval).  The statistics are in
:mod:`.statistics`; what each row measures is in its ``statistic`` text and in
docs of :func:`findings_table`.
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from dem.analysis.compaction_stages import compaction_stages
from dem.units import parse_quantity

from . import statistics as st
from .cases import STUDIES
from .characteristic import POINTS, QUANTITIES, hardness_correlations, point_times, point_values

__all__ = ["findings_table", "run_metrics", "study_dataset", "characteristic_markdown"]

COMPACTION = 1  # stage index of compaction in dem.press.records.STAGES


def _compaction(ds):
    m = ds["stage"].values == COMPACTION
    return {k: ds[k].values[m] for k in ds.data_vars if ds[k].dims == ("record",)}


def _bed_layers(ds, c) -> float:
    """The thinnest tablet during compaction in primary diameters (the config's
    ``primary_radius``; NaN without one): below ~3 the 'tablet' is a layer of squashed granules,
    not a bed (the default scale's particle and cluster studies: 1.5-1.8)."""
    try:
        r = parse_quantity(json.loads(ds.attrs["config"])["particles"][0]["primary_radius"], "length",
                           "particles[0].primary_radius")  # fmt: skip
    except (KeyError, IndexError, TypeError, ValueError):
        return math.nan
    th = c.get("thickness", np.zeros(0))
    th = th[np.isfinite(th)]
    return float(th.min() / (2.0 * r)) if th.size and r > 0 else math.nan


def run_metrics(ds: xr.Dataset, settings: dict) -> dict:
    """Per-run scalars the findings use (NaN where a run cannot give one)."""
    f = settings["findings"]
    c = _compaction(ds)
    t, p = c["time"], c["upper_punch_pressure"]
    out = {
        "hardness": float(ds["hardness"]),
        "broke": float(ds["broke"]) if "broke" in ds else 1.0,
        "tensile_strength": float(ds["tensile_strength"]),
        "max_pressure": float(np.max(p)) if p.size else math.nan,
        "n_particles": float(ds.sizes["particle"]),
        "n_bonds": float(ds["n_bonds"]),
        "bed_layers": _bed_layers(ds, c),
    }
    nb0 = c["intact_bonds"]
    out["bonds_surviving"] = float(nb0[-1] / nb0[0]) if nb0.size and nb0[0] > 0 else math.nan
    t0, nb = float(ds["compaction_start_time"]), c["intact_bonds"]
    try:
        sg = compaction_stages(
            t,
            p,
            c["solid_fraction"],
            nb if nb.size and nb[0] > 0 else None,
            smoothing_window=int(f["stage_smoothing_window"]),
        )
        fr = st.stage_fractions(t0, sg.rearrangement_end_time, sg.breakage_end_time, sg.loading_end_time)
        out.update(
            stage_b1=fr["b1"],
            stage_b2=fr["b2"],
            stages_ordered=float(fr["ordered"]),
            rearrangement_end_time=sg.rearrangement_end_time - t0,
            breakage_end_time=sg.breakage_end_time - t0,
            loading_end_time=sg.loading_end_time - t0,
        )
    except ValueError:
        out.update(
            stage_b1=math.nan,
            stage_b2=math.nan,
            stages_ordered=math.nan,
            rearrangement_end_time=math.nan,
            breakage_end_time=math.nan,
            loading_end_time=math.nan,
        )
    for pair in ds["bond_pair"].values.astype(str):
        name = pair.split("-")[0] if pair.split("-")[0] == pair.split("-")[1] else pair
        sel = ds["break_pair"].values.astype(str) == pair
        n0 = int(ds["bonds_at_compaction_start"].sel(bond_pair=pair))
        t10 = st.time_at_broken_fraction(ds["break_time"].values[sel], n0, f["broken_fraction"], t0)
        out[f"t_broken_{name}"] = t10 - t0
        out[f"p_broken_{name}"] = float(np.interp(t10, t, p)) if np.isfinite(t10) and t.size else math.nan
    loaded = np.flatnonzero(p > 0.01 * p.max()) if p.size and p.max() > 0 else np.zeros(0, int)
    fz = c["strong_fabric_zz"]
    out["fabric_start"] = float(fz[loaded[0]]) if loaded.size else math.nan
    out["fabric_peak"] = float(fz[int(np.argmax(p))]) if p.size else math.nan
    hf, hb = ds["hardness_force"].values, ds["hardness_intact_bonds"].values
    n0_all = float(ds["bonds_at_compaction_start"].values.sum())
    out["test_peak_intact_fraction"] = (
        float(hb[int(np.argmax(hf))] / n0_all) if hf.size and n0_all > 0 else math.nan
    )
    out["test_peak_strong_contacts"] = float(ds.sizes.get("chain_point", 0))
    # hardness test: frames up to the largest plate force
    ff, ft = ds["frame_force"].values, ds["frame_time"].values
    if ff.size >= 2:
        k = int(np.argmax(ff))
        frames = slice(0, k + 1)
        kap, sym = ds["frame_curvature"].values[frames], ds["frame_symmetry"].values[frames]
        ok = np.isfinite(kap)
        out["arch_symmetry"] = float(np.nanmean(sym))
        out["curvature_growth"] = (
            float(np.polyfit(ft[frames][ok], kap[ok], 1)[0] * (ft[k] - ft[0]) / np.nanmean(kap))
            if ok.sum() >= 3
            else math.nan
        )
    else:
        out["arch_symmetry"] = out["curvature_growth"] = math.nan
    radius = float(ds["tablet_radius"])
    if ds.sizes.get("test_break", 0) >= 3:
        pts, tt, source = ds["test_break_yz"].values, ds["test_break_time"].values, 1.0
    else:  # pairs opened once the plates load the tablet (5 % of the peak force): not the release
        pts, tt, source = ds["lost_yz"].values, ds["lost_time"].values, 0.0
        if ff.size and ff.max() > 0:
            t_load = float(ft[np.argmax(ff >= 0.05 * ff.max())])
            pts, tt = pts[tt > t_load], tt[tt > t_load]
    cm = st.crack_metrics(pts, tt, radius, f["first_break_fraction"], f["crack_band"])
    out.update(
        crack_first_distance=cm["first_distance"],
        crack_alignment=cm["alignment"],
        crack_band_fraction=cm["band_fraction"],
        crack_from_bonds=source,
    )
    return out


def _interval(values):
    return st.mean_interval(values)


def _verdict(mean, low, high, positive: bool = True) -> str:
    if not np.isfinite(mean):
        return "inconclusive"
    good = mean > 0 if positive else mean < 0
    if not good:
        return "no" if not np.isfinite(low) or (high < 0 if positive else low > 0) else "inconclusive"
    if not np.isfinite(low):
        return "inconclusive"
    return "yes" if (low > 0 if positive else high < 0) else "inconclusive"


def _row(finding, statistic, values, claim, agrees=None, positive=True, detail=""):
    m, lo, hi = _interval(values)
    return {
        "finding": finding,
        "statistic": statistic,
        "value": m,
        "low": lo,
        "high": hi,
        "claim": claim,
        "agrees": agrees if agrees is not None else _verdict(m, lo, hi, positive),
        "n": int(np.sum(np.isfinite(np.asarray(values, float)))),
        "detail": detail,
    }


def findings_table(metrics: dict, settings: dict) -> list[dict]:
    """Rows of the findings table from ``metrics = {(study, case, seed): run_metrics}``.

    F1: stage boundaries b1, b2 as fractions of the loading window (compaction start to the
    pressure peak), :func:`dem.analysis.compaction_stages.compaction_stages` on the bond count;
    agrees when every run has three non-empty ordered stages and the mean b1, b2 lie within
    ``stage_tolerance`` of the study's (its boundaries on its loading window).
    F2: t10(MCC) - t10(PGS) [s], the time after compaction start at which 10 % of the bonds of
    each species intact at compaction start have broken; agrees: > 0 (interval above 0).
    F3: <n_z^2> of the strong network at the pressure peak minus at the first loaded record
    (and the peak value against the isotropic 1/3); agrees: > 0.
    F4: over every run's hardness test: arch symmetry (> ``arch_symmetry_min``), relative
    growth of the arch curvature up to the peak force (> 0), median distance of the first breaks
    from the centre / R (< the uniform-disc value 0.71), alignment of the breaks on the loading
    diameter (> 0; 0 uniform).  Breaks: bond breaks of the test, or where fewer than 3 bonds
    broke, the contacts and bonds lost between frames.
    F5: Jonckheere-Terpstra permutation test of hardness quad > triple > dual > spheroid and
    Holm-corrected one-sided Welch tests of neighbours; agrees: p < alpha; no: the data show
    another order (the reverse trend, JT p < alpha, or a neighbour pair significantly the other
    way round, Holm p < alpha); else inconclusive (a non-significant trend is no evidence
    against the order).
    F6: TOST equivalence of the hardness of the four outer shapes, all pairs, margin
    ``equivalence_margin`` x pooled mean (set in the config before the runs); agrees: p < alpha.
    F5 and F6 count only tablets that broke in the test (``broke``); the peak force of one that
    did not is a squeeze force, not a hardness, and the detail names those left out.
    """
    f = settings["findings"]
    alpha = f["alpha"]

    def runs(study, case=None):
        return [v for (s, c, _), v in sorted(metrics.items()) if s == study and (case is None or c == case)]

    def broken_hardness(study, cases):
        """Hardness per case of the tablets that broke, and 'case seed k' of those that did not."""
        groups, unbroken = [], []
        for case in cases:
            keep = [(k, v) for k, v in sorted(metrics.items()) if k[0] == study and k[1] == case]
            groups.append([v["hardness"] for _, v in keep if v.get("broke", 1.0) == 1.0])
            unbroken += [f"{case} seed {k[2]}" for k, v in keep if v.get("broke", 1.0) != 1.0]
        lead = f"unbroken in the test, left out: {', '.join(unbroken)}; " if unbroken else ""
        return groups, lead

    rows = []
    mix = runs("mixture")
    if mix:
        ref = f["stage_reference"]
        span = ref["loading_end"] - ref["start"]
        rb1, rb2 = (
            (ref["rearrangement_end"] - ref["start"]) / span,
            (ref["breakage_end"] - ref["start"]) / span,
        )
        b1, b2 = [r["stage_b1"] for r in mix], [r["stage_b2"] for r in mix]
        ordered = all(r["stages_ordered"] == 1 for r in mix)
        m1, m2 = (
            np.nanmean(b1) if np.isfinite(b1).any() else math.nan,
            np.nanmean(b2) if np.isfinite(b2).any() else math.nan,
        )
        near = abs(m1 - rb1) <= f["stage_tolerance"] and abs(m2 - rb2) <= f["stage_tolerance"]
        verdict = "yes" if ordered and near else "no"
        claim = f"rearrangement / breakage / elastic-plastic; b1 = {rb1:.2f}, b2 = {rb2:.2f} of loading"
        rows.append(
            _row(
                "F1",
                "end of rearrangement b1 (fraction of loading window)",
                b1,
                claim,
                verdict,
                detail=f"three ordered stages in {sum(r['stages_ordered'] == 1 for r in mix)} of "
                f"{len(mix)} runs",
            )
        )
        rows.append(_row("F1", "end of breakage b2 (fraction of loading window)", b2, claim, verdict))
        d_t = [r.get("t_broken_mcc", math.nan) - r.get("t_broken_pgs", math.nan) for r in mix]
        d_p = [r.get("p_broken_mcc", math.nan) - r.get("p_broken_pgs", math.nan) for r in mix]
        pct = int(round(100 * f["broken_fraction"]))
        rows.append(
            _row(
                "F2",
                f"t{pct}(MCC) - t{pct}(PGS) [s] after compaction start",
                d_t,
                "PGS bonds break before MCC bonds (> 0)",
                detail="t10 PGS "
                + ", ".join(f"{r.get('t_broken_pgs', math.nan):.3g}" for r in mix)
                + " s; MCC "
                + ", ".join(f"{r.get('t_broken_mcc', math.nan):.3g}" for r in mix)
                + " s",
            )
        )
        rows.append(
            _row("F2", f"p{pct}(MCC) - p{pct}(PGS) [Pa]", d_p, "PGS bonds break before MCC bonds (> 0)")
        )
        d_f = [r["fabric_peak"] - r["fabric_start"] for r in mix]
        rows.append(
            _row(
                "F3",
                "<n_z^2> strong network: peak - start of loading",
                d_f,
                "strong chains turn parallel to the loading direction (> 0)",
                detail="at peak " + ", ".join(f"{r['fabric_peak']:.3f}" for r in mix) + " (isotropic 1/3)",
            )
        )
    every = [v for _, v in sorted(metrics.items())]
    if every:
        sym = [r["arch_symmetry"] for r in every]
        m, lo, hi = _interval(sym)
        v = (
            "inconclusive"
            if not np.isfinite(lo)
            else "yes"
            if lo > f["arch_symmetry_min"]
            else "no"
            if hi < f["arch_symmetry_min"]
            else "inconclusive"
        )
        rows.append(
            _row(
                "F4",
                "arch symmetry 1 - |L+ - L-|/(L+ + L-) before the peak (all runs)",
                sym,
                f"two symmetric arches (> {f['arch_symmetry_min']})",
                v,
            )
        )
        rows.append(
            _row(
                "F4",
                "relative growth of arch curvature up to the peak (all runs)",
                [r["curvature_growth"] for r in every],
                "arch curvature grows (> 0)",
            )
        )
        uni = math.sqrt(0.5)
        dist = [r["crack_first_distance"] - uni for r in every]
        rows.append(
            _row(
                "F4",
                "median first-break distance from centre / R minus 0.71 (uniform)",
                dist,
                "crack starts near the centre (< 0)",
                positive=False,
                detail=f"bond breaks in {sum(r['crack_from_bonds'] == 1 for r in every)} of {len(every)} "
                "runs, else lost contacts",
            )
        )
        rows.append(
            _row(
                "F4",
                f"alignment of breaks on the loading diameter (|y| < {f['crack_band']} R; 0 uniform)",
                [r["crack_alignment"] for r in every],
                "crack runs along the loading diameter (> 0)",
            )
        )
    order = settings["particles"]["order"]
    groups, unbroken = broken_hardness("particles", order)
    if all(len(g) for g in groups):
        jt = st.jonckheere_terpstra(groups, seed=0)
        pw = st.pairwise_one_sided(groups, order)
        jt_rev = st.jonckheere_terpstra(groups[::-1], seed=0)
        reversed_pairs = [r for r in st.pairwise_one_sided(groups[::-1], order[::-1]) if r["p_holm"] < alpha]
        against = jt_rev["p"] < alpha or bool(reversed_pairs)
        means = ", ".join(f"{c} {np.mean(g) * 1e3:.3g}" for c, g in zip(order, groups, strict=True))
        rows.append(
            {
                "finding": "F5",
                "statistic": "Jonckheere-Terpstra p, hardness " + " > ".join(order),
                "value": jt["p"],
                "low": math.nan,
                "high": math.nan,
                "claim": " > ".join(order),
                "agrees": "yes" if jt["p"] < alpha else ("no" if against else "inconclusive"),
                "n": sum(len(g) for g in groups),
                "detail": unbroken
                + f"mean hardness [mN]: {means}; J = {jt['J']:g} (null mean {jt['J_mean']:g}); "
                + "; ".join(f"{r['pair']}: p_Holm {r['p_holm']:.3g}" for r in pw)
                + f"; reverse order: JT p {jt_rev['p']:.3g}"
                + "".join(f"; {r['pair']}: p_Holm {r['p_holm']:.3g}" for r in reversed_pairs)
                + _power_note(groups),
            }
        )
    shapes = settings["clusters"]["shapes"]
    groups, unbroken = broken_hardness("clusters", shapes)
    if all(len(g) for g in groups):
        te = st.tost_equivalence(groups, shapes, f["equivalence_margin"], alpha)
        rows.append(
            {
                "finding": "F6",
                "statistic": f"TOST p (all pairs), margin +-{f['equivalence_margin']:g} x "
                "pooled mean hardness",
                "value": te["p"],
                "low": math.nan,
                "high": math.nan,
                "claim": "outer shape has no significant effect (equivalent)",
                "agrees": _tost_verdict(te),
                "n": sum(len(g) for g in groups),
                "detail": unbroken
                + _too_few_note(te["too_few"])
                + f"margin {te['margin'] * 1e3:.3g} mN; largest |difference| "
                f"{te['max_abs_difference'] * 1e3:.3g} mN; means [mN]: "
                + ", ".join(f"{c} {np.mean(g) * 1e3:.3g}" for c, g in zip(shapes, groups, strict=True)),
            }
        )
    return rows


def _too_few_note(names: list) -> str:
    """The detail's lead when some shapes have fewer than two usable runs (TOST p is then NaN)."""
    if not names:
        return ""
    return f"too few runs (< 2) for {', '.join(names)}: their pairs untested, p undefined; "


def _power_note(groups, n_max: int = 60) -> str:
    """F5's planning figure: the seeds per shape that give the JT test 80 % power if the
    observed means and pooled scatter were the truth."""
    if min(len(g) for g in groups) < 2:
        return ""
    n80 = st.seeds_for_power(groups, 0.8, n_max=n_max)
    at = f"{n80}" if n80 is not None else f"more than {n_max}"
    now = st.jt_power(groups, max(len(g) for g in groups))
    return f"; seeds per shape for 80 % power at these means: {at} (JT power now {now:.2f})"


def _tost_verdict(te: dict) -> str:
    """yes: equivalence shown; no: some pair differs beyond the margin (its interval lies
    outside +-margin); else inconclusive (too few replicates, or intervals wider than the margin)."""
    if te["equivalent"]:
        return "yes"
    m = te["margin"]
    beyond = any(r["low"] > m or r["high"] < -m for r in te["pairs"] if np.isfinite(r["low"]))
    return "no" if beyond else "inconclusive"


TIME_SERIES = (
    "time",
    "upper_punch_pressure",
    "solid_fraction",
    "coordination_number",
    "intact_bonds",
    "force_chains",
    "fraction_in_force_chains",
    "strong_fabric_zz",
)


def study_dataset(runs: dict, settings: dict) -> xr.Dataset:
    """``runs = {(study, case, seed): open run dataset}`` -> the study variables (prefix
    ``study_``, dimension ``study_run``) and the findings table (dimension ``finding``)."""
    keys = sorted(runs)
    metrics = {k: run_metrics(runs[k], settings) for k in keys}
    rows = findings_table(metrics, settings)
    label = [f"{s}/{c}/seed{sd}" for s, c, sd in keys]
    data = {
        "study_name": (("study_run",), [k[0] for k in keys]),
        "study_case": (("study_run",), [k[1] for k in keys]),
        "study_seed": (("study_run",), np.array([k[2] for k in keys], np.int64), {"units": "1"}),
    }
    units = {"hardness": "N", "tensile_strength": "Pa", "max_pressure": "Pa"}
    for name in sorted({n for m in metrics.values() for n in m}):
        u = units.get(
            name,
            "s"
            if name.startswith("t_broken") or name.endswith("_time")
            else "Pa"
            if name.startswith("p_broken")
            else "1",
        )
        data[f"study_{name}"] = (
            ("study_run",),
            np.array([metrics[k].get(name, math.nan) for k in keys], float),
            {"units": u},
        )
    n_rec = max(int(np.sum(runs[k]["stage"].values == COMPACTION)) for k in keys)
    pairs = sorted({p for k in keys for p in runs[k]["bond_pair"].values.astype(str)})
    for var in TIME_SERIES + tuple(f"intact_bonds_{p}" for p in pairs):
        arr = np.full((len(keys), n_rec), np.nan)
        for a, k in enumerate(keys):
            c = _compaction(runs[k])
            if var in c:
                v = c[var] - (float(runs[k]["compaction_start_time"]) if var == "time" else 0.0)
                arr[a, : v.size] = v
        src = runs[keys[0]][var].attrs if var in runs[keys[0]] else {}
        data[f"study_compaction_{var}"] = (
            ("study_run", "study_record"),
            arr,
            {
                "units": src.get("units", "1"),
                "long_name": f"{src.get('long_name', var)} during compaction"
                + (" (time since compaction start)" if var == "time" else ""),
            },
        )
    data.update(_point_variables(runs, keys, metrics))
    shape = max(runs[k]["density_map"].shape for k in keys)
    dm = np.full((len(keys), *shape), np.nan)
    for a, k in enumerate(keys):
        m = runs[k]["density_map"].values
        dm[a, : m.shape[0], : m.shape[1]] = m
    data["study_density_map"] = (
        ("study_run", "study_ring", "study_layer"),
        dm,
        {"units": "1", "long_name": "r-z voxel solid fraction at peak compaction"},
    )
    cols = ("finding", "statistic", "claim", "agrees", "detail")
    for c in cols:
        data[f"finding_{c}"] = (("finding",), [str(r[c]) for r in rows])
    for c in ("value", "low", "high"):
        data[f"finding_{c}"] = (
            ("finding",),
            np.array([r[c] for r in rows], float),
            {"units": "1", "long_name": f"finding statistic ({c}); units in the statistic text"},
        )
    data["finding_n"] = (("finding",), np.array([r["n"] for r in rows], np.int64), {"units": "1"})
    coords = {"study_run": label, "study_point": [k for k, _ in POINTS]}
    corr = _particle_correlations(keys, metrics, data)
    if corr:
        coords["study_hardness_correlation"] = corr.pop("labels")
        data.update(corr)
    ds = xr.Dataset(data, coords=coords, attrs={"studies": " ".join(STUDIES)})
    for k, v in ds.variables.items():
        if v.dtype.kind in "fiub":
            v.attrs.setdefault("units", "1")
            v.attrs.setdefault("long_name", LONG_NAMES.get(k[len("study_") :], k.replace("_", " ")))
    return ds


AT_POINTS = " at the characteristic points of compaction"


def _point_variables(runs, keys, metrics) -> dict:
    """``study_point_<quantity> (study_run, study_point)``: the quantities of
    :data:`.characteristic.QUANTITIES` (and the intact fraction per bond pair) at each run's
    characteristic points."""
    arrays, n_pt = {}, len(POINTS)
    for a, k in enumerate(keys):
        ds = runs[k]
        b0 = {str(p): float(ds["bonds_at_compaction_start"].sel(bond_pair=p)) for p in ds["bond_pair"].values}
        vals = point_values(_compaction(ds), float(ds["compaction_start_time"]), point_times(metrics[k]), b0)
        for name, v in vals.items():
            arrays.setdefault(name, np.full((len(keys), n_pt), np.nan))[a] = v
    units = {q: u for q, u, _ in QUANTITIES}
    labels = {q: lab for q, _, lab in QUANTITIES}
    out = {}
    for name, arr in arrays.items():
        pair = name[len("intact_fraction_") :] if name.startswith("intact_fraction_") else ""
        long = f"intact {pair} bonds / those at compaction start" if pair else labels[name]
        out[f"study_point_{name}"] = (
            ("study_run", "study_point"),
            arr,
            {"units": units.get(name, "1"), "long_name": f"{long}{AT_POINTS}"},
        )
    out["study_point_time"] = (
        ("study_run", "study_point"),
        np.array([point_times(metrics[k]) for k in keys], float).reshape(len(keys), n_pt),
        {"units": "s", "long_name": "time of the point after compaction start (F1's boundaries)"},
    )
    return out


#: (quantity, point) pairs that the special-particle study's hardness is ranked against (Figs. 14-15)
CORRELATED = tuple(
    (q, p)
    for q in ("upper_punch_force", "force_chains", "coordination_number", "intact_fraction")
    for p in ("rearranged", "broken", "peak")
) + (("test_peak_intact_fraction", "test"), ("test_peak_strong_contacts", "test"))


def _particle_correlations(keys, metrics, data) -> dict:
    """Spearman correlations of the special-particle tablets' hardness (those that broke) with
    the quantities of :data:`CORRELATED` over the runs, pooled and within each shape (the
    shape's own level removed: the force-chain count grows with the members per primary, so the
    pooled correlation mixes the shape in); {} with fewer than 3 such runs."""
    sel = [a for a, k in enumerate(keys) if k[0] == "particles" and metrics[k].get("broke", 1.0) == 1.0]
    if len(sel) < 3:
        return {}
    h = np.array([metrics[keys[a]]["hardness"] for a in sel], float)
    pts = [k for k, _ in POINTS]
    values = {}
    labels = {q: lab for q, _, lab in QUANTITIES} | {
        "test_peak_intact_fraction": "intact bond fraction at the test's force peak",
        "test_peak_strong_contacts": "strong contacts at the test's force peak",
    }
    point_label = dict(POINTS)
    for q, p in CORRELATED:
        if p == "test":
            values[labels[q]] = np.array([metrics[keys[a]].get(q, math.nan) for a in sel], float)
        elif f"study_point_{q}" in data:
            values[f"{labels[q]} at the {point_label[p]}"] = data[f"study_point_{q}"][1][sel, pts.index(p)]
    shapes = np.array([keys[a][1] for a in sel])
    names = list(values)
    out = {"labels": names}
    for tag, res, how in (
        ("", hardness_correlations(h, values), "over all shapes"),
        ("within_", hardness_correlations(h, values, strata=shapes), "within each shape (ranks centred "
                                                                      "per shape, permuted within it)"),
    ):  # fmt: skip
        for key, dtype, long in (
            ("rho", float, "Spearman correlation of the particle tablets' hardness with it"),
            ("p", float, "two-sided permutation p-value of the rank correlation"),
            ("p_holm", float, "Holm-adjusted p over the correlations of the table"),
            ("n", np.int64, "tablets in the rank correlation (those that broke)"),
        ):
            out[f"study_hardness_corr_{tag}{key}"] = (
                ("study_hardness_correlation",),
                np.array([res[n][key] for n in names], dtype),
                {"units": "1", "long_name": f"{long}, {how}"},
            )
    return out


def characteristic_markdown(ds: xr.Dataset) -> str:
    """Two tables: the mixture's micromechanics at the characteristic points (mean and 95 %
    interval over the seeds; the source study's Table 2), and the rank correlations of the
    special-particle hardness with the micromechanics there (Figs. 14-15). '' without runs."""
    out = []
    names = ds["study_name"].values.astype(str) if "study_name" in ds else np.zeros(0, str)
    mix = names == "mixture"
    if mix.any() and "study_point_time" in ds:
        labels = [lab for _, lab in POINTS]
        out += [
            "## Mixture micromechanics at the characteristic points of compaction",
            "",
            "Mean [95 % interval] over the seeds; the points are F1's detected boundaries in each run "
            "(the source study's Table 2).",
            "",
            "| quantity | " + " | ".join(labels) + " |",
            "| --- |" + " --- |" * len(labels),
        ]
        scale = {"study_point_time": (1e3, "ms"), "study_point_upper_punch_pressure": (1e-3, "kPa"),
                 "study_point_upper_punch_force": (1e3, "mN")}  # fmt: skip
        order = ["study_point_time"] + [f"study_point_{q}" for q, _, _ in QUANTITIES]
        order += sorted(v for v in ds.data_vars if v.startswith("study_point_intact_fraction_"))
        for var in (v for v in order if v in ds):
            f, unit = scale.get(var, (1.0, ""))
            arr = ds[var].values[mix] * f
            if not np.isfinite(arr).any():
                continue
            cells = []
            for p in range(arr.shape[1]):
                m, lo, hi = _interval(arr[:, p])
                cells.append(f"{m:.3g}" + (f" [{lo:.3g}, {hi:.3g}]" if np.isfinite(lo) else ""))
            label = ds[var].attrs.get("long_name", var).replace(AT_POINTS, "")
            out.append(f"| {label}{f' [{unit}]' if unit else ''} | " + " | ".join(cells) + " |")
        out.append("")
    if "study_hardness_corr_rho" in ds:
        out += [
            "## Special-shaped particles: hardness against the micromechanics at the characteristic points",
            "",
            "Spearman rank correlation over the tablets that broke (all shapes and seeds), two-sided "
            "permutation p (the source study's Figs. 14-15); 'test' quantities at the hardness test's "
            "force peak.  'Within shape': ranked and centred within each shape and permuted within "
            "it, so a shape's own level (its hardness, its members per primary) does not count.",
            "",
            "| quantity | rho | p | p (Holm, over the table) | rho within shape | p | p (Holm) | n |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        within = "study_hardness_corr_within_rho" in ds
        for k, lab in enumerate(ds["study_hardness_correlation"].values.astype(str)):
            cells = [f"{float(ds[f'study_hardness_corr_{key}'][k]):.3g}" for key in ("rho", "p", "p_holm")]
            cells += [f"{float(ds[f'study_hardness_corr_within_{key}'][k]):.3g}" if within else "n/a"
                      for key in ("rho", "p", "p_holm")]  # fmt: skip
            out.append(f"| {lab} | " + " | ".join(cells) + f" | {int(ds['study_hardness_corr_n'][k])} |")
        out.append("")
    return "\n".join(out) + ("\n" if out else "")


LONG_NAMES = {
    "hardness": "diametrical-compression peak force of the study run",
    "broke": "1 when the tablet broke in the diametrical compression (F5 and F6 count only these)",
    "stage_b1": "end of rearrangement, fraction of the loading window (F1)",
    "stage_b2": "end of breakage, fraction of the loading window (F1)",
    "stages_ordered": "1 when three non-empty ordered compaction stages were found (F1)",
    "fabric_start": "<n_z^2> of the strong network at the first loaded record (F3)",
    "fabric_peak": "<n_z^2> of the strong network at the pressure peak (F3)",
    "arch_symmetry": "symmetry of the strong-contact load on both sides of the loading diameter (F4)",
    "curvature_growth": "relative growth of the arch curvature up to the peak force (F4)",
    "crack_first_distance": "median distance of the first breaks from the centre / tablet radius (F4)",
    "crack_alignment": "alignment of the breaks on the loading diameter, 0 uniform, 1 on it (F4)",
    "crack_from_bonds": "1: crack from bond breaks, 0: from lost contacts (F4)",
    "bed_layers": "thinnest tablet during compaction / primary diameter",
    "bonds_surviving": "fraction of the bonds intact at the start of compaction still intact at its end",
    "test_peak_intact_fraction": "intact bonds at the hardness test's force peak / bonds at compaction start",
    "test_peak_strong_contacts": "strong contacts (normal force above the mean) at the test's peak frame",
}

#: below this fraction of surviving bonds in every run the tablets are held by contact adhesion alone
FEW_BONDS = 0.05

#: below this many primary diameters at the peak a study's tablets are a squashed layer
THIN_BED = 3.0


def thin_bed_note(ds: xr.Dataset) -> str:
    """A warning naming each study whose median thinnest tablet is below :data:`THIN_BED`
    primary diameters ('' when none is, or the runs do not say)."""
    if "study_bed_layers" not in ds:
        return ""
    names, layers = ds["study_name"].values.astype(str), ds["study_bed_layers"].values
    thin = []
    for s in dict.fromkeys(names.tolist()):
        v = layers[(names == s) & np.isfinite(layers)]
        if v.size and np.median(v) < THIN_BED:
            thin.append(f"{s} {v.min():.1f}-{v.max():.1f}")
    if not thin:
        return ""
    return ("**Thin tablets:** at the peak the tablets are only " + ", ".join(thin) + " primary "
            f"diameters thick (below {THIN_BED:g}): a layer of a few squashed granules, not a bed, so "
            "hardness and force chains there describe that layer; more granules per die (the study's "
            "`granules`, or config/paper.yaml) make a tablet.")


def few_bonds_note(ds: xr.Dataset) -> str:
    """A warning when in every run fewer than :data:`FEW_BONDS` of the bonds survive compaction
    ('' otherwise, or when the runs do not say)."""
    if "study_bonds_surviving" not in ds:
        return ""
    v = ds["study_bonds_surviving"].values
    v = v[np.isfinite(v)]
    if not v.size or v.max() >= FEW_BONDS:
        return ""
    return (f"**Bonds:** at most {v.max():.1%} of the bonds survive compaction in any run (of those "
            "intact at its start), so the "
            "hardness tests (F4-F6) load tablets held by contact adhesion alone, not bonded "
            "clusters; the bond strengths are the template's, not calibrated.")


def findings_markdown(ds: xr.Dataset, scale_note: str = "") -> str:
    """The findings table in Markdown."""
    out = ["## Findings of the source study, measured", ""]
    for note in (scale_note, thin_bed_note(ds), few_bonds_note(ds)):
        if note:
            out += [note, ""]
    out += [
        "| finding | statistic | value [95 % interval] | study | agrees | n | detail |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k in range(ds.sizes.get("finding", 0)):
        v, lo, hi = (float(ds[f"finding_{c}"].values[k]) for c in ("value", "low", "high"))
        val = f"{v:.4g}" + (f" [{lo:.3g}, {hi:.3g}]" if np.isfinite(lo) else "")
        cells = (
            [str(ds[f"finding_{c}"].values[k]) for c in ("finding", "statistic")]
            + [val]
            + [str(ds[f"finding_{c}"].values[k]) for c in ("claim", "agrees")]
            + [str(int(ds["finding_n"].values[k])), str(ds["finding_detail"].values[k])]
        )
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out) + "\n"
