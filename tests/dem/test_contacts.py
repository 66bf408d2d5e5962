"""The contact network read back from a run: force balance and contact geometry."""

import numpy as np

from dem.bonds import make_bonds
from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.walls import Plane


def test_column_at_rest_balances_gravity_through_the_network():
    """Three spheres stacked on a floor, settled under gravity (15 ms of ringing down): each
    pair force carries the weight above it (within 1e-3), the wall force carries all of it,
    contact points lie between the centres at r - delta / 2, and the bond between the top two
    appears with its force."""
    mat = Material("m", 1500.0, 4e6, 0.3, Interaction(restitution=0.1, static_friction=0.3))
    r = 1e-3
    pos = np.array([[0, 0, r], [0, 0, 3 * r], [0, 0, 5 * r]]) * 0.999
    bonds = make_bonds([1], [2], np.full(3, r), 1e9, 1e9, 1e9, 1e9)
    sim = Simulation(pos, np.full(3, r), [0, 0, 0], [mat], walls=[Plane("floor", mat)],
                     time_step=2e-7, bonds=bonds)  # fmt: skip
    sim.run(75000)
    net = sim.contacts()
    w = sim.masses[0] * 9.81
    assert list(zip(net.i.tolist(), net.j.tolist(), strict=True))[:1] == [(0, 1)]
    total = {(a, b): f for a, b, f in zip(net.i, net.j, net.force, strict=True)}
    bond = {(a, b): f for a, b, f in zip(net.bond_i, net.bond_j, net.bond_force, strict=True)}
    # pair (0, 1) carries the two spheres above; the top pair's load is shared by contact + bond
    assert np.allclose(total[0, 1], [0, 0, -2 * w], rtol=0, atol=1e-3 * w)
    top = total.get((1, 2), np.zeros(3)) + bond[1, 2]
    assert np.allclose(top, [0, 0, -w], rtol=0, atol=1e-3 * w)
    assert net.wall_particle.tolist() == [0] and np.allclose(net.wall_force[0], [0, 0, 3 * w], atol=1e-3 * w)
    assert abs(net.wall_point[0, 2]) < 1e-3 * r
    k = 0
    mid = sim.positions[0] + (r - 0.5 * net.overlap[k]) * np.array([0, 0, 1.0])
    assert np.allclose(net.point[k], mid, atol=1e-12)
