"""Particle generator blocks of a run config (see :mod:`dem.config`).

Builds the initial packing from the ``particles`` blocks: ``lattice_in_cylinder``,
``random_in_cylinder`` (:mod:`dem.generators`), a CSV ``file`` or bonded ``clusters``
(:mod:`dem.config_clusters`), with species given by name or by number fractions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import generators as gen
from .config_clusters import CLUSTER_KEYS, _clusters, merge_bond_specs
from .config_fields import _REQ, INF, _Block
from .config_species import _species_ref
from .units import ConfigError

GENERATOR_KEYS = {
    "lattice_in_cylinder": ("count", "radius", "radius_min", "radius_max", "species",
                            "cylinder_radius", "z_min", "z_max", "center", "spacing_factor",
                            "jitter", "arrangement"),
    "random_in_cylinder": ("count", "radius", "radius_min", "radius_max", "species",
                           "cylinder_radius", "z_min", "z_max", "center", "max_attempts"),
    "file": ("path",),
    "clusters": CLUSTER_KEYS,
}  # fmt: skip


def _particles(top: _Block, mats, rng, base_dir: Path):
    names = [m.name for m in mats]
    pos, rad, spc, owner, bond_parts = [], [], [], [], []
    for b, (path, item) in enumerate(top.items("particles")):
        if not isinstance(item, dict):
            raise ConfigError(f"field '{path}' must be a generator mapping", path)
        head = _Block({"generator": item.get("generator")}, path, ("generator",))
        kind = head.choice("generator", tuple(GENERATOR_KEYS))
        blk = _Block(item, path, ("generator",) + GENERATOR_KEYS[kind])
        if kind == "clusters":
            x, r, s, spec = _clusters(blk, _fractions(blk, names), rng)
            bond_parts.append((sum(len(v) for v in rad), spec))
        elif kind == "file":
            p = Path(blk.string("path"))
            p = p if p.is_absolute() else base_dir / p
            if not p.is_file():
                raise ConfigError(f"field '{blk.sub('path')}': file not found: {p}", blk.sub("path"))
            try:
                x, r, sn = gen.read_particle_csv(p)
            except (gen.GeneratorError, OSError) as err:
                raise ConfigError(f"field '{blk.sub('path')}': {err}", blk.sub("path")) from None
            s = np.array([_species_ref(n, f"{blk.sub('path')} (species column)", names)
                          for n in sn], np.int64)
        else:
            count = blk.integer("count", lo=1)
            pos_len = (0.0, INF, False, False)
            if blk.has("radius"):
                if blk.has("radius_min") or blk.has("radius_max"):
                    raise ConfigError(f"'{path}': give 'radius' or 'radius_min' + 'radius_max', "
                                      "not both", blk.sub("radius"))
                rmin = rmax = blk.quantity("radius", "length", rng=pos_len, unit="m")
            else:
                rmin = blk.quantity("radius_min", "length", rng=pos_len, unit="m")
                rmax = blk.quantity("radius_max", "length", rng=(rmin, INF, True, False), unit="m")
            fr = _fractions(blk, names)
            args = dict(count=count, radius_min=rmin, radius_max=rmax,
                        cylinder_radius=blk.quantity("cylinder_radius", "length", rng=pos_len,
                                                     unit="m"),
                        z_min=blk.quantity("z_min", "length"),
                        center=blk.vector("center", "length", 2, (0.0, 0.0)))
            try:
                if kind == "lattice_in_cylinder":
                    sf = blk.number("spacing_factor", 1.1, rng=(1.0, INF, True, False))
                    jit = blk.number("jitter", 0.04, rng=(0.0, (sf - 1) / 2, True, True))
                    x, r = gen.lattice_in_cylinder(rng, **args, z_max=blk.quantity(
                        "z_max", "length", INF), spacing_factor=sf, jitter=jit,
                        arrangement=blk.choice("arrangement", ("cubic", "fcc"), "cubic"))
                else:
                    z_max = blk.quantity("z_max", "length", rng=(args["z_min"], INF, False, False),
                                         unit="m")
                    x, r = gen.random_in_cylinder(rng, **args, z_max=z_max, max_attempts=blk.integer(
                        "max_attempts", 200, lo=1), existing=(np.vstack(pos), np.concatenate(rad))
                        if pos else None)
            except gen.GeneratorError as err:
                raise ConfigError(f"'{path}': {err}", path) from None
            s = gen.assign_species(rng, count, fr)
        pos.append(x)
        rad.append(r)
        spc.append(s)
        owner.append(np.full(len(r), b))
    r = np.concatenate(rad)
    return (np.vstack(pos), r, np.concatenate(spc), np.concatenate(owner),
            merge_bond_specs(bond_parts, len(r)))


def _fractions(blk: _Block, names) -> dict:
    """``{species index: number fraction}`` of a block's ``species`` (a name or fractions)."""
    sp = blk.raw("species", names[0] if len(names) == 1 else _REQ)
    if isinstance(sp, dict):
        fr = {_species_ref(k, f"{blk.sub('species')}.{k}", names):
              _Block(sp, blk.sub("species"), names).number(k, rng=(0, INF, True, False))
              for k in sp}  # fmt: skip
        if sum(fr.values()) <= 0:
            raise ConfigError(f"field '{blk.sub('species')}' fractions must sum to > 0",
                              blk.sub("species"))  # fmt: skip
        return fr
    return {_species_ref(sp, blk.sub("species"), names): 1.0}
