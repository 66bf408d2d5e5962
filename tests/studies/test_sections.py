"""Mid-plane sections of a tablet (calibration/studies/sections.py): which particles the plane
cuts, their cut circles, the links kept, and the ragged storage round trip."""

import numpy as np
import pytest
import xarray as xr

from calibration.studies.sections import pack_sections, section, thin_indices, unpack_section


def _state():
    r = 1e-5
    pos = np.array([[0.0, 0.0, 0.0], [0.5 * r, 2 * r, 0.0], [1.5 * r, 4 * r, 0.0], [-0.9 * r, 0.0, 2 * r]])
    radii = np.full(4, r)
    species = np.array([0, 1, 0, 1])
    # links: 0-1 contact, 1-2 contact (2 is not cut), 0-3 bond, 2-3 contact
    i, j = np.array([0, 1, 0, 2]), np.array([1, 2, 3, 3])
    fn = np.array([2.0, 4.0, -1.0, 3.0])
    bond = np.array([0, 0, 1, 0])
    return pos, radii, species, i, j, fn, bond


def test_the_plane_cuts_particles_within_one_radius_and_keeps_links_between_cut_particles():
    pos, radii, species, i, j, fn, bond = _state()
    s = section(pos, radii, species, i, j, fn, bond, time=1.5, record=7)
    r = radii[0]
    # particle 2 (x = 1.5 r) is not cut; the cut circle of a sphere at x has radius sqrt(r^2 - x^2)
    np.testing.assert_allclose(s["radius"], [r, np.sqrt(0.75) * r, np.sqrt(1 - 0.81) * r], rtol=1e-12)
    np.testing.assert_array_equal(s["species"], [0, 1, 1])
    np.testing.assert_allclose(s["yz"], pos[[0, 1, 3]][:, 1:3])
    # links 0-1 and 0-3 survive, renumbered within the section (3 -> 2); 1-2 and 2-3 do not
    np.testing.assert_array_equal(s["a"], [0, 0])
    np.testing.assert_array_equal(s["b"], [1, 2])
    np.testing.assert_array_equal(s["bond"], [0, 1])
    np.testing.assert_allclose(s["force"], [2.0, -1.0])
    # the strong-network threshold is the mean |force| over every link of the tablet
    assert s["mean_force"] == pytest.approx(np.mean(np.abs(fn)))
    assert (s["time"], s["record"]) == (1.5, 7)


def test_sections_round_trip_through_netcdf(tmp_path):
    pos, radii, species, i, j, fn, bond = _state()
    a = section(pos, radii, species, i, j, fn, bond, 0.0, 0)
    pos2 = pos.copy()
    pos2[:, 0] = 0.0  # now every particle is cut
    b = section(pos2, radii, species, i, j, fn, bond, 1.0, 5)
    ds = xr.Dataset(pack_sections([a, b]), coords={"disc_axis": ["y", "z"]})
    ds.to_netcdf(tmp_path / "s.nc")
    with xr.open_dataset(tmp_path / "s.nc") as back:
        for k, want in enumerate((a, b)):
            got = unpack_section(back, k)
            assert got["time"] == want["time"] and got["record"] == want["record"]
            for key in ("yz", "radius", "species", "a", "b", "bond", "force"):
                np.testing.assert_array_equal(got[key], want[key], err_msg=key)
        assert back["section_particles"].values.tolist() == [3, 4]
        assert back["section_links"].values.tolist() == [2, 4]
        assert all("units" in back[v].attrs for v in back.data_vars)


@pytest.mark.parametrize("n, k", [(0, 5), (3, 5), (5, 5), (100, 24), (7, 2), (9, 1), (9, 0)])
def test_thin_indices_are_at_most_k_evenly_spaced_with_the_first_and_last(n, k):
    idx = thin_indices(n, k)
    assert idx.size == min(n, k) or (k >= 2 and idx.size <= k)
    assert np.all(np.diff(idx) > 0) and (idx.size == 0 or (idx[0] >= 0 and idx[-1] < n))
    if n and k:
        assert idx[-1] == n - 1  # the peak is always kept
        if k >= 2:
            assert idx[0] == 0
    if n > k >= 2:
        gaps = np.diff(idx)
        assert gaps.max() - gaps.min() <= 1  # evenly spaced
