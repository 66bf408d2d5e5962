# Four bonded granules crushed between two plates (tests, smoke runs).
#
# Each granule is a sphere of radius 0.15 mm packed with ~108 primaries of radius 25 um (the
# source study's primary diameter of 50 um) at solid fraction 0.5; neighbours closer than
# 2.5 um are bonded (Potyondy & Cundall parallel bonds), primaries of different granules are not.
# Bond stiffness is the source study's PGS value (S_n 2.42e9, S_t 7.95e9 N/m3); the strengths
# (mean 3 kPa, Weibull modulus 5) and the shear modulus (1e7 Pa instead of ~1e9 Pa) are
# REDUCED so that the granules break within a short, coarse-stepped run.  A demonstration and
# smoke test, not a calibrated granule.
#
# Timeline (1 ms, 10,000 steps of 0.1 us): the granules rest on the floor; the upper plate
# starts 10 um above them and descends at 0.1 m/s, compressing them by ~30 % of their diameter.
# time_step: 0.1 us is ~10 % of the Rayleigh time (1.05 us) and ~20 % of the bond springs'
# critical step (`tabletdem check` prints both).
seed: 7
threads: 1
time_step: 1e-7 s
duration: 1 ms
output_interval: 0.05 ms
gravity: 9.81 m/s2

contact: {normal: hertz, rolling: none}

species:
  - name: api
    density: 1500 kg/m3
    shear_modulus: 1e7 Pa          # REDUCED (see header)
    poisson_ratio: 0.3
    interaction: {restitution: 0.3, static_friction: 0.3}
  - name: excipient
    density: 1500 kg/m3
    shear_modulus: 1e7 Pa
    poisson_ratio: 0.3
    interaction: {restitution: 0.3, static_friction: 0.3}

particles:
  - generator: clusters
    species: {api: 0.3, excipient: 0.7}   # number fractions of the primaries
    shape: sphere
    outer_size: 0.15 mm                   # granule radius
    primary_radius: 25 um
    target_solid_fraction: 0.5
    gap_tolerance: 2.5 um
    lattice: {count: [2, 2, 1], spacing: 0.32 mm, origin: [-0.16 mm, -0.16 mm, 0.151 mm]}
    bonds:
      normal_stiffness: 2.42e9 N/m3
      shear_stiffness: 7.95e9 N/m3
      critical_normal_stress: 3 kPa
      critical_shear_stress: 3 kPa
      radius_multiplier: 1
      damping_ratio: 0.1
      weibull_modulus: 5

geometry:
  - name: floor
    type: plane
    material: &steel {density: 7800 kg/m3, shear_modulus: 7.9e10 Pa, poisson_ratio: 0.3}
    point: [0 m, 0 m, 0 m]
    normal: [0, 0, 1]
  - name: upper_plate
    type: plane
    material: *steel
    point: [0 m, 0 m, 0.311 mm]
    normal: [0, 0, -1]
    motion:
      type: velocity
      segments:
        - {start: 0 s, velocity: -0.1 m/s}
