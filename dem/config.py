"""Load and validate a YAML run config before any computation, and build the engine objects.

Every problem is a :class:`ConfigError` (a ``ValueError``) whose message names the file, the
field path (``geometry[2].motion.velocity``) and the allowed range or choices.  Unknown keys
are errors, with a did-you-mean suggestion.  Quantities carry units (:mod:`dem.units`); all
values are SI once loaded.

Top level
---------
================  ========================================================  ==============
key               meaning                                                   default
================  ========================================================  ==============
seed              int >= 0; seeds every generator (reproducible)            0
threads           int >= 1; Numba threads (``--threads`` overrides)         1
time_step         time > 0, or ``{fraction_of_rayleigh: f}``, f in (0, 1],  required
                  of the Rayleigh step of the smallest sphere
duration | steps  run length: time > 0, or int >= 1 (exactly one)           required
output_interval   time between records, in [time_step, duration];           duration / 100
                  the run is rounded up to whole intervals
gravity           acceleration g (vector (0, 0, -g)) or 3 quantities        9.81 m/s2
skin              length > 0, Verlet skin                                   engine default
contact           ``{normal: hertz|eepa, rolling: none|                     hertz, none
                  constant_torque|elastic_plastic}``
numerics          ``{max_overlap_fraction: (0, 1), check_interval:          0.3, 50
                  int >= 1}``: the engine's blow-up guard
species           list of species blocks (below), >= 1                      required
interactions      list of pair overrides ``{pair: [a, b], <field>:          []
                  ...}``; unlisted fields: mean of the two species
particles         one generator block or a list of them (below)             required
geometry          list of wall blocks (below)                               []
================  ========================================================  ==============

Species (and wall ``material``) block
-------------------------------------
``name`` (unique; not for wall materials), ``density`` (density > 0), ``shear_modulus`` or
``youngs_modulus`` (pressure > 0, exactly one), ``poisson_ratio`` in [0, 0.5), ``interaction``
(species only): the species' own :class:`~dem.materials.Interaction` values.  A wall's
``material`` may instead be the name of a species.

Interaction fields (``interaction``, pair overrides, wall ``interactions``)
---------------------------------------------------------------------------
=================================  ==============  ===========  =======
field                              unit            range        default
=================================  ==============  ===========  =======
restitution                        1               (0, 1]       0.5
static_friction                    1               >= 0         0.5
rolling_friction                   1               >= 0         0
rolling_damping                    1               >= 0         0
pull_off_force                     force           <= 0         0
surface_energy                     J/m2            >= 0         0
plasticity_ratio                   1               [0, 1)       0
slope_exponent                     1               [1, 3]       1.5
tensile_exponent                   1               [1, 3]       1.5
tangential_stiffness_multiplier    1               >= 0         1
stiffness                          N m^-n          >= 0         0 (from E*)
=================================  ==============  ===========  =======

EEPA-only fields (pull_off_force, surface_energy, plasticity_ratio, slope_exponent,
tensile_exponent, tangential_stiffness_multiplier, stiffness) are errors with ``normal: hertz``;
rolling_friction needs a rolling model and rolling_damping needs ``elastic_plastic``.

Particle generator blocks
-------------------------
- ``{generator: lattice_in_cylinder, count, radius | radius_min + radius_max, species,
  cylinder_radius, z_min, z_max (optional), center: [x, y], spacing_factor: 1.1, jitter: 0.04,
  arrangement: cubic|fcc}``; jitter in [0, (spacing_factor - 1) / 2] keeps spheres apart
- ``{generator: random_in_cylinder, count, radius..., species, cylinder_radius, z_min, z_max,
  center, max_attempts: 200}``
- ``{generator: file, path: x.csv}``: columns ``x_m,y_m,z_m,radius_m,species`` (SI, species
  names); a relative path is relative to the config file.

``species`` is a species name or ``{name: number fraction, ...}``.

Geometry (wall) blocks
----------------------
Common: ``name`` (unique), ``type``, ``material``, ``interactions: {species | '*': {fields}}``
(unlisted fields: the species' own values), ``motion``.

- ``plane``: ``point`` [3 lengths], ``normal`` [3 numbers] into the particle side (default +z).
- ``cylinder``: ``radius``, ``center`` [2 lengths], ``z_min``, ``z_max`` (optional).
- ``punch``: ``diameter``, ``face_z``, ``facing: down|up``, ``cup_radius`` (optional, >= the
  face radius), ``center`` [2 lengths].

``motion``: ``{type: fixed}`` (default), ``{type: velocity, segments: [{start: "0 s",
velocity: [3 velocities] or one velocity along z}]}`` (piecewise constant, at rest before the
first start), or ``{type: servo, target_force, max_speed, axis (default: travel direction of
a punch), gain: 2}``.  A punch whose face starts or travels past a floor plane or the
opposite punch is an error naming both walls.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import yaml

from . import generators as gen
from .materials import Interaction, Material
from .units import (
    DIMENSIONLESS,
    DIMENSIONS,
    ConfigError,
    dimension_of,
    format_dimension,
    parse_quantity,
)
from .walls import Cylinder, Plane, Prescribed, Punch, Servo

__all__ = ["ConfigError", "RunConfig", "build_simulation", "load_config", "config_from_dict"]

INF = math.inf
# field -> (dimension, lo, hi, lo inclusive, hi inclusive, default); stiffness dim is special
INTERACTION_FIELDS = {
    "restitution": ("dimensionless", 0.0, 1.0, False, True),
    "static_friction": ("dimensionless", 0.0, INF, True, False),
    "rolling_friction": ("dimensionless", 0.0, INF, True, False),
    "rolling_damping": ("dimensionless", 0.0, INF, True, False),
    "pull_off_force": ("force", -INF, 0.0, False, True),
    "surface_energy": ("surface_energy", 0.0, INF, True, False),
    "plasticity_ratio": ("dimensionless", 0.0, 1.0, True, False),
    "slope_exponent": ("dimensionless", 1.0, 3.0, True, True),
    "tensile_exponent": ("dimensionless", 1.0, 3.0, True, True),
    "tangential_stiffness_multiplier": ("dimensionless", 0.0, INF, True, False),
    "stiffness": (None, 0.0, INF, True, False),
}
EEPA_ONLY = (
    "pull_off_force", "surface_energy", "plasticity_ratio", "slope_exponent",
    "tensile_exponent", "tangential_stiffness_multiplier", "stiffness",
)  # fmt: skip
NORMAL_MODELS = ("hertz", "eepa")
ROLLING_MODELS = ("none", "constant_torque", "elastic_plastic")
TOP_KEYS = (
    "seed", "threads", "time_step", "duration", "steps", "output_interval", "gravity", "skin",
    "contact", "numerics", "species", "interactions", "particles", "geometry",
)  # fmt: skip
MATERIAL_KEYS = ("density", "shear_modulus", "youngs_modulus", "poisson_ratio")
GENERATOR_KEYS = {
    "lattice_in_cylinder": ("count", "radius", "radius_min", "radius_max", "species",
                            "cylinder_radius", "z_min", "z_max", "center", "spacing_factor",
                            "jitter", "arrangement"),
    "random_in_cylinder": ("count", "radius", "radius_min", "radius_max", "species",
                           "cylinder_radius", "z_min", "z_max", "center", "max_attempts"),
    "file": ("path",),
}  # fmt: skip
WALL_KEYS = {
    "plane": ("point", "normal"),
    "cylinder": ("radius", "center", "z_min", "z_max"),
    "punch": ("diameter", "face_z", "facing", "cup_radius", "center"),
}
MOTION_KEYS = {
    "fixed": (),
    "velocity": ("segments",),
    "servo": ("target_force", "max_speed", "axis", "gain"),
}
_REQ = object()

assert set(INTERACTION_FIELDS) == {f.name for f in fields(Interaction)}, "Interaction drifted"


# --------------------------------------------------------------------------- block helpers
def _range_text(lo, hi, lo_in, hi_in, unit=""):
    u = f" {unit}" if unit and unit != "1" else ""
    if hi == INF:
        return f"{'>=' if lo_in else '>'} {lo:g}{u}"
    if lo == -INF:
        return f"{'<=' if hi_in else '<'} {hi:g}{u}"
    return f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}{u}"


def _in_range(v, lo, hi, lo_in, hi_in):
    return (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)


def _describe_dim(dim) -> str:
    d, example = dimension_of(dim)
    name = dim if isinstance(dim, str) and dim in DIMENSIONS else format_dimension(d)
    return f"a {name} such as '{example}'" if d != DIMENSIONLESS else f"a number such as {example}"


class _Block:
    """A config mapping at ``path`` whose keys must be among ``allowed``."""

    def __init__(self, data, path: str, allowed):
        if not isinstance(data, dict):
            raise ConfigError(f"field '{path}' must be a mapping of keys, got {data!r}", path)
        self.data, self.path, self.allowed = data, path, tuple(allowed)
        for k in data:
            if k not in self.allowed:
                near = difflib.get_close_matches(str(k), self.allowed, n=1, cutoff=0.6)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                raise ConfigError(
                    f"unknown key '{self.sub(k)}'{hint} Allowed keys: {', '.join(self.allowed)}",
                    self.sub(k),
                )

    def sub(self, key) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def has(self, key) -> bool:
        return key in self.data and self.data[key] is not None

    def raw(self, key, default=_REQ, what=""):
        if not self.has(key):
            if default is _REQ:
                raise ConfigError(f"field '{self.sub(key)}' is required{what}", self.sub(key))
            return default
        return self.data[key]

    def _check(self, key, v, rng, unit, shown):
        if rng and not _in_range(v, *rng):
            raise ConfigError(
                f"field '{self.sub(key)}' = {shown!r} must be {_range_text(*rng, unit)}",
                self.sub(key),
            )
        return v

    def quantity(self, key, dim, default=_REQ, rng=None, unit=""):
        if not self.has(key) and default is not _REQ:
            return default
        value = self.raw(key, default, f": {_describe_dim(dim)}")
        return self._check(key, parse_quantity(value, dim, self.sub(key)), rng, unit, value)

    def number(self, key, default=_REQ, rng=None):
        return self.quantity(key, "dimensionless", default, rng)

    def integer(self, key, default=_REQ, lo=None):
        v = self.raw(key, default)
        if v is default and default is not _REQ:
            return default
        f = parse_quantity(v, "dimensionless", self.sub(key))
        if f != int(f):
            raise ConfigError(f"field '{self.sub(key)}' = {v!r} must be an integer", self.sub(key))
        return int(self._check(key, int(f), (lo, INF, True, False) if lo is not None else None, "", v))

    def choice(self, key, choices, default=_REQ):
        v = self.raw(key, default)
        if v not in choices:
            raise ConfigError(
                f"field '{self.sub(key)}' = {v!r} must be one of: {', '.join(choices)}",
                self.sub(key),
            )
        return v

    def string(self, key, default=_REQ):
        v = self.raw(key, default)
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(f"field '{self.sub(key)}' must be a non-empty string", self.sub(key))
        return v

    def vector(self, key, dim, n=3, default=_REQ):
        v = self.raw(key, default)
        if v is default:
            return default
        if not isinstance(v, list | tuple) or len(v) != n:
            raise ConfigError(
                f"field '{self.sub(key)}' must be a list of {n} values ({dim}), got {v!r}",
                self.sub(key),
            )
        return tuple(parse_quantity(x, dim, f"{self.sub(key)}[{i}]") for i, x in enumerate(v))

    def items(self, key, default=_REQ):
        v = self.raw(key, default)
        if isinstance(v, dict) and key == "particles":
            v = [v]
        if not isinstance(v, list):
            raise ConfigError(f"field '{self.sub(key)}' must be a list, got {v!r}", self.sub(key))
        return [(f"{self.sub(key)}[{i}]", x) for i, x in enumerate(v)]


# --------------------------------------------------------------------------- results
@dataclass
class RunConfig:
    """A validated run: engine objects, SI values, the initial packing and the source text.

    ``positions (n, 3) [m]``, ``radii (n,) [m]``, ``species (n,) int`` index into
    ``materials``; ``time_step [s]``, ``n_steps``, ``record_every`` (steps between records),
    ``gravity (3,) [m s-2]``, ``rayleigh_time_step [s]`` of the smallest sphere.
    """

    path: Path | None
    text: str
    raw: dict
    sha256: str
    seed: int
    threads: int
    materials: list
    walls: list
    pair_overrides: dict
    positions: np.ndarray
    radii: np.ndarray
    species: np.ndarray
    time_step: float
    n_steps: int
    record_every: int
    gravity: tuple
    skin: float | None
    normal_model: str
    rolling_model: str
    max_overlap_fraction: float
    check_interval: int
    rayleigh_time_step: float
    wall_paths: dict = field(default_factory=dict)

    @property
    def species_names(self) -> list[str]:
        return [m.name for m in self.materials]

    @property
    def wall_names(self) -> list[str]:
        return [w.name for w in self.walls]

    @property
    def n_particles(self) -> int:
        return len(self.radii)

    @property
    def duration(self) -> float:
        return self.n_steps * self.time_step


def rayleigh_time_step(radius, density, shear_modulus, poisson_ratio) -> float:
    """Rayleigh time step [s]: pi R sqrt(rho / G) / (0.1631 nu + 0.8766) (physics §6.1)."""
    return math.pi * radius * math.sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766)


# --------------------------------------------------------------------------- sections
def _interaction(data, path, base: Interaction, models, extra_keys=()) -> tuple[Interaction, set]:
    """Parse interaction fields over ``base``; returns the Interaction and the keys given."""
    blk = _Block(data, path, tuple(extra_keys) + tuple(INTERACTION_FIELDS))
    given = {k for k in INTERACTION_FIELDS if blk.has(k)}
    vals = {}
    for k in given - {"stiffness"}:
        dim, *rng = INTERACTION_FIELDS[k]
        vals[k] = blk.quantity(k, dim, rng=tuple(rng), unit="N" if dim == "force" else "")
    if "stiffness" in given:
        n = vals.get("slope_exponent", base.slope_exponent)
        vals["stiffness"] = blk.quantity(
            "stiffness", (1 - n, 1, -2, 0), rng=(0.0, INF, True, False), unit=f"N m-{n:g}"
        )
    normal, rolling = models
    for k in sorted(given):
        why = None
        if normal == "hertz" and k in EEPA_ONLY:
            why = "is an EEPA parameter and has no effect with contact.normal = 'hertz'"
        elif k == "rolling_friction" and rolling == "none":
            why = "has no effect with contact.rolling = 'none'"
        elif k == "rolling_damping" and rolling != "elastic_plastic":
            why = f"needs contact.rolling = 'elastic_plastic' (got {rolling!r})"
        if why:
            raise ConfigError(f"field '{blk.sub(k)}' {why}", blk.sub(k))
    return base.updated(**vals), given


def _material(data, path, name, models, with_interaction=True) -> Material:
    keys = (("name",) if with_interaction else ()) + MATERIAL_KEYS
    keys += ("interaction",) if with_interaction else ()
    blk = _Block(data, path, keys)
    density = blk.quantity("density", "density", rng=(0.0, INF, False, False), unit="kg m-3")
    nu = blk.number("poisson_ratio", rng=(0.0, 0.5, True, False))
    if blk.has("shear_modulus") == blk.has("youngs_modulus"):
        raise ConfigError(
            f"'{path}' needs exactly one of 'shear_modulus' or 'youngs_modulus' (pressure > 0 Pa, "
            f"e.g. '1e7 Pa')",
            blk.sub("shear_modulus"),
        )
    pos = (0.0, INF, False, False)
    if blk.has("shear_modulus"):
        g = blk.quantity("shear_modulus", "pressure", rng=pos, unit="Pa")
    else:
        g = blk.quantity("youngs_modulus", "pressure", rng=pos, unit="Pa") / (2.0 * (1.0 + nu))
    it = Interaction()
    if with_interaction and blk.has("interaction"):
        it, _ = _interaction(blk.raw("interaction"), blk.sub("interaction"), it, models)
    try:
        return Material(name, density, g, nu, it)
    except ValueError as err:
        raise ConfigError(f"'{path}': {err}", path) from None


def _species(top: _Block, models):
    mats = []
    for path, item in top.items("species"):
        blk = _Block(item, path, ("name",) + MATERIAL_KEYS + ("interaction",))
        name = blk.string("name")
        if name == "*" or name in [m.name for m in mats]:
            raise ConfigError(f"field '{blk.sub('name')}' = {name!r} must be unique, not '*'",
                              blk.sub("name"))
        mats.append(_material(item, path, name, models))
    if not mats:
        raise ConfigError("field 'species' must list at least one species", "species")
    return mats


def _species_ref(name, path, names):
    if name not in names:
        near = difflib.get_close_matches(str(name), names, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError(f"field '{path}' = {name!r} is not a species{hint} Known: "
                          f"{', '.join(names)}", path)
    return names.index(name)


def _pair_overrides(top: _Block, mats, models):
    names = [m.name for m in mats]
    out = {}
    for path, item in top.items("interactions", []):
        if not isinstance(item, dict):
            raise ConfigError(f"field '{path}' must be a mapping with 'pair' and fields", path)
        pair = item.get("pair")
        if not isinstance(pair, list) or len(pair) != 2:
            raise ConfigError(f"field '{path}.pair' must be a list of two species names", path)
        i, j = (_species_ref(p, f"{path}.pair[{k}]", names) for k, p in enumerate(pair))
        key = (names[i], names[j])
        if key in out or key[::-1] in out:
            raise ConfigError(f"field '{path}.pair' = {pair} is listed twice", f"{path}.pair")
        base = mats[i].interaction.mean(mats[j].interaction)
        out[key], _ = _interaction(item, path, base, models, extra_keys=("pair",))
    return out


def _motion(data, path, wall_type, facing):
    if data is None:
        return Prescribed.fixed()
    if not isinstance(data, dict):
        raise ConfigError(f"field '{path}' must be a mapping with 'type'", path)
    kind = _Block({"type": data.get("type")}, path, ("type",)).choice("type", tuple(MOTION_KEYS))
    blk = _Block(data, path, ("type",) + MOTION_KEYS[kind])
    if kind == "fixed":
        return Prescribed.fixed()
    if kind == "servo":
        default_axis = {"down": (0.0, 0.0, -1.0), "up": (0.0, 0.0, 1.0)}.get(facing, _REQ)
        axis = blk.vector("axis", "dimensionless", default=default_axis)
        if np.linalg.norm(axis) == 0:
            raise ConfigError(f"field '{blk.sub('axis')}' must be a non-zero vector", blk.sub("axis"))
        pos = (0.0, INF, False, False)
        return Servo(
            target_force=blk.quantity("target_force", "force", rng=pos, unit="N"),
            max_speed=blk.quantity("max_speed", "velocity", rng=pos, unit="m s-1"),
            axis=axis,
            gain=blk.number("gain", 2.0, rng=pos),
        )
    segs = []
    for spath, s in blk.items("segments"):
        sb = _Block(s, spath, ("start", "velocity"))
        t0 = sb.quantity("start", "time", rng=(0.0, INF, True, False), unit="s")
        v = sb.raw("velocity")
        vel = sb.vector("velocity", "velocity") if isinstance(v, list) else (
            0.0, 0.0, sb.quantity("velocity", "velocity"))
        if segs and t0 <= segs[-1][0]:
            raise ConfigError(f"field '{sb.sub('start')}' must be later than the previous segment's "
                              f"start ({segs[-1][0]:g} s)", sb.sub("start"))
        segs.append((t0, vel))
    if not segs:
        raise ConfigError(f"field '{blk.sub('segments')}' needs at least one segment",
                          blk.sub("segments"))
    return Prescribed(segs)


def _walls(top: _Block, mats, models):
    names = [m.name for m in mats]
    walls, paths = [], {}
    for path, item in top.items("geometry", []):
        if not isinstance(item, dict):
            raise ConfigError(f"field '{path}' must be a mapping", path)
        head = _Block({k: item.get(k) for k in ("type",)}, path, ("type",))
        wtype = head.choice("type", tuple(WALL_KEYS))
        blk = _Block(item, path, ("name", "type", "material", "interactions", "motion")
                     + WALL_KEYS[wtype])
        name = blk.string("name")
        if name in paths:
            raise ConfigError(f"field '{blk.sub('name')}' = {name!r} is used by {paths[name]}",
                              blk.sub("name"))
        mat = blk.raw("material")
        if isinstance(mat, str):
            material = mats[_species_ref(mat, blk.sub("material"), names)]
        else:
            material = _material(mat, blk.sub("material"), name, models, with_interaction=False)
        inter = {}
        raw_int = blk.raw("interactions", {})
        ib = _Block(raw_int, blk.sub("interactions"), names + ["*"])
        star = raw_int.get("*", {})
        for s, m in enumerate(mats):
            it, _ = _interaction(star, ib.sub("*"), m.interaction, models)
            if m.name in raw_int:
                it, _ = _interaction(raw_int[m.name], ib.sub(m.name), it, models)
            if "*" in raw_int or m.name in raw_int:
                inter[names[s]] = it
        length = "length"
        common = dict(name=name, material=material, interactions=inter)
        if wtype == "plane":
            normal = blk.vector("normal", "dimensionless", default=(0.0, 0.0, 1.0))
            if np.linalg.norm(normal) == 0:
                raise ConfigError(f"field '{blk.sub('normal')}' must be a non-zero vector",
                                  blk.sub("normal"))
            w = Plane(**common, point=blk.vector("point", length), normal=normal)
        elif wtype == "cylinder":
            w = Cylinder(**common, radius=blk.quantity("radius", length, rng=(0, INF, False, False),
                                                       unit="m"),
                         center=blk.vector("center", length, 2, (0.0, 0.0)),
                         z_min=blk.quantity("z_min", length, -INF),
                         z_max=blk.quantity("z_max", length, INF))
            if not w.z_min < w.z_max:
                raise ConfigError(f"field '{blk.sub('z_max')}' must be > z_min ({w.z_min:g} m)",
                                  blk.sub("z_max"))
        else:
            d = blk.quantity("diameter", length, rng=(0.0, INF, False, False), unit="m")
            cup = blk.quantity("cup_radius", length, None, rng=(0.5 * d, INF, True, False), unit="m")
            w = Punch(**common, diameter=d, face_z=blk.quantity("face_z", length),
                      facing=blk.choice("facing", ("down", "up")), cup_radius=cup,
                      center=blk.vector("center", length, 2, (0.0, 0.0)))
        w.motion = _motion(blk.raw("motion", None), blk.sub("motion"), wtype,
                           getattr(w, "facing", None))
        walls.append(w)
        paths[name] = path
    return walls, paths


def _particles(top: _Block, mats, rng, base_dir: Path):
    names = [m.name for m in mats]
    pos, rad, spc, owner = [], [], [], []
    for b, (path, item) in enumerate(top.items("particles")):
        if not isinstance(item, dict):
            raise ConfigError(f"field '{path}' must be a generator mapping", path)
        head = _Block({"generator": item.get("generator")}, path, ("generator",))
        kind = head.choice("generator", tuple(GENERATOR_KEYS))
        blk = _Block(item, path, ("generator",) + GENERATOR_KEYS[kind])
        if kind == "file":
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
            sp = blk.raw("species", names[0] if len(names) == 1 else _REQ)
            if isinstance(sp, dict):
                fr = {_species_ref(k, f"{blk.sub('species')}.{k}", names):
                      _Block(sp, blk.sub("species"), names).number(k, rng=(0, INF, True, False))
                      for k in sp}
                if sum(fr.values()) <= 0:
                    raise ConfigError(f"field '{blk.sub('species')}' fractions must sum to > 0",
                                      blk.sub("species"))
            else:
                fr = {_species_ref(sp, blk.sub("species"), names): 1.0}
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
    return np.vstack(pos), np.concatenate(rad), np.concatenate(spc), np.concatenate(owner)


# --------------------------------------------------------------------------- sanity checks
def _z_of(wall, t: float) -> np.ndarray:
    """Origin shift [m] of a prescribed-motion wall at time t (piecewise-constant velocity)."""
    shift = np.zeros(3)
    if not isinstance(wall.motion, Prescribed):
        return shift
    segs = sorted(wall.motion.segments, key=lambda s: s[0])
    for k, (t0, vel) in enumerate(segs):
        t1 = segs[k + 1][0] if k + 1 < len(segs) else INF
        if t > t0:
            shift += np.asarray(vel, float) * (min(t, t1) - t0)
    return shift


def _face_gap(p, o, t: float):
    """Gap [m] between punch ``p``'s face and wall ``o`` it faces at time t; None if unrelated."""
    face = np.array([p.center[0], p.center[1], p.face_z]) + _z_of(p, t)
    looks = -1.0 if p.facing == "down" else 1.0  # direction the face looks
    if isinstance(o, Plane):
        n = np.asarray(o.normal, float) / np.linalg.norm(o.normal)
        if n[2] * looks >= 0:  # the plane does not face the punch
            return None
        return float((face - np.asarray(o.point, float) - _z_of(o, t)) @ n)
    if isinstance(o, Punch) and o is not p and p.facing == "down" and o.facing == "up":
        return float(face[2] - (o.face_z + _z_of(o, t)[2]))
    return None


def _check_walls(walls, paths, duration, r_min):
    """Punch faces must stay on the particle side of floors and of the opposite punch, and a
    punch in a die must close it to less than one particle diameter."""
    times = {0.0, duration}
    for w in walls:
        if isinstance(w.motion, Prescribed):
            times |= {t for t, _ in w.motion.segments if 0.0 <= t <= duration}
    times = sorted(times)  # gaps are piecewise linear in t: checking the breakpoints suffices
    for p in (w for w in walls if isinstance(w, Punch)):
        for o in walls:
            prev = None
            for t in times:
                gap = _face_gap(p, o, t)
                if gap is None:
                    break
                if gap <= 0.0:
                    kind = "plane" if isinstance(o, Plane) else "punch"
                    side = "below" if p.facing == "down" else "above"
                    if prev is None:
                        where = f"starts {side}"
                    else:  # linear in between: the time it reaches the other wall
                        t0, g0 = prev
                        where = f"reaches at t = {t0 + g0 / (g0 - gap) * (t - t0):.6g} s and passes"
                    raise ConfigError(
                        f"punch '{p.name}' ({paths[p.name]}, face_z {p.face_z:g} m) {where} "
                        f"{kind} '{o.name}' ({paths[o.name]}); the face must stay on the particle "
                        f"side (gap > 0 m; the gap at t = {t:.6g} s is {gap:.3g} m)",
                        f"{paths[p.name]}.face_z",
                    )
                prev = (t, gap)
        for c in walls:
            if isinstance(c, Cylinder):
                gap = c.radius - 0.5 * p.diameter + math.dist(p.center, c.center)
                if gap >= 2.0 * r_min:
                    raise ConfigError(
                        f"punch '{p.name}' ({paths[p.name]}) diameter {p.diameter:g} m leaves a gap "
                        f"of {gap:.3g} m to cylinder '{c.name}' ({paths[c.name]}, radius "
                        f"{c.radius:g} m): must be < the smallest particle diameter "
                        f"{2 * r_min:.3g} m or particles escape",
                        f"{paths[p.name]}.diameter",
                    )


def _wall_overlap(w, x, r) -> np.ndarray:
    """Overlap [m] of each sphere with wall ``w`` at t = 0 (<= 0: no contact)."""
    if isinstance(w, Plane):
        n = np.asarray(w.normal, float) / np.linalg.norm(w.normal)
        return r - (x - np.asarray(w.point, float)) @ n
    rho = np.hypot(x[:, 0] - w.center[0], x[:, 1] - w.center[1])
    if isinstance(w, Cylinder):
        inside = (x[:, 2] >= w.z_min) & (x[:, 2] <= w.z_max)
        return np.where(inside, r - (w.radius - rho), -INF)
    a = 0.5 * w.diameter
    rc = w.cup_radius or 0.0
    depth = w.cup_depth - (rc - np.sqrt(np.maximum(rc * rc - np.minimum(rho, a) ** 2, 0.0))) if rc \
        else 0.0
    if w.facing == "down":
        ov = x[:, 2] + r - (w.face_z + depth)
    else:
        ov = (w.face_z - depth) - (x[:, 2] - r)
    return np.where(rho < a, ov, -INF)


def _check_particles(x, r, owner, walls, paths, frac):
    for w in walls:
        bad = np.flatnonzero(_wall_overlap(w, x, r) > frac * r)
        if len(bad):
            i = bad[0]
            raise ConfigError(
                f"particles[{owner[i]}]: {len(bad)} particle(s) overlap {type(w).__name__.lower()} "
                f"'{w.name}' ({paths[w.name]}) by more than max_overlap_fraction = {frac:g} of "
                f"their radius (first at ({x[i, 0]:.4g}, {x[i, 1]:.4g}, {x[i, 2]:.4g}) m)",
                f"particles[{owner[i]}]",
            )
    if len(r) > 1:
        from scipy.spatial import cKDTree

        pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            ov = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
            bad = np.flatnonzero(ov > frac * np.minimum(r[i], r[j]))
            if len(bad):
                a, b = i[bad[0]], j[bad[0]]
                raise ConfigError(
                    f"particles[{owner[a]}] and particles[{owner[b]}]: {len(bad)} pair(s) overlap "
                    f"by more than max_overlap_fraction = {frac:g} of the smaller radius (first: "
                    f"spheres {a} and {b})",
                    f"particles[{owner[a]}]",
                )


# --------------------------------------------------------------------------- loading
def load_config(path) -> RunConfig:
    """Read, validate and build a YAML run config; raises :class:`ConfigError`."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {p}", file=str(p))
    text = p.read_text()
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"not valid YAML{where}: {getattr(err, 'problem', err)}",
                          file=str(p)) from None
    cfg = config_from_dict(raw, source=str(p), base_dir=p.parent, text=text)
    cfg.path = p
    return cfg


def config_from_dict(raw, source="<dict>", base_dir=None, text=None) -> RunConfig:
    """Validate and build a config given as a dict (``text``: its YAML source, for the hash)."""
    if text is None:
        text = yaml.safe_dump(raw, sort_keys=False)
    try:
        return _build(raw, Path(base_dir or "."), text)
    except ConfigError as err:
        raise err.in_file(source) from None


def _build(raw, base_dir: Path, text: str) -> RunConfig:
    if not isinstance(raw, dict):
        raise ConfigError(f"the config must be a mapping of keys ({', '.join(TOP_KEYS)})")
    top = _Block(raw, "", TOP_KEYS)
    seed = top.integer("seed", 0, lo=0)
    threads = top.integer("threads", 1, lo=1)
    cb = _Block(top.raw("contact", {}), "contact", ("normal", "rolling"))
    models = (cb.choice("normal", NORMAL_MODELS, "hertz"), cb.choice("rolling", ROLLING_MODELS, "none"))
    nb = _Block(top.raw("numerics", {}), "numerics", ("max_overlap_fraction", "check_interval"))
    frac = nb.number("max_overlap_fraction", 0.3, rng=(0.0, 1.0, False, False))
    check_interval = nb.integer("check_interval", 50, lo=1)

    mats = _species(top, models)
    overrides = _pair_overrides(top, mats, models)
    walls, paths = _walls(top, mats, models)
    x, r, s, owner = _particles(top, mats, np.random.default_rng(seed), base_dir)

    rho = np.array([m.density for m in mats])[s]
    g = np.array([m.shear_modulus for m in mats])[s]
    nu = np.array([m.poisson_ratio for m in mats])[s]
    t_r = float(np.min(np.pi * r * np.sqrt(rho / g) / (0.1631 * nu + 0.8766)))
    ts = top.raw("time_step", what=": a time such as '2e-6 s', or {fraction_of_rayleigh: 0.2}")
    if isinstance(ts, dict):
        fb = _Block(ts, "time_step", ("fraction_of_rayleigh",))
        dt = fb.number("fraction_of_rayleigh", rng=(0.0, 1.0, False, True)) * t_r
    else:
        dt = top.quantity("time_step", "time", rng=(0.0, INF, False, False), unit="s")
    if top.has("duration") == top.has("steps"):
        raise ConfigError("give exactly one of 'duration' (time > 0 s, e.g. '0.01 s') or 'steps' "
                          "(int >= 1)", "duration")
    if top.has("steps"):
        n_steps = top.integer("steps", lo=1)
    else:
        duration = top.quantity("duration", "time", rng=(0.0, INF, False, False), unit="s")
        n_steps = max(1, math.ceil(duration / dt * (1.0 - 1e-12)))
    duration = n_steps * dt
    oi = top.quantity("output_interval", "time", None, rng=(dt * (1 - 1e-9), duration * (1 + 1e-9),
                                                            True, True), unit="s")
    record_every = max(1, round(oi / dt)) if oi else max(1, n_steps // 100)
    n_steps = -(-n_steps // record_every) * record_every  # whole output intervals: a record at the end
    duration = n_steps * dt
    if isinstance(top.raw("gravity", None), list):
        gravity = top.vector("gravity", "acceleration")
    else:
        gravity = (0.0, 0.0, -top.quantity("gravity", "acceleration", 9.81))
    skin = top.quantity("skin", "length", None, rng=(0.0, INF, False, False), unit="m")

    _check_walls(walls, paths, duration, float(r.min()))
    _check_particles(x, r, owner, walls, paths, frac)
    return RunConfig(
        path=None, text=text, raw=raw, sha256=hashlib.sha256(text.encode()).hexdigest(),
        seed=seed, threads=threads, materials=mats, walls=walls, pair_overrides=overrides,
        positions=x, radii=r, species=s, time_step=dt, n_steps=n_steps,
        record_every=record_every, gravity=tuple(float(v) for v in gravity), skin=skin,
        normal_model=models[0], rolling_model=models[1], max_overlap_fraction=frac,
        check_interval=check_interval, rayleigh_time_step=t_r, wall_paths=paths,
    )


def build_simulation(cfg: RunConfig, threads: int | None = None):
    """Construct the :class:`dem.simulation.Simulation` of a config (docs/engine_api.md)."""
    import numba

    from .simulation import Simulation, SimulationError

    where = str(cfg.path or "<config>")
    threads = threads or cfg.threads
    if threads > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(f"field 'threads' = {threads} must be in [1, "
                          f"{numba.config.NUMBA_NUM_THREADS}] (threads available)", "threads", where)
    try:
        return Simulation(
            cfg.positions.copy(), cfg.radii.copy(), cfg.species.copy(), list(cfg.materials),
            walls=copy.deepcopy(cfg.walls), pair_overrides=dict(cfg.pair_overrides) or None,
            time_step=cfg.time_step, gravity=cfg.gravity, normal_model=cfg.normal_model,
            rolling_model=cfg.rolling_model, skin=cfg.skin, threads=threads,
            max_overlap_fraction=cfg.max_overlap_fraction, check_interval=cfg.check_interval,
        )
    except (ValueError, SimulationError) as err:
        raise ConfigError(f"the engine rejects this set-up: {err}", None, where) from None
