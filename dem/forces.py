"""Force kernels: the particle-pair loop and the per-particle gather with walls and gravity.

Determinism: ``pair_forces`` runs in parallel over rows i of the half list.  It sums the
i-side contributions of a row in a local accumulator and stores the j-side contribution of
each pair in the output columns of its history row; ``particle_forces`` adds those in the
fixed order of the j-side index.  Wall loads are summed per fixed-size particle block, then
over blocks in order.  No thread ever adds into memory another thread writes, so the result
is bitwise identical for any thread count.
"""

import math

import numpy as np
from numba import literally, prange

from .contact_laws import H_ACTIVE, H_OUT, clear_history, contact_response
from .jit import parallel_kernel
from .wall_contact import wall_gap

BLOCK = 256  # particles per wall-load block


@parallel_kernel
def pair_forces(
    pos, vel, omega, radius, mass, inertia, species,
    row_start, pair_j, hist, table, normal_model, rolling_model, dt,
    force, torque,
):  # fmt: skip
    """Contact forces of all listed pairs.

    Writes ``force, torque (n, 3)``: the i-side sums; ``hist[k, H_OUT:H_OUT + 6] = (F on j, T on j)``.
    Separated pairs get zero output and their history cleared.
    """
    literally(normal_model)
    literally(rolling_model)
    n = pos.shape[0]
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        ri = radius[i]
        si = species[i]
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            rs = ri + radius[j]
            d2 = dx * dx + dy * dy + dz * dz
            if not d2 < rs * rs:  # (a NaN distance is no contact: a NaN stays where it is)
                if hist[k, H_ACTIVE] != 0.0:
                    clear_history(hist, k)
                for c in range(6):
                    hist[k, H_OUT + c] = 0.0
                continue
            rj = radius[j]
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            nx = dx * inv_d
            ny = dy * inv_d
            nz = dz * inv_d
            delta = rs - d
            li = ri - 0.5 * delta
            lj = rj - 0.5 * delta
            # v_rel = v_i - v_j - li (w_i x n) - lj (w_j x n)   (physics §0)
            wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
            wjx, wjy, wjz = omega[j, 0], omega[j, 1], omega[j, 2]
            vrx = vel[i, 0] - vel[j, 0] - li * (wiy * nz - wiz * ny) - lj * (wjy * nz - wjz * ny)
            vry = vel[i, 1] - vel[j, 1] - li * (wiz * nx - wix * nz) - lj * (wjz * nx - wjx * nz)
            vrz = vel[i, 2] - vel[j, 2] - li * (wix * ny - wiy * nx) - lj * (wjx * ny - wjy * nx)
            mi = mass[i]
            mj = mass[j]
            i_roll = 0.0
            if rolling_model != 0:
                i_roll = 1.0 / (1.0 / (inertia[i] + mi * ri * ri) + 1.0 / (inertia[j] + mj * rj * rj))
            gx, gy, gz, cx, cy, cz, mx, my, mz, _ = contact_response(
                normal_model, rolling_model, table, si, species[j], hist, k,
                nx, ny, nz, delta, ri * rj / rs, mi * mj / (mi + mj), i_roll,
                vrx, vry, vrz, wix - wjx, wiy - wjy, wiz - wjz, dt,
            )  # fmt: skip
            fx += gx
            fy += gy
            fz += gz
            tx += -li * cx + mx
            ty += -li * cy + my
            tz += -li * cz + mz
            hist[k, H_OUT + 0] = -gx
            hist[k, H_OUT + 1] = -gy
            hist[k, H_OUT + 2] = -gz
            hist[k, H_OUT + 3] = -lj * cx - mx
            hist[k, H_OUT + 4] = -lj * cy - my
            hist[k, H_OUT + 5] = -lj * cz - mz
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz


@parallel_kernel
def particle_forces(
    pos, vel, omega, radius, mass, inertia, species,
    jt_start, jt_pair, hist, force, torque,
    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
    normal_model, rolling_model, dt, gravity, external, block_load, kick_dt, drift, reference,
    half_skin2,
):  # fmt: skip
    """Complete the force on every particle and the load on every wall.

    Adds the j-side pair contributions, wall contacts, gravity and the applied forces
    ``external (n, 3)`` [N] to ``force, torque``, then
    applies the second half kick ``v += kick_dt F/m``, ``w += kick_dt T/I`` (``kick_dt`` =
    dt/2 in a step, 0 for a force evaluation alone).  With ``drift`` it goes on with the
    first half kick and the drift of the next step (the same operations in the same order as
    separate passes, so results are unchanged) and returns how many particles then moved more
    than skin/2 from ``reference`` (``half_skin2`` = (skin/2)^2); otherwise it returns 0.
    ``wall_hist (n * nw, N_HIST)`` holds particle-wall histories (row ``p * nw + w``; columns
    ``H_OUT:H_OUT + 3``: the force on the particle [N] while active) and
    ``wall_flag (n * nw,) uint8`` marks the active ones (a compact array to scan every step);
    ``block_load (n_block, nw, 6)`` receives each block's (force on wall, torque about the
    wall origin).
    """
    literally(normal_model)
    literally(rolling_model)
    n = pos.shape[0]
    nw = wall_kind.shape[0]
    nblock = (n + BLOCK - 1) // BLOCK
    exceed = 0
    for blk in prange(nblock):
        for w in range(nw):
            for c in range(6):
                block_load[blk, w, c] = 0.0
        for p in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            fx = force[p, 0]
            fy = force[p, 1]
            fz = force[p, 2]
            tx = torque[p, 0]
            ty = torque[p, 1]
            tz = torque[p, 2]
            for m in range(jt_start[p], jt_start[p + 1]):
                k = jt_pair[m]
                fx += hist[k, H_OUT + 0]
                fy += hist[k, H_OUT + 1]
                fz += hist[k, H_OUT + 2]
                tx += hist[k, H_OUT + 3]
                ty += hist[k, H_OUT + 4]
                tz += hist[k, H_OUT + 5]
            r = radius[p]
            x = pos[p, 0]
            y = pos[p, 1]
            z = pos[p, 2]
            for w in range(nw):
                hk = p * nw + w
                dist, nx, ny, nz, valid = wall_gap(wall_kind, wall_origin, wall_geom, w, x, y, z, r)
                if not valid or not dist < r:
                    if wall_flag[hk] != 0:
                        clear_history(wall_hist, hk)
                        wall_flag[hk] = 0
                    continue
                wall_flag[hk] = 1
                delta = r - dist
                li = r - 0.5 * delta
                wx, wy, wz = omega[p, 0], omega[p, 1], omega[p, 2]
                vrx = vel[p, 0] - wall_vel[w, 0] - li * (wy * nz - wz * ny)
                vry = vel[p, 1] - wall_vel[w, 1] - li * (wz * nx - wx * nz)
                vrz = vel[p, 2] - wall_vel[w, 2] - li * (wx * ny - wy * nx)
                m_p = mass[p]
                gx, gy, gz, cx, cy, cz, mx, my, mz, _ = contact_response(
                    normal_model, rolling_model, wall_table, w, species[p], wall_hist, hk,
                    nx, ny, nz, delta, r, m_p, inertia[p] + m_p * r * r,
                    vrx, vry, vrz, wx, wy, wz, dt,
                )  # fmt: skip
                fx += gx
                fy += gy
                fz += gz
                tx += -li * cx + mx
                ty += -li * cy + my
                tz += -li * cz + mz
                wall_hist[hk, H_OUT + 0] = gx  # force on the particle, for diagnostics
                wall_hist[hk, H_OUT + 1] = gy
                wall_hist[hk, H_OUT + 2] = gz
                # load on the wall: -F at the contact point and -M_roll, torque about the wall origin
                px = x - li * nx - wall_origin[w, 0]
                py = y - li * ny - wall_origin[w, 1]
                pz = z - li * nz - wall_origin[w, 2]
                block_load[blk, w, 0] -= gx
                block_load[blk, w, 1] -= gy
                block_load[blk, w, 2] -= gz
                block_load[blk, w, 3] -= py * gz - pz * gy + mx
                block_load[blk, w, 4] -= pz * gx - px * gz + my
                block_load[blk, w, 5] -= px * gy - py * gx + mz
            m_p = mass[p]
            fx += m_p * gravity[0] + external[p, 0]
            fy += m_p * gravity[1] + external[p, 1]
            fz += m_p * gravity[2] + external[p, 2]
            force[p, 0] = fx
            force[p, 1] = fy
            force[p, 2] = fz
            torque[p, 0] = tx
            torque[p, 1] = ty
            torque[p, 2] = tz
            # second half kick of velocity Verlet (fused here to save a pass over the
            # particles) and, with drift, the first half kick of the next step: the same
            # operation twice, in the order separate passes would apply it
            im = kick_dt / m_p
            ii = kick_dt / inertia[p]
            for _ in range(2 if drift else 1):
                vel[p, 0] += im * fx
                vel[p, 1] += im * fy
                vel[p, 2] += im * fz
                omega[p, 0] += ii * tx
                omega[p, 1] += ii * ty
                omega[p, 2] += ii * tz
            if drift:  # drift of the next step
                pos[p, 0] += dt * vel[p, 0]
                pos[p, 1] += dt * vel[p, 1]
                pos[p, 2] += dt * vel[p, 2]
                ex = pos[p, 0] - reference[p, 0]
                ey = pos[p, 1] - reference[p, 1]
                ez = pos[p, 2] - reference[p, 2]
                if ex * ex + ey * ey + ez * ez > half_skin2:
                    exceed += 1
    return exceed


def n_blocks(n: int) -> int:
    return (n + BLOCK - 1) // BLOCK


def empty_block_load(n: int, nw: int) -> np.ndarray:
    return np.zeros((n_blocks(n), max(nw, 0), 6))
