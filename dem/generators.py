"""Initial particle packings: plain numpy functions, reproducible from a ``numpy.random.Generator``.

Every length is in metres.  Each generator returns ``(positions (n, 3) [m], radii (n,) [m])``;
species are assigned afterwards with :func:`assign_species`.  Generated spheres never overlap
each other (they may touch the walls only if the caller asks for it).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

__all__ = [
    "GeneratorError",
    "assign_species",
    "draw_radii",
    "lattice_in_cylinder",
    "random_in_cylinder",
    "read_particle_csv",
]

CSV_COLUMNS = ("x_m", "y_m", "z_m", "radius_m", "species")


class GeneratorError(ValueError):
    """A packing cannot be made as asked (too many particles for the space, bad file)."""


def draw_radii(rng: np.random.Generator, count: int, radius_min: float, radius_max: float):
    """``count`` radii [m] uniform in ``[radius_min, radius_max]`` (equal bounds: monodisperse)."""
    if radius_max == radius_min:
        return np.full(count, float(radius_min))
    return rng.uniform(radius_min, radius_max, count)


def _layer_sites(a: float, reach: float, shifted: bool) -> np.ndarray:
    """(k, 2) points of a square grid of spacing ``a`` (shifted by a/2 in x and y) within
    ``reach`` of the origin."""
    n = int(math.floor(reach / a)) + 1
    off = 0.5 * a if shifted else 0.0
    g = np.arange(-n, n + 1) * a + off
    gx, gy = np.meshgrid(g, g, indexing="ij")
    keep = gx**2 + gy**2 <= reach**2 * (1 + 1e-12)
    return np.column_stack([gx[keep], gy[keep]])


def lattice_in_cylinder(
    rng: np.random.Generator,
    count: int,
    radius_min: float,
    radius_max: float,
    cylinder_radius: float,
    z_min: float,
    z_max: float = math.inf,
    center=(0.0, 0.0),
    spacing_factor: float = 1.1,
    jitter: float = 0.04,
    arrangement: str = "cubic",
):
    """Lattice filling a vertical cylinder from ``z_min`` upwards, layer by layer.

    Parameters
    ----------
    rng : numpy Generator; draws radii, jitter and which sites of the top layer are used.
    count : number of spheres.
    radius_min, radius_max : radius bounds [m], uniform distribution.
    cylinder_radius : radius of the cylinder [m]; sphere surfaces stay inside it.
    z_min, z_max : the lowest sphere bottom and the highest allowed sphere top [m].
    center : (x, y) of the cylinder axis [m].
    spacing_factor : nearest-site distance / largest diameter, >= 1.
    jitter : largest random displacement of a site / largest diameter, in
        ``[0, (spacing_factor - 1) / 2]`` so that spheres never overlap.
    arrangement : ``"cubic"`` (simple cubic: columns of spheres, solid fraction ~0.52 /
        spacing_factor^3 for equal spheres) or ``"fcc"`` (square layers, every other one shifted
        by half a spacing, layer distance spacing / sqrt(2): each sphere rests in a hollow,
        ~0.74 / spacing_factor^3).

    Returns
    -------
    positions (count, 3) [m], radii (count,) [m].  Layers fill bottom-up; the sites of the
    last, partial layer are chosen at random.

    Raises
    ------
    GeneratorError if no site fits in the cylinder or the layers would pass ``z_max``.
    """
    if arrangement not in ("cubic", "fcc"):
        raise GeneratorError(f"arrangement must be 'cubic' or 'fcc', got {arrangement!r}")
    d = 2.0 * radius_max
    a = spacing_factor * d
    h = a if arrangement == "cubic" else a / math.sqrt(2.0)  # distance between layers
    reach = cylinder_radius - radius_max - jitter * d  # largest distance of a centre from the axis
    if reach < 0:
        raise GeneratorError(
            f"no lattice site fits: cylinder_radius {cylinder_radius:g} m is smaller than one "
            f"sphere of radius {radius_max:g} m plus jitter"
        )
    layers = [_layer_sites(a, reach, False), _layer_sites(a, reach, arrangement == "fcc")]
    z0 = z_min + radius_max + jitter * d
    sites, left, k = [], count, 0
    while left > 0:
        xy = layers[k % 2]
        if len(xy) == 0:
            raise GeneratorError(f"no lattice site fits in cylinder_radius {cylinder_radius:g} m")
        z = z0 + k * h
        if z + radius_max + jitter * d > z_max:
            raise GeneratorError(
                f"{count} spheres need more than {k} layers: layer {k + 1} would reach z = "
                f"{z + radius_max + jitter * d:.6g} m, above z_max = {z_max:.6g} m "
                f"({count - left} fit)"
            )
        if left < len(xy):
            xy = xy[np.sort(rng.choice(len(xy), left, replace=False))]
        sites.append(np.column_stack([xy, np.full(len(xy), z)]))
        left -= len(xy)
        k += 1
    pos = np.vstack(sites)
    pos[:, 0] += center[0]
    pos[:, 1] += center[1]
    if jitter > 0:
        # uniform in a ball of radius jitter * d
        v = rng.normal(size=(count, 3))
        v /= np.linalg.norm(v, axis=1)[:, None]
        pos += v * (jitter * d * rng.uniform(size=count) ** (1.0 / 3.0))[:, None]
    return pos, draw_radii(rng, count, radius_min, radius_max)


def random_in_cylinder(
    rng: np.random.Generator,
    count: int,
    radius_min: float,
    radius_max: float,
    cylinder_radius: float,
    z_min: float,
    z_max: float,
    center=(0.0, 0.0),
    max_attempts: int = 200,
    existing=None,
):
    """Random sequential placement of non-overlapping spheres inside a cylinder section.

    Parameters
    ----------
    rng : numpy Generator (radii and trial positions).
    count : number of spheres.
    radius_min, radius_max : radius bounds [m], uniform distribution.
    cylinder_radius : [m]; sphere surfaces stay inside.
    z_min, z_max : bottom and top of the region [m]; sphere surfaces stay inside.
    center : (x, y) of the axis [m].
    max_attempts : trial positions per sphere before giving up.
    existing : optional ``(positions (k, 3), radii (k,))`` that new spheres must not overlap.

    Returns
    -------
    positions (count, 3) [m], radii (count,) [m], largest first.

    Raises
    ------
    GeneratorError naming how many spheres were placed when one cannot be placed.
    """
    radii = np.sort(draw_radii(rng, count, radius_min, radius_max))[::-1].copy()
    grid: dict[tuple, list[int]] = {}
    ex_pos = np.zeros((0, 3)) if existing is None else np.asarray(existing[0], float)
    ex_rad = np.zeros(0) if existing is None else np.asarray(existing[1], float)
    all_pos = list(ex_pos)
    all_rad = list(ex_rad)
    cell = 2.0 * max(radius_max, ex_rad.max(initial=0.0))  # any overlap lies in the 27 cells
    reach_cell = 1

    def key(p):
        return (int(math.floor(p[0] / cell)), int(math.floor(p[1] / cell)), int(math.floor(p[2] / cell)))

    for i, p in enumerate(all_pos):
        grid.setdefault(key(p), []).append(i)
    out = np.zeros((count, 3))
    for n, r in enumerate(radii):
        rr = cylinder_radius - r
        lo, hi = z_min + r, z_max - r
        if rr < 0 or hi < lo:
            raise GeneratorError(
                f"a sphere of radius {r:g} m does not fit in the cylinder (radius "
                f"{cylinder_radius:g} m, z {z_min:g}..{z_max:g} m); placed {n} of {count}"
            )
        for _ in range(max_attempts):
            rho = rr * math.sqrt(rng.uniform())
            phi = rng.uniform(0.0, 2.0 * math.pi)
            p = np.array(
                [center[0] + rho * math.cos(phi), center[1] + rho * math.sin(phi), rng.uniform(lo, hi)]
            )
            kx, ky, kz = key(p)
            ok = True
            for dx in range(-reach_cell, reach_cell + 1):
                for dy in range(-reach_cell, reach_cell + 1):
                    for dz in range(-reach_cell, reach_cell + 1):
                        for j in grid.get((kx + dx, ky + dy, kz + dz), ()):
                            q = all_pos[j]
                            lim = r + all_rad[j]
                            if (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 + (p[2] - q[2]) ** 2 < lim * lim:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                grid.setdefault((kx, ky, kz), []).append(len(all_pos))
                all_pos.append(p)
                all_rad.append(r)
                out[n] = p
                break
        else:
            raise GeneratorError(
                f"could place only {n} of {count} spheres without overlap after {max_attempts} "
                f"attempts for the next one; enlarge the region (z_max) or lower count"
            )
    return out, radii


def assign_species(rng: np.random.Generator, count: int, fractions: dict[int, float]) -> np.ndarray:
    """Species index per sphere: exact counts from number ``fractions`` (largest remainder),
    in a random order.  ``fractions`` maps species index to a weight; weights are normalised."""
    keys = sorted(fractions)
    w = np.array([fractions[k] for k in keys], float)
    w = w / w.sum()
    raw = w * count
    n = np.floor(raw).astype(int)
    for i in np.argsort(-(raw - n), kind="stable")[: count - n.sum()]:
        n[i] += 1
    sp = np.repeat(np.array(keys, np.int64), n)
    if len(keys) > 1:
        rng.shuffle(sp)
    return sp


def read_particle_csv(path: Path):
    """Read a particle CSV with header ``x_m,y_m,z_m,radius_m,species``.

    Returns ``(positions (n, 3) [m], radii (n,) [m], species names (n,) list[str])``.
    ``species`` holds species names (an integer is read as the species' index, as a string).
    """
    with open(path, newline="") as fh:
        reader = csv.DictReader(row for row in fh if row.strip() and not row.startswith("#"))
        cols = [c.strip() for c in (reader.fieldnames or [])]
        missing = [c for c in CSV_COLUMNS if c not in cols]
        if missing:
            raise GeneratorError(
                f"{path}: missing column(s) {missing}; the header must be {','.join(CSV_COLUMNS)}"
            )
        pos, rad, names = [], [], []
        for line, row in enumerate(reader, start=2):
            row = {k.strip(): (v or "").strip() for k, v in row.items() if k}
            try:
                pos.append([float(row["x_m"]), float(row["y_m"]), float(row["z_m"])])
                rad.append(float(row["radius_m"]))
            except ValueError:
                raise GeneratorError(f"{path}, row {line}: not a number in {row}") from None
            names.append(row["species"])
    if not pos:
        raise GeneratorError(f"{path}: no particle rows")
    radii = np.array(rad)
    bad = np.flatnonzero(~(radii > 0))
    if len(bad):
        raise GeneratorError(f"{path}: radius_m must be > 0 m (row {bad[0] + 2}: {radii[bad[0]]})")
    positions = np.array(pos)
    if not np.isfinite(positions).all():
        raise GeneratorError(f"{path}: positions must be finite")
    return positions, radii, names
