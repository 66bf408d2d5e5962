# Tiny end-to-end config (tests/workflow/test_workflow.py): one material, two parameters,
# 5 + 2 design points, DEM runs of ~200 primaries with three tablets each, a small NSGA-II.
# A few minutes on two cores. Every key not given here takes its default
# (workflow/schemas/config.schema.yaml).
title: "TabletDEM calibration (tiny test config)"
pressure_grid: [60000, 100000, 140000, 180000]
design: {n_train: 5, n_test: 2}
surrogate: {n_sensitivity: 64}
optimiser:
  pop_size: 12
  generations: 8
  identifiability: {n_chains: 10, n_steps: 20}
report: {dpi: 60}
materials:
  pgs:
    overrides:
      time_step: 4.0e-7
      particles.outer_size: 1.2e-4
      particles.primary_radius: 2.5e-5
      particles.random.count: 5
      particles.random.cylinder_radius: 3.0e-4
      particles.random.z_max: 8.0e-4
      press.tooling.diameter: 6.0e-4
      press.tooling.die_height: 9.0e-4
      press.compaction.target_pressure: 2.0e+5
      press.compaction.branch_pressures: [0.05 MPa, 0.12 MPa]
      press.rest.time: 2.0e-4
      press.hardness.plate_speed: 0.05
    parameters:
      - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
         target: species.pgs.shear_modulus, description: particle shear modulus}
      - {name: pull_off_force, low: -1.2e-4, high: -3.0e-5, units: N, scale: linear,
         target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
