"""SO(3) helpers used by the compiled closed loop and by the Python API.

Conventions (see ``docs/conventions.md``): rotation matrices ``R_wb`` map body-frame
vectors to world-frame vectors; quaternions are scalar-last ``[x, y, z, w]`` (the order of
``scipy.spatial.transform.Rotation.as_quat`` and RotorPy) and unit-norm.

Every function is a numba ``@njit`` kernel and is also callable from Python.

Example:
    >>> import numpy as np
    >>> from l1track.math.so3 import hat, vee
    >>> w = np.array([1.0, 2.0, 3.0])
    >>> bool(np.allclose(vee(hat(w)), w))
    True
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "attitude_error_entries",
    "attitude_error_vector",
    "exp_so3",
    "hat",
    "log_so3",
    "quat_to_rot",
    "quat_to_rot_entries",
    "quat_to_rot_into",
    "rot_to_quat",
    "vee",
]


@njit(cache=True)
def hat(w: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``S(w)`` with ``S(w) y = w x y`` (paper notation S)."""
    out = np.zeros((3, 3))
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    return out


@njit(cache=True)
def vee(W: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat` (``S^{-1}``) applied to the skew part of ``W``."""
    out = np.empty(3)
    out[0] = 0.5 * (W[2, 1] - W[1, 2])
    out[1] = 0.5 * (W[0, 2] - W[2, 0])
    out[2] = 0.5 * (W[1, 0] - W[0, 1])
    return out


@njit(cache=True, error_model="numpy")
def quat_to_rot_entries(
    qx: float, qy: float, qz: float, qw: float
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Entries (R00, R01, R02, R10, ..., R22) of the rotation of ``[qx, qy, qz, qw]``.

    The allocation-free core of :func:`quat_to_rot` (normalises on the fly); the compiled
    loop calls it with scalars so that no array is created per physics step.
    """
    inv_n = 1.0 / np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x = qx * inv_n
    y = qy * inv_n
    z = qz * inv_n
    w = qw * inv_n
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - z * w),
        2.0 * (x * z + y * w),
        2.0 * (x * y + z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - x * w),
        2.0 * (x * z - y * w),
        2.0 * (y * z + x * w),
        1.0 - 2.0 * (x * x + y * y),
    )


@njit(cache=True, error_model="numpy", inline="always")
def quat_to_rot_into(q: np.ndarray, R: np.ndarray) -> None:
    """Write the rotation matrix of the scalar-last quaternion ``q`` into ``R`` (3, 3)."""
    e = quat_to_rot_entries(q[0], q[1], q[2], q[3])
    R[0, 0] = e[0]
    R[0, 1] = e[1]
    R[0, 2] = e[2]
    R[1, 0] = e[3]
    R[1, 1] = e[4]
    R[1, 2] = e[5]
    R[2, 0] = e[6]
    R[2, 1] = e[7]
    R[2, 2] = e[8]


@njit(cache=True)
def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a scalar-last quaternion ``[x, y, z, w]`` (normalised on the fly)."""
    R = np.empty((3, 3))
    quat_to_rot_into(q, R)
    return R


@njit(cache=True)
def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Scalar-last unit quaternion of a rotation matrix, with ``w >= 0`` (Shepperd's method)."""
    q = np.empty(4)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > R[0, 0] and tr > R[1, 1] and tr > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + tr)
        q[3] = 0.25 * s
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = (R[0, 2] - R[2, 0]) / s
        q[2] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q[3] = (R[2, 1] - R[1, 2]) / s
        q[0] = 0.25 * s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q[3] = (R[0, 2] - R[2, 0]) / s
        q[0] = (R[0, 1] + R[1, 0]) / s
        q[1] = 0.25 * s
        q[2] = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q[3] = (R[1, 0] - R[0, 1]) / s
        q[0] = (R[0, 2] + R[2, 0]) / s
        q[1] = (R[1, 2] + R[2, 1]) / s
        q[2] = 0.25 * s
    if q[3] < 0.0:
        for i in range(4):
            q[i] = -q[i]
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] = q[i] / n
    return q


@njit(cache=True)
def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation ``exp(S(w))`` (Rodrigues), accurate near ``|w| = 0``."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    W = hat(w)
    if th < 1e-8:
        a = 1.0 - th * th / 6.0
        b = 0.5 - th * th / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / (th * th)
    return np.eye(3) + a * W + b * (W @ W)


@njit(cache=True)
def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``w`` with ``exp(S(w)) = R``, ``|w| <= pi``; accurate near 0 and pi.

    The angle is ``atan2(|vee(R)|, (tr R - 1) / 2)`` (``vee(R) = sin(th) n``), accurate at every
    angle, unlike ``arccos`` near 0 and pi. Within 1e-4 rad of pi the axis comes from the
    symmetric part ``(R + R^T) / 2 = cos(th) I + (1 - cos(th)) n n^T`` and its sign from
    ``vee(R)``; at pi exactly both signs are the same rotation.
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    v = vee(R)
    s = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    th = np.arctan2(s, c)
    out = np.empty(3)
    if th < 1e-6:
        for i in range(3):
            out[i] = v[i] * (1.0 + th * th / 6.0)  # th / sin(th) to O(th^4)
        return out
    if np.pi - th < 1e-4:
        B = 0.5 * (R + R.T)
        d0 = B[0, 0] - c
        d1 = B[1, 1] - c
        d2 = B[2, 2] - c
        n = np.empty(3)
        if d0 >= d1 and d0 >= d2:
            n[0] = np.sqrt(max(d0, 0.0) / (1.0 - c))
            n[1] = B[0, 1] / ((1.0 - c) * n[0])
            n[2] = B[0, 2] / ((1.0 - c) * n[0])
        elif d1 >= d2:
            n[1] = np.sqrt(max(d1, 0.0) / (1.0 - c))
            n[0] = B[0, 1] / ((1.0 - c) * n[1])
            n[2] = B[1, 2] / ((1.0 - c) * n[1])
        else:
            n[2] = np.sqrt(max(d2, 0.0) / (1.0 - c))
            n[0] = B[0, 2] / ((1.0 - c) * n[2])
            n[1] = B[1, 2] / ((1.0 - c) * n[2])
        nn = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        # the sign consistent with the (small) skew part
        sgn = 1.0
        if v[0] * n[0] + v[1] * n[1] + v[2] * n[2] < 0.0:
            sgn = -1.0
        for i in range(3):
            out[i] = sgn * th * n[i] / nn
        return out
    for i in range(3):
        out[i] = th * v[i] / s
    return out


@njit(cache=True)
def attitude_error_entries(R_e: np.ndarray, K_R: np.ndarray) -> tuple[float, float, float]:
    """The three entries of :func:`attitude_error_vector`, without allocating."""
    return (
        K_R[2] * R_e[2, 1] - R_e[1, 2] * K_R[1],
        K_R[0] * R_e[0, 2] - R_e[2, 0] * K_R[2],
        K_R[1] * R_e[1, 0] - R_e[0, 1] * K_R[0],
    )


@njit(cache=True)
def attitude_error_vector(R_e: np.ndarray, K_R: np.ndarray) -> np.ndarray:
    """``S^{-1}(K_R R_e - R_e^T K_R)`` of the attitude law (13); ``K_R`` is (3,) diagonal."""
    e = attitude_error_entries(R_e, K_R)
    out = np.empty(3)
    out[0] = e[0]
    out[1] = e[1]
    out[2] = e[2]
    return out
