"""Small SO(3) helpers of the baseline controllers (numpy only, RotorPy's conventions).

Quaternions are ``[i, j, k, w]`` (scalar last) and rotate body vectors into the world frame,
``v_world = R @ v_body``. The 3-vector products are written out: ``numpy.cross`` costs about
20 us per call on 3-vectors, which is most of a controller step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

__all__ = ["E3", "as_vec3", "attitude_error", "cross", "hat", "quat_to_rot", "rot_to_quat",
           "unit_with_derivatives", "vee"]

E3 = np.array([0.0, 0.0, 1.0])
"""The world (and body) z axis, up in RotorPy."""


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a x b`` of two 3-vectors, shape (3,)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def hat(v: FloatArray) -> FloatArray:
    """The skew-symmetric matrix of a 3-vector: ``hat(v) @ u == cross(v, u)``, shape (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(S: FloatArray) -> FloatArray:
    """Inverse of :func:`hat` for a (near) skew-symmetric ``S`` (3, 3), shape (3,)."""
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def quat_to_rot(q: Any) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion ``[i, j, k, w]`` (normalised here).

    Raises
    ------
    ValueError
        A zero or non-finite quaternion.
    """
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 1e-12):
        raise ValueError(f"Parameter state['q'] must be a finite non-zero quaternion, got {q!r}")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rot_to_quat(R: FloatArray) -> FloatArray:
    """Unit quaternion ``[i, j, k, w]`` with ``w >= 0`` of a rotation matrix (3, 3), shape (4,)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1e-300, 1.0 + R[i, i] - R[j, j] - R[k, k]))
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q = q / np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def unit_with_derivatives(a: FloatArray, a_dot: FloatArray, a_ddot: FloatArray
                          ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The unit vector ``u = a / |a|`` and its first two time derivatives.

    Parameters
    ----------
    a, a_dot, a_ddot : ndarray, shape (3,)
        A vector and its first two time derivatives (any unit, per s and per s^2).

    Returns
    -------
    u, u_dot, u_ddot : ndarray, shape (3,)
        1, 1/s, 1/s^2.

    Raises
    ------
    ValueError
        ``|a| < 1e-9``.
    """
    n = math.sqrt(float(a @ a))
    if n < 1e-9:
        raise ValueError("Parameter a must be a non-zero vector (cannot normalise it)")
    u = a / n
    n_dot = float(u @ a_dot)
    u_dot = (a_dot - u * n_dot) / n
    u_ddot = (a_ddot - 2.0 * u_dot * n_dot - u * (float(u_dot @ a_dot) + float(u @ a_ddot))) / n
    return u, u_dot, u_ddot


def attitude_error(R: FloatArray, Rd: FloatArray) -> tuple[FloatArray, float]:
    """Lee's attitude error ``e_R = vee(Rd^T R - R^T Rd) / 2`` and error function ``Psi``.

    Parameters
    ----------
    R, Rd : ndarray, shape (3, 3)
        Actual and desired attitude.

    Returns
    -------
    e_R : ndarray, shape (3,)
        Dimensionless; ``|e_R| = sin(angle)`` for a rotation about one axis.
    psi : float
        ``Psi = tr(I - Rd^T R) / 2`` in ``[0, 2]``, i.e. ``1 - cos(angle)``.
    """
    E = Rd.T @ R
    return 0.5 * vee(E - E.T), 0.5 * (3.0 - float(np.trace(E)))


def as_vec3(value: Any, name: str) -> FloatArray:
    """A finite 3-vector from a scalar (broadcast) or array_like of shape (3,).

    Raises
    ------
    ValueError
        Another shape, or a non-finite entry (the message names ``name``).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"Parameter {name} must be a finite number or 3-vector, got {value!r}")
    return arr.copy()
