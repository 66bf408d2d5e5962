# Paper config: the full-size study. All three materials of the reference set, four
# parameters each, 40 fitted + 10 held-out DEM runs per material at the reference-data scale
# (each template as it is: ~3,000 primaries of 22 um in 20 granules, a 1.2 mm die, five
# tablets per run), a large NSGA-II. 153 press runs: the first design point of PGS took 8.2 min
# and that of the blend 17.2 min on one core each (2026-12-19, both at once on the 2-core
# machine; the smoke test of this config, results/dem/{pgs,blend}/train000.nc); with the studies
# some 30-40 core-hours in all: run it on a cluster (workflow/profiles/slurm) or over a weekend
# on a workstation. Not run in full here (tests/workflow dry-runs it).
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml --replace-workflow-config
# Keys and defaults: workflow/schemas/config.schema.yaml. The bounds contain the templates'
# values (PGS 1e7 Pa, -2.3e-5 N, 0.8; MCC 1.04e7 Pa, -9.675e-5 N, 0.9; PGS-MCC pair -1.51e-4 N,
# 0.85; bonds 3 kPa).
title: "TabletDEM calibration: PGS, MCC and PGS/MCC blend (paper config)"
measured_data: data/reference
pressure_grid: [30000, 40000, 50000, 60000, 70000, 80000, 90000, 100000, 110000, 120000]
seeds: {design: 101, dem: 2030, surrogate: 102, optimiser: 103}
design: {n_train: 40, n_test: 10, criterion: maximin}
dem: {keep_failed_runs: true}
surrogate: {noise: true, r2_min: 0.8, n_sensitivity: 4096}
optimiser:
  pop_size: 100
  generations: 200
  use_measured_std: true
  compromise: knee
  identifiability: {rel_tol: 0.1, width_fraction: 0.3, n_chains: 200, n_steps: 300}
report: {dpi: 150}
materials:
  pgs:
    template: data/reference/templates/pgs.yaml
    overrides: {}
    parameters:
      - {name: shear_modulus, low: 5.0e+6, high: 3.0e+7, units: Pa, scale: log,
         target: species.pgs.shear_modulus, description: particle shear modulus}
      - {name: pull_off_force, low: -6.0e-5, high: -8.0e-6, units: N, scale: linear,
         target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
      - {name: plasticity_ratio, low: 0.5, high: 0.9, units: "1", scale: linear,
         target: species.pgs.interaction.plasticity_ratio, description: EEPA plasticity ratio}
      - {name: bond_critical_normal_stress, low: 1.0e+3, high: 1.0e+4, units: Pa, scale: log,
         target: particles.bonds.critical_normal_stress, description: granule bond tensile strength}
  mcc:
    template: data/reference/templates/mcc.yaml
    overrides: {}
    parameters:
      - {name: shear_modulus, low: 5.0e+6, high: 3.0e+7, units: Pa, scale: log,
         target: species.mcc.shear_modulus, description: particle shear modulus}
      - {name: pull_off_force, low: -1.6e-4, high: -3.0e-5, units: N, scale: linear,
         target: species.mcc.interaction.pull_off_force, description: EEPA pull-off force}
      - {name: plasticity_ratio, low: 0.6, high: 0.95, units: "1", scale: linear,
         target: species.mcc.interaction.plasticity_ratio, description: EEPA plasticity ratio}
      - {name: bond_critical_normal_stress, low: 1.0e+3, high: 1.0e+4, units: Pa, scale: log,
         target: particles.bonds.critical_normal_stress, description: granule bond tensile strength}
  blend:
    template: data/reference/templates/blend.yaml
    overrides: {}
    parameters:
      - {name: pair_pull_off_force, low: -3.0e-4, high: -5.0e-5, units: N, scale: linear,
         target: "interactions[pgs,mcc].pull_off_force", description: PGS-MCC EEPA pull-off force}
      - {name: pair_plasticity_ratio, low: 0.6, high: 0.95, units: "1", scale: linear,
         target: "interactions[pgs,mcc].plasticity_ratio", description: PGS-MCC EEPA plasticity ratio}
      - {name: pair_static_friction, low: 0.1, high: 0.8, units: "1", scale: linear,
         target: "interactions[pgs,mcc].static_friction", description: PGS-MCC sliding friction}
      - {name: bond_critical_normal_stress, low: 1.0e+3, high: 1.0e+4, units: Pa, scale: log,
         target: particles.bonds.critical_normal_stress, description: granule bond tensile strength (both)}
# The source study's studies at full size (issue #7): the templates' scale (22 um primaries in
# 0.15 mm granules, a 1.2 mm die, 20 granules; the special-primary study 16 granules of
# multisphere bodies; the cluster-shape study 10 granules in a 0.8 mm die), ejection through a
# one-thickness bore and the template's rest before the hardness test, five replicate seeds:
# 45 press runs. The F6 equivalence margin is fixed here, before the runs. Measured 2026-12-25
# (two jobs at a time on 2 cores, at the default pipeline's calibrated PGS point; README,
# "Studies"): cluster runs 153 s of wall time on average, mixture runs 529 s, particle runs
# 15-31 min (3-4 jobs on the 2 cores; most of it the 1.3 mm fall of the multisphere granules).
# - clusters: the cube, cylinder and 60-degree rhombohedron granules of the 0.15 mm sphere's
#   volume do not fit ten to the 0.8 mm die by their bounding spheres (15 of 15 runs failed to
#   place, 2026-12-25), so they are placed by their primaries (placement: primaries).
# - particles: 12 granules gave a tablet 2.8 primary diameters thick at its thinnest; 16.
# - press.ejection.slide 1: a full ejection slides 1.2 mm at the template's 0.1 m/s, half the
#   cost of a cluster run, and the default studies' one-thickness bore ejects the tablet too.
studies:
  enabled: true
  seeds: [1, 2, 3, 4, 5]
  eject: true
  scale: {die_diameter: 1.2e-3, die_height: 1.4e-3, fill_height: 1.3e-3, outer_size: 1.5e-4,
          primary_radius: 2.2e-5, target_solid_fraction: 0.45}  # all four shapes reach 0.49
  press: {"press.compaction.branch_pressures": [], "press.record_interval": 5.0e-5,
          "press.ejection.slide": 1.0}
  mixture: {granules: 20, pgs_fraction: 0.5}
  particles: {granules: 16}
  clusters: {granules: 10, rhombohedron_angle: 60, die_diameter: 8.0e-4, placement: primaries}
  findings: {alpha: 0.05, equivalence_margin: 0.2, broken_fraction: 0.1}
# Discrepancy workflow at the calibration scale of config/discrepancy/pgs.yaml (14 granules, 700
# primaries), on the bundled SYNTHETIC set with die-wall friction 0.3 hidden (22 um primaries).
discrepancy:
  enabled: true
  setup: config/discrepancy/pgs.yaml
  cases:
    pgs_wall_friction: {measured: data/synthetic/pgs_wall_friction}
