"""Discrepancy workflow (issue #6): locate the misfit after calibration, name the missing effect
from a library, add it, recalibrate, and show the held-out gap shrink -- or answer "none".

Implements §4 of ``shared/discrepancy.md``; model-agnostic, numpy / scipy only.

Modules
-------
observations  :class:`CurveSet` (SI data), :class:`Layout` (frozen observation vector with
              segments S1-S6 + S5v, blocks, held-out blocks / condition), ``punch_curves.csv`` I/O
noise         Sigma = Sigma_meas (replicates: smoothed variances, correlation by Ledoit-Wolf or a
              segment factor model) + Sigma_model + floor
model         the model protocol (below), :class:`Candidate`, parameter packing
fit           whitened multi-start least squares, Jacobian, P_perp, extended / joint / profile fits
screening     fingerprints G_k, F_k = P_perp G_k, identifiability, scores, confusability, MDE
bootstrap     parametric bootstrap null (re-estimates Sigma from simulated replicate rows)
decision      D0 and the naming rules (a)-(d)
gap           held-out whitened RMSE R, excess D, gap closure; rule (c) held-out test
workflow      :func:`run_discrepancy` -> verdict dict (JSON-serialisable)
toy_model     Tier-A analytic model (a toy; its signatures are assumptions) and data generator
plots         discrepancy map, residual curves, candidate ranking, measured vs simulated

Model protocol
--------------
::

    theta_names: list[str]                     # p calibrated parameters
    theta_low, theta_high: np.ndarray (p,)     # bounds, SI units
    candidates: list[Candidate]                # effect library, each off at phi = 0, phi in [0, upper]
    predict(theta: np.ndarray (p,), phi: dict[str, float], layout: Layout) -> np.ndarray (layout.n_obs,)
        # noise-free mean of the layout's vector; a simulator can run and call
        # layout.mean_vector(simulated CurveSet); names absent from phi are off
    model_covariance(theta: np.ndarray (p,), layout: Layout) -> np.ndarray (n_obs, n_obs) | None
        # covariance of the *mean* prediction (DEM seed scatter + surrogate variance), or None
    scatter_rows(layout: Layout) -> np.ndarray (n_seeds, n_obs) | None   # optional
        # layout vectors of the model's own packing-seed runs: pooled into the noise correlation
    fingerprint_noise(layout: Layout) -> {name: np.ndarray (r, n_obs) | None}   # optional
        # factor A of the covariance A^T A of each candidate's fingerprint estimate (per unit phi)

``Candidate(name, units, upper, probe, requires=(), kind="mean"|"variance", description,
experiment)``: ``requires`` are layout features needed to separate it (segment names such as
``"S6"``; ``"multi_speed"``), ``experiment`` the measurement that would make it testable.

Verdict keys
------------
``decision`` (none | named | ambiguous | unexplained | untestable), ``effect`` (first name or
None), ``effects`` (greedy path, <= 2), ``alternatives``, ``reason``, ``remainder`` (outcome
after the additions), ``partial`` (effects added before an unexplained remainder, rule (e)),
``strength`` {value, low, high, units, noise_aware} (95 % profile interval; ``noise_aware``
{value, low, high, attenuation}: corrected for the fingerprint's own noise,
:func:`~calibration.discrepancy.screening.attenuation_corrected`) of the first,
``strengths`` {effect: the same} of every added effect (from the iteration that named it; an
effect that ``needs`` another, adhesion after plasticity, can only be named second),
``gap_before`` / ``gap_after`` / ``gap_closure`` (held-out ``block``, ``condition``, ``all``;
overall and per segment), ``candidates`` (score, score_p, identifiability, testable, reason,
mde, LR, delta_bic, delta_aicc, p_value, strength, heldout, margin, segment_profile,
confusability), ``discrepancy_map`` (per segment: chi2_per_n, n, bias, lag1_autocorr, p),
``iterations``, ``layout`` (entry labels), ``vectors`` (y, sd, m_before, m_after),
``theta_before`` / ``theta_after``, ``seeds``, ``config`` and ``config_hash``.
"""

from calibration.discrepancy.model import Candidate
from calibration.discrepancy.observations import CurveSet, Layout, read_curveset, write_curveset
from calibration.discrepancy.workflow import DEFAULTS, run_discrepancy

__all__ = [
    "Candidate",
    "CurveSet",
    "DEFAULTS",
    "Layout",
    "read_curveset",
    "run_discrepancy",
    "write_curveset",
]
