"""``l1track sitl``: l1track's plant as a MAVLink **test vehicle** (it is not PX4).

It speaks the part of PX4's MAVLink that ``l1track offboard`` uses, so the offboard loop can
be tested end to end over UDP without a PX4 binary:

- HEARTBEAT at 1 Hz: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, PX4 custom modes (HOLD =
  AUTO.LOITER, OFFBOARD = main mode 6), armed flag;
- COMMAND_LONG MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE, MAV_CMD_SET_MESSAGE_INTERVAL
  answered with COMMAND_ACK (OFFBOARD is refused without a setpoint stream, as PX4 does;
  disarming in the air is refused);
- LOCAL_POSITION_NED and ATTITUDE_QUATERNION at configurable rates, with a latency and the
  motion-capture noise of :class:`~l1track.engine.options.Noise`;
- SET_ATTITUDE_TARGET consumed with PX4's normalised-thrust semantics (the inverse of
  :class:`~l1track.interop.frames.ThrustMap`), flown by l1track's attitude law (13)
  (:meth:`~l1track.control.stepwise.Controller.attitude_update`), rate loop and mixer on
  :class:`~l1track.engine.stepper.Plant` at 1 kHz, in real time;
- offboard loss: no valid setpoint for ``offboard_loss_s`` -> HOLD at the current position
  (l1track's own position controller plays PX4's hold mode).

The vehicle starts airborne, armed and in HOLD (as after a take-off). Malformed or
out-of-range messages are counted and ignored.

Example:
    >>> from l1track.interop.mavlink_sitl import SitlOptions
    >>> opt = SitlOptions(listen="udpin:127.0.0.1:14540", dropout_at_s=3.0)
    >>> opt.offboard_loss_s, opt.dropout_s, opt.telemetry_hz
    (0.5, 0.5, 100.0)
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from l1track.control.config import ControllerConfig
from l1track.control.stepwise import Command, Controller
from l1track.engine.options import Noise
from l1track.engine.stepper import Plant
from l1track.interop.frames import (
    ThrustMap,
    quat_flu_enu_to_frd_ned,
    quat_frd_ned_to_flu_enu,
    vec_enu_to_ned,
    vec_flu_to_frd,
    vec_frd_to_flu,
)
from l1track.interop.px4 import (
    TYPEMASK_BODY_RATES_IGNORE,
    Px4Mode,
    custom_mode,
    load_mavutil,
)
from l1track.math.so3 import quat_to_rot
from l1track.trajectories import kernels as tk
from l1track.trajectories.library import Hover
from l1track.validation import Collector, check_in_range, check_positive, check_vector
from l1track.vehicle.params import Vehicle

__all__ = ["SitlOptions", "SitlResult", "run_sitl"]

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3


@dataclass(frozen=True, kw_only=True)
class SitlOptions:
    """The test vehicle's link, telemetry and test faults.

    Attributes:
        listen: pymavlink URL (``udpin:127.0.0.1:14540``: the offboard side connects with
            ``udpout:127.0.0.1:14540``).
        duration_s: the vehicle stops after this wall time [s].
        idle_exit_s: ... or this long after the last message from a ground station [s].
        telemetry_hz: initial LOCAL_POSITION_NED and ATTITUDE_QUATERNION rate [Hz]
            (MAV_CMD_SET_MESSAGE_INTERVAL changes it).
        latency_s: telemetry leaves this long after it is measured [s].
        noise: motion-capture noise on the telemetry position and velocity.
        seed: noise seed.
        hover_throttle: normalised thrust that holds the plant's weight (MPC_THR_HOVER) [-].
        offboard_loss_s: no valid setpoint this long in OFFBOARD -> HOLD (COM_OF_LOSS_T) [s].
        start_m: start position, world ENU [m].
        dropout_at_s: test fault: telemetry and heartbeat stop at this time after the first
            switch to OFFBOARD [s] (None: never).
        dropout_s: length of the drop-out [s].
        inject_bad_at_s: test fault: at this time after the first OFFBOARD switch, send
            malformed bytes and out-of-range telemetry (None: never) [s].
        odometry: stream ODOMETRY (local NED, velocity in body FRD) instead of
            LOCAL_POSITION_NED + ATTITUDE_QUATERNION.
    """

    listen: str
    duration_s: float = 120.0  # [s]
    idle_exit_s: float = 3.0  # [s]
    telemetry_hz: float = 100.0  # [Hz]
    latency_s: float = 0.0  # [s]
    noise: Noise = field(default_factory=Noise)
    seed: int = 0
    hover_throttle: float = 0.5  # [-]
    offboard_loss_s: float = 0.5  # [s]
    start_m: tuple[float, float, float] = (0.0, 0.0, 1.0)  # [m]
    dropout_at_s: float | None = None  # [s]
    dropout_s: float = 0.5  # [s]
    inject_bad_at_s: float | None = None  # [s]
    odometry: bool = False

    def __post_init__(self) -> None:
        c = Collector()
        if not isinstance(self.listen, str) or not self.listen:
            c.add("listen", self.listen, "must be a pymavlink URL such as udpin:127.0.0.1:14540")
        c.run(check_in_range, "duration_s", self.duration_s, 0.5, 86400.0)
        c.run(check_in_range, "idle_exit_s", self.idle_exit_s, 0.5, 3600.0)
        c.run(check_in_range, "telemetry_hz", self.telemetry_hz, 1.0, 1000.0)
        c.run(check_in_range, "latency_s", self.latency_s, 0.0, 1.0)
        c.run(check_in_range, "hover_throttle", self.hover_throttle, 0.05, 0.95)
        c.run(check_in_range, "offboard_loss_s", self.offboard_loss_s, 0.05, 10.0)
        c.run(check_vector, "start_m", self.start_m, 3)
        if self.dropout_at_s is not None:
            c.run(check_positive, "dropout_at_s", self.dropout_at_s, allow_zero=True)
        c.run(check_in_range, "dropout_s", self.dropout_s, 0.0, 60.0)
        if self.inject_bad_at_s is not None:
            c.run(check_positive, "inject_bad_at_s", self.inject_bad_at_s, allow_zero=True)
        c.raise_if_any()


@dataclass(frozen=True)
class SitlResult:
    """What the test vehicle saw: mode changes, counts, real-time lag."""

    summary: dict[str, Any]


class _Vehicle:
    def __init__(self, vehicle: Vehicle, controller: ControllerConfig, opt: SitlOptions) -> None:
        mavutil = load_mavutil()
        self.mavlink = mavutil.mavlink
        self.opt = opt
        self.conn = mavutil.mavlink_connection(
            opt.listen, source_system=1, source_component=1, autoreconnect=False
        )
        self.conn.mav.robust_parsing = True
        start = Hover(position_m=opt.start_m).sample(0.0)
        self.plant = Plant(vehicle, controller.rates, start=start, noise=opt.noise, seed=opt.seed)
        self.ctrl = Controller(controller, vehicle)
        self.tmap = ThrustMap(hover_throttle=opt.hover_throttle, mass_kg=vehicle.mass_kg)
        self.mode = Px4Mode.HOLD
        self.armed = True
        self.events: list[dict[str, Any]] = []
        self.rejected: dict[str, int] = {}
        self.received = 0
        self.setpoints = 0
        self.sp_R: np.ndarray | None = None
        self.sp_thrust_n = 0.0
        self.sp_omega_b = np.zeros(3)
        self.t_sp = -math.inf  # wall time of the last valid setpoint
        self.t_msg: float | None = None  # wall time of the last message from the GCS
        self.t_offboard: float | None = None  # wall time of the first OFFBOARD switch
        ml = self.mavlink
        if opt.odometry:
            ids: tuple[int, ...] = (ml.MAVLINK_MSG_ID_ODOMETRY,)
        else:
            ids = (ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED, ml.MAVLINK_MSG_ID_ATTITUDE_QUATERNION)
        self.interval = dict.fromkeys(ids, 1.0 / opt.telemetry_hz)
        self.next_send = dict.fromkeys(self.interval, 0.0)
        self.outbox: list[tuple[float, Any]] = []
        self.meas = self.plant.measure()
        self.t_meas = 0.0
        self.cmd: Command | None = None
        self.t0 = time.monotonic()
        self.injected = False
        self.enter_hold("start")

    # ------------------------------------------------------------------ modes
    def now(self) -> float:
        return time.monotonic() - self.t0

    def event(self, what: str, why: str) -> None:
        self.events.append({"t_s": round(self.now(), 4), "event": what, "why": why})
        print(f"sitl: t = {self.now():.2f} s: {what} ({why})", file=sys.stderr, flush=True)
        if what in ("HOLD", "OFFBOARD") and hasattr(self, "conn"):
            self.heartbeat()  # announce a mode change at once, not at the next 1 Hz beat

    def enter_hold(self, why: str) -> None:
        self.mode = Px4Mode.HOLD
        meas = self.plant.true_state()
        R = quat_to_rot(meas.quat_wb)
        self.hold_row = np.zeros(tk.REF_SIZE)
        self.hold_row[tk.REF_POS : tk.REF_POS + 3] = meas.position_w
        self.hold_row[tk.REF_HEADING] = math.atan2(R[1, 0], R[0, 0])
        self.ctrl.reset(meas)
        self.hold_t0_k = self.plant.k
        self.event("HOLD", why)

    # --------------------------------------------------------------- physics
    def control_tick(self) -> None:
        self.meas = self.plant.measure()
        self.t_meas = self.plant.t
        if self.mode is Px4Mode.OFFBOARD and self.sp_R is not None:
            self.cmd = self.ctrl.attitude_update(
                self.meas, self.sp_R, self.sp_thrust_n, self.sp_omega_b
            )
        else:
            t = (self.plant.k - self.hold_t0_k) * self.plant.dt
            self.cmd = self.ctrl.update(t, self.meas, self.hold_row)

    def advance(self) -> int:
        """Step the plant up to wall time (at most 0.2 s per call); return steps taken."""
        return self.advance_steps(min(int(self.now() / self.plant.dt) - self.plant.k, 200))

    def advance_steps(self, steps: int) -> int:
        """Step the plant ``steps`` physics steps."""
        n = 0
        while n < steps:
            k = self.plant.k
            if self.plant.is_control_step(k):
                self.control_tick()
            if self.plant.is_rate_step(k):
                x = self.plant.true_state()
                if self.mode is Px4Mode.OFFBOARD and self.sp_R is not None:
                    # PX4's attitude controller runs with every attitude estimate: law (13)
                    # at the rate-loop rate, so a new setpoint acts at the next rate tick
                    self.ctrl.attitude_update(x, self.sp_R, self.sp_thrust_n, self.sp_omega_b)
                self.cmd = self.ctrl.rate_update(x.omega_b)
            assert self.cmd is not None
            self.plant.step(self.cmd.rotor_speed_rad_s)
            n += 1
        return n

    # ------------------------------------------------------------- telemetry
    def _faults(self) -> tuple[bool, bool]:
        """(in a drop-out, time to inject bad messages)."""
        if self.t_offboard is None:
            return False, False
        since = time.monotonic() - self.t_offboard
        o = self.opt
        drop = o.dropout_at_s is not None and o.dropout_at_s <= since < o.dropout_at_s + o.dropout_s
        bad = o.inject_bad_at_s is not None and not self.injected and since >= o.inject_bad_at_s
        return drop, bad

    def telemetry(self) -> None:
        drop, bad = self._faults()
        t_sim = self.plant.t
        ml = self.mavlink
        due = time.monotonic() + self.opt.latency_s
        boot_ms = int(t_sim * 1000.0)
        for mid, period in self.interval.items():
            if period <= 0.0 or t_sim < self.next_send[mid]:
                continue
            self.next_send[mid] = max(self.next_send[mid] + period, t_sim)
            if drop:
                continue
            x = self.plant.true_state()
            if mid == ml.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                # the controller-tick measurement (noise drawn there), stamped when taken
                p = vec_enu_to_ned(self.meas.position_w)
                v = vec_enu_to_ned(self.meas.velocity_w)
                stamp = int(self.t_meas * 1000.0)
                msg = self.conn.mav.local_position_ned_encode(stamp, *p, *v)
            elif mid == ml.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
                q = quat_flu_enu_to_frd_ned(x.quat_wb)
                w = vec_flu_to_frd(x.omega_b)
                msg = self.conn.mav.attitude_quaternion_encode(boot_ms, *q, *w)
            else:  # ODOMETRY: local NED pose, velocity in the child frame BODY_FRD
                q = quat_flu_enu_to_frd_ned(x.quat_wb)
                R_ned_frd = quat_to_rot(np.array([q[1], q[2], q[3], q[0]]))
                p = vec_enu_to_ned(self.meas.position_w)
                v_frd = R_ned_frd.T @ vec_enu_to_ned(self.meas.velocity_w)
                w = vec_flu_to_frd(x.omega_b)
                nan21 = [float("nan")] * 21
                msg = self.conn.mav.odometry_encode(
                    int(self.t_meas * 1.0e6), 1, 12, *p, q, *v_frd, *w, nan21, nan21
                )
            self.outbox.append((due, msg))
        if bad:
            self.injected = True
            nan = float("nan")
            self.conn.mav.local_position_ned_send(boot_ms, nan, 0.0, 0.0, 0.0, 0.0, 0.0)
            self.conn.mav.local_position_ned_send(boot_ms, 1.0e9, 0.0, -1.0, 0.0, 0.0, 0.0)
            self.conn.mav.attitude_quaternion_send(boot_ms, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            # garbage last: a stray frame start can swallow the bytes that follow it
            self.conn.write(b"\xfd\x10not-a-mavlink-frame\x00" + bytes(range(200)))
            self.event("injected", "malformed bytes and out-of-range telemetry sent")
        if self.outbox and self.outbox[0][0] <= time.monotonic():
            keep = []
            for t_due, msg in self.outbox:
                if t_due <= time.monotonic():
                    self.conn.mav.send(msg)
                else:
                    keep.append((t_due, msg))
            self.outbox = keep

    def heartbeat(self) -> None:
        drop, _ = self._faults()
        if drop:
            return
        base = 1 | (128 if self.armed else 0)  # CUSTOM_MODE_ENABLED | SAFETY_ARMED
        self.conn.mav.heartbeat_send(
            self.mavlink.MAV_TYPE_QUADROTOR,
            self.mavlink.MAV_AUTOPILOT_PX4,
            base,
            custom_mode(self.mode),
            self.mavlink.MAV_STATE_ACTIVE,
        )

    # -------------------------------------------------------------- messages
    def reject(self, kind: str) -> None:
        self.rejected[kind] = self.rejected.get(kind, 0) + 1

    def handle(self, msg: Any) -> None:
        kind = msg.get_type()
        self.received += 1
        if kind == "BAD_DATA":
            self.reject("bad_data")
            return
        self.t_msg = time.monotonic()
        if kind == "SET_ATTITUDE_TARGET":
            self.on_setpoint(msg)
        elif kind == "COMMAND_LONG":
            self.on_command(msg)

    def on_setpoint(self, msg: Any) -> None:
        q = np.array(msg.q, dtype=float)
        rates = np.array([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate], dtype=float)
        u = float(msg.thrust)
        ignore_rates = (msg.type_mask & TYPEMASK_BODY_RATES_IGNORE) == TYPEMASK_BODY_RATES_IGNORE
        ok = (
            np.isfinite(q).all()
            and abs(float(np.linalg.norm(q)) - 1.0) < 1.0e-2
            and math.isfinite(u)
            and 0.0 <= u <= 1.0
            and (msg.type_mask & (64 | 128)) == 0  # attitude and thrust both given
            and (ignore_rates or (np.isfinite(rates).all() and np.abs(rates).max() < 20.0))
        )
        if not ok:
            self.reject("set_attitude_target")
            return
        self.setpoints += 1
        quat = quat_frd_ned_to_flu_enu(q)
        self.sp_R = quat_to_rot(quat)
        self.sp_thrust_n = self.tmap.newtons(u)
        self.sp_omega_b = np.zeros(3) if ignore_rates else vec_frd_to_flu(rates)
        self.t_sp = time.monotonic()

    def ack(self, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(command, result)

    def on_command(self, msg: Any) -> None:
        ml = self.mavlink
        cmd = int(msg.command)
        if cmd == ml.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1.0:
                self.ack(cmd, MAV_RESULT_ACCEPTED)
            elif msg.param1 == 0.0:
                self.ack(cmd, MAV_RESULT_DENIED)  # airborne: refused, as PX4 without force
            else:
                self.reject("command_long")
                self.ack(cmd, MAV_RESULT_DENIED)
        elif cmd == ml.MAV_CMD_DO_SET_MODE:
            main, sub = int(msg.param2), int(msg.param3)
            if (main, sub) == Px4Mode.OFFBOARD.value:
                if time.monotonic() - self.t_sp > 0.5:
                    self.ack(cmd, MAV_RESULT_TEMPORARILY_REJECTED)  # no setpoint stream
                    return
                self.ack(cmd, MAV_RESULT_ACCEPTED)
                if self.mode is not Px4Mode.OFFBOARD:
                    self.mode = Px4Mode.OFFBOARD
                    if self.t_offboard is None:
                        self.t_offboard = time.monotonic()
                    self.event("OFFBOARD", "DO_SET_MODE")
            elif (main, sub) == Px4Mode.HOLD.value:
                self.ack(cmd, MAV_RESULT_ACCEPTED)
                if self.mode is not Px4Mode.HOLD:
                    self.enter_hold("DO_SET_MODE")
            else:
                self.ack(cmd, MAV_RESULT_UNSUPPORTED)
        elif cmd == ml.MAV_CMD_SET_MESSAGE_INTERVAL:
            mid, us = int(msg.param1), float(msg.param2)
            if mid in self.interval and math.isfinite(us) and (us == -1.0 or us >= 1000.0):
                self.interval[mid] = 0.0 if us == -1.0 else us * 1.0e-6
                self.ack(cmd, MAV_RESULT_ACCEPTED)
            else:
                self.reject("command_long")
                self.ack(cmd, MAV_RESULT_DENIED)
        else:
            self.ack(cmd, MAV_RESULT_UNSUPPORTED)

    def receive(self) -> None:
        for _ in range(200):
            try:
                msg = self.conn.recv_msg()
            except Exception:
                self.reject("parse_error")
                continue
            if msg is None:
                return
            self.handle(msg)


def run_sitl(vehicle: Vehicle, controller: ControllerConfig, options: SitlOptions) -> SitlResult:
    """Run the test vehicle until ``duration_s`` or ``idle_exit_s`` without a ground station.

    Args:
        vehicle: the vehicle flown (plant) and the inner loops' model.
        controller: gains of the inner loops and of the HOLD position controller; its rates.
        options: link, telemetry and faults.
    """
    v = _Vehicle(vehicle, controller, options)
    v.advance_steps(20)  # compile / load every kernel before the clock starts
    # ... including the OFFBOARD path, which HOLD does not run (a cold compile there would
    # stall the telemetry right after the mode switch)
    warm = Controller(controller, vehicle)
    m0 = v.plant.true_state()
    warm.reset(m0)
    warm.attitude_update(m0, np.eye(3), vehicle.weight_n)
    warm.rate_update(m0.omega_b)
    v.t0 = time.monotonic() - v.plant.t
    t_hb = -math.inf
    max_lag = 0.0
    slipped_s = 0.0
    steps_lagged = 0
    end_why = "duration"
    while True:
        now = time.monotonic()
        if v.now() > options.duration_s:
            break
        if v.t_msg is not None and now - v.t_msg > options.idle_exit_s:
            end_why = "ground station silent"
            break
        if now - t_hb >= 1.0:
            v.heartbeat()
            t_hb = now
        v.receive()
        v.advance()
        lag = v.now() - v.plant.t
        max_lag = max(max_lag, lag)
        if lag > 0.05:  # the machine fell behind real time: slip the clock, do not burst
            v.t0 += lag
            slipped_s += lag
            steps_lagged += 1
        if v.mode is Px4Mode.OFFBOARD and now - v.t_sp > options.offboard_loss_s:
            v.enter_hold(f"offboard loss: no setpoint for {options.offboard_loss_s:g} s")
        v.telemetry()
        try:
            v.conn.select(0.001)
        except Exception:
            time.sleep(0.001)
    x = v.plant.true_state()
    summary = {
        "ended": end_why,
        "sim_time_s": v.plant.t,
        "events": v.events,
        "messages_received": v.received,
        "setpoints": v.setpoints,
        "messages_rejected": v.rejected,
        "max_lag_s": max_lag,
        "clock_slips": steps_lagged,
        "clock_slipped_s": slipped_s,
        "final_position_m": x.position_w.tolist(),
        "final_mode": v.mode.name,
    }
    v.conn.close()
    return SitlResult(summary=summary)


def summary_json(res: SitlResult) -> str:
    """The summary as one JSON line."""
    return json.dumps(res.summary)
