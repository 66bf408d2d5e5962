"""The stages of the calibration workflow (``Snakefile``, ``workflow/``), one module each.

Each stage is a function of files and plain settings that the workflow's thin scripts
(``workflow/scripts/*.py``) call; nothing here imports Snakemake, so every stage can be run
and tested from Python.  Data flow (one file per stage and wildcard, see ``workflow/rules``)::

    config -> design (optimal LHS) -> one press run per point and material (netCDF)
           -> responses on a pressure grid -> Kriging surrogates (LOO + held-out)
           -> NSGA-II (Pareto front, knee) -> verification run -> results/dataset.nc -> report

=====================  ====================================================================
module                 stage
=====================  ====================================================================
``settings``           the workflow config: parameter spaces, grid, seeds, hash, provenance
``io``                 atomic writes (temporary name + rename)
``design_stage``       optimal Latin hypercube per material (training + held-out points)
``dem_stage``          press run config of a point and the ``tabletdem press`` job
``responses_stage``    tabletability and compressibility of every run on the grid
``surrogate_stage``    Kriging fits, leave-one-out and held-out validation
``optimise_stage``     NSGA-II on the surrogates, knee point, identifiability
``verify_stage``       the DEM run at the chosen parameters vs surrogate and measurements
``collect``            the one CF dataset ``results/dataset.nc``
``figures``            report figures and the summary, from ``results/dataset.nc`` alone
=====================  ====================================================================
"""
