"""Species, pair-interaction overrides and materials of a run config (see :mod:`dem.config`).

Parses ``species`` blocks and wall ``material`` blocks into :class:`~dem.materials.Material`,
``interaction`` fields (checked against the contact models) into
:class:`~dem.materials.Interaction`, the ``interactions`` pair overrides, and resolves species
names with a did-you-mean suggestion.
"""

from __future__ import annotations

import difflib
from dataclasses import fields

from .config_fields import INF, _Block
from .materials import Interaction, Material
from .units import ConfigError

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
MATERIAL_KEYS = ("density", "shear_modulus", "youngs_modulus", "poisson_ratio")

assert set(INTERACTION_FIELDS) == {f.name for f in fields(Interaction)}, "Interaction drifted"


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
