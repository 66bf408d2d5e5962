# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, `pip install -e
# ".[slurm]"`). Every key is a snakemake command-line option. Use it from the project root:
#
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml --replace-workflow-config
#
# Set slurm_partition (and slurm_account where the cluster wants one) to your cluster's values,
# here or on the command line (--default-resources slurm_partition=... slurm_account=...; that
# replaces the whole default-resources list, so repeat runtime and mem_mb there).
# Each DEM run (run_dem, run_verification) is one SLURM job with its own threads, memory and
# time limit; the bookkeeping rules run locally (the Snakefile's localrules), the surrogate fit and
# the optimiser are short jobs. A job that hits its limit loses nothing but
# itself: its press run resumes from the last finished stage (results/dem/<m>/<p>.work/) when
# the workflow is started again (or retried, see `retries`).
executor: slurm
jobs: 100                      # DEM runs in the queue at once
latency-wait: 60               # shared file systems show new files late
retries: 1                     # one retry; a retried press run resumes after its last stage
rerun-incomplete: true
keep-going: true               # one failed job does not stop the others
printshellcmds: true
slurm-init-seconds-before-status-checks: 20

default-resources:
  slurm_partition: debug       # CHANGE: your cluster's partition
  # slurm_account: myproject   # where required
  runtime: 15                  # minutes
  mem_mb: 2000
  cpus_per_task: 1

# Threads of the DEM jobs (Numba threads; results are bitwise the same for any count).
set-threads:
  run_dem: 4
  run_verification: 4

# Per-rule resources. The time limit (runtime) of the DEM jobs is the rule's own: from the press
# run's cost estimate (`tabletdem press CONFIG --estimate-only`) and the threads, see
# get_dem_runtime in workflow/rules/common.smk (config/paper.yaml on 4 threads: 25-40 min).
# Memory and cores fit config/paper.yaml (~3,000 primaries, five tablets a run).
set-resources:
  run_dem:
    mem_mb: 4000
    cpus_per_task: 4
  run_verification:
    mem_mb: 4000
    cpus_per_task: 4
  fit_surrogate:
    runtime: 30
    mem_mb: 4000
  optimise_parameters:
    runtime: 60
    mem_mb: 4000
