# Reference-set template, PGS (pregelatinised starch): the engine at the source study's PGS
# parameters (shared/README.md; Sci. Rep. 2023, restated in a 2025 calibration paper), scaled to
# calibration size with the reductions of dem/examples/press_small.yaml, at a FINER resolution and
# ANOTHER SEED than the calibration runs.  Run by data/make_reference.py; its output is SYNTHETIC
# reference data, not measurements.
#
# Published values used as they are: nu 0.257, mu_s 0.165, mu_r 0.208, e 0.1, lambda_p 0.8,
# bond stiffness per area S_n 2.42e9 N/m3, S_t 7.95e9 N/m3.
# Reductions (as press_small.yaml):
#   * shear modulus 1.0e9 Pa / 100 = 1e7 Pa;
#   * EEPA pull-off force -0.0092 N / 400 = -2.3e-5 N (the press_small.yaml value, see below);
#   * mass scaling 100 (densities x 100);
#   * bond strengths sigma_c 3 kPa, tau_c 10 kPa (the source gives none), tool walls as
#     press_small.yaml.
# Finer than press_small.yaml (the calibration scale): primaries of radius 22 um instead of 25 um
# in granules of the same size (~1.45x the primaries); seed 2027 instead of 11.
# Pull-off forces: published / 400, as dem/examples/press_small.yaml actually does (its PGS
#   f0 = -2.3e-5 N = -0.0092 N / 400: the shear-modulus factor 100 and a further 1/4 carried over
#   from a 0.1 mm-sphere case, benchmarks/README.md), so that the PGS value equals the calibration
#   template's.  Published / 100 (-9.2e-5, -3.87e-4, -6.04e-4 N) was tried first: MCC could not be
#   compacted past 30-50 kPa (a primary overlapped by 50 % of its radius, at time steps 2.5e-7 s
#   and 1.25e-7 s alike: the adhesion, not the step); its granules kept 541 of 6312 bonds after
#   the fill.
# Pressures 0.025-0.125 MPa (press_small.yaml: 0.2 MPa): MCC at f0 / 400 reached the engine's
#   overlap limit (a primary overlapping by 50 % of its radius) at 0.17 MPa; the same range for
#   all three materials.  At G / 100 they stand for 2.5-12.5 MPa at the published moduli.
seed: 2027
threads: 1
time_step: 4e-7 s            # 8e-7 s (press_small.yaml) went unstable (20 um primaries, f0 -9.2e-5 N)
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
    primary_radius: 22 um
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
    target_pressure: 0.125 MPa
    branch_pressures: [0.025 MPa, 0.05 MPa, 0.075 MPa, 0.1 MPa]
  unloading: {speed: 0.05 m/s}
  ejection: {speed: 0.1 m/s}
  rest: {time: 1 ms}
  hardness: {plate_speed: 0.025 m/s}
  record_interval: 0.2 ms
  check_every: 25
  snapshots: []
