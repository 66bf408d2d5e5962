"""Sphere-wall contact geometry of the analytic primitives (see ``dem.walls`` for the layout)."""

import math

from .jit import inline_kernel
from .walls import CYLINDER, PLANE, PUNCH


@inline_kernel
def wall_gap(kind, origin, geom, w, x, y, z, r):
    """Distance from the point (x, y, z) to wall ``w`` and the unit normal into the particle side.

    Returns (distance [m], nx, ny, nz, valid).  ``valid`` is False where the wall has no surface
    facing the point (outside a punch face, beyond a die's height range, on a die axis) or,
    as a shortcut that skips the square root, where a sphere of radius ``r`` [m] cannot touch it.
    """
    ox = origin[w, 0]
    oy = origin[w, 1]
    oz = origin[w, 2]
    k = kind[w]
    if k == PLANE:
        nx = geom[w, 0]
        ny = geom[w, 1]
        nz = geom[w, 2]
        return (x - ox) * nx + (y - oy) * ny + (z - oz) * nz, nx, ny, nz, True
    if k == CYLINDER:
        rz = z - oz
        if rz < geom[w, 1] or rz > geom[w, 2]:
            return 0.0, 0.0, 0.0, 0.0, False
        dx = x - ox
        dy = y - oy
        rho2 = dx * dx + dy * dy
        inner = geom[w, 0] - r
        if inner > 0.0 and rho2 < inner * inner:
            return 0.0, 0.0, 0.0, 0.0, False
        rho = math.sqrt(rho2)
        if rho == 0.0:
            return 0.0, 0.0, 0.0, 0.0, False
        return geom[w, 0] - rho, -dx / rho, -dy / rho, 0.0, True
    if k == PUNCH:
        s = geom[w, 0]
        a = geom[w, 1]
        rc = geom[w, 2]
        dx = x - ox
        dy = y - oy
        rho2 = dx * dx + dy * dy
        if rc == 0.0:  # flat face
            if rho2 > a * a:
                return 0.0, 0.0, 0.0, 0.0, False
            return s * (z - oz), 0.0, 0.0, s, True
        # concave cup: sphere of radius rc centred on the axis at oz + s (rc - h)
        zc = oz + s * (rc - geom[w, 3])
        dz = z - zc
        inner = rc - r
        if rho2 + dz * dz < inner * inner:
            return 0.0, 0.0, 0.0, 0.0, False
        d = math.sqrt(rho2 + dz * dz)
        if d == 0.0 or -s * dz <= 0.0:
            return 0.0, 0.0, 0.0, 0.0, False
        if rc * math.sqrt(rho2) / d > a:  # the surface point lies beyond the face
            return 0.0, 0.0, 0.0, 0.0, False
        return rc - d, -dx / d, -dy / d, -dz / d, True
    return 0.0, 0.0, 0.0, 0.0, False
