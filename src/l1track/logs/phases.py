"""Flight phases of a log (armed, airborne, modes) and which identifications it supports.

Airborne: the land detector's ``landed == 0`` where it is logged, trimmed to the times the
vehicle is 0.1 m above its height while landed (when positions are logged); a ULog without a
land detector counts as airborne while armed; a CSV without ``landed`` counts as airborne
throughout.
Intervals are [start, end] in log time [s].

Example:
    >>> import numpy as np
    >>> from l1track.logs.phases import intervals
    >>> t = np.arange(6.0)
    >>> intervals(t, np.array([0, 1, 1, 0, 1, 1]) > 0.5)
    [(1.0, 3.0), (4.0, 5.0)]
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from l1track.logs.flightlog import FlightLog

__all__ = ["Capability", "FlightPhases", "Support", "flight_phases", "intervals", "supported"]

BoolArray = NDArray[np.bool_]
# attitude-fit minimum: setpoint RMS (about its mean) per axis [rad] = 1 degree
MIN_TILT_EXCITATION_RAD = np.deg2rad(1.0)
# drag-fit minimum: horizontal speed reached [m/s]
MIN_SPEED_M_S = 1.0
# height above the ground (the median height while landed) that counts as off the ground [m]
GROUND_CLEARANCE_M = 0.1


def intervals(t_s: NDArray[np.float64], flag: BoolArray) -> list[tuple[float, float]]:
    """Maximal [start, end] runs where ``flag`` is true; a run ends at the next sample's time."""
    out: list[tuple[float, float]] = []
    start = None
    for i, f in enumerate(flag):
        if f and start is None:
            start = float(t_s[i])
        elif not f and start is not None:
            out.append((start, float(t_s[i])))
            start = None
    if start is not None:
        out.append((start, float(t_s[-1])))
    return out


@dataclass(frozen=True, kw_only=True)
class FlightPhases:
    """When the vehicle was armed and airborne [s, s] and its flight modes."""

    armed: tuple[tuple[float, float], ...]
    airborne: tuple[tuple[float, float], ...]
    modes: tuple[tuple[float, str], ...]

    @property
    def airborne_s(self) -> float:
        """Total airborne time [s]."""
        return float(sum(b - a for a, b in self.airborne))


def _off_the_ground(
    log: FlightLog, airborne: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Trim airborne intervals to the times the vehicle is above its ground height.

    PX4's land detector clears ``landed`` while the motors spool up on the ground (in the SITL
    take-off, at 16.7 s, two seconds before the vehicle climbs) and sets it after touch-down:
    samples on the ground do not obey the flight model. The ground height is the median logged
    height while landed; a sample counts when it is ``GROUND_CLEARANCE_M`` above it.
    """
    if log.position_w is None or log.landed is None or not airborne:
        return airborne
    landed = log.landed.values > 0.5
    if not landed.any():
        return airborne
    z = log.position_w.values[:, 2]
    z_ground = float(np.median(np.interp(log.landed.t_s[landed], log.position_w.t_s, z)))
    up = intervals(log.position_w.t_s, z > z_ground + GROUND_CLEARANCE_M)
    out = []
    for a, b in airborne:
        for c, d in up:
            lo, hi = max(a, c), min(b, d)
            if hi > lo:
                out.append((lo, hi))
    return out


def flight_phases(log: FlightLog) -> FlightPhases:
    """Armed and airborne intervals and mode changes of ``log``."""
    armed: list[tuple[float, float]] = []
    if log.armed is not None and len(log.armed):
        armed = intervals(log.armed.t_s, log.armed.values > 0.5)
    airborne: list[tuple[float, float]] = []
    if log.landed is not None and len(log.landed):
        airborne = intervals(log.landed.t_s, log.landed.values < 0.5)
    elif armed:
        airborne = list(armed)
    elif log.format.value != "ulog" and log.velocity_w is not None:
        airborne = [(float(log.velocity_w.t_s[0]), float(log.velocity_w.t_s[-1]))]
    airborne = _off_the_ground(log, airborne)
    return FlightPhases(
        armed=tuple(armed),
        airborne=tuple(airborne),
        modes=tuple((m.t_s, m.mode) for m in log.modes),
    )


class Capability(enum.Enum):
    """What ``l1track identify --log`` can estimate."""

    ATTITUDE = "attitude"
    THRUST = "thrust"
    DRAG = "drag"
    REPLAY = "replay"


@dataclass(frozen=True, kw_only=True)
class Support:
    """Whether ``capability`` is supported, and why (or why not)."""

    capability: Capability
    supported: bool
    reason: str


def _airborne_mask(t: NDArray[np.float64], phases: FlightPhases) -> BoolArray:
    m = np.zeros(t.size, dtype=bool)
    for a, b in phases.airborne:
        m |= (t >= a) & (t <= b)
    return m


def supported(log: FlightLog, phases: FlightPhases | None = None) -> list[Support]:
    """Which identifications the log's topics and excitation support, each with a reason."""
    phases = phases if phases is not None else flight_phases(log)
    out: list[Support] = []
    if phases.airborne_s <= 0.0:
        note = "no airborne phase (landed or not armed throughout)"
        return [Support(capability=c, supported=False, reason=note) for c in Capability]
    # attitude
    if log.quat_wb is None or log.quat_sp_wb is None:
        out.append(
            Support(
                capability=Capability.ATTITUDE,
                supported=False,
                reason="needs attitude and attitude setpoint",
            )
        )
    else:
        from scipy.spatial.transform import Rotation

        sp = log.quat_sp_wb
        m = _airborne_mask(sp.t_s, phases)
        if m.sum() < 40:
            out.append(
                Support(
                    capability=Capability.ATTITUDE,
                    supported=False,
                    reason=f"{int(m.sum())} airborne setpoint samples (needs 40)",
                )
            )
        else:
            eul = Rotation.from_quat(sp.values[m]).as_euler("ZYX")
            rms = np.std(eul[:, 1:], axis=0)  # pitch, roll: small-angle excitation measure
            ok = bool(np.max(rms) >= MIN_TILT_EXCITATION_RAD)
            out.append(
                Support(
                    capability=Capability.ATTITUDE,
                    supported=ok,
                    reason=f"setpoint RMS roll {np.rad2deg(rms[1]):.2f} deg, pitch "
                    f"{np.rad2deg(rms[0]):.2f} deg at {sp.rate_hz:.0f} Hz (needs >= 1 deg)",
                )
            )
    # thrust
    if log.specific_force_b is None or log.motor_command is None:
        out.append(
            Support(
                capability=Capability.THRUST,
                supported=False,
                reason="needs accelerometer and motor commands",
            )
        )
    else:
        out.append(
            Support(
                capability=Capability.THRUST,
                supported=True,
                reason=f"motor commands at {log.motor_command.rate_hz:.0f} Hz, "
                f"accelerometer at {log.specific_force_b.rate_hz:.0f} Hz",
            )
        )
    # drag
    if log.velocity_w is None or log.quat_wb is None or log.specific_force_b is None:
        out.append(
            Support(
                capability=Capability.DRAG,
                supported=False,
                reason="needs velocity, attitude and accelerometer",
            )
        )
    else:
        v = log.velocity_w
        m = _airborne_mask(v.t_s, phases)
        vmax = float(np.max(np.linalg.norm(v.values[m, :2], axis=1))) if m.any() else 0.0
        out.append(
            Support(
                capability=Capability.DRAG,
                supported=vmax >= MIN_SPEED_M_S,
                reason=f"horizontal speed up to {vmax:.2f} m/s (needs >= {MIN_SPEED_M_S:g})",
            )
        )
    # replay
    if log.position_sp_w is not None:
        out.append(
            Support(
                capability=Capability.REPLAY,
                supported=True,
                reason=f"position setpoints at {log.position_sp_w.rate_hz:.0f} Hz",
            )
        )
    elif log.position_w is not None:
        out.append(
            Support(
                capability=Capability.REPLAY,
                supported=True,
                reason="no setpoints: the flown path is the reference",
            )
        )
    else:
        out.append(
            Support(capability=Capability.REPLAY, supported=False, reason="no position or setpoint")
        )
    return out
