# Tiny discrepancy set-up for adhesion after plasticity (the slow test
# tests/calibration/test_discrepancy_dem_adhesion.py; docs/measurements/discrepancy_adhesion_2026-12-25.md).
#
# config/discrepancy/tiny.yaml with the library {wall_friction, plasticity, adhesion}, 4
# reference seeds and probes at the design centre; plasticity is probed at 0.5 and 0.85 (its
# response is not linear above 0.5), adhesion at 0.4 J/m2 with plasticity on at 0.5 and again
# at 0.85 (runs adhesion_N2_sK: its response is interpolated between the two).
model:
  template: data/reference/templates/pgs.yaml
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
    press.record_interval: 1.0e-5
    press.force_chain_interval: 0
  parameters:
    - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
       target: species.pgs.shear_modulus, description: particle shear modulus}
    - {name: pull_off_force, low: -4.5e-5, high: -1.0e-5, units: N, scale: linear,
       target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
  n_design: 6
  seed: 7
  reference_seeds: 4
  effects: [wall_friction, plasticity, adhesion]
  probe_at: centre
  probe: {plasticity: [0.5, 0.85], adhesion: 0.4}
analysis:
  layout:
    loading_segments: {S1: [0.03, 0.1], S2: [0.1, 0.4], S3: [0.4, 0.95]}
    unloading_range: [0.05, 0.9]
    level_tolerance: 0.25
  bootstrap: {B: 200}
seed: 4
