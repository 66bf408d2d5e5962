# Default calibration: PGS, three EEPA parameters, 12 fitted + 4 held-out DEM runs at the
# calibration scale: the reference template (data/reference/templates/pgs.yaml) with 14 bonded
# granules of 25 um primaries (700 primaries) in a 0.85 mm die and three tablets a run (branches
# at 0.025 and 0.075 MPa, the main tablet at the template's 0.125 MPa; the measured data have
# five levels in that range), the template's time step and the seed seeds.dem. About 40-55 s a
# run on one core. The whole default pipeline (this calibration, the discrepancy case and the
# studies) is sized for issue #5's 20 minutes on two cores (README.md, "Calibration workflow").
# MCC and the PGS/MCC blend are calibrated in config/paper.yaml (MCC runs at this scale cost
# ~55 s each, and its 17 runs would take the default past 20 minutes; the studies' MCC and pair
# values are then the blend template's, as in config/tiny.yaml).
# Keys and defaults: workflow/schemas/config.schema.yaml.
#
# The parameters are the ones the two measured curves respond to: the shear modulus (log;
# compressibility), the EEPA pull-off force (tabletability: the adhesion holds the tablet) and
# the plasticity ratio (both). The bounds contain the reference data's values (the template:
# PGS 1e7 Pa, -2.3e-5 N, 0.8) and keep clear of the corner where soft particles with strong
# adhesion overlap by more than half their radius and the run stops (such a run is kept, marked
# not usable, and left out of the fits).
title: "TabletDEM calibration: PGS, default config"
measured_data: data/reference
pressure_grid: [30000, 45000, 60000, 75000, 90000, 105000, 120000]
seeds: {design: 1, dem: 11, surrogate: 2, optimiser: 3}
design: {n_train: 12, n_test: 4, criterion: maximin}
dem: {keep_failed_runs: true}
surrogate: {noise: true, r2_min: 0.8, n_sensitivity: 512}
optimiser:
  pop_size: 40
  generations: 60
  use_measured_std: true
  compromise: knee
  identifiability: {rel_tol: 0.1, width_fraction: 0.3, n_chains: 50, n_steps: 100}
report: {dpi: 110}
# Discrepancy workflow (issue #6; README.md "Discrepancy workflow"): a bundled SYNTHETIC data set
# made by tabletdem synthesize with die-wall friction 0.4 hidden in it (finer primaries and other
# packing seeds than the model runs), analysed with the base model of config/discrepancy/tiny.yaml
# (every candidate effect off): 6 design + 21 probe + 3 confirmation press runs of 250 primaries.
discrepancy:
  enabled: true
  setup: config/discrepancy/tiny.yaml
  cases:
    pgs_wall_friction: {measured: data/synthetic/pgs_wall_friction_tiny}
materials:
  pgs:
    template: data/reference/templates/pgs.yaml
    measured: pgs
    overrides:
      particles.outer_size: 1.2e-4
      particles.primary_radius: 2.5e-5
      particles.random.count: 14
      particles.random.cylinder_radius: 4.25e-4
      particles.random.z_max: 1.1e-3
      press.tooling.diameter: 8.5e-4
      press.tooling.die_height: 1.2e-3
      press.compaction.branch_pressures: [0.025 MPa, 0.075 MPa]
      press.rest.time: 2.0e-4
      press.hardness.plate_speed: 0.05
      # the calibration reads loads, geometry and tablets: force chains on every 5th record only
      press.force_chain_interval: 1.0e-3
    parameters:
      - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
         target: species.pgs.shear_modulus, description: particle shear modulus}
      - {name: pull_off_force, low: -4.5e-5, high: -1.0e-5, units: N, scale: linear,
         target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
      - {name: plasticity_ratio, low: 0.6, high: 0.88, units: "1", scale: linear,
         target: species.pgs.interaction.plasticity_ratio, description: EEPA plasticity ratio}
# The source study's three studies and six findings (issue #7; workflow/rules/studies.smk) at the
# chosen parameters of pgs (MCC, the PGS-MCC pair and the bonds, not calibrated here, keep the
# blend template's values): 1 mixture + 4 primary shapes + 4 cluster shapes, 2 seeds each = 18
# press runs of 150-550 primaries (granules of 25 um primaries in a 0.6 mm die, one tablet at
# the template's 0.125 MPa, ejected through a one-thickness bore and rested 0.2 ms before the
# hardness test). This scale cannot resolve small differences (two replicates, a few granules):
# 'inconclusive' rows are expected, and config/paper.yaml is the real test. Every other key: the
# schema's defaults.
studies:
  enabled: true
  seeds: [1, 2]
  findings: {alpha: 0.05, equivalence_margin: 0.2, broken_fraction: 0.1}
