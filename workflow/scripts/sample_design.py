"""Rule sample_design: the optimal Latin hypercube of one material."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

from calibration.pipeline.design_stage import design_dataset  # noqa: E402
from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.settings import material_seed, parameter_space  # noqa: E402

sm = snakemake  # noqa: F821
material = sm.wildcards.material
space = parameter_space(sm.params.material)
d = sm.config["design"]
seed = material_seed(sm.config, "design", material)
ds = design_dataset(space, d["n_train"], d["n_test"], seed, d["criterion"], material)
write_netcdf(ds, sm.output.design)
print(f"{material}: {d['n_train']} + {d['n_test']} points in {space.dim} dimensions ({space}), seed {seed}")
print({k: v for k, v in ds.attrs.items() if "maximin" in k or "discrepancy" in k})
