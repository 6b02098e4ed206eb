"""PX4 frames (world NED, body FRD, scalar-first quaternions) -> l1track's (ENU, FLU, scalar-last).

This module is the ONE place where a logged vector or attitude changes frame; every reader calls
it. Conventions (``docs/conventions.md``):

- world: PX4's north-east-down becomes east-north-up, ``p_enu = (p_e, p_n, -p_d)``, the ROS
  REP-103 mapping (a proper rotation, det = +1);
- body: PX4's forward-right-down becomes forward-left-up, ``v_flu = (v_f, -v_r, -v_d)``, a
  rotation by pi about the forward axis;
- attitude: ``R_enu_flu = T_ned^enu R_ned_frd T_frd^flu``; PX4's quaternion is ``[w, x, y, z]``,
  l1track's is ``[x, y, z, w]``.

Example:
    >>> import numpy as np
    >>> from l1track.logs.frames import quat_ned_frd_to_enu_flu, vec_ned_to_enu
    >>> vec_ned_to_enu(np.array([1.0, 2.0, 3.0])).tolist()
    [2.0, 1.0, -3.0]
    >>> # level, nose north in PX4 = yaw +90 deg about z-up in l1track
    >>> np.round(quat_ned_frd_to_enu_flu(np.array([1.0, 0.0, 0.0, 0.0])), 4).tolist()
    [0.0, 0.0, 0.7071, 0.7071]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BODY_FRD_TO_FLU",
    "WORLD_NED_TO_ENU",
    "quat_ned_frd_to_enu_flu",
    "vec_frd_to_flu",
    "vec_ned_to_enu",
]

FloatArray = NDArray[np.float64]

# world: ENU = T @ NED (swap north/east, negate down)
WORLD_NED_TO_ENU: FloatArray = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# body: FLU = T @ FRD (rotation by pi about forward); its own inverse
BODY_FRD_TO_FLU: FloatArray = np.diag([1.0, -1.0, -1.0])


def vec_ned_to_enu(v: FloatArray) -> FloatArray:
    """World vectors NED -> ENU, shape (..., 3) -> (..., 3) (positions, velocities, forces)."""
    v = np.asarray(v, dtype=np.float64)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def vec_frd_to_flu(v: FloatArray) -> FloatArray:
    """Body vectors FRD -> FLU, shape (..., 3) -> (..., 3) (rates, specific force, torques)."""
    v = np.asarray(v, dtype=np.float64)
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


def quat_ned_frd_to_enu_flu(q_wxyz: FloatArray) -> FloatArray:
    """PX4 quaternion ``[w, x, y, z]`` (FRD -> NED) -> l1track's ``[x, y, z, w]`` (FLU -> ENU).

    Args:
        q_wxyz: shape (4,) or (N, 4); need not be exactly unit (normalised here).

    Returns:
        Unit quaternions, scalar-last, same leading shape, with ``w >= 0``.
    """
    from scipy.spatial.transform import Rotation

    q = np.asarray(q_wxyz, dtype=np.float64)
    single = q.ndim == 1
    q2 = np.atleast_2d(q)
    r_ned_frd = Rotation.from_quat(q2[:, [1, 2, 3, 0]]).as_matrix()
    r = WORLD_NED_TO_ENU @ r_ned_frd @ BODY_FRD_TO_FLU
    out = Rotation.from_matrix(r).as_quat()
    out = np.where(out[:, 3:4] < 0.0, -out, out)
    return out[0] if single else out
