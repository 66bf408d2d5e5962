"""JSON-safe dictionaries of materials, interactions, walls and motions (for checkpoints)."""

from __future__ import annotations

import math
from dataclasses import asdict

from .materials import Interaction, Material
from .walls import Cylinder, Plane, Prescribed, Punch, Servo

_WALLS = {"plane": Plane, "cylinder": Cylinder, "punch": Punch}


def _num(x):
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    return x


def _unnum(x):
    return float(x) if isinstance(x, str) and x in ("inf", "-inf", "nan") else x


def material_to_dict(m: Material) -> dict:
    return asdict(m)


def material_from_dict(d: dict) -> Material:
    d = dict(d)
    d["interaction"] = Interaction(**d["interaction"])
    return Material(**d)


def motion_to_dict(m) -> dict:
    if isinstance(m, Servo):
        return {"type": "servo", **asdict(m)}
    return {"type": "prescribed", "segments": [[t, list(v)] for t, v in m.segments]}


def motion_from_dict(d: dict):
    if d["type"] == "servo":
        args = {k: v for k, v in d.items() if k != "type"}
        args["axis"] = tuple(args["axis"])
        return Servo(**args)
    return Prescribed([(t, tuple(v)) for t, v in d["segments"]])


def wall_to_dict(w) -> dict:
    kind = {Plane: "plane", Cylinder: "cylinder", Punch: "punch"}[type(w)]
    d = {"type": kind}
    for key, val in w.__dict__.items():
        if key == "material":
            d[key] = material_to_dict(val)
        elif key == "interactions":
            d[key] = {s: asdict(it) for s, it in val.items()}
        elif key == "motion":
            d[key] = motion_to_dict(val)
        elif isinstance(val, tuple):
            d[key] = [_num(v) for v in val]
        else:
            d[key] = _num(val)
    return d


def wall_from_dict(d: dict):
    d = dict(d)
    cls = _WALLS[d.pop("type")]
    d["material"] = material_from_dict(d["material"])
    d["interactions"] = {s: Interaction(**it) for s, it in d.get("interactions", {}).items()}
    d["motion"] = motion_from_dict(d["motion"])
    for key, val in list(d.items()):
        if isinstance(val, list):
            d[key] = tuple(_unnum(v) for v in val)
        else:
            d[key] = _unnum(val)
    return cls(**d)


def overrides_to_list(overrides: dict | None) -> list:
    return [[a, b, asdict(it)] for (a, b), it in (overrides or {}).items()]


def overrides_from_list(items: list) -> dict:
    return {(a, b): Interaction(**it) for a, b, it in items}
