"""The finding statistics (calibration.studies.statistics) on constructed inputs whose answer is
known (issue #7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from calibration.studies import statistics as st


def _random_unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def _network(normals, forces):
    """Pairs (2k, 2k+1) at +- normal / 2, with compressive force on i along -n of magnitude f."""
    k = len(normals)
    x = np.zeros((2 * k, 3))
    x[0::2] = -0.5 * normals
    x[1::2] = 0.5 * normals
    i, j = np.arange(0, 2 * k, 2), np.arange(1, 2 * k, 2)
    return x, i, j, -forces[:, None] * normals


def test_fabric_aligned_chains_give_one_and_random_a_third():
    rng = np.random.default_rng(0)
    n = 4000
    z = np.tile([0.0, 0.0, 1.0], (n, 1))
    assert st.strong_fabric_zz(*_network(z, rng.uniform(1, 2, n))) == pytest.approx(1.0)
    assert st.strong_fabric_zz(*_network(_random_unit(rng, n), rng.uniform(1, 2, n))) == pytest.approx(
        1 / 3, abs=0.02
    )


def test_fabric_counts_only_the_strong_contacts():
    """Strong contacts along z, weak ones along x: the strong network is aligned (1), the mean
    over all contacts would be 1/2."""
    n = 100
    normals = np.vstack([np.tile([0.0, 0.0, 1.0], (n, 1)), np.tile([1.0, 0.0, 0.0], (n, 1))])
    forces = np.concatenate([np.full(n, 10.0), np.full(n, 1.0)])
    assert st.strong_fabric_zz(*_network(normals, forces)) == pytest.approx(1.0)
    assert st.strong_fabric_zz(*_network(normals, forces), axis=(1, 0, 0)) == pytest.approx(0.0)


def test_time_at_broken_fraction_on_a_constructed_log():
    times = np.arange(1, 101) * 1e-3  # one break a ms, 100 bonds
    assert st.time_at_broken_fraction(times, 100, 0.1) == pytest.approx(10e-3)
    assert st.time_at_broken_fraction(times, 200, 0.1) == pytest.approx(20e-3)
    # breaks before the start do not count; 10 % of 50 bonds intact then
    assert st.time_at_broken_fraction(times, 50, 0.1, start=0.0305) == pytest.approx(35e-3)
    assert math.isnan(st.time_at_broken_fraction(times[:5], 100, 0.1))  # censored
    assert math.isnan(st.time_at_broken_fraction([], 0, 0.1))
    with pytest.raises(ValueError):
        st.time_at_broken_fraction(times, 100, 0.0)


def test_stage_detection_on_a_constructed_curve():
    """A piecewise loading: no load until 0.3, bonds break between 0.3 and 0.7, elastic-plastic
    to 1.0: the detected boundaries (dem.analysis.compaction_stages) as fractions."""
    from dem.analysis.compaction_stages import compaction_stages

    t = np.linspace(0.0, 1.0, 401)
    p = np.where(t < 0.3, 0.0, (t - 0.3) * 1e5)  # 2 % of the peak reached at t = 0.314
    bonds = np.where(t < 0.3, 1000.0, np.where(t < 0.7, 1000 - (t - 0.3) / 0.4 * 800, 200.0))
    sg = compaction_stages(t, p, intact_bonds=bonds, smoothing_window=5)
    fr = st.stage_fractions(0.0, sg.rearrangement_end_time, sg.breakage_end_time, sg.loading_end_time)
    assert fr["b1"] == pytest.approx(0.314, abs=0.01)
    assert fr["b2"] == pytest.approx(0.7, abs=0.02)
    assert fr["ordered"]
    assert not st.stage_fractions(0.0, 0.3, 1.0, 1.0)["ordered"]  # breakage to the peak: two stages


def _arches(h_pos, h_neg, radius=1.0, n=200, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    z = np.linspace(-radius, radius, n)
    pts = [
        np.column_stack([h * (1 - z**2 / radius**2) + noise * rng.normal(size=n), z]) for h in (h_pos, h_neg)
    ]
    return np.vstack(pts)


def test_arch_fit_recovers_symmetric_arches_and_their_curvature():
    pts = _arches(0.3, -0.3, noise=0.01)
    a = st.arch_fit(pts, np.ones(len(pts)), 1.0)
    assert a["h_pos"] == pytest.approx(0.3, abs=0.01)
    assert a["h_neg"] == pytest.approx(-0.3, abs=0.01)
    assert a["curvature"] == pytest.approx(0.6, abs=0.03)  # 2 h / R^2
    assert a["symmetry"] == pytest.approx(1.0, abs=0.02)
    flatter = st.arch_fit(_arches(0.1, -0.1), np.ones(400), 1.0)
    assert flatter["curvature"] < a["curvature"]


def test_arch_symmetry_of_a_one_sided_network():
    pts = _arches(0.3, -0.3)
    w = np.where(pts[:, 0] > 0, 3.0, 1.0)
    assert st.arch_fit(pts, w, 1.0)["symmetry"] == pytest.approx(0.5, abs=0.02)  # 1 - 2/4


def test_crack_metrics_on_a_central_crack_and_on_uniform_breaks():
    rng = np.random.default_rng(1)
    n = 2000
    z = rng.uniform(-1, 1, n)
    line = np.column_stack([rng.normal(0, 0.02, n), z])
    times = np.abs(z)  # the crack starts at the centre and runs to the plates
    c = st.crack_metrics(line, times, 1.0)
    assert c["first_distance"] < 0.1
    assert c["alignment"] == pytest.approx(1.0, abs=0.01)
    r, phi = np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    disc = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    u = st.crack_metrics(disc, rng.uniform(0, 1, n), 1.0)
    assert u["first_distance"] == pytest.approx(math.sqrt(0.5), abs=0.08)
    assert u["alignment"] == pytest.approx(0.0, abs=0.05)
    assert u["band_expected"] == pytest.approx(np.mean(np.abs(disc[:, 0]) < 0.2), abs=0.03)


def test_trend_test_on_separated_and_identical_samples():
    sep = [[10.0, 10.5, 11.0], [7.0, 7.5, 8.0], [4.0, 4.5, 5.0], [1.0, 1.5, 2.0]]
    jt = st.jonckheere_terpstra(sep)
    assert jt["J"] == 54 == jt["J_mean"] * 2  # every pair in order: the largest J
    assert jt["p"] < 1e-3  # 12! / (3!)^4 = 369600 arrangements: sampled
    rev = st.jonckheere_terpstra(sep[::-1])
    assert rev["p"] > 0.99
    same = st.jonckheere_terpstra([[1.0, 1.0, 1.0]] * 4)
    assert same["p"] == pytest.approx(1.0)
    rng = np.random.default_rng(3)
    null = [st.jonckheere_terpstra(rng.normal(size=(4, 2)).tolist())["p"] for _ in range(20)]
    assert 0.2 < np.mean(null) < 0.8  # p uniform under the null
    exact = st.jonckheere_terpstra([[3.0], [2.0], [1.0]])  # 3! orders, one with J = 3
    assert exact["p"] == pytest.approx(1 / 6)


def _exact_groups(means, sd, n, seed=3):
    """Groups of ``n`` values whose sample means and SDs (ddof 1) are exactly ``means``, ``sd``."""
    z = np.random.default_rng(seed).normal(size=(len(means), n))
    z = (z - z.mean(1, keepdims=True)) / z.std(1, ddof=1, keepdims=True)
    return [m + sd * row for m, row in zip(means, z, strict=True)]


def test_trend_power_is_alpha_without_a_trend_and_matches_the_two_group_theory():
    # no trend: the rejection rate is the test's size (binomial sd 0.0034 at 4000 draws)
    flat = _exact_groups([1.0, 1.0, 1.0, 1.0], 0.2, 5)
    assert st.jt_power(flat, 6, n_sim=4000) == pytest.approx(0.05, abs=0.015)
    # two groups: JT is the Mann-Whitney test, whose power against a normal shift d (in sds)
    # is Phi(sqrt(3/pi) d sqrt(n/2) - z_alpha) (Pitman efficiency 3/pi): 0.69 at d 1, n 10
    two = _exact_groups([1.0, 0.8], 0.2, 5)
    theory = float(st.stats.norm.cdf(math.sqrt(3 / math.pi) * math.sqrt(10 / 2) - st.stats.norm.isf(0.05)))
    assert st.jt_power(two, 10, n_sim=4000) == pytest.approx(theory, abs=0.04)
    # more seeds, more power; a trend against the order never reaches it
    four = _exact_groups([1.0, 0.9, 0.8, 0.7], 0.2, 5)
    n80 = st.seeds_for_power(four, 0.8)
    assert n80 is not None and st.jt_power(four, n80) >= 0.8 > st.jt_power(four, n80 - 1)
    assert st.seeds_for_power(four[::-1], 0.8, n_max=30) is None


def test_pairwise_holm_on_separated_and_identical_samples():
    rows = st.pairwise_one_sided([[10, 10.5, 11], [7, 7.5, 8], [4, 4.5, 5]], ["a", "b", "c"])
    assert all(r["p_holm"] < 0.01 and r["difference"] == pytest.approx(3.0) for r in rows)
    flat = st.pairwise_one_sided([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]], ["a", "b"])
    assert flat[0]["p"] == pytest.approx(0.5)
    assert st.holm([0.01, 0.04, 0.03]).tolist() == pytest.approx([0.03, 0.06, 0.06])


def test_equivalence_at_its_margin():
    """Two groups whose means differ by exactly the margin are not equivalent (p = 0.5 with
    symmetric samples); identical tight groups are; a difference well inside the margin with
    tight samples is."""
    base = np.array([9.9, 10.0, 10.1])
    pooled_margin = 0.2
    # means 10 and 12: pooled mean 11, margin 2.2 -> difference 2 inside; 10 and 12.5: margin 2.25 < 2.5
    inside = st.tost_equivalence([base, base + 2.0], ["a", "b"], pooled_margin)
    assert inside["margin"] == pytest.approx(2.2)
    outside = st.tost_equivalence([base, base + 2.5], ["a", "b"], pooled_margin)
    assert not outside["equivalent"] and outside["p"] > 0.5
    d = 2.0 * pooled_margin * 10.0 / (2.0 - pooled_margin)  # difference equal to the margin
    at = st.tost_equivalence([base, base + d], ["a", "b"], pooled_margin)
    assert at["margin"] == pytest.approx(d)
    assert at["p"] == pytest.approx(0.5, abs=1e-9) and not at["equivalent"]
    same = st.tost_equivalence([base, base, base, base], list("abcd"), pooled_margin)
    assert same["equivalent"] and same["p"] < 1e-4
    single = st.tost_equivalence([[1.0], [1.0]], ["a", "b"], 0.2)
    assert math.isnan(single["p"]) and not single["equivalent"] and single["too_few"] == ["a", "b"]
    # one group of one run among replicated ones: its pairs untested, the others still are
    part = st.tost_equivalence([base, base, [10.0]], list("abc"), pooled_margin)
    assert part["too_few"] == ["c"] and math.isnan(part["p"]) and not part["equivalent"]
    assert part["max_abs_difference"] == pytest.approx(0.0)
    assert same["too_few"] == []


def test_mean_interval():
    m, lo, hi = st.mean_interval([1.0, 2.0, 3.0, np.nan])
    assert m == 2.0 and lo == pytest.approx(2 - 4.302653 / math.sqrt(3)) and hi > 3
    assert math.isnan(st.mean_interval([1.0])[1])
