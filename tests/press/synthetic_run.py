"""A small synthetic press run file with the layout of a real one (written by
``dem.press.dataset.press_dataset`` / ``write_press_run``), for the figure, VTK and inspect tests:
three tablets (main and two branches), 40 records over the six stages but hardness, a warning,
two parameters and three snapshots (``filled``, ``peak``, ``broken``, the last turned with its
axis along x; ``peak`` has no bonds)."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from dem.press.dataset import press_dataset, write_press_run
from dem.press.records import STAGES

RADIUS = 1e-4  # [m]
DIAMETER = 2e-3  # die [m]
AREA = math.pi * DIAMETER**2 / 4  # [m2]
WARNING = "compaction: inertial number up to 2.00e-02 > 0.001: not quasi-static (synthetic)"
RESULTS = {  # per tablet: max pressure [Pa], hardness [N], tensile strength [Pa], min thickness [m]
    "main": (2.0e6, 1.234, 0.9e6, 4.0e-4),
    "branch 500000 Pa": (5.0e5, 0.4321, 0.3e6, 5.0e-4),
    "branch 1e+06 Pa": (1.0e6, 0.8765, 0.6e6, 4.5e-4),
}
PAIRS = ("a-a", "a-b", "b-b")


def _rows() -> list[dict]:
    stages = ["fill"] * 5 + ["compaction"] * 20 + ["unloading"] * 4 + ["ejection"] * 8 + ["rest"] * 3
    rows = []
    solid = 0.3 * AREA * 8e-4  # [m3]: solid fraction 0.3 at a gap of 0.8 mm
    for k, stage in enumerate(stages):
        s = STAGES.index(stage)
        c = k - 5  # compaction index
        gap = 1.2e-3 if stage == "fill" else max(1.2e-3 - 4e-5 * max(c, 0), 4e-4)
        p = 0.0
        if stage == "compaction" and c >= 3:
            p = 2.0e6 * math.expm1(0.3 * (c - 3)) / math.expm1(0.3 * 16)
        elif stage == "unloading":
            p = 2.0e6 * (1 - (k - 24) / 4)
        vol = AREA * gap
        bonds = max(300 - 15 * max(c, 0), 0)
        row = {"time": 1e-4 * (k + 1), "stage": s, "upper_punch_force": p * AREA,
               "lower_punch_force": 0.9 * p * AREA, "upper_punch_pressure": p,
               "lower_punch_pressure": 0.9 * p, "die_axial_force": -0.1 * p * AREA,
               "die_radial_force": 0.3 * p * AREA, "upper_punch_z": gap, "lower_punch_z": 0.0,
               "thickness": gap, "tablet_volume": vol, "solid_fraction": solid / vol,
               "n_contacts": 100 + 5 * k, "coordination_number": 2.0 + 0.05 * k,
               "mechanical_coordination_number": 3.0 + 0.05 * k, "intact_bonds": bonds}  # fmt: skip
        for j, pair in enumerate(PAIRS):
            row[f"intact_bonds_{pair}"] = bonds // 3 + (bonds % 3 if j == 0 else 0)
        row.update(kinetic_energy=1e-9, inertial_number=math.nan if p == 0 else 1e-4,
                   force_chains=3 + k % 5, force_chain_mean_length=4.0, force_chain_mean_extent=4e-4,
                   force_chain_orientation=0.3, fraction_in_force_chains=0.1 + 0.002 * k)  # fmt: skip
        rows.append(row)
    return rows


def _result(name: str, n_curve: int) -> dict:
    p, h, ts, hmin = RESULTS[name]
    d = 1e-6 * np.arange(1, n_curve + 1)
    f = h * np.sin(np.pi * np.arange(1, n_curve + 1) / (n_curve + 1))
    return {"max_pressure": p, "min_thickness": hmin, "release_thickness": 1.1 * hmin,
            "in_die_elastic_recovery": 0.1, "ejection_force": 0.05, "tablet_thickness": 1.15 * hmin,
            "tablet_band_thickness": 1.15 * hmin, "tablet_diameter": 1.01 * DIAMETER,
            "out_of_die_elastic_recovery": 0.15, "radial_elastic_recovery": 0.01, "hardness": h,
            "tensile_strength": ts, "peak_displacement": float(d[int(np.argmax(f))]),
            "hardness_curve": {"displacement": d.tolist(), "force": f.tolist(),
                               "intact_bonds": np.zeros(n_curve).tolist()}}  # fmt: skip


def snapshot_dataset(n_side: int = 5, turned: bool = False, bonds: bool = True, seed: int = 0) -> xr.Dataset:
    """Particles on a simple cubic lattice of spacing 2 r (n_side^2 x 3 layers), clipped to a
    cylinder; contacts between lattice neighbours; the layout of ``dem.press.snapshots.snapshot``."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) - (n_side - 1) / 2) * 2 * RADIUS
    x, y, z = np.meshgrid(g, g, RADIUS + 2 * RADIUS * np.arange(3), indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    pos = pos[np.hypot(pos[:, 0], pos[:, 1]) <= g.max() + 1e-12]
    if turned:  # the hardness test's turn: z -> x
        pos = pos[:, [2, 1, 0]] * [1, 1, -1]
    n = len(pos)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    ci, cj = np.nonzero(np.triu(np.abs(d - 2 * RADIUS) < 1e-9))
    force = (pos[ci] - pos[cj]) / (2 * RADIUS) * rng.uniform(0.01, 1.0, len(ci))[:, None]  # pushes i off j
    bi, bj = (ci[::3], cj[::3]) if bonds else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    return xr.Dataset(
        {"position": (("particle", "xyz"), pos, {"units": "m"}),
         "radius": (("particle",), np.full(n, RADIUS), {"units": "m"}),
         "species": (("particle",), np.arange(n) % 2, {"units": "1"}),
         "cluster": (("particle",), np.arange(n) // 4, {"units": "1"}),
         "velocity": (("particle", "xyz"), rng.normal(0, 1e-3, (n, 3)), {"units": "m s-1"}),
         "sigma_1": (("particle",), rng.uniform(0, 2e6, n), {"units": "Pa"}),
         "sigma_1_direction": (("particle", "xyz"), np.tile([0.0, 0.0, 1.0], (n, 1)), {"units": "1"}),
         "compressive_force": (("particle",), rng.uniform(0, 1, n), {"units": "N"}),
         "in_force_chain": (("particle",), (np.arange(n) % 3 == 0).astype(np.int8), {"units": "1"}),
         "contact_i": (("contact",), ci.astype(np.int64), {"units": "1"}),
         "contact_j": (("contact",), cj.astype(np.int64), {"units": "1"}),
         "contact_force": (("contact", "xyz"), force, {"units": "N", "long_name": "force on i"}),
         "bond_i": (("bond",), bi.astype(np.int64), {"units": "1"}),
         "bond_j": (("bond",), bj.astype(np.int64), {"units": "1"})},
        attrs={"time": 1e-3, "step": 2000, "force_chains": 4, "force_chain_mean_length": 3.0,
               "fraction_in_force_chains": 1 / 3},
    )  # fmt: skip


SNAPSHOTS = {"filled": {}, "peak": {"bonds": False}, "broken": {"turned": True}}


def write_synthetic_run(path, work) -> None:
    """Write the synthetic press run to ``path`` (snapshot files staged in folder ``work``)."""
    progress = {"rows": _rows(), "results": _result("main", 12), "warnings": [WARNING],
                "branches": {"500000": _result("branch 500000 Pa", 9),
                             "1e+06": _result("branch 1e+06 Pa", 12)}}  # fmt: skip
    ds = press_dataset(progress, {"shear_modulus": (1e7, "Pa"), "compaction_speed": (0.05, "m s-1")},
                       {"seed": 7})  # fmt: skip
    work.mkdir(parents=True, exist_ok=True)
    for k, (name, kw) in enumerate(SNAPSHOTS.items()):
        snap = snapshot_dataset(seed=k, **kw)
        snap.attrs["time"] = 1e-3 * (k + 1)
        snap.to_netcdf(work / f"snapshot_{name}.nc")
    write_press_run(path, ds, work)
