"""Coordination numbers on a hand-drawn contact graph."""

import numpy as np
import pytest

from dem.analysis.coordination import (
    cluster_coordination,
    contact_counts,
    coordination_number,
    mechanical_coordination_number,
    unique_pairs,
)

# 6 particles: triangle 0-1-2, tail 2-3-5, particle 4 free.  Counts 2, 2, 3, 2, 0, 1.
I = np.array([0, 1, 0, 2, 3])
J = np.array([1, 2, 2, 3, 5])


def test_counts_and_z_by_hand():
    """Z = 10/6; Z_m = (10 - 1) / (6 - 1 - 1) = 2.25 (N_0 = 1, N_1 = 1)."""
    assert contact_counts(6, I, J).tolist() == [2, 2, 3, 2, 0, 1]
    assert coordination_number(6, I, J) == pytest.approx(10 / 6, rel=1e-15)
    assert mechanical_coordination_number(6, I, J) == pytest.approx(2.25, rel=1e-15)


def test_wall_contacts_add_one_each():
    """Walls touch 4 once and 5 twice: counts 4 -> 1, 5 -> 3; Z = 13/6, Z_m = 12/5."""
    walls = [4, 5, 5]
    assert contact_counts(6, I, J, walls).tolist() == [2, 2, 3, 2, 1, 3]
    assert coordination_number(6, I, J, walls) == pytest.approx(13 / 6, rel=1e-15)
    assert mechanical_coordination_number(6, I, J, walls) == pytest.approx(2.4, rel=1e-15)


def test_intra_cluster_pairs_are_dropped_and_cluster_level_z():
    """Clusters {0,1,2}, {3,4}, {5}: only 2-3 and 3-5 stay (Z = 4/6); cluster graph 0-1-2 gives
    neighbours [1, 2, 1], also with a second 0-1 contact (1-3) that must not count twice."""
    cid = [0, 0, 0, 1, 1, 2]
    assert contact_counts(6, I, J, cluster_id=cid).tolist() == [0, 0, 1, 2, 0, 1]
    assert coordination_number(6, I, J, cluster_id=cid) == pytest.approx(4 / 6, rel=1e-15)
    cc = cluster_coordination(cid, np.r_[I, 1], np.r_[J, 3])
    assert cc.clusters.tolist() == [0, 1, 2] and cc.neighbours.tolist() == [1, 2, 1]
    assert cc.mean == pytest.approx(4 / 3, rel=1e-15)


def test_all_rattlers_give_nan_and_union_of_contacts_and_bonds():
    assert np.isnan(mechanical_coordination_number(4, [0], [1]))
    i, j = unique_pairs(([0, 2], [1, 1]), ([1, 3], [0, 4]))
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1), (1, 2), (3, 4)]


def test_sum_of_counts_on_random_graph():
    """Property: sum c = 2 N_c + N_wall on a random graph of 200 particles."""
    rng = np.random.default_rng(0)
    i, j = rng.integers(0, 200, 500), rng.integers(0, 200, 500)
    keep = i != j
    walls = rng.integers(0, 200, 37)
    c = contact_counts(200, i[keep], j[keep], walls)
    assert c.sum() == 2 * keep.sum() + 37


def test_argument_checks():
    with pytest.raises(ValueError, match="pair indices must lie in"):
        contact_counts(3, [0], [3])
    with pytest.raises(ValueError, match="i != j"):
        contact_counts(3, [1], [1])
    with pytest.raises(ValueError, match="cluster_id must have n_particles=6"):
        contact_counts(6, I, J, cluster_id=[0, 1])
