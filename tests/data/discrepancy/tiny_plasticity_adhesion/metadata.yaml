# SYNTHETIC data, NOT measured (tabletdem synthesize). Format: data/README.md
material: 'pgs: SYNTHETIC (tabletdem synthesize)'
synthetic: true
source: 'SYNTHETIC, NOT MEASURED: TabletDEM press runs of /work/main/data/reference/templates/pgs.yaml
  with hidden effects: plasticity=0.8, adhesion=1.6'
die_diameter: 6e-4 m
punch:
  shape: flat
punch_speed: 0.05 m/s
replicates: 3
composition:
  pgs: 1.0
provenance:
  generator: tabletdem synthesize (calibration/synthesize.py)
  effects:
    plasticity: 0.8
    adhesion: 1.6
  effect_fields:
    press.tooling.die_interactions.*.static_friction: 0.0
    species.*.interaction.rolling_friction: 0.0
    press.tooling.interactions.*.surface_energy: 0.0
    press.tooling.die_interactions.*.surface_energy: 0.0
    species.*.interaction.surface_energy: 1.6
    species.*.interaction.plasticity_ratio: 0.8
  seed: 6
  packing_seeds:
  - 6001
  - 6002
  - 6003
  noise_level: 1.0
  noise_sd_at_level_1:
    pressure_gain: 0.005
    pressure_point_fs: 0.005
    volume_offset: 0.003
    volume_point: 0.002
    strength_cv: 0.07
  template: /work/main/data/reference/templates/pgs.yaml
  template_sha256: f712a1291cb36255e6472c87cdc35ffb81c2cbf41ee63ab621b9dce34e196084
  overrides:
    particles.outer_size: 0.00012
    particles.primary_radius: 2.2e-05
    particles.random.count: 5
    particles.random.cylinder_radius: 0.0003
    particles.random.z_max: 0.0008
    press.tooling.diameter: 0.0006
    press.tooling.die_height: 0.0009
    press.compaction.branch_pressures:
    - 0.025 MPa
    - 0.075 MPa
    press.rest.time: 0.0002
    press.hardness.plate_speed: 0.05
    press.record_interval: 1.0e-05
    press.force_chain_interval: 0
  git_revision: 1b60057fb8d49a3d1ad12bb045369a8bad877819
