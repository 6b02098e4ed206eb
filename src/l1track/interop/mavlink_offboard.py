"""``l1track offboard``: l1track's controller flying a PX4 vehicle over MAVLink.

The loop (``docs/offboard.md``):

1. wait for the vehicle's HEARTBEAT (sending ours at 1 Hz), ask for LOCAL_POSITION_NED and
   ATTITUDE_QUATERNION at ``telemetry_hz`` with MAV_CMD_SET_MESSAGE_INTERVAL, wait for fresh
   telemetry;
2. stream a setpoint (level at the current heading, hover thrust) at the controller rate for
   ``preamble_s`` before any mode switch (PX4 refuses OFFBOARD without a stream);
3. arm (only with ``arm=True``) and switch to OFFBOARD (only with ``set_offboard=True``;
   otherwise wait for the pilot to switch);
4. fly: every controller period (``config.rates.control_hz``) convert the newest telemetry
   (NED/FRD -> ENU/FLU, :mod:`l1track.interop.frames`), run
   :meth:`~l1track.control.stepwise.Controller.update` on the trajectory anchored at the
   vehicle's position at the start, send SET_ATTITUDE_TARGET (quaternion FRD -> NED, thrust
   through :class:`~l1track.interop.frames.ThrustMap`);
5. end (duration reached) or fail safe (stale telemetry, position error, tilt, non-finite
   command, the vehicle leaving OFFBOARD, Ctrl-C): stop the trajectory, ask the autopilot for
   its HOLD mode (AUTO.LOITER) and stop streaming, so PX4's offboard-loss failsafe is the
   backstop if the mode command is lost. One line on stderr says why.

pymavlink is imported lazily (extra ``l1track[mavlink]``).

Example:
    >>> from l1track.interop.mavlink_offboard import OffboardOptions
    >>> opt = OffboardOptions(connect="udpin:0.0.0.0:14540", set_offboard=True)
    >>> opt.stale_s, opt.max_error_m, opt.arm
    (0.25, 1.0, False)
    >>> OffboardOptions(connect="udpin:0.0.0.0:14540", stale_s=5.0)
    Traceback (most recent call last):
    ...
    l1track.validation.ConfigError: stale_s = 5.0: must be in [0.02, 2]
"""

from __future__ import annotations

import enum
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from l1track.control.config import ControllerConfig
from l1track.control.stepwise import Controller, Measurement, reference_row
from l1track.interop.frames import (
    ThrustMap,
    quat_flu_enu_to_frd_ned,
    quat_frd_ned_to_flu_enu,
    vec_frd_to_flu,
    vec_ned_to_enu,
)
from l1track.interop.px4 import (
    TYPEMASK_BODY_RATES_IGNORE,
    Px4Mode,
    load_mavutil,
    mode_of,
)
from l1track.math.so3 import log_so3, quat_to_rot
from l1track.trajectories import kernels as tk
from l1track.validation import Collector, check_in_range, check_positive
from l1track.vehicle.params import Vehicle

__all__ = [
    "EndReason",
    "OffboardOptions",
    "OffboardResult",
    "TelemetryFilter",
    "run_offboard",
]

#: Telemetry accepted as plausible (anything else is counted and ignored).
POSITION_LIMIT_M = 1.0e4
VELOCITY_LIMIT_M_S = 100.0
QUAT_NORM_TOLERANCE = 1.0e-2
RATE_LIMIT_RAD_S = 50.0
FRAME_LOCAL_NED = 1  # MAV_FRAME_LOCAL_NED
FRAME_BODY_FRD = 12  # MAV_FRAME_BODY_FRD


class EndReason(enum.Enum):
    """Why the flight ended."""

    COMPLETED = "completed"
    STALE_TELEMETRY = "stale_telemetry"
    POSITION_ERROR = "position_error"
    TILT = "tilt"
    NON_FINITE_COMMAND = "non_finite_command"
    LEFT_OFFBOARD = "left_offboard"
    INTERRUPTED = "interrupted"
    NO_VEHICLE = "no_vehicle"
    NOT_OFFBOARD = "not_offboard"
    ARM_REFUSED = "arm_refused"


@dataclass(frozen=True, kw_only=True)
class OffboardOptions:
    """How ``offboard`` talks to the vehicle and when it fails safe.

    Attributes:
        connect: pymavlink connection URL (``udpin:0.0.0.0:14540``, ``udpout:host:port``,
            ``/dev/ttyACM0``...).
        duration_s: trajectory time flown [s].
        settle_s: RMSE window starts this long after the trajectory's steady start [s].
        hover_throttle: PX4 ``MPC_THR_HOVER`` for the thrust map [-].
        telemetry_hz: rate asked for LOCAL_POSITION_NED and ATTITUDE_QUATERNION [Hz].
        stale_s: telemetry older than this fails safe [s].
        max_error_m: position error beyond this fails safe [m].
        max_tilt_rad: measured tilt beyond this fails safe [rad].
        preamble_s: setpoint stream before the mode switch [s] (PX4 needs > 0).
        wait_s: longest wait for the heartbeat, telemetry, an ACK or the pilot's switch [s].
        arm: send MAV_CMD_COMPONENT_ARM_DISARM (arm) before the flight.
        set_offboard: send MAV_CMD_DO_SET_MODE OFFBOARD after the preamble.
        planned_rate_ff: send the setpoint's body rate (finite difference of the attitude
            setpoint) as feed-forward; otherwise type_mask marks the body rates ignored.
        age_compensation: predict the position forward by velocity x its age (from the
            vehicle's time stamp, see :meth:`TelemetryFilter._sample_time`).
        odometry: ask for ODOMETRY instead of LOCAL_POSITION_NED + ATTITUDE_QUATERNION
            (all three are read whenever they arrive).
        target_system: MAVLink system id of the vehicle (0: the first heartbeat's).
        inject_bad_at_s: test option: at this flight time send malformed bytes and an
            out-of-range SET_ATTITUDE_TARGET (the vehicle must ignore them) [s]; None: never.
    """

    connect: str
    duration_s: float = 20.0  # [s]
    settle_s: float = 2.0  # [s]
    hover_throttle: float = 0.5  # [-]
    telemetry_hz: float = 100.0  # [Hz]
    stale_s: float = 0.25  # [s]
    max_error_m: float = 1.0  # [m]
    max_tilt_rad: float = math.radians(70.0)  # [rad]
    preamble_s: float = 1.0  # [s]
    wait_s: float = 30.0  # [s]
    arm: bool = False
    set_offboard: bool = False
    planned_rate_ff: bool = False
    age_compensation: bool = True
    odometry: bool = False
    target_system: int = 0
    inject_bad_at_s: float | None = None  # [s]

    def __post_init__(self) -> None:
        c = Collector()
        if not isinstance(self.connect, str) or not self.connect:
            c.add("connect", self.connect, "must be a pymavlink URL such as udpin:0.0.0.0:14540")
        c.run(check_positive, "duration_s", self.duration_s)
        c.run(check_positive, "settle_s", self.settle_s, allow_zero=True)
        c.run(check_in_range, "hover_throttle", self.hover_throttle, 0.05, 0.95)
        c.run(check_in_range, "telemetry_hz", self.telemetry_hz, 5.0, 1000.0)
        c.run(check_in_range, "stale_s", self.stale_s, 0.02, 2.0)
        c.run(check_in_range, "max_error_m", self.max_error_m, 0.05, 100.0)
        c.run(check_in_range, "max_tilt_rad", self.max_tilt_rad, 0.1, math.radians(89.0))
        c.run(check_in_range, "preamble_s", self.preamble_s, 0.5, 30.0)
        c.run(check_in_range, "wait_s", self.wait_s, 0.5, 600.0)
        c.run(check_in_range, "target_system", self.target_system, 0, 255)
        if self.inject_bad_at_s is not None:
            c.run(check_positive, "inject_bad_at_s", self.inject_bad_at_s, allow_zero=True)
        c.raise_if_any()


@dataclass(frozen=True)
class OffboardResult:
    """What happened: why it ended, tracking, timing, rejected messages, the log.

    ``log`` maps names to time-first arrays: ``t_s`` (flight time at each tick),
    ``position_w``, ``velocity_w`` (telemetry, ENU), ``quat_wb`` (FLU -> ENU, scalar-last),
    ``reference_w`` (anchored reference at the tick), ``error_m`` (telemetry position against
    the reference when the sample was taken: the vehicle's time stamp on our clock),
    ``thrust_n``, ``thrust_normalised``, ``quat_sp_wxyz_ned`` (what was sent),
    ``omega_ff_frd``, ``period_s`` (wall time since the previous tick), ``telemetry_age_s``.
    """

    reason: EndReason
    message: str
    summary: dict[str, Any]
    log: dict[str, np.ndarray] = field(repr=False)

    def save(self, folder: str | Path) -> list[Path]:
        """Write ``offboard.npz`` (the log) and ``summary.json`` into ``folder``."""
        folder = Path(folder)
        np.savez_compressed(folder / "offboard.npz", **self.log)  # type: ignore[arg-type]
        (folder / "summary.json").write_text(json.dumps(self.summary, indent=2) + "\n")
        return [folder / "offboard.npz", folder / "summary.json"]

    def flight_result(self, config: dict[str, Any]) -> Any:
        """The log as the library's :class:`~l1track.engine.results.FlightResult`.

        ``position_w``/``velocity_w`` hold the *telemetry* (offboard cannot see the true state),
        the controller columns come from the controller state at each tick, rotor columns are
        NaN (the autopilot's). Any early end is ``crashed`` (the result has no "aborted"
        status): the reason is :attr:`reason`. So ``save`` + the flight plots apply as for
        ``fly``.
        """
        from l1track.control import step as st
        from l1track.engine.results import (
            COLUMNS,
            CrashReason,
            FlightResult,
            FlightStatus,
            Histories,
        )

        lg = self.log
        n = int(lg["t_s"].size)
        width = max(i + w for i, w in COLUMNS.values())
        data = np.full((n, width), np.nan)

        def put(name: str, values: np.ndarray) -> None:
            i, w = COLUMNS[name]
            data[:, i : i + w] = np.asarray(values, dtype=float).reshape(n, w)

        if n:
            put("t_s", lg["t_s"])
            put("position_w", lg["position_w"])
            put("velocity_w", lg["velocity_w"])
            put("quat_wb", lg["quat_wb"])
            put("omega_b", lg["omega_b"])
            put("position_ref_w", lg["reference_w"])
            put("velocity_ref_w", lg["velocity_ref_w"])
            put("acceleration_ref_w", lg["acceleration_ref_w"])
            put("error_norm_m", lg["error_m"])
            cs = lg["controller_state"]
            for f in st.CONTROLLER_STATE.fields:
                if f.name in COLUMNS and COLUMNS[f.name][1] == f.width:
                    put(f.name, cs[:, f.start : f.start + f.width])
            R = np.array([quat_to_rot(np.ascontiguousarray(q)) for q in lg["quat_wb"]])
            put("tilt_rad", np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0)))
        crash = {
            EndReason.COMPLETED: CrashReason.NONE,
            EndReason.POSITION_ERROR: CrashReason.POSITION_ERROR,
            EndReason.TILT: CrashReason.LOSS_OF_CONTROL,
            EndReason.NON_FINITE_COMMAND: CrashReason.NON_FINITE,
        }.get(self.reason, CrashReason.NONE)
        status = FlightStatus.COMPLETED if self.reason is EndReason.COMPLETED else (
            FlightStatus.NON_FINITE if crash is CrashReason.NON_FINITE else FlightStatus.CRASHED
        )  # fmt: skip
        s = self.summary
        window = s["rmse_window_s"]
        return FlightResult(
            status=status,
            crash_reason=crash,
            t_end_s=float(lg["t_s"][-1]) if n else 0.0,
            rmse_m=float("nan") if s["rmse_m"] is None else float(s["rmse_m"]),
            max_error_m=float(s["max_error_m"] or 0.0),
            saturation_fraction=float("nan"),
            limited_fraction=float(np.mean(cs[:, st.S_LIMITED] > 0.5)) if n else 0.0,
            fallback_events=int(np.sum(cs[:, st.S_FALLBACK] > 0.5)) if n else 0,
            max_tilt_rad=float(np.nanmax(data[:, COLUMNS["tilt_rad"][0]])) if n else 0.0,
            steps=n,
            wall_s=float(s.get("wall_s", 0.0)),
            window_s=(float(window[0]), float(window[1])),
            seed=0,
            config={**config, "source": "offboard", "offboard": {"reason": self.reason.value}},
            histories=Histories(data=data),
        )


class TelemetryFilter:
    """Newest plausible telemetry in l1track's frames, with arrival times and rejections."""

    def __init__(self) -> None:
        self.position_w = np.full(3, np.nan)
        self.velocity_w = np.full(3, np.nan)
        self.quat_wb = np.array([0.0, 0.0, 0.0, 1.0])
        self.omega_b = np.zeros(3)
        self.t_pos: float | None = None
        self.t_pos_sample: float | None = None
        self._offset: float | None = None
        self.t_att: float | None = None
        self.rejected: dict[str, int] = {}
        self.received = 0
        self.heartbeat_mode = Px4Mode.OTHER
        self.armed = False
        self.t_heartbeat: float | None = None
        self.system = 0
        self.acks: dict[int, int] = {}

    def _reject(self, kind: str) -> None:
        self.rejected[kind] = self.rejected.get(kind, 0) + 1

    def accept(self, msg: Any, now: float, target_system: int) -> None:
        """Take one pymavlink message (anything implausible is counted, never raised)."""
        kind = msg.get_type()
        self.received += 1
        if kind == "BAD_DATA":
            self._reject("bad_data")
            return
        src = msg.get_srcSystem()
        if kind == "HEARTBEAT":
            if msg.type == 6:  # MAV_TYPE_GCS: another ground station
                return
            if self.system == 0 and (target_system in (0, src)):
                self.system = src
            if src != self.system:
                return
            self.heartbeat_mode = mode_of(int(msg.custom_mode))
            self.armed = bool(msg.base_mode & 128)
            self.t_heartbeat = now
            return
        if self.system and src != self.system:
            return
        if kind == "LOCAL_POSITION_NED":
            p = np.array([msg.x, msg.y, msg.z], dtype=float)
            v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
            if not (
                np.isfinite(p).all()
                and np.isfinite(v).all()
                and np.abs(p).max() < POSITION_LIMIT_M
                and np.abs(v).max() < VELOCITY_LIMIT_M_S
            ):
                self._reject("local_position_ned")
                return
            self.position_w = vec_ned_to_enu(p)
            self.velocity_w = vec_ned_to_enu(v)
            self.t_pos = now
            self.t_pos_sample = self._sample_time(float(msg.time_boot_ms) * 1.0e-3, now)
        elif kind == "ATTITUDE_QUATERNION":
            q = np.array([msg.q1, msg.q2, msg.q3, msg.q4], dtype=float)
            w = np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float)
            if not (
                np.isfinite(q).all()
                and abs(float(np.linalg.norm(q)) - 1.0) < QUAT_NORM_TOLERANCE
                and np.isfinite(w).all()
                and np.abs(w).max() < RATE_LIMIT_RAD_S
            ):
                self._reject("attitude_quaternion")
                return
            self.quat_wb = quat_frd_ned_to_flu_enu(q)
            self.omega_b = vec_frd_to_flu(w)
            self.t_att = now
        elif kind == "ODOMETRY":
            self._odometry(msg, now)
        elif kind == "COMMAND_ACK":
            self.acks[int(msg.command)] = int(msg.result)

    def _odometry(self, msg: Any, now: float) -> None:
        """ODOMETRY in MAV_FRAME_LOCAL_NED; velocity in the child frame (BODY_FRD or NED)."""
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        q = np.array(msg.q, dtype=float)
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        w = np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float)
        ok = (
            msg.frame_id == FRAME_LOCAL_NED
            and msg.child_frame_id in (FRAME_BODY_FRD, FRAME_LOCAL_NED)
            and np.isfinite(p).all()
            and np.abs(p).max() < POSITION_LIMIT_M
            and np.isfinite(q).all()
            and abs(float(np.linalg.norm(q)) - 1.0) < QUAT_NORM_TOLERANCE
            and np.isfinite(v).all()
            and np.abs(v).max() < VELOCITY_LIMIT_M_S
            and np.isfinite(w).all()
            and np.abs(w).max() < RATE_LIMIT_RAD_S
        )
        if not ok:
            self._reject("odometry")
            return
        if msg.child_frame_id == FRAME_BODY_FRD:
            R_ned_frd = quat_to_rot(np.array([q[1], q[2], q[3], q[0]]) / np.linalg.norm(q))
            v = R_ned_frd @ v
        self.position_w = vec_ned_to_enu(p)
        self.velocity_w = vec_ned_to_enu(v)
        self.quat_wb = quat_frd_ned_to_flu_enu(q)
        self.omega_b = vec_frd_to_flu(w)
        self.t_pos = self.t_att = now
        self.t_pos_sample = self._sample_time(float(msg.time_usec) * 1.0e-6, now)

    def _sample_time(self, t_boot_s: float, now: float) -> float:
        """When a sample stamped ``t_boot_s`` on the vehicle's clock was taken, on ours.

        The clock offset is the smallest (arrival - stamp) seen so far (the least-delayed
        sample); it cannot see a constant transport latency, which stays in the age.
        """
        offset = now - t_boot_s
        if self._offset is None or offset < self._offset or abs(offset - self._offset) > 1.0:
            self._offset = offset  # first sample, a faster one, or the vehicle rebooted
        return min(t_boot_s + self._offset, now)

    def age(self, now: float) -> float:
        """Age of the older of position and attitude [s] (inf before both arrived)."""
        if self.t_pos is None or self.t_att is None:
            return math.inf
        return now - min(self.t_pos, self.t_att)

    def measurement(self) -> Measurement:
        """The newest telemetry as a controller measurement."""
        return Measurement(
            position_w=self.position_w,
            velocity_w=self.velocity_w,
            quat_wb=self.quat_wb,
            omega_b=self.omega_b,
        )


def _tilt_rad(quat_wb: np.ndarray) -> float:
    R = quat_to_rot(np.asarray(quat_wb, dtype=float))
    return math.acos(min(max(float(R[2, 2]), -1.0), 1.0))


class _Link:
    """The MAVLink connection and the loop's clock."""

    def __init__(self, url: str, target_system: int) -> None:
        mavutil = load_mavutil()
        self.mavutil = mavutil
        self.conn = mavutil.mavlink_connection(
            url, source_system=245, source_component=191, autoreconnect=False
        )
        self.conn.mav.robust_parsing = True
        self.tel = TelemetryFilter()
        self.target_system = target_system
        self.t_boot = time.monotonic()
        self.t_hb_sent = -math.inf

    @property
    def target(self) -> int:
        return self.tel.system or self.target_system or 1

    def boot_ms(self) -> int:
        return int((time.monotonic() - self.t_boot) * 1000.0) & 0xFFFFFFFF

    def pump(self, until: float) -> None:
        """Read every message until monotonic time ``until`` (at least one pass)."""
        while True:
            self._heartbeat()
            while True:
                try:
                    msg = self.conn.recv_msg()
                except Exception:
                    self.tel._reject("parse_error")
                    continue
                if msg is None:
                    break
                self.tel.accept(msg, time.monotonic(), self.target_system)
            remaining = until - time.monotonic()
            if remaining <= 0.0:
                return
            try:
                self.conn.select(min(remaining, 0.005))
            except Exception:
                time.sleep(min(remaining, 0.005))

    def _heartbeat(self) -> None:
        now = time.monotonic()
        if now - self.t_hb_sent >= 1.0:
            self.conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
            self.t_hb_sent = now

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(self.target, 1, cmd, 0, *p)

    def wait_ack(self, cmd: int, wait_s: float, resend: tuple[float, ...] | None = None) -> int:
        """Result of COMMAND_ACK for ``cmd`` (-1 on timeout), resending every 0.5 s."""
        self.tel.acks.pop(cmd, None)
        end = time.monotonic() + wait_s
        while time.monotonic() < end:
            if resend is not None:
                self.command(cmd, *resend)
            self.pump(min(end, time.monotonic() + 0.5))
            if cmd in self.tel.acks:
                return self.tel.acks[cmd]
        return -1

    def send_attitude(self, q_wxyz: np.ndarray, rates_frd: np.ndarray, u: float, mask: int) -> None:
        self.conn.mav.set_attitude_target_send(
            self.boot_ms(),
            self.target,
            1,
            mask,
            [float(x) for x in q_wxyz],
            float(rates_frd[0]),
            float(rates_frd[1]),
            float(rates_frd[2]),
            float(u),
        )

    def request_hold(self) -> int:
        main, sub = Px4Mode.HOLD.value
        return self.wait_ack(
            self.mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1.5, resend=(1.0, float(main), float(sub))
        )


def _level_setpoint(quat_wb: np.ndarray) -> np.ndarray:
    """Level attitude at the heading of ``quat_wb`` (scalar-last)."""
    R = quat_to_rot(np.asarray(quat_wb, dtype=float))
    psi = math.atan2(R[1, 0], R[0, 0])
    return np.array([0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi)])


def run_offboard(
    trajectory: Any,
    controller: ControllerConfig,
    model: Vehicle,
    options: OffboardOptions,
    *,
    say: Any = None,
) -> OffboardResult:
    """Fly ``trajectory`` on the vehicle at ``options.connect`` (see the module docstring).

    Args:
        trajectory: anything with ``sample(t)`` (Circle, Eight, Hover, Waypoints).
        controller: the controller configuration (its ``rates.control_hz`` is the loop rate).
        model: the controller's model of the vehicle (its mass sets the thrust map).
        options: connection, limits and flags.
        say: ``say(line)`` for progress lines (default: stderr).

    Returns:
        The :class:`OffboardResult` (never raises on link trouble: the reason says it).
    """
    say = say if say is not None else (lambda line: print(line, file=sys.stderr, flush=True))
    opt = options
    link = _Link(opt.connect, opt.target_system)
    mav = link.mavutil.mavlink
    tel = link.tel
    ctrl = Controller(controller, model)
    Ts = ctrl.period_s
    _warm_up(controller, model, trajectory)
    tmap = ThrustMap(
        hover_throttle=opt.hover_throttle,
        mass_kg=ctrl.resolved.model_mass_kg,
        gravity_m_s2=ctrl.resolved.gravity_m_s2,
    )
    log: dict[str, list[Any]] = {
        k: []
        for k in (
            "t_s",
            "position_w",
            "velocity_w",
            "quat_wb",
            "reference_w",
            "error_m",
            "thrust_n",
            "thrust_normalised",
            "quat_sp_wxyz_ned",
            "omega_ff_frd",
            "period_s",
            "telemetry_age_s",
            "omega_b",
            "velocity_ref_w",
            "acceleration_ref_w",
            "controller_state",
        )
    }
    t_start_wall = time.monotonic()

    def finish(reason: EndReason, message: str, extra: dict[str, Any]) -> OffboardResult:
        if "line" not in extra:  # ended before the flight: nothing was flown, nothing to hold
            extra = {**extra, "line": f"offboard: not flown: {message}"}
            say(extra["line"])
        arrays = {k: np.asarray(v, dtype=float) for k, v in log.items()}
        summary = _summary(reason, message, arrays, trajectory, opt, Ts, tel, extra)
        summary["wall_s"] = time.monotonic() - t_start_wall
        link.conn.close()
        return OffboardResult(reason=reason, message=message, summary=summary, log=arrays)

    # 1. heartbeat, message intervals, fresh telemetry
    end = time.monotonic() + opt.wait_s
    while tel.t_heartbeat is None and time.monotonic() < end:
        link.pump(time.monotonic() + 0.1)
    if tel.t_heartbeat is None:
        return finish(
            EndReason.NO_VEHICLE, f"no vehicle heartbeat on {opt.connect} in {opt.wait_s:g} s", {}
        )
    interval_us = 1.0e6 / opt.telemetry_hz
    if opt.odometry:
        wanted: tuple[int, ...] = (mav.MAVLINK_MSG_ID_ODOMETRY,)
    else:
        wanted = (mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION)
    for msg_id in wanted:
        link.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), interval_us)
    while tel.age(time.monotonic()) > opt.stale_s and time.monotonic() < end:
        link.pump(time.monotonic() + 0.05)
    if tel.age(time.monotonic()) > opt.stale_s:
        return finish(
            EndReason.STALE_TELEMETRY, "no fresh LOCAL_POSITION_NED/ATTITUDE_QUATERNION", {}
        )

    # 2. setpoint stream before any mode switch: level at the heading, hover thrust
    hold_q = quat_flu_enu_to_frd_ned(_level_setpoint(tel.quat_wb))
    zero3 = np.zeros(3)
    next_t = time.monotonic()

    def stream_until(t_end: float) -> None:
        nonlocal next_t
        while time.monotonic() < t_end:
            link.send_attitude(hold_q, zero3, opt.hover_throttle, TYPEMASK_BODY_RATES_IGNORE)
            next_t += Ts
            link.pump(next_t)

    stream_until(time.monotonic() + opt.preamble_s)

    # 3. arm and mode switch, only when asked
    if opt.arm and not tel.armed:
        res = link.wait_ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, min(opt.wait_s, 3.0), resend=(1.0,))
        if res != 0:
            return finish(EndReason.ARM_REFUSED, f"arming refused or not acknowledged ({res})", {})
    if opt.set_offboard and tel.heartbeat_mode is not Px4Mode.OFFBOARD:
        main, sub = Px4Mode.OFFBOARD.value
        link.command(mav.MAV_CMD_DO_SET_MODE, 1.0, float(main), float(sub))
    end = time.monotonic() + opt.wait_s
    t_cmd = time.monotonic()
    while tel.heartbeat_mode is not Px4Mode.OFFBOARD and time.monotonic() < end:
        stream_until(time.monotonic() + 0.1)
        if opt.set_offboard and time.monotonic() - t_cmd > 0.5:
            main, sub = Px4Mode.OFFBOARD.value
            link.command(mav.MAV_CMD_DO_SET_MODE, 1.0, float(main), float(sub))
            t_cmd = time.monotonic()
    if tel.heartbeat_mode is not Px4Mode.OFFBOARD:
        hold = link.request_hold() if opt.set_offboard else None
        return finish(
            EndReason.NOT_OFFBOARD,
            f"vehicle not in OFFBOARD after {opt.wait_s:g} s"
            + ("" if opt.set_offboard else " (switch it, or pass --set-offboard)"),
            {"hold_ack": hold},
        )

    # 4. fly
    meas = tel.measurement()
    ctrl.reset(meas)
    anchor = meas.position_w - np.asarray(trajectory.sample(0.0).position, dtype=float)
    row = np.empty(tk.REF_SIZE)
    ref_pos = np.empty(3)
    mask = 0 if opt.planned_rate_ff else TYPEMASK_BODY_RATES_IGNORE
    R_prev: np.ndarray | None = None
    n_ticks = round(opt.duration_s / Ts)
    reason, message = EndReason.COMPLETED, f"flew {opt.duration_s:g} s"
    t0 = time.monotonic()
    last_wall = t0
    detect: dict[str, Any] = {}
    injected = False
    k = 0
    try:
        for k in range(n_ticks + 1):
            t = k * Ts
            link.pump(t0 + t)
            now = time.monotonic()
            age = tel.age(now)
            meas = tel.measurement()
            reference_row(trajectory, t, row)
            row[tk.REF_POS : tk.REF_POS + 3] += anchor
            ref_pos[:] = row[tk.REF_POS : tk.REF_POS + 3]
            # tracking error of the newest position against the reference when it arrived
            t_sample = tel.t_pos_sample if tel.t_pos_sample is not None else now
            t_meas = t_sample - t0
            p_then = np.asarray(trajectory.sample(max(t_meas, 0.0)).position) + anchor
            err = float(np.linalg.norm(meas.position_w - p_then))
            tilt = _tilt_rad(meas.quat_wb)
            raw_pos = meas.position_w.copy()
            if age > opt.stale_s:
                reason = EndReason.STALE_TELEMETRY
                message = f"telemetry {age:.3f} s old (limit {opt.stale_s:g} s)"
                detect = {"telemetry_age_s_at_failsafe": age, "last_telemetry_t_s": t - age}
                break
            if err > opt.max_error_m:
                reason = EndReason.POSITION_ERROR
                message = f"position error {err:.3f} m (limit {opt.max_error_m:g} m)"
                break
            if tilt > opt.max_tilt_rad:
                reason = EndReason.TILT
                message = (
                    f"tilt {math.degrees(tilt):.1f} deg (limit "
                    f"{math.degrees(opt.max_tilt_rad):.1f} deg)"
                )
                break
            if tel.heartbeat_mode is not Px4Mode.OFFBOARD or not tel.armed:
                reason = EndReason.LEFT_OFFBOARD
                message = (
                    f"vehicle left OFFBOARD (mode {tel.heartbeat_mode.name}, armed {tel.armed})"
                )
                break
            if opt.age_compensation and math.isfinite(age):
                # the position is age_p old: predict it forward with the measured velocity
                age_p = now - t_sample
                meas.vector[0:3] += meas.velocity_w * age_p
            cmd = ctrl.update(t, meas, row)
            R_sp = cmd.R_wb_sp
            u = tmap.normalised(cmd.thrust_n)
            if R_prev is not None and opt.planned_rate_ff:
                w_ff_flu = log_so3(np.ascontiguousarray(R_prev.T @ R_sp)) / Ts
            else:
                w_ff_flu = zero3
            R_prev = R_sp.copy()
            q_ned = quat_flu_enu_to_frd_ned(cmd.quat_wb_sp)
            w_ff = np.array([w_ff_flu[0], -w_ff_flu[1], -w_ff_flu[2]])
            finite = bool(np.isfinite(q_ned).all() and np.isfinite(w_ff).all())
            if not (finite and math.isfinite(cmd.thrust_n) and cmd.status.value == "ok"):
                reason = EndReason.NON_FINITE_COMMAND
                message = f"controller command not usable (status {cmd.status.value})"
                break
            link.send_attitude(q_ned, w_ff, u, mask)
            if opt.inject_bad_at_s is not None and not injected and t >= opt.inject_bad_at_s:
                _inject_bad(link)
                injected = True
            log["t_s"].append(t)
            log["position_w"].append(raw_pos)
            log["velocity_w"].append(meas.velocity_w.copy())
            log["quat_wb"].append(meas.quat_wb.copy())
            log["reference_w"].append(ref_pos.copy())
            log["error_m"].append(err)
            log["thrust_n"].append(cmd.thrust_n)
            log["thrust_normalised"].append(u)
            log["quat_sp_wxyz_ned"].append(q_ned)
            log["omega_ff_frd"].append(w_ff)
            log["period_s"].append(now - last_wall)
            log["telemetry_age_s"].append(age)
            log["omega_b"].append(meas.omega_b.copy())
            log["velocity_ref_w"].append(row[tk.REF_VEL : tk.REF_VEL + 3].copy())
            log["acceleration_ref_w"].append(row[tk.REF_ACC : tk.REF_ACC + 3].copy())
            log["controller_state"].append(cmd.state)
            last_wall = now
    except KeyboardInterrupt:
        reason, message = EndReason.INTERRUPTED, "interrupted (Ctrl-C)"
    t_stop = k * Ts
    # 5. hand back to the autopilot's hold
    hold = link.request_hold()
    verb = "ended" if reason is EndReason.COMPLETED else "FAILSAFE"
    line = (
        f"offboard: {verb} at t = {t_stop:.2f} s: {message}; "
        + ("vehicle switched to HOLD" if hold == 0 else f"HOLD not acknowledged ({hold}), "
           "setpoint stream stopped (autopilot offboard-loss failsafe)")
    )  # fmt: skip
    say(line)
    return finish(reason, message, {"t_stop_s": t_stop, "hold_ack": hold, **detect, "line": line})


def _inject_bad(link: _Link) -> None:
    """Test option: garbage bytes and an out-of-range SET_ATTITUDE_TARGET."""
    nan = float("nan")
    link.send_attitude(np.array([nan, 0.0, 0.0, 0.0]), np.zeros(3), 0.5, 0)
    link.send_attitude(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), 7.5, 0)  # thrust > 1
    # garbage last: a stray frame start can swallow the bytes that follow it
    link.conn.write(b"\xfd\x09garbage-not-mavlink\x00\xff\xfe")
    link.conn.write(bytes(range(256)))


def _stats(x: np.ndarray) -> dict[str, float | None]:
    if x.size == 0:
        return {"mean": None, "std": None, "p99": None, "max": None}
    return {
        "mean": float(np.mean(x)),
        "std": float(np.std(x)),
        "p99": float(np.percentile(x, 99)),
        "max": float(np.max(x)),
    }


def _summary(
    reason: EndReason,
    message: str,
    log: dict[str, np.ndarray],
    trajectory: Any,
    opt: OffboardOptions,
    Ts: float,
    tel: TelemetryFilter,
    extra: dict[str, Any],
) -> dict[str, Any]:
    steady = float(getattr(trajectory, "steady_start_s", 0.0))
    window = (steady + opt.settle_s, opt.duration_s)
    t = log["t_s"]
    inside = (t >= window[0]) & (t <= window[1])
    rmse = float(np.sqrt(np.mean(log["error_m"][inside] ** 2))) if inside.any() else None
    period = log["period_s"][1:]
    return {
        "reason": reason.value,
        "message": message,
        "ticks": int(t.size),
        "rmse_m": rmse,
        "rmse_window_s": list(window),
        "max_error_m": float(log["error_m"].max()) if t.size else None,
        "controller_period_s": Ts,
        "period_s": _stats(period),
        "period_jitter_s": float(np.std(period - Ts)) if period.size else None,
        "late_ticks": int(np.sum(period > 1.5 * Ts)) if period.size else 0,
        "telemetry_age_s": _stats(log["telemetry_age_s"]),
        "messages_received": tel.received,
        "messages_rejected": dict(tel.rejected),
        "stale_limit_s": opt.stale_s,
        **extra,
    }


def _warm_up(controller: ControllerConfig, model: Vehicle, trajectory: Any) -> None:
    """Load (or, on a cold cache, compile) every compiled step before the setpoint stream
    starts: a first call inside the loop would stall it past the autopilot's timeouts."""
    warm = Controller(controller, model)
    ref = trajectory.sample(0.0)
    meas = Measurement(position_w=ref.position, velocity_w=ref.velocity)
    warm.reset(meas)
    warm.update(0.0, meas, trajectory)
    warm.rate_update(meas.omega_b)
