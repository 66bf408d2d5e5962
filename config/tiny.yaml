# Tiny end-to-end config (tests/workflow/test_workflow.py): PGS only, two parameters, 5 + 2
# design points, press runs of 250 primaries (5 granules in a 0.6 mm die) with three tablets
# each (0.025, 0.075 and 0.125 MPa), a small NSGA-II. About two minutes on two cores with a warm
# Numba cache. Every key not given here takes its default (workflow/schemas/config.schema.yaml).
title: "TabletDEM calibration (tiny test config)"
measured_data: data/reference
pressure_grid: [30000, 60000, 90000, 120000]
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
      particles.outer_size: 1.2e-4
      particles.primary_radius: 2.5e-5
      particles.random.count: 5
      particles.random.cylinder_radius: 3.0e-4
      particles.random.z_max: 8.0e-4
      press.tooling.diameter: 6.0e-4
      press.tooling.die_height: 9.0e-4
      press.compaction.branch_pressures: [0.025 MPa, 0.075 MPa]
      press.rest.time: 2.0e-4
      press.hardness.plate_speed: 0.05
    parameters:
      - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
         target: species.pgs.shear_modulus, description: particle shear modulus}
      - {name: pull_off_force, low: -4.5e-5, high: -1.0e-5, units: N, scale: linear,
         target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
# Studies (issue #7) at the smallest scale that runs them end to end: one seed, 100-300
# primaries a run (the mixture's MCC and pair values are the blend template's: tiny calibrates
# pgs only). It exercises the pipeline; its findings mean nothing.
studies:
  seeds: [1]
  scale: {die_diameter: 5.0e-4, die_height: 7.0e-4, fill_height: 6.5e-4, outer_size: 1.0e-4,
          primary_radius: 2.5e-5}
  mixture: {granules: 4}
  particles: {granules: 2}
  clusters: {granules: 3, die_diameter: 5.5e-4}   # 0.8 mm (default): a monolayer of 3 granules, overlaps to 70 %
