# blend: SYNTHETIC reference data, NOT measured (made by data/make_reference.py).
# Format: data/README.md; reader: calibration.measured.load_material.
material: 'PGS + MCC blend (layered: PGS lower, MCC upper half): SYNTHETIC reference (TabletDEM)'
synthetic: true
source: 'SYNTHETIC, NOT MEASURED: TabletDEM press runs at the parameters published for these materials
  (shared/README.md: Sci. Rep. 2023 source study, restated by a 2025 calibration paper), scaled to calibration
  size (see provenance.reductions), with multiplicative Gaussian measurement noise; no measured curves
  for these materials are public.'
description: 'Tabletability: the tablets of one loading run (4 tabletability branches + the target), each
  replicate a fresh noise draw of the same tablets (one packing). Compressibility: the run''s loading
  curve (upper punch pressure envelope with the tablets'' peak states, V0 at the first loaded record)
  at 20 pressures even in C and 20 even in pressure, per replicate a noise draw.  Pressures are at G /
  100 (see reductions).'
die_diameter: 1.2 mm
punch:
  shape: flat
punch_speed: 0.05 m/s
replicates: 3
fill_mass: 0.187517 mg
true_density: 1470 kg/m3
bulk_density: 279.8 kg/m3
composition:
  pgs: 0.5102
  mcc: 0.4898
notes: fill_mass is the true mass (the run's mass scaling not applied); bulk_density = the solid fraction
  of the bed when the upper punch first carries load x true_density; solid_fraction in tabletability.csv
  = solid volume / (pi D^2 t / 4) of the (noisy) tablet dimensions.
provenance:
  generator: data/make_reference.py
  generator_sha256: 0d3938e44cae6cac95f1a09b41df0e63a7852782d4eef01717c2de775d1c7681
  engine: TabletDEM 0.1.0
  git_revision: 09601ed01ad4a15d47ac267704ea408b6eb89038
  engine_files_modified: false
  template: data/reference/templates/blend.yaml
  template_sha256: e365aaa2e576b59d81207afed0c37faa5f31580c76649a30d0489b9b66934288
  run_seed: 2029
  calibration_scale_seed: 11
  noise_seed: numpy default_rng([20261214, 2, replicate])
  noise_cv:
    tensile_strength: 0.05
    compaction_pressure: 0.01
    tablet_dimensions: 0.002
    volume_reduction_replicate: 0.02
    volume_reduction_point: 0.005
  replicates: 3 noise draws of one DEM run (one packing seed)
  published_parameters:
    pgs:
      poisson_ratio: 0.257
      shear_modulus: 1.0e9 Pa
      static_friction: 0.165
      rolling_friction: 0.208
      restitution: 0.1
      pull_off_force: -0.0092 N
      plasticity_ratio: 0.8
      bond_normal_stiffness: 2.42e9 N/m3
      bond_shear_stiffness: 7.95e9 N/m3
    mcc:
      poisson_ratio: 0.381
      shear_modulus: 1.04e9 Pa
      static_friction: 0.719
      rolling_friction: 0.294
      restitution: 0.1
      pull_off_force: -0.0387 N
      plasticity_ratio: 0.9
      bond_normal_stiffness: 3.17e9 N/m3
      bond_shear_stiffness: 6.75e9 N/m3
    pgs-mcc:
      restitution: 0.1
      pull_off_force: -0.0604 N
      plasticity_ratio: 0.85
  reductions:
  - shear modulus / 100 (1.0e9 -> 1e7 Pa, 1.04e9 -> 1.04e7 Pa), as dem/examples/press_small.yaml
  - 'EEPA pull-off forces / 400 (-0.0092 -> -2.3e-5 N, -0.0387 -> -9.675e-5 N, -0.0604 -> -1.51e-4 N),
    as press_small.yaml actually does (its PGS f0 -2.3e-5 N: the modulus factor 100 and a further 1/4
    from a 0.1 mm-sphere case, benchmarks/README.md). Published / 100 was tried first: MCC could not be
    compacted past 30-50 kPa (a primary overlapped by 50 % of its radius at time steps 2.5e-7 s and 1.25e-7
    s alike)'
  - mass scaling 100 (every density x 100)
  - bond strengths sigma_c 3 kPa, tau_c 10 kPa (the source gives none), as press_small.yaml
  - 'pressures 0.025-0.125 MPa (press_small.yaml: 0.2 MPa): MCC reached the engine''s overlap limit (a
    primary overlapping by 50 % of its radius) at 0.17 MPa; at G / 100 they stand for 2.5-12.5 MPa at
    the published moduli (stress scales with G at equal strain)'
  - 'blend only: numerics.max_overlap_fraction 0.7 instead of 0.5: the bed reached 50 % at 0.11 MPa in
    compaction at a low kinetic energy (plastic EEPA contacts under the PGS-MCC pull-off, not a blow-up)'
  resolution:
    primary_radius: 22 um
    granule_radius: 0.15 mm
    granules: 20
    primaries: 2860
    bonds: 6419
    calibration_scale: 'dem/examples/press_small.yaml: 25 um primaries, 1940 primaries, seed 11'
  run:
    time_step: 2e-07 s
    wall_time_s: 1328.1
    wall_time_note: sum of the stage wall times (fill and compaction in a first run, the tablets after
      a resume with hardness.max_travel set; a fresh run gives the same, the protocol is deterministic
      and fill and compaction do not depend on it), on a 2-core machine shared with 4-5 other DEM runs
    threads: 1
    date: '2026-12-14'
    tablets: 5
    strength_source:
    - engine
    - engine
    - engine
    - engine
    - engine
    warnings:
    - 'compaction: inertial number up to 4.69e-02 > 0.001: not quasi-static; lower compaction_speed or
      the mass scaling'
  noise_free:
    tablet_pressure_MPa:
    - 0.025172
    - 0.050055
    - 0.075314
    - 0.100137
    - 0.125258
    tensile_strength_kPa:
    - 1.013083
    - 1.706417
    - 2.107464
    - 2.260439
    - 2.244722
    hardness_mN:
    - 0.588542
    - 0.874051
    - 1.043499
    - 1.04468
    - 0.996488
    fill_solid_fraction: 0.19032
    peak_volume_reduction: 0.63275
  placement: 'PGS granules in the lower half of the fill (z 0-0.75 mm), MCC granules in the upper half
    (0.75-1.5 mm): two random cluster blocks over the same z range overlap (the config places each block
    on its own; tabletdem check refuses it), so the blend is layered, not mixed'
