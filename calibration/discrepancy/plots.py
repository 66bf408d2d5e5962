"""Figures of a verdict (matplotlib, Agg): discrepancy map, whitened residuals with +-2 bands,
candidate ranking, measured vs simulated before / after.  Each function takes the verdict of
:func:`~calibration.discrepancy.workflow.run_discrepancy` and a path, and returns the path."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_UNITS = {"loading_volume_reduction": ("C [1]", 1.0), "unloading_volume_reduction": ("C [1]", 1.0),
          "strength_mean": ("tensile strength [MPa]", 1e-6), "strength_log_sd": ("ln SD [ln Pa]", 1.0),
          "transmission_ratio": ("lower / upper [1]", 1.0)}  # fmt: skip


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def discrepancy_map(verdict: dict, path) -> Path:
    """Bar chart of chi2_s / n_s per segment (training entries), labelled with the bootstrap p."""
    dm = verdict["discrepancy_map"]
    segs = list(dm)
    vals = [dm[s]["chi2_per_n"] for s in segs]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    bars = ax.bar(segs, vals, color=["tab:red" if dm[s]["p"] < 0.05 else "tab:gray" for s in segs])
    for b, s in zip(bars, segs, strict=True):
        ax.text(b.get_x() + b.get_width() / 2, b.get_height(), f"p={dm[s]['p']:.2f}", ha="center",
                va="bottom",
                fontsize=8)  # fmt: skip
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_ylabel("chi2_s / n_s (whitened)")
    ax.set_title(f"discrepancy map: {verdict['decision']} {verdict['effect'] or ''}")
    return _save(fig, path)


def residual_curves(verdict: dict, path) -> Path:
    """Standardised residuals (y - m) / sd per segment, before and after, with +-2 bands."""
    lay = verdict["layout"]
    v = verdict["vectors"]
    y, sd = np.array(v["y"]), np.array(v["sd"])
    segs = list(dict.fromkeys(e["segment"] for e in lay))
    fig, axes = plt.subplots(1, len(segs), figsize=(2.2 * len(segs), 3), sharey=True)
    for ax, s in zip(np.atleast_1d(axes), segs, strict=True):
        idx = [i for i, e in enumerate(lay) if e["segment"] == s]
        x = np.array([lay[i]["x"] for i in idx]) / 1e6
        for key, style in (("m_before", "o-"), ("m_after", "s--")):
            r = (y[idx] - np.array(v[key])[idx]) / sd[idx]
            ax.plot(x, r, style, ms=3, label=key[2:])
        held = [k for k, i in enumerate(idx) if lay[i]["heldout"]]
        ax.plot(x[held], np.zeros(len(held)), "k|", ms=10, label="held out")
        ax.axhspan(-2, 2, color="0.9")
        ax.set_title(s)
        ax.set_xlabel("P [MPa]")
    np.atleast_1d(axes)[0].set_ylabel("(y - m) / sd")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    return _save(fig, path)


def candidate_ranking(verdict: dict, path) -> Path:
    """Score t_k and LR_k per candidate (hatched: untestable)."""
    c = verdict["candidates"]
    names = sorted(c, key=lambda k: -(c[k]["LR"] if c[k]["LR"] is not None else c[k]["score"]))
    fig, ax = plt.subplots(figsize=(6, 3.2))
    xs = np.arange(len(names))
    ax.bar(xs - 0.2, [c[k]["score"] for k in names], 0.4, label="score t_k",
           hatch=None, color="tab:blue")  # fmt: skip
    ax.bar(xs + 0.2, [c[k]["LR"] or 0.0 for k in names], 0.4, label="LR_k", color="tab:orange")
    for x, k in zip(xs, names, strict=True):
        if not c[k]["testable"]:
            ax.text(x, 0, "untestable", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set_xticks(xs, names, rotation=30, ha="right", fontsize=8)
    ax.legend(fontsize=8)
    ax.set_title("candidate ranking")
    return _save(fig, path)


def measured_vs_simulated(verdict: dict, path) -> Path:
    """Measured mean vector against the model before and after, per observable, raw units."""
    lay = verdict["layout"]
    v = verdict["vectors"]
    obs = list(dict.fromkeys(e["observable"] for e in lay))
    fig, axes = plt.subplots(1, len(obs), figsize=(3 * len(obs), 3))
    for ax, o in zip(np.atleast_1d(axes), obs, strict=True):
        idx = [i for i, e in enumerate(lay) if e["observable"] == o]
        label, f = _UNITS[o]
        x = np.array([lay[i]["x"] for i in idx]) / 1e6
        ax.errorbar(
            x, np.array(v["y"])[idx] * f, 2 * np.array(v["sd"])[idx] * f, fmt="k.", ms=3, label="measured"
        )
        ax.plot(x, np.array(v["m_before"])[idx] * f, "-", label="before")
        ax.plot(x, np.array(v["m_after"])[idx] * f, "--", label="after")
        ax.set_title(o, fontsize=8)
        ax.set_xlabel("P [MPa]")
        ax.set_ylabel(label)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    return _save(fig, path)


def all_figures(verdict: dict, directory) -> list[Path]:
    d = Path(directory)
    return [
        discrepancy_map(verdict, d / "discrepancy_map.png"),
        residual_curves(verdict, d / "residuals.png"),
        candidate_ranking(verdict, d / "candidates.png"),
        measured_vs_simulated(verdict, d / "measured_vs_simulated.png"),
    ]
