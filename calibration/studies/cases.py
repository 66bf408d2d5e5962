"""Run configs and simulations of the study cases (issue #7), at the calibrated parameters.

Study ``mixture`` (case ``mixture``): PGS and MCC granules (sphere clusters of sphere
primaries) MIXED in one die: the granule centres are placed at random without overlap
(:func:`dem.press.filling.place_spheres`) and dealt out to the two species at random
(``pgs_fraction`` of them PGS), each species one clusters block with ``centers``; the species,
the PGS-MCC pair and the bonds per species come from the blend template.

Study ``particles`` (cases ``quad``, ``triple``, ``dual``, ``spheroid``): granules of bonded
rigid multisphere primaries (:func:`dem.multisphere_clusters.build_multisphere_cluster`) of
one material; every primary has the volume of a sphere of ``primary_radius`` (equal-volume
primaries), overlapping members (``overlap_ratio``) and a 5-sphere prolate spheroid of
``spheroid_aspect``.

Study ``clusters`` (cases ``sphere``, ``cylinder``, ``cube``, ``rhombohedron``): granules of
sphere primaries with these outer shapes, each of the volume of the sphere of ``outer_size``.

Parameters: the template of the material (the mixture: the blend template), the study
overrides (scale, press stages), then the chosen (knee) parameters of every calibrated
material (``calibrated_values``); a parameter no material calibrates keeps its template value.
A ``particles.*`` target of material m is applied to the clusters block of species m only.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from calibration.dem_config import point_config
from calibration.pipeline.dem_stage import apply_overrides

STUDIES = {
    "mixture": ["mixture"],
    "particles": ["quad", "triple", "dual", "spheroid"],
    "clusters": ["sphere", "cylinder", "cube", "rhombohedron"],
}

__all__ = ["STUDIES", "calibrated_values", "case_config", "equal_volume_size", "multisphere_primary"]


def calibrated_values(config: dict, optimised: dict) -> dict:
    """``{material: {target: SI value}}`` of the chosen points, ``optimised = {material:
    path or open dataset of results/optimise/<material>.nc}``."""
    import xarray as xr

    from calibration.pipeline.settings import parameter_space
    from calibration.pipeline.verify_stage import chosen_values

    out = {}
    for m, src in optimised.items():
        ds = src if isinstance(src, xr.Dataset) else xr.open_dataset(src)
        try:
            out[m] = chosen_values(ds.load(), parameter_space(config["materials"][m]))
        finally:
            if ds is not src:
                ds.close()
    return out


def _apply_calibrated(cfg: dict, values: dict) -> dict:
    """Set the calibrated targets that apply to ``cfg`` (species, pairs and bonds present)."""
    names = [s["name"] for s in cfg["species"]]
    flat = {}
    for material, targets in values.items():
        for target, v in targets.items():
            if target.startswith("species."):
                if target.split(".")[1] in names:
                    flat[target] = v
            elif target.startswith("interactions["):
                pair = target[len("interactions[") : target.index("]")].split(",")
                if all(p.strip() in names for p in pair):
                    flat[target] = v
            elif target.startswith("particles.") and material in names:
                for k, block in enumerate(cfg["particles"]):
                    if block.get("species") == material:
                        flat[f"particles[{k}]." + target[len("particles.") :]] = v
            elif target.startswith("particles["):
                continue  # block indices of another template
            else:
                flat[target] = v
    return point_config(cfg, flat) if flat else cfg


def equal_volume_size(
    shape: str, sphere_radius: float, aspect_ratio: float = 1.0, angle: float = math.pi / 3
) -> float:
    """``outer_size`` of an outer shape of the volume of a sphere of ``sphere_radius`` [m]."""
    from dem.outer_shapes import OuterShape

    v1 = OuterShape(shape, 1.0, aspect_ratio, angle).volume
    return float(sphere_radius * (4.0 / 3.0 * math.pi / v1) ** (1.0 / 3.0))


def multisphere_primary(kind: str, radius: float, overlap_ratio: float, aspect: float):
    """The multisphere primary of ``kind`` with the volume of a sphere of ``radius`` [m]."""
    from dem.mass_properties import mass_properties
    from dem.multisphere import MultisphereShape

    def make(r):
        if kind == "spheroid":
            return MultisphereShape.spheroid(aspect_ratio=aspect, equatorial_radius=r, n_spheres=5)
        return getattr(MultisphereShape, kind)(r, overlap_ratio)

    v1 = mass_properties(make(1.0), 1.0, 30).volume
    return make(float(radius * (4.0 / 3.0 * math.pi / v1) ** (1.0 / 3.0)))


def _block(template_block: dict, species: str, scale: dict) -> dict:
    b = {k: copy.deepcopy(v) for k, v in template_block.items() if k not in ("random", "centers", "lattice")}
    b.update(
        species=species,
        outer_size=f"{scale['outer_size']:.6g} m",
        primary_radius=f"{scale['primary_radius']:.6g} m",
        target_solid_fraction=scale["target_solid_fraction"],
    )
    return b


def _scaled(template: dict, scale: dict, press: dict, extra: dict, seed: int) -> dict:
    cfg = copy.deepcopy(template)
    cfg["seed"] = int(seed)
    cfg.setdefault("press", {}).setdefault("tooling", {})
    cfg["press"]["tooling"]["diameter"] = f"{scale['die_diameter']:.6g} m"
    cfg["press"]["tooling"]["die_height"] = f"{scale['die_height']:.6g} m"
    return apply_overrides(apply_overrides(cfg, press), extra)


def case_config(study: str, case: str, template: dict, settings: dict, values: dict, seed: int) -> dict:
    """The run config dict of one case.  ``template``: the material's (blend for the mixture)
    template dict; ``settings``: ``config["studies"]``; ``values``: :func:`calibrated_values`.
    For study ``particles`` the clusters block is the sphere-primary stand-in that sets the
    tooling and materials; :func:`dem_studies_simulation` swaps in the multisphere granules."""
    scale, sub = dict(settings["scale"]), settings[study]
    if sub.get("die_diameter"):  # a study of larger granules in a wider die
        scale["die_diameter"] = float(sub["die_diameter"])
    cfg = _scaled(template, scale, settings["press"], sub.get("overrides") or {}, seed)
    count = int(sub["granules"])
    die_r = 0.5 * scale["die_diameter"]
    if study == "mixture":
        tb = {b["species"]: b for b in template["particles"]}
        bound = scale["outer_size"]
        rng = np.random.default_rng([seed, 7])
        centres = place_granules(seed, np.full(count, bound), die_r, scale["fill_height"])
        n_pgs = int(round(sub["pgs_fraction"] * count))
        species = rng.permutation(["pgs"] * n_pgs + ["mcc"] * (count - n_pgs))
        blocks = []
        for s in ("pgs", "mcc"):
            b = _block(tb[s], s, scale)
            b["centers"] = [[f"{v:.6g} m" for v in c] for c in centres[species == s]]
            if b["centers"]:
                blocks.append(b)
        cfg["particles"] = blocks
    else:
        b = _block(template["particles"][0], sub["material"], scale)
        if study == "clusters":
            angle = math.radians(float(sub.get("rhombohedron_angle", 60.0)))
            extra = {
                "cylinder": {"aspect_ratio": 1.0},
                "rhombohedron": {"angle": f"{math.degrees(angle):g} deg"},
            }
            extra = extra.get(case, {})
            size = equal_volume_size(case, scale["outer_size"], 1.0, angle)
            b.update(shape=case, outer_size=f"{size:.6g} m", **extra)
        r_bound = (
            scale["outer_size"]
            if study == "particles"
            else max(scale["outer_size"], _bounding_radius(case, scale["outer_size"], angle))
        )
        b["random"] = {
            "count": count,
            "cylinder_radius": f"{die_r:.6g} m",
            "z_min": "0 m",
            "z_max": f"{max(scale['fill_height'], 2.05 * r_bound):.6g} m",
        }
        if sub.get("placement", "bounding_sphere") != "bounding_sphere":
            b["random"]["overlap_check"] = sub["placement"]
        cfg["particles"] = [b]
        if study == "clusters":  # the block's own random placement: a seed that places them all
            return _placeable(_apply_calibrated(cfg, values), seed, scale["die_height"])
    return _apply_calibrated(cfg, values)


def place_granules(seed: int, bound, die_radius: float, height: float, tries: int = 50) -> np.ndarray:
    """Random non-overlapping centres of spheres of radii ``bound`` [m] in the die (z from 0 to
    ``height``), from ``default_rng([seed, 7, attempt])``: the first attempt that places all."""
    from dem.press.filling import place_spheres

    for attempt in range(tries):
        try:
            return place_spheres(np.random.default_rng([seed, 7, attempt]), bound, die_radius, 0.0, height)
        except ValueError as err:
            last = err
    raise ValueError(f"{last} (in {tries} attempts)")


def _placeable(cfg: dict, seed: int, die_height: float, tries: int = 20) -> dict:
    """``cfg`` with the clusters block ``seed`` of the first attempt whose random placement works,
    raising the placement height in steps up to 0.98 x the die height when none does."""
    from calibration.dem_config import placement_error

    block = cfg["particles"][0]
    z0 = float(block["random"]["z_max"].split()[0])
    for z_max in np.linspace(z0, max(z0, 0.98 * die_height), 4):
        block["random"]["z_max"] = f"{z_max:.6g} m"
        for attempt in range(tries):
            block["seed"] = int(seed) * 100 + attempt
            last = placement_error(cfg)
            if last is None:
                return cfg
    raise ValueError(f"no random placement of the granules found up to 0.98 x the die height: {last}")


def _bounding_radius(shape: str, sphere_radius: float, angle: float = math.pi / 3) -> float:
    """Circumradius of the equal-volume outer shape [m] (for the fill height)."""
    import itertools

    from dem.outer_shapes import OuterShape

    o = OuterShape(shape, equal_volume_size(shape, sphere_radius, 1.0, angle), 1.0, angle)
    if shape in ("cube", "rhombohedron"):
        e = o.edges()
        corners = itertools.product((-1, 1), repeat=3)
        return max(float(np.linalg.norm(0.5 * e @ np.array(c))) for c in corners)
    return float(o.size * (math.sqrt(1.0 + o.aspect_ratio**2) if shape == "cylinder" else 1.0))
