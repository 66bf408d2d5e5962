# Small die compaction: fill, flat-punch compaction to ~30 % volume reduction, unloading.
#
# 1500 slightly polydisperse spheres (radius 0.09-0.11 mm) of a PGS-like (pregelatinised
# starch) EEPA material in a 2.5 mm die.  Parameters follow the source study's PGS column
# (shared/README.md: nu 0.257, mu_s 0.165, mu_r 0.208, e 0.1, lambda_p 0.8, f0 -0.0092 N) with
# two documented reductions so the run takes seconds on one core:
#   * shear modulus 1e7 Pa instead of 1.0e9 Pa (100x softer): the Rayleigh time step grows
#     10x, so the run needs 10x fewer steps; overlaps at a given force are ~22x larger.
#   * pull-off force scaled with the stiffness, -0.0092 N x 1e7/1e9 = -9.2e-5 N, so that the
#     adhesive overlap stays a small fraction of the radius.
# This is a demonstration and smoke test, not a calibrated PGS model.
#
# Timeline (7.65 ms, ~20,000 steps; ~12 s on one core once Numba's cache is warm):
#   0-1.5 ms    fill: an FCC-stacked lattice (each sphere over a hollow, 1 % gaps, bed height
#               2.89 mm, solid fraction ~0.45, about Starch 1500's loose/tapped 0.41-0.49)
#               relaxes under gravity;
#   1.5-6.15 ms the flat upper punch descends at 0.2 m/s from 2.95 mm to 2.02 mm: 30 % volume
#               reduction of the filled bed (solid fraction ~0.64); rearrangement first, then
#               the force climbs to ~0.3 N;
#   6.15-7.65 ms it retracts at 0.2 m/s (unloading; lambda_p = 0.8 leaves little recovery).
# fraction_of_rayleigh 0.1, not the usual 0.2: EEPA's unloading stiffness k1 / (1 - lambda_p)
# = 5 k1, growing with overlap, exceeds the engine's stability limit at 0.2 near peak load.
seed: 2024
threads: 1
time_step: {fraction_of_rayleigh: 0.1}
duration: 7.65 ms
output_interval: 0.1 ms
gravity: 9.81 m/s2

contact: {normal: eepa, rolling: constant_torque}

species:
  - name: pgs
    density: 1500 kg/m3          # true density of pregelatinised starch ~1.5 g/cm3
    shear_modulus: 1e7 Pa        # REDUCED from 1.0e9 Pa for speed (see header)
    poisson_ratio: 0.257
    interaction:
      restitution: 0.1
      static_friction: 0.165
      rolling_friction: 0.208
      pull_off_force: -9.2e-5 N  # -0.0092 N scaled with G (see header)
      surface_energy: 0 J/m2
      plasticity_ratio: 0.8
      slope_exponent: 1.5
      tensile_exponent: 1.5
      tangential_stiffness_multiplier: 0.667

particles:
  - generator: lattice_in_cylinder
    count: 1500
    radius_min: 0.09 mm
    radius_max: 0.11 mm
    species: pgs
    cylinder_radius: 1.25 mm
    z_min: 0 mm
    arrangement: fcc
    spacing_factor: 1.01
    jitter: 0.005

geometry:
  - name: die
    type: cylinder
    material: &steel {density: 7800 kg/m3, shear_modulus: 7.9e10 Pa, poisson_ratio: 0.3}
    radius: 1.25 mm
    z_min: -0.5 mm
    z_max: 6 mm
    interactions: &steel_contact  # PGS on steel, all species ('*')
      "*": {static_friction: 0.3, rolling_friction: 0.1, pull_off_force: -1e-5 N}
  - name: lower_punch
    type: punch
    material: *steel
    diameter: 2.5 mm
    face_z: 0 mm
    facing: up
    interactions: *steel_contact
  - name: upper_punch
    type: punch
    material: *steel
    diameter: 2.5 mm
    face_z: 2.95 mm
    facing: down
    interactions: *steel_contact
    motion:
      type: velocity
      segments:
        - {start: 1.5 ms, velocity: [0 m/s, 0 m/s, -0.2 m/s]}
        - {start: 6.15 ms, velocity: [0 m/s, 0 m/s, 0.2 m/s]}
