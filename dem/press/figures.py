"""Figures of a press run file (``dem.press.dataset``) as PNG files, drawn with matplotlib's Agg
canvas (no display, no pyplot state).

* ``punch_forces.png``: upper, lower punch and die axial force vs time, stages shaded, the
  compaction stage boundaries (end of rearrangement, of breakage, of loading) marked;
* ``pressure_densification.png``: upper punch pressure vs volume reduction C = (V0 - V) / V0
  (V0: tablet volume at the first compaction record with upper punch force > 0) and vs solid
  fraction, loading and unloading;
* ``micromechanics.png``: coordination numbers Z and Z_m, strong force chains (count, fraction
  of particles in chains) and intact bonds (total, per species pair) vs time;
* ``hardness.png``: diametrical-compression force vs plate displacement per tablet, peaks marked;
* ``tabletability.png`` (two or more tablets with results): tensile strength vs max pressure;
* per snapshot ``snapshot_<name>_density.png``: solid fraction on an r-z grid of rings about
  the tablet axis (voxel method, ``dem.analysis.density_field``); for a turned tablet
  (``broken``: axis along x) a y-z map of a slab through the mid-thickness;
* per snapshot ``snapshot_<name>_chains.png``: particles of a slab of half-width 2 r_mean
  through the tablet centre (|y| < 2 r_mean, drawn in x-z; turned tablets |x - x_c| <
  2 r_mean, drawn in y-z) coloured by sigma_1, force-chain members outlined, contact forces as
  segments of width proportional to |F|.

Lengths are drawn in mm, times in ms; forces and stresses with an SI prefix chosen per figure.
Every file is written under a temporary name and renamed, so a rerun overwrites atomically (and
removes a run-level figure it has no data for).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..analysis.density_field import cartesian_voxel_fraction, cylindrical_voxel_fraction
from .dataset import load_press_run

__all__ = ["press_figures", "volume_reduction", "RUN_FIGURES", "TURNED_SNAPSHOTS"]

RUN_FIGURES = ("punch_forces.png", "pressure_densification.png", "micromechanics.png", "hardness.png",
               "tabletability.png")  # fmt: skip
TURNED_SNAPSHOTS = ("broken",)  # taken after the hardness test turned the tablet (axis along x)
MAX_VOXELS = 2.0e7  # cap on the voxels of one density map (keeps a map well under a second)
_PREFIXES = ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))
_STAGE_COLOURS = ("#dddddd", "#fde0c5", "#d6e9f8", "#dff2d8", "#efe0f5", "#f8f3c8")
_MM, _MS = 1e3, 1e3


def _scale(values, unit: str) -> tuple[float, str]:
    """``(factor, label)``: divide by ``factor`` to express ``values`` in ``label`` (e.g. kPa)."""
    v = np.abs(np.asarray(values, float))
    m = float(np.nanmax(v)) if v.size and np.isfinite(v).any() else 0.0
    for f, p in _PREFIXES:
        if m >= f:
            return f, p + unit
    return (1.0, unit) if m == 0.0 else (_PREFIXES[-1][0], _PREFIXES[-1][1] + unit)


def _save(fig: Figure, path: Path) -> Path:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        fig.savefig(tmp, format="png", dpi=120)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _stage_names(ds: xr.Dataset) -> list[str]:
    return str(ds.attrs.get("stages", "fill compaction unloading ejection rest hardness")).split()


def _stage_spans(ds: xr.Dataset) -> list[tuple[str, float, float]]:
    """Contiguous runs of one stage: ``(name, first record time, next run's first time)`` [s]."""
    if "stage" not in ds or ds.sizes.get("record", 0) == 0:
        return []
    names, st, t = _stage_names(ds), ds["stage"].values.astype(int), ds["time"].values
    cut = np.flatnonzero(np.diff(st)) + 1
    starts, ends = np.r_[0, cut], np.r_[cut, len(st)]
    return [(names[st[a]] if 0 <= st[a] < len(names) else str(st[a]), float(t[a]),
             float(t[b] if b < len(t) else t[-1])) for a, b in zip(starts, ends, strict=True)]  # fmt: skip


def _shade(ax, ds: xr.Dataset, label: bool = True) -> None:
    names = _stage_names(ds)
    for name, t0, t1 in _stage_spans(ds):
        colour = _STAGE_COLOURS[names.index(name) % len(_STAGE_COLOURS)] if name in names else "#eeeeee"
        ax.axvspan(t0 * _MS, t1 * _MS, color=colour, alpha=0.6, lw=0, zorder=0)
        if label:
            ax.text(0.5 * (t0 + t1) * _MS, 1.0, name, transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=7, clip_on=False)  # fmt: skip


_BOUNDARIES = (("rearrangement_end_time", "end of rearrangement", ":"),
               ("breakage_end_time", "end of cluster breakage", "--"),
               ("loading_end_time", "end of loading (peak)", "-."))  # fmt: skip


def _boundaries(ax, ds: xr.Dataset) -> None:
    for key, text, style in _BOUNDARIES:
        if key in ds and np.isfinite(float(ds[key])):
            ax.axvline(float(ds[key]) * _MS, color="k", ls=style, lw=0.9, label=text)


def _series(ds, key):
    return ds[key].values.astype(float) if key in ds else None


def _punch_forces(ds, out: Path) -> Path | None:
    keys = [("upper_punch_force", "upper punch"), ("lower_punch_force", "lower punch"),
            ("die_axial_force", "die wall, axial")]  # fmt: skip
    keys = [(k, lab) for k, lab in keys if k in ds]
    if not keys or ds.sizes.get("record", 0) == 0:
        return None
    t = ds["time"].values * _MS
    f, unit = _scale(np.concatenate([ds[k].values for k, _ in keys]), "N")
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    _shade(ax, ds)
    for k, lab in keys:
        ax.plot(t, ds[k].values / f, lw=1.2, label=lab)
    _boundaries(ax, ds)
    ax.set(xlabel="time [ms]", ylabel=f"force [{unit}]", xlim=(t[0], t[-1]))
    ax.legend(fontsize=8)
    return _save(fig, out / "punch_forces.png")


def _stage_records(ds, stage: str) -> np.ndarray:
    names = _stage_names(ds)
    return np.flatnonzero(ds["stage"].values == names.index(stage)) if stage in names else np.zeros(0, int)


def volume_reduction(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """``(records, C)``: the compaction records from the first with upper punch force > 0 on,
    and the volume reduction C = (V0 - V) / V0 [1] at them, V0 the tablet volume at the first."""
    comp = _stage_records(ds, "compaction")
    loaded = np.flatnonzero(ds["upper_punch_force"].values[comp] > 0)
    if loaded.size == 0:
        return np.zeros(0, int), np.zeros(0)
    comp = comp[loaded[0]:]
    v = ds["tablet_volume"].values.astype(float)
    return comp, (v[comp[0]] - v[comp]) / v[comp[0]]


def _pressure_densification(ds, out: Path) -> Path | None:
    need = ("stage", "upper_punch_force", "upper_punch_pressure", "tablet_volume", "solid_fraction")
    if any(k not in ds for k in need) or ds.sizes.get("record", 0) == 0:
        return None
    comp, c_comp = volume_reduction(ds)
    if comp.size == 0:
        return None
    unl = _stage_records(ds, "unloading")
    p, v, phi = (ds[k].values.astype(float) for k in need[2:])
    v0 = v[comp[0]]
    f, unit = _scale(p[np.r_[comp, unl]], "Pa")
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    a, b = fig.subplots(1, 2, sharey=True)
    for idx, c, lab, style in ((comp, c_comp, "compaction", "-"),
                               (unl, (v0 - v[unl]) / v0, "unloading", "--")):  # fmt: skip
        if idx.size:
            a.plot(c, p[idx] / f, style, lw=1.2, label=lab)
            b.plot(phi[idx], p[idx] / f, style, lw=1.2, label=lab)
    a.set(xlabel=f"volume reduction C = (V0 - V) / V0 [1]  (V0 = {v0 * 1e9:.4g} mm³)",
          ylabel=f"upper punch pressure [{unit}]")  # fmt: skip
    b.set(xlabel="solid fraction [1]")
    a.legend(fontsize=8)
    return _save(fig, out / "pressure_densification.png")


def _micromechanics(ds, out: Path) -> Path | None:
    if ds.sizes.get("record", 0) == 0:
        return None
    t = ds["time"].values * _MS
    fig = Figure(figsize=(8, 8.5), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axs):
        _shade(ax, ds, label=k == 0)
    ax = axs[0]
    for key, lab in (("coordination_number", "Z = 2 Nc / Np"),
                     ("mechanical_coordination_number", "Z_m (rattlers excluded)")):  # fmt: skip
        if key in ds:
            ax.plot(t, ds[key].values, lw=1.2, label=lab)
    _boundaries(ax, ds)
    ax.set(ylabel="coordination number [1]")
    ax.legend(fontsize=8)
    ax = axs[1]
    if "force_chains" in ds:  # only the records that carry chains (press.force_chain_interval)
        has = np.isfinite(ds["force_chains"].values)
        ax.plot(t[has], ds["force_chains"].values[has], color="C0", lw=1.2, label="force chains")
    ax.set_ylabel("strong force chains [1]", color="C0")
    if "fraction_in_force_chains" in ds:
        tw = ax.twinx()
        has = np.isfinite(ds["fraction_in_force_chains"].values)
        tw.plot(t[has], ds["fraction_in_force_chains"].values[has], color="C3", lw=1.0)
        tw.set_ylabel("fraction of particles in chains [1]", color="C3")
    ax = axs[2]
    if "intact_bonds" in ds:
        ax.plot(t, ds["intact_bonds"].values, color="k", lw=1.4, label="all")
    pairs = sorted(k for k in ds.data_vars if k.startswith("intact_bonds_"))
    if len(pairs) == 1 and "intact_bonds" in ds:  # one species pair: the total is that pair
        ax.lines[-1].set_label(f"all ({pairs[0][len('intact_bonds_'):]})")
    elif pairs:
        for k in pairs:
            ax.plot(t, ds[k].values, lw=1.0, ls="--", label=k[len("intact_bonds_"):])
    ax.set(ylabel="intact bonds [1]", xlabel="time [ms]", xlim=(t[0], t[-1]))
    if "intact_bonds" in ds or pairs:
        ax.legend(fontsize=8, title="species pair" if pairs else None, title_fontsize=8)
    return _save(fig, out / "micromechanics.png")


def _hardness(ds, out: Path) -> Path | None:
    if "hardness_force" not in ds or not np.isfinite(ds["hardness_force"].values).any():
        return None
    d, f = ds["hardness_displacement"].values, ds["hardness_force"].values
    fs, unit = _scale(f, "N")
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot()
    for k, name in enumerate(ds["tablet"].values):
        ok = np.isfinite(d[k]) & np.isfinite(f[k])
        if not ok.any():
            continue
        (line,) = ax.plot(d[k, ok] * 1e6, f[k, ok] / fs, lw=1.2, label=str(name))
        h = float(ds["hardness"].values[k]) if "hardness" in ds else math.nan
        x = float(ds["peak_displacement"].values[k]) if "peak_displacement" in ds else math.nan
        if not (np.isfinite(h) and np.isfinite(x)):  # no result (e.g. no break): the curve's maximum
            j = int(np.argmax(np.where(ok, f[k], -np.inf)))
            x, h = d[k, j], f[k, j]
        ax.plot(x * 1e6, h / fs, "o", color=line.get_color(), ms=6, mfc="none")
    ax.plot([], [], "ko", mfc="none", label="peak (hardness)")
    ax.set(xlabel="plate displacement [µm]", ylabel=f"plate force [{unit}]")
    ax.legend(fontsize=8)
    return _save(fig, out / "hardness.png")


def _tabletability(ds, out: Path) -> Path | None:
    if "tensile_strength" not in ds or "max_pressure" not in ds:
        return None
    p, s = ds["max_pressure"].values.astype(float), ds["tensile_strength"].values.astype(float)
    ok = np.isfinite(p) & np.isfinite(s)
    if ok.sum() < 2:
        return None
    names = ds["tablet"].values[ok]
    p, s = p[ok], s[ok]
    order = np.argsort(p)
    fp, up = _scale(p, "Pa")
    fs, us = _scale(s, "Pa")
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(p[order] / fp, s[order] / fs, "o-", lw=1.2)
    for x, y, n in zip(p / fp, s / fs, names, strict=True):
        ax.annotate(str(n), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set(xlabel=f"max upper punch pressure [{up}]", ylabel=f"tensile strength [{us}]")
    ax.set(xlim=(0, 1.15 * p.max() / fp), ylim=(0, max(1.15 * s.max() / fs, 1e-12)))
    return _save(fig, out / "tabletability.png")


def _is_turned(name: str) -> bool:
    return any(name == t or name.startswith(t + "_") for t in TURNED_SNAPSHOTS)


def _voxel(lo, hi, rmin) -> float:
    """Voxel edge [m]: d_min / 10, coarser where the box would hold more than MAX_VOXELS."""
    return max(0.2 * rmin, (float(np.prod(np.asarray(hi) - np.asarray(lo))) / MAX_VOXELS) ** (1 / 3))


def _density_map(name, snap, out: Path) -> Path | None:
    x, r = snap["position"].values, snap["radius"].values
    if len(r) == 0:
        return None
    rm, lo, hi = float(r.mean()), (x - r[:, None]).min(0), (x + r[:, None]).max(0)
    if _is_turned(name):  # y-z map of the mid-thickness slab (the tablet axis is x)
        xc = 0.5 * (lo[0] + hi[0])
        w = min(hi[0] - lo[0], 4 * rm)
        ny, nz = (int(np.clip(np.ceil((hi[k] - lo[k]) / (2 * rm)), 2, 60)) for k in (1, 2))
        a = ((hi[1] - lo[1]) / ny, (hi[2] - lo[2]) / nz)
        low = (xc - w / 2, lo[1], lo[2])
        frac = cartesian_voxel_fraction(x, r, low, (w, *a), (1, ny, nz),
                                        voxel_size=_voxel(low, (xc + w / 2, hi[1], hi[2]), r.min()))[0]
        h_edges, v_edges = lo[1] + a[0] * np.arange(ny + 1), lo[2] + a[1] * np.arange(nz + 1)
        labels = ("y [mm]", "z [mm]")
        where = f"slab |x - x_c| < {w / 2 * _MM:.3g} mm"
    else:  # rings about the vertical axis through the tablet centre
        c = 0.5 * (lo[:2] + hi[:2])
        outer = float((np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) + r).max())
        nr = int(np.clip(np.ceil(outer / rm), 4, 40))
        nz = int(np.clip(np.ceil((hi[2] - lo[2]) / rm), 2, 60))
        dr, dz = outer / nr, (hi[2] - lo[2]) / nz
        box = ((c[0] - outer, c[1] - outer, lo[2]), (c[0] + outer, c[1] + outer, hi[2]))
        frac = cylindrical_voxel_fraction(x, r, c, lo[2], dr, nr, dz, nz, voxel_size=_voxel(*box, r.min()))
        h_edges, v_edges = dr * np.arange(nr + 1), lo[2] + dz * np.arange(nz + 1)
        labels = ("r [mm]", "z [mm]")
        where = "rings about the tablet axis"
    aspect = (v_edges[-1] - v_edges[0]) / (h_edges[-1] - h_edges[0])
    fig = Figure(figsize=(7, float(np.clip(5.5 * aspect + 1.3, 2.5, 8.0))), layout="constrained")
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(h_edges * _MM, v_edges * _MM, frac.T, vmin=0.0, vmax=1.0, cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="solid fraction [1]", shrink=min(1.0, 0.4 + aspect))
    ax.set(xlabel=labels[0], ylabel=labels[1], aspect="equal",
           title=f"{name}, t = {float(snap.attrs.get('time', math.nan)) * _MS:.4g} ms: solid fraction, "
                 f"{where}")
    ax.title.set_fontsize(9)
    return _save(fig, out / f"snapshot_{name}_density.png")


def _chain_picture(name, snap, out: Path) -> Path | None:
    x, r = snap["position"].values, snap["radius"].values
    if len(r) == 0:
        return None
    rm = float(r.mean())
    lo, hi = (x - r[:, None]).min(0), (x + r[:, None]).max(0)
    depth, (u, v) = (0, (1, 2)) if _is_turned(name) else (1, (0, 2))
    mid = 0.5 * (lo[depth] + hi[depth])
    sel = np.abs(x[:, depth] - mid) < 2 * rm
    if not sel.any():
        return None
    s1 = snap["sigma_1"].values
    chain = snap["in_force_chain"].values.astype(bool) if "in_force_chain" in snap else np.zeros(len(r), bool)
    top = float(np.percentile(s1[sel], 99))  # colour scale [0, 99th percentile]
    fs, unit = _scale(top, "Pa")
    vmax = max(top, 1e-300) / fs
    aspect = (hi[v] - lo[v] + 2 * rm) / (hi[u] - lo[u] + 2 * rm)
    fig = Figure(figsize=(8, float(np.clip(6.5 * aspect + 1.6, 3.0, 9.0))), layout="constrained")
    ax = fig.add_subplot()
    idx = np.flatnonzero(sel)
    xy = np.column_stack([x[idx, u], x[idx, v]]) * _MM
    d = 2 * r[idx] * _MM
    circles = EllipseCollection(d, d, np.zeros(len(idx)), units="xy", offsets=xy,
                                offset_transform=ax.transData, cmap="viridis")  # fmt: skip
    circles.set_array(s1[idx] / fs)
    circles.set_clim(0.0, vmax)
    circles.set_edgecolor(np.where(chain[idx, None], [[0.85, 0.1, 0.1, 1.0]], [[0.3, 0.3, 0.3, 0.6]]))
    circles.set_linewidth(np.where(chain[idx], 1.6, 0.3))
    ax.add_collection(circles)
    fig.colorbar(circles, ax=ax, label=f"σ1 [{unit}]", shrink=min(1.0, 0.3 + aspect))
    handles = [Line2D([], [], ls="none", marker="o", mfc="none", mec=(0.85, 0.1, 0.1), mew=1.6,
                      label="in a strong force chain")]  # fmt: skip
    if "contact_i" in snap and snap.sizes.get("contact", 0):
        ci, cj = snap["contact_i"].values, snap["contact_j"].values
        both = sel[ci] & sel[cj]
        fmag = np.linalg.norm(snap["contact_force"].values, axis=1)[both]
        if both.any() and fmag.max() > 0:
            segs = np.stack([x[ci[both]][:, [u, v]], x[cj[both]][:, [u, v]]], axis=1) * _MM
            ax.add_collection(LineCollection(segs, linewidths=3.0 * fmag / fmag.max(), colors="k",
                                             alpha=0.8, zorder=3))  # fmt: skip
            ff, fu = _scale(fmag.max(), "N")
            handles.append(Line2D([], [], color="k", lw=3.0,
                                  label=f"contact force, width ∝ |F| (max {fmag.max() / ff:.3g} {fu})"))
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", ncols=2)
    pad = rm * _MM
    ax.set(xlim=(lo[u] * _MM - pad, hi[u] * _MM + pad), ylim=(lo[v] * _MM - pad, hi[v] * _MM + pad),
           aspect="equal", xlabel=f"{'xyz'[u]} [mm]", ylabel=f"{'xyz'[v]} [mm]",
           title=f"{name}, t = {float(snap.attrs.get('time', math.nan)) * _MS:.4g} ms: σ1 = most compressive "
                 f"principal Love-Weber stress,\n{int(sel.sum())} particles with |{'xyz'[depth]} - "
                 f"{'xyz'[depth]}_c| < {2 * rm * _MM:.3g} mm")
    ax.title.set_fontsize(9)
    return _save(fig, out / f"snapshot_{name}_chains.png")


def press_figures(path_or_dataset, out_dir, snapshots: dict | None = None) -> list[Path]:
    """Write the figures of a press run (see the module docstring) into ``out_dir``; returns
    the paths written.  ``path_or_dataset``: a run file or its dataset (``snapshots``
    ``{name: Dataset}``, default those of the file a dataset was opened from)."""
    ds, snaps = load_press_run(path_or_dataset, snapshots)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_punch_forces(ds, out), _pressure_densification(ds, out), _micromechanics(ds, out),
             _hardness(ds, out), _tabletability(ds, out)]  # fmt: skip
    for name, snap in snaps.items():
        paths += [_density_map(name, snap, out), _chain_picture(name, snap, out)]
    for name in RUN_FIGURES:  # a figure this run has no data for: no stale file from an earlier run
        if out / name not in paths:
            (out / name).unlink(missing_ok=True)
    return [p for p in paths if p is not None]

