"""The DEM runs of the discrepancy workflow: base-model design, reference, probe and
confirmation runs, each a resumable press run in its own folder.

A :class:`DiscrepancySetup` holds the material template, the calibration-scale overrides, the
base model's calibrated parameters theta (:class:`calibration.parameters.ParameterSpace`), the
design size, the packing seed of the model runs and the probe steps of the effects.  Every run
is the template with the overrides, every effect of :mod:`calibration.effects` off except the
ones asked for, theta, and a seed:

- ``design/pNN``: the base model at the points of an optimal Latin hypercube over theta, packing
  seed ``seed`` (as the calibration runs: the scatter between them is the surrogate's noise);
- ``probe/ref_sK``: the base model at the baseline fit theta0 (``probe_at: fit``; or at the
  design centre, shared by every data set: ``probe_at: centre``), packing seeds ``seed + K``
  (K = 1 .. ``reference_seeds``): the DEM seed scatter (Sigma_DEM) and the effects' zero point;
- ``probe/<effect>_sK``: the same with one effect at its probe step: the effect's fingerprint
  by common random numbers (the same packing as ``ref_sK``, so the difference is the effect
  and not the packing); a ``variance`` effect gets every seed, a ``mean`` effect the first;
  ``probe: {effect: [step, level_2, ...]}`` adds ``probe/<effect>_L<j>_sK`` at the higher
  levels (same seeds), the knots of a response that is not linear in the strength
  (:class:`calibration.dem_model.DEMModel`);
- ``confirm/sK``: the final model (theta, the named effect's strength) at the reference seeds,
  to confirm the claim with the real DEM and not only the linearised model.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .design import optimal_latin_hypercube
from .effects import EFFECTS, effect_values, off_values
from .parameters import ParameterSpace
from .run_curves import run_curves

__all__ = ["NEEDS", "DiscrepancySetup", "load_curves", "need_level", "needs_power", "parse_probe",
           "parse_probe_level", "probe_effects", "probe_names", "run_point", "unprobed"]

_DEFAULTS = {"n_design": 8, "seed": 7, "reference_seeds": 3, "threads": 1, "design_seed": 5,
             "effects": [n for n, e in EFFECTS.items() if e.testable], "probe": {},
             "probe_at": "fit", "probe_seeds": None}  # fmt: skip


def _fail(where: str, key: str, why: str) -> ValueError:
    return ValueError(f"{where}: '{key}' {why}")


@dataclass
class DiscrepancySetup:
    """The model side of the discrepancy workflow (module docstring).  ``overrides`` are
    run-config paths (:func:`calibration.pipeline.dem_stage.apply_overrides`); ``probe``
    overrides the effects' default probe steps (:data:`calibration.effects.EFFECTS`): a value,
    or a rising list of levels (the first is the step)."""

    template: Path
    space: ParameterSpace
    overrides: dict = field(default_factory=dict)
    n_design: int = 8
    seed: int = 7
    design_seed: int = 5
    reference_seeds: int = 3
    effects: tuple[str, ...] = tuple(_DEFAULTS["effects"])
    probe: dict = field(default_factory=dict)
    threads: int = 1
    probe_at: str = "fit"  # "fit": at each case's theta0; "centre": at the design centre, shared
    probe_seeds: int | None = None  # seeds of a mean effect's probe runs (None: every reference seed)

    @classmethod
    def from_dict(cls, cfg: dict, where: str = "discrepancy config", root: Path | None = None):
        """From a mapping with ``template``, ``parameters`` (ParameterSpace entries) and the
        optional keys of the dataclass; errors name ``where``, the key and the allowed range."""
        if not isinstance(cfg, dict):
            raise ValueError(f"{where}: expected a mapping")
        known = {"template", "parameters", "overrides", *_DEFAULTS}
        for k in cfg:
            if k not in known:
                raise _fail(where, k, f"is not a key (known: {', '.join(sorted(known))})")
        for k in ("template", "parameters"):
            if k not in cfg:
                raise _fail(where, k, "is missing")
        template = Path(cfg["template"])
        if root is not None and not template.is_absolute():
            template = Path(root) / template
        if not template.is_file():
            raise _fail(where, "template", f"names no file ({template})")
        try:
            space = ParameterSpace.from_dict(cfg["parameters"])
        except (TypeError, ValueError) as err:
            raise _fail(where, "parameters", str(err)) from None
        vals = {k: cfg.get(k, v) for k, v in _DEFAULTS.items()}
        for k, lo, hi in (("n_design", 3, 200), ("reference_seeds", 2, 20), ("threads", 1, 64)):
            if not isinstance(vals[k], int) or not lo <= vals[k] <= hi:
                raise _fail(where, k, f"must be an integer in [{lo}, {hi}], got {vals[k]!r}")
        for k in ("seed", "design_seed"):
            if not isinstance(vals[k], int) or vals[k] < 0:
                raise _fail(where, k, f"must be an integer >= 0, got {vals[k]!r}")
        for name in vals["effects"]:
            if name not in EFFECTS or not EFFECTS[name].testable:
                ok = ", ".join(n for n, e in EFFECTS.items() if e.testable)
                raise _fail(where, "effects", f"has '{name}', not an effect with a switch (known: {ok})")
        for name, step in (vals["probe"] or {}).items():
            e = EFFECTS.get(name)
            lv = step if isinstance(step, list | tuple) else [step]
            ok = e is not None and 1 <= len(lv) <= 4 and all(isinstance(v, int | float) for v in lv)
            if not ok or not all(0.0 < float(v) <= e.upper for v in lv) or any(
                    float(b) <= float(a) for a, b in zip(lv, lv[1:], strict=False)):  # fmt: skip
                rng = (f"in (0, {e.upper}] {e.units}, or a rising list of 1-4 such levels" if e
                       else "a known effect")  # fmt: skip
                raise _fail(where, f"probe.{name}", f"must be {rng}, got {step!r}")
        ps = vals["probe_seeds"]
        if ps is not None and (not isinstance(ps, int) or not 1 <= ps <= vals["reference_seeds"]):
            raise _fail(where, "probe_seeds", f"must be an integer in [1, reference_seeds = "
                                              f"{vals['reference_seeds']}] or null, got {ps!r}")  # fmt: skip
        if vals["probe_at"] not in ("fit", "centre"):
            raise _fail(where, "probe_at", f"must be 'fit' or 'centre', got {vals['probe_at']!r}")
        overrides = cfg.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise _fail(where, "overrides", "must be a mapping of run-config paths to values")
        return cls(template=template, space=space, overrides=dict(overrides), n_design=vals["n_design"],
                   seed=vals["seed"], design_seed=vals["design_seed"],
                   reference_seeds=vals["reference_seeds"],
                   effects=tuple(vals["effects"]), probe=dict(vals["probe"] or {}), threads=vals["threads"],
                   probe_at=vals["probe_at"], probe_seeds=ps)  # fmt: skip

    def probe_levels(self, name: str) -> tuple[float, ...]:
        """The probe levels of effect ``name`` (rising; the first is its step)."""
        v = self.probe.get(name, EFFECTS[name].probe)
        return tuple(float(x) for x in (v if isinstance(v, list | tuple) else [v]))

    def probe_step(self, name: str) -> float:
        return self.probe_levels(name)[0]

    def design_unit(self) -> np.ndarray:
        """The design points (n_design, d) in the unit cube (maximin optimal LHS)."""
        return optimal_latin_hypercube(self.n_design, self.space.dim, seed=self.design_seed)

    def run_config(self, theta_unit, effects: dict[str, float], seed: int) -> dict:
        """The press run config at ``theta_unit (d,)`` (unit cube) with ``effects`` on."""
        from .dem_config import point_config
        from .pipeline.dem_stage import apply_overrides

        base = apply_overrides(yaml.safe_load(self.template.read_text()), self.overrides)
        x = self.space.from_unit(np.asarray(theta_unit, float))
        values = {p.target: float(v) for p, v in zip(self.space, x, strict=True)}
        return point_config(base, {**off_values(), **effect_values(effects), **values, "seed": int(seed)})


#: effects that act only together with another one the base model has off (their fingerprint
#: at the base model is exactly zero): ``{effect: (the effect it needs, why)}``.  Their probe
#: runs have the needed effect on at its probe step, and they are measured against its probe
#: runs (:class:`calibration.dem_model.DEMModel` ``conditional``): testable once an earlier
#: iteration has added the needed effect.  Without the needed effect among the setup's effects
#: they get no probe runs and stay untestable.
NEEDS = {"adhesion": ("plasticity", "the EEPA surface energy acts only on plastic contacts "
                                    "(f_min = f0 - 1.5 pi dgamma a_p); the base model is elastic, so "
                                    "it is probed with plasticity on and tested once plasticity is "
                                    "in the model")}  # fmt: skip


def unprobed(setup: DiscrepancySetup) -> dict:
    """``{effect: NEEDS[effect]}`` of the setup's effects of :data:`NEEDS` whose needed effect
    is not among the setup's effects: they get no probe runs."""
    return {e: NEEDS[e] for e in setup.effects if e in NEEDS and NEEDS[e][0] not in setup.effects}


def needs_power(setup: DiscrepancySetup, effect: str) -> float:
    """The power e of an effect of :data:`NEEDS` in the strength of the effect it needs
    (:class:`calibration.dem_model.DEMModel` ``conditional``).  Adhesion: the EEPA adhesive well
    grows with the plastic contact radius, sqrt(delta_p), and delta_p = lambda_p^(1/n)
    delta_max, so e = 1 / (2 n); n is the species' slope exponent in the run config (default
    1.5; the mean over the species when they differ)."""
    if effect != "adhesion":
        raise ValueError(f"no power law for {effect!r}: only adhesion needs another effect")
    cfg = setup.run_config(np.full(setup.space.dim, 0.5), {}, setup.seed)
    ns = [float((sp.get("interaction") or {}).get("slope_exponent", 1.5)) for sp in cfg.get("species") or []]
    return 1.0 / (2.0 * float(np.mean(ns or [1.5])))


def probe_effects(setup: DiscrepancySetup, name: str) -> dict[str, float]:
    """``{effect: strength}`` of probe run ``name`` (:func:`probe_names`): its effect at the
    run's level, with the effect it :data:`NEEDS` at that one's level ``N<j>`` (its probe step
    by default)."""
    effect, j, _ = parse_probe_level(name)
    if effect is None:
        return {}
    out = {effect: setup.probe_levels(effect)[j - 1]}
    if effect in NEEDS:
        out[NEEDS[effect][0]] = setup.probe_levels(NEEDS[effect][0])[need_level(name) - 1]
    return out


def probe_names(setup: DiscrepancySetup) -> list[str]:
    """Names of the runs at theta0: ``ref_sK`` for every reference seed, and per effect
    ``<effect>_sK`` for the first ``probe_seeds`` seeds (mean effects) or every seed (variance
    effects), and ``<effect>_L<j>_sK`` at its higher probe levels j = 2, 3, ...; an effect of
    :data:`NEEDS` also ``<effect>_N<j>_sK`` with the needed effect at that one's higher levels
    j = 2, 3, ... (how its response changes with the needed effect); none for the effects of
    :func:`unprobed`."""
    seeds = range(1, setup.reference_seeds + 1)
    n_mean = setup.probe_seeds or setup.reference_seeds
    names = [f"ref_s{k}" for k in seeds]
    skip = unprobed(setup)
    for e in setup.effects:
        if e in skip:
            continue
        ks = seeds if EFFECTS[e].kind == "variance" else range(1, n_mean + 1)
        for j in range(1, len(setup.probe_levels(e)) + 1):
            names += [f"{e}_s{k}" if j == 1 else f"{e}_L{j}_s{k}" for k in ks]
        if e in NEEDS:
            for j in range(2, len(setup.probe_levels(NEEDS[e][0])) + 1):
                names += [f"{e}_N{j}_s{k}" for k in ks]
    return names


def parse_probe_level(name: str) -> tuple[str | None, int, int]:
    """``"ref_s2"`` -> ``(None, 1, 2)``, ``"wall_friction_s1"`` -> ``("wall_friction", 1, 1)``,
    ``"rolling_resistance_L2_s3"`` -> ``("rolling_resistance", 2, 3)``: (effect, level, seed);
    ``"adhesion_N2_s1"`` -> ``("adhesion", 1, 1)`` (:func:`need_level` gives the 2)."""
    stem, _, k = name.rpartition("_s")
    if not k.isdigit():
        raise ValueError(f"not a probe run name: {name!r}")
    head, _, n = stem.rpartition("_N")
    if head and n.isdigit() and int(n) >= 2:
        stem = head
    head, _, j = stem.rpartition("_L")
    if head and j.isdigit() and int(j) >= 2:
        return head, int(j), int(k)
    return (None if stem == "ref" else stem), 1, int(k)


def need_level(name: str) -> int:
    """The level index of the needed effect in probe run ``name``: ``"adhesion_N2_s1"`` -> 2;
    1 (its probe step) for every other name."""
    head, _, n = name.rpartition("_s")[0].rpartition("_N")
    return int(n) if head and n.isdigit() and int(n) >= 2 else 1


def parse_probe(name: str) -> tuple[str | None, int]:
    """``"ref_s2"`` -> ``(None, 2)``, ``"wall_friction_s1"`` -> ``("wall_friction", 1)``."""
    effect, _, k = parse_probe_level(name)
    return effect, k


def run_point(setup: DiscrepancySetup, out: Path, theta_unit, effects: dict[str, float], seed: int,
              log=None) -> dict:  # fmt: skip
    """Run one press run into ``out`` (a netCDF path; its work folder beside it) unless it is
    there already; returns the run's status (also in ``out`` + ``.json``)."""
    from .pipeline.dem_stage import run_press

    out = Path(out)
    meta = out.with_suffix(".json")
    if out.is_file() and meta.is_file():
        return json.loads(meta.read_text())
    cfg = setup.run_config(theta_unit, effects, seed)
    status = run_press(cfg, out, out.with_suffix(".work"), threads=setup.threads, keep_failed=True, log=log)
    status.update({"theta_unit": [float(v) for v in np.asarray(theta_unit, float)],
                   "theta": {p.name: float(v) for p, v in zip(setup.space, setup.space.from_unit(theta_unit),
                                                               strict=True)},
                   "effects": {k: float(v) for k, v in effects.items()}, "seed": int(seed)})  # fmt: skip
    tmp = meta.with_name(f".{meta.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(status, indent=1))
    os.replace(tmp, meta)
    return status


def load_curves(path) -> dict | None:
    """:func:`calibration.run_curves.run_curves` of a finished run, or None when the run
    stopped early (exit code != 0) or has no loaded compaction stage."""
    with xr.open_dataset(path) as ds:
        if int(ds.attrs.get("workflow_exit_code", 0)) != 0:
            return None
        try:
            return run_curves(ds.load())
        except ValueError:
            return None
