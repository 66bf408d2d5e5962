"""Report figures of the studies: micromechanics of the mixture vs time, hardness per case with
95 % intervals, strong contacts and crack paths of the hardness tests, the enlarged mid-plane
views of the mixture at the characteristic points (the source study's Fig. 10) and the special
particles' micromechanics with their hardness against it (Figs. 14-15)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .characteristic import POINTS  # noqa: E402
from .sections import unpack_section  # noqa: E402
from .statistics import mean_interval  # noqa: E402

__all__ = ["study_figures"]


def _micromechanics(runs, path, dpi):
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    mix = [(k, ds) for k, ds in sorted(runs.items()) if k[0] == "mixture"]
    panels = [
        ("upper_punch_pressure", "punch pressure [kPa]", 1e-3),
        ("coordination_number", "coordination Z", 1),
        ("strong_fabric_zz", "<n_z^2> strong network", 1),
        ("fraction_in_force_chains", "fraction in force chains", 1),
        ("solid_fraction", "solid fraction", 1),
    ]
    for key, ds in mix:
        m = ds["stage"].values == 1
        t = (ds["time"].values[m] - float(ds["compaction_start_time"])) * 1e3
        for ax, (var, label, f) in zip(axes.flat[[0, 1, 2, 4, 5]], panels, strict=True):
            ax.plot(t, ds[var].values[m] * f, label=f"seed {key[2]}")
            ax.set_ylabel(label)
        ax = axes.flat[3]
        for pair in ds["bond_pair"].values.astype(str):
            n0 = max(float(ds["bonds_total"].sel(bond_pair=pair)), 1.0)
            ax.plot(t, ds[f"intact_bonds_{pair}"].values[m] / n0, label=f"{pair} seed {key[2]}")
        ax.set_ylabel("intact bond fraction")
    axes.flat[2].axhline(1 / 3, color="k", lw=0.8, ls="--")
    for ax in axes.flat:
        ax.set_xlabel("time since compaction start [ms]")
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle("PGS + MCC mixture: micromechanics during compaction")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _hardness(runs, res, path, dpi):
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, study in zip(axes, ("particles", "clusters"), strict=True):
        cases = list(dict.fromkeys(k[1] for k in sorted(runs) if k[0] == study))
        cases = [
            c
            for c in ("quad", "triple", "dual", "spheroid", "sphere", "cylinder", "cube", "rhombohedron")
            if c in cases
        ]
        for x, c in enumerate(cases):
            h = [float(ds["hardness"]) * 1e3 for k, ds in runs.items() if k[0] == study and k[1] == c]
            m, lo, hi = mean_interval(h)
            err = None if not np.isfinite(lo) else [[m - lo], [hi - m]]
            ax.bar(x, m, yerr=err, capsize=4, color="C0" if study == "particles" else "C1")
            ax.plot(np.full(len(h), x), h, "k.", ms=4)
        ax.set_xticks(range(len(cases)), cases)
        ax.set_ylabel("hardness (peak force) [mN]")
        ax.set_title({"particles": "special-shaped primaries", "clusters": "special-shaped clusters"}[study])
    fig.suptitle("Hardness per case: mean, 95 % interval over seeds, replicates")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _cracks(runs, path, dpi):
    picks = []
    for study in ("mixture", "particles", "clusters"):
        keys = [k for k in sorted(runs) if k[0] == study]
        if keys:
            picks.append(keys[0])
    fig, axes = plt.subplots(1, max(len(picks), 1), figsize=(4.2 * max(len(picks), 1), 4.2), squeeze=False)
    for ax, key in zip(axes[0], picks, strict=False):
        ds = runs[key]
        r = float(ds["tablet_radius"]) * 1e3
        pts, f = ds["peak_chain_yz"].values * 1e3, ds["peak_chain_force"].values
        if f.size:
            ax.scatter(
                pts[:, 0], pts[:, 1], s=40 * f / f.max(), c="0.5", alpha=0.6, label="strong contacts at peak"
            )
        if ds.sizes.get("test_break", 0) >= 3:
            cp, ct, what = ds["test_break_yz"].values * 1e3, ds["test_break_time"].values, "bond breaks"
        else:
            cp, ct, what = ds["lost_yz"].values * 1e3, ds["lost_time"].values, "pairs lost or opened"
            ff = ds["frame_force"].values
            if ff.size and ff.max() > 0:  # once the plates load the tablet (as the findings)
                keep = ct > float(ds["frame_time"].values[np.argmax(ff >= 0.05 * ff.max())])
                cp, ct = cp[keep], ct[keep]
        if ct.size:
            sc = ax.scatter(cp[:, 0], cp[:, 1], c=(ct - ct.min()) * 1e3, s=8, cmap="viridis", label=what)
            fig.colorbar(sc, ax=ax, shrink=0.7, label="time in test [ms]")
        ax.add_patch(plt.Circle((0, 0), r, fill=False, color="k"))
        ax.plot([0, 0], [-r, r], "r--", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(-1.1 * r, 1.1 * r)
        ax.set_ylim(-1.1 * r, 1.1 * r)
        ax.set_xlabel("y [mm]")
        ax.set_ylabel("z (loading) [mm]")
        ax.set_title(f"{key[0]}/{key[1]} seed {key[2]}", fontsize=9)
        ax.legend(fontsize=6, loc="lower left")
    fig.suptitle("Hardness test: force chains at the peak and crack path")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


SPECIES_COLOURS = ("#d9a441", "#4a7fb5", "#7fb069", "#b56576")


def _draw_section(ax, sec, window=None):
    """Cut circles coloured by species, intact bonds (thin black) and strong contacts (red,
    width by force; normal force above the tablet's mean) of one section; mm."""
    from matplotlib.collections import EllipseCollection, LineCollection

    yz, r = sec["yz"] * 1e3, sec["radius"] * 1e3
    if window is not None:
        (y0, y1), (z0, z1) = window
        pad = r.max() if r.size else 0.0
        vis = (yz[:, 0] > y0 - pad) & (yz[:, 0] < y1 + pad) & (yz[:, 1] > z0 - pad) & (yz[:, 1] < z1 + pad)
    else:
        vis = np.ones(r.size, bool)
    cols = [SPECIES_COLOURS[int(k) % len(SPECIES_COLOURS)] for k in sec["species"][vis]]
    ax.add_collection(EllipseCollection(2 * r[vis], 2 * r[vis], 0.0, units="xy", offsets=yz[vis],
                                        transOffset=ax.transData, facecolors=cols, edgecolors="0.3",
                                        linewidths=0.2, alpha=0.8))  # fmt: skip
    a, b, f = sec["a"], sec["b"], sec["force"]
    show = vis[a] & vis[b] if a.size else np.zeros(0, bool)
    bond = (sec["bond"] == 1) & show
    strong = (sec["bond"] == 0) & show & (f > sec["mean_force"])
    if bond.any():
        ax.add_collection(LineCollection(np.stack([yz[a[bond]], yz[b[bond]]], 1), colors="k", linewidths=0.5))
    if strong.any():
        w = 0.6 + 2.4 * np.clip(f[strong] / max(float(f[strong].max()), 1e-300), 0, 1)
        seg = np.stack([yz[a[strong]], yz[b[strong]]], 1)
        ax.add_collection(LineCollection(seg, colors="r", linewidths=w))
    ax.set_aspect("equal")


def _nearest_sections(ds, t_points):
    """Index of the section nearest each characteristic time (absolute [s]); -1 where none."""
    st = ds["section_time"].values
    return [int(np.argmin(np.abs(st - t))) if np.isfinite(t) and st.size else -1 for t in t_points]


def _enlarged(runs, res, path, dpi):
    keys = [k for k in sorted(runs) if k[0] == "mixture" and "section_time" in runs[k]]
    fig, axes = plt.subplots(3, len(POINTS), figsize=(3.4 * len(POINTS), 10.0), squeeze=False)
    if not keys:
        for ax in axes.flat:
            ax.axis("off")
        axes[0, 0].text(0.0, 0.5, "no mixture run with sections (studies.sections: 0?)")
    else:
        key = keys[0]
        ds = runs[key]
        label = f"{key[0]}/{key[1]}/seed{key[2]}"
        t0 = float(ds["compaction_start_time"])
        tp = res["study_point_time"].sel(study_run=label).values if "study_point_time" in res else []
        idx = _nearest_sections(ds, t0 + np.asarray(tp, float))
        radius = 0.5 * float(json_die_diameter(ds)) * 1e3
        maps = ds["section_density_map"].values if "section_density_map" in ds else np.zeros(1)
        vmax = max(float(np.nanmax(maps)), 1e-3)
        for col, ((_, name), k, t_pt) in enumerate(zip(POINTS, idx, tp, strict=True)):
            top, bottom, field = axes[0, col], axes[1, col], axes[2, col]
            if k < 0:
                top.set_title(f"{name}: not detected", fontsize=9)
                for ax in (top, bottom, field):
                    ax.axis("off")
                continue
            sec = unpack_section(ds, k)
            _draw_section(top, sec)
            z = sec["yz"][:, 1] * 1e3
            zc = 0.5 * (z.min() + z.max()) if z.size else 0.0
            half = 0.35 * radius
            win = ((-half, half), (zc - half, zc + half))
            box = plt.Rectangle((win[0][0], win[1][0]), 2 * half, 2 * half, fill=False, color="b", lw=1)
            top.add_patch(box)
            top.set_xlim(-1.05 * radius, 1.05 * radius)
            if z.size:
                top.set_ylim(z.min() - 0.05 * radius, z.max() + 0.05 * radius)
            dt = (sec["time"] - t0) * 1e3
            top.set_title(f"{name}\nt = {dt:.3g} ms (point {t_pt * 1e3:.3g} ms)", fontsize=8)
            _draw_section(bottom, sec, win)
            bottom.set_xlim(*win[0])
            bottom.set_ylim(*win[1])
            bottom.set_title("enlarged (blue box)", fontsize=8)
            for ax in (top, bottom):
                ax.set_xlabel("y [mm]")
                ax.set_ylabel("z [mm]")
            if "section_density_map" in ds:
                re, ze = ds["section_ring_edge"].values * 1e3, ds["section_layer_edge"].values * 1e3
                c = ds["section_density_map"].values[k].T
                mesh = field.pcolormesh(re, ze, c, vmin=0.0, vmax=vmax, cmap="magma")
                field.set_xlabel("r [mm]")
                field.set_ylabel("z [mm]")
                field.set_title("r-z solid fraction", fontsize=8)
                fig.colorbar(mesh, ax=field, shrink=0.8)
            else:
                field.axis("off")
        names = ds.attrs.get("species", "").split()
        handles = [plt.Line2D([], [], marker="o", ls="", color=SPECIES_COLOURS[i % 4], label=n)
                   for i, n in enumerate(names)]  # fmt: skip
        handles += [plt.Line2D([], [], color="k", lw=0.5, label="intact bond"),
                    plt.Line2D([], [], color="r", lw=2, label="strong contact")]  # fmt: skip
        axes[0, 0].legend(handles=handles, fontsize=6, loc="upper left")
        fig.suptitle(f"Mid-plane section (x = 0) of {label} at the characteristic points of compaction")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def json_die_diameter(ds) -> float:
    """The run's die diameter [m] from its config attribute."""
    import json

    from dem.units import parse_quantity

    cfg = json.loads(ds.attrs["config"])
    return float(parse_quantity(cfg["press"]["tooling"]["diameter"], "length", "press.tooling.diameter"))


PARTICLE_ORDER = ("quad", "triple", "dual", "spheroid")


def _particles(runs, res, path, dpi):
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    keys = [k for k in sorted(runs) if k[0] == "particles"]
    cases = [c for c in PARTICLE_ORDER if any(k[1] == c for k in keys)]
    series = (("upper_punch_force", "punch force [mN]", 1e3), ("force_chains", "force chains", 1),
              ("intact_bonds", "intact bond fraction", None))  # fmt: skip
    for ci, case in enumerate(cases):
        colour = f"C{ci}"
        for si, key in enumerate(k for k in keys if k[1] == case):
            ds = runs[key]
            m = ds["stage"].values == 1
            t = (ds["time"].values[m] - float(ds["compaction_start_time"])) * 1e3
            for ax, (var, label, f) in zip(axes[0], series, strict=True):
                v = ds[var].values[m].astype(float)
                if f is None:
                    n0 = float(ds["bonds_at_compaction_start"].values.sum())
                    v, f = v / max(n0, 1.0), 1.0
                ok = np.isfinite(v)
                ax.plot(t[ok], v[ok] * f, color=colour, lw=0.8, alpha=0.8, label=case if si == 0 else None)
                ax.set_ylabel(label)
                ax.set_xlabel("time since compaction start [ms]")
            ht = (ds["hardness_time"].values - float(ds["hardness_start_time"])) * 1e3
            axes[1, 0].plot(ht, ds["hardness_force"].values * 1e3, color=colour, lw=0.8,
                            label=case if si == 0 else None)  # fmt: skip
    axes[1, 0].set_xlabel("time in the hardness test [ms]")
    axes[1, 0].set_ylabel("plate force [mN]")
    labels = res["study_run"].values.astype(str) if "study_run" in res.coords else np.zeros(0, str)
    marks = ("o", "s", "^", "D")
    against = (
        (axes[1, 1], "study_point_force_chains", "force chains at the point"),
        (axes[1, 2], "study_point_intact_fraction", "intact bond fraction at the point"),
    )
    for ax, var, xlabel in against:
        if var not in res:
            ax.axis("off")
            continue
        for ci, case in enumerate(cases):
            rows = [i for i, lab in enumerate(labels) if lab.startswith(f"particles/{case}/")]
            broke = res["study_broke"].values[rows] == 1 if "study_broke" in res else np.ones(len(rows), bool)
            rows = [r for r, b in zip(rows, broke, strict=True) if b]
            h = res["study_hardness"].values[rows] * 1e3
            for pi in range(1, len(POINTS)):
                ax.plot(res[var].values[rows, pi], h, marks[pi], color=f"C{ci}", ms=5, alpha=0.8)
        handles = [plt.Line2D([], [], color=f"C{ci}", lw=4, label=c) for ci, c in enumerate(cases)]
        handles += [plt.Line2D([], [], marker=marks[pi], ls="", color="0.3", label=POINTS[pi][1])
                    for pi in range(1, len(POINTS))]  # fmt: skip
        ax.set_xlabel(xlabel)
        ax.set_ylabel("hardness [mN]")
        ax.legend(handles=handles, fontsize=6)
    for ax in axes[0]:
        if ax.lines:
            ax.legend(fontsize=7)
    if axes[1, 0].lines:
        axes[1, 0].legend(fontsize=7)
    fig.suptitle("Special-shaped particles: compaction and hardness test (one line per run);\n"
                 "hardness of the tablets that broke against force chains and bonds at the characteristic "
                 "points", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def study_figures(runs: dict, res, paths, dpi: int = 110) -> None:
    """``paths``: micromechanics, hardness, crack_paths, enlarged_view, particles_micromechanics
    PNG files."""
    _micromechanics(runs, paths[0], dpi)
    _hardness(runs, res, paths[1], dpi)
    _cracks(runs, paths[2], dpi)
    _enlarged(runs, res, paths[3], dpi)
    _particles(runs, res, paths[4], dpi)
