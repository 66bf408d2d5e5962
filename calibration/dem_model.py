"""The DEM-backed model of the discrepancy workflow (the protocol of
:mod:`calibration.discrepancy.model`).

Built from finished runs (:mod:`calibration.discrepancy_runs`):

- the base model m0(theta): a Kriging surrogate (:class:`calibration.surrogate.CurveSurrogate`,
  noise term for the DEM scatter) of the layout vector of each base-model design run, over
  theta in the unit cube; entries a single run cannot give (the replicate-scatter observable)
  come from the reference runs at theta0 and do not depend on theta;
- each candidate effect k as its response at theta0, measured at the probe levels
  l_1 < l_2 < ... (one by default) as D_j = v(probe runs at l_j) - v(reference runs), the two
  sets of runs sharing their packing seeds (common random numbers), so the difference is the
  effect's and not the packing's: m_k(theta, phi) = m0(theta) + r_k(phi), r_k linear on
  [0, l_1] (``phi / l_1 D_1``; quadratic ``(phi / l_1)^2 D_1`` for a variance effect, whose
  signal has zero slope at 0, and with one level quadratic beyond it too), then linear between
  the levels and beyond the last with the last segment's slope (the measured responses are not
  linear: rolling resistance at 0.5 gave 0.20 times its response at 0.2);
- an effect that acts only together with another one (``conditional``: adhesion, the EEPA
  surface energy, acts only on plastic contacts) is probed with that one on at its probe step
  l_p, and its response is measured against that one's probe runs of the same seeds:
  r_k(phi; phi_p) = (phi_p / l_p)^e r_k|l_p(phi) for phi_p <= l_p, zero while the needed effect
  is off.  The power is the EEPA contact law's: the adhesive well 1.5 pi dgamma a_p grows with
  the plastic contact radius a_p = sqrt(2 R* delta_p), and delta_p = lambda_p^(1/n) delta_max,
  so e = 1 / (2 n) (1/3 at the slope exponent n = 1.5) while the well is below its cap.  Above
  l_p the law does not hold at the tablet scale (tiny scale, 2026-12-25: from plasticity 0.5 to
  0.85 the tablet-strength response doubled and the loading response shrank to 0.24-0.36 of
  itself in S2-S3, where the law says 1.19 times both), so where the needed effect has more probe levels
  (``conditional_levels``) the effect is probed at each of them too, and its response is
  interpolated linearly in phi_p between them, each observable on its own (held at the top
  level above it): r_k(phi; phi_p) = r_k|l_p(phi) + phi / s_k (R(phi_p) - R(l_p)), s_k the
  effect's step;
- the model covariance (diagonal here; correlated in the total as the measured noise is,
  :func:`calibration.discrepancy.noise.model_part`): the surrogate's latent variance plus
  Sigma_DEM, the packing-seed variance of one run from the reference runs (the design runs share
  one packing, so the surrogate predicts that packing's curves, not the mean over packings);
- the fingerprints' own scatter is not in that covariance: :meth:`DEMModel.fingerprint_noise`
  gives it to the screening (testability, MDE), since an effect that acts during the fill
  changes the packing and its probe runs lose the common random numbers; the claim is checked
  by the confirmation runs.

theta is in unit-cube coordinates (``theta_low`` 0, ``theta_high`` 1; log-scaled parameters
such as the shear modulus are uniform in the log); :meth:`DEMModel.physical` converts.
"""

from __future__ import annotations

import numpy as np

from .discrepancy.model import Candidate
from .discrepancy.observations import log_sd_variance
from .effects import EFFECTS
from .surrogate import CurveSurrogate
from .synthesize import curveset_of

__all__ = ["DEMModel", "curveset"]


def curveset(runs: list[dict], punch_speed: float | None = None):
    """A CurveSet with one replicate per run (:func:`calibration.synthesize.curveset_of`)."""
    return curveset_of(runs, punch_speed)


class DEMModel:
    """Discrepancy model from DEM runs (module docstring).

    Parameters
    ----------
    space : ParameterSpace of theta
    design_unit : (n, d) unit-cube design points; design_runs : their run_curves dicts (None:
        the run stopped early and is left out)
    reference : run_curves dicts of the base model at ``theta_ref`` (unit cube), one per seed
    probes : ``{effect: [run_curves dicts]}`` at ``theta_ref`` with the effect at its probe
        step, item K sharing the packing of ``reference[K]``; None for a run that stopped early
        (that seed is left out of the effect's differences, with its base run)
    probe_steps : ``{effect: step}``
    unprobed : ``{effect: (the effect it needs, why)}``: candidates without probe runs, listed as
        untestable (they require a layout feature no data carry)
    levels : ``{effect: [(level, [run_curves dicts]), ...]}``: more probe levels above the
        step (ascending), item K of each sharing the packing of ``reference[K]``
    conditional : ``{effect: (needed effect, its level, power e)}``: effects of ``probes``
        whose runs had the needed effect on at that level (its probe step); their response is
        measured against the needed effect's probe runs and scales as (phi_needed / level)^e
        below it (module docstring)
    conditional_levels : ``{effect: [(needed level, runs, base runs), ...]}``: a conditional
        effect's probe runs (at its step) with the needed effect at its higher levels, and the
        needed effect's runs alone at those levels, item K of each sharing a packing seed
    """

    def __init__(self, space, design_unit, design_runs, reference, probes, probe_steps, theta_ref,
                 punch_speed=None, seed: int = 0, unprobed: dict | None = None,
                 levels: dict | None = None, conditional: dict | None = None,
                 conditional_levels: dict | None = None):  # fmt: skip
        self.space = space
        keep = [i for i, r in enumerate(design_runs) if r is not None]
        if len(keep) < space.dim + 2:
            raise ValueError(f"only {len(keep)} usable base-model runs for {space.dim} parameters "
                             f"(need at least {space.dim + 2})")  # fmt: skip
        self.design_unit = np.asarray(design_unit, float)[keep]
        self.design_runs = [design_runs[i] for i in keep]
        self.reference = list(reference)
        self.probes = {k: list(v) for k, v in probes.items()}
        for k, v in list(self.probes.items()):
            if sum(r is not None for r in v) < 1:
                raise ValueError(f"effect {k}: no probe run finished")
        self.probe_steps = dict(probe_steps)
        self.conditional = {k: (str(n), float(lv), float(e)) for k, (n, lv, e) in (conditional or {}).items()}
        for k, (n, lv, e) in self.conditional.items():
            if k not in self.probes or n not in self.probes or n in self.conditional or lv <= 0 or e <= 0:
                raise ValueError(f"conditional effect {k} needs probe runs of itself and of {n} "
                                 f"(not itself conditional) at a level > 0 and a power > 0, got "
                                 f"{lv}, {e}")  # fmt: skip
        self.conditional_levels = {k: sorted(((float(lv), list(r), list(b)) for lv, r, b in v),
                                             key=lambda t: t[0])
                                   for k, v in (conditional_levels or {}).items()}  # fmt: skip
        for k, v in self.conditional_levels.items():
            if k not in self.conditional:
                raise ValueError(f"conditional_levels of {k}: it is not a conditional effect")
            lv = [self.conditional[k][1]] + [t[0] for t in v]
            if any(b <= a for a, b in zip(lv, lv[1:], strict=False)):
                raise ValueError(f"levels of the effect {k} needs must rise from {lv[0]}: {lv}")
        self.levels = {k: sorted(((float(lv), list(r)) for lv, r in v), key=lambda t: t[0])
                       for k, v in (levels or {}).items() if k in self.probes}  # fmt: skip
        for k, v in self.levels.items():
            lv = [self.probe_steps[k]] + [t[0] for t in v]
            if any(b <= a for a, b in zip(lv, lv[1:], strict=False)):
                raise ValueError(f"probe levels of {k} must rise from the step {lv[0]}: {lv}")
        #: ``{effect: (l_1, l_2, ...)}``: where the response has knots (screening.response_curve)
        self.probe_levels = {k: (self.probe_steps[k], *(t[0] for t in self.levels.get(k, ())))
                             for k in self.probes}  # fmt: skip
        self.theta_ref = np.asarray(theta_ref, float)
        self.punch_speed = punch_speed
        self.seed = int(seed)
        self.theta_names = [f"{p.name} (unit)" for p in space]
        self.theta_low = np.zeros(space.dim)
        self.theta_high = np.ones(space.dim)
        self.candidates = [
            Candidate(name=k, units=EFFECTS[k].units, upper=EFFECTS[k].upper, probe=self.probe_steps[k],
                      requires=_requires(k), kind=EFFECTS[k].kind, description=EFFECTS[k].description,
                      needs=(self.conditional[k][0],) if k in self.conditional else ())
            for k in self.probes
        ]  # fmt: skip
        for k, (needs, why) in (unprobed or {}).items():  # untestable: a feature the data never carry
            e = EFFECTS[k]
            self.candidates.append(Candidate(name=k, units=e.units, upper=e.upper, probe=e.probe,
                                             requires=(f"{needs}_in_model",), kind=e.kind,
                                             description=e.description, experiment=why))  # fmt: skip
        self._cache: dict[int, dict] = {}
        self._last_base: tuple | None = None  # (layout id, theta bytes, (m0, var)): predict at one theta

    def physical(self, theta_unit) -> dict[str, float]:
        """``{parameter: value}`` in its units at unit-cube ``theta_unit``."""
        x = self.space.from_unit(np.clip(np.asarray(theta_unit, float), 0.0, 1.0))
        return {p.name: float(v) for p, v in zip(self.space, x, strict=True)}

    # --- the layout-dependent parts, built once per layout --------------------------------------
    def _parts(self, layout) -> dict:
        key = id(layout)
        if key in self._cache:
            return self._cache[key]
        V = np.array([layout.mean_vector(curveset([r], self.punch_speed)) for r in self.design_runs])
        gp_cols = np.flatnonzero(np.all(np.isfinite(V), axis=0))
        sur = CurveSurrogate(noise=True, seed=self.seed).fit(self.design_unit, V[:, gp_cols])
        ref = layout.mean_vector(curveset(self.reference, self.punch_speed))
        # one row per reference run (one packing seed each); None below two seeds
        ref_rows = None
        if len(self.reference) > 1:
            ref_rows = layout.vectors(curveset(self.reference, self.punch_speed))
        def pairs(runs, base):  # the seeds where both the run and its base run finished
            idx = [i for i, r in enumerate(runs) if r is not None and i < len(base) and base[i] is not None]
            return [runs[i] for i in idx], [base[i] for i in idx]

        def shift(runs, base):  # D: the runs' mean vector minus that of the base runs of their seeds
            runs, base = pairs(runs, base)
            if not runs:
                raise ValueError("a probe level has no seed where both its run and its base run finished")
            return layout.mean_vector(curveset(runs, self.punch_speed)) - layout.mean_vector(
                curveset(base, self.punch_speed))

        prints, print_noise, knots = {}, {}, {}
        for k, runs in self.probes.items():
            base = self.probes[self.conditional[k][0]] if k in self.conditional else self.reference
            d = shift(runs, base) / self.probe_steps[k]
            prints[k] = np.where(np.isfinite(d), d, 0.0)
            runs_k, base_k = pairs(runs, base)
            base_rows = None if ref_rows is None else layout.vectors(curveset(base_k, self.punch_speed))
            print_noise[k] = self._print_noise(layout, k, runs_k, base_rows, base_k)
            knots[k] = [(self.probe_steps[k], prints[k] * self.probe_steps[k])]
            for lv, more in self.levels.get(k, ()):
                D = shift(more, base)
                knots[k].append((lv, np.where(np.isfinite(D), D, 0.0)))
        # a conditional effect's response at the needed effect's levels (module docstring)
        need_knots = {}
        for k, more in self.conditional_levels.items():
            need_knots[k] = [(self.conditional[k][1], prints[k] * self.probe_steps[k])]
            for lv, runs, base in more:
                D = shift(runs, base)
                need_knots[k].append((lv, np.where(np.isfinite(D), D, 0.0)))
        parts = {"gp_cols": gp_cols, "surrogate": sur, "ref": ref, "prints": prints, "ref_rows": ref_rows,
                 "print_noise": print_noise, "scatter": self._seed_scatter(layout, gp_cols, ref_rows),
                 "knots": knots, "need_knots": need_knots}
        self._cache[key] = parts
        return parts

    def _print_noise(self, layout, k: str, runs, ref_rows, base=None) -> np.ndarray | None:
        """Factor ``A (r, n_obs)`` of the covariance of effect ``k``'s fingerprint (per unit of
        strength), ``A^T A = S_d / n / step^2``: ``S_d`` the sample covariance of the per-seed
        differences ``d_i = v(probe_i) - v(base_i)`` (``ref_rows``: the rows of the base runs
        ``base``, by default the reference runs).  The replicate-scatter entries
        (``strength_log_sd``: one value from all seeds, the same in every row) add the sampling
        variances (``Layout.log_sd_variance``) of the probe set and of the base set (taken as
        independent: the probe's scatter is its own draw).  None below two seeds."""
        n = len(runs)
        if n < 2 or ref_rows is None:
            return None
        base = self.reference if base is None else base
        cs = curveset(runs, self.punch_speed)
        d = layout.vectors(cs) - ref_rows[:n]
        d = np.where(np.isfinite(d), d, 0.0)
        A = (d - d.mean(axis=0)) / (np.sqrt(n * (n - 1.0)) * self.probe_steps[k])
        idx = np.flatnonzero(layout.observable == "strength_log_sd")
        if idx.size:
            ref = curveset(base[:n], self.punch_speed)
            var = layout.log_sd_variance(cs) + layout.log_sd_variance(ref)
            D = np.zeros((idx.size, layout.n_obs))
            D[np.arange(idx.size), idx] = np.sqrt(np.where(np.isfinite(var), var, 0.0)) / self.probe_steps[k]
            A = np.vstack([A, D])
        return A

    def fingerprint_noise(self, layout) -> dict:
        """``{effect: A or None}``, ``Cov(fingerprint) = A^T A`` (:meth:`_print_noise`)."""
        return dict(self._parts(layout)["print_noise"])

    def _seed_scatter(self, layout, gp_cols, ref_rows) -> np.ndarray:
        """Sigma_DEM (n_obs,): the packing-seed variance of one run, from the reference runs
        (one per seed), pooled over each segment's entries (a few seeds give a rough variance
        per entry, a segment's mean of them is steadier).  The base model's runs share one
        packing (common random numbers), so its prediction carries one packing's offset:
        this variance is part of the model's error.  For the replicate-scatter observable
        (one value from all reference seeds) the variance of a log SD (:func:`log_sd_variance`)."""
        out = np.zeros(layout.n_obs)
        if ref_rows is None:
            return out
        var = np.var(ref_rows, axis=0, ddof=1)
        cols = np.zeros(layout.n_obs, bool)
        cols[gp_cols] = True
        for seg in dict.fromkeys(layout.segment.tolist()):
            sel = (layout.segment == seg) & cols & np.isfinite(var)
            if sel.any():
                out[sel] = float(np.mean(var[sel]))
        log_sd = (layout.observable == "strength_log_sd") & ~cols
        out[log_sd] = log_sd_variance(max(len(self.reference) - 1, 1))
        return out

    def base_mean(self, theta, layout) -> tuple[np.ndarray, np.ndarray]:
        """``(m0 (n_obs,), latent variance (n_obs,))`` of the base model at unit-cube ``theta``."""
        parts = self._parts(layout)
        theta = np.asarray(theta, float)
        key = (id(layout), theta.tobytes())
        if self._last_base is not None and self._last_base[0] == key:
            m, var = self._last_base[1]
            return m.copy(), var.copy()
        m = parts["ref"].copy()
        var = np.zeros(layout.n_obs)
        mu, sd = parts["surrogate"].predict(theta[None, :], return_std=True)
        m[parts["gp_cols"]] = mu[0]
        var[parts["gp_cols"]] = np.asarray(sd)[0] ** 2
        self._last_base = (key, (m.copy(), var.copy()))
        return m, var

    def predict(self, theta, phi: dict, layout) -> np.ndarray:
        parts = self._parts(layout)
        m, _ = self.base_mean(theta, layout)
        phi = phi or {}
        for k, v in phi.items():
            if not v or k not in parts["prints"]:
                continue
            scale = 1.0
            if k in self.conditional:  # acts only with the needed effect (module docstring)
                need, level, power = self.conditional[k]
                p = max(float(phi.get(need, 0.0)), 0.0)
                if p > level and k in parts["need_knots"]:
                    m = m + self._response(parts, k, float(v)) + float(v) / self.probe_steps[k] * (
                        self._need_response(parts["need_knots"][k], p) - parts["need_knots"][k][0][1])
                    continue
                scale = (p / level) ** power
            if scale > 0:
                m = m + scale * self._response(parts, k, float(v))
        return m

    @staticmethod
    def _need_response(knots, p: float) -> np.ndarray:
        """R(p): a conditional effect's response at its step, interpolated linearly between the
        needed effect's levels ``knots`` [(level, D), ...] (rising) and held above the top one."""
        if p >= knots[-1][0]:
            return knots[-1][1]
        j = int(np.searchsorted([lv for lv, _ in knots], p))  # knots[j-1][0] < p <= knots[j][0]
        (la, Da), (lb, Db) = knots[j - 1], knots[j]
        return Da + (p - la) / (lb - la) * (Db - Da)

    def _response(self, parts, k: str, v: float) -> np.ndarray:
        """r_k(v) (module docstring): the effect's response at strength ``v`` from its knots."""
        knots = parts["knots"][k]
        l1, D1 = knots[0]
        if EFFECTS[k].kind == "variance" and (v <= l1 or len(knots) == 1):
            return (v / l1) ** 2 * D1
        if v <= l1 or len(knots) == 1:
            return v * parts["prints"][k]
        j = min(int(np.searchsorted([lv for lv, _ in knots], v)), len(knots) - 1)  # segment [l_j, l_j+1]
        (la, Da), (lb, Db) = knots[j - 1], knots[j]
        return Da + (v - la) / (lb - la) * (Db - Da)

    def scatter_rows(self, layout) -> np.ndarray | None:
        """The layout vectors ``(n_seeds, n_obs)`` of the reference runs (one packing seed
        each; None below two): the model's packing scatter, pooled into the noise
        correlation (:func:`calibration.discrepancy.noise.segment_factor`)."""
        return self._parts(layout)["ref_rows"]

    def model_covariance(self, theta, layout) -> np.ndarray:
        """Diagonal: the surrogate's latent variance plus the packing-seed variance
        (:meth:`_seed_scatter`)."""
        _, var = self.base_mean(theta, layout)
        return np.diag(var + self._parts(layout)["scatter"])


def _requires(name: str) -> tuple:
    """The layout features that separate an effect (:class:`calibration.discrepancy.model.Candidate`)."""
    return {"wall_friction": ("S6",), "plasticity": ("S4",), "bond_strength_scatter": ("S5v",),
            "adhesion": ("S4",), "rolling_resistance": ("S1",)}.get(name, ())  # fmt: skip
