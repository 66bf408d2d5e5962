"""dem.press.vtk_export: the .vtu files read back with meshio (no engine runs)."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from dem.press.dataset import load_press_run
from dem.press.vtk_export import POINT_FIELDS, write_vtk

from .synthetic_run import SNAPSHOTS, write_synthetic_run


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("vtk")
    write_synthetic_run(root / "run.nc", root / "work")
    _, snaps = load_press_run(root / "run.nc")
    return snaps, write_vtk(root / "run.nc", root / "vtk"), root


def test_files_written(exported):
    _, paths, root = exported
    names = {p.name for p in paths}
    expected = {f"snapshot_{n}_{k}.vtu" for n in SNAPSHOTS for k in ("particles", "contacts", "bonds")}
    assert names == expected - {"snapshot_peak_bonds.vtu"}  # peak has no bonds: no file
    assert all(p.read_bytes().startswith(b"<?xml") and b'type="UnstructuredGrid"' in p.read_bytes()[:300]
               for p in paths)  # fmt: skip


@pytest.mark.parametrize("name", list(SNAPSHOTS))
def test_particles_round_trip(exported, name):
    snaps, _, root = exported
    snap = snaps[name]
    m = meshio.read(root / "vtk" / f"snapshot_{name}_particles.vtu")
    n = snap.sizes["particle"]
    np.testing.assert_array_equal(m.points, snap["position"].values)
    assert [c.type for c in m.cells] == ["vertex"] and len(m.cells[0].data) == n
    np.testing.assert_array_equal(m.cells[0].data[:, 0], np.arange(n))
    assert set(m.point_data) == set(POINT_FIELDS)
    for key in POINT_FIELDS:
        np.testing.assert_array_equal(m.point_data[key], snap[key].values, err_msg=key)


@pytest.mark.parametrize("name", list(SNAPSHOTS))
def test_contacts_round_trip(exported, name):
    snaps, _, root = exported
    snap = snaps[name]
    m = meshio.read(root / "vtk" / f"snapshot_{name}_contacts.vtu")
    ci, cj, f = snap["contact_i"].values, snap["contact_j"].values, snap["contact_force"].values
    assert [c.type for c in m.cells] == ["line"]
    np.testing.assert_array_equal(m.cells[0].data, np.column_stack([ci, cj]))
    np.testing.assert_array_equal(m.points, snap["position"].values)
    np.testing.assert_allclose(m.cell_data["force"][0], f)
    np.testing.assert_allclose(m.cell_data["force_magnitude"][0], np.linalg.norm(f, axis=1))
    x = snap["position"].values
    n = (x[ci] - x[cj]) / np.linalg.norm(x[ci] - x[cj], axis=1)[:, None]
    fn = m.cell_data["normal_force"][0]
    np.testing.assert_allclose(fn, np.einsum("ka,ka->k", f, n))
    assert np.all(fn > 0)  # the synthetic forces push i off j: compressive


def test_bonds_round_trip(exported):
    snaps, _, root = exported
    snap = snaps["filled"]
    m = meshio.read(root / "vtk" / "snapshot_filled_bonds.vtu")
    bi, bj = snap["bond_i"].values, snap["bond_j"].values
    assert len(bi) > 0
    np.testing.assert_array_equal(m.cells[0].data, np.column_stack([bi, bj]))
    x = snap["position"].values
    np.testing.assert_allclose(m.cell_data["length"][0], np.linalg.norm(x[bi] - x[bj], axis=1))


def test_rerun_overwrites_and_removes_a_stale_empty_network(exported):
    _, _, root = exported
    stale = root / "vtk" / "snapshot_peak_bonds.vtu"
    stale.write_text("stale")
    (root / "vtk" / "snapshot_peak_particles.vtu").write_text("stale")
    write_vtk(root / "run.nc", root / "vtk")
    assert not stale.exists()
    assert meshio.read(root / "vtk" / "snapshot_peak_particles.vtu").points.shape[1] == 3
    assert not [p for p in (root / "vtk").iterdir() if p.name.startswith(".")]
