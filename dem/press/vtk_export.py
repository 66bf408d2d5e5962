"""The snapshots of a press run as VTK unstructured grids (``.vtu``, written by meshio), for
ParaView.  Per snapshot ``<name>``:

* ``snapshot_<name>_particles.vtu``: one VTK vertex per particle at its centre [m], point data
  radius [m], species, cluster, velocity [m s-1], sigma_1 [Pa] (most compressive principal
  Love-Weber stress, compression > 0), sigma_1_direction [1], compressive_force [N],
  in_force_chain (0/1); render with a Glyph filter (sphere, scale by radius, factor 2);
* ``snapshot_<name>_contacts.vtu``: one line per particle-particle contact between the two
  centres (points = all particle centres, so point k is particle k), cell data force [N] (on
  particle i), force_magnitude [N] and normal_force [N] (F_i . (x_i - x_j) / |x_i - x_j|,
  compression > 0);
* ``snapshot_<name>_bonds.vtu``: one line per intact bond, cell data length [m].

A network with no contacts or no bonds writes no file (meshio cannot read an empty cell block
back) and removes that file if an earlier export left one.  Files are written under a temporary
name and renamed; reruns overwrite.
"""

from __future__ import annotations

import os
from pathlib import Path

import meshio
import numpy as np

from .dataset import load_press_run

__all__ = ["write_vtk", "POINT_FIELDS"]

POINT_FIELDS = ("radius", "species", "cluster", "velocity", "sigma_1", "sigma_1_direction",
                "compressive_force", "in_force_chain")  # fmt: skip


def _write(mesh: meshio.Mesh, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        mesh.write(tmp, file_format="vtu")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _lines(points, i, j) -> tuple[np.ndarray, np.ndarray]:
    """Connectivity ``(m, 2)`` and the unit vectors (x_i - x_j) / |x_i - x_j| ``(m, 3)``."""
    conn = np.column_stack([np.asarray(i, np.int64), np.asarray(j, np.int64)])
    d = points[conn[:, 0]] - points[conn[:, 1]]
    return conn, d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]


def snapshot_meshes(snap) -> dict[str, meshio.Mesh]:
    """``{"particles": mesh, "contacts": mesh, "bonds": mesh}`` of one snapshot dataset (an
    empty network is left out)."""
    pts = np.ascontiguousarray(snap["position"].values, dtype=float)
    n = len(pts)
    data = {k: np.ascontiguousarray(snap[k].values) for k in POINT_FIELDS if k in snap}
    vertices = np.arange(n, dtype=np.int64)[:, None]
    out = {"particles": meshio.Mesh(pts, [("vertex", vertices)], point_data=data)}
    if "contact_i" in snap and snap.sizes.get("contact", 0):
        conn, unit = _lines(pts, snap["contact_i"].values, snap["contact_j"].values)
        f = np.ascontiguousarray(snap["contact_force"].values, dtype=float)
        out["contacts"] = meshio.Mesh(pts, [("line", conn)], cell_data={
            "force": [f], "force_magnitude": [np.linalg.norm(f, axis=1)],
            "normal_force": [np.einsum("ka,ka->k", f, unit)]})  # fmt: skip
    if "bond_i" in snap and snap.sizes.get("bond", 0):
        conn, _ = _lines(pts, snap["bond_i"].values, snap["bond_j"].values)
        length = np.linalg.norm(pts[conn[:, 0]] - pts[conn[:, 1]], axis=1)
        out["bonds"] = meshio.Mesh(pts, [("line", conn)], cell_data={"length": [length]})
    return out


def write_vtk(path_or_dataset, out_dir, snapshots: dict | None = None) -> list[Path]:
    """Write the ``.vtu`` files of every snapshot of a press run (see the module docstring)
    into ``out_dir``; returns the paths written.  ``path_or_dataset``: a run file or its
    dataset (``snapshots`` ``{name: Dataset}``, default those of the file it came from)."""
    _, snaps = load_press_run(path_or_dataset, snapshots)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, snap in snaps.items():
        meshes = snapshot_meshes(snap)
        for kind in ("particles", "contacts", "bonds"):
            path = out / f"snapshot_{name}_{kind}.vtu"
            if kind in meshes:
                paths.append(_write(meshes[kind], path))
            else:  # an empty network now: no stale file from an earlier run
                path.unlink(missing_ok=True)
    return paths
