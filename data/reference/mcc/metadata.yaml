# mcc: SYNTHETIC reference data, NOT measured (made by data/make_reference.py).
# Format: data/README.md; reader: calibration.measured.load_material.
material: 'MCC (microcrystalline cellulose, Avicel PH-102 type): SYNTHETIC reference (TabletDEM)'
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
fill_mass: 0.18369 mg
true_density: 1440 kg/m3
bulk_density: 238.3 kg/m3
composition:
  mcc: 1.0
notes: fill_mass is the true mass (the run's mass scaling not applied); bulk_density = the solid fraction
  of the bed when the upper punch first carries load x true_density; solid_fraction in tabletability.csv
  = solid volume / (pi D^2 t / 4) of the (noisy) tablet dimensions.
provenance:
  generator: data/make_reference.py
  generator_sha256: 0d3938e44cae6cac95f1a09b41df0e63a7852782d4eef01717c2de775d1c7681
  engine: TabletDEM 0.1.0
  git_revision: 09601ed01ad4a15d47ac267704ea408b6eb89038
  engine_files_modified: false
  template: data/reference/templates/mcc.yaml
  template_sha256: be436a77e2266316873451a4592d598b694f7cbf0480c542be08cc69287451f4
  run_seed: 2028
  calibration_scale_seed: 11
  noise_seed: numpy default_rng([20261214, 1, replicate])
  noise_cv:
    tensile_strength: 0.05
    compaction_pressure: 0.01
    tablet_dimensions: 0.002
    volume_reduction_replicate: 0.02
    volume_reduction_point: 0.005
  replicates: 3 noise draws of one DEM run (one packing seed)
  published_parameters:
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
    bonds: 6312
    calibration_scale: 'dem/examples/press_small.yaml: 25 um primaries, 1940 primaries, seed 11'
  run:
    time_step: 2.5e-07 s
    wall_time_s: 1041.3
    wall_time_note: sum of the stage wall times (fill and compaction in a first run, the tablets after
      a resume with hardness.max_travel set; a fresh run gives the same, the protocol is deterministic
      and fill and compaction do not depend on it), on a 2-core machine shared with 4-5 other DEM runs
    threads: 1
    date: '2026-12-14'
    tablets: 5
    strength_source:
    - engine
    - engine
    - first_break
    - first_break
    - first_break
    warnings:
    - 'compaction: inertial number up to 3.86e-02 > 0.001: not quasi-static; lower compaction_speed or
      the mass scaling'
    - 'main: hardness: the tablet did not break within 0.0001 m of plate travel (peak 0.004552 N); raise
      hardness.max_travel or check the bonds and adhesion'
    - 'branch 75000 Pa: hardness: the tablet did not break within 0.0001 m of plate travel (peak 0.004208
      N); raise hardness.max_travel or check the bonds and adhesion'
    - 'branch 100000 Pa: hardness: the tablet did not break within 0.0001 m of plate travel (peak 0.004269
      N); raise hardness.max_travel or check the bonds and adhesion'
  noise_free:
    tablet_pressure_MPa:
    - 0.025021
    - 0.050289
    - 0.075169
    - 0.100135
    - 0.125088
    tensile_strength_kPa:
    - 0.565494
    - 1.424788
    - 4.272099
    - 1.89089
    - 2.540848
    hardness_mN:
    - 0.410548
    - 0.852234
    - 2.287809
    - 0.944737
    - 1.217056
    fill_solid_fraction: 0.16546
    peak_volume_reduction: 0.65234
