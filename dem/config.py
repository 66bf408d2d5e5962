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
press             a press run: tooling, scaling and protocol stages         none
                  (:mod:`dem.config_press`); replaces geometry and the
                  run length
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
- ``{generator: clusters, shape, outer_size, primary_radius, target_solid_fraction, species,
  centers | lattice, bonds: {normal_stiffness, shear_stiffness, critical_normal_stress,
  critical_shear_stress, ...}, ...}``: bonded clusters (granules) of primaries, bonded within
  each cluster only; all keys, units and ranges in :mod:`dem.config_clusters`.  The time step
  must not exceed the bond springs' critical step (physics §2.4); ``tabletdem check`` reports it.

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
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .config_clusters import BondSpec

# The helpers below lived in this module before it was split; the names not used here are
# re-exported so that ``from dem.config import X`` keeps working.
from .config_fields import _REQ, INF, _Block, _describe_dim, _in_range, _range_text  # noqa: F401
from .config_geometry import (  # noqa: F401
    MOTION_KEYS,
    WALL_KEYS,
    _check_particles,
    _check_walls,
    _face_gap,
    _motion,
    _wall_overlap,
    _walls,
    _z_of,
)
from .config_particles import GENERATOR_KEYS, _particles  # noqa: F401
from .config_press import PressSpec, check_fill, press_block, scale_masses
from .config_species import (  # noqa: F401
    EEPA_ONLY,
    INTERACTION_FIELDS,
    MATERIAL_KEYS,
    _interaction,
    _material,
    _pair_overrides,
    _species,
    _species_ref,
)
from .units import ConfigError

__all__ = ["ConfigError", "RunConfig", "build_simulation", "load_config", "config_from_dict"]

NORMAL_MODELS = ("hertz", "eepa")
ROLLING_MODELS = ("none", "constant_torque", "elastic_plastic")
TOP_KEYS = (
    "seed", "threads", "time_step", "duration", "steps", "output_interval", "gravity", "skin",
    "contact", "numerics", "species", "interactions", "particles", "geometry", "press",
)  # fmt: skip


# --------------------------------------------------------------------------- results
@dataclass
class RunConfig:
    """A validated run: engine objects, SI values, the initial packing and the source text.

    ``positions (n, 3) [m]``, ``radii (n,) [m]``, ``species (n,) int`` index into
    ``materials``; ``time_step [s]``, ``n_steps``, ``record_every`` (steps between records),
    ``gravity (3,) [m s-2]``, ``rayleigh_time_step [s]`` of the smallest sphere; ``bonds``:
    the clusters' per-bond parameters (``None`` without clusters) and ``bond_time_step [s]``
    their critical step (``inf`` without bonds).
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
    bonds: BondSpec | None = None
    bond_time_step: float = math.inf
    press: PressSpec | None = None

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
    press = None
    if top.has("press"):
        for key in ("geometry", "duration", "steps", "output_interval"):
            if top.has(key):
                raise ConfigError(f"field '{key}' is not used in a press run (the press block sets "
                                  "the tooling, the stages and press.record_interval); remove it",
                                  key)  # fmt: skip
        press = press_block(top.raw("press"), mats, models)
        mats = scale_masses(mats, press.mass_scaling)
    overrides = _pair_overrides(top, mats, models)
    walls, paths = _walls(top, mats, models) if press is None else ([], {})
    x, r, s, owner, bonds = _particles(top, mats, np.random.default_rng(seed), base_dir)
    if press is not None:
        walls = press.tooling.walls(check_fill(x, r, press.tooling))
        paths = {w.name: "press.tooling" for w in walls}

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
    if press is not None:
        pass
    elif top.has("duration") == top.has("steps"):
        raise ConfigError("give exactly one of 'duration' (time > 0 s, e.g. '0.01 s') or 'steps' "
                          "(int >= 1)", "duration")
    if press is not None:
        n_steps = 1
    elif top.has("steps"):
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

    t_bond = _check_bond_time_step(bonds, x, r, rho, dt, ts)
    _check_walls(walls, paths, duration, float(r.min()))
    _check_particles(x, r, owner, walls, paths, frac)
    return RunConfig(
        path=None, text=text, raw=raw, sha256=hashlib.sha256(text.encode()).hexdigest(),
        seed=seed, threads=threads, materials=mats, walls=walls, pair_overrides=overrides,
        positions=x, radii=r, species=s, time_step=dt, n_steps=n_steps,
        record_every=record_every, gravity=tuple(float(v) for v in gravity), skin=skin,
        normal_model=models[0], rolling_model=models[1], max_overlap_fraction=frac,
        check_interval=check_interval, rayleigh_time_step=t_r, wall_paths=paths, bonds=bonds,
        bond_time_step=t_bond, press=press,
    )


def _check_bond_time_step(bonds, x, r, rho, dt, ts) -> float:
    """Critical step of the clusters' bond springs [s] (inf without bonds); a larger
    ``time_step`` is an error here, before any computation (the engine refuses it too)."""
    if bonds is None or bonds.n_bonds == 0:
        return math.inf
    from .bond_timestep import bond_critical_time_step

    mass = rho * 4.0 / 3.0 * math.pi * r**3
    crit = bond_critical_time_step(r, mass, 0.4 * mass * r**2, bonds.make(r))["critical"]
    if dt > crit:
        given = f"{ts}" if isinstance(ts, dict) else repr(ts)
        raise ConfigError(f"field 'time_step' = {given} ({dt:.4g} s) must be <= {crit:.4g} s, the "
                          "critical step of the clusters' bond springs (sqrt(m / sum k), physics "
                          f"§2.4); 0.1-0.3 of it is advised, e.g. '{0.2 * crit:.2g} s'", "time_step")
    return crit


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
            bonds=cfg.bonds.make(cfg.radii) if cfg.bonds is not None else None,
        )
    except (ValueError, SimulationError) as err:
        raise ConfigError(f"the engine rejects this set-up: {err}", None, where) from None
