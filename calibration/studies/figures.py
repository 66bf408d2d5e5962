"""Report figures of the studies: micromechanics of the mixture vs time, hardness per case with
95 % intervals, strong contacts and crack paths of the hardness tests."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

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


def study_figures(runs: dict, res, paths, dpi: int = 110) -> None:
    """``paths``: micromechanics, hardness, crack_paths PNG files."""
    _micromechanics(runs, paths[0], dpi)
    _hardness(runs, res, paths[1], dpi)
    _cracks(runs, paths[2], dpi)
