# Software of every rule, for `snakemake --use-conda` (the rules name this file). Without
# --use-conda the rules run in the current environment: README.md's install command.
# Untested with conda here (the development machine has none); tabletdem itself is not on a
# channel: inside this environment run `pip install -e .` from the project root once.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy>=1.26
  - scipy>=1.11
  - numba>=0.60
  - xarray>=2024.1
  - netcdf4>=1.6
  - pyyaml>=6
  - tqdm>=4.66
  - matplotlib>=3.8
  - meshio>=5.3
  - scikit-learn>=1.4
  - pymoo>=0.6
  - pip
