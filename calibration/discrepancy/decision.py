"""Decision rules: detection D0 (§4.4) and naming (§4.6).

D0: "discrepancy detected" when ``min(p(chi2_0), p(max_s chi2_s), p(max_k t_k)) < alpha / 3``
(bootstrap p-values, Bonferroni-combined, so D0 has family-wise level alpha).  The max-score
term (testable candidates only) is an addition to §4.4: it is the targeted test the MDE of
§4.4 refers to; the two omnibus terms alone miss effects near their MDE.

Naming, with ``k*`` the testable candidate of largest ``LR``:

(a) ``LR_k* >`` the bootstrap (1 - alpha) quantile of ``max_k LR*`` over testable candidates;
(b) ``phi_k*`` strictly inside ``(0, upper)`` and its profile-likelihood interval excludes 0
    (``LR_k* >`` 2.706, the 95 % point of the boundary mixture 1/2 chi2_0 + 1/2 chi2_1);
(c) held-out improvement: one-sided p < ``heldout_alpha`` and the held-out whitened SSE drops;
(f) held-out adequacy (off by default, ``adequacy_alpha`` 0): what k* leaves on the held-out
    entries is noise, p >= ``adequacy_alpha`` for the held-out chi2 with the fitted parameters'
    uncertainty counted, p from the bootstrap null of that chi2 (each draw with its own
    re-estimated Sigma; ``gap.heldout_adequacy``; the chi2 tail is reported as ``p_chi2``): a
    mimic from the library closes part of a gap that an effect outside it made (measured with
    the segment-factor correlation: particle friction 0.6, outside the library, named rolling
    resistance with 16 % of the held-out gap closed and held-out chi2 p 0.011 after).  With
    the chi2 tail, whose reference ignores that Sigma comes from a few replicates, rule (f) at
    0.05 cost 2-3 of 15 correct names at 3x the MDE on the analytic benchmark;
(d) margin >= ``margin`` (default 6) over the runner-up (the fitted candidate of next largest
    LR), measured in the encompassing model: ``chi2(runner-up) - chi2(k*, runner-up)``, the
    evidence for k* given the runner-up.  (The plain difference ``LR_k* - LR_2nd`` of §4.6 grows
    with the signal for confusable pairs, ~ 2 t sqrt(2 (1 - c)) noise, so it is not a test at a
    fixed level; both are reported.)

Outcomes: an untestable candidate (fitted anyway) with ``LR >= LR_k*`` that passes (a) ->
``untestable``; (a)-(c) and (f) pass, (d) fails -> ``ambiguous`` {k*, 2nd}; (a)-(d), (f) ->
``named``; (a) fails or (b)/(c)/(f) fail -> ``unexplained`` (never a name).

(e) post-addition residual test (applied in :mod:`~calibration.discrepancy.workflow`): after
adding k*, the next iteration's outcome must be ``none`` or another name; otherwise the verdict
is ``unexplained`` (k* kept under ``partial``), since k* may mimic an effect outside the library.
"""

from __future__ import annotations

BOUNDARY_CHI2_95 = 2.705543  # 95 % point of 1/2 chi2_0 + 1/2 chi2_1


def detect(p_chi2: float, p_maxseg: float, p_maxscore: float, alpha: float) -> bool:
    return min(p_chi2, p_maxseg, p_maxscore) < alpha / 3.0


def name_effect(
    fitted: list[dict], lr_threshold: float, margin: float, heldout_alpha: float, adequacy_alpha: float = 0.0
) -> dict:
    """``fitted``: dicts with ``name, testable, LR, phi, upper, heldout {p, dSSE}`` and optionally
    ``adequacy {p}`` (rule f).  Returns ``{decision, effect, alternatives, checks, reason}``."""
    test = sorted((f for f in fitted if f["testable"]), key=lambda f: -f["LR"])
    untest = sorted((f for f in fitted if not f["testable"]), key=lambda f: -f["LR"])
    best = test[0] if test else None
    ub = untest[0] if untest else None
    lr_best = best["LR"] if best else -float("inf")
    if ub is not None and ub["LR"] > lr_threshold and ub["LR"] >= lr_best:
        return {
            "decision": "untestable",
            "effect": None,
            "alternatives": [ub["name"]],
            "checks": {},
            "reason": f"{ub['name']} explains the residual best (LR {ub['LR']:.3g}) but cannot be tested "
            f"with these data: {ub['reason']}",
        }
    if best is None:
        return {
            "decision": "unexplained",
            "effect": None,
            "alternatives": [],
            "checks": {},
            "reason": "no testable candidate",
        }
    ho = best.get("heldout") or {}
    checks = {
        "a_lr_exceeds_null": bool(best["LR"] > lr_threshold),
        "b_inside_bounds_and_interval": bool(
            0.0 < best["phi"] < best["upper"] * (1 - 1e-6) and best["LR"] > BOUNDARY_CHI2_95
        ),
        "c_heldout_improves": bool(ho.get("p") is not None and ho["p"] < heldout_alpha and ho["dSSE"] > 0),
    }
    ade = (best.get("adequacy") or {}).get("p")
    checks["f_heldout_adequate"] = bool(adequacy_alpha <= 0 or ade is None or ade >= adequacy_alpha)
    others = [f for f in fitted if f is not best]
    second = max(others, key=lambda f: f["LR"]) if others else None
    checks["d_margin"] = bool(second is None or best.get("margin_lr", best["LR"] - second["LR"]) >= margin)
    if not checks["a_lr_exceeds_null"]:
        return {
            "decision": "unexplained",
            "effect": None,
            "alternatives": [],
            "checks": checks,
            "reason": f"best LR {best['LR']:.3g} ({best['name']}) below the null threshold "
            f"{lr_threshold:.3g}",
        }
    rules = ("b_inside_bounds_and_interval", "c_heldout_improves", "f_heldout_adequate")
    if not all(checks[k] for k in rules):
        failed = [k for k in rules if not checks[k]]
        return {
            "decision": "unexplained",
            "effect": None,
            "alternatives": [best["name"]],
            "checks": checks,
            "reason": f"{best['name']} fails {', '.join(failed)}"
            + (
                f" (held-out chi2 p {ade:.3g} after adding it: a gap it does not explain remains)"
                if not checks["f_heldout_adequate"]
                else ""
            ),
        }
    if not checks["d_margin"]:
        return {
            "decision": "ambiguous",
            "effect": None,
            "alternatives": [best["name"], second["name"]],
            "checks": checks,
            "reason": f"LR margin {best.get('margin_lr', best['LR'] - second['LR']):.3g} < {margin} "
            f"over {second['name']}",
        }
    return {"decision": "named", "effect": best["name"], "alternatives": [], "checks": checks, "reason": ""}
