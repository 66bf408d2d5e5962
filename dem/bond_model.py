"""Bond parameters and state: the parameter sets, :class:`Bonds` and :func:`make_bonds`.

Parallel bonds between primary spheres (physics reference §2.1, §2.2): per bond the stiffness
per unit area S_n, S_t [N m-3], the strengths sigma_c, tau_c [Pa], the bond radius
R_B = lambda min(r_i, r_j) [m] with its area and moments, and the damping ratio beta_b [1].
The kernels that update the state are in :mod:`dem.bond_kernels`.

Memory layout (a bond must not cost more than the contact it replaces): the parameters are a
small table of distinct parameter *sets* ``sets (k, N_SET_PARAM)`` (S_n, S_t, sigma_c, tau_c,
lambda, beta_b) and a per-bond set index; strengths that scatter from bond to bond (Weibull)
are kept per bond in ``strength (nb, 2)`` instead, only where that takes less memory.  R_B, A,
I and J are not stored: the kernel computes them from the radii (:func:`bond_geometry`, the
same arithmetic).  The state of a bond is one row of 8 floats ``state (nb, N_BOND_STATE)``:
F_n, F_s (3), the signed twisting moment along n (a scalar: the twist is along n by
definition) and M_s (3).  A broken bond's state is zero for good, so its row holds its break
record instead (step, bond centre, mode: ``S_BREAK_*`` columns); read the state and the break
log through the properties (:attr:`Bonds.fn`, ..., :attr:`Bonds.break_pos`), which show zeros
or the record as appropriate.  Bonds are sorted by (i, j): the bonds of particle i as its
bond's i are the range ``i_start[i]:i_start[i + 1]``, so i is not stored per bond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "B_AREA", "B_DAMPING", "B_INERTIA", "B_POLAR", "B_RADIUS", "B_SIGMA_C", "B_SN", "B_ST",
    "B_TAU_C", "BREAK_NONE", "BREAK_SHEAR", "BREAK_TENSION", "N_BOND_OUT", "N_BOND_PARAM",
    "N_BOND_STATE", "N_SET_PARAM", "O_FORCE_I", "O_TORQUE_J", "S_BREAK_MODE", "S_BREAK_POS",
    "S_BREAK_STEP", "S_FN", "S_FS", "S_MB", "S_MT", "SET_DAMPING", "SET_LAMBDA", "SET_SIGMA_C",
    "SET_SN", "SET_ST", "SET_TAU_C", "BondTable", "Bonds", "bond_geometry", "bond_table",
    "make_bonds",
]  # fmt: skip

# Columns of the expanded per-bond parameter table ``(n_bonds, N_BOND_PARAM)`` of
# :func:`bond_table` and :meth:`Bonds.per_bond_table` (not stored by the engine).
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

# Columns of the parameter-set table ``Bonds.sets (k, N_SET_PARAM)``.
SET_SN = 0  # S_n [N m-3]
SET_ST = 1  # S_t [N m-3]
SET_SIGMA_C = 2  # sigma_c [Pa] (NaN where the strengths are per bond, ``Bonds.strength``)
SET_TAU_C = 3  # tau_c [Pa] (likewise)
SET_LAMBDA = 4  # radius multiplier lambda [1]
SET_DAMPING = 5  # beta_b [1]
N_SET_PARAM = 6

# Columns of the state ``Bonds.state (n_bonds, N_BOND_STATE)``: intact bonds ...
S_FN = 0  # normal force F_n [N] (compression-positive)
S_FS = 1  # shear force on i (3) [N]
S_MT = 4  # twisting moment on i along n [N m] (signed scalar)
S_MB = 5  # bending moment on i (3) [N m]
N_BOND_STATE = 8
# ... and broken bonds (their state is zero for good): the break record
S_BREAK_STEP = 0  # step of the breakage (a whole number; -1: marked broken, no record)
S_BREAK_POS = 1  # bond centre at breakage (3) [m]
S_BREAK_MODE = 4  # BREAK_* (a whole number)

# Break modes.
BREAK_NONE, BREAK_TENSION, BREAK_SHEAR = 0, 1, 2

# Columns of the per-bond output ``out (n_bonds, N_BOND_OUT)`` of the last evaluation (zero for
# broken bonds).  The force on j is -F_i; the torque on i is added to i directly by the bond
# pass, so only what j needs is kept.
O_FORCE_I = 0  # force on i (3) [N]
O_TORQUE_J = 3  # torque on j (3) [N m]
N_BOND_OUT = 6


def bond_geometry(radius_multiplier, radius_i, radius_j):
    """``(R_B, A, I, J)`` per bond (arrays) with the kernel's arithmetic:
    R_B = lambda min(r_i, r_j), A = pi R_B^2, I = pi R_B^4 / 4, J = pi R_B^4 / 2 = 2 I."""
    rb = np.asarray(radius_multiplier, np.float64) * np.minimum(radius_i, radius_j)
    r2 = rb * rb
    area = math.pi * r2
    ar2 = area * r2
    return rb, area, 0.25 * ar2, 0.5 * ar2


def _check_parameters(sn, st, sc, tc, lam, beta):
    for name, v in (("normal_stiffness", sn), ("shear_stiffness", st), ("sigma_c", sc),
                    ("tau_c", tc), ("radius_multiplier", lam)):  # fmt: skip
        if np.any(~(v > 0)):
            raise ValueError(f"{name} must be > 0")
    if np.any(~(beta >= 0)):
        raise ValueError("damping_ratio must be >= 0")


def bond_table(radius_i, radius_j, normal_stiffness, shear_stiffness, sigma_c, tau_c,
               radius_multiplier=1.0, damping_ratio=0.0) -> np.ndarray:  # fmt: skip
    """Expanded parameter table ``(n_bonds, N_BOND_PARAM)`` (``B_*`` columns) from per-bond (or
    scalar, broadcast) values, with R_B, A, I, J as the kernel computes them.

    ``radius_i, radius_j`` [m]: the bonded spheres' radii; ``normal_stiffness, shear_stiffness``
    S_n, S_t [N m-3]; ``sigma_c, tau_c`` [Pa]; ``radius_multiplier`` lambda [1];
    ``damping_ratio`` beta_b [1].  (The engine stores parameter sets, see :class:`Bonds`.)
    """
    ri = np.atleast_1d(np.asarray(radius_i, dtype=np.float64))
    rj = np.atleast_1d(np.asarray(radius_j, dtype=np.float64))
    nb = ri.shape[0]
    cols = [np.broadcast_to(np.asarray(v, dtype=np.float64), (nb,))
            for v in (normal_stiffness, shear_stiffness, sigma_c, tau_c, radius_multiplier,
                      damping_ratio)]  # fmt: skip
    sn, st, sc, tc, lam, beta = cols
    _check_parameters(sn, st, sc, tc, lam, beta)
    rb, area, ib, jb = bond_geometry(lam, ri, rj)
    table = np.empty((nb, N_BOND_PARAM))
    table[:, B_SN] = sn
    table[:, B_ST] = st
    table[:, B_SIGMA_C] = sc
    table[:, B_TAU_C] = tc
    table[:, B_RADIUS] = rb
    table[:, B_AREA] = area
    table[:, B_INERTIA] = ib
    table[:, B_POLAR] = jb
    table[:, B_DAMPING] = beta
    return table


# The brief's name for the parameter table builder.
BondTable = bond_table


def _array(a, dtype, ndim):
    """``a`` as a C-contiguous, writeable array of ``dtype`` (the kernels' one specialisation);
    the same object where it already is one."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != ndim:
        raise ValueError(f"expected a {ndim}-D array, got shape {a.shape}")
    return a if a.flags.writeable else a.copy()


@dataclass
class Bonds:
    """Bonds as structure-of-arrays, sorted by (i, j) with i < j (layout: module docstring).

    Parameters: ``j (nb,) int32``; ``i_start (n + 1,) int64``: bonds ``i_start[p]:i_start[p+1]``
    have i = p; ``sets (k, N_SET_PARAM)`` distinct parameter sets (``SET_*`` columns) and
    ``set_index (nb,) int32``; ``strength (nb, 2)`` per-bond (sigma_c, tau_c) [Pa] overriding
    the sets' where strengths scatter, else ``(0, 2)``.
    State (mutated in place by :func:`dem.bond_kernels.bond_forces`): ``state (nb,
    N_BOND_STATE)`` (``S_*`` columns; broken bonds: the break record), ``intact (nb,) uint8``.
    Gather index (CSR over particles, j side): the bonds with j = p are
    ``j_bond[j_start[p]:j_start[p+1]]`` in increasing order.
    ``out (nb, N_BOND_OUT)``: force on i and torque on j of the last evaluation.
    Read the state through :attr:`fn`, :attr:`fs`, :attr:`mt`, :attr:`mb` and the break log
    through :attr:`break_step`, :attr:`break_mode`, :attr:`break_pos` (copies).
    """

    j: np.ndarray
    i_start: np.ndarray
    j_start: np.ndarray
    j_bond: np.ndarray
    sets: np.ndarray
    set_index: np.ndarray
    strength: np.ndarray
    state: np.ndarray = field(default=None)
    intact: np.ndarray = field(default=None)
    out: np.ndarray = field(default=None)

    def __post_init__(self):
        self.j = _array(self.j, np.int32, 1)
        nb = self.j.shape[0]
        self.i_start = _array(self.i_start, np.int64, 1)
        self.j_start = _array(self.j_start, np.int64, 1)
        self.j_bond = _array(self.j_bond, np.int32, 1)
        self.sets = _array(self.sets, np.float64, 2)
        self.set_index = _array(self.set_index, np.int32, 1)
        self.strength = _array(np.reshape(self.strength, (-1, 2)), np.float64, 2)
        if self.state is None:
            self.state = np.zeros((nb, N_BOND_STATE))
        if self.intact is None:
            self.intact = np.ones(nb, dtype=np.uint8)
        if self.out is None:
            self.out = np.zeros((nb, N_BOND_OUT))
        self.state = _array(self.state, np.float64, 2)
        self.intact = _array(self.intact, np.uint8, 1)
        self.out = _array(self.out, np.float64, 2)
        if self.sets.shape[1] != N_SET_PARAM or self.state.shape != (nb, N_BOND_STATE) \
                or self.out.shape != (nb, N_BOND_OUT) or self.strength.shape[0] not in (0, nb) \
                or self.i_start.shape != self.j_start.shape or self.i_start[-1] != nb \
                or self.j_start[-1] != nb or self.j_bond.shape != (nb,) \
                or self.set_index.shape != (nb,) or self.intact.shape != (nb,):  # fmt: skip
            raise ValueError("inconsistent bond arrays (build bonds with dem.bonds.make_bonds)")

    @property
    def n_bonds(self) -> int:
        return int(self.j.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.i_start.shape[0] - 1)

    @property
    def i(self) -> np.ndarray:
        """``(nb,) int32``: the first particle of each bond (from ``i_start``; a new array)."""
        return np.repeat(np.arange(self.n_particles, dtype=np.int32), np.diff(self.i_start))

    # -- state and break log (copies; intact bonds show their state, broken ones their record)
    def _live(self, v, value=0.0):
        live = self.intact != 0
        return np.where(live if v.ndim == 1 else live[:, None], v, value)

    @property
    def fn(self) -> np.ndarray:
        """``(nb,)`` normal force [N] (compression-positive); 0 for broken bonds."""
        return self._live(self.state[:, S_FN])

    @property
    def fs(self) -> np.ndarray:
        """``(nb, 3)`` shear force on i [N]; 0 for broken bonds."""
        return self._live(self.state[:, S_FS:S_FS + 3])

    @property
    def mt(self) -> np.ndarray:
        """``(nb,)`` twisting moment on i along n = (x_i - x_j)/|x_i - x_j| [N m] (signed);
        0 for broken bonds."""
        return self._live(self.state[:, S_MT])

    @property
    def mb(self) -> np.ndarray:
        """``(nb, 3)`` bending moment on i [N m]; 0 for broken bonds."""
        return self._live(self.state[:, S_MB:S_MB + 3])

    @property
    def break_step(self) -> np.ndarray:
        """``(nb,) int64`` step of the breakage, -1 while intact (or marked broken by hand)."""
        broken = self.intact == 0
        return np.where(broken, self.state[:, S_BREAK_STEP], -1.0).astype(np.int64)

    @property
    def break_mode(self) -> np.ndarray:
        """``(nb,) int8`` BREAK_* mode (BREAK_NONE while intact)."""
        broken = self.intact == 0
        return np.where(broken, self.state[:, S_BREAK_MODE], 0.0).astype(np.int8)

    @property
    def break_pos(self) -> np.ndarray:
        """``(nb, 3)`` bond centre at breakage [m] (0 while intact)."""
        broken = self.intact == 0
        return np.where(broken[:, None], self.state[:, S_BREAK_POS:S_BREAK_POS + 3], 0.0)

    def mark_broken(self, which=None) -> None:
        """Mark bonds broken without a break record (step -1, BREAK_NONE): ``which`` a mask or
        indices (default all).  They never act again."""
        sel = slice(None) if which is None else which
        self.intact[sel] = 0
        self.state[sel] = 0.0
        self.state[sel, S_BREAK_STEP] = -1.0
        self.out[sel] = 0.0

    # -- parameters
    def sigma_tau(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-bond ``(sigma_c, tau_c)`` [Pa] (new arrays)."""
        if self.strength.shape[0]:
            return self.strength[:, 0].copy(), self.strength[:, 1].copy()
        s = self.sets[self.set_index]
        return s[:, SET_SIGMA_C], s[:, SET_TAU_C]

    def per_bond_table(self, radius) -> np.ndarray:
        """Expanded parameter table ``(nb, N_BOND_PARAM)`` (``B_*`` columns) for particle radii
        ``radius (n,)`` [m], with R_B, A, I, J exactly as the kernel computes them."""
        radius = np.asarray(radius, dtype=np.float64)
        s = self.sets[self.set_index]
        sc, tc = self.sigma_tau()
        return bond_table(radius[self.i], radius[self.j], s[:, SET_SN], s[:, SET_ST], sc, tc,
                          s[:, SET_LAMBDA], s[:, SET_DAMPING])  # fmt: skip

    # -- kernel arguments
    def state_arrays(self) -> tuple:
        """The arguments of :func:`dem.bond_kernels.bond_forces` after the particle arrays, in order."""
        return (self.i_start, self.j, self.set_index, self.sets, self.strength, self.state,
                self.intact, self.out)  # fmt: skip

    def gather_arrays(self) -> tuple:
        """The arguments of :func:`dem.bond_kernels.gather_bond_forces` before ``force, torque``."""
        return (self.j_start, self.j_bond, self.intact, self.out)

    def kernel_arrays(self) -> tuple:
        """The ``bonds`` tuple of ``dem.integrator.compute_forces``."""
        return (*self.state_arrays(), self.j_start, self.j_bond)


def _parameter_sets(sn, st, sc, tc, lam, beta):
    """Distinct parameter sets, per-bond set index and per-bond strengths (or none): whichever
    of (strengths in the sets) or (strengths per bond) takes less memory."""
    nb = sn.shape[0]
    full = np.stack([sn, st, sc, tc, lam, beta], axis=1) if nb else np.zeros((0, N_SET_PARAM))
    if nb == 0:
        return full, np.zeros(0, np.int32), np.zeros((0, 2))
    sets, index = np.unique(full, axis=0, return_inverse=True)
    stiff = full.copy()
    stiff[:, [SET_SIGMA_C, SET_TAU_C]] = 0.0
    sets_s, index_s = np.unique(stiff, axis=0, return_inverse=True)
    sets_s[:, [SET_SIGMA_C, SET_TAU_C]] = np.nan  # unused: the strengths are per bond
    if sets.shape[0] * N_SET_PARAM * 8 <= sets_s.shape[0] * N_SET_PARAM * 8 + nb * 16:
        return sets, index.reshape(-1).astype(np.int32), np.zeros((0, 2))
    return sets_s, index_s.reshape(-1).astype(np.int32), np.stack([sc, tc], axis=1)


def make_bonds(i, j, radius, normal_stiffness, shear_stiffness, sigma_c, tau_c,
               radius_multiplier=1.0, damping_ratio=0.0, n_particles=None) -> Bonds:  # fmt: skip
    """Bonds between particles ``i[b]`` and ``j[b]`` (any order; stored with i < j, sorted).

    Per-bond parameters may be scalars or arrays aligned with the given ``i, j`` (they are
    permuted with the bonds).  ``radius (n,)`` [m] gives R_B = lambda min(r_i, r_j) (in the
    kernel, from the particles' radii).  New bonds are stress-free (zero force and moments) in
    the current configuration.
    """
    radius = np.asarray(radius, dtype=np.float64)
    n = radius.shape[0] if n_particles is None else int(n_particles)
    a = np.atleast_1d(np.asarray(i, dtype=np.int64))
    b = np.atleast_1d(np.asarray(j, dtype=np.int64))
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("i and j must be 1-D arrays of the same length")
    if n >= 2**31 or a.size >= 2**31:
        raise ValueError("bonds are indexed with int32: at most 2**31 - 1 particles and bonds")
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
        return np.broadcast_to(v, (nb,)).copy() if v.ndim == 0 else np.broadcast_to(v, (nb,))[order]

    params = [per_bond(v) for v in (normal_stiffness, shear_stiffness, sigma_c, tau_c,
                                    radius_multiplier, damping_ratio)]  # fmt: skip
    _check_parameters(*params)
    sets, set_index, strength = _parameter_sets(*params)
    # CSR over particles: i side by ranges of the sorted bonds, j side as a list in bond order
    i_start = np.zeros(n + 1, dtype=np.int64)
    i_start[1:] = np.cumsum(np.bincount(lo, minlength=n))
    j_start = np.zeros(n + 1, dtype=np.int64)
    j_start[1:] = np.cumsum(np.bincount(hi, minlength=n))
    j_bond = np.argsort(hi, kind="stable").astype(np.int32)
    return Bonds(hi.astype(np.int32), i_start, j_start, j_bond, sets, set_index, strength)
