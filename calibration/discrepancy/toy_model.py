"""Tier-A analytic compaction model (a toy; every effect signature below is an *assumption*).

Base model, ``theta = (kawakita_pressure P_k [Pa], unloading_modulus E [Pa], bond_strength s0 [Pa])``:

* loading: Kawakita ``C = a P / (P_k + P)`` with ``a = 0.55`` (fixed by the fill density);
* unloading: elastic recovery ``C(P) = C_p - (1 - C_p) (P_p - P) / E``;
* strength: Ryshkewitch-Duckworth ``s = s0 exp(-k_b e)``, ``k_b = 10``, tablet porosity
  ``e = 1 - D0 / (1 - C_final)``, fill relative density ``D0 = 0.4``; tablet scatter CV
  ``tablet_cv`` (a model constant, e.g. from a tester repeatability study);
* transmission ratio lower / upper = 1.

Effects (``phi``, 0 = off):

* ``wall_friction`` mu_w [1]: Janssen ``T = exp(-4 mu_w K h0/D (1 - C))`` (K = 0.4, h0/D = 1);
  the powder sees the mean pressure ``P (1 - T) / (-ln T)``; S6 shows T (separating observable);
* ``rolling_resistance`` mu_r [1]: ``C *= 1 - mu_r exp(-P / 3 MPa)`` (S1 only);
* ``adhesion`` P_a [Pa]: loading pressure ``P^2 / (P + P_a)`` (S1 resistance), less recovery at the
  unloading tail ``+20 P_a / E exp(-P / 0.1 P_p)``, strength intercept ``+0.5 P_a``;
* ``plasticity`` phi_p [1]: elastic-plastic, curved unloading: recovery times
  ``(1 + phi_p 4 s (1 - s))``, ``s = P / P_p`` (S4 only);
* ``bond_strength_scatter`` cv_b [1] (Weibull-like): mean ``*(1 - cv_b^2)``, tablet CV
  ``sqrt(tablet_cv^2 + cv_b^2)`` (variance kind: zero slope at 0);
* ``rate`` phi_r [1 per ln speed], ``L = ln(v / v_ref)``: ``P_k, s0 *= 1 + phi_r L`` and less S3
  densification ``-0.02 phi_r L (P / 200 MPa)^2``, extra recovery ``0.02 phi_r L sqrt(1 - s)``;
  needs two punch speeds to be told from speed-independent effects (untestable otherwise).

Out of the library (generator only): ``solid_compressibility`` c_s [1/Pa] (loading
``+(1 - C) c_s P``, recovered on unloading) and ``machine_compliance`` c_m [1/Pa] (measured
``C + c_m P`` on loading and unloading).

:func:`synthesize` makes measured :class:`CurveSet` data with replicate noise (white plus a
per-replicate offset and slope along the curves, a per-replicate strength factor) from a seed.
"""

from __future__ import annotations

import math

import numpy as np

from calibration.discrepancy.model import Candidate
from calibration.discrepancy.observations import CurveSet, Layout

A_KAW, D0, K_B, K_JANSSEN, H0_D, P_ROLL, P_REF = 0.55, 0.4, 10.0, 0.4, 1.0, 3e6, 200e6
V_REF = 0.01  # m/s, the model's reference punch speed
THETA_TRUE = np.array([10e6, 5e9, 15e6])
CANDIDATES = [
    Candidate(
        "wall_friction",
        "1",
        0.5,
        0.05,
        ("S6",),
        "mean",
        "die-wall friction (Janssen)",
        "measure the lower punch pressure (transmission ratio, S6)",
    ),
    Candidate(
        "rolling_resistance",
        "1",
        1.0,
        0.1,
        ("S1",),
        "mean",
        "rolling resistance, rearrangement (S1)",
        "sample the loading curve below 0.1 P_max",
    ),
    Candidate(
        "adhesion", "Pa", 20e6, 1e6, ("S1",), "mean", "adhesive contacts", "sample S1, S4 and strength"
    ),
    Candidate(
        "plasticity", "1", 2.0, 0.1, ("S4",), "mean", "elastic-plastic unloading", "record the unloading"
    ),
    Candidate(
        "bond_strength_scatter",
        "1",
        0.5,
        0.1,
        ("S5v",),
        "variance",
        "Weibull bond-strength scatter",
        "break several tablets per level and replicate",
    ),
    Candidate(
        "rate",
        "1",
        0.3,
        0.02,
        ("multi_speed",),
        "mean",
        "strain-rate sensitivity",
        "compact at a second punch speed",
    ),
]
OUT_OF_LIBRARY = ("solid_compressibility", "machine_compliance")


class ToyCompaction:
    """Tier-A model implementing the protocol of :mod:`calibration.discrepancy.model`."""

    theta_names = ["kawakita_pressure", "unloading_modulus", "bond_strength"]
    theta_units = ["Pa", "Pa", "Pa"]
    theta_low = np.array([2e6, 1e9, 2e6])
    theta_high = np.array([50e6, 30e9, 100e6])

    def __init__(self, tablet_cv: float = 0.07, model_sd: dict | None = None, candidates=None):
        self.tablet_cv = float(tablet_cv)
        self.model_sd = model_sd
        self.candidates = list(CANDIDATES if candidates is None else candidates)

    # ------------------------------------------------------------------ physics
    @staticmethod
    def _speed_log(speed) -> float:
        return math.log(speed / V_REF) if speed else 0.0

    def loading(self, p, theta, phi, speed=None):
        """``(C_true, C_measured, T)`` at upper pressures ``p`` [Pa]."""
        p = np.asarray(p, float)
        pk, _, _ = theta
        lg = self._speed_log(speed)
        rate = phi.get("rate", 0.0)
        pk = pk * (1.0 + rate * lg)
        pa = phi.get("adhesion", 0.0)
        pe = p * p / (p + pa) if pa > 0 else p
        mu = phi.get("wall_friction", 0.0)
        c = A_KAW * pe / (pk + pe)
        t = np.ones_like(p)
        if mu > 0:
            for _ in range(6):
                lnt = -4.0 * mu * K_JANSSEN * H0_D * (1.0 - c)
                t = np.exp(lnt)
                g = (1.0 - t) / -lnt
                c = A_KAW * pe * g / (pk + pe * g)
            pm = pe * g
        else:
            pm = pe
        c = c * (1.0 - phi.get("rolling_resistance", 0.0) * np.exp(-p / P_ROLL))
        c = c - 0.02 * rate * lg * (pm / P_REF) ** 2
        c = c + (1.0 - c) * phi.get("solid_compressibility", 0.0) * pm
        return c, c + phi.get("machine_compliance", 0.0) * p, t

    def recovery(self, p, peak, c_peak, theta, phi, speed=None):
        """Volume-reduction loss ``C_p - C(P)`` [1] on unloading from ``peak`` to ``p`` [Pa]."""
        _, e, _ = theta
        s = np.clip(np.asarray(p, float) / peak, 0.0, 1.0)
        lg = self._speed_log(speed)
        eps = (1.0 - c_peak) * (peak - p) / e * (1.0 + phi.get("plasticity", 0.0) * 4.0 * s * (1.0 - s))
        eps = eps - 20.0 * phi.get("adhesion", 0.0) / e * np.exp(-s / 0.1)
        eps = eps + 0.02 * phi.get("rate", 0.0) * lg * np.sqrt(1.0 - s)
        eps = eps + phi.get("solid_compressibility", 0.0) * (1.0 - c_peak) * (peak - p)
        return eps

    def unloading(self, p, peak, theta, phi, speed=None):
        """Measured C [1] at upper pressures ``p`` on unloading from ``peak`` [Pa]."""
        ct, _, _ = self.loading(np.array([peak]), theta, phi, speed)
        c = ct[0] - self.recovery(p, peak, ct[0], theta, phi, speed)
        return c + phi.get("machine_compliance", 0.0) * np.asarray(p, float)

    def strength(self, p, theta, phi, speed=None):
        """``(mean, sd)`` tensile strength [Pa] of tablets compacted at ``p`` [Pa]."""
        p = np.asarray(p, float)
        phi_t = {k: v for k, v in phi.items() if k != "solid_compressibility"}  # the solid recovers fully
        ct_t, _, _ = self.loading(p, theta, phi_t, speed)
        cf = ct_t - self.recovery(np.zeros_like(p), p, ct_t, theta, phi_t, speed)
        e = 1.0 - D0 / (1.0 - cf)
        cvb = phi.get("bond_strength_scatter", 0.0)
        s = theta[2] * (1.0 + phi.get("rate", 0.0) * self._speed_log(speed)) * np.exp(-K_B * e)
        s = s * (1.0 - cvb**2) + 0.5 * phi.get("adhesion", 0.0)
        return s, s * math.sqrt(self.tablet_cv**2 + cvb**2)

    # ------------------------------------------------------------------ protocol
    def predict(self, theta, phi: dict, layout: Layout) -> np.ndarray:
        theta = np.asarray(theta, float)
        out = np.empty(layout.n_obs)
        obs, x, v = layout.observable, layout.x, layout.punch_speed
        load = (obs == "loading_volume_reduction") | (obs == "transmission_ratio")
        ct, cm, t = self.loading(np.append(x[load], layout.peak_pressure), theta, phi, v)
        idx = np.flatnonzero(load)
        out[idx] = np.where(obs[idx] == "transmission_ratio", t[:-1], cm[:-1])
        sel = obs == "unloading_volume_reduction"
        if sel.any():
            p = x[sel]
            c = ct[-1] - self.recovery(p, layout.peak_pressure, ct[-1], theta, phi, v)
            out[sel] = c + phi.get("machine_compliance", 0.0) * p
        sel = obs == "strength_mean"
        if sel.any():
            m, sd = self.strength(x[sel], theta, phi, v)
            out[sel] = m
            out[obs == "strength_log_sd"] = np.log(sd)
        return out

    def model_covariance(self, theta, layout: Layout):
        """Diagonal ``model_sd[observable]^2`` (strength_mean relative) or None."""
        if not self.model_sd:
            return None
        y = self.predict(theta, {}, layout)
        sd = np.array([self.model_sd.get(str(o), 0.0) for o in layout.observable])
        rel = layout.observable == "strength_mean"
        sd[rel] *= np.abs(y[rel])
        return np.diag(sd**2)


# --------------------------------------------------------------------------- generator
NOISE = {
    "vr_white": 0.004,
    "vr_offset": 0.002,
    "vr_slope": 0.002,
    "lower_rel": 0.005,
    "lower_fs": 0.001,
    "ratio_offset": 0.002,
    "tablet_cv": 0.07,
    "replicate_strength": 0.02,
}
LEVELS = (40e6, 80e6, 120e6, 160e6, 200e6)


def synthesize(
    phi: dict | None = None,
    seed: int = 0,
    noise: float = 1.0,
    theta=THETA_TRUE,
    n_rep: int = 6,
    tablets_per_level: int = 3,
    levels=LEVELS,
    peak: float = 200e6,
    lower: bool = True,
    unloading: bool = True,
    strength: bool = True,
    speed: float = 0.1,
    n_load: int = 2000,
    n_unload: int = 1000,
    toy_class=None,
) -> CurveSet:
    """Synthetic measured curves from the toy with hidden effects ``phi`` (library or
    :data:`OUT_OF_LIBRARY` names) and replicate noise scaled by ``noise`` (1 = realistic: C to
    0.5 %, lower force 0.5 % of reading + 0.1 % of full scale, tablet CV 7 %).  ``toy_class``: a
    :class:`ToyCompaction` subclass with extra effects (default the toy itself)."""
    phi = dict(phi or {})
    rng = np.random.default_rng(seed)
    toy = (toy_class or ToyCompaction)(tablet_cv=NOISE["tablet_cv"] * noise)
    nz = {k: v * noise for k, v in NOISE.items()}
    p_load = np.linspace(0.0, peak, n_load)
    p_unl = np.linspace(peak, 0.0, n_unload)
    _, c_load, t_load = toy.loading(p_load, theta, phi, speed)
    c_unl = toy.unloading(p_unl, peak, theta, phi, speed)
    loading, unl = [], []
    for _ in range(n_rep):
        off, slope = rng.normal(0, nz["vr_offset"]), rng.normal(0, nz["vr_slope"])
        cl = c_load + off + slope * p_load / peak + rng.normal(0, nz["vr_white"], n_load)
        cl[0] = 0.0
        lo = None
        if lower:
            lo = t_load * p_load * (1 + rng.normal(0, nz["ratio_offset"])) + rng.normal(0, 1, n_load) * (
                nz["lower_rel"] * t_load * p_load + nz["lower_fs"] * peak
            )
        loading.append((p_load.copy(), lo, cl))
        cu = c_unl + off + slope * p_unl / peak + rng.normal(0, nz["vr_white"], n_unload)
        unl.append((p_unl.copy(), cu))
    tabs = None
    if strength:
        pp, ss, rr = [], [], []
        for r in range(n_rep):
            fac = 1.0 + rng.normal(0, nz["replicate_strength"])
            for lv in levels:
                p = lv * (1.0 + 0.002 * np.sort(rng.standard_normal(tablets_per_level)))
                m, sd = toy.strength(p, theta, phi, speed)
                pp.append(p)
                ss.append(fac * (m + sd * rng.standard_normal(tablets_per_level)))
                rr.append(np.full(tablets_per_level, r + 1))
        tabs = (np.concatenate(pp), np.concatenate(ss), np.concatenate(rr))
    return CurveSet(loading, unl if unloading else None, tabs, speed)
