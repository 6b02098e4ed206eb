"""PX4's MAVLink vocabulary used by ``offboard`` and ``sitl``: custom modes, type_mask bits.

PX4 packs its mode into HEARTBEAT.custom_mode as ``main << 16 | sub << 24``; MAV_CMD_DO_SET_MODE
takes ``param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``, ``param2 = main``, ``param3 = sub``.

Example:
    >>> from l1track.interop.px4 import Px4Mode, custom_mode, mode_of
    >>> mode_of(custom_mode(Px4Mode.OFFBOARD)) is Px4Mode.OFFBOARD
    True
"""

from __future__ import annotations

import enum
import os
from typing import Any

__all__ = [
    "MAIN_AUTO",
    "MAIN_OFFBOARD",
    "SUB_AUTO_LOITER",
    "TYPEMASK_BODY_RATES_IGNORE",
    "Px4Mode",
    "custom_mode",
    "load_mavutil",
    "mode_of",
]

MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_OFFBOARD = 6
SUB_AUTO_LOITER = 3

#: SET_ATTITUDE_TARGET type_mask bits (ATTITUDE_TARGET_TYPEMASK_*).
TYPEMASK_BODY_ROLL_RATE_IGNORE = 1
TYPEMASK_BODY_PITCH_RATE_IGNORE = 2
TYPEMASK_BODY_YAW_RATE_IGNORE = 4
TYPEMASK_BODY_RATES_IGNORE = 1 | 2 | 4
TYPEMASK_THRUST_IGNORE = 64
TYPEMASK_ATTITUDE_IGNORE = 128


class Px4Mode(enum.Enum):
    """The PX4 modes this package uses: (main, sub)."""

    POSITION = (MAIN_POSCTL, 0)
    HOLD = (MAIN_AUTO, SUB_AUTO_LOITER)  # AUTO.LOITER ("Hold")
    OFFBOARD = (MAIN_OFFBOARD, 0)
    OTHER = (-1, -1)


def custom_mode(mode: Px4Mode) -> int:
    """HEARTBEAT.custom_mode of a mode."""
    main, sub = mode.value
    return (main << 16) | (sub << 24)


def mode_of(custom: int) -> Px4Mode:
    """The mode of a HEARTBEAT.custom_mode (OTHER if not one of ours)."""
    main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
    if main == MAIN_OFFBOARD:
        return Px4Mode.OFFBOARD
    if main == MAIN_AUTO and sub == SUB_AUTO_LOITER:
        return Px4Mode.HOLD
    if main == MAIN_POSCTL:
        return Px4Mode.POSITION
    return Px4Mode.OTHER


def load_mavutil() -> Any:
    """pymavlink's ``mavutil`` on MAVLink 2 with the ``common`` dialect (what PX4 speaks).

    pymavlink chooses the wire protocol from the ``MAVLINK20`` environment variable; it is set
    here (if unset) because ODOMETRY and SET_ATTITUDE_TARGET's extensions are MAVLink 2 only.
    """
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    mavutil.set_dialect("common")
    return mavutil
