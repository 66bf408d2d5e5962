"""``run_discrepancy``: locate, name, add and check a missing effect (§4.1-4.8).

Per iteration (at most ``decision.max_additions`` additions, greedy §4.7): fit theta (plus the
effects already added) on the training entries, fingerprint and score every other candidate,
build the bootstrap null, decide D0; if detected, refit the shortlist (top ``shortlist``
testable candidates by score, those with bootstrap score p < alpha, and every untestable one
with a signal), apply the naming rules, and on a name add the effect and go on.  The held-out
gap is reported before (baseline) and after (final model), both with the first iteration's
Sigma.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
from scipy.optimize import brentq
from threadpoolctl import threadpool_limits

from calibration.discrepancy.bootstrap import BOOTSTRAP_DEFAULTS, Null, bootstrap_null, segment_stats
from calibration.discrepancy.decision import detect, name_effect
from calibration.discrepancy.fit import (
    FIT_DEFAULTS,
    Problem,
    extended_fit,
    fit,
    joint_fit,
    profile_chi2,
)
from calibration.discrepancy.gap import closure, heldout_adequacy, heldout_gap, heldout_improvement
from calibration.discrepancy.model import Packing
from calibration.discrepancy.noise import (
    NOISE_DEFAULTS,
    Whitener,
    check_noise_config,
    measurement_covariance,
    total_covariance,
)
from calibration.discrepancy.observations import LAYOUT_DEFAULTS, CurveSet, Layout, check_layout_config
from calibration.discrepancy.screening import (
    attenuation_corrected,
    bootstrap_detectable,
    confusability,
    detectable_range,
    fingerprints,
    minimum_detectable,
    scores,
    segment_profile,
)

DECISION_DEFAULTS = {
    "alpha": 0.05,
    "margin": 6.0,
    "heldout_alpha": 0.05,
    "adequacy_alpha": 0.0,
    "max_additions": 2,
    "shortlist": 3,
    "iota_min": 0.15,
    "snr_min": 0.0,
    "power": 0.8,
}
DEFAULTS = {
    "layout": LAYOUT_DEFAULTS,
    "noise": NOISE_DEFAULTS,
    "fit": FIT_DEFAULTS,
    "bootstrap": BOOTSTRAP_DEFAULTS,
    "decision": DECISION_DEFAULTS,
}
_RANGES = {
    ("fit", "n_starts"): (int, 1, 50),
    ("fit", "max_nfev"): (int, 10, 10000),
    ("fit", "lr_tol"): (float, 0, 1),
    ("bootstrap", "B"): (int, 20, 100000),
    ("bootstrap", "refit_steps"): (int, 1, 20),
    ("decision", "alpha"): (float, 1e-4, 0.5),
    ("decision", "margin"): (float, 0, 1e6),
    ("decision", "heldout_alpha"): (float, 1e-4, 0.5),
    ("decision", "adequacy_alpha"): (float, 0, 0.5),
    ("decision", "max_additions"): (int, 1, 2),
    ("decision", "shortlist"): (int, 1, 50),
    ("decision", "iota_min"): (float, 0, 0.99),
    ("decision", "snr_min"): (float, 0, 1000),
    ("decision", "power"): (float, 0.5, 0.999),
}


def resolve_config(config: dict | None) -> dict:
    """Defaults merged with ``config``; ``ValueError`` names a bad key and its allowed range."""
    config = dict(config or {})
    unknown = set(config) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"unknown config section(s) {sorted(unknown)}; allowed: {sorted(DEFAULTS)}")
    cfg = {
        "layout": check_layout_config(config.get("layout")),
        "noise": check_noise_config(config.get("noise")),
    }
    for sec in ("fit", "bootstrap", "decision"):
        given = dict(config.get(sec) or {})
        bad = set(given) - set(DEFAULTS[sec])
        if bad:
            raise ValueError(f"unknown {sec} config key(s) {sorted(bad)}; allowed: {sorted(DEFAULTS[sec])}")
        cfg[sec] = {**DEFAULTS[sec], **given}
        for key, v in cfg[sec].items():
            typ, lo, hi = _RANGES[(sec, key)]
            ok = isinstance(v, int) and not isinstance(v, bool) if typ is int else isinstance(v, int | float)
            if not ok or not lo <= v <= hi:
                raise ValueError(
                    f"{sec}.{key} = {v!r}: must be {'an integer' if typ is int else 'a number'} "
                    f"in [{lo}, {hi}]"
                )
    need = math.ceil(3.0 / cfg["decision"]["alpha"])
    if cfg["bootstrap"]["B"] < need:
        raise ValueError(
            f"bootstrap.B = {cfg['bootstrap']['B']}: must be >= 3 / decision.alpha = {need}, else the "
            "smallest bootstrap p-value 1 / (B + 1) cannot reach alpha / 3 and D0 never fires"
        )
    return cfg


def config_hash(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _range(r):
    return None if r is None else [float(r[0]), float(r[1])]


def _f(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _delta_aicc(lr: float, n: int, p: int) -> float | None:
    if n - p - 2 <= 0:
        return None
    return -lr + 2.0 + 2 * (p + 1) * (p + 2) / (n - p - 2) - 2 * p * (p + 1) / (n - p - 1)


def _profile_interval(problem: Problem, ext, cand, level: float = 3.841) -> tuple[float, float]:
    """95 % profile-likelihood interval of phi_k (last parameter of ``ext``), profile by frozen-
    Jacobian Gauss-Newton refits (:func:`~calibration.discrepancy.fit.profile_chi2`)."""
    phi = float(ext.x[-1])

    def g(v):
        return profile_chi2(problem, v, cand, ext) - ext.chi2 - level

    tol = 1e-3 * max(phi, 1e-6 * cand.upper)
    lo = 0.0 if g(0.0) <= 0 else brentq(g, 0.0, phi, xtol=tol, maxiter=30)
    hi = cand.upper if g(cand.upper) <= 0 else brentq(g, phi, cand.upper, xtol=tol, maxiter=30)
    return lo, hi


def _iteration(model, layout, y, sigma_meas, sigma_model, n_rep, added, warm, cfg, rng_fit, rng_boot, pool):
    dcfg = cfg["decision"]
    sigma = total_covariance(sigma_meas, sigma_model, y, layout, cfg["noise"], n_rep)
    train = np.flatnonzero(layout.train)
    W = Whitener(sigma, train)
    packing = Packing(model, tuple(added))
    problem = Problem(packing, layout, y, W)
    base = fit(problem, rng_fit, cfg["fit"]["n_starts"], warm=warm, max_nfev=cfg["fit"]["max_nfev"])
    fps = fingerprints(problem, base, model.candidates, dcfg["iota_min"], dcfg["snr_min"])
    minimum_detectable(fps, model.candidates, dcfg["alpha"], dcfg["power"])
    t = scores(fps, base.z)
    for f, tk in zip(fps, t, strict=True):
        f.score = float(tk)
    null = bootstrap_null(
        problem,
        base,
        fps,
        sigma_meas,
        sigma_model,
        n_rep,
        cfg["noise"],
        rng_boot,
        cfg["bootstrap"]["B"],
        cfg["bootstrap"]["refit_steps"],
        pool,
    )
    bootstrap_detectable(fps, model.candidates, null, dcfg["alpha"], dcfg["power"])
    segs = layout.segment[train]
    seg_obs = segment_stats(base.z, segs, null.segments)
    p_chi2 = Null.pvalue(null.chi2, base.chi2)
    p_seg = Null.pvalue(null.seg.max(axis=1), float(seg_obs.max()))
    dmap = {}
    for j, s in enumerate(null.segments):
        z = base.z[segs == s]
        lag1 = float(np.corrcoef(z[:-1], z[1:])[0, 1]) if len(z) > 2 else None
        dmap[s] = {
            "chi2_per_n": float(z @ z / len(z)),
            "n": int(len(z)),
            "bias": float(z.mean()),
            "lag1_autocorr": _f(lag1),
            "p": Null.pvalue(null.seg[:, j], float(seg_obs[j])),
        }
    tmax = max((f.score for f in fps if f.testable), default=-np.inf)
    p_score = Null.pvalue(null.max_score, tmax) if np.isfinite(tmax) else 1.0
    detected = detect(p_chi2, p_seg, p_score, dcfg["alpha"])
    by = {c.name: c for c in model.candidates}
    conf = confusability(fps)
    table = {}
    for k, f in enumerate(fps):
        table[f.name] = {
            "score": f.score,
            "score_p": Null.pvalue(null.scores[:, k], f.score) if f.testable else None,
            "identifiability": f.iota,
            "fingerprint_snr": _f(f.snr),
            "testable": f.testable,
            "reason": f.reason,
            "mde": _f(f.mde),
            "mde_noise_aware": _f(f.mde_noise_aware),
            "mde_bootstrap": _f(f.mde_bootstrap),
            # g(phi): the expected score along F at phi over its value at the probe, and the g
            # each MDE needs (screening.response_curve); where g first and last reaches the plain MDE's
            "response_curve": None if f.curve is None else {"phi": f.curve[0].tolist(),
                                                            "g": f.curve[1].tolist()},
            "signal_targets": {k: float(v) for k, v in f.targets.items()},
            "detectable_range": _range(detectable_range(f, f.targets.get("mde"))),
            # where the model's response was measured (one level: linear, or quadratic, beyond it)
            "probe_levels": [float(v) for v in
                             getattr(model, "probe_levels", {}).get(f.name, (by[f.name].probe,))],
            "units": by[f.name].units,
            "LR": None,
            "delta_bic": None,
            "delta_aicc": None,
            "p_value": None,
            "strength": None,
            "heldout": None,
            "heldout_after": None,
            "fitted": False,
            "segment_profile": segment_profile(f, segs),
            "confusability": {g.name: float(conf[k, j]) for j, g in enumerate(fps) if j != k},
        }
    out = {
        "added": list(added),
        "theta": dict(zip(packing.names, map(float, base.x), strict=True)),
        "chi2": base.chi2,
        "n_train": int(len(train)),
        "p_chi2": p_chi2,
        "p_max_segment": p_seg,
        "p_max_score": p_score,
        "detected": bool(detected),
        "discrepancy_map": dmap,
        "candidates": table,
        "thresholds": {
            "chi2": null.quantile("chi2", dcfg["alpha"]),
            "max_lr": null.quantile("max_lr", dcfg["alpha"]),
            "max_score": null.quantile("max_score", dcfg["alpha"]),
        },
        "base": base,
        "sigma": sigma,
        "problem": problem,
        "null_p": {"chi2": p_chi2, "max_segment": p_seg},
        # rule (f)'s statistic for the base fit itself: its p-values are uniform when nothing is
        # missing and the bootstrap null is right
        "heldout_base": heldout_adequacy(
            y, base.m, sigma, layout, base.dm_du, np.linalg.pinv(base.J.T @ base.J), null.heldout
        ),
    }
    if not detected:
        out.update(
            decision={
                "decision": "none",
                "effect": None,
                "alternatives": [],
                "checks": {},
                "reason": "no discrepancy beyond the bootstrap null (D0 not fired)",
            }
        )
        return out
    testable = sorted((f for f in fps if f.testable), key=lambda f: -f.score)
    pick = {f.name for f in testable[: dcfg["shortlist"]] if f.score > 0}
    pick |= {f.name for f in testable if table[f.name]["score_p"] < dcfg["alpha"]}
    pick |= {f.name for f in fps if not f.testable and np.any(f.G)}
    fitted, exts = [], {}
    n = len(train)
    for f in fps:
        if f.name not in pick:
            continue
        cand = by[f.name]
        pk = Packing(model, tuple(added) + (f.name,))
        pr = Problem(pk, layout, y, W)
        nf = float(np.linalg.norm(f.F))
        step = None
        if f.score > 0 and nf > 0:
            step = (
                f.score / nf if cand.kind == "mean" else cand.probe * math.sqrt(f.score / (nf * cand.probe))
            )
        ext = extended_fit(pr, base, cand, rng_fit, cfg["fit"]["lr_tol"], cfg["fit"]["max_nfev"], step)
        lr = max(base.chi2 - ext.chi2, 0.0)
        phi = float(ext.x[-1])
        try:
            cov = np.linalg.inv(ext.J.T @ ext.J)
            se = float(math.sqrt(max(cov[-1, -1], 0.0)) * cand.upper)
        except np.linalg.LinAlgError:
            se = math.inf
        ho = heldout_improvement(y, base.m, ext.m, sigma, layout)
        cov_ext = np.linalg.pinv(ext.J.T @ ext.J)
        ade = heldout_adequacy(y, ext.m, sigma, layout, ext.dm_du, cov_ext, null.heldout)
        row = table[f.name]
        row.update(
            fitted=True,
            LR=lr,
            delta_bic=-lr + math.log(n),
            delta_aicc=_delta_aicc(lr, n, len(base.x)),
            p_value=Null.pvalue(null.max_lr, lr) if f.testable else None,
            strength={
                "value": phi,
                "low": max(phi - 1.96 * se, 0.0) if math.isfinite(se) else 0.0,
                "high": _f(min(phi + 1.96 * se, cand.upper)),
                "units": cand.units,
                "interval": "wald",
            },
            heldout=ho,
            heldout_after=ade,
        )
        fitted.append(
            {
                "name": f.name,
                "testable": f.testable,
                "LR": lr,
                "phi": phi,
                "upper": cand.upper,
                "heldout": ho,
                "adequacy": ade,
                "reason": f.reason,
            }
        )
        exts[f.name] = (pr, ext)
    test = sorted((f for f in fitted if f["testable"]), key=lambda f: -f["LR"])
    if test and len(fitted) > 1:  # margin in the encompassing model {k*, runner-up}
        best = test[0]
        second = max((f for f in fitted if f is not best), key=lambda f: f["LR"])
        pk2 = Packing(model, tuple(added) + (best["name"], second["name"]))
        both = joint_fit(
            Problem(pk2, layout, y, W), exts[best["name"]][1], exts[second["name"]][1], cfg["fit"]["max_nfev"]
        )
        chi_b, chi_s = exts[best["name"]][1].chi2, exts[second["name"]][1].chi2
        best["margin_lr"] = max(chi_s - both.chi2, 0.0)
        best["runner_up"] = second["name"]
        table[best["name"]]["margin"] = {
            "runner_up": second["name"],
            "lr_given_runner_up": best["margin_lr"],
            "runner_up_lr_given_this": max(chi_b - both.chi2, 0.0),
            "lr_difference": best["LR"] - second["LR"],
        }
    verdict = name_effect(
        fitted, out["thresholds"]["max_lr"], dcfg["margin"], dcfg["heldout_alpha"], dcfg["adequacy_alpha"]
    )
    if verdict["decision"] == "named":
        k = verdict["effect"]
        pr, ext = exts[k]
        lo, hi = _profile_interval(pr, ext, by[k])
        table[k]["strength"].update(low=lo, high=hi, interval="profile")
        f = next(f for f in fps if f.name == k)
        eiv = attenuation_corrected(f, table[k]["strength"]["value"], lo, hi, by[k].upper)
        table[k]["strength"]["noise_aware"] = eiv
        out["ext"] = ext
    out["decision"] = verdict
    return out


def scatter_sets(model, layout) -> list:
    """The model's packing-seed row sets (``model.scatter_rows(layout)``, optional in the model
    protocol) that the noise correlation pools with the measured replicates."""
    get = getattr(model, "scatter_rows", None)
    rows = get(layout) if get is not None else None
    return [] if rows is None else [np.asarray(rows, float)]


def _public(it: dict) -> dict:
    return {k: v for k, v in it.items() if k not in ("base", "sigma", "problem", "ext")}


def run_discrepancy(model, measured: CurveSet, config: dict | None = None, seed: int = 0) -> dict:
    """The verdict (JSON-serialisable); see the package docstring for its keys.  BLAS runs on
    one thread (the matrices are small; threads only add overhead)."""
    with threadpool_limits(limits=1):
        return _run(model, measured, config, seed)


def _run(model, measured: CurveSet, config: dict | None, seed: int) -> dict:
    cfg = resolve_config(config)
    layout = Layout.from_measured(measured, cfg["layout"])
    rows = layout.vectors(measured)
    if not np.all(np.isfinite(rows)):
        bad = np.flatnonzero(~np.all(np.isfinite(rows), axis=0))[0]
        raise ValueError(f"observation {layout.labels()[bad]} is not finite in the measured data")
    y = rows.mean(axis=0)
    n_rep = rows.shape[0]
    pool = scatter_sets(model, layout)
    sigma_meas = measurement_covariance(rows, layout, cfg["noise"], pool)
    ss = np.random.SeedSequence(seed)
    rng_fit, rng_boot = (np.random.default_rng(s) for s in ss.spawn(2))
    theta_ref = 0.5 * (np.asarray(model.theta_low, float) + np.asarray(model.theta_high, float))
    added, warm, iters = [], None, []
    first = final = None
    for _ in range(cfg["decision"]["max_additions"] + 1):
        theta_now = theta_ref if warm is None else warm[: len(theta_ref)]
        sm = model.model_covariance(theta_now, layout)
        it = _iteration(model, layout, y, sigma_meas, sm, n_rep, added, warm, cfg, rng_fit, rng_boot, pool)
        if sm is not None and warm is None:  # Sigma_model at the fitted theta, then once more
            sm = model.model_covariance(it["base"].x[: len(theta_ref)], layout)
            it = _iteration(
                model, layout, y, sigma_meas, sm, n_rep, added, it["base"].x, cfg, rng_fit, rng_boot, pool
            )
        iters.append(it)
        first = first or it
        final = it
        if it["decision"]["decision"] != "named" or len(added) == cfg["decision"]["max_additions"]:
            break  # at the cap a further name is reported as the remainder, not added
        added.append(it["decision"]["effect"])
        warm = it["ext"].x
    last = iters[-1]
    m_after = last["base"].m
    sigma0 = first["sigma"]
    before = heldout_gap(y, first["base"].m, sigma0, layout)
    after = heldout_gap(y, m_after, sigma0, layout)
    remainder = last["decision"]["decision"] if added else None
    decision = "named" if added else last["decision"]["decision"]
    reason, alternatives = last["decision"]["reason"], last["decision"]["alternatives"]
    strength = partial = None
    # each added effect's strength as the iteration that named it estimated it (the final
    # model's joint refit is in theta_after)
    strengths = {}
    for it, e in zip(iters, added, strict=False):
        s = dict(it["candidates"][e]["strength"])
        strengths[e] = {"value": s["value"], "low": s["low"], "high": s["high"], "units": s["units"],
                        "noise_aware": s.get("noise_aware")}  # fmt: skip
    if added:
        strength = strengths[added[0]]
    if added and remainder not in ("none", "named"):
        # post-addition residual test (pitfall 10): a name stands only if the extended model leaves
        # no discrepancy the library cannot explain; else the named effect may be a mimic
        partial = {"effects": list(added), "strength": strength, "remainder": remainder}
        decision, strength = "unexplained", None
        alternatives = list(added) + [a for a in alternatives if a not in added]
        reason = (
            f"adding {' + '.join(added)} leaves a discrepancy ({remainder}: {reason}); "
            "not named, it may mimic an effect outside the library"
        )
        added = []
    sd = np.sqrt(np.diag(sigma0))
    verdict = {
        "decision": decision,
        "effect": added[0] if added else None,
        "effects": added,
        "alternatives": alternatives,
        "reason": reason,
        "remainder": remainder,
        "partial": partial,
        "strength": strength,
        "strengths": strengths if added else {},
        "gap_before": before,
        "gap_after": after,
        "gap_closure": closure(before, after),
        "candidates": first["candidates"],
        "discrepancy_map": first["discrepancy_map"],
        "iterations": [_public(i) for i in iters],
        "layout": layout.labels(),
        "vectors": {
            "y": y.tolist(),
            "sd": sd.tolist(),
            "sigma": sigma0.tolist(),
            "m_before": first["base"].m.tolist(),
            "m_after": np.asarray(m_after).tolist(),
        },
        "theta_before": first["theta"],
        "theta_after": final["theta"],
        "seeds": {
            "seed": int(seed),
            "fit": "SeedSequence(seed).spawn(2)[0]",
            "bootstrap": "SeedSequence(seed).spawn(2)[1]",
        },
        "config": cfg,
        "config_hash": config_hash(cfg),
    }
    return json.loads(json.dumps(verdict, default=_json_default))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {type(o)}")
