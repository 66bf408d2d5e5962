"""One tiny engine run: the Love-Weber sign convention on the engine's own contact read-back."""

import numpy as np

from dem.analysis.particle_stress import compressive_force, contact_arrays, particle_stress, sphere_volumes
from dem.materials import Interaction, Material
from dem.simulation import Simulation


def test_pressed_pair_from_the_engine_is_compressive_along_x():
    """Two 1 mm spheres overlapping by 10 um along x, one step: sigma_xx > 0 in both, equal to
    (R - delta/2) |f| / V to 1e-12 (the contact force on i points away from j), other entries
    ~0 (below 1e-9 of sigma_xx), and the compressive force is |f| on each."""
    mat = Material("m", 1500.0, 4e6, 0.3, Interaction(restitution=0.5))
    r, delta = 1e-3, 1e-5
    pos = [[-(r - delta / 2), 0, 0], [r - delta / 2, 0, 0]]
    sim = Simulation(pos, [r, r], [0, 0], [mat], time_step=1e-8, gravity=(0, 0, 0))
    sim.run(1)
    net = sim.contacts()
    assert net.n_contacts == 1 and net.force[0, 0] < 0
    s = particle_stress(sim.positions, sim.radii, **contact_arrays(net))
    lever = sim.positions[1, 0] - net.point[0, 0]
    expect = lever * abs(net.force[0, 0]) / sphere_volumes(r)
    assert np.allclose(s[:, 0, 0], expect, rtol=1e-12, atol=0)
    rest = s.copy()
    rest[:, 0, 0] = 0
    assert np.abs(rest).max() < 1e-9 * expect
    assert np.allclose(compressive_force(sim.positions, **contact_arrays(net)), abs(net.force[0, 0]))
