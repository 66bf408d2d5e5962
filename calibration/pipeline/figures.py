"""Report stage: figures of one material and the summary, read from ``results/dataset.nc`` alone
(the dataset is the whole record; the report can be redrawn from it anywhere).

- ``curves``: measured vs simulated tabletability and compressibility (design runs, the
  surrogate at the chosen point with 2 std, the verification run);
- ``pareto``: the Pareto front of the two misfits, the knee, the verification run's misfits;
- ``surrogate_validation``: predicted vs simulated (leave-one-out and held-out) with R2, RMSE;
- ``sensitivity``: first-order and total variance shares of each curve per parameter.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .io import atomic_path  # noqa: E402
from .settings import RESPONSES  # noqa: E402

__all__ = ["FIGURES", "material_figures", "summary_text"]

FIGURES = ("curves", "pareto", "surrogate_validation", "sensitivity")
SCALE = {"Pa": (1e-3, "kPa"), "1": (1.0, "1")}


def _save(fig, path, dpi: int) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def _curves(m: xr.Dataset, ax_pair) -> None:
    p = m["pressure"].values / 1e6
    roles = m["role"].values.astype(str)
    for ax, (response, (var, units, long, _)) in zip(ax_pair, RESPONSES.items(), strict=True):
        f, label = SCALE[units]
        for i, role in enumerate(roles):
            ax.plot(
                p,
                m[var].values[i] * f,
                color="0.75" if role == "train" else "tab:cyan",
                lw=0.8,
                zorder=1,
                label=None if i else "design runs",
            )
        pred, sd = m[f"{var}_predicted"].values * f, m[f"{var}_predicted_std"].values * f
        ax.fill_between(p, pred - 2 * sd, pred + 2 * sd, color="tab:orange", alpha=0.25, lw=0)
        ax.plot(p, pred, color="tab:orange", label="surrogate at chosen point (2 std)")
        ax.plot(p, m[f"verification_{var}"].values * f, "s-", color="tab:red", ms=4, label="verification DEM")
        mean, std = m[f"measured_{var}"].values * f, m[f"measured_{var}_std"].values * f
        ax.errorbar(p, mean, yerr=np.nan_to_num(std), fmt="o", color="k", ms=4, capsize=2, label="measured")
        ax.set_xlabel("compaction pressure [MPa]")
        ax.set_ylabel(f"{long} [{label}]")
        ax.set_title(response)
    ax_pair[0].legend(fontsize=7)


def _pareto(m: xr.Dataset, ax) -> None:
    f1, f2 = (m[obj].values for *_, obj in RESPONSES.values())
    ok = np.isfinite(f1)
    ax.plot(f1[ok], f2[ok], "o", color="tab:blue", ms=4, label="Pareto front (surrogate)")
    k = int(m["knee_index"].values)
    ax.plot(f1[k], f2[k], "*", color="tab:orange", ms=14, label="knee (chosen)")
    v1, v2 = (float(m[f"verification_{obj}"].values) for *_, obj in RESPONSES.values())
    if math.isfinite(v1) and math.isfinite(v2):
        ax.plot(v1, v2, "s", color="tab:red", ms=7, label="verification DEM run")
    ax.set_xlabel("tabletability misfit [1]")
    ax.set_ylabel("compressibility misfit [1]")
    ax.legend(fontsize=7)


def _validation(m: xr.Dataset, axes) -> None:
    kind = m["validation_kind"].values.astype(str)
    for ax, (response, (var, units, long, _)) in zip(axes, RESPONSES.items(), strict=True):
        f, label = SCALE[units]
        sim, pred = m[var].values * f, m[f"{var}_validation_prediction"].values * f
        sd = m[f"{var}_validation_std"].values * f
        for k, color in (("leave-one-out", "tab:blue"), ("held-out", "tab:red")):
            rows = kind == k
            if rows.any():
                ax.errorbar(
                    sim[rows].ravel(),
                    pred[rows].ravel(),
                    yerr=2 * np.nan_to_num(sd[rows].ravel()),
                    fmt="o",
                    ms=3,
                    color=color,
                    alpha=0.7,
                    lw=0.6,
                    label=k,
                )
        lim = [np.nanmin([sim, pred]), np.nanmax([sim, pred])]
        ax.plot(lim, lim, "k--", lw=0.8)
        r2, rmse = float(m[f"{var}_loo_r2"]), float(m[f"{var}_loo_rmse"]) * f
        r2_held, rmse_held = float(m[f"{var}_holdout_r2"]), float(m[f"{var}_holdout_rmse"]) * f
        txt = (
            f"LOO R2 {r2:.3f}, RMSE {rmse:.3g}\nheld-out R2 {r2_held:.3f}, RMSE {rmse_held:.3g}\n"
            f"quality: {m[f'{var}_quality'].values}"
        )
        ax.text(0.03, 0.97, txt, transform=ax.transAxes, va="top", fontsize=7)
        ax.set_xlabel(f"DEM {long} [{label}]")
        ax.set_ylabel(f"surrogate [{label}]")
        ax.set_title(response)
        ax.legend(fontsize=7, loc="lower right")


def _sensitivity(m: xr.Dataset, ax) -> None:
    names = [str(p) for p in m["parameter"].values]
    x = np.arange(len(names))
    w = 0.2
    for j, (response, (var, *_)) in enumerate(RESPONSES.items()):
        for k, (what, hatch) in enumerate((("first_order", ""), ("total", "//"))):
            vals = m[f"{var}_{what}_sensitivity"].values
            ax.bar(
                x + (2 * j + k - 1.5) * w,
                vals,
                w,
                color=("tab:blue", "tab:green")[j],
                hatch=hatch,
                alpha=0.8,
                label=f"{response}, {what.replace('_', '-')}",
            )
    ax.set_xticks(x, names, rotation=20, fontsize=8)
    ax.set_ylabel("share of the curve variance [1]")
    ax.legend(fontsize=7)


def material_figures(ds: xr.Dataset, material: str, paths: dict, dpi: int = 110) -> None:
    """Draw the :data:`FIGURES` of ``material`` to ``paths = {figure: png path}``."""
    m = ds.sel(material=material)
    m = m.isel(parameter=np.flatnonzero(m["parameter_target"].values.astype(str) != ""))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    _curves(m, axes)
    fig.suptitle(f"{material}: measured vs simulated")
    _save(fig, paths["curves"], dpi)
    fig, ax = plt.subplots(figsize=(5, 4))
    _pareto(m, ax)
    ax.set_title(f"{material}: Pareto front")
    _save(fig, paths["pareto"], dpi)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    _validation(m, axes)
    fig.suptitle(f"{material}: surrogate validation")
    _save(fig, paths["surrogate_validation"], dpi)
    fig, ax = plt.subplots(figsize=(6, 4))
    _sensitivity(m, ax)
    ax.set_title(f"{material}: parameter sensitivities (surrogate)")
    _save(fig, paths["sensitivity"], dpi)


def _fmt(v) -> str:
    return f"{float(v):.4g}"


def plausibility_lines(m: xr.Dataset) -> list[str]:
    """The literature check of one material (calibration.plausibility) as Markdown lines."""
    if "plaus_quantity" not in m:
        return []
    keep = [k for k, q in enumerate(m["plaus_quantity"].values) if isinstance(q, str) and q]
    if not keep:
        return ["", "Plausibility: no literature anchor for this material."]
    factor = float(m["plaus_modulus_factor"])
    out = ["", f"Plausibility against REAL literature figures (the verification run; pressures compared "
           f"x {factor:.4g}, the published over the calibrated shear modulus):", "",
           "| quantity | grade | literature | model | model, rescaled | units | verdict | model figure |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for k in keep:
        v = {n: m[f"plaus_{n}"].values[k] for n in ("quantity", "grade", "literature_low", "literature_high",
                                                    "model", "model_rescaled", "units", "verdict", "note")}
        lit = _fmt(v["literature_low"]) if v["literature_low"] == v["literature_high"] else \
            f"{_fmt(v['literature_low'])} .. {_fmt(v['literature_high'])}"  # fmt: skip
        cells = [v["quantity"], v["grade"], lit, _fmt(v["model"]), _fmt(v["model_rescaled"]), v["units"],
                 v["verdict"], v["note"]]  # fmt: skip
        out.append("| " + " | ".join(str(c) for c in cells) + " |")
    return out


def summary_text(ds: xr.Dataset) -> str:
    """A short Markdown summary of the calibration."""
    out = [
        f"# {ds.attrs['title']}",
        "",
        f"- source: {ds.attrs['source']}",
        f"- config sha256: {ds.attrs['config_sha256']}",
        f"- compromise rule: {ds.attrs.get('compromise_rule', '')}",
        "",
    ]
    for material in ds["material"].values:
        m = ds.sel(material=material)
        m = m.isel(parameter=np.flatnonzero(m["parameter_target"].values.astype(str) != ""))
        usable = m["usable"].values.astype(bool)
        failed = [
            f"{p} ({s if s != 'ok' else 'curves not on the whole grid'})"
            for p, s, u in zip(m["point"].values, m["run_status"].values, usable, strict=True)
            if not u
        ]
        out += [
            f"## {material}",
            "",
            f"DEM runs: {usable.sum()} of {usable.size} usable"
            + (f"; not usable: {', '.join(failed)}" if failed else "")
            + ".",
            "",
            "| parameter | chosen | units | bounds | interval (rule below) | identified | reference "
            "(synthetic data) | recovered |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for p in m["parameter"].values:
            p = str(p)
            b = m[f"bounds_{p}"].values
            ident = "yes" if int(m["identified"].sel(parameter=p)) else "no"
            near = m[f"near_optimal_{p}"].values if f"near_optimal_{p}" in m else [np.nan, np.nan]
            ref = float(m["reference_value"].sel(parameter=p)) if "reference_value" in m else np.nan
            rec = "n/a" if not np.isfinite(ref) else ("yes" if near[0] <= ref <= near[1] else "no")
            if ident == "no" and rec != "n/a":  # the interval is (nearly) the bounds: no claim
                chosen = float(m[f"chosen_{p}"])
                rec = f"not identified (chosen / reference {chosen / ref:.3g})" if ref else "not identified"
            out.append(
                f"| {p} | {_fmt(m[f'chosen_{p}'])} | {m[f'chosen_{p}'].attrs.get('units', '')} | "
                f"{_fmt(b[0])} .. {_fmt(b[1])} | {_fmt(near[0])} .. {_fmt(near[1])} | {ident} | "
                f"{_fmt(ref) if np.isfinite(ref) else 'n/a'} | {rec} |"
            )
        if "near_optimal_threshold" in m:
            cut = m["near_optimal_threshold"]
            best = _fmt(m["near_optimal_best"]) if "near_optimal_best" in m else "n/a"
            rule = m["identified"].attrs.get("long_name", "")
            out += ["", f"Intervals: the set of points whose {cut.attrs.get('long_name', 'cut')} is "
                    f"{_fmt(cut)} (best point {best}); identified: {rule}."]  # fmt: skip
        out += [
            "",
            "| response | LOO R2 | held-out R2 | quality | misfit (surrogate) | misfit (verification "
            "DEM) | surrogate vs DEM within 2 std |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for response, (var, _, _, obj) in RESPONSES.items():
            out.append(
                f"| {response} | {_fmt(m[f'{var}_loo_r2'])} | {_fmt(m[f'{var}_holdout_r2'])} | "
                f"{m[f'{var}_quality'].values} | {_fmt(m[f'chosen_{obj}'])} | "
                f"{_fmt(m[f'verification_{obj}'])} | {_fmt(m[f'{var}_within_2std'])} |"
            )
        poor = [r for r, (v, *_) in RESPONSES.items() if str(m[f"{v}_quality"].values).startswith("poor")]
        if poor:
            out += [
                "",
                f"**Warning**: the {' and '.join(poor)} surrogate is poor (R2 below the threshold); "
                "the calibration rests on it: more design points or larger DEM runs are needed.",
            ]
        out += plausibility_lines(m)
        if str(m["verification_status"].values) != "ok":
            out += [
                "",
                f"**Warning**: the verification run did not finish: {m['verification_message'].values}",
            ]
        out.append("")
    if "finding_finding" in ds:  # the source study's findings (calibration.studies)
        from calibration.studies.findings import findings_markdown

        out.append(findings_markdown(ds))
    if "disc_decision" in ds:  # the discrepancy cases (calibration.pipeline.discrepancy_stage)
        from calibration.discrepancy_report import dataset_markdown

        out.append(dataset_markdown(ds))
    return "\n".join(out)
