"""Velocity-Verlet time stepping, wall motion and the compiled step loop.

One step (spheres, world-frame angular velocity):
1. ``v += dt/2 F/m``, ``x += dt v``, ``w += dt/2 T/I``  (:func:`kick_drift`);
2. walls take their velocity for this step (prescribed table or servo) and move;
3. forces at the new positions with the half-step velocities (as LIGGGHTS ``nve/sphere``);
4. ``v += dt/2 F/m``, ``w += dt/2 T/I``, fused into ``dem.forces.particle_forces``.

Runs with rigid multisphere bodies integrate the bodies instead (``dem.body_kernels``): the
sphere kernels then give the member forces only and the body kernels kick, drift, rotate and
place the members.  A run without bodies takes the plain-sphere path above.
"""

from numba import literally, prange

from .body_kernels import bodies_finish, bodies_kick_drift
from .bond_kernels import bond_forces, gather_bond_forces
from .contact_laws import (
    NORMAL_EEPA,
    NORMAL_HERTZ,
    ROLLING_CONSTANT_TORQUE,
    ROLLING_ELASTIC_PLASTIC,
    ROLLING_NONE,
)
from .forces import pair_forces, particle_forces
from .jit import kernel, parallel_kernel
from .walls import PRESCRIBED


@parallel_kernel
def kick_drift(pos, vel, omega, force, torque, mass, inertia, dt, reference, half_skin2):
    """First half kick and drift; returns how many particles moved more than skin/2."""
    n = pos.shape[0]
    exceed = 0
    h = 0.5 * dt
    for p in prange(n):
        im = h / mass[p]
        ii = h / inertia[p]
        d2 = 0.0
        for c in range(3):
            vel[p, c] += im * force[p, c]
            pos[p, c] += dt * vel[p, c]
            omega[p, c] += ii * torque[p, c]
            e = pos[p, c] - reference[p, c]
            d2 += e * e
        if d2 > half_skin2:
            exceed += 1
    return exceed


@kernel
def move_walls(t, dt, origin, wall_vel, motion_kind, motion_table, servo, wall_load):
    """Set each wall's velocity for the step starting at ``t`` [s] and move it by ``v dt``.

    Servo walls: ``v = v_max clip(gain (F_t - F) / F_t, -1, 1) axis`` with the compressive
    load ``F = -load . axis`` of the previous step.
    """
    for w in range(origin.shape[0]):
        if motion_kind[w] == PRESCRIBED:
            vx = 0.0
            vy = 0.0
            vz = 0.0
            for s in range(motion_table.shape[1]):
                if t + 0.5 * dt >= motion_table[w, s, 0]:  # segment starts on the step grid
                    vx = motion_table[w, s, 1]
                    vy = motion_table[w, s, 2]
                    vz = motion_table[w, s, 3]
        else:
            ftarget = servo[w, 0]
            ax, ay, az = servo[w, 3], servo[w, 4], servo[w, 5]
            load = -(wall_load[w, 0] * ax + wall_load[w, 1] * ay + wall_load[w, 2] * az)
            u = servo[w, 2] * (ftarget - load) / ftarget
            u = min(1.0, max(-1.0, u))
            vx = servo[w, 1] * u * ax
            vy = servo[w, 1] * u * ay
            vz = servo[w, 1] * u * az
        wall_vel[w, 0] = vx
        wall_vel[w, 1] = vy
        wall_vel[w, 2] = vz
        origin[w, 0] += vx * dt
        origin[w, 1] += vy * dt
        origin[w, 2] += vz * dt


@kernel
def reduce_loads(block_load, wall_load):
    """Sum the per-block wall loads in block order (deterministic)."""
    for w in range(wall_load.shape[0]):
        for c in range(6):
            s = 0.0
            for b in range(block_load.shape[0]):
                s += block_load[b, w, c]
            wall_load[w, c] = s


@kernel
def compute_forces(
    pos, vel, omega, force, torque, radius, mass, inertia, species,
    row_start, pair_j, jt_start, jt_pair, hist,
    table, normal_model, rolling_model, dt, gravity, external,
    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag, block_load, wall_load,
    kick_dt, drift, reference, half_skin2, bonds, step, bond_dt,
):  # fmt: skip
    """All forces and torques at the current positions and the wall loads, then the second
    half kick with ``kick_dt`` [s] (0: forces only) and, with ``drift``, the first half kick
    and drift of the next step.  Returns the number of particles past skin/2 (0 without drift).
    ``bonds``: the arrays of ``dem.bonds.Bonds.kernel_arrays``; their forces act alongside the
    contact law (EDEM's overlay); ``step`` [1] is recorded on bonds that break; ``bond_dt``
    [s] is the step of the bonds' incremental update (0 in a set-up force evaluation, so new
    bonds stay stress-free).
    """
    literally(normal_model)
    literally(rolling_model)
    pair_forces(pos, vel, omega, radius, mass, inertia, species,
                row_start, pair_j, hist, table, normal_model, rolling_model, dt,
                force, torque)  # fmt: skip
    (i_start, bond_j, set_index, bsets, strength, bstate, intact, bout, j_start, j_bond) = bonds
    if bond_j.shape[0] > 0:
        bond_forces(pos, vel, omega, radius, mass, inertia, i_start, bond_j, set_index, bsets,
                    strength, bstate, intact, bout, bond_dt, step, force, torque)  # fmt: skip
        gather_bond_forces(j_start, j_bond, intact, bout, force, torque)
    exceed = particle_forces(pos, vel, omega, radius, mass, inertia, species,
                    jt_start, jt_pair, hist, force, torque,
                    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
                    normal_model, rolling_model, dt, gravity, external, block_load, kick_dt, drift,
                    reference, half_skin2)  # fmt: skip
    reduce_loads(block_load, wall_load)
    return exceed


MODE_ADVANCE, MODE_FINISH, MODE_FORCES = 0, 1, 2


@kernel
def _steps(mode, n_steps, t, dt, half_skin2, reference, particles, pairs, table, normal_model,
           rolling_model, gravity, walls, bonds, bodies, step0):  # fmt: skip
    """The step loop, compiled once per (normal, rolling) model pair (``literally``).

    ``MODE_ADVANCE``: run up to ``n_steps`` steps; when a particle has moved more than skin/2
    return right after the drift of that step (positions and walls moved, forces pending) so
    the caller can rebuild the neighbour list and finish it with ``MODE_FINISH`` (forces and
    second half kick).  ``MODE_FORCES``: forces at the current state only.  Returns (steps
    completed, time [s], rebuild needed).  ``step0``: steps completed before this call.
    ``bodies``: the arrays of ``dem.rigid_bodies.RigidBodies.kernel_arrays`` (no bodies: the
    plain-sphere path, unchanged).
    """
    literally(normal_model)
    literally(rolling_model)
    pos, vel, omega, force, torque, radius, mass, inertia, species, external = particles
    row_start, pair_j, jt_start, jt_pair, hist = pairs
    (wall_kind, wall_origin, wall_geom, wall_vel, wall_motion_kind, wall_motion_table,
     wall_servo, wall_table, wall_hist, wall_flag, block_load, wall_load) = walls  # fmt: skip
    # rigid bodies: the sphere kernels give the member forces only (no kick, no gravity), the
    # body kernels sum them, integrate the bodies and place the members (dem.body_kernels)
    has_bodies = bodies[2].shape[0] > 0
    g_spheres = gravity * 0.0 if has_bodies else gravity
    if mode != MODE_ADVANCE:
        kick_dt = 0.0 if mode == MODE_FORCES else 0.5 * dt
        step_now = step0 if mode == MODE_FORCES else step0 + 1
        sphere_kick = 0.0 if has_bodies else kick_dt
        compute_forces(pos, vel, omega, force, torque, radius, mass, inertia, species,
                       row_start, pair_j, jt_start, jt_pair, hist,
                       table, normal_model, rolling_model, dt, g_spheres, external,
                       wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
                       block_load, wall_load, sphere_kick, False, reference, half_skin2, bonds,
                       step_now, 2.0 * kick_dt)  # fmt: skip
        if has_bodies:
            bodies_finish(bodies, pos, vel, omega, force, torque, gravity, kick_dt, dt, False,
                          reference, half_skin2)  # fmt: skip
        if mode == MODE_FORCES:
            return 0, t, False
        return 1, t, False
    if n_steps <= 0:
        return 0, t, False
    # step 1: first half kick and drift; then each force pass also drifts the next step,
    # except the last, which ends on synchronous positions and velocities (2 passes a step)
    if has_bodies:
        exceed = bodies_kick_drift(bodies, pos, vel, omega, dt, reference, half_skin2)
    else:
        exceed = kick_drift(pos, vel, omega, force, torque, mass, inertia, dt, reference, half_skin2)
    for s in range(n_steps):
        move_walls(t, dt, wall_origin, wall_vel, wall_motion_kind, wall_motion_table, wall_servo,
                   wall_load)  # fmt: skip
        t += dt
        if exceed > 0:
            return s, t, True
        drift = s < n_steps - 1
        if has_bodies:
            compute_forces(pos, vel, omega, force, torque, radius, mass, inertia, species,
                           row_start, pair_j, jt_start, jt_pair, hist,
                           table, normal_model, rolling_model, dt, g_spheres, external,
                           wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist,
                           wall_flag, block_load, wall_load, 0.0, False,
                           reference, half_skin2, bonds, step0 + s + 1, dt)  # fmt: skip
            exceed = bodies_finish(bodies, pos, vel, omega, force, torque, gravity, 0.5 * dt, dt,
                                   drift, reference, half_skin2)  # fmt: skip
        else:
            exceed = compute_forces(pos, vel, omega, force, torque, radius, mass, inertia, species,
                                    row_start, pair_j, jt_start, jt_pair, hist,
                                    table, normal_model, rolling_model, dt, gravity, external,
                                    wall_kind, wall_origin, wall_geom, wall_vel, wall_table,
                                    wall_hist, wall_flag, block_load, wall_load, 0.5 * dt, drift,
                                    reference, half_skin2, bonds, step0 + s + 1, dt)  # fmt: skip
    return n_steps, t, False


# One cached entry point per (normal, rolling) model pair, so that a run compiles only the
# pair it uses, with the models as compile-time constants inside the loop (a run-time branch
# on them costs the Hertz path about 4x: the EEPA branch's calls block LLVM's optimisation).
# Arguments as in :func:`_steps` without the two models (s0 = step0).


@kernel
def steps_hertz_none(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_HERTZ, ROLLING_NONE,
                  gravity, walls, bonds, bodies, s0)  # fmt: skip


@kernel
def steps_hertz_constant_torque(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_HERTZ,
                  ROLLING_CONSTANT_TORQUE, gravity, walls, bonds, bodies, s0)  # fmt: skip


@kernel
def steps_hertz_elastic_plastic(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_HERTZ,
                  ROLLING_ELASTIC_PLASTIC, gravity, walls, bonds, bodies, s0)  # fmt: skip


@kernel
def steps_eepa_none(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_EEPA, ROLLING_NONE,
                  gravity, walls, bonds, bodies, s0)  # fmt: skip


@kernel
def steps_eepa_constant_torque(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_EEPA,
                  ROLLING_CONSTANT_TORQUE, gravity, walls, bonds, bodies, s0)  # fmt: skip


@kernel
def steps_eepa_elastic_plastic(mode, n, t, dt, h2, ref, particles, pairs, table, gravity, walls,
    bonds, bodies, s0):  # fmt: skip
    return _steps(mode, n, t, dt, h2, ref, particles, pairs, table, NORMAL_EEPA,
                  ROLLING_ELASTIC_PLASTIC, gravity, walls, bonds, bodies, s0)  # fmt: skip


STEPS = {
    (NORMAL_HERTZ, ROLLING_NONE): steps_hertz_none,
    (NORMAL_HERTZ, ROLLING_CONSTANT_TORQUE): steps_hertz_constant_torque,
    (NORMAL_HERTZ, ROLLING_ELASTIC_PLASTIC): steps_hertz_elastic_plastic,
    (NORMAL_EEPA, ROLLING_NONE): steps_eepa_none,
    (NORMAL_EEPA, ROLLING_CONSTANT_TORQUE): steps_eepa_constant_torque,
    (NORMAL_EEPA, ROLLING_ELASTIC_PLASTIC): steps_eepa_elastic_plastic,
}
