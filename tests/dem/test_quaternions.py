"""Batched quaternion helpers (dem.quaternions) and the dem.multisphere re-exports."""

from __future__ import annotations

import math

import numpy as np

import dem.mass_properties
import dem.multisphere
import dem.quaternions
from dem.quaternions import (
    quaternion_product,
    quaternion_to_matrix,
    random_quaternions,
    rotation_vector_to_quaternion,
)


def test_old_names_are_reexported():
    for name in dem.quaternions.__all__:
        if name in dem.multisphere.__all__:
            assert getattr(dem.multisphere, name) is getattr(dem.quaternions, name)
    for name in dem.mass_properties.__all__:
        assert getattr(dem.multisphere, name) is getattr(dem.mass_properties, name)


def test_batched_matrices_equal_single():
    q = random_quaternions(np.random.default_rng(4), 20)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-15)
    batch = quaternion_to_matrix(q)
    assert batch.shape == (20, 3, 3)
    for qi, mi in zip(q, batch, strict=True):
        np.testing.assert_array_equal(quaternion_to_matrix(qi), mi)


def test_random_quaternions_uniform():
    """Uniform rotations: the rotated z axis has a uniform cosine (mean 0, variance 1/3)."""
    q = random_quaternions(np.random.default_rng(0), 20000)
    z = quaternion_to_matrix(q)[:, :, 2]
    assert abs(z.mean()) < 0.02 and abs((z**2).mean() - 1 / 3) < 0.01


def test_rotation_vector():
    theta = np.array([0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(quaternion_to_matrix(rotation_vector_to_quaternion(theta)) @ [1.0, 0, 0],
                               [0, 1, 0], atol=1e-15)  # fmt: skip
    np.testing.assert_array_equal(rotation_vector_to_quaternion(np.zeros(3)), [1.0, 0, 0, 0])
    small = np.array([1e-10, -2e-10, 3e-10])
    np.testing.assert_allclose(rotation_vector_to_quaternion(small)[1:], 0.5 * small, rtol=1e-12)
    # composing two rotations about one axis adds the angles
    a, b = rotation_vector_to_quaternion([[0.3, 0, 0], [0.4, 0, 0]])
    np.testing.assert_allclose(quaternion_product(a, b), rotation_vector_to_quaternion([0.7, 0, 0]),
                               atol=1e-15)  # fmt: skip
