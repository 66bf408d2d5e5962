# The source study's sizes (Sci. Rep. 2023, shared/README.md): granules of radius 0.4 mm made of
# 50 um primaries, PGS and MCC, in a 2 mm die with concave punches of 2.6 mm cup radius (convex
# tablets), the study's material table (G ~ 1e9 Pa, its EEPA pull-off forces and plasticity
# ratios, its bond stiffnesses), no mass scaling, the hardness plate at 0.0085 m/s.
# ~27,000 primaries: days on one core.  Run `tabletdem press dem/examples/press_paper.yaml -o
# results/press_paper.nc --estimate-only` for the cost estimate first.
#
# Simplifications (stated): PGS granules fill the lower half of the die and MCC granules the
# upper half (a per-granule species mixture is issue #7's work); the source gives no bond
# strengths: 0.3 MPa / 1 MPa here; rolling friction and restitution as in the table.
seed: 2023
threads: 2
time_step: {fraction_of_rayleigh: 0.2}
gravity: 9.81 m/s2
contact: {normal: eepa, rolling: constant_torque}
numerics: {max_overlap_fraction: 0.5}

species:
  - name: pgs
    density: 1500 kg/m3
    shear_modulus: 1.0e9 Pa
    poisson_ratio: 0.257
    interaction: {restitution: 0.1, static_friction: 0.165, rolling_friction: 0.208,
                  pull_off_force: -0.0092 N, plasticity_ratio: 0.8}
  - name: mcc
    density: 1440 kg/m3
    shear_modulus: 1.04e9 Pa
    poisson_ratio: 0.381
    interaction: {restitution: 0.1, static_friction: 0.719, rolling_friction: 0.294,
                  pull_off_force: -0.0387 N, plasticity_ratio: 0.9}

interactions:
  - {pair: [pgs, mcc], restitution: 0.1, pull_off_force: -0.0604 N, plasticity_ratio: 0.85}

particles:
  - generator: clusters
    species: pgs
    outer_size: 0.4 mm
    primary_radius: 25 um
    target_solid_fraction: 0.55
    random: {count: 6, cylinder_radius: 1 mm, z_min: 0 mm, z_max: 4 mm}
    bonds: {normal_stiffness: 2.42e9 N/m3, shear_stiffness: 7.95e9 N/m3,
            critical_normal_stress: 0.3 MPa, critical_shear_stress: 1 MPa, damping_ratio: 0.1}
  - generator: clusters
    species: mcc
    outer_size: 0.4 mm
    primary_radius: 25 um
    target_solid_fraction: 0.55
    random: {count: 6, cylinder_radius: 1 mm, z_min: 4 mm, z_max: 8 mm}
    bonds: {normal_stiffness: 3.17e9 N/m3, shear_stiffness: 6.75e9 N/m3,
            critical_normal_stress: 0.3 MPa, critical_shear_stress: 1 MPa, damping_ratio: 0.1}

press:
  tooling:
    diameter: 2 mm
    die_height: 8.5 mm
    cup_radius: 2.6 mm
    interactions: {"*": {static_friction: 0.3, pull_off_force: -0.001 N}}
  fill: {energy_ratio: 1e-3, max_time: 0.1 s}
  compaction:
    speed: 0.05 m/s
    target_pressure: 100 MPa
    branch_pressures: [25 MPa, 50 MPa, 75 MPa]
  ejection: {speed: 0.1 m/s}
  rest: {time: 1 ms}
  hardness: {plate_speed: 0.0085 m/s}
  record_interval: 50 us
  check_every: 50
