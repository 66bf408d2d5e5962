"""Velocity-Verlet time stepping, wall motion and the compiled step loop.

One step (spheres, world-frame angular velocity):
1. ``v += dt/2 F/m``, ``x += dt v``, ``w += dt/2 T/I``  (:func:`kick_drift`);
2. walls take their velocity for this step (prescribed table or servo) and move;
3. forces at the new positions with the half-step velocities (as LIGGGHTS ``nve/sphere``);
4. ``v += dt/2 F/m``, ``w += dt/2 T/I`` (inside ``particle_forces``' caller, :func:`kick`).
"""

from numba import prange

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


@parallel_kernel
def kick(vel, omega, force, torque, mass, inertia, dt):
    """Second half kick."""
    n = vel.shape[0]
    h = 0.5 * dt
    for p in prange(n):
        im = h / mass[p]
        ii = h / inertia[p]
        for c in range(3):
            vel[p, c] += im * force[p, c]
            omega[p, c] += ii * torque[p, c]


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
                if t >= motion_table[w, s, 0]:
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
    table, normal_model, rolling_model, dt, gravity,
    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag, block_load, wall_load,
):  # fmt: skip
    """All forces and torques at the current positions, and the wall loads."""
    pair_forces(pos, vel, omega, radius, mass, inertia, species,
                row_start, pair_j, hist, table, normal_model, rolling_model, dt,
                force, torque)  # fmt: skip
    particle_forces(pos, vel, omega, radius, mass, inertia, species,
                    jt_start, jt_pair, hist, force, torque,
                    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
                    normal_model, rolling_model, dt, gravity, block_load)  # fmt: skip
    reduce_loads(block_load, wall_load)


@kernel
def advance(
    n_steps, t, dt, half_skin2, reference,
    pos, vel, omega, force, torque, radius, mass, inertia, species,
    row_start, pair_j, jt_start, jt_pair, hist,
    table, normal_model, rolling_model, gravity,
    wall_kind, wall_origin, wall_geom, wall_vel, wall_motion_kind, wall_motion_table,
    wall_servo, wall_table, wall_hist, wall_flag, block_load, wall_load,
):  # fmt: skip
    """Run up to ``n_steps`` steps.

    Returns (steps completed, new time, rebuild needed).  When a particle has moved more than
    skin/2 the loop returns right after the drift of the next step (positions and walls moved,
    forces pending): the caller rebuilds the list and finishes that step with
    :func:`finish_step`.
    """
    for s in range(n_steps):
        exceed = kick_drift(pos, vel, omega, force, torque, mass, inertia, dt, reference, half_skin2)
        move_walls(t, dt, wall_origin, wall_vel, wall_motion_kind, wall_motion_table, wall_servo,
                   wall_load)  # fmt: skip
        t += dt
        if exceed > 0:
            return s, t, True
        compute_forces(pos, vel, omega, force, torque, radius, mass, inertia, species,
                       row_start, pair_j, jt_start, jt_pair, hist,
                       table, normal_model, rolling_model, dt, gravity,
                       wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
                       block_load, wall_load)  # fmt: skip
        kick(vel, omega, force, torque, mass, inertia, dt)
    return n_steps, t, False


@kernel
def finish_step(
    dt, pos, vel, omega, force, torque, radius, mass, inertia, species,
    row_start, pair_j, jt_start, jt_pair, hist,
    table, normal_model, rolling_model, gravity,
    wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag, block_load, wall_load,
):  # fmt: skip
    """Forces and second half kick of a step whose drift is done."""
    compute_forces(pos, vel, omega, force, torque, radius, mass, inertia, species,
                   row_start, pair_j, jt_start, jt_pair, hist,
                   table, normal_model, rolling_model, dt, gravity,
                   wall_kind, wall_origin, wall_geom, wall_vel, wall_table, wall_hist, wall_flag,
                   block_load, wall_load)  # fmt: skip
    kick(vel, omega, force, torque, mass, inertia, dt)
