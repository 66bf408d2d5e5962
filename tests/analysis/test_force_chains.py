"""Peters force chains and the Radjai strong network on hand-built arrangements."""

import math

import numpy as np
import pytest

from dem.analysis.force_chains import find_force_chains, highly_stressed, strong_network
from dem.analysis.particle_stress import particle_stress

R, F = 1e-3, 10.0


def chains_of(arr, **kw):
    s = particle_stress(arr.positions, arr.radii, **arr.contacts)
    return find_force_chains(arr.positions, s, arr.contacts.get("i", []), arr.contacts.get("j", []), **kw)


def test_loaded_column_is_one_chain_of_six(arrangements):
    """Six spheres between two walls (Love-Weber stress from the contact forces): one chain of 6,
    ordered bottom to top, end-to-end length 10 R, orientation 0 to the z axis, all in chains."""
    fc = chains_of(arrangements.column(6))
    assert fc.count == 1 and fc.chains[0].tolist() == [0, 1, 2, 3, 4, 5]
    assert fc.mean_length == 6 and fc.fraction_in_chains == 1.0
    assert fc.geometric_lengths[0] == pytest.approx(10 * R, rel=1e-12)
    assert fc.orientations[0] == pytest.approx(0.0, abs=1e-7)
    assert fc.highly_stressed.all()
    assert chains_of(arrangements.column(6), axis=(1, 0, 0)).orientations[0] == pytest.approx(math.pi / 2)


def test_two_parallel_columns_are_two_chains(arrangements):
    a = arrangements
    fc = chains_of(a.merge(a.column(6), a.column(6, origin=(4 * R, 0, 0))))
    assert fc.count == 2 and sorted(c.tolist() for c in fc.chains) == [list(range(6)), list(range(6, 12))]
    assert fc.mean_geometric_length == pytest.approx(10 * R, rel=1e-12)


def test_column_with_unloaded_neighbours_is_one_chain(arrangements):
    """Four touching side neighbours with zero contact force: not highly stressed, 1 chain of 6,
    fraction in chains 6/10."""
    a = arrangements
    col = a.column(6)
    side = a.free_spheres([[2 * R, 0, 3 * R], [-2 * R, 0, 3 * R], [0, 2 * R, 7 * R], [0, -2 * R, 7 * R]])
    arr = a.merge(col, side)
    arr.contacts["i"] = np.r_[arr.contacts["i"], 1, 1, 3, 3]
    arr.contacts["j"] = np.r_[arr.contacts["j"], 6, 7, 8, 9]
    arr.contacts["force"] = np.r_[arr.contacts["force"], np.zeros((4, 3))]
    mid = 0.5 * (arr.positions[[6, 7, 8, 9]] + arr.positions[[1, 1, 3, 3]])
    arr.contacts["point"] = np.r_[arr.contacts["point"], mid]
    fc = chains_of(arr)
    assert fc.count == 1 and fc.chains[0].tolist() == list(range(6))
    assert fc.fraction_in_chains == pytest.approx(0.6)
    assert fc.highly_stressed.tolist() == [True] * 6 + [False] * 4


def test_half_loaded_column_is_below_the_mean(arrangements):
    """Columns at F and F/2: mean sigma_1 = 0.75 sigma(F), so only the first is a chain."""
    a = arrangements
    fc = chains_of(a.merge(a.column(6), a.column(6, force=F / 2, origin=(4 * R, 0, 0))))
    assert fc.count == 1 and fc.chains[0].tolist() == list(range(6))


def zigzag(angles_deg):
    """Particles joined in sequence, link k at angle angles_deg[k] from z (in the x-z plane); every
    particle's stress uniaxial along z (so e_1 = z)."""
    pos = [np.zeros(3)]
    for a in np.radians(angles_deg):
        pos.append(pos[-1] + 2 * R * np.array([math.sin(a), 0.0, math.cos(a)]))
    pos = np.array(pos)
    n = len(pos)
    stress = np.zeros((n, 3, 3))
    stress[:, 2, 2] = 1e6
    return pos, stress, np.arange(n - 1), np.arange(1, n)


def test_zigzag_breaks_at_links_outside_alpha():
    """Links 0, 0, 60, 0, 0 deg: the 60 deg link fails (alpha = 45 deg) -> [0,1,2] and [3,4,5];
    0, 60, 0, 0: the pair [0,1] is too short -> only [2,3,4]; a 40 deg link passes at 45 deg and
    fails at 30 deg."""
    fc = find_force_chains(*zigzag([0, 0, 60, 0, 0]))
    assert [c.tolist() for c in fc.chains] == [[0, 1, 2], [3, 4, 5]]
    fc = find_force_chains(*zigzag([0, 60, 0, 0]))
    assert [c.tolist() for c in fc.chains] == [[2, 3, 4]] and fc.fraction_in_chains == pytest.approx(0.6)
    assert find_force_chains(*zigzag([0, 40, 0])).count == 1
    assert find_force_chains(*zigzag([0, 40, 0]), alpha=math.pi / 6).count == 0
    fc = find_force_chains(*zigzag([30, -30, 30, -30]))
    assert fc.count == 1 and fc.lengths[0] == 5
    assert fc.orientations[0] == pytest.approx(0.0, abs=1e-12)


def test_alignment_needed_on_both_sides():
    """A straight column whose middle particle's e_1 is along x: no link touches it -> no chain
    (each remaining piece has 2 particles)."""
    pos, stress, i, j = zigzag([0, 0, 0, 0])
    stress[2] = np.diag([1e6, 0, 0])
    assert find_force_chains(pos, stress, i, j).count == 0


def test_fewer_than_three_particles_is_no_chain(arrangements):
    assert chains_of(arrangements.column(2)).count == 0
    assert math.isnan(chains_of(arrangements.column(2)).mean_length)
    assert chains_of(arrangements.column(3)).lengths.tolist() == [3]


def test_threshold_rules():
    assert highly_stressed([1.0, 2.0, 3.0]).tolist() == [False, True, True]
    assert highly_stressed([2.0, 2.0]).tolist() == [True, True]  # equal to the mean counts
    assert highly_stressed([-1.0, -1.0]).tolist() == [False, False]  # tension is never a chain
    with pytest.raises(ValueError, match="alpha must lie in"):
        find_force_chains(*zigzag([0, 0]), alpha=2.0)


def test_strong_network_fraction():
    """Normal forces 1, 2, 3, 6 N (mean 3): strong = {6 N} (strictly above), fraction 1/4, load 1/2."""
    pos = np.array([[0, 0, 0], [0, 0, 2 * R], [0, 0, 4 * R], [0, 0, 6 * R], [0, 0, 8 * R]], float)
    i, j = np.array([0, 1, 2, 3]), np.array([1, 2, 3, 4])
    force = -np.array([1.0, 2.0, 3.0, 6.0])[:, None] * [0, 0, 1]
    force[0] += [0.5, 0, 0]  # a tangential part does not enter |f_n|
    sn = strong_network(pos, i, j, force)
    assert sn.normal_force == pytest.approx([1, 2, 3, 6], rel=1e-14)
    assert sn.strong.tolist() == [False, False, False, True]
    assert (sn.fraction, sn.load_fraction) == pytest.approx((0.25, 0.5), rel=1e-14)
