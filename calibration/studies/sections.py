"""Mid-plane sections of the compacting tablet for the enlarged views (issue #7, the source
study's Fig. 10): the particles the plane x = 0 cuts (through the die axis), drawn as their
cut circles, with the intact bonds and the contacts between them and each link's normal force.

A section is a dict of plain arrays; :func:`pack_sections` stores a list of them as CF
contiguous ragged arrays (one count per section) and :func:`unpack_section` reads one back.
"""

from __future__ import annotations

import numpy as np

__all__ = ["section", "thin_indices", "pack_sections", "unpack_section", "SECTION_VARIABLES"]

#: variables of the packed sections: name -> (dimension, units, long name)
SECTION_VARIABLES = {
    "section_time": ("section", "s", "time of the section"),
    "section_record": ("section", "1", "index of the record (dimension record) taken at the same time"),
    "section_particles": ("section", "1", "particles cut by the plane x = 0 (count of section_particle)"),
    "section_links": ("section", "1", "bonds and contacts between them (count of section_link)"),
    "section_mean_force": ("section", "N", "mean |normal force| of all contacts and bonds of the tablet"),
    "section_yz": ("section_particle", "m", "centre (y, z) of the cut particle"),
    "section_radius": ("section_particle", "m", "radius of the particle's cut circle in the plane x = 0"),
    "section_species": ("section_particle", "1", "species index of the cut particle"),
    "section_link_a": ("section_link", "1", "first particle of the link, index within its section"),
    "section_link_b": ("section_link", "1", "second particle of the link, index within its section"),
    "section_link_bond": ("section_link", "1", "1 an intact bond, 0 a contact"),
    "section_link_force": ("section_link", "N", "normal force of the link, compression > 0"),
}


def section(positions, radii, species, i, j, normal_force, is_bond, time: float, record: int) -> dict:
    """The section x = 0 of one state: particles with |x| < radius (``positions (n, 3)`` [m],
    ``radii (n,)`` [m], ``species (n,)``), and the links ``i, j`` (contacts and bonds,
    ``is_bond`` 1 for a bond) with both ends cut, with their ``normal_force`` [N] (compression
    > 0).  ``mean_force`` is the mean |normal force| over all links, the threshold of the strong
    network."""
    x = np.asarray(positions, float)
    r = np.asarray(radii, float)
    cut = np.abs(x[:, 0]) < r
    local = np.full(x.shape[0], -1, np.int64)
    local[cut] = np.arange(int(cut.sum()))
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    fn = np.asarray(normal_force, float)
    keep = cut[i] & cut[j] if i.size else np.zeros(0, bool)
    return {
        "time": float(time),
        "record": int(record),
        "mean_force": float(np.mean(np.abs(fn))) if fn.size else 0.0,
        "yz": x[cut][:, 1:3].copy(),
        "radius": np.sqrt(np.maximum(r[cut] ** 2 - x[cut, 0] ** 2, 0.0)),
        "species": np.asarray(species)[cut].astype(np.int64),
        "a": local[i[keep]],
        "b": local[j[keep]],
        "bond": np.asarray(is_bond)[keep].astype(np.int8),
        "force": fn[keep],
    }


def thin_indices(n: int, k: int) -> np.ndarray:
    """At most ``k`` indices of ``range(n)`` evenly spaced in position, the first and the last
    always among them (all when n <= k; none when k == 0)."""
    if k <= 0 or n <= 0:
        return np.zeros(0, np.int64)
    if n <= k:
        return np.arange(n, dtype=np.int64)
    if k == 1:
        return np.array([n - 1], np.int64)
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(np.int64))


def pack_sections(sections: list[dict]) -> dict:
    """``{name: (dims, array, attrs)}`` of :data:`SECTION_VARIABLES` for a dataset."""
    cat = np.concatenate
    s = sections
    arrays = {
        "section_time": np.array([x["time"] for x in s], float),
        "section_record": np.array([x["record"] for x in s], np.int64),
        "section_particles": np.array([x["yz"].shape[0] for x in s], np.int64),
        "section_links": np.array([x["a"].size for x in s], np.int64),
        "section_mean_force": np.array([x["mean_force"] for x in s], float),
        "section_yz": cat([x["yz"] for x in s]).reshape(-1, 2) if s else np.zeros((0, 2)),
        "section_radius": cat([x["radius"] for x in s]) if s else np.zeros(0),
        "section_species": cat([x["species"] for x in s]) if s else np.zeros(0, np.int64),
        "section_link_a": cat([x["a"] for x in s]) if s else np.zeros(0, np.int64),
        "section_link_b": cat([x["b"] for x in s]) if s else np.zeros(0, np.int64),
        "section_link_bond": cat([x["bond"] for x in s]) if s else np.zeros(0, np.int8),
        "section_link_force": cat([x["force"] for x in s]) if s else np.zeros(0),
    }
    out = {}
    for name, (dim, units, long) in SECTION_VARIABLES.items():
        attrs = {"units": units, "long_name": long}
        if name in ("section_particles", "section_links"):
            attrs["sample_dimension"] = "section_particle" if name == "section_particles" else "section_link"
        dims = (dim, "disc_axis") if name == "section_yz" else (dim,)
        out[name] = (dims, arrays[name], attrs)
    return out


def unpack_section(ds, k: int) -> dict:
    """Section ``k`` of a dataset written with :func:`pack_sections` (the keys of
    :func:`section`)."""
    n_p = ds["section_particles"].values.astype(np.int64)
    n_l = ds["section_links"].values.astype(np.int64)
    p0, l0 = int(n_p[:k].sum()), int(n_l[:k].sum())
    ps, ls = slice(p0, p0 + int(n_p[k])), slice(l0, l0 + int(n_l[k]))
    return {
        "time": float(ds["section_time"].values[k]),
        "record": int(ds["section_record"].values[k]),
        "mean_force": float(ds["section_mean_force"].values[k]),
        "yz": ds["section_yz"].values[ps],
        "radius": ds["section_radius"].values[ps],
        "species": ds["section_species"].values[ps],
        "a": ds["section_link_a"].values[ls].astype(np.int64),
        "b": ds["section_link_b"].values[ls].astype(np.int64),
        "bond": ds["section_link_bond"].values[ls],
        "force": ds["section_link_force"].values[ls],
    }
