# Small press run, the calibration-scale bundled case: bonded PGS-like granules filled into a
# 1.2 mm die, compacted to 0.2 MPa with a tabletability branch at 0.1 MPa, unloaded, ejected,
# rested and crushed diametrically.  About 2000 primaries; the whole protocol takes about a
# minute on one core once Numba's cache is warm (benchmarks/press_small.py measures it).
#
# Documented reductions for speed (a demonstration, not a calibrated PGS model):
#   * shear modulus 1e7 Pa instead of 1.0e9 Pa (100x softer); pull-off force -2.3e-5 N, the
#     source's -0.0092 N divided by 400 (100 for the modulus, 4 more as in the bonded-compaction
#     benchmark, which scaled compaction_small's value from 0.1 mm to 25 um primaries);
#   * mass scaling 100 (densities x 100): dt 10x larger; gravity is not compensated, the weight
#     (~1e-7 N a primary) stays far below the adhesion (2.3e-5 N) and the bond strength
#     (6e-6 N), so the fill is unaffected; the run reports the inertial number;
#   * bond strengths sigma_c 3 kPa, tau_c 10 kPa (the source gives none): bonds break at ~5 %
#     of the primary radius of stretch (benchmarks/bonded_compaction.py).
seed: 11
threads: 1
time_step: 8e-7 s            # 0.19 of the bonds' critical step at mass scaling 100
gravity: 9.81 m/s2
contact: {normal: eepa, rolling: constant_torque}
numerics: {max_overlap_fraction: 0.5}

species:
  - name: pgs
    density: 1500 kg/m3
    shear_modulus: 1e7 Pa
    poisson_ratio: 0.257
    interaction:
      restitution: 0.1
      static_friction: 0.165
      rolling_friction: 0.208
      pull_off_force: -2.3e-5 N
      plasticity_ratio: 0.8
      tangential_stiffness_multiplier: 0.667

particles:
  - generator: clusters
    species: pgs
    shape: sphere
    outer_size: 0.15 mm
    primary_radius: 25 um
    target_solid_fraction: 0.45
    random: {count: 20, cylinder_radius: 0.6 mm, z_min: 0 mm, z_max: 1.3 mm}
    bonds:
      normal_stiffness: 2.42e9 N/m3
      shear_stiffness: 7.95e9 N/m3
      critical_normal_stress: 3 kPa
      critical_shear_stress: 10 kPa
      damping_ratio: 0.1

press:
  mass_scaling: 100
  tooling:
    diameter: 1.2 mm
    die_height: 1.4 mm
    interactions:
      "*": {static_friction: 0.3, rolling_friction: 0.1, pull_off_force: -2.5e-6 N}
  fill: {energy_ratio: 1e-3, max_time: 0.2 s}
  compaction:
    speed: 0.05 m/s
    target_pressure: 0.2 MPa
    branch_pressures: [0.1 MPa]
  unloading: {speed: 0.05 m/s}
  ejection: {speed: 0.1 m/s}
  rest: {time: 1 ms}
  hardness: {plate_speed: 0.025 m/s}
  record_interval: 0.2 ms
  check_every: 25
