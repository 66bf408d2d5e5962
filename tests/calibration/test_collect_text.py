"""Text variables of the collected dataset survive the write: a material whose runs were all
"ok" must not cut another material's "unstable" to "un" (the encoding read from its file)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.pipeline.collect import _fill_strings


def test_longer_text_of_a_later_material_is_written_whole(tmp_path):
    for name, status in (("pgs", ["ok", "ok"]), ("mcc", ["ok", "unstable"])):
        ds = xr.Dataset({"run_status": (("point",), np.array(status, dtype=object))})
        ds.to_netcdf(tmp_path / f"{name}.nc")
    parts = [xr.open_dataset(tmp_path / f"{n}.nc").expand_dims(material=[n]) for n in ("pgs", "mcc")]
    ds = _fill_strings(xr.concat(parts, dim="material", join="outer"))
    ds.to_netcdf(tmp_path / "all.nc")
    with xr.open_dataset(tmp_path / "all.nc") as back:
        assert [str(x) for x in back["run_status"].sel(material="mcc").values] == ["ok", "unstable"]
