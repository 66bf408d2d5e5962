"""Write the punch mesh of the LIGGGHTS 'compress' deck: a flat square plate at z = 0.

Two triangles, half-width B [m], normal -z (facing the bed below).  The deck moves it to the
bed top (``mesh/surface/stress ... move 0 0 H0``).  The mesh must stay inside the simulation
box, so B = R_die + 1 mm (box half-width R_die + 2 mm)::

    python benchmarks/liggghts/make_punch_stl.py B punch.stl
"""

from __future__ import annotations

import sys
from pathlib import Path


def write_punch_stl(half_width: float, path: str | Path) -> Path:
    """Write the plate of half-width ``half_width`` [m] as ASCII STL to ``path``."""
    b = float(half_width)
    if not b > 0:
        raise ValueError(f"punch half-width must be > 0 m, got {b}")
    v = [(-b, -b, 0.0), (b, -b, 0.0), (b, b, 0.0), (-b, b, 0.0)]
    out = ["solid punch\n"]
    for tri in ((0, 2, 1), (0, 3, 2)):  # counter-clockwise seen from below: normal -z
        out.append("  facet normal 0 0 -1\n    outer loop\n")
        out += ["      vertex {:.9e} {:.9e} {:.9e}\n".format(*v[k]) for k in tri]
        out.append("    endloop\n  endfacet\n")
    out.append("endsolid punch\n")
    path = Path(path)
    path.write_text("".join(out))
    return path


if __name__ == "__main__":
    write_punch_stl(
        float(sys.argv[1]) if len(sys.argv) > 1 else 0.05,
        sys.argv[2] if len(sys.argv) > 2 else "punch.stl",
    )
