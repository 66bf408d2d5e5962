"""Compiled bond kernels: :func:`bond_forces` (update and failure) and :func:`gather_bond_forces`.

Model: the Potyondy & Cundall (2004) 3D parallel bond, identical to the EDEM "Bonding V2" model
with k_n = S_n, k_s = S_t and R_B = lambda min(r_i, r_j) (physics reference §2.1, §2.2).
Incremental update per step::

    A = pi R_B^2,  I = pi R_B^4 / 4,  J = pi R_B^4 / 2
    dF_n = -S_n A v_n dt     (scalar, compression-positive)
    dF_s = -S_t A v_t dt     (vector in the bond plane, on i)
    dM_n = -S_t J dtheta_n   (twist, along n, on i)
    dM_s = -S_n I dtheta_s   (bending, in the bond plane, on i),  dtheta = (w_i - w_j) dt

Before the increments, the stored shear force and bending moment are projected onto the current
bond plane and rescaled to their old magnitude, and the twisting moment is turned onto the current
n with its old magnitude and sign (the "rotate" of §2.1).  Failure (signed form of §2.1/§2.2)::

    sigma_max = -F_n / A + |M_s| R_B / I >= sigma_c   -> mode 1 (tension)
    tau_max   = |F_s| / A + |M_n| R_B / J >= tau_c    -> mode 2 (shear)

tested on the elastic state after the increments of the step; tension is checked first.  A broken
bond has its state zeroed, never acts again and never re-forms; its step, mode and position (the
bond centre) are recorded.

Conventions (physics §0): n = (x_i - x_j)/|x_i - x_j| points from j to i; v_n = v_rel . n is
negative while approaching.  The bond centre is the point that divides the centre distance d in
the ratio r_i : r_j, so the lever arms are l_i = d r_i/(r_i + r_j), l_j = d r_j/(r_i + r_j)
(l_i + l_j = d: angular momentum is conserved exactly; at touching, l_i = r_i; bonds act at gaps
d > r_i + r_j as well as overlaps).  v_rel = v_i - v_j - l_i (w_i x n) - l_j (w_j x n).
Force on i: (F_n + F_n^d) n + F_s + F_s^d; torque on i: -l_i n x (F_s + F_s^d) + M_n + M_s (+ damping
moments); on j: the opposite force, torque -l_j n x (F_s + F_s^d) - M.

Optional bond damping (§2.2, Guo et al. 2013 / LIGGGHTS form), per mode with ratio beta_b:
F_n^d = -2 beta_b sqrt(m* S_n A) v_n, F_s^d = -2 beta_b sqrt(m* S_t A) v_t,
M_n^d = -2 beta_b sqrt(I* S_t J) w_n, M_s^d = -2 beta_b sqrt(I* S_n I) w_s with m*, I* the reduced
mass and moment of inertia.  The damping terms are not stored and do not enter the break test.

Determinism: :func:`bond_forces` runs in parallel over bonds and writes each bond's two
contributions into its own row of ``out``; :func:`gather_bond_forces` runs in parallel over
particles and adds the rows of a particle's bonds in increasing bond order (per-particle CSR built
by :func:`dem.bond_model.make_bonds`).  No thread writes memory another thread writes, so results
are bitwise identical for any thread count.
"""

from __future__ import annotations

import math

from numba import prange

from .bond_model import B_AREA, B_DAMPING, B_INERTIA, B_POLAR, B_RADIUS, B_SIGMA_C, B_SN, B_ST, B_TAU_C
from .jit import parallel_kernel

__all__ = ["bond_forces", "gather_bond_forces"]


@parallel_kernel
def bond_forces(
    pos, vel, omega, radius, mass, inertia,
    bond_i, bond_j, table, fn, fs, mt, mb, intact, break_step, break_mode, break_pos,
    dt, step, out,
):  # fmt: skip
    """Update every intact bond by one step and write its contributions to ``out``.

    Call with the positions at the end of the step and the (half-step) velocities of the
    step, as the contact loop does.  ``out[b] = (F on i, T on i, F on j, T on j)``, zeros for
    broken bonds.  Returns the number of bonds that broke in this call (``step`` is recorded).
    """
    nb = bond_i.shape[0]
    n_broken = 0
    for b in prange(nb):
        for c in range(12):
            out[b, c] = 0.0
        if intact[b] == 0:
            continue
        i = bond_i[b]
        j = bond_j[b]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        dz = pos[i, 2] - pos[j, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        inv_d = 1.0 / d
        nx = dx * inv_d
        ny = dy * inv_d
        nz = dz * inv_d
        ri = radius[i]
        rj = radius[j]
        li = d * ri / (ri + rj)
        lj = d * rj / (ri + rj)
        wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
        wjx, wjy, wjz = omega[j, 0], omega[j, 1], omega[j, 2]
        vrx = vel[i, 0] - vel[j, 0] - li * (wiy * nz - wiz * ny) - lj * (wjy * nz - wjz * ny)
        vry = vel[i, 1] - vel[j, 1] - li * (wiz * nx - wix * nz) - lj * (wjz * nx - wjx * nz)
        vrz = vel[i, 2] - vel[j, 2] - li * (wix * ny - wiy * nx) - lj * (wjx * ny - wjy * nx)
        vn = vrx * nx + vry * ny + vrz * nz
        vtx = vrx - vn * nx
        vty = vry - vn * ny
        vtz = vrz - vn * nz
        wx = wix - wjx
        wy = wiy - wjy
        wz = wiz - wjz
        wn = wx * nx + wy * ny + wz * nz
        wnx = wn * nx
        wny = wn * ny
        wnz = wn * nz
        wsx = wx - wnx
        wsy = wy - wny
        wsz = wz - wnz

        sn = table[b, B_SN]
        st = table[b, B_ST]
        area = table[b, B_AREA]
        ib = table[b, B_INERTIA]
        jb = table[b, B_POLAR]
        rb = table[b, B_RADIUS]

        # rotate the stored vectors into the current bond frame, keeping their magnitude
        sx, sy, sz = fs[b, 0], fs[b, 1], fs[b, 2]
        mag2 = sx * sx + sy * sy + sz * sz
        if mag2 > 0.0:
            p = sx * nx + sy * ny + sz * nz
            sx -= p * nx
            sy -= p * ny
            sz -= p * nz
            q2 = sx * sx + sy * sy + sz * sz
            if q2 > 0.0:
                f = math.sqrt(mag2 / q2)
                sx *= f
                sy *= f
                sz *= f
        bx, by, bz = mb[b, 0], mb[b, 1], mb[b, 2]
        mag2 = bx * bx + by * by + bz * bz
        if mag2 > 0.0:
            p = bx * nx + by * ny + bz * nz
            bx -= p * nx
            by -= p * ny
            bz -= p * nz
            q2 = bx * bx + by * by + bz * bz
            if q2 > 0.0:
                f = math.sqrt(mag2 / q2)
                bx *= f
                by *= f
                bz *= f
        tx, ty, tz = mt[b, 0], mt[b, 1], mt[b, 2]
        tmag = math.sqrt(tx * tx + ty * ty + tz * tz)
        tw = tmag if tx * nx + ty * ny + tz * nz >= 0.0 else -tmag  # signed twist along n

        # increments (§2.1)
        fnb = fn[b] - sn * area * vn * dt
        sx -= st * area * vtx * dt
        sy -= st * area * vty * dt
        sz -= st * area * vtz * dt
        tw -= st * jb * wn * dt
        bx -= sn * ib * wsx * dt
        by -= sn * ib * wsy * dt
        bz -= sn * ib * wsz * dt

        # failure on the elastic state
        fsm = math.sqrt(sx * sx + sy * sy + sz * sz)
        mbm = math.sqrt(bx * bx + by * by + bz * bz)
        sigma = -fnb / area + mbm * rb / ib
        tau = fsm / area + abs(tw) * rb / jb
        mode = 0
        if sigma >= table[b, B_SIGMA_C]:
            mode = 1
        elif tau >= table[b, B_TAU_C]:
            mode = 2
        if mode != 0:
            intact[b] = 0
            break_step[b] = step
            break_mode[b] = mode
            break_pos[b, 0] = pos[j, 0] + lj * nx
            break_pos[b, 1] = pos[j, 1] + lj * ny
            break_pos[b, 2] = pos[j, 2] + lj * nz
            fn[b] = 0.0
            for c in range(3):
                fs[b, c] = 0.0
                mt[b, c] = 0.0
                mb[b, c] = 0.0
            n_broken += 1
            continue

        fn[b] = fnb
        fs[b, 0] = sx
        fs[b, 1] = sy
        fs[b, 2] = sz
        mt[b, 0] = tw * nx
        mt[b, 1] = tw * ny
        mt[b, 2] = tw * nz
        mb[b, 0] = bx
        mb[b, 1] = by
        mb[b, 2] = bz

        # optional damping (not stored, not in the break test)
        fnt = fnb
        ftx, fty, ftz = sx, sy, sz
        mx = tw * nx + bx
        my = tw * ny + by
        mz = tw * nz + bz
        beta = table[b, B_DAMPING]
        if beta > 0.0:
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            i_eff = inertia[i] * inertia[j] / (inertia[i] + inertia[j])
            fnt -= 2.0 * beta * math.sqrt(m_eff * sn * area) * vn
            gt = 2.0 * beta * math.sqrt(m_eff * st * area)
            ftx -= gt * vtx
            fty -= gt * vty
            ftz -= gt * vtz
            gtw = 2.0 * beta * math.sqrt(i_eff * st * jb)
            gb = 2.0 * beta * math.sqrt(i_eff * sn * ib)
            mx -= gtw * wnx + gb * wsx
            my -= gtw * wny + gb * wsy
            mz -= gtw * wnz + gb * wsz

        fx = fnt * nx + ftx
        fy = fnt * ny + fty
        fz = fnt * nz + ftz
        # n x F_s
        cx = ny * ftz - nz * fty
        cy = nz * ftx - nx * ftz
        cz = nx * fty - ny * ftx
        out[b, 0] = fx
        out[b, 1] = fy
        out[b, 2] = fz
        out[b, 3] = -li * cx + mx
        out[b, 4] = -li * cy + my
        out[b, 5] = -li * cz + mz
        out[b, 6] = -fx
        out[b, 7] = -fy
        out[b, 8] = -fz
        out[b, 9] = -lj * cx - mx
        out[b, 10] = -lj * cy - my
        out[b, 11] = -lj * cz - mz
    return n_broken


@parallel_kernel
def gather_bond_forces(p_start, p_bond, p_side, out, force, torque):
    """Add each particle's bond contributions to ``force, torque (n, 3)`` in bond order."""
    n = p_start.shape[0] - 1
    for p in prange(n):
        fx = force[p, 0]
        fy = force[p, 1]
        fz = force[p, 2]
        tx = torque[p, 0]
        ty = torque[p, 1]
        tz = torque[p, 2]
        for k in range(p_start[p], p_start[p + 1]):
            b = p_bond[k]
            o = 6 * p_side[k]
            fx += out[b, o + 0]
            fy += out[b, o + 1]
            fz += out[b, o + 2]
            tx += out[b, o + 3]
            ty += out[b, o + 4]
            tz += out[b, o + 5]
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = fz
        torque[p, 0] = tx
        torque[p, 1] = ty
        torque[p, 2] = tz

