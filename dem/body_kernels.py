"""Kernels of rigid multisphere bodies: force reduction, the rotation integrator, member placement.

State per body b (structure of arrays, see ``dem.rigid_bodies.RigidBodies``): centre of mass
``x (nb, 3)`` [m], velocity ``v (nb, 3)`` [m s-1], unit quaternion ``q (nb, 4)`` (w, x, y, z)
rotating the principal body frame to the world, world angular momentum ``L (nb, 3)`` [kg m2 s-1],
mass ``M (nb,)`` [kg], principal moments ``I (nb, 3)`` [kg m2].  Members of body b are the
engine's spheres ``member_start[b] .. member_start[b + 1] - 1`` with principal-frame offsets
``p (n, 3)`` [m].

Time step (velocity Verlet for the centre of mass, the symplectic splitting of Dullweber,
Leimkuhler & McLachlan 1997 for the orientation, as in LAMMPS' NO_SQUISH, Miller et al. 2002):

1. ``v += dt/2 F/M``, ``L += dt/2 T`` (world torque), ``x += dt v``;
2. free rotation over dt with L fixed, split into exact rotations about the principal axes,
   ``R1(dt/2) R2(dt/2) R3(dt) R2(dt/2) R1(dt/2)``: each rotates the body about principal axis k
   by ``phi = h (A(q) L)_k / I_k`` (``q <- q (cos phi/2, sin phi/2 e_k)``); every sub-flow
   is the exact flow of ``L_k^2 / (2 I_k)``, so the scheme is symplectic and time-reversible:
   the kinetic energy of a torque-free body oscillates within O(dt^2) and does not drift, and
   the world angular momentum is conserved exactly (it is not touched);
3. members placed: ``x_k = x + R p_k``, ``v_k = v + w x R p_k``, ``w_k = w`` with
   ``w = R I^-1 R^T L`` at the new orientation;
4. forces on the members (the sphere kernels, with no kick and no gravity), then
   ``F = sum F_k + M g``, ``T = sum (R p_k) x F_k + T_k`` and ``v += dt/2 F/M``, ``L += dt/2 T``.

Parallel over bodies; each body writes only its own rows and its own members, so results are
bitwise identical for any thread count.
"""

import math

from numba import prange

from .jit import kernel, parallel_kernel

# Order of the principal axes in the symmetric splitting (0 = smallest moment).
_AXES = (0, 1, 2, 1, 0)
_FRACTIONS = (0.5, 0.5, 1.0, 0.5, 0.5)


@kernel
def rotation_matrix(qw, qx, qy, qz):
    """R(q) (body -> world) of a unit quaternion as a row-major 9-tuple."""
    return (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy),
            2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx),
            2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx),
            1.0 - 2.0 * (qx * qx + qy * qy))  # fmt: skip


@kernel
def turned_offset(r, offsets, k):
    """R p_k: member ``k``'s offset turned to the world frame (``r`` from :func:`rotation_matrix`)."""
    px, py, pz = offsets[k, 0], offsets[k, 1], offsets[k, 2]
    return (r[0] * px + r[1] * py + r[2] * pz, r[3] * px + r[4] * py + r[5] * pz,
            r[6] * px + r[7] * py + r[8] * pz)  # fmt: skip


@kernel
def free_rotation(q, b, lx, ly, lz, moments, dt):
    """Rotate body ``b``'s quaternion ``q[b]`` over ``dt`` [s] as a free rigid body with world
    angular momentum (lx, ly, lz) [kg m2 s-1] and principal moments ``moments[b]`` (the
    splitting of the module docstring), then renormalise."""
    qw, qx, qy, qz = q[b, 0], q[b, 1], q[b, 2], q[b, 3]
    for s in range(5):
        k = _AXES[s]
        r = rotation_matrix(qw, qx, qy, qz)
        lb = r[k] * lx + r[3 + k] * ly + r[6 + k] * lz  # (R^T L)_k: body-frame component k
        phi = _FRACTIONS[s] * dt * lb / moments[b, k]
        c = math.cos(0.5 * phi)
        sn = math.sin(0.5 * phi)
        # q <- q (c, sn e_k)
        if k == 0:
            qw, qx, qy, qz = c * qw - sn * qx, c * qx + sn * qw, c * qy + sn * qz, c * qz - sn * qy
        elif k == 1:
            qw, qx, qy, qz = c * qw - sn * qy, c * qx - sn * qz, c * qy + sn * qw, c * qz + sn * qx
        else:
            qw, qx, qy, qz = c * qw - sn * qz, c * qx + sn * qy, c * qy - sn * qx, c * qz + sn * qw
    inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    q[b, 0] = qw * inv
    q[b, 1] = qx * inv
    q[b, 2] = qy * inv
    q[b, 3] = qz * inv


@kernel
def world_angular_velocity(q, ang, moments, b):
    """w = R I^-1 R^T L of body ``b`` [rad s-1]."""
    r = rotation_matrix(q[b, 0], q[b, 1], q[b, 2], q[b, 3])
    lx, ly, lz = ang[b, 0], ang[b, 1], ang[b, 2]
    w0 = (r[0] * lx + r[3] * ly + r[6] * lz) / moments[b, 0]
    w1 = (r[1] * lx + r[4] * ly + r[7] * lz) / moments[b, 1]
    w2 = (r[2] * lx + r[5] * ly + r[8] * lz) / moments[b, 2]
    return (r[0] * w0 + r[1] * w1 + r[2] * w2, r[3] * w0 + r[4] * w1 + r[5] * w2,
            r[6] * w0 + r[7] * w1 + r[8] * w2)  # fmt: skip


@kernel
def place_members(b, member_start, offsets, bpos, bvel, q, ang, moments, pos, vel, omega,
                  reference, half_skin2):  # fmt: skip
    """Member positions, velocities and angular velocities of body ``b`` from its state;
    returns how many members are now more than skin/2 from ``reference``."""
    r = rotation_matrix(q[b, 0], q[b, 1], q[b, 2], q[b, 3])
    wx, wy, wz = world_angular_velocity(q, ang, moments, b)
    exceed = 0
    for k in range(member_start[b], member_start[b + 1]):
        rx, ry, rz = turned_offset(r, offsets, k)
        pos[k, 0] = bpos[b, 0] + rx
        pos[k, 1] = bpos[b, 1] + ry
        pos[k, 2] = bpos[b, 2] + rz
        vel[k, 0] = bvel[b, 0] + wy * rz - wz * ry
        vel[k, 1] = bvel[b, 1] + wz * rx - wx * rz
        vel[k, 2] = bvel[b, 2] + wx * ry - wy * rx
        omega[k, 0] = wx
        omega[k, 1] = wy
        omega[k, 2] = wz
        ex = pos[k, 0] - reference[k, 0]
        ey = pos[k, 1] - reference[k, 1]
        ez = pos[k, 2] - reference[k, 2]
        if ex * ex + ey * ey + ez * ez > half_skin2:
            exceed += 1
    return exceed


@kernel
def kick_and_drift(b, bpos, bvel, q, ang, mass, moments, bforce, btorque, kick_dt, dt, drift):
    """``v += kick_dt F/M``, ``L += kick_dt T``; with ``drift`` a second identical kick (the
    first half kick of the next step), then ``x += dt v`` and the free rotation over dt."""
    im = kick_dt / mass[b]
    for _ in range(2 if drift else 1):
        for c in range(3):
            bvel[b, c] += im * bforce[b, c]
            ang[b, c] += kick_dt * btorque[b, c]
    if drift:
        for c in range(3):
            bpos[b, c] += dt * bvel[b, c]
        free_rotation(q, b, ang[b, 0], ang[b, 1], ang[b, 2], moments, dt)


@parallel_kernel
def bodies_kick_drift(bodies, pos, vel, omega, dt, reference, half_skin2):
    """First half kick and drift of every body (step 1 of the module docstring) and member
    placement; returns the number of members past skin/2."""
    member_start, offsets, bpos, bvel, q, ang, mass, moments, bforce, btorque = bodies
    nb = bpos.shape[0]
    exceed = 0
    for b in prange(nb):
        kick_and_drift(b, bpos, bvel, q, ang, mass, moments, bforce, btorque, 0.5 * dt, dt, False)
        for c in range(3):
            bpos[b, c] += dt * bvel[b, c]
        free_rotation(q, b, ang[b, 0], ang[b, 1], ang[b, 2], moments, dt)
        exceed += place_members(b, member_start, offsets, bpos, bvel, q, ang, moments, pos, vel,
                                omega, reference, half_skin2)  # fmt: skip
    return exceed


@parallel_kernel
def bodies_finish(bodies, pos, vel, omega, force, torque, gravity, kick_dt, dt, drift,
                  reference, half_skin2):  # fmt: skip
    """Sum the member forces and torques on each body (plus ``M g``), kick by ``kick_dt`` [s]
    (0: forces only) and, with ``drift``, go on with the next step's first kick, drift and
    rotation; members are placed again.  Returns the number of members past skin/2 (0 without
    drift)."""
    member_start, offsets, bpos, bvel, q, ang, mass, moments, bforce, btorque = bodies
    nb = bpos.shape[0]
    exceed = 0
    for b in prange(nb):
        r = rotation_matrix(q[b, 0], q[b, 1], q[b, 2], q[b, 3])
        fx = mass[b] * gravity[0]
        fy = mass[b] * gravity[1]
        fz = mass[b] * gravity[2]
        tx = 0.0
        ty = 0.0
        tz = 0.0
        for k in range(member_start[b], member_start[b + 1]):
            rx, ry, rz = turned_offset(r, offsets, k)
            gx, gy, gz = force[k, 0], force[k, 1], force[k, 2]
            fx += gx
            fy += gy
            fz += gz
            tx += ry * gz - rz * gy + torque[k, 0]
            ty += rz * gx - rx * gz + torque[k, 1]
            tz += rx * gy - ry * gx + torque[k, 2]
        bforce[b, 0] = fx
        bforce[b, 1] = fy
        bforce[b, 2] = fz
        btorque[b, 0] = tx
        btorque[b, 1] = ty
        btorque[b, 2] = tz
        kick_and_drift(b, bpos, bvel, q, ang, mass, moments, bforce, btorque, kick_dt, dt, drift)
        e = place_members(b, member_start, offsets, bpos, bvel, q, ang, moments, pos, vel, omega,
                          reference, half_skin2)  # fmt: skip
        if drift:
            exceed += e
    return exceed


@parallel_kernel
def place_all_members(bodies, pos, vel, omega):
    """Member state of every body from the body state (set-up and restore)."""
    member_start, offsets, bpos, bvel, q, ang, mass, moments, bforce, btorque = bodies
    for b in prange(bpos.shape[0]):
        place_members(b, member_start, offsets, bpos, bvel, q, ang, moments, pos, vel, omega,
                      pos, 1.0)  # fmt: skip
