"""Engine-neutral initial packing of the 'settle' / 'compress' speed benchmark.

N monodisperse spheres (radius r = 0.5 mm, d = 1 mm, density 1500 kg m-3) on a simple-cubic
lattice of spacing 1.1 d inside a cylindrical die of radius ``R_die = r (N / 1.8)^(1/3)`` (so
that the settled bed, solid fraction ~0.6 assumed, is about twice as high as wide):

- in-plane sites with ``sqrt(x^2 + y^2) <= R_die - r - 0.05 d``;
- first layer at ``z = r + 0.05 d``, layers filled bottom-up, the last layer a random subset
  (``rng.choice`` without replacement, sorted);
- then every coordinate jittered by ``U(-0.04 d, +0.04 d)``;
- random numbers from ``numpy.random.default_rng(seed)``, seed 12345 by default, drawn in exactly
  this order (so the packing is bit-identical to the LIGGGHTS baseline's ``make_bed.py``).

Zero initial velocities and spins; no overlaps.  Importable (:func:`make_bed`,
:func:`write_bed`) or a script::

    python benchmarks/bed.py N [--seed 12345] [--out benchmarks/out]

writes ``init_N.csv`` (``x,y,z,radius`` [m]), ``init_N.data`` (LAMMPS / LIGGGHTS data file,
``atom_style granular``: ``id type diameter density x y z``) and ``geom_N.env``
(shell-sourceable ``RDIE``, ``ZFILL``, ``BOX_XY``, ``BOX_ZHI``, ``PER_LAYER``, ``NLAYERS``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

RADIUS = 0.5e-3  # r [m]
DENSITY = 1500.0  # [kg m-3]
SEED = 12345


@dataclass
class Bed:
    """Initial packing.

    Attributes
    ----------
    positions : (n, 3) [m] sphere centres.
    radii : (n,) [m].
    die_radius : R_die [m].
    fill_top : highest sphere top, max(z) + r [m].
    box_xy : half-width of the LIGGGHTS simulation box, R_die + 2 d [m].
    box_zhi : top of the LIGGGHTS box, 1.3 fill_top + 5 d [m] (bottom at -2 d).
    per_layer : lattice sites per layer.
    n_layers : number of (partly) filled layers.
    seed : random seed used.
    """

    positions: np.ndarray
    radii: np.ndarray
    die_radius: float
    fill_top: float
    box_xy: float
    box_zhi: float
    per_layer: int
    n_layers: int
    seed: int

    @property
    def n(self) -> int:
        return self.positions.shape[0]


def die_radius(n: int, radius: float = RADIUS) -> float:
    """R_die = r (N / 1.8)^(1/3) [m]."""
    return radius * (n / 1.8) ** (1.0 / 3.0)


def make_bed(n: int, seed: int = SEED, radius: float = RADIUS) -> Bed:
    """Build the jittered simple-cubic packing of ``n`` spheres (see module docstring)."""
    if n < 1:
        raise ValueError(f"need at least one particle, got n={n}")
    d = 2.0 * radius
    spacing = 1.1 * d
    jitter = 0.04 * d
    r_die = die_radius(n, radius)
    rng = np.random.default_rng(seed)

    rmax = r_die - radius - 0.05 * d
    m = int(np.ceil(rmax / spacing)) + 1
    ii = np.arange(-m, m + 1)
    gx, gy = np.meshgrid(ii * spacing, ii * spacing, indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    keep = gx**2 + gy**2 <= rmax**2
    gx, gy = gx[keep], gy[keep]
    per_layer = gx.size
    n_layers = int(np.ceil(n / per_layer))
    z0 = radius + 0.05 * d
    layers = []
    for k in range(n_layers):
        z = z0 + k * spacing
        cnt = min(per_layer, n - k * per_layer)
        if cnt == per_layer:
            idx = np.arange(per_layer)
        else:
            idx = np.sort(rng.choice(per_layer, cnt, replace=False))
        layers.append(np.column_stack([gx[idx], gy[idx], np.full(cnt, z)]))
    pos = np.vstack(layers)
    pos += rng.uniform(-jitter, jitter, size=pos.shape)
    assert pos.shape[0] == n
    fill_top = float(pos[:, 2].max() + radius)
    return Bed(
        positions=pos,
        radii=np.full(n, radius),
        die_radius=r_die,
        fill_top=fill_top,
        box_xy=r_die + 2 * d,
        box_zhi=1.3 * fill_top + 5 * d,
        per_layer=per_layer,
        n_layers=n_layers,
        seed=seed,
    )


def write_bed(bed: Bed, out_dir: str | Path, density: float = DENSITY) -> dict[str, Path]:
    """Write ``init_N.data``, ``init_N.csv`` and ``geom_N.env`` into ``out_dir``.

    Returns the three paths keyed ``data``, ``csv``, ``env``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = bed.n
    d = 2.0 * bed.radii
    paths = {
        "data": out / f"init_{n}.data",
        "csv": out / f"init_{n}.csv",
        "env": out / f"geom_{n}.env",
    }
    bx, dmax = bed.box_xy, float(d.max())
    lines = [
        f"DEM benchmark bed N={n} seed={bed.seed} Rdie={bed.die_radius:.9e}\n\n",
        f"{n} atoms\n1 atom types\n\n",
        f"{-bx:.9e} {bx:.9e} xlo xhi\n{-bx:.9e} {bx:.9e} ylo yhi\n"
        f"{-2 * dmax:.9e} {bed.box_zhi:.9e} zlo zhi\n\n",
        "Atoms\n\n",
    ]
    lines += [
        f"{i} 1 {di:.9e} {density:.6f} {x:.9e} {y:.9e} {z:.9e}\n"
        for i, ((x, y, z), di) in enumerate(zip(bed.positions, d, strict=True), 1)
    ]
    paths["data"].write_text("".join(lines))
    np.savetxt(
        paths["csv"],
        np.column_stack([bed.positions, bed.radii]),
        delimiter=",",
        header="x,y,z,radius",
        comments="",
        fmt="%.9e",
    )
    paths["env"].write_text(
        f"RDIE={bed.die_radius:.9e}\nZFILL={bed.fill_top:.9e}\nBOX_XY={bed.box_xy:.9e}\n"
        f"BOX_ZHI={bed.box_zhi:.9e}\nPER_LAYER={bed.per_layer}\nNLAYERS={bed.n_layers}\n"
    )
    return paths


def read_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``init_N.csv``: returns positions (n, 3) [m] and radii (n,) [m]."""
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return a[:, :3].copy(), a[:, 3].copy()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("n", type=int, help="number of particles")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    a = ap.parse_args(argv)
    bed = make_bed(a.n, a.seed)
    write_bed(bed, a.out)
    print(
        f"N={bed.n} Rdie={bed.die_radius * 1e3:.3f} mm  per_layer={bed.per_layer} "
        f"layers={bed.n_layers} fill_top={bed.fill_top * 1e3:.2f} mm  "
        f"box_z={bed.box_zhi * 1e3:.1f} mm  -> {a.out}"
    )


if __name__ == "__main__":
    main()
