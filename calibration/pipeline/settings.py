"""What the stages read from the workflow config (``workflow/schemas/config.schema.yaml``
documents every key): parameter spaces, the pressure grid, point names, seeds, the config hash
and the provenance attributes."""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np

from calibration.parameters import ParameterSpace

__all__ = [
    "RESPONSES",
    "config_sha256",
    "material_seed",
    "parameter_space",
    "point_names",
    "pressure_grid",
    "provenance",
    "split_points",
]

# response name: (variable on the grid, units, long name, objective name)
RESPONSES = {
    "tabletability": ("tensile_strength", "Pa", "tablet tensile strength", "tabletability_misfit"),
    "compressibility": (
        "volume_reduction",
        "1",
        "in-die volume reduction (V0 - V) / V0",
        "compressibility_misfit",
    ),
}
ROLES = ("train", "test")


def parameter_space(material: dict) -> ParameterSpace:
    """The calibrated parameters of one ``materials.<name>`` entry."""
    return ParameterSpace.from_dict(
        [
            {k: p[k] for k in ("name", "low", "high", "units", "scale", "target", "description")}
            for p in material["parameters"]
        ]
    )


def pressure_grid(config: dict) -> np.ndarray:
    """The fixed pressure grid (g,) [Pa] of every response curve, increasing."""
    grid = np.asarray(config["pressure_grid"], float)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0) or grid[0] <= 0:
        raise ValueError("pressure_grid must be at least two increasing positive pressures [Pa]")
    return grid


def point_names(config: dict) -> list[str]:
    """Design point names: ``train000``... then ``test000``... (the held-out points)."""
    d = config["design"]
    return [f"train{i:03d}" for i in range(d["n_train"])] + [f"test{i:03d}" for i in range(d["n_test"])]


def split_points(names) -> dict[str, list[int]]:
    """``{"train": [indices], "test": [indices]}`` of a list of point names."""
    return {role: [i for i, n in enumerate(names) if str(n).startswith(role)] for role in ROLES}


def material_seed(config: dict, kind: str, material: str) -> int:
    """Seed of stage ``kind`` (a key of ``seeds``) for ``material``: ``seeds.<kind>`` plus
    1000 times the material's position in ``materials`` (materials get independent streams,
    and adding a material leaves the others' seeds unchanged only if it is appended)."""
    return int(config["seeds"][kind]) + 1000 * list(config["materials"]).index(material)


def config_sha256(config: dict) -> str:
    """SHA-256 of the validated config (defaults filled), as canonical JSON."""
    text = json.dumps(config, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _git(root: Path, *args) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(root) -> dict:
    """``{"package_version", "git_revision"}`` of the project at ``root`` (``+dirty`` when the
    tracked files differ from the commit; ``unknown`` outside a git checkout)."""
    try:
        from importlib.metadata import version

        pkg = version("tabletdem")
    except Exception:  # not installed: read pyproject.toml
        import tomllib

        try:
            pkg = tomllib.loads((Path(root) / "pyproject.toml").read_text())["project"]["version"]
        except (OSError, KeyError, ValueError):
            pkg = "unknown"
    rev = _git(Path(root), "rev-parse", "HEAD") or "unknown"
    if rev != "unknown" and _git(Path(root), "status", "--porcelain", "--untracked-files=no"):
        rev += "+dirty"
    return {"package_version": pkg, "git_revision": rev}
