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
n with its old magnitude and sign (the "rotate" of §2.1; it is stored as the signed scalar along
n, so it turns with n).  Failure (signed form of §2.1/§2.2)::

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

Storage (:mod:`dem.bond_model`): parameter sets with a per-bond set index (strengths per bond
where they scatter); R_B, A, I, J computed here from the radii; the state row per bond (F_n,
F_s, the signed twist along n, M_s); a broken bond's row holds its break record.

Determinism: :func:`bond_forces` runs in parallel over particles i and updates the bonds whose
first particle is i (bonds are sorted by i: a contiguous range), adding their force and torque
on i to i in increasing bond order and writing what j receives (force on i, torque on j) into
the bond's own row of ``out``; :func:`gather_bond_forces` then runs in parallel over particles
j and adds the rows of the bonds with that j in increasing bond order (per-particle CSR built by
:func:`dem.bond_model.make_bonds`).  No thread writes memory another thread reads or writes in
the same pass, so results are bitwise identical for any thread count.
"""

from __future__ import annotations

import math

from numba import prange

from .bond_model import (
    N_BOND_OUT,
    S_BREAK_MODE,
    S_BREAK_POS,
    S_BREAK_STEP,
    S_FN,
    S_FS,
    S_MB,
    S_MT,
    SET_DAMPING,
    SET_LAMBDA,
    SET_SIGMA_C,
    SET_SN,
    SET_ST,
    SET_TAU_C,
)
from .jit import kernel, parallel_kernel

__all__ = ["bond_forces", "gather_bond_forces"]


@kernel
def to_bond_plane(x, y, z, nx, ny, nz):
    """The vector (x, y, z) projected onto the plane normal to the unit n and rescaled to its
    old magnitude (the "rotate" of physics §2.1); unchanged if zero or parallel to n."""
    mag2 = x * x + y * y + z * z
    if mag2 > 0.0:
        p = x * nx + y * ny + z * nz
        x -= p * nx
        y -= p * ny
        z -= p * nz
        q2 = x * x + y * y + z * z
        if q2 > 0.0:
            f = math.sqrt(mag2 / q2)
            x *= f
            y *= f
            z *= f
    return x, y, z


@parallel_kernel
def bond_forces(
    pos, vel, omega, radius, mass, inertia,
    i_start, bond_j, set_index, sets, strength, state, intact, out,
    dt, step, force, torque,
):  # fmt: skip
    """Update every intact bond by one step; add its force and torque on i to ``force, torque``
    and write ``out[b] = (force on i, torque on j)`` (zeros for bonds that break).

    Call with the positions at the end of the step and the (half-step) velocities of the
    step, as the contact loop does, then :func:`gather_bond_forces` for the j side.  Returns
    the number of bonds that broke in this call (``step`` is recorded).
    """
    n = i_start.shape[0] - 1
    per_bond_strength = strength.shape[0] > 0
    n_broken = 0
    for i in prange(n):
        b0 = i_start[i]
        b1 = i_start[i + 1]
        if b0 == b1:
            continue
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        ri = radius[i]
        vix, viy, viz = vel[i, 0], vel[i, 1], vel[i, 2]
        wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
        fix = force[i, 0]
        fiy = force[i, 1]
        fiz = force[i, 2]
        tix = torque[i, 0]
        tiy = torque[i, 1]
        tiz = torque[i, 2]
        for b in range(b0, b1):
            if intact[b] == 0:
                continue
            j = bond_j[b]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            inv_d = 1.0 / d
            nx = dx * inv_d
            ny = dy * inv_d
            nz = dz * inv_d
            rj = radius[j]
            li = d * ri / (ri + rj)
            lj = d * rj / (ri + rj)
            wjx, wjy, wjz = omega[j, 0], omega[j, 1], omega[j, 2]
            vrx = vix - vel[j, 0] - li * (wiy * nz - wiz * ny) - lj * (wjy * nz - wjz * ny)
            vry = viy - vel[j, 1] - li * (wiz * nx - wix * nz) - lj * (wjz * nx - wjx * nz)
            vrz = viz - vel[j, 2] - li * (wix * ny - wiy * nx) - lj * (wjx * ny - wjy * nx)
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

            s = set_index[b]
            sn = sets[s, SET_SN]
            st = sets[s, SET_ST]
            # R_B, A, I, J as dem.bond_model.bond_geometry
            rb = sets[s, SET_LAMBDA] * min(ri, rj)
            r2 = rb * rb
            area = math.pi * r2
            ar2 = area * r2
            ib = 0.25 * ar2
            jb = 0.5 * ar2

            # rotate the stored vectors into the current bond frame, keeping their magnitude
            sx, sy, sz = to_bond_plane(state[b, S_FS], state[b, S_FS + 1], state[b, S_FS + 2], nx, ny, nz)
            bx, by, bz = to_bond_plane(state[b, S_MB], state[b, S_MB + 1], state[b, S_MB + 2], nx, ny, nz)
            tw = state[b, S_MT]  # signed twist along n: turns with n, keeping magnitude and sign

            # increments (§2.1)
            fnb = state[b, S_FN] - sn * area * vn * dt
            sx -= st * area * vtx * dt
            sy -= st * area * vty * dt
            sz -= st * area * vtz * dt
            tw -= st * jb * wn * dt
            bx -= sn * ib * wsx * dt
            by -= sn * ib * wsy * dt
            bz -= sn * ib * wsz * dt

            # failure on the elastic state
            if per_bond_strength:
                sigma_c = strength[b, 0]
                tau_c = strength[b, 1]
            else:
                sigma_c = sets[s, SET_SIGMA_C]
                tau_c = sets[s, SET_TAU_C]
            fsm = math.sqrt(sx * sx + sy * sy + sz * sz)
            mbm = math.sqrt(bx * bx + by * by + bz * bz)
            sigma = -fnb / area + mbm * rb / ib
            tau = fsm / area + abs(tw) * rb / jb
            mode = 0
            if sigma >= sigma_c:
                mode = 1
            elif tau >= tau_c:
                mode = 2
            if mode != 0:
                # the state is zero for good: the row keeps the break record instead
                intact[b] = 0
                for c in range(8):
                    state[b, c] = 0.0
                state[b, S_BREAK_STEP] = float(step)
                state[b, S_BREAK_POS] = pos[j, 0] + lj * nx
                state[b, S_BREAK_POS + 1] = pos[j, 1] + lj * ny
                state[b, S_BREAK_POS + 2] = pos[j, 2] + lj * nz
                state[b, S_BREAK_MODE] = float(mode)
                for c in range(N_BOND_OUT):
                    out[b, c] = 0.0
                n_broken += 1
                continue

            state[b, S_FN] = fnb
            state[b, S_FS] = sx
            state[b, S_FS + 1] = sy
            state[b, S_FS + 2] = sz
            state[b, S_MT] = tw
            state[b, S_MB] = bx
            state[b, S_MB + 1] = by
            state[b, S_MB + 2] = bz

            # optional damping (not stored, not in the break test)
            fnt = fnb
            ftx, fty, ftz = sx, sy, sz
            mx = tw * nx + bx
            my = tw * ny + by
            mz = tw * nz + bz
            beta = sets[s, SET_DAMPING]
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
            fix += fx
            fiy += fy
            fiz += fz
            tix += -li * cx + mx
            tiy += -li * cy + my
            tiz += -li * cz + mz
            out[b, 0] = fx
            out[b, 1] = fy
            out[b, 2] = fz
            out[b, 3] = -lj * cx - mx
            out[b, 4] = -lj * cy - my
            out[b, 5] = -lj * cz - mz
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
        torque[i, 0] = tix
        torque[i, 1] = tiy
        torque[i, 2] = tiz
    return n_broken


@parallel_kernel
def gather_bond_forces(j_start, j_bond, intact, out, force, torque):
    """Add each particle's j-side bond contributions (-F_i, T_j) to ``force, torque (n, 3)``
    in bond order (the i side was added by :func:`bond_forces`)."""
    n = j_start.shape[0] - 1
    for p in prange(n):
        k0 = j_start[p]
        k1 = j_start[p + 1]
        if k0 == k1:
            continue
        fx = force[p, 0]
        fy = force[p, 1]
        fz = force[p, 2]
        tx = torque[p, 0]
        ty = torque[p, 1]
        tz = torque[p, 2]
        for k in range(k0, k1):
            b = j_bond[k]
            if intact[b] == 0:
                continue
            fx -= out[b, 0]
            fy -= out[b, 1]
            fz -= out[b, 2]
            tx += out[b, 3]
            ty += out[b, 4]
            tz += out[b, 5]
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = fz
        torque[p, 0] = tx
        torque[p, 1] = ty
        torque[p, 2] = tz
