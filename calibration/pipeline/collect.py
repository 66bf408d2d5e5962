"""Collect stage: the one dataset of a calibration, ``results/dataset.nc``.

Dimensions: ``material``; ``parameter`` (the union of every material's calibrated parameters;
NaN where a material does not calibrate one); ``point`` (design points, ``train*`` fitted,
``test*`` held out); ``pressure`` (the grid, Pa); ``pareto`` (front members); ``tablet`` and
``envelope_sample`` (raw run points); ``bound`` (low, high).  Variables, per material: the
design (``design_unit``, ``design_<parameter>``), every run's responses (``tensile_strength``,
``volume_reduction`` and raw points, run status), the surrogate diagnostics, the Pareto front
and objectives, the chosen parameters (``chosen_<parameter>``), the prediction and the
measurements there, the verification run and its comparison.  Every numeric variable has CF
``units`` and ``long_name``; the global attributes give the provenance: package version, git
revision, the config and its SHA-256, and every seed.  Nothing in it depends on the time or
machine it was made on, so the same config and seeds give the same dataset.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
import yaml

from .optimise_stage import COMPROMISE_RULE
from .settings import RESPONSES, config_sha256, material_seed, parameter_space

__all__ = ["TITLE", "check_cf", "collect_dataset", "material_dataset"]

TITLE = "TabletDEM calibration: design, DEM runs, surrogates, Pareto front, verification"
INDEX_DIMS = ("pareto", "tablet", "envelope_sample", "anchor") + tuple(
    f"{v}_component" for v, *_ in RESPONSES.values()
)


def material_dataset(name: str, space, design, responses, surrogate, optimised, verification) -> xr.Dataset:
    """The per-material part (no ``material`` dimension yet) from the five stage datasets."""
    ds = xr.Dataset(coords={"point": design["point"].values, "parameter": list(space.names)})
    ds["design_unit"] = design["unit"]
    ds["role"] = design["role"].reset_coords(drop=True) if "role" in design.coords else design["role"]
    for p in space:
        ds[f"design_{p.name}"] = design[p.name].assign_attrs(long_name=f"design value of {p.name}")
        ds[f"bounds_{p.name}"] = xr.DataArray(
            [p.low, p.high],
            dims="bound",
            attrs={"units": p.units, "long_name": f"calibration bounds of {p.name}"},
        )
    ds["parameter_scale"] = (
        "parameter",
        np.array([p.scale for p in space], object),
        {"long_name": "linear or log map to the unit cube"},
    )
    ds["parameter_target"] = (
        "parameter",
        np.array([p.target for p in space], object),
        {"long_name": "field of the DEM run config the parameter sets"},
    )
    for part in (responses, surrogate, optimised, verification):
        part = part.drop_vars([c for c in ("role",) if c in part.coords])
        for k, v in part.data_vars.items():
            ds[k] = v
    ds = ds.drop_vars([c for c in ds.coords if c not in ds.dims and c != "role"], errors="ignore")
    for dim in INDEX_DIMS:
        if dim in ds.dims:
            ds = ds.assign_coords(
                {dim: (dim, np.arange(ds.sizes[dim]), {"units": "1", "long_name": f"{dim} index"})}
            )
    ds["bound"] = ("bound", ["low", "high"])
    return ds


def _fill_strings(ds: xr.Dataset) -> xr.Dataset:
    """Object (text) variables: NaN from the outer join -> empty text. Text variables lose the
    encoding of the file they were read from: its ``dtype`` (e.g. ``<U2`` where the first
    material's runs were all "ok") would cut longer texts when the dataset is written."""
    for v in ds.variables.values():
        if v.dtype.kind in "OUS":
            v.encoding.pop("dtype", None)
    for k, v in ds.variables.items():
        if v.dtype == object:
            vals = np.array([x if isinstance(x, str) else "" for x in v.values.ravel()], object)
            ds[k] = (v.dims, vals.reshape(v.shape), v.attrs)
    return ds


def check_cf(ds: xr.Dataset) -> None:
    """Raise ValueError naming a numeric variable without ``units`` or ``long_name``."""
    for k, v in ds.variables.items():
        if v.dtype.kind in "fiub":
            missing = [a for a in ("units", "long_name") if a not in v.attrs]
            if missing:
                raise ValueError(f"variable {k!r} lacks {missing}")


def reference_values(config: dict, material: str, root=".") -> dict:
    """``{parameter: value}`` the measured data were made with, where they are SYNTHETIC and
    their metadata name a template (data/make_reference.py, tabletdem synthesize): the value
    at each calibrated parameter's target in that template; empty for measured data."""
    from pathlib import Path

    from calibration.dem_config import read_value

    m = config["materials"][material]
    folder = Path(root) / config["measured_data"] / (m.get("measured") or material)
    try:
        meta = yaml.safe_load((folder / "metadata.yaml").read_text()) or {}
        template = Path(root) / str((meta.get("provenance") or {}).get("template"))
        cfg = yaml.safe_load(template.read_text())
    except (OSError, yaml.YAMLError, TypeError):
        return {}
    if not meta.get("synthetic"):
        return {}
    out = {}
    for p in parameter_space(m):
        try:
            v = read_value(cfg, p.target)
        except ValueError:
            v = None
        if v is not None:
            out[p.name] = v
    return out


def collect_dataset(
    parts: dict, config: dict, provenance: dict, studies: xr.Dataset | None = None,
    discrepancy: xr.Dataset | None = None, root=".",
) -> xr.Dataset:
    """``parts = {material: (design, responses, surrogate, optimised, verification)}`` (open
    datasets) -> the calibration dataset with CF and provenance attributes; ``studies``: the
    study variables and findings (calibration.studies, prefixed ``study_``/``finding_``);
    ``discrepancy``: the verdicts (``disc_*``, calibration.pipeline.discrepancy_stage.verdict_dataset);
    ``root``: the project root (the measured data's templates, for ``reference_value``)."""
    per = []
    for name, stages in parts.items():
        space = parameter_space(config["materials"][name])
        per.append(material_dataset(name, space, *stages).expand_dims(material=[name]))
    names = list(dict.fromkeys(p for m in parts for p in parameter_space(config["materials"][m]).names))
    ds = xr.concat(
        per,
        dim="material",
        join="outer",
        data_vars="all",
        coords="different",
        compat="equals",
        fill_value=np.nan,
    )
    ds = _fill_strings(ds.reindex(parameter=names))
    for k, v in list(ds.data_vars.items()):
        if v.dtype == bool:
            ds[k] = v.astype(np.int8).assign_attrs(
                v.attrs, flag_values=np.array([0, 1], np.int8), flag_meanings="no yes", units="1"
            )
    ds["material"].attrs.update(long_name="calibrated material (folder of the measured data)")
    ds["point"].attrs.update(long_name="design point (train: fitted; test: held out)")
    ds["parameter"].attrs.update(long_name="calibrated DEM parameter")
    ds["bound"].attrs.update(long_name="bound of an interval")
    seeds = {f"seed_{k}": int(v) for k, v in config["seeds"].items()}
    per_material = {
        f"seed_{k}_{m}": material_seed(config, k, m)
        for m in parts
        for k in ("design", "surrogate", "optimiser")
    }
    ds.attrs = {
        "Conventions": "CF-1.8",
        "title": config.get("title") or TITLE,
        "institution": "TabletDEM",
        "source": f"tabletdem {provenance['package_version']} (git {provenance['git_revision']})",
        "history": "Snakemake calibration workflow (Snakefile): design, DEM runs, surrogates, NSGA-II, "
        "verification, collect",
        "references": "workflow/schemas/config.schema.yaml (config keys), calibration/pipeline (stages)",
        "package_version": provenance["package_version"],
        "git_revision": provenance["git_revision"],
        "config_sha256": config_sha256(config),
        "config": yaml.safe_dump(config, sort_keys=True),
        **seeds,
        **per_material,
        "materials": " ".join(parts),
        "compromise_rule": COMPROMISE_RULE,
    }
    if studies is not None:
        failed = studies.attrs.get("failed_runs", "[]")
        studies = studies.copy()
        studies.attrs = {}  # the dataset's global attributes stay
        ds = xr.merge([ds, studies], combine_attrs="override")
        ds.attrs["study_failed_runs"] = failed
    if discrepancy is not None:
        ds = xr.merge([ds, discrepancy], combine_attrs="override")
    ref = {m: reference_values(config, m, root) for m in parts}
    values = [[ref[m].get(p, np.nan) for p in ds["parameter"].values] for m in ds["material"].values]
    ds["reference_value"] = (("material", "parameter"), values, {
        "units": "1", "long_name": "value the SYNTHETIC measured data were made with (in each parameter's "
        "units, those of bounds_<parameter>); NaN for measured data"})  # fmt: skip
    for var in ("tensile_strength", "volume_reduction"):
        ds.attrs[f"{var}_surrogate_quality"] = "; ".join(
            f"{m}: {q}" for m, q in zip(ds["material"].values, ds[f"{var}_quality"].values, strict=True)
        )
    check_cf(ds)
    return ds
