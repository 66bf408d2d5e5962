"""What the study rules call (workflow/rules/studies.smk): one case run into a file, and the
findings from all run files."""

from __future__ import annotations

import json
import traceback
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from calibration.pipeline.io import write_netcdf, write_text

from .cases import calibrated_values, case_config
from .findings import characteristic_markdown, findings_markdown, study_dataset
from .runner import run_case

__all__ = ["run_study_case", "study_findings"]

def scale_note(ok: dict) -> str:
    """The report's scale line from the finished runs ``{(study, case, seed): dataset}``: primaries
    (member spheres for multisphere granules) and seeds per study."""
    parts = []
    for study in sorted({k[0] for k in ok}):
        n = [int(ds.sizes.get("particle", 0)) for k, ds in ok.items() if k[0] == study]
        seeds = len({k[2] for k in ok if k[0] == study})
        parts.append(f"{study} {min(n):,}-{max(n):,} spheres, {seeds} seed{'s' if seeds != 1 else ''}")
    return (
        "Scale: one press run per case and seed (" + "; ".join(parts) + "); with few replicates only "
        "large effects are resolved: 'inconclusive' means the data cannot decide."
    )


def run_study_case(
    study: str, case: str, seed: int, template, optimised: dict, config: dict, out
) -> xr.Dataset:
    """Run one case at the calibrated parameters (``optimised = {material: optimise file}``)
    into ``out``.  A run the engine or a stage stops is written as a file with
    ``status = failed`` and the message (the findings leave it out and say so)."""
    settings = config["studies"]
    values = calibrated_values(config, optimised)
    cfg = {}
    try:
        cfg = case_config(study, case, yaml.safe_load(Path(template).read_text()), settings, values, seed)
        print(f"{study}/{case} seed {seed}: calibrated values {values}", flush=True)
        ds = run_case(study, case, cfg, settings, seed)
        ds.attrs.update(status="ok", message="", calibrated=json.dumps(values))
    except Exception as err:  # a stopped run is a result of the study, not a workflow error
        traceback.print_exc()
        ds = xr.Dataset(
            {"hardness": ((), np.nan, {"units": "N"})},
            attrs={
                "study": study,
                "case": case,
                "seed": int(seed),
                "status": "failed",
                "message": f"{type(err).__name__}: {err}",
                "config": json.dumps(cfg, default=str),
                "calibrated": json.dumps(values),
            },
        )
    write_netcdf(ds, out)
    print(f"wrote {out}: status {ds.attrs['status']} {ds.attrs['message']}")
    return ds


def study_findings(runs, config: dict, out_nc, out_md, figures, dpi: int = 110) -> xr.Dataset:
    """The findings dataset (``out_nc``), the Markdown table (``out_md``) and the figures
    (paths in the order of the rule's ``STUDY_FIGURES``) from the run files ``runs``."""
    from .figures import study_figures

    settings = config["studies"]
    ok, failed = {}, []
    for path in runs:
        ds = xr.open_dataset(path).load()
        key = (ds.attrs["study"], ds.attrs["case"], int(ds.attrs["seed"]))
        if ds.attrs.get("status") == "ok":
            ok[key] = ds
        else:
            failed.append(f"{key[0]}/{key[1]} seed {key[2]}: {ds.attrs.get('message', '')}")
    res = study_dataset(ok, settings)
    res.attrs["failed_runs"] = json.dumps(failed)
    write_netcdf(res, out_nc)
    note = scale_note(ok)
    if failed:
        note += "\n\nRuns that stopped (left out): " + "; ".join(failed)
    md = findings_markdown(res, note) + "\n" + characteristic_markdown(res)
    write_text(md, out_md)
    study_figures(ok, res, figures, dpi)
    print(md)
    return res
