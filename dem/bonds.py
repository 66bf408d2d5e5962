"""Parallel bonds between primary spheres (physics reference §2.1, §2.2, §2.4).

Model: the Potyondy & Cundall (2004) 3D parallel bond, identical to the EDEM "Bonding V2" model
with k_n = S_n, k_s = S_t and R_B = lambda min(r_i, r_j).  Incremental update per step::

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
by :func:`make_bonds`).  No thread writes memory another thread writes, so results are bitwise
identical for any thread count.

Engine integration (bonds in ``dem.integrator``'s step loop, overlay with the base contact model,
bond formation from a contact radius, output) is a later step; :func:`integrate_bonded` is a small
test driver with bond forces only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import prange

from .jit import parallel_kernel

# Columns of the bond parameter table ``table (n_bonds, N_BOND_PARAM)``.
B_SN = 0  # normal stiffness per unit area S_n [N m-3]
B_ST = 1  # shear stiffness per unit area S_t [N m-3]
B_SIGMA_C = 2  # critical normal (tensile) stress sigma_c [Pa]
B_TAU_C = 3  # critical shear stress tau_c [Pa]
B_RADIUS = 4  # bond radius R_B = lambda min(r_i, r_j) [m]
B_AREA = 5  # A = pi R_B^2 [m2]
B_INERTIA = 6  # I = pi R_B^4 / 4 [m4] (bending)
B_POLAR = 7  # J = pi R_B^4 / 2 [m4] (twist)
B_DAMPING = 8  # bond damping ratio beta_b [1]
N_BOND_PARAM = 9

# Break modes.
BREAK_NONE, BREAK_TENSION, BREAK_SHEAR = 0, 1, 2

# Columns of the per-bond output ``out (n_bonds, N_BOND_OUT)``.
O_FORCE_I = 0  # force on i (3) [N]
O_TORQUE_I = 3  # torque on i (3) [N m]
O_FORCE_J = 6  # force on j (3) [N]
O_TORQUE_J = 9  # torque on j (3) [N m]
N_BOND_OUT = 12


def bond_table(radius_i, radius_j, normal_stiffness, shear_stiffness, sigma_c, tau_c,
               radius_multiplier=1.0, damping_ratio=0.0) -> np.ndarray:  # fmt: skip
    """Parameter table ``(n_bonds, N_BOND_PARAM)`` from per-bond (or scalar, broadcast) values.

    ``radius_i, radius_j`` [m]: the bonded spheres' radii; ``normal_stiffness, shear_stiffness``
    S_n, S_t [N m-3]; ``sigma_c, tau_c`` [Pa]; ``radius_multiplier`` lambda [1];
    ``damping_ratio`` beta_b [1].
    """
    ri = np.atleast_1d(np.asarray(radius_i, dtype=np.float64))
    rj = np.atleast_1d(np.asarray(radius_j, dtype=np.float64))
    nb = ri.shape[0]
    cols = [np.broadcast_to(np.asarray(v, dtype=np.float64), (nb,))
            for v in (normal_stiffness, shear_stiffness, sigma_c, tau_c, radius_multiplier,
                      damping_ratio)]  # fmt: skip
    sn, st, sc, tc, lam, beta = cols
    for name, v in (("normal_stiffness", sn), ("shear_stiffness", st), ("sigma_c", sc),
                    ("tau_c", tc), ("radius_multiplier", lam)):  # fmt: skip
        if np.any(~(v > 0)):
            raise ValueError(f"{name} must be > 0")
    if np.any(~(beta >= 0)):
        raise ValueError("damping_ratio must be >= 0")
    rb = lam * np.minimum(ri, rj)
    table = np.empty((nb, N_BOND_PARAM))
    table[:, B_SN] = sn
    table[:, B_ST] = st
    table[:, B_SIGMA_C] = sc
    table[:, B_TAU_C] = tc
    table[:, B_RADIUS] = rb
    table[:, B_AREA] = math.pi * rb**2
    table[:, B_INERTIA] = math.pi * rb**4 / 4.0
    table[:, B_POLAR] = math.pi * rb**4 / 2.0
    table[:, B_DAMPING] = beta
    return table


# The brief's name for the parameter table builder.
BondTable = bond_table


@dataclass
class Bonds:
    """Bonds as structure-of-arrays, sorted by (i, j) with i < j.

    Parameters: ``i, j (nb,) int64``, ``table (nb, N_BOND_PARAM)``.
    State (mutated in place by :func:`bond_forces`): ``fn (nb,)`` normal force [N]
    (compression-positive), ``fs (nb, 3)`` shear force on i [N], ``mt (nb, 3)`` twisting
    moment on i [N m], ``mb (nb, 3)`` bending moment on i [N m], ``intact (nb,) uint8``,
    ``break_step (nb,) int64`` (-1 while intact), ``break_mode (nb,) int8`` (BREAK_*),
    ``break_pos (nb, 3)`` bond centre at breakage [m].
    Gather index (CSR over particles): particle p's bonds are ``p_bond[p_start[p]:p_start[p+1]]``
    in increasing order, ``p_side`` = 0 where p is the bond's i, 1 where it is its j.
    ``out (nb, N_BOND_OUT)``: per-bond force/torque contributions of the last evaluation.
    """

    i: np.ndarray
    j: np.ndarray
    table: np.ndarray
    p_start: np.ndarray
    p_bond: np.ndarray
    p_side: np.ndarray
    fn: np.ndarray = field(default=None)
    fs: np.ndarray = field(default=None)
    mt: np.ndarray = field(default=None)
    mb: np.ndarray = field(default=None)
    intact: np.ndarray = field(default=None)
    break_step: np.ndarray = field(default=None)
    break_mode: np.ndarray = field(default=None)
    break_pos: np.ndarray = field(default=None)
    out: np.ndarray = field(default=None)

    def __post_init__(self):
        nb = self.i.shape[0]
        if self.fn is None:
            self.fn = np.zeros(nb)
            self.fs = np.zeros((nb, 3))
            self.mt = np.zeros((nb, 3))
            self.mb = np.zeros((nb, 3))
            self.intact = np.ones(nb, dtype=np.uint8)
            self.break_step = np.full(nb, -1, dtype=np.int64)
            self.break_mode = np.zeros(nb, dtype=np.int8)
            self.break_pos = np.zeros((nb, 3))
            self.out = np.zeros((nb, N_BOND_OUT))

    @property
    def n_bonds(self) -> int:
        return int(self.i.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.p_start.shape[0] - 1)

    def state_arrays(self) -> tuple:
        """The arguments of :func:`bond_forces` after the particle arrays, in order."""
        return (self.i, self.j, self.table, self.fn, self.fs, self.mt, self.mb, self.intact,
                self.break_step, self.break_mode, self.break_pos)  # fmt: skip

    def gather_arrays(self) -> tuple:
        return (self.p_start, self.p_bond, self.p_side, self.out)

    def kernel_arrays(self) -> tuple:
        """The ``bonds`` tuple of ``dem.integrator.compute_forces``."""
        return (*self.state_arrays(), self.out, self.p_start, self.p_bond, self.p_side)


def make_bonds(i, j, radius, normal_stiffness, shear_stiffness, sigma_c, tau_c,
               radius_multiplier=1.0, damping_ratio=0.0, n_particles=None) -> Bonds:  # fmt: skip
    """Bonds between particles ``i[b]`` and ``j[b]`` (any order; stored with i < j, sorted).

    Per-bond parameters may be scalars or arrays aligned with the given ``i, j`` (they are
    permuted with the bonds).  ``radius (n,)`` [m] gives R_B = lambda min(r_i, r_j).
    New bonds are stress-free (zero force and moments) in the current configuration.
    """
    radius = np.asarray(radius, dtype=np.float64)
    n = radius.shape[0] if n_particles is None else int(n_particles)
    a = np.atleast_1d(np.asarray(i, dtype=np.int64))
    b = np.atleast_1d(np.asarray(j, dtype=np.int64))
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("i and j must be 1-D arrays of the same length")
    if np.any(a == b):
        raise ValueError("a particle cannot be bonded to itself")
    if a.size and (min(a.min(), b.min()) < 0 or max(a.max(), b.max()) >= n):
        raise ValueError("bond particle index out of range")
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((hi, lo))
    lo, hi = lo[order], hi[order]
    if lo.size > 1 and np.any((lo[1:] == lo[:-1]) & (hi[1:] == hi[:-1])):
        raise ValueError("duplicate bond")
    nb = lo.shape[0]

    def per_bond(v):
        v = np.asarray(v, dtype=np.float64)
        return v if v.ndim == 0 else np.broadcast_to(v, (nb,))[order]

    table = bond_table(radius[lo], radius[hi], per_bond(normal_stiffness), per_bond(shear_stiffness),
                       per_bond(sigma_c), per_bond(tau_c), per_bond(radius_multiplier),
                       per_bond(damping_ratio))  # fmt: skip
    # per-particle CSR: entries (bond, side) sorted by bond index for each particle
    owner = np.concatenate([lo, hi])
    bond = np.concatenate([np.arange(nb, dtype=np.int64)] * 2)
    side = np.concatenate([np.zeros(nb, np.int8), np.ones(nb, np.int8)])
    k = np.lexsort((bond, owner))
    p_start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(p_start, owner + 1, 1)
    p_start = np.cumsum(p_start)
    return Bonds(lo, hi, table, p_start, bond[k].copy(), side[k].copy())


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


def bond_critical_time_step(radius, mass, inertia, bonds: Bonds, intact_only: bool = True) -> dict:
    """PFC-style critical time steps of the bond springs (physics §2.4) [s].

    Per particle p, summed over its (intact) bonds: translational stiffness
    sum max(S_n A, S_t A); rotational stiffness sum max(S_n I, S_t J) + S_t A l_p^2, with l_p the
    lever arm at the touching distance (l_p = r_p, the shear-rotation mode).  Returns
    ``translational = min_p sqrt(m_p / k_tran)``, ``rotational = min_p sqrt(I_p / k_rot)`` and
    ``critical`` = the smaller.  Multiply by a safety factor (0.1-0.2 in dense packings, §6.1).
    These ignore contacts (add their stiffness separately).
    """
    radius = np.asarray(radius, dtype=np.float64)
    mass = np.asarray(mass, dtype=np.float64)
    inertia = np.asarray(inertia, dtype=np.float64)
    t = bonds.table
    sel = bonds.intact != 0 if intact_only else np.ones(bonds.n_bonds, bool)
    k_tran = np.maximum(t[:, B_SN], t[:, B_ST]) * t[:, B_AREA]
    k_mom = np.maximum(t[:, B_SN] * t[:, B_INERTIA], t[:, B_ST] * t[:, B_POLAR])
    k_shear = t[:, B_ST] * t[:, B_AREA]
    n = radius.shape[0]
    kt = np.zeros(n)
    kr = np.zeros(n)
    for side in (bonds.i, bonds.j):
        np.add.at(kt, side[sel], k_tran[sel])
        np.add.at(kr, side[sel], k_mom[sel] + k_shear[sel] * radius[side[sel]] ** 2)
    with np.errstate(divide="ignore"):
        tr = np.where(kt > 0, np.sqrt(mass / np.where(kt > 0, kt, 1.0)), np.inf)
        rot = np.where(kr > 0, np.sqrt(inertia / np.where(kr > 0, kr, 1.0)), np.inf)
    out = {"translational": float(tr.min()) if n else math.inf,
           "rotational": float(rot.min()) if n else math.inf}  # fmt: skip
    out["critical"] = min(out["translational"], out["rotational"])
    return out


def dimer_frequencies(radius: float, mass: float, normal_stiffness: float, shear_stiffness: float,
                      radius_multiplier: float = 1.0) -> dict:  # fmt: skip
    """Angular frequencies [rad s-1] of two equal bonded spheres (physics §2.4, I_p = 0.4 m R^2):
    normal sqrt(2 S_n pi lambda^2 R^2 / m), bending sqrt(1.25 S_n pi lambda^4 R^2 / m),
    shear-rotation sqrt(5 S_t pi lambda^2 R^2 / m)."""
    lam2 = radius_multiplier**2
    r2 = radius**2
    return {
        "normal": math.sqrt(2.0 * normal_stiffness * math.pi * lam2 * r2 / mass),
        "bending": math.sqrt(1.25 * normal_stiffness * math.pi * lam2 * lam2 * r2 / mass),
        "shear_rotation": math.sqrt(5.0 * shear_stiffness * math.pi * lam2 * r2 / mass),
    }


@dataclass
class BondedRun:
    """Result of :func:`integrate_bonded`.

    Final ``pos, vel, omega, force, torque (n, 3)``; time series (row s-1 after step s, time s dt):
    ``fn (n_steps, nb)`` normal force [N] (compression-positive), ``fs, mt, mb (n_steps, nb)``
    magnitudes of the shear force, twisting and bending moments, ``force (n_steps, nb)`` of the
    magnitude of the force on i, ``distance (n_steps, nb)`` centre distance [m]; ``events``: one
    dict (bond, i, j, step, time, mode, position) per bond that broke during the run, in bond order.
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    mt: np.ndarray
    mb: np.ndarray
    force_magnitude: np.ndarray
    distance: np.ndarray
    events: list


def integrate_bonded(pos, vel, omega, radius, mass, inertia, bonds: Bonds, dt: float, n_steps: int,
                     external_velocity=None, fixed=None, first_step: int = 1) -> BondedRun:  # fmt: skip
    """Velocity Verlet with bond forces only (no contacts, no gravity); for tests.

    ``fixed (n,) bool``: particles whose velocity and angular velocity are prescribed and held
    constant (their initial ``vel, omega`` or, where given, ``external_velocity (n, 3)``).
    Works on copies of ``pos, vel, omega``; ``bonds`` state is updated in place, so a run can be
    continued with ``first_step`` = previous last step + 1.  Bonds must be stress-free or carry
    a state consistent with the given configuration.  Step s: half kick, drift, bond forces at
    the new positions with the half-step velocities, half kick (as ``dem.integrator``).
    """
    pos = np.array(pos, dtype=np.float64)
    vel = np.array(vel, dtype=np.float64)
    omega = np.array(omega, dtype=np.float64)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    mass = np.ascontiguousarray(mass, dtype=np.float64)
    inertia = np.ascontiguousarray(inertia, dtype=np.float64)
    n = pos.shape[0]
    fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
    if external_velocity is not None:
        ev = np.asarray(external_velocity, dtype=np.float64)
        vel[fixed] = ev[fixed]
    free = ~fixed
    inv_m = np.where(free, 1.0 / mass, 0.0)[:, None]
    inv_i = np.where(free, 1.0 / inertia, 0.0)[:, None]
    nb = bonds.n_bonds
    force = np.zeros((n, 3))
    torque = np.zeros((n, 3))
    state = bonds.state_arrays()
    gather = bonds.gather_arrays()
    # forces of the current state (no update): the stored state acts as it is
    _current_forces(pos, radius, bonds, force, torque)
    series = {k: np.zeros((n_steps, nb)) for k in ("fn", "fs", "mt", "mb", "force_magnitude",
                                                   "distance")}  # fmt: skip
    h = 0.5 * dt
    for s in range(n_steps):
        step = first_step + s
        vel += h * inv_m * force
        omega += h * inv_i * torque
        pos += dt * vel
        bond_forces(pos, vel, omega, radius, mass, inertia, *state, dt, step, bonds.out)
        force[:] = 0.0
        torque[:] = 0.0
        gather_bond_forces(*gather, force, torque)
        vel += h * inv_m * force
        omega += h * inv_i * torque
        series["fn"][s] = bonds.fn
        series["fs"][s] = np.sqrt((bonds.fs**2).sum(1))
        series["mt"][s] = np.sqrt((bonds.mt**2).sum(1))
        series["mb"][s] = np.sqrt((bonds.mb**2).sum(1))
        series["force_magnitude"][s] = np.sqrt((bonds.out[:, 0:3] ** 2).sum(1))
        series["distance"][s] = np.sqrt(((pos[bonds.i] - pos[bonds.j]) ** 2).sum(1))
    events = []
    last = first_step + n_steps - 1
    for b in np.flatnonzero((bonds.break_step >= first_step) & (bonds.break_step <= last)):
        events.append(dict(bond=int(b), i=int(bonds.i[b]), j=int(bonds.j[b]),
                           step=int(bonds.break_step[b]), time=float(bonds.break_step[b] * dt),
                           mode=int(bonds.break_mode[b]), position=bonds.break_pos[b].copy()))  # fmt: skip
    return BondedRun(pos, vel, omega, force, torque, events=events, **series)


def _current_forces(pos, radius, bonds: Bonds, force, torque):
    """Forces and torques of the stored bond state (no increment, no damping) into ``force, torque``."""
    i, j = bonds.i, bonds.j
    out = bonds.out
    out[:] = 0.0
    d = pos[i] - pos[j]
    dist = np.sqrt((d**2).sum(1))
    on = bonds.intact != 0
    if np.any(on):
        nrm = d[on] / dist[on, None]
        li = dist[on] * radius[i[on]] / (radius[i[on]] + radius[j[on]])
        lj = dist[on] - li
        f = bonds.fn[on, None] * nrm + bonds.fs[on]
        c = np.cross(nrm, bonds.fs[on])
        m = bonds.mt[on] + bonds.mb[on]
        out[on, 0:3] = f
        out[on, 3:6] = -li[:, None] * c + m
        out[on, 6:9] = -f
        out[on, 9:12] = -lj[:, None] * c - m
    force[:] = 0.0
    torque[:] = 0.0
    gather_bond_forces(*bonds.gather_arrays(), force, torque)
