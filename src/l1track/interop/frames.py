"""Frames and thrust between l1track and PX4/MAVLink, in one tested place.

l1track (``docs/conventions.md``): world z up, read as **ENU** here (x east, y north, z up),
body **FLU**, quaternions scalar-last ``(x, y, z, w)``, thrust in newtons.
PX4/MAVLink: local frame **NED**, body **FRD**, quaternions scalar-first ``(w, x, y, z)``,
collective thrust normalised to ``[0, 1]``.

The world map is the ENU <-> NED swap used by ROS (REP 103/105) and PX4's ROS 2 bridge:
``x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu``; the body map is ``FRD = diag(1, -1, -1) FLU``.
So l1track's heading 0 (body x along world x = east) is PX4 yaw +90 deg, and a heading of
+90 deg (north) is PX4 yaw 0. Both maps are their own inverse.

Thrust (:class:`ThrustMap`): linear in force through the hover throttle,
``u = u_hover T / (m g)``, ``T = u m g / u_hover``. This is how PX4's own multicopter position
controller turns a collective acceleration into a normalised thrust (its ``hover_thrust``,
``MPC_THR_HOVER`` or the hover-thrust estimator), and it is right when the motors' thrust
curve is linearised by ``THR_MDL_FAC`` (PX4 inverts ``f u^2 + (1 - f) u`` in the mixer).

Example:
    >>> import numpy as np
    >>> from l1track.interop.frames import quat_flu_enu_to_frd_ned, ThrustMap
    >>> q = quat_flu_enu_to_frd_ned([0.0, 0.0, 0.0, 1.0])  # level, facing east
    >>> np.round(q, 4).tolist()  # (w, x, y, z): PX4 yaw +90 deg
    [0.7071, 0.0, 0.0, 0.7071]
    >>> ThrustMap(hover_throttle=0.5, mass_kg=1.0).normalised(9.81)
    0.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from l1track.math.so3 import quat_to_rot, rot_to_quat
from l1track.validation import Collector, check_in_range, check_positive

__all__ = [
    "ENU_TO_NED",
    "FLU_TO_FRD",
    "ThrustMap",
    "quat_flu_enu_to_frd_ned",
    "quat_frd_ned_to_flu_enu",
    "rot_flu_enu_to_frd_ned",
    "rot_frd_ned_to_flu_enu",
    "vec_enu_to_ned",
    "vec_flu_to_frd",
    "vec_frd_to_flu",
    "vec_ned_to_enu",
]

#: ENU -> NED world vectors (a symmetric permutation: its own inverse).
ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FLU -> FRD body vectors (its own inverse).
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


def vec_enu_to_ned(v_enu: ArrayLike) -> np.ndarray:
    """A world vector (position [m], velocity [m/s], ...) from ENU to NED (3)."""
    return ENU_TO_NED @ np.asarray(v_enu, dtype=float)


def vec_ned_to_enu(v_ned: ArrayLike) -> np.ndarray:
    """A world vector from NED to ENU (3)."""
    return ENU_TO_NED @ np.asarray(v_ned, dtype=float)


def vec_flu_to_frd(v_flu: ArrayLike) -> np.ndarray:
    """A body vector (body rate [rad/s], force [N]) from FLU to FRD (3)."""
    return FLU_TO_FRD @ np.asarray(v_flu, dtype=float)


def vec_frd_to_flu(v_frd: ArrayLike) -> np.ndarray:
    """A body vector from FRD to FLU (3)."""
    return FLU_TO_FRD @ np.asarray(v_frd, dtype=float)


def rot_flu_enu_to_frd_ned(R_enu_flu: ArrayLike) -> np.ndarray:
    """R (body FLU -> world ENU) to R (body FRD -> world NED) (3, 3)."""
    return ENU_TO_NED @ np.asarray(R_enu_flu, dtype=float) @ FLU_TO_FRD


def rot_frd_ned_to_flu_enu(R_ned_frd: ArrayLike) -> np.ndarray:
    """R (body FRD -> world NED) to R (body FLU -> world ENU) (3, 3)."""
    return ENU_TO_NED @ np.asarray(R_ned_frd, dtype=float) @ FLU_TO_FRD


def quat_flu_enu_to_frd_ned(q_xyzw: ArrayLike) -> np.ndarray:
    """l1track's quaternion (x, y, z, w), FLU -> ENU, to MAVLink's (w, x, y, z), FRD -> NED.

    The result has w >= 0 (``q`` and ``-q`` are the same attitude).
    """
    q = np.asarray(q_xyzw, dtype=float)
    R = rot_flu_enu_to_frd_ned(quat_to_rot(q / np.linalg.norm(q)))
    x, y, z, w = rot_to_quat(np.ascontiguousarray(R))
    out = np.array([w, x, y, z])
    return out if out[0] >= 0.0 else -out


def quat_frd_ned_to_flu_enu(q_wxyz: ArrayLike) -> np.ndarray:
    """MAVLink's quaternion (w, x, y, z), FRD -> NED, to l1track's (x, y, z, w), FLU -> ENU."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float)
    q = np.array([x, y, z, w]) / math.sqrt(w * w + x * x + y * y + z * z)
    R = rot_frd_ned_to_flu_enu(quat_to_rot(q))
    return rot_to_quat(np.ascontiguousarray(R))


@dataclass(frozen=True, kw_only=True)
class ThrustMap:
    """Collective thrust [N] <-> PX4 normalised thrust [0, 1], linear through the hover throttle.

    Attributes:
        hover_throttle: normalised thrust that holds the vehicle's weight (PX4
            ``MPC_THR_HOVER``) [-], in (0, 1).
        mass_kg: the mass that ``hover_throttle`` holds [kg].
        gravity_m_s2: gravity [m/s^2].
    """

    hover_throttle: float = 0.5  # [-]
    mass_kg: float = 1.0  # [kg]
    gravity_m_s2: float = 9.81  # [m/s^2]

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "hover_throttle", self.hover_throttle, 0.0, 1.0, lo_open=True,
              hi_open=True)  # fmt: skip
        c.run(check_positive, "mass_kg", self.mass_kg)
        c.run(check_positive, "gravity_m_s2", self.gravity_m_s2)
        c.raise_if_any()

    @property
    def full_thrust_n(self) -> float:
        """Collective thrust at normalised thrust 1 [N]."""
        return self.mass_kg * self.gravity_m_s2 / self.hover_throttle

    def normalised(self, thrust_n: float) -> float:
        """Normalised thrust for a collective thrust [N], clamped to [0, 1]."""
        return min(max(float(thrust_n) / self.full_thrust_n, 0.0), 1.0)

    def newtons(self, normalised: float) -> float:
        """Collective thrust [N] for a normalised thrust (clamped to [0, 1] first)."""
        return min(max(float(normalised), 0.0), 1.0) * self.full_thrust_n
