"""Checkpoints of a :class:`~dem.simulation.Simulation` as netCDF: the full state, contact
history (the state columns of every active pair and wall contact) and the records.

A checkpoint is written to a temporary name and renamed, so an interrupted write leaves any
previous checkpoint intact; loading one and running on is bitwise equal to never stopping.
"""

from __future__ import annotations

import json
import os

import numba
import numpy as np

from . import serialize
from .contact_laws import H_ACTIVE, N_STATE


def setup_dict(sim) -> dict:
    """Everything needed to rebuild ``sim`` besides its arrays (JSON-safe)."""
    return {
        "materials": [serialize.material_to_dict(m) for m in sim.materials],
        "walls": [serialize.wall_to_dict(w) for w in sim.walls],
        "pair_overrides": serialize.overrides_to_list(sim.pair_overrides),
        "time_step": sim.dt,
        "gravity": sim.gravity.tolist(),
        "normal_model": sim.normal_model,
        "rolling_model": sim.rolling_model,
        "skin": sim.skin,
        "threads": sim.threads,
        "max_overlap_fraction": sim.max_overlap_fraction,
        "check_interval": sim.check_interval,
        "max_stability_number": sim.max_stability_number,
        "body_shapes": [{"offsets": sh.offsets.tolist(), "radii": sh.radii.tolist()}
                        for sh in sim.bodies.shapes],
    }


def save(sim, path, attrs: dict | None = None) -> None:
    """Write ``sim`` to ``path`` (atomic); ``attrs`` become extra global attributes."""
    import xarray as xr

    ci, cj, ch = sim.nl.active_contacts()
    ds = xr.Dataset(
        {
            "position": (("particle", "xyz"), sim.positions, {"units": "m"}),
            "velocity": (("particle", "xyz"), sim.velocities, {"units": "m s-1"}),
            "angular_velocity": (("particle", "xyz"), sim.angular_velocities, {"units": "rad s-1"}),
            "force": (("particle", "xyz"), sim.force, {"units": "N"}),
            "torque": (("particle", "xyz"), sim.torque, {"units": "N m"}),
            "external_force": (("particle", "xyz"), sim.external_force, {"units": "N"}),
            "radius": (("particle",), sim.radii, {"units": "m"}),
            "species": (("particle",), sim.species, {"units": "1"}),
            "contact_i": (("contact",), ci.astype(np.int64), {"units": "1"}),
            "contact_j": (("contact",), cj.astype(np.int64), {"units": "1"}),
            "contact_history": (("contact", "history"), ch[:, :N_STATE], {"units": "1"}),
            "wall_history": (("wall_contact", "history"), sim.wall_hist[:, :N_STATE], {"units": "1"}),
            "wall_origin": (("wall", "xyz"), sim._packed.origin, {"units": "m"}),
            "wall_velocity": (("wall", "xyz"), sim._packed.velocity, {"units": "m s-1"}),
            "wall_load": (("wall", "load"), sim.wall_load, {"units": "1"}),
            **_bond_variables(sim.bonds),
            **_body_variables(sim.bodies),
        },
        attrs={
            "title": "TabletDEM checkpoint",
            "time": sim.time,
            "step": sim.step,
            "stability_number": sim.stability_number,
            "setup": json.dumps(setup_dict(sim)),
            **(attrs or {}),
        },
    )
    rec = {k: np.asarray(v) for k, v in sim.records.items()}
    records = xr.Dataset(
        {k: (("record", *(f"{k}_{d}" for d in range(1, v.ndim))), v) for k, v in rec.items()}
    )
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        ds.to_netcdf(tmp)
        records.to_netcdf(tmp, mode="a", group="records")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def load(cls, path):
    """Rebuild a simulation of class ``cls`` from :func:`save`."""
    import xarray as xr

    with xr.open_dataset(path) as f:
        ds = f.load()
    setup = json.loads(ds.attrs["setup"])
    materials = [serialize.material_from_dict(m) for m in setup["materials"]]
    walls = [serialize.wall_from_dict(w) for w in setup["walls"]]
    sim = cls(
        ds["position"].values, ds["radius"].values, ds["species"].values, materials,
        walls=walls, pair_overrides=serialize.overrides_from_list(setup["pair_overrides"]),
        time_step=setup["time_step"], gravity=setup["gravity"],
        normal_model=setup["normal_model"], rolling_model=setup["rolling_model"],
        skin=setup["skin"], threads=min(setup["threads"], numba.config.NUMBA_NUM_THREADS),
        velocities=ds["velocity"].values, angular_velocities=ds["angular_velocity"].values,
        max_overlap_fraction=setup["max_overlap_fraction"],
        check_interval=setup["check_interval"],
        max_stability_number=setup["max_stability_number"], check_time_step=False,
        bonds=_bonds_from(ds, len(ds["radius"])), bodies=_bodies_from(ds, setup), _restore=True,
    )  # fmt: skip
    sim.force[:] = ds["force"].values
    sim.torque[:] = ds["torque"].values
    if "external_force" in ds:
        sim.external_force[:] = ds["external_force"].values
    sim.wall_hist[:, :N_STATE] = ds["wall_history"].values
    sim.wall_flag[:] = (sim.wall_hist[:, H_ACTIVE] != 0.0).astype(np.uint8)
    sim._packed.origin[:] = ds["wall_origin"].values
    sim._packed.velocity[:] = ds["wall_velocity"].values
    sim.wall_load[:] = ds["wall_load"].values
    sim.nl.load_contacts(ds["contact_i"].values, ds["contact_j"].values,
                         ds["contact_history"].values, sim.positions, sim.radii)  # fmt: skip
    sim.time = float(ds.attrs["time"])
    sim.step = int(ds.attrs["step"])
    sim.stability_number = float(ds.attrs["stability_number"])
    with xr.open_dataset(path, group="records") as g:
        sim.records = {k: list(g[k].values) for k in g.data_vars}
    return sim


def _bond_variables(bonds) -> dict:
    """The bonds in their storage layout (``dem.bond_model``): index, parameter sets, state rows
    (broken bonds: the break record), intact flags and the last evaluation's output rows."""
    return {
        "bond_i": (("bond",), bonds.i.astype(np.int64), {"units": "1"}),
        "bond_j": (("bond",), bonds.j.astype(np.int64), {"units": "1"}),
        "bond_sets": (("bond_set", "bond_set_param"), bonds.sets, {"units": "1"}),
        "bond_set_index": (("bond",), bonds.set_index, {"units": "1"}),
        "bond_strength": (("bond_strength_row", "bond_strength_col"), bonds.strength, {"units": "Pa"}),
        "bond_state": (("bond", "bond_state_col"), bonds.state, {"units": "1"}),
        "bond_intact": (("bond",), bonds.intact, {"units": "1"}),
        "bond_out": (("bond", "bond_out_col"), bonds.out, {"units": "1"}),
    }


def _bonds_from(ds, n: int):
    from .bond_model import Bonds, make_bonds

    if "bond_i" not in ds:  # written before bonds existed: none
        return None
    i, j = ds["bond_i"].values.astype(np.int64), ds["bond_j"].values.astype(np.int64)
    if "bond_state" not in ds:
        return _bonds_from_table_layout(ds, n, i, j)
    # the gather index from make_bonds (parameter values are placeholders, replaced below); the
    # saved bonds are sorted, so make_bonds keeps their order
    index = make_bonds(i, j, np.ones(n), 1.0, 1.0, 1.0, 1.0, n_particles=n)
    arrays = {name: ds[f"bond_{name}"].values.copy()
              for name in ("sets", "set_index", "strength", "state", "intact", "out")}  # fmt: skip
    return Bonds(index.j, index.i_start, index.j_start, index.j_bond, **arrays)


def _bonds_from_table_layout(ds, n: int, i, j):
    """Bonds of a checkpoint written before the compact layout (a 9-column ``bond_table`` per
    bond, the twisting moment as a vector, a separate break log), converted.  The parameter
    sets come from the table (lambda = R_B / min(r_i, r_j)); the twist becomes the signed scalar
    along the current n, as the old kernel read it.  Resuming follows this engine's arithmetic,
    so it is not bitwise the run the old engine would have continued."""
    from . import bond_model as bm

    t = ds["bond_table"].values
    r = ds["radius"].values
    lam = t[:, bm.B_RADIUS] / np.minimum(r[i], r[j])
    b = bm.make_bonds(i, j, r, t[:, bm.B_SN], t[:, bm.B_ST], t[:, bm.B_SIGMA_C], t[:, bm.B_TAU_C],
                      lam, t[:, bm.B_DAMPING], n_particles=n)  # fmt: skip
    live = ds["bond_intact"].values != 0
    d = ds["position"].values[i] - ds["position"].values[j]
    nrm = d / np.sqrt((d * d).sum(1))[:, None]
    mt = ds["bond_mt"].values
    tmag = np.sqrt((mt * mt).sum(1))
    st = b.state
    st[:, bm.S_FN] = ds["bond_fn"].values
    st[:, bm.S_FS:bm.S_FS + 3] = ds["bond_fs"].values
    st[:, bm.S_MT] = np.where((mt * nrm).sum(1) >= 0.0, tmag, -tmag)
    st[:, bm.S_MB:bm.S_MB + 3] = ds["bond_mb"].values
    dead = ~live
    st[dead] = 0.0
    st[dead, bm.S_BREAK_STEP] = ds["bond_break_step"].values[dead]
    st[dead, bm.S_BREAK_POS:bm.S_BREAK_POS + 3] = ds["bond_break_pos"].values[dead]
    st[dead, bm.S_BREAK_MODE] = ds["bond_break_mode"].values[dead]
    b.intact[:] = live
    return b


_BODY_FIELDS = {  # RigidBodies field: (units, per member)
    "shape_index": ("1", False), "species": ("1", False), "centre": ("m", False),
    "velocity": ("m s-1", False), "quaternion": ("1", False),
    "angular_momentum": ("kg m2 s-1", False), "mass": ("kg", False), "moments": ("kg m2", False),
    "force": ("N", False), "torque": ("N m", False), "member_offset": ("m", True),
    "member_radius": ("m", True), "member_body": ("1", True),
}


def _body_variables(bodies) -> dict:
    if not bodies.n_bodies:
        return {}
    out = {"body_member_start": (("body_start",), bodies.member_start, {"units": "1"})}
    for name, (units, member) in _BODY_FIELDS.items():
        v = getattr(bodies, name)
        dims = ("particle" if member else "body",) + (() if v.ndim == 1 else (f"body_{v.shape[1]}",))
        out[f"body_{name}"] = (dims, v, {"units": units})
    return out


def _bodies_from(ds, setup):
    from .multisphere import MultisphereShape
    from .rigid_bodies import RigidBodies

    if "body_centre" not in ds:
        return None
    shapes = [MultisphereShape(s["offsets"], s["radii"]) for s in setup["body_shapes"]]
    arrays = {name: ds[f"body_{name}"].values.copy() for name in _BODY_FIELDS}
    return RigidBodies(shapes=shapes, member_start=ds["body_member_start"].values.copy(), **arrays)


def attributes(path) -> dict:
    """Global attributes of a checkpoint file (without loading the state)."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return dict(ds.attrs)
