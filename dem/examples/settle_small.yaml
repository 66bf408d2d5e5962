# Tiny settle case (tests, smoke runs): 200 spheres on a lattice settle under gravity in a
# small die.  Reduced shear modulus (1e7 Pa instead of ~1e9 Pa) for a large time step; this is
# a plumbing check, not a calibrated material.
seed: 1
threads: 1
time_step: 8e-7 s          # ~19 % of the Rayleigh time step (4.2e-6 s)
steps: 5000
output_interval: 4e-4 s    # every 500 steps
gravity: 9.81 m/s2

contact: {normal: hertz, rolling: none}

species:
  - name: powder
    density: 1500 kg/m3
    shear_modulus: 1e7 Pa
    poisson_ratio: 0.3
    interaction: {restitution: 0.5, static_friction: 0.5}

particles:
  - generator: lattice_in_cylinder
    count: 200
    radius: 0.1 mm
    species: powder
    cylinder_radius: 0.75 mm
    z_min: 0 mm
    spacing_factor: 1.1
    jitter: 0.04

geometry:
  - name: floor
    type: plane
    material: {density: 7800 kg/m3, shear_modulus: 7.9e10 Pa, poisson_ratio: 0.3}
    point: [0 m, 0 m, 0 m]
    normal: [0, 0, 1]
  - name: die
    type: cylinder
    material: {density: 7800 kg/m3, shear_modulus: 7.9e10 Pa, poisson_ratio: 0.3}
    radius: 0.75 mm
    z_min: 0 mm
    z_max: 3 mm
