"""Rigid multisphere bodies in a run: set-up of the body and member arrays (physics.md §5).

A :class:`RigidBodies` holds every body of a run.  Its members are the engine's spheres, body by
body and contiguous; contacts act between members of different bodies (members of one body are
never paired), bonds may join members of different bodies, and each member carries the force
and torque of its contacts, which the body kernels (``dem.body_kernels``) sum on the body.

Choices (physics.md §5.2):

* every member pair is its own contact with its own history and uses the member radii; the
  effective mass m* of a member contact uses the *body* masses (EDEM, LIGGGHTS); the member
  inertia used by rolling resistance is ``0.4 M r_k^2`` (M: body mass);
* two bodies touching through several member pairs get each pair's stiffness and damping (no
  1/n weighting: the multiple-contact artefact of Hoehner et al. 2011 is accepted and left to
  the calibration, as in EDEM);
* a plain sphere in a run with bodies is a one-member body (exact mass properties).

Mass properties are integrated once per shape at unit density (then scaled by each body's
density, so every body of a shape shares one principal frame) with
``dem.multisphere.mass_properties`` (columns method, stated accuracy there), or exactly for
non-overlapping members.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .body_kernels import place_all_members
from .multisphere import (
    MassProperties,
    MultisphereShape,
    mass_properties,
    mass_properties_exact,
    normalise_quaternion,
    quaternion_product,
    quaternion_to_matrix,
)


def shape_mass_properties(shape: MultisphereShape, density: float, resolution: int = 40) -> MassProperties:
    """Exact for one member or non-overlapping members, else the grid integration [SI]."""
    try:
        return mass_properties_exact(shape, density)
    except ValueError:  # overlapping members
        return mass_properties(shape, density, resolution)


@dataclass
class RigidBodies:
    """All rigid bodies of a run, as structure of arrays (SI units).

    Body arrays ``(nb, ...)``: ``centre`` [m] (centre of mass), ``velocity`` [m s-1],
    ``quaternion`` (w, x, y, z) principal frame -> world, ``angular_momentum`` [kg m2 s-1]
    (world), ``mass`` [kg], ``moments`` principal [kg m2], ``force`` [N] and ``torque`` [N m]
    of the last evaluation, ``species`` (int), ``shape_index`` (int into ``shapes``).
    Member arrays ``(n, ...)``: ``member_offset`` principal-frame offsets [m],
    ``member_radius`` [m], ``member_body``; ``member_start (nb + 1,)`` is the CSR index.
    """

    shapes: list
    shape_index: np.ndarray
    species: np.ndarray
    centre: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    angular_momentum: np.ndarray
    mass: np.ndarray
    moments: np.ndarray
    member_start: np.ndarray
    member_offset: np.ndarray
    member_radius: np.ndarray
    member_body: np.ndarray
    force: np.ndarray
    torque: np.ndarray

    @classmethod
    def from_shapes(cls, shapes, shape_index, centres, quaternions, species, densities,
                    velocities=None, angular_velocities=None, resolution: int = 40,
                    properties=None) -> RigidBodies:  # fmt: skip
        """Bodies from a list of shapes and, per body, its shape, pose and material.

        Parameters
        ----------
        shapes : list of :class:`~dem.multisphere.MultisphereShape`.
        shape_index : (nb,) int into ``shapes``.
        centres : (nb, 3) centres of mass [m].
        quaternions : (nb, 4) unit (w, x, y, z) rotating each shape's *principal* frame to the
            world (the frame of ``MassProperties.body_offsets``).
        species : (nb,) int material of each body (all its members).
        densities : (n_species,) [kg m-3], indexed by ``species``.
        velocities : (nb, 3) [m s-1]; angular_velocities : (nb, 3) world [rad s-1].
        resolution : grid resolution of the mass integration of overlapping shapes.
        properties : list of :class:`~dem.multisphere.MassProperties` at unit density, one per
            shape, defining the principal frames the quaternions refer to (e.g. a built
            cluster's ``shape_properties``); default: integrated here, once per shape.  The
            principal frame of a shape with equal moments is not unique, so quaternions must be
            used with the properties they were made for.
        """
        shapes = list(shapes)
        shape_index = np.asarray(shape_index, np.int64).reshape(-1)
        nb = shape_index.shape[0]
        if nb < 1:
            raise ValueError("RigidBodies needs at least one body")
        if shape_index.min() < 0 or shape_index.max() >= len(shapes):
            raise ValueError(f"shape_index must be in [0, {len(shapes) - 1}]")
        species = np.asarray(species, np.int64).reshape(nb)
        densities = np.asarray(densities, float).reshape(-1)
        if species.min() < 0 or species.max() >= densities.shape[0]:
            raise ValueError(f"species must be in [0, {densities.shape[0] - 1}]")
        centres = np.array(centres, float).reshape(nb, 3)
        quat = normalise_quaternion(np.array(quaternions, float).reshape(nb, 4))
        if properties is None:
            used = sorted(set(shape_index.tolist()))
            unit = {s: shape_mass_properties(shapes[s], 1.0, resolution) for s in used}
        else:
            if len(properties) != len(shapes):
                raise ValueError(f"properties: {len(properties)} given for {len(shapes)} shapes")
            unit = dict(enumerate(properties))
        counts = np.array([shapes[s].count for s in shape_index], np.int64)
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        per_body = [unit[s] for s in shape_index.tolist()]
        rho = densities[species]
        offset = np.concatenate([p.body_offsets for p in per_body])
        radius = np.concatenate([p.radii for p in per_body])
        mass = np.array([p.mass for p in per_body]) * rho
        moments = np.array([p.principal_moments for p in per_body]) * rho[:, None]
        vel = np.zeros((nb, 3)) if velocities is None else np.array(velocities, float).reshape(nb, 3)
        ang = np.zeros((nb, 3))
        if angular_velocities is not None:
            w = np.array(angular_velocities, float).reshape(nb, 3)
            for b in range(nb):  # L = R I R^T w
                r = quaternion_to_matrix(quat[b])
                ang[b] = r @ (moments[b] * (r.T @ w[b]))
        return cls(shapes, shape_index, species, centres, vel, quat, ang, mass, moments, start,
                   offset, radius, np.repeat(np.arange(nb, dtype=np.int64), counts), np.zeros((nb, 3)),
                   np.zeros((nb, 3)))  # fmt: skip

    @classmethod
    def from_cluster(cls, cluster, densities, species_of_tag=None) -> RigidBodies:
        """Bodies of a ``dem.multisphere_clusters.MultisphereCluster`` (its principal frames);
        ``species_of_tag`` maps material tags to species (default: the tag)."""
        tags = cluster.body_material
        species = tags if species_of_tag is None else np.array([species_of_tag[int(t)] for t in tags])
        return cls.from_shapes(cluster.shapes, cluster.body_shape, cluster.body_centres,
                               cluster.body_quaternions, species, densities,
                               properties=cluster.shape_properties)  # fmt: skip

    @classmethod
    def spheres(cls, positions, radii, species, densities, velocities=None) -> RigidBodies:
        """Plain spheres as one-member bodies (for runs that mix spheres with clumps)."""
        radii = np.asarray(radii, float).reshape(-1)
        unique, index = np.unique(radii, return_inverse=True)
        shapes = [MultisphereShape([[0.0, 0.0, 0.0]], [r]) for r in unique]
        n = radii.shape[0]
        return cls.from_shapes(shapes, index, positions, np.tile([1.0, 0, 0, 0], (n, 1)),
                               species, densities, velocities)  # fmt: skip

    def concatenate(self, other: RigidBodies) -> RigidBodies:
        """Bodies of ``self`` then those of ``other`` (members renumbered)."""
        k = len(self.shapes)
        nb = self.n_bodies
        cat = np.concatenate
        return RigidBodies(self.shapes + other.shapes, cat([self.shape_index, other.shape_index + k]),
                           cat([self.species, other.species]), cat([self.centre, other.centre]),
                           cat([self.velocity, other.velocity]), cat([self.quaternion, other.quaternion]),
                           cat([self.angular_momentum, other.angular_momentum]),
                           cat([self.mass, other.mass]), cat([self.moments, other.moments]),
                           cat([self.member_start[:-1], other.member_start + self.n_members]),
                           cat([self.member_offset, other.member_offset]),
                           cat([self.member_radius, other.member_radius]),
                           cat([self.member_body, other.member_body + nb]),
                           cat([self.force, other.force]), cat([self.torque, other.torque]))  # fmt: skip

    @classmethod
    def empty(cls) -> RigidBodies:
        """No bodies (the plain-sphere fast path)."""
        z3 = np.zeros((0, 3))
        return cls([], np.zeros(0, np.int64), np.zeros(0, np.int64), z3, z3.copy(), np.zeros((0, 4)),
                   z3.copy(), np.zeros(0), z3.copy(), np.zeros(1, np.int64), z3.copy(), np.zeros(0),
                   np.zeros(0, np.int64), z3.copy(), z3.copy())  # fmt: skip

    # ------------------------------------------------------------------ views
    @property
    def n_bodies(self) -> int:
        return int(self.centre.shape[0])

    @property
    def n_members(self) -> int:
        return int(self.member_radius.shape[0])

    @property
    def member_species(self) -> np.ndarray:
        return self.species[self.member_body]

    def kernel_arrays(self) -> tuple:
        """The ``bodies`` tuple of ``dem.body_kernels``."""
        return (self.member_start, self.member_offset, self.centre, self.velocity, self.quaternion,
                self.angular_momentum, self.mass, self.moments, self.force, self.torque)  # fmt: skip

    def member_state(self):
        """Member ``(positions, velocities, angular velocities)`` (n, 3) from the body state."""
        n = self.n_members
        pos, vel, omega = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        if self.n_bodies:
            place_all_members(self.kernel_arrays(), pos, vel, omega)
        return pos, vel, omega

    def angular_velocity(self) -> np.ndarray:
        """World angular velocity ``R I^-1 R^T L`` of every body (nb, 3) [rad s-1]."""
        out = np.empty((self.n_bodies, 3))
        for b in range(self.n_bodies):
            r = quaternion_to_matrix(self.quaternion[b])
            out[b] = r @ ((r.T @ self.angular_momentum[b]) / self.moments[b])
        return out

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy [J]."""
        w = self.angular_velocity()
        return float(0.5 * (self.mass * (self.velocity**2).sum(1)).sum()
                     + 0.5 * (self.angular_momentum * w).sum())  # fmt: skip

    def rotate(self, b: int, q) -> None:
        """Turn body ``b`` by the unit quaternion ``q`` (world frame) about its centre."""
        self.quaternion[b] = normalise_quaternion(quaternion_product(q, self.quaternion[b]))
        r = quaternion_to_matrix(q)
        self.angular_momentum[b] = r @ self.angular_momentum[b]


__all__ = ["RigidBodies", "shape_mass_properties"]
