# Reference-set template, PGS + MCC blend: the engine at the source study's PGS, MCC and PGS-MCC
# parameters (shared/README.md; Sci. Rep. 2023, restated in a 2025 calibration paper), scaled to
# calibration size with the reductions of dem/examples/press_small.yaml, at a FINER resolution and
# ANOTHER SEED than the calibration runs.  Run by data/make_reference.py; its output is SYNTHETIC
# reference data, not measurements.
#
# Granules: 10 PGS and 10 MCC clusters (one block each), published values as in pgs.yaml and
# mcc.yaml; the PGS-MCC pair: e 0.1, lambda_p 0.85, f0 -0.0604 N / 400 = -1.51e-4 N (the table
# gives no pair friction: the engine's default, the mean of both species).  The table's PGS-MCC
# bond stiffnesses (9.95e9, 1.99e9 N/m3) are not used: bonds join primaries of one granule only.
# PLACEMENT: two random blocks over the same z range overlap (the config places each block on
# its own; `tabletdem check` refuses it: 115 overlapping pairs), so the PGS granules are placed
# in the lower half of the fill (z 0-0.75 mm) and the MCC granules in the upper half
# (0.75-1.5 mm; 10 granules do not fit in 0.65 mm): a layered, not a mixed, fill, in a die
# 1.6 mm high instead of 1.4 mm.
# Reductions (as press_small.yaml): shear moduli / 100, pull-off forces / 400 (see below), mass
# scaling 100, bond strengths sigma_c 3 kPa, tau_c 10 kPa (the source gives none), tool walls and
# stage speeds as press_small.yaml.  Finer than press_small.yaml: primaries of radius 22 um
# instead of 25 um; seed 2029 instead of 11.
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
# hardness.max_travel 0.1 mm (default D / 2 = 0.6 mm): an MCC tablet cracks at ~12 um of plate
#   travel (the force drops by half) but the plates re-load the sticky pieces within the engine's
#   1 % D drop span, so the engine sees no break and crushes on for 0.6 mm (400 s a tablet);
#   calibration.responses takes the first break from the stored curve instead.
# max_overlap_fraction 0.7 instead of 0.5 (the engine's guard): this bed reached 50 % at 0.11 MPa
#   in compaction with a low kinetic energy (1e-8 J): plastic EEPA contacts (lambda_p 0.85-0.9)
#   under the PGS-MCC pull-off, not a numerical blow-up.
seed: 2029
threads: 1
time_step: 2e-7 s             # the PGS-MCC pull-off is 1.6x the MCC one (mcc.yaml: 2.5e-7 s)
gravity: 9.81 m/s2
contact: {normal: eepa, rolling: constant_torque}
numerics: {max_overlap_fraction: 0.7}   # 0.5 (press_small.yaml) was reached at 0.11 MPa, see header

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
  - name: mcc
    density: 1440 kg/m3
    shear_modulus: 1.04e7 Pa
    poisson_ratio: 0.381
    interaction:
      restitution: 0.1
      static_friction: 0.719
      rolling_friction: 0.294
      pull_off_force: -9.675e-5 N
      plasticity_ratio: 0.9
      tangential_stiffness_multiplier: 0.667

interactions:
  - {pair: [pgs, mcc], restitution: 0.1, pull_off_force: -1.51e-4 N, plasticity_ratio: 0.85}

particles:
  - generator: clusters
    species: pgs
    shape: sphere
    outer_size: 0.15 mm
    primary_radius: 22 um
    target_solid_fraction: 0.45
    random: {count: 10, cylinder_radius: 0.6 mm, z_min: 0 mm, z_max: 0.75 mm}
    bonds:
      normal_stiffness: 2.42e9 N/m3
      shear_stiffness: 7.95e9 N/m3
      critical_normal_stress: 3 kPa
      critical_shear_stress: 10 kPa
      damping_ratio: 0.1
  - generator: clusters
    species: mcc
    shape: sphere
    outer_size: 0.15 mm
    primary_radius: 22 um
    target_solid_fraction: 0.45
    random: {count: 10, cylinder_radius: 0.6 mm, z_min: 0.75 mm, z_max: 1.5 mm}
    bonds:
      normal_stiffness: 3.17e9 N/m3
      shear_stiffness: 6.75e9 N/m3
      critical_normal_stress: 3 kPa
      critical_shear_stress: 10 kPa
      damping_ratio: 0.1

press:
  mass_scaling: 100
  tooling:
    diameter: 1.2 mm
    die_height: 1.6 mm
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
  hardness: {plate_speed: 0.025 m/s, max_travel: 0.1 mm}   # see header
  record_interval: 0.2 ms
  check_every: 25
  snapshots: []
