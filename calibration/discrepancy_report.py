"""Figures and a Markdown summary of a confirmed discrepancy verdict
(:func:`calibration.pipeline.discrepancy_stage.verdict`).

Figures (:mod:`calibration.discrepancy.plots`): ``discrepancy_map.png``, ``residuals.png``,
``candidates.png``, ``measured_vs_simulated.png`` (the linearised DEM model before and after)
and ``confirmation.png`` (the same against the real DEM runs: reference runs at theta0 before,
confirmation runs of the final model after).
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path

__all__ = ["FIGURES", "dataset_markdown", "summary_markdown", "write_figures", "write_report"]

FIGURES = ("discrepancy_map", "residuals", "candidates", "measured_vs_simulated", "confirmation")


def write_figures(verdict: dict, directory) -> list[Path]:
    """Every figure of :data:`FIGURES` into ``directory``."""
    from calibration.discrepancy import plots

    d = Path(directory)
    out = plots.all_figures(verdict, d)
    conf = verdict.get("confirmation") or {}
    v = copy.deepcopy(verdict)
    if "m_before" in conf:
        v["vectors"]["m_before"], v["vectors"]["m_after"] = conf["m_before"], conf["m_after"]
        v["decision"] = f"DEM confirmation ({verdict['decision']})"
    out.append(plots.measured_vs_simulated(v, d / "confirmation.png"))
    return out


def _f(x, fmt: str = ".3g") -> str:
    """``x`` formatted, or "n/a" where it is missing (None or NaN)."""
    return "n/a" if x is None or not math.isfinite(float(x)) else format(float(x), fmt)


def _overall(gap: dict | None) -> dict:
    """Every held-out entry's ``{R, D, n, rmse_raw}`` of a held-out gap result."""
    return ((gap or {}).get("all") or {}).get("overall") or {}


def _span(r) -> str:
    """``[low, high]`` of the strengths that reach the plain MDE's signal, '-' for none."""
    return "-" if not r else f"{_f(r[0])}-{_f(r[1])}"


def _eiv(st: dict) -> str:
    """The strength corrected for its fingerprint's noise (screening.attenuation_corrected)."""
    na = st.get("noise_aware")
    if not na or na.get("attenuation", 1.0) == 1.0:
        return ""
    if na.get("value") is None:
        return "; fingerprint not resolved from its probe scatter: strength undetermined"
    return (f"; corrected for the fingerprint's noise {_f(na['value'])} ({_f(na['low'])} .. "
            f"{_f(na['high'])}, attenuation {na['attenuation']:.2f})")  # fmt: skip


def summary_markdown(verdict: dict, title: str = "Discrepancy verdict") -> str:
    """A short Markdown summary: decision, effect, strength, held-out gap before and after (the
    model and the DEM confirmation) and the candidate table."""
    s = verdict.get("strength") or {}
    conf = verdict.get("confirmation") or {}
    lines = [f"# {title}", "", f"- decision: **{verdict['decision']}**", f"- effect: {verdict.get('effect')}"]
    many = verdict.get("strengths") or {}
    if len(many) > 1:
        for e, st in many.items():
            lines.append(f"- added {e}: {_f(st.get('value'))} {st.get('units', '')} "
                         f"(interval {_f(st.get('low'))} .. {_f(st.get('high'))}){_eiv(st)}")  # fmt: skip
    elif s:
        lines.append(f"- strength: {_f(s.get('value'))} {s.get('units', '')} "
                     f"(interval {_f(s.get('low'))} .. {_f(s.get('high'))}){_eiv(s)}")  # fmt: skip
    lines.append(f"- last iteration: {verdict.get('reason')}")
    for label, key in (("model", "gap_closure"),):
        gc = ((verdict.get(key) or {}).get("all") or {}).get("overall")
        if gc is not None:
            lines.append(f"- held-out gap closure ({label}): {gc:.0%}")
    for label, gb, ga in (("model", verdict.get("gap_before"), verdict.get("gap_after")),
                          ("DEM", conf.get("gap_before"), conf.get("gap_after"))):  # fmt: skip
        b, a = _overall(gb), _overall(ga)
        if b:
            lines.append(f"- held-out excess discrepancy D ({label}): {_f(b.get('D'))} before, "
                         f"{_f(a.get('D'))} after; whitened RMSE {_f(b.get('R'))} -> "
                         f"{_f(a.get('R'))}")  # fmt: skip
    if conf.get("confirmed") is not None:
        lines.append(f"- confirmed by the DEM runs: {'yes' if conf['confirmed'] else 'no'}")
    if conf.get("gap_before"):
        b, a = conf["gap_before"]["all"]["segments"], conf["gap_after"]["all"]["segments"]
        per = [f"{s} {_f(b[s]['D'], '.2f')} -> {_f(a[s]['D'], '.2f')}" for s in b]
        lines.append("- DEM runs, held-out D per segment (before -> after): " + ", ".join(per))
    lines += ["", "| candidate | testable | identifiability | score | LR | p | strength | MDE | "
              "noise-aware MDE | bootstrap MDE | detectable range | probe levels | fingerprint snr |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for name, c in (verdict.get("candidates") or {}).items():
        st = c.get("strength") or {}
        lines.append(f"| {name} | {'yes' if c.get('testable') else 'no: ' + str(c.get('reason'))} | "
                     f"{_f(c.get('identifiability'), '.2f')} | {_f(c.get('score'))} | {_f(c.get('LR'))} | "
                     f"{_f(c.get('p_value'))} | {_f(st.get('value'))} | {_f(c.get('mde'))} | "
                     f"{_f(c.get('mde_noise_aware'))} | {_f(c.get('mde_bootstrap'))} | "
                     f"{_span(c.get('detectable_range'))} | "
                     f"{', '.join(format(v, 'g') for v in c.get('probe_levels') or []) or 'n/a'} | "
                     f"{_f(c.get('fingerprint_snr'), '.2f')} |")  # fmt: skip
    later = (verdict.get("iterations") or [])[1:]
    if later:  # the candidates tested with the added effects in the model (adhesion after plasticity)
        lines += ["", "| iteration: in the model | decision | candidate | testable | score | LR | strength "
                      "| MDE |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
        for it in later:
            head = f"{' + '.join(it.get('added') or [])} | {(it.get('decision') or {}).get('decision')}"
            for name, c in (it.get("candidates") or {}).items():
                st = c.get("strength") or {}
                lines.append(f"| {head} | {name} | {'yes' if c.get('testable') else 'no'} | "
                             f"{_f(c.get('score'))} | {_f(c.get('LR'))} | {_f(st.get('value'))} | "
                             f"{_f(c.get('mde'))} |")  # fmt: skip
    lines += ["", "| segment | chi2/n | bias | p |", "| --- | --- | --- | --- |"]
    for seg, m in (verdict.get("discrepancy_map") or {}).items():
        lines.append(f"| {seg} | {_f(m.get('chi2_per_n'))} | {_f(m.get('bias'))} | {_f(m.get('p'))} |")
    return "\n".join(lines) + "\n"


def dataset_markdown(ds, figure_dir: str = "discrepancy") -> str:
    """The discrepancy section of the workflow summary from the ``disc_*`` variables of the
    collected dataset (:func:`calibration.pipeline.discrepancy_stage.verdict_dataset`): one row
    per case, the candidates' scores, and links to each case's figures under ``figure_dir``
    (relative to the summary)."""

    def num(var, case):
        return _f(ds[var].sel(dcase=case))

    confirmed = {1: "yes", 0: "no", -1: "n/a"}
    lines = ["## Discrepancy", "",
             "What the base model (every candidate effect off) misses in each measured data set, the "
             "effect named for it and the held-out excess discrepancy D (1 = noise level) before "
             "and after adding it: the linearised DEM model, then real DEM runs.", "",
             "| case | decision | effect | strength [interval] | D model before -> after | "
             "D DEM runs before -> after | DEM confirms |",
             "| --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    cases = [str(c) for c in ds["dcase"].values]
    for c in cases:
        eff = str(ds["disc_effect"].sel(dcase=c).values) or "-"
        if "disc_effects" in ds and " + " in str(ds["disc_effects"].sel(dcase=c).values):
            eff = str(ds["disc_effects"].sel(dcase=c).values)  # the strength column is the first's
        lo, hi = num("disc_strength_low", c), num("disc_strength_high", c)
        strength = f"{num('disc_strength', c)} [{lo}, {hi}]" if eff != "-" else "-"
        lines.append(f"| {c} | {ds['disc_decision'].sel(dcase=c).values} | {eff} | {strength} | "
                     f"{num('disc_gap_before', c)} -> {num('disc_gap_after', c)} | "
                     f"{num('disc_dem_gap_before', c)} -> {num('disc_dem_gap_after', c)} | "
                     f"{confirmed[int(ds['disc_confirmed'].sel(dcase=c))]} |")  # fmt: skip
    cands = [str(k) for k in ds["candidate"].values]
    lines += ["", "| case | candidate | testable | score | LR | p | MDE |",
              "| --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for c in cases:
        for k in cands:
            sel = {"dcase": c, "candidate": k}
            t = "yes" if int(ds["disc_candidate_testable"].sel(sel)) else "no"
            cells = " | ".join(_f(ds[f"disc_candidate_{v}"].sel(sel)) for v in ("score", "lr", "p_value",
                                                                                   "mde"))
            lines.append(f"| {c} | {k} | {t} | {cells} |")
    for c in cases:
        lines += ["", f"{c}: " + ", ".join(f"[{f}]({figure_dir}/{c}/{f}.png)" for f in FIGURES)]
    return "\n".join(lines) + "\n"


def write_report(verdict: dict, out) -> Path:
    """``out/report.md`` and the figures in ``out/figures/``."""
    out = Path(out)
    write_figures(verdict, out / "figures")
    path = out / "report.md"
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(summary_markdown(verdict))
    os.replace(tmp, path)
    return path
