"""Bond parameters and state: the parameter table, :class:`Bonds` and :func:`make_bonds`.

Parallel bonds between primary spheres (physics reference §2.1, §2.2): per bond the stiffness
per unit area S_n, S_t [N m-3], the strengths sigma_c, tau_c [Pa], the bond radius
R_B = lambda min(r_i, r_j) [m] with its area and moments, and the damping ratio beta_b [1].
The kernels that update the state are in :mod:`dem.bond_kernels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "B_AREA", "B_DAMPING", "B_INERTIA", "B_POLAR", "B_RADIUS", "B_SIGMA_C", "B_SN", "B_ST",
    "B_TAU_C", "BREAK_NONE", "BREAK_SHEAR", "BREAK_TENSION", "N_BOND_OUT", "N_BOND_PARAM",
    "O_FORCE_I", "O_FORCE_J", "O_TORQUE_I", "O_TORQUE_J", "BondTable", "Bonds", "bond_table",
    "make_bonds",
]  # fmt: skip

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
    State (mutated in place by :func:`dem.bond_kernels.bond_forces`): ``fn (nb,)`` normal force [N]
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
        """The arguments of :func:`dem.bond_kernels.bond_forces` after the particle arrays, in order."""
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

