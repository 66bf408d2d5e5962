"""Press run configs for design points: set parameters in a config dict by target paths.

A target path names one or several fields of a run config (as loaded by ``yaml.safe_load``):

===============================================  ==============================================
path                                             sets
===============================================  ==============================================
``seed``, ``time_step``, ``threads``             a top-level field
``species.pgs.shear_modulus``                    a field of species ``pgs`` (``species[0]``,
                                                 ``species[pgs]`` alike)
``species.pgs.interaction.pull_off_force``       an interaction field of species ``pgs``
``species.*.interaction.static_friction``        ... of every species
``particles.bonds.normal_stiffness``             every clusters block (``particles[0]...``: one)
``particles[0].bonds.critical_normal_stress``    block 0
``particles[1].random.count``                    a field of a block's ``random`` placement
``interactions[pgs,mcc].pull_off_force``         the pair override (added when missing)
``press.compaction.target_pressure``             a press-block field
``press.tooling.interactions.*.static_friction`` the punches, every entry (``'*'`` added)
``press.tooling.die_interactions.mcc.static_friction``  the die wall, one species
===============================================  ==============================================

Values are SI floats (ints for ``seed``, ``threads``, ``count``, ``check_every``...) and are
written with their SI unit (``1e9 Pa``, ``-9.2e-5 N``, ``2.42e9 N/m3``): the unit comes from
the field's dimension, taken from :data:`dem.config_species.INTERACTION_FIELDS` for
interaction fields and from the tables below for the others (:data:`FIELDS`).  Setting one
of a pair the config takes exactly one of (``shear_modulus`` / ``youngs_modulus``,
``target_pressure`` / ``target_thickness``) removes the other (:data:`EXCLUSIVE`).  A missing
``die_interactions`` starts as a copy of the punch ``interactions`` (the die wall uses those
when it has none).  An unknown path, field or species raises ValueError naming the path.
"""

from __future__ import annotations

import copy
import hashlib
import math
import os
import re
from pathlib import Path

import yaml

from dem.config_species import INTERACTION_FIELDS
from dem.units import DIMENSIONS, parse_unit

__all__ = ["FIELDS", "SI_UNITS", "format_value", "point_config", "read_value", "write_point_config"]

INT = "integer"
DL = "dimensionless"
SI_UNITS = {"length": "m", "time": "s", "velocity": "m/s", "acceleration": "m/s2", "force": "N",
            "pressure": "Pa", "stiffness_per_area": "N/m3", "density": "kg/m3", "surface_energy": "J/m2",
            "mass": "kg", "energy": "J", "angle": "rad", "frequency": "Hz"}  # fmt: skip
for _dim, _unit in SI_UNITS.items():  # each unit is SI (factor 1) and of its dimension (dem.units)
    assert parse_unit(_unit) == (1.0, DIMENSIONS[_dim][0]), _dim

_INTERACTION = {k: (dim if dim is not None else "stiffness") for k, (dim, *_) in INTERACTION_FIELDS.items()}
# context -> {field: dimension}: the scalar fields a target path may set
FIELDS = {
    "top": {"seed": INT, "threads": INT, "time_step": "time", "gravity": "acceleration"},
    "numerics": {"max_overlap_fraction": DL, "check_interval": INT},
    "species": {"density": "density", "shear_modulus": "pressure", "youngs_modulus": "pressure",
                "poisson_ratio": DL},
    "interaction": _INTERACTION,
    "particles": {"outer_size": "length", "aspect_ratio": DL, "angle": "angle", "primary_radius": "length",
                  "primary_radius_min": "length", "primary_radius_max": "length", "target_solid_fraction": DL,
                  "gap_tolerance": "length", "seed": INT, "count": INT, "radius": "length",
                  "radius_min": "length", "radius_max": "length", "cylinder_radius": "length",
                  "z_min": "length", "z_max": "length", "spacing_factor": DL, "jitter": DL},
    "bonds": {"normal_stiffness": "stiffness_per_area", "shear_stiffness": "stiffness_per_area",
              "critical_normal_stress": "pressure", "critical_shear_stress": "pressure",
              "radius_multiplier": DL, "damping_ratio": DL, "weibull_modulus": DL},
    "random": {"count": INT, "cylinder_radius": "length", "z_min": "length", "z_max": "length"},
    "press": {"mass_scaling": DL, "record_interval": "time", "force_chain_interval": "time",
              "check_every": INT},
    "tooling": {"diameter": "length", "die_height": "length", "cup_radius": "length"},
    "fill": {"energy_ratio": DL, "max_time": "time"},
    "compaction": {"speed": "velocity", "target_pressure": "pressure", "target_thickness": "length"},
    "unloading": {"speed": "velocity", "dwell_time": "time"},
    "ejection": {"speed": "velocity", "slide": DL},
    "rest": {"time": "time"},
    "hardness": {"plate_speed": "velocity", "max_travel": "length", "break_drop": DL},
}  # fmt: skip
# context -> {sub-block: (context, created when missing)}
SUBBLOCKS = {
    "top": {"numerics": ("numerics", True), "press": ("press", False)},
    "species": {"interaction": ("interaction", True)},
    "particles": {"bonds": ("bonds", False), "random": ("random", False)},
    "press": {"tooling": ("tooling", False), "fill": ("fill", True), "compaction": ("compaction", False),
              "unloading": ("unloading", True), "ejection": ("ejection", True), "rest": ("rest", True),
              "hardness": ("hardness", True)},
    "tooling": {"interactions": ("wallmap", True), "die_interactions": ("wallmap", True)},
}  # fmt: skip
# setting one of these removes the others of its group (the config takes exactly one)
EXCLUSIVE = {("species", "shear_modulus"): ("youngs_modulus",),
             ("species", "youngs_modulus"): ("shear_modulus",),
             ("compaction", "target_pressure"): ("target_thickness",),
             ("compaction", "target_thickness"): ("target_pressure", "branch_pressures"),
             ("particles", "primary_radius"): ("primary_radius_min", "primary_radius_max"),
             ("particles", "primary_radius_min"): ("primary_radius",),
             ("particles", "primary_radius_max"): ("primary_radius",)}  # fmt: skip
_TOKEN = re.compile(r"([^.\[\]]+)(?:\[([^\]]*)\])?(?:\.|$)")


def _num(v: float) -> str:
    """Shortest text that reads back as exactly ``v``: ``1e9``, ``2.42e9``, ``-9.2e-5``, ``0.165``."""
    v = float(v)
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e5:
        return repr(v)
    for p in range(17):
        m, e = f"{v:.{p}e}".split("e")
        if float(f"{m}e{e}") == v:
            return f"{m}e{int(e)}"
    return repr(v)


def format_value(value, dimension: str, slope_exponent: float = 1.5):
    """``value`` (SI) as a config entry: an int, a plain float (dimensionless) or ``"<v> <SI
    unit>"``; ``dimension`` from :data:`FIELDS` (EEPA ``stiffness``: ``N m-<n>``)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise ValueError(f"value {value!r} is not a finite number")
    if dimension == INT:
        if float(value) != int(value):
            raise ValueError(f"value {value!r} must be an integer")
        return int(value)
    if dimension == DL:
        return float(value)
    if dimension == "stiffness":
        return f"{_num(value)} N m-{slope_exponent:g}"
    return f"{_num(value)} {SI_UNITS[dimension]}"


def _fail(path: str, why: str) -> ValueError:
    return ValueError(f"target path '{path}': {why}")


def _tokens(path: str) -> list[tuple[str, str | None]]:
    out, pos = [], 0
    for m in _TOKEN.finditer(path):
        if m.start() != pos:
            break
        out.append((m.group(1).strip(), None if m.group(2) is None else m.group(2).strip()))
        pos = m.end()
    if pos != len(path) or not out or path.endswith("."):
        raise _fail(path, "cannot read it (expected names joined by '.', e.g. 'species.pgs.shear_modulus')")
    return out


def _species_names(cfg: dict) -> list[str]:
    return [s.get("name") for s in cfg.get("species") or [] if isinstance(s, dict)]


def _pick_species(cfg, sel: str, path: str) -> list[dict]:
    items = cfg.get("species")
    if not isinstance(items, list) or not items:
        raise _fail(path, "the config has no 'species' list")
    if sel == "*":
        return list(items)
    if sel.isdigit():
        if int(sel) >= len(items):
            raise _fail(path, f"species index {sel} out of range (the config has {len(items)})")
        return [items[int(sel)]]
    for s in items:
        if s.get("name") == sel:
            return [s]
    raise _fail(path, f"no species '{sel}' (known: {', '.join(map(str, _species_names(cfg)))})")


def _pick_particles(cfg, sel: str | None, path: str) -> list[dict]:
    items = cfg.get("particles")
    items = [items] if isinstance(items, dict) else items
    if not isinstance(items, list) or not items:
        raise _fail(path, "the config has no 'particles' blocks")
    if sel is None or sel == "*":
        clusters = [b for b in items if isinstance(b, dict) and b.get("generator") == "clusters"]
        if not clusters:
            raise _fail(path, "the config has no clusters block (give an index: particles[0]...)")
        return clusters
    if not sel.isdigit() or int(sel) >= len(items):
        raise _fail(path, f"particles[{sel}] does not exist (the config has {len(items)} block(s))")
    return [items[int(sel)]]


def _pick_pair(cfg, sel: str | None, path: str) -> list[dict]:
    names = [n.strip() for n in (sel or "").split(",")]
    if len(names) != 2 or not all(names):
        raise _fail(path, "interactions needs a pair: interactions[a,b]")
    known = _species_names(cfg)
    for n in names:
        if n not in known:
            raise _fail(path, f"no species '{n}' (known: {', '.join(map(str, known))})")
    items = cfg.setdefault("interactions", [])
    for item in items:
        if isinstance(item, dict) and sorted(map(str, item.get("pair", []))) == sorted(names):
            return [item]
    items.append({"pair": names})
    return [items[-1]]


def _pick_wall(cfg, node: dict, name: str, path: str) -> list[dict]:
    if name == "*":
        node.setdefault("*", {})
        return [v for v in node.values()]
    if name not in _species_names(cfg):
        raise _fail(path, f"no species '{name}' (known: '*', {', '.join(map(str, _species_names(cfg)))})")
    return [node.setdefault(name, {})]


def _resolve(cfg: dict, path: str) -> list[tuple[dict, str, str]]:
    """``[(container, field, context), ...]`` a target path names in ``cfg`` (which may gain
    empty sub-blocks on the way)."""
    toks = _tokens(path)
    nodes = [(cfg, "top")]
    i = 0
    while i < len(toks) - 1:
        name, sel = toks[i]
        nxt = []
        for node, ctx in nodes:
            if ctx == "top" and name == "species":
                if sel is None:
                    i += 1
                    if i >= len(toks) - 1:
                        raise _fail(path, "needs a species and a field: species.<name>.<field>")
                    sel = toks[i][0]
                nxt += [(s, "species") for s in _pick_species(cfg, sel, path)]
            elif ctx == "top" and name == "particles":
                nxt += [(b, "particles") for b in _pick_particles(cfg, sel, path)]
            elif ctx == "top" and name == "interactions":
                nxt += [(b, "interaction") for b in _pick_pair(cfg, sel, path)]
            elif ctx == "wallmap":
                nxt += [(b, "interaction") for b in _pick_wall(cfg, node, name, path)]
            elif name in SUBBLOCKS.get(ctx, {}) and sel is None:
                sub_ctx, create = SUBBLOCKS[ctx][name]
                sub = node.get(name)
                if sub is None and name == "die_interactions":
                    sub = node[name] = copy.deepcopy(node.get("interactions") or {})
                elif sub is None and create:
                    sub = node[name] = {}
                if not isinstance(sub, dict):
                    why = "is false (stage skipped)" if sub is False else "is missing from the template"
                    raise _fail(path, f"'{name}' {why}")
                nxt.append((sub, sub_ctx))
            else:
                known = sorted(SUBBLOCKS.get(ctx, {})) + (["species", "particles", "interactions"]
                                                          if ctx == "top" else [])  # fmt: skip
                raise _fail(path, f"unknown block '{name}{'' if sel is None else f'[{sel}]'}' in {ctx} "
                                  f"(known: {', '.join(known) or 'none'})")  # fmt: skip
        nodes = nxt
        i += 1
    field, sel = toks[-1]
    out = []
    for node, ctx in nodes:
        if ctx == "wallmap":
            raise _fail(path, f"'{toks[-2][0]}' needs a species or '*' before the field: "
                              f"{toks[-2][0]}.<species|*>.{field}")  # fmt: skip
        if sel is not None or field not in FIELDS[ctx]:
            raise _fail(path, f"unknown field '{field}' in {ctx} (known: {', '.join(sorted(FIELDS[ctx]))})")
        out.append((node, field, ctx))
    return out


def point_config(template: dict, values: dict) -> dict:
    """A deep copy of config dict ``template`` with ``values = {target path: SI value}`` set
    (module docstring); raises ValueError naming an unknown or bad path."""
    cfg = copy.deepcopy(template)
    if not isinstance(cfg, dict):
        raise ValueError("the template must be a config mapping")
    for path, value in values.items():
        for node, field, ctx in _resolve(cfg, str(path)):
            dim = FIELDS[ctx][field]
            try:
                node[field] = format_value(value, dim, float(node.get("slope_exponent", 1.5)))
            except ValueError as err:
                raise _fail(path, str(err)) from None
            for other in EXCLUSIVE.get((ctx, field), ()):
                node.pop(other, None)
    return cfg


def read_value(template: dict, path: str) -> float | None:
    """The SI value of target ``path`` in config dict ``template`` (the first field it names),
    or None where the template does not set it (e.g. the die wall's friction when only the
    punches have one)."""
    from dem.units import parse_quantity

    cfg = copy.deepcopy(template)
    for node, field, ctx in _resolve(cfg, str(path)):
        if field not in node:
            continue
        dim = FIELDS[ctx][field]
        if dim in (INT, DL):
            return float(node[field])
        expected = "N m-1.5" if dim == "stiffness" else dim
        return float(parse_quantity(node[field], expected, str(path)))
    return None


def write_point_config(template_path, values: dict, out_path) -> Path:
    """Write ``point_config(template, values)`` as YAML to ``out_path`` atomically, with a
    header naming the template, its SHA-256 and the values; relative ``path`` entries of file
    generators are made absolute (relative to the template's folder)."""
    template_path, out_path = Path(template_path), Path(out_path)
    text = template_path.read_text()
    cfg = point_config(yaml.safe_load(text), values)
    blocks = cfg.get("particles")
    for b in [blocks] if isinstance(blocks, dict) else blocks or []:
        if isinstance(b, dict) and b.get("generator") == "file" and not Path(str(b["path"])).is_absolute():
            b["path"] = str((template_path.parent / str(b["path"])).resolve())
    head = [f"# design point written by calibration.dem_config.write_point_config from {template_path}",
            f"# template sha256 {hashlib.sha256(text.encode()).hexdigest()}"]
    head += [f"#   {k} = {v!r}" for k, v in values.items()]
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.tmp{os.getpid()}")
    try:
        tmp.write_text("\n".join(head) + "\n" + yaml.safe_dump(cfg, sort_keys=False, allow_unicode=True))
        os.replace(tmp, out_path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return out_path


def placement_error(cfg: dict):
    """The :class:`dem.config.ConfigError` of ``cfg``'s random placement when it cannot place its
    objects (a die too full for its granules: "placed only 4 of 5 objects", "overlap"), None
    when ``cfg`` builds; any other config error is raised.  Builds the config (~1 s)."""
    from dem.config import ConfigError, config_from_dict

    try:
        config_from_dict(cfg)
    except ConfigError as err:
        if "overlap" not in str(err) and "placed only" not in str(err):
            raise
        return err
    return None
