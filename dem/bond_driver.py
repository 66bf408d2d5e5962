"""A small velocity-Verlet driver with bond forces only (no contacts, no gravity), for tests.

The engine's step loop (``dem.integrator`` via ``Simulation(bonds=...)``) is the production
path; :func:`integrate_bonded` isolates the bond model and records per-bond time series.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bond_kernels import bond_forces, gather_bond_forces
from .bond_model import O_FORCE_I, O_TORQUE_J, Bonds

__all__ = ["BondedRun", "integrate_bonded"]


@dataclass
class BondedRun:
    """Result of :func:`integrate_bonded`.

    Final ``pos, vel, omega, force, torque (n, 3)``; time series (row s-1 after step s, time s dt):
    ``fn (n_steps, nb)`` normal force [N] (compression-positive), ``fs, mt, mb (n_steps, nb)``
    magnitudes of the shear force, twisting and bending moments (0 once broken),
    ``force_magnitude (n_steps, nb)`` of the force on i, ``distance (n_steps, nb)`` centre
    distance [m]; ``events``: one dict (bond, i, j, step, time, mode, position) per bond that
    broke during the run, in bond order.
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
    i_of = bonds.i
    h = 0.5 * dt
    for s in range(n_steps):
        step = first_step + s
        vel += h * inv_m * force
        omega += h * inv_i * torque
        pos += dt * vel
        force[:] = 0.0
        torque[:] = 0.0
        bond_forces(pos, vel, omega, radius, mass, inertia, *state, dt, step, force, torque)
        gather_bond_forces(*gather, force, torque)
        vel += h * inv_m * force
        omega += h * inv_i * torque
        series["fn"][s] = bonds.fn
        series["fs"][s] = np.sqrt((bonds.fs**2).sum(1))
        series["mt"][s] = np.abs(bonds.mt)
        series["mb"][s] = np.sqrt((bonds.mb**2).sum(1))
        series["force_magnitude"][s] = np.sqrt((bonds.out[:, O_FORCE_I:O_FORCE_I + 3] ** 2).sum(1))
        series["distance"][s] = np.sqrt(((pos[i_of] - pos[bonds.j]) ** 2).sum(1))
    events = []
    last = first_step + n_steps - 1
    brk_step, brk_mode, brk_pos = bonds.break_step, bonds.break_mode, bonds.break_pos
    for b in np.flatnonzero((brk_step >= first_step) & (brk_step <= last)):
        events.append(dict(bond=int(b), i=int(i_of[b]), j=int(bonds.j[b]), step=int(brk_step[b]),
                           time=float(brk_step[b] * dt), mode=int(brk_mode[b]),
                           position=brk_pos[b].copy()))  # fmt: skip
    return BondedRun(pos, vel, omega, force, torque, events=events, **series)


def _current_forces(pos, radius, bonds: Bonds, force, torque):
    """Forces and torques of the stored bond state (no increment, no damping) into ``force, torque``
    (and the bonds' ``out`` rows)."""
    i, j = bonds.i, bonds.j
    out = bonds.out
    out[:] = 0.0
    force[:] = 0.0
    torque[:] = 0.0
    on = bonds.intact != 0
    if np.any(on):
        i, j = i[on], j[on]
        d = pos[i] - pos[j]
        dist = np.sqrt((d**2).sum(1))
        nrm = d / dist[:, None]
        li = dist * radius[i] / (radius[i] + radius[j])
        lj = dist * radius[j] / (radius[i] + radius[j])
        fs = bonds.fs[on]
        f = bonds.fn[on, None] * nrm + fs
        c = np.cross(nrm, fs)
        m = bonds.mt[on, None] * nrm + bonds.mb[on]
        out[on, O_FORCE_I:O_FORCE_I + 3] = f
        out[on, O_TORQUE_J:O_TORQUE_J + 3] = -lj[:, None] * c - m
        np.add.at(force, i, f)
        np.add.at(torque, i, -li[:, None] * c + m)
    gather_bond_forces(*bonds.gather_arrays(), force, torque)
