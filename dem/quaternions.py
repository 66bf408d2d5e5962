"""Unit-quaternion helpers (plain numpy, for set-up code, not for kernels).

Quaternions are unit (w, x, y, z) and rotate body -> world, ``v_w = q (0, v_b) q*``
(physics.md §5.3).  Functions take one quaternion (4,) or a stack (..., 4).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "matrix_to_quaternion",
    "normalise_quaternion",
    "quaternion_conjugate",
    "quaternion_product",
    "quaternion_to_matrix",
    "random_quaternions",
    "rotate_vectors",
    "rotation_vector_to_quaternion",
]


def normalise_quaternion(q) -> np.ndarray:
    """Unit quaternion(s) (..., 4) (w, x, y, z); raises ValueError on a zero quaternion."""
    q = np.asarray(q, float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("cannot normalise a zero quaternion")
    return q / n


def quaternion_conjugate(q) -> np.ndarray:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_product(p, q) -> np.ndarray:
    """Hamilton product p q of (..., 4) quaternions (apply q first, then p)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrix R(q), (3, 3) for one quaternion or (..., 3, 3) for (..., 4), of
    quaternion(s) normalised first: v_w = R v_b."""
    q = normalise_quaternion(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)  # fmt: skip


def matrix_to_quaternion(matrix) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a proper rotation matrix (Shepperd's method).

    Raises ValueError if ``matrix`` is not orthonormal with determinant +1 (tolerance 1e-6).
    """
    m = np.asarray(matrix, float)
    if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=1e-6) or np.linalg.det(m) < 0:
        raise ValueError("matrix_to_quaternion needs a (3, 3) rotation matrix (orthonormal, det +1)")
    tr = np.trace(m)
    k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i, j, l = (k - 1), k % 3, (k + 1) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[l, l])
        q = np.empty(4)
        q[0] = (m[l, j] - m[j, l]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + l] = (m[l, i] + m[i, l]) / s
    q = normalise_quaternion(q)
    return -q if q[0] < 0 else q


def rotate_vectors(q, vectors) -> np.ndarray:
    """Rotate (3,) or (n, 3) vectors by the unit quaternion q: v' = q (0, v) q* = R(q) v."""
    return np.asarray(vectors, float) @ quaternion_to_matrix(q).T


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 4) unit quaternions uniform on the rotation group (normalised 4-D Gaussians)."""
    return normalise_quaternion(rng.normal(size=(int(n), 4)))


def rotation_vector_to_quaternion(rotation) -> np.ndarray:
    """Unit quaternion(s) (..., 4) of rotation vector(s) theta (..., 3) [rad]:
    (cos(|theta| / 2), sin(|theta| / 2) theta / |theta|); the identity for theta = 0."""
    t = np.asarray(rotation, float)
    angle = np.linalg.norm(t, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(a / 2) / a -> 1/2 as a -> 0 (series below 1e-8 rad, exact to double precision)
    scale = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5 - angle**2 / 48)
    return np.concatenate([np.cos(half), scale * t], axis=-1)
