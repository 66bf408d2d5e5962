"""Plausibility of a calibrated model against real literature anchor points (issue #5).

The bundled reference set is synthetic (``data/README.md``), so a calibration that recovers it
says nothing about real tablets.  This check sets the verification run (the DEM run at the chosen
parameters) beside the REAL figures of ``data/<set>/literature.yaml``
(:func:`calibration.measured.load_literature`) and states, per anchor of the material, what the
model gives and whether it is consistent.

Model figures, all from the run file (``tabletdem press``; SI):

* ``true_density`` [kg m-3]: the species density divided by the run's mass scaling;
* ``bulk_density`` [kg m-3]: the solid fraction when the upper punch first carries load (the
  first compaction record with a positive upper-punch pressure) x the true density, the
  definition of the reference set's ``bulk_density`` (its metadata notes);
* ``particle_size`` [m]: the granule diameter (2 x ``outer_size`` of the first particle block,
  the granule being the powder particle; the primary diameter is in the note);
* ``heckel_yield_pressure`` [Pa]: 1 / k of a least-squares line ln(1 / (1 - D)) = k P + A
  through the compaction records at P >= half the peak pressure (Heckel's linear region; D the
  in-die solid fraction);
* ``tensile_strength`` at ``at.solid_fraction`` [Pa]: linear interpolation of the tablets'
  tensile strength against their out-of-die solid fraction (solid volume of the bed / pi D^2 t / 4
  of the tablet, flat faces); ``not reached`` when no tablet brackets that solid fraction;
* ``tapped_density``: not simulated (no tapping in the protocol).

Pressure-like figures are also given times the ``modulus_factor`` (the published shear modulus
over the run's: the reference set runs at G / 100 and stress scales with G at equal strain),
which is what they are compared on.  Verdict: ``consistent`` inside a literature range, or within
``VALUE_TOLERANCE`` (``APPROXIMATE_TOLERANCE`` for approximate values) of a literature value;
otherwise ``low`` or ``high``; ``not simulated`` / ``not reached`` where the model has no figure.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
import yaml

from dem.analysis.tablet_strength import flat_tablet_volume, heckel_fit
from dem.units import parse_quantity

VALUE_TOLERANCE = 0.2
APPROXIMATE_TOLERANCE = 0.3
PRESSURE_LIKE = {"tensile_strength", "heckel_yield_pressure"}
UNITS = {"tensile_strength": "Pa", "heckel_yield_pressure": "Pa", "true_density": "kg/m3",
         "bulk_density": "kg/m3", "tapped_density": "kg/m3", "particle_size": "m",
         "solid_fraction": "1"}  # fmt: skip


def _coord(run: xr.Dataset, name: str) -> float:
    return float(np.ravel(run[name].values)[0]) if name in run.variables else math.nan


def true_density(run: xr.Dataset, species: str) -> float:
    """Species density without the mass scaling [kg m-3] (NaN when the run lacks the species)."""
    scaling = _coord(run, "mass_scaling")
    return _coord(run, f"{species}_density") / (scaling if np.isfinite(scaling) else 1.0)


def _loaded(run: xr.Dataset) -> np.ndarray:
    """Mask of the compaction records with a positive upper-punch pressure."""
    stages = run.attrs.get("stages", "fill compaction").split()
    return (run["stage"].values == stages.index("compaction")) & (run["upper_punch_pressure"].values > 0)


def _compaction(run: xr.Dataset):
    """(pressure [Pa], solid fraction [1]) of the loaded compaction records."""
    c = _loaded(run)
    p, d = run["upper_punch_pressure"].values[c], run["solid_fraction"].values[c]
    ok = np.isfinite(d)
    return p[ok], d[ok]


def bulk_density(run: xr.Dataset, species: str) -> float:
    p, d = _compaction(run)
    return float(d[0] * true_density(run, species)) if d.size else math.nan


def heckel_yield_pressure(run: xr.Dataset) -> float:
    """1 / K of the Heckel line (dem.analysis.tablet_strength.heckel_fit) over P >= half the
    peak [Pa] (NaN: fewer than 3 points, K <= 0)."""
    p, d = _compaction(run)
    keep = d < 1
    if keep.sum() < 3:
        return math.nan
    try:
        fit = heckel_fit(p[keep], d[keep], (0.5 * p[keep].max(), p[keep].max()))
    except ValueError:
        return math.nan
    return fit.yield_pressure if np.isfinite(fit.yield_pressure) else math.nan


def tablet_solid_fractions(run: xr.Dataset) -> np.ndarray:
    """Out-of-die solid fraction of each tablet [1] (flat faces; NaN for convex tablets)."""
    c = _loaded(run)
    vs = run["solid_fraction"].values[c] * run["tablet_volume"].values[c]  # solid volume of the bed [m3]
    solid = np.nanmedian(vs) if vs.size else np.nan
    t, band, dia = (run[k].values for k in ("tablet_thickness", "tablet_band_thickness", "tablet_diameter"))
    use = np.isclose(band, t, rtol=1e-6) & np.isfinite(t) & np.isfinite(dia) & (t > 0) & (dia > 0)
    out = np.full(t.shape, np.nan)
    out[use] = solid / flat_tablet_volume(dia[use], t[use])
    return out


def _granule_sizes(run: xr.Dataset):
    """(granule diameter, primary diameter) [m] of the first particle block (NaN if unknown)."""
    try:
        block = (yaml.safe_load(run.attrs["config"]).get("particles") or [{}])[0]
        outer = parse_quantity(block["outer_size"], "length", "particles[0].outer_size")
        primary = parse_quantity(block.get("primary_radius", "nan m"), "length", "primary_radius")
    except (KeyError, TypeError, ValueError, AttributeError, yaml.YAMLError):
        return math.nan, math.nan
    return 2.0 * outer, 2.0 * primary


def model_figure(run: xr.Dataset, species: str, anchor: dict) -> tuple[float, str]:
    """(model value [SI] or NaN, note) for one anchor (module docstring)."""
    q = anchor["quantity"]
    if q == "true_density":
        return true_density(run, species), "species density / mass scaling"
    if q == "bulk_density":
        return bulk_density(run, species), "solid fraction when the upper punch first carries load x " \
            "true density"
    if q == "particle_size":
        g, prim = _granule_sizes(run)
        return g, f"granule diameter (primary diameter {prim:.3g} m)"
    if q == "heckel_yield_pressure":
        return heckel_yield_pressure(run), "1/k of ln(1/(1-D)) vs P over P >= half the peak, in die"
    if q == "tensile_strength" and set(anchor.get("at") or {}) <= {"solid_fraction"}:
        at = (anchor.get("at") or {}).get("solid_fraction")
        ts = run["tensile_strength"].values
        sf = tablet_solid_fractions(run)
        ok = np.isfinite(ts) & np.isfinite(sf)
        if at is None or not ok.any():
            return math.nan, "no tablet with a tensile strength and a solid fraction"
        order = np.argsort(sf[ok])
        x, y = sf[ok][order], ts[ok][order]
        if not x[0] <= at <= x[-1]:
            return math.nan, (f"not reached: the tablets' solid fractions span {x[0]:.3f}-{x[-1]:.3f}, "
                              f"not {at:g}")  # fmt: skip
        return float(np.interp(at, x, y)), f"interpolated at solid fraction {at:g} (tablets " \
            f"{x[0]:.3f}-{x[-1]:.3f})"
    return math.nan, "not simulated"


def verdict(model: float, anchor: dict) -> str:
    """consistent / low / high against the anchor's range or value (module docstring)."""
    if not np.isfinite(model):
        return "not simulated"
    if anchor.get("range") is not None:
        lo, hi = anchor["range"]
    else:
        tol = APPROXIMATE_TOLERANCE if anchor.get("approximate") else VALUE_TOLERANCE
        lo, hi = anchor["value"] * (1 - tol), anchor["value"] * (1 + tol)
    return "consistent" if lo <= model <= hi else ("low" if model < lo else "high")


def plausibility_dataset(run: xr.Dataset, anchors: list[dict], material: str, species: str | None = None,
                         modulus_factor: float = 1.0) -> xr.Dataset:  # fmt: skip
    """The anchors of ``material`` (dimension ``anchor``) with the model's figures from the
    verification ``run`` (``species``: the run's species of that material, default its name)."""
    species = species or material
    rows = [a for a in anchors if a["material"] == material]
    lit_lo, lit_hi, model, scaled, verdicts, notes, units = [], [], [], [], [], [], []
    for a in rows:
        lo, hi = a["range"] if a.get("range") is not None else (a["value"], a["value"])
        value, note = model_figure(run, species, a)
        factor = modulus_factor if a["quantity"] in PRESSURE_LIKE else 1.0
        v = verdict(value * factor, a)
        if not np.isfinite(value) and note.startswith("not reached"):
            v = "not reached"
        lit_lo.append(lo)
        lit_hi.append(hi)
        model.append(value)
        scaled.append(value * factor)
        verdicts.append(v)
        notes.append(note)
        units.append(UNITS[a["quantity"]])
    n = len(rows)
    per = "SI, per anchor: plaus_units"

    def text(vals, long):
        return ("anchor", np.array(vals, dtype=object).reshape(n), {"long_name": long})

    def num(vals, long, units=per):
        return ("anchor", np.array(vals, float).reshape(n), {"units": units, "long_name": long})

    return xr.Dataset({
        "plaus_quantity": text([a["quantity"] for a in rows], "literature quantity"),
        "plaus_grade": text([a.get("grade") or "" for a in rows], "grade of the literature figure"),
        "plaus_units": text(units, "SI units of the figures of this anchor"),
        "plaus_literature_low": num(lit_lo, "REAL literature value, or the low end of its range"),
        "plaus_literature_high": num(lit_hi, "REAL literature value, or the high end of its range"),
        "plaus_model": num(model, "the verification run's figure"),
        "plaus_model_rescaled": num(scaled, "plaus_model, pressures x plaus_modulus_factor (compared)"),
        "plaus_verdict": text(verdicts, "consistent / low / high / not simulated / not reached"),
        "plaus_note": text(notes, "how the model figure was obtained"),
        "plaus_modulus_factor": ((), float(modulus_factor), {
            "units": "1", "long_name": "published shear modulus / the run's (pressure rescaling)"}),
    })  # fmt: skip


def modulus_factor(metadata: dict, run: xr.Dataset, species: str) -> float:
    """Published shear modulus (``provenance.published_parameters.<species>.shear_modulus`` of
    the measured data's metadata) over the run's [1]; 1 when the data name none (real data)."""
    pub = (((metadata or {}).get("provenance") or {}).get("published_parameters") or {}).get(species) or {}
    g_run = _coord(run, f"{species}_shear_modulus")
    if "shear_modulus" not in pub or not np.isfinite(g_run) or g_run <= 0:
        return 1.0
    return parse_quantity(pub["shear_modulus"], "pressure", "published_parameters.shear_modulus") / g_run
