# Tiny discrepancy set-up (250 primaries, the config/tiny.yaml scale; a slow test and trials).
#
# Base model: the PGS reference template at the calibration scale of config/config.yaml, with
# every candidate effect off (calibration/effects.py): no die-wall friction, no rolling
# friction, elastic unloading (plasticity ratio 0), no surface energy, one bond strength.
# Calibrated theta: the shear modulus (log) and the EEPA pull-off force (the adhesion that holds
# the granules of a tablet together).  Records every 10 us so the unloading curve is resolved.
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
    # the analysis reads loads and geometry only: no force chains (3 ms a record at 10 us)
    press.force_chain_interval: 0
  parameters:
    - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
       target: species.pgs.shear_modulus, description: particle shear modulus}
    - {name: pull_off_force, low: -4.5e-5, high: -1.0e-5, units: N, scale: linear,
       target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
  n_design: 6
  seed: 7
  reference_seeds: 3
  # wall friction's response is concave above its 0.3 step (g(0.4) = 1.08 of its 0.3 value,
  # not 1.33): with one level the default case came out 0.282 [0.218, 0.347] for a hidden 0.4,
  # with a second level at 0.6 (3 more probe runs, ~45 s) 0.527 [0.247, 0.783] (2026-12-20)
  probe: {wall_friction: [0.3, 0.6]}
analysis:
  # S1 starts at 3 % of the peak pressure (below it the DEM bed is not loaded throughout); the
  # loading and unloading grids stop below the peak (a run overshoots its target by a few %)
  layout:
    loading_segments: {S1: [0.03, 0.1], S2: [0.1, 0.4], S3: [0.4, 0.95]}
    unloading_range: [0.05, 0.9]
    # ratio_range stays at the default [0.1, 1.0]: with [0.1, 0.95] (as micro.yaml) the default
    # pipeline's wall-friction case came out 'unexplained' instead of 'named' (2026-12-19), so
    # the top of the transmission-ratio curve carries much of the wall-friction signal
    # a branch tablet is saved at the first record past its pressure: up to ~12 % above it
    level_tolerance: 0.25
  bootstrap: {B: 200}
seed: 4
