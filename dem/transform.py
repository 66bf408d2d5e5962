"""A rigid motion of a whole run: the state, contact history, bonds and bodies turned by a
rotation and shifted, in a new :class:`~dem.simulation.Simulation` with other walls (e.g. an
ejected tablet turned on its side between the plates of a hardness tester).

Vector state turns with the particles: velocities, angular velocities, the tangential spring
and rolling moment of every contact (history columns 0-5), the bond forces and moments, the
bodies' centres, velocities, orientations and angular momenta, and the forces of the last
step.  Wall contacts start afresh (the new walls should not touch the particles yet).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .bond_model import O_FORCE_I, O_TORQUE_J, S_BREAK_POS, S_FS, S_MB
from .contact_laws import H_MR, H_XI
from .multisphere import matrix_to_quaternion, quaternion_product


def transformed_copy(sim, rotation, translation, walls, gravity=None):
    """New simulation with every position ``x -> R x + t`` and the given ``walls``.

    ``rotation`` (3, 3) proper rotation; ``translation`` (3,) [m]; ``gravity`` (3,) [m s-2]
    (default: the run's, unturned).  Time, step and records start from the old run's time and
    step (records empty).
    """
    from .simulation import Simulation

    r = np.asarray(rotation, float).reshape(3, 3)
    q = matrix_to_quaternion(r)  # validates the rotation
    t = np.asarray(translation, float).reshape(3)
    turn = lambda v: np.asarray(v, float) @ r.T  # noqa: E731
    b = sim.bonds
    # bond state rows: F_s and M_s turn (F_n and the twist along n are scalars); the break record
    # of a broken bond holds its centre, a position; the last output rows turn too
    live, dead = b.intact != 0, b.intact == 0
    state, out = b.state.copy(), b.out.copy()
    for c in (S_FS, S_MB):
        state[live, c:c + 3] = turn(state[live, c:c + 3])
    state[dead, S_BREAK_POS:S_BREAK_POS + 3] = turn(state[dead, S_BREAK_POS:S_BREAK_POS + 3]) + t
    for c in (O_FORCE_I, O_TORQUE_J):
        out[live, c:c + 3] = turn(out[live, c:c + 3])
    bonds = dataclasses.replace(b, state=state, intact=b.intact.copy(), out=out)
    bodies = None
    if sim.bodies.n_bodies:
        rb = sim.bodies
        bodies = dataclasses.replace(rb, centre=turn(rb.centre) + t, velocity=turn(rb.velocity),
                                     quaternion=quaternion_product(q, rb.quaternion),
                                     angular_momentum=turn(rb.angular_momentum),
                                     force=turn(rb.force), torque=turn(rb.torque))  # fmt: skip
    new = Simulation(turn(sim.positions) + t, sim.radii, sim.species, sim.materials, walls=walls,
                     pair_overrides=sim.pair_overrides, time_step=sim.dt,
                     gravity=sim.gravity if gravity is None else gravity,
                     normal_model=sim.normal_model, rolling_model=sim.rolling_model, skin=sim.skin,
                     threads=sim.threads, velocities=turn(sim.velocities),
                     angular_velocities=turn(sim.angular_velocities),
                     max_overlap_fraction=sim.max_overlap_fraction, check_interval=sim.check_interval,
                     max_stability_number=sim.max_stability_number, check_time_step=False,
                     bonds=bonds, bodies=bodies, _restore=True)  # fmt: skip
    ci, cj, ch = sim.nl.active_contacts()
    ch = ch.copy()
    ch[:, H_XI:H_XI + 3] = turn(ch[:, H_XI:H_XI + 3])
    ch[:, H_MR:H_MR + 3] = turn(ch[:, H_MR:H_MR + 3])
    new.nl.load_contacts(ci, cj, ch, new.positions, new.radii)
    new.external_force[:] = turn(sim.external_force)
    new.time, new.step = sim.time, sim.step
    # the forces of the last step, turned (a fresh evaluation would add a tangential increment)
    new.force[:] = turn(sim.force)
    new.torque[:] = turn(sim.torque)
    return new
