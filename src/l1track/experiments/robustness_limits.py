"""Robustness scenarios 11-15: glitches, saturation, degenerate thrust, SO(3), non-finite input.

Scenario 11 flies the controller API in a Python loop behind :class:`MeasurementGuard`, the
documented fallback for bad measurements (docs/robustness.md).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from l1track.control.config import (
    ControllerConfig,
    ControllerKind,
)
from l1track.control.resolve import resolve_controller
from l1track.control.stepwise import CommandStatus, Controller, Measurement
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.batch import simulate_batch
from l1track.engine.options import CrashCriteria, Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import FlightSpec, simulate
from l1track.engine.stepper import Plant
from l1track.experiments.robustness_core import (
    HOVER,
    Context,
    Figure,
    G,
    Outcome,
    controllers,
    fly_reduced,
    thin_curve,
)
from l1track.math.so3 import exp_so3, rot_to_quat
from l1track.trajectories.library import (
    Circle,
    Reference,
)
from l1track.vehicle.params import default_vehicle

__all__ = [
    "Glitch",
    "MeasurementGuard",
    "StepReference",
    "fly_with_glitch",
    "scenario_11",
    "scenario_12",
    "scenario_13",
    "scenario_14",
    "scenario_15",
]


# --- 11 glitches (controller API) --------------------------------------------------------------


class Glitch(enum.Enum):
    """Measurement faults injected in scenario 11."""

    SPIKES = "spikes"  # one-sample 0.3 m position spikes every 0.5 s
    JUMP = "jump_0.5m"  # the position jumps 0.5 m for 0.2 s
    FREEZE_SHORT = "freeze_0.1s"  # the last sample repeated for 0.1 s
    FREEZE_LONG = "freeze_1s"  # ... for 1 s
    DROPOUT = "nan_0.3s"  # NaN for 0.3 s


GLITCH_AT_S = 2.0
STALE_TICKS = 3  # three identical samples in a row (30 ms at 100 Hz): the stream is stale
JUMP_GATE_M = 0.2  # innovation gate on |p - p_predicted|
JUMP_GATE_GROWTH_M_S = 2.0  # the gate widens with the time since the last accepted sample


class MeasurementGuard:
    """The documented fallback of scenario 11, in front of :meth:`Controller.update`.

    A sample is *rejected* (replaced by NaN, so the controller holds its last command for
    ``hold_s`` = 0.1 s, then levels at hover thrust) when:

    - it is not finite (a drop-out);
    - it equals the previous sample exactly for ``STALE_TICKS`` ticks in a row (a frozen
      stream: real noisy measurements never repeat to the bit);
    - its position is further than ``JUMP_GATE_M + JUMP_GATE_GROWTH_M_S * age`` from the last
      accepted position extrapolated with its velocity (a spike or a glitch); ``age`` is the
      time since the last accepted sample [s].
    """

    def __init__(self) -> None:
        self.last: np.ndarray | None = None
        self.repeats = 0
        self.good: np.ndarray | None = None
        self.good_t = 0.0
        self.rejected = 0

    def filter(self, t: float, m: Measurement) -> Measurement:
        """The measurement to give the controller (NaN position when rejected)."""
        v = m.vector
        reject = not np.isfinite(v).all()
        if self.last is not None and np.array_equal(v, self.last):
            self.repeats += 1
        else:
            self.repeats = 0
        self.last = v.copy()
        reject |= self.repeats >= STALE_TICKS - 1
        if not reject and self.good is not None:
            age = t - self.good_t
            pred = self.good[0:3] + self.good[3:6] * age
            reject = bool(np.linalg.norm(v[0:3] - pred) > JUMP_GATE_M + JUMP_GATE_GROWTH_M_S * age)
        if reject:
            self.rejected += 1
            bad = v.copy()
            bad[0:3] = np.nan
            return Measurement.from_vector(bad)
        self.good, self.good_t = v.copy(), t
        return m


def fly_with_glitch(
    config: ControllerConfig, glitch: Glitch, *, duration_s: float = 5.0, seed: int = 0
) -> tuple[float, int, dict[str, int], np.ndarray]:
    """Hover with ``glitch`` injected at 2 s behind a :class:`MeasurementGuard`.

    Returns:
        (largest true |p - p_d| [m], rejected samples, command status counts, (N, 2) t, error).
    """
    veh = default_vehicle()
    plant = Plant(veh, config.rates, start=HOVER.sample(0.0), noise=Noise.mocap(), seed=seed)
    ctrl = Controller(config, veh)
    ctrl.reset(plant.true_state())
    guard = MeasurementGuard()
    counts = {s.value: 0 for s in CommandStatus}
    rows = []
    frozen: Measurement | None = None
    cmd = None
    tick = 0
    for k in range(plant.steps(duration_s)):
        if plant.is_control_step(k):
            t = plant.t
            m = plant.measure()
            dt = t - GLITCH_AT_S
            if glitch is Glitch.SPIKES and dt >= 0 and tick % 50 == 0:
                v = m.vector.copy()
                v[0] += 0.3
                m = Measurement.from_vector(v)
            elif glitch is Glitch.JUMP and 0 <= dt < 0.2:
                v = m.vector.copy()
                v[0] += 0.5
                m = Measurement.from_vector(v)
            elif glitch in (Glitch.FREEZE_SHORT, Glitch.FREEZE_LONG):
                length = 0.1 if glitch is Glitch.FREEZE_SHORT else 1.0
                if 0 <= dt < length:
                    frozen = frozen if frozen is not None else m
                    m = frozen
            elif glitch is Glitch.DROPOUT and 0 <= dt < 0.3:
                v = m.vector.copy()
                v[0:6] = np.nan
                m = Measurement.from_vector(v)
            cmd = ctrl.update(t, guard.filter(t, m), HOVER)
            counts[cmd.status.value] += 1
            e = plant.true_state().position_w - np.array([0.0, 0.0, 1.0])
            rows.append((t, float(np.linalg.norm(e))))
            tick += 1
        if plant.is_rate_step(k):
            assert cmd is not None
            cmd = ctrl.rate_update(plant.true_state().omega_b)
        assert cmd is not None
        plant.step(cmd.rotor_speed_rad_s)
    arr = np.array(rows)
    return float(arr[:, 1].max()), guard.rejected, counts, arr


def scenario_11(quick: bool, ctx: Context) -> Outcome:
    T = 4.0 if quick else 6.0
    dev: dict[str, dict[str, float]] = {}
    rej: dict[str, dict[str, int]] = {}
    status: dict[str, dict[str, dict[str, int]]] = {}
    series = {}
    seeds = [0] if quick else [0, 1, 2]  # a Python loop: ~10k physics steps/s
    for name, c in controllers().items():
        for g in Glitch:
            for s in seeds:
                mx, n_rej, counts, arr = fly_with_glitch(c, g, duration_s=T, seed=s)
                d = dev.setdefault(name, {})
                d[g.value] = max(d.get(g.value, 0.0), mx)
                r = rej.setdefault(name, {})
                r[g.value] = min(r.get(g.value, n_rej), n_rej)
                if s == seeds[0]:
                    status.setdefault(name, {})[g.value] = counts
                    if name == "adaptive":
                        series[g.value] = thin_curve(arr[:, 0], arr[:, 1])
    value = max(max(v.values()) for v in dev.values())
    detected = all(rej[n][g.value] > 0 for n in rej for g in Glitch)
    return Outcome(
        value=value,
        details={
            "worst_deviation_m": value,
            "max_deviation_m": dev,
            "rejected_samples": rej,
            "command_status_counts": status,
            "fallback": "MeasurementGuard: reject non-finite, stale (3 identical samples) and "
            "out-of-gate samples; Controller holds 0.1 s, then level hover",
        },
        checks={"every_glitch_detected": detected},
        seeds=tuple(seeds),
        figure=Figure(
            title="#11 adaptive: true error with measurement glitches at 2 s",
            xlabel="t [s]",
            ylabel="|p - p_d| [m]",
            series=series,
        ),
    )


# --- 12 saturation -----------------------------------------------------------------------------


class StepReference:
    """A position step of ``step_m`` along x at ``at_s`` (zero derivatives): infeasible by
    design, to drive the saturations."""

    steady_start_s = 0.0

    def __init__(self, step_m: float = 5.0, at_s: float = 1.0) -> None:
        self.step_m, self.at_s = step_m, at_s

    def sample(self, t: float | np.ndarray) -> Reference:
        """The reference at time(s) t."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        p = np.zeros((ts.size, 3))
        p[:, 2] = 1.0
        p[:, 0] = np.where(ts >= self.at_s, self.step_m, 0.0)
        z = np.zeros_like(p)
        if np.ndim(t) == 0:
            return Reference(
                t=ts[0],
                position=p[0],
                velocity=z[0],
                acceleration=z[0],
                jerk=z[0],
                snap=z[0],
                heading=np.array(0.0),
            )
        return Reference(
            t=ts,
            position=p,
            velocity=z,
            acceleration=z,
            jerk=z,
            snap=z,
            heading=np.zeros(ts.size),
        )


def scenario_12(quick: bool, ctx: Context) -> Outcome:
    veh = default_vehicle()
    ctrls = controllers()
    crash = CrashCriteria(position_error_max_m=20.0)
    cases = {"step_5m": StepReference(), "circle_5rad_s": Circle(omega_rad_s=5.0)}
    specs, keys = [], []
    for name, c in ctrls.items():
        for cn, traj in cases.items():
            specs.append(FlightSpec(traj, controller=c, duration_s=12.0, crash=crash, unsafe=True))
            keys.append((name, cn))
    wmax, wmin = veh.rotors.speed_max_rad_s, veh.rotors.speed_min_rad_s

    def red(r: FlightResult) -> dict[str, Any]:
        h = r.histories
        cmd = h.rotor_speed_cmd_rad_s
        return {
            "status": r.status.value,
            "reason": r.crash_reason.value,
            "saturation_fraction": r.saturation_fraction,
            "saturation_time_s": r.saturation_fraction * r.t_end_s,
            "max_cmd": float(cmd.max()),
            "min_cmd": float(cmd.min()),
            "integrator": np.abs(h.integrator_m_s).max(axis=0),
            "theta": (h.theta_hat.min(axis=0), h.theta_hat.max(axis=0)),
            "curve": thin_curve(h.t_s, cmd[:, 0]),
        }

    res = fly_reduced(specs, red)
    over_limit = clamp = outside = 0.0
    out: dict[str, dict[str, Any]] = {}
    series = {}
    below_min = False
    for (name, cn), d in zip(keys, res, strict=True):
        rc = resolve_controller(ctrls[name], veh)
        over_limit = max(over_limit, d["max_cmd"] / wmax)
        below_min |= d["min_cmd"] < wmin - 1e-9
        clamp = max(clamp, float(np.max(d["integrator"] / np.array(rc.integrator_limit_m_s))))
        if name == "adaptive":
            lo, hi = d["theta"]
            outside = max(
                outside,
                float(
                    max(np.max(rc.theta_lower - 1e-9 - lo), np.max(hi - rc.theta_upper - 1e-9), 0.0)
                ),
            )
        if cn == "step_5m":
            series[f"{name} rotor 1"] = d["curve"]
        out.setdefault(name, {})[cn] = {
            k: d[k]
            for k in ("status", "reason", "saturation_fraction", "saturation_time_s", "max_cmd")
        }
    return Outcome(
        value=over_limit,
        details={
            "max_rotor_cmd_over_limit": over_limit,
            "integrator_over_clamp": clamp,
            "theta_outside_bounds": outside,
            "speed_limits_rad_s": [wmin, wmax],
            "flights": out,
        },
        checks={
            "commands_above_idle": not below_min,
            "saturation_logged": all(
                out[n]["circle_5rad_s"]["saturation_fraction"] > 0 for n in out
            ),
        },
        figure=Figure(
            title="#12 rotor-1 speed command, 5 m step at 1 s (limit dashed)",
            xlabel="t [s]",
            ylabel="rotor speed command [rad/s]",
            series=series,
            hline=wmax,
        ),
    )


# --- 13 degenerate thrust ----------------------------------------------------------------------


class _Fixed:
    """A constant reference at (0, 0, 1) with a given acceleration."""

    def __init__(self, acc: Sequence[float] | np.ndarray) -> None:
        self.acc = np.array(acc, dtype=float)

    def sample(self, t: float | np.ndarray) -> Reference:
        z = np.zeros(3)
        return Reference(
            t=np.asarray(t),
            position=np.array([0.0, 0.0, 1.0]),
            velocity=z,
            acceleration=self.acc,
            jerk=z,
            snap=z,
            heading=np.array(0.0),
        )


def _is_rotation(R: np.ndarray) -> float:
    return float(max(np.abs(R.T @ R - np.eye(3)).max(), abs(np.linalg.det(R) - 1.0)))


def scenario_13(quick: bool, ctx: Context) -> Outcome:
    veh = default_vehicle()
    cases = {"zero": -G, "tiny": -G + 1e-6, "down": -2.0 * G}
    handled = 0
    info: dict[str, dict[str, Any]] = {}
    for name, c in controllers().items():
        ctrl = Controller(c, veh)
        meas = Measurement(position_w=[0.0, 0.0, 1.0], velocity_w=[0.0, 0.0, 0.0])
        for cn, az in cases.items():
            ctrl.reset(meas)
            cmd = ctrl.update(0.0, meas, _Fixed([0.0, 0.0, az]))
            w = ctrl.rate_update([0.0, 0.0, 0.0]).rotor_speed_rad_s
            finite = bool(np.isfinite(cmd.state).all() and np.isfinite(w).all())
            level = _is_rotation(cmd.R_wb_sp) < 1e-9 and abs(cmd.R_wb_sp[2, 2] - 1.0) < 1e-9
            ok = finite and level and cmd.fallback
            handled += int(ok)
            info.setdefault(name, {})[cn] = {
                "finite": finite,
                "level": level,
                "fallback_flag": cmd.fallback,
                "thrust_n": cmd.thrust_n,
            }
    # the engine counts the event: a free-fall reference flown for 1 s
    r = simulate(_Fixed([0.0, 0.0, -G]), duration_s=1.0, settle_s=0.0, unsafe=True, log=False)
    return Outcome(
        value=float(handled),
        details={
            "degenerate_cases_handled": handled,
            "cases": info,
            "engine_fallback_events": r.fallback_events,
            "fallback": "level attitude (heading kept), thrust min_thrust_fraction x m g",
        },
        checks={"engine_logs_the_event": r.fallback_events > 0},
    )


# --- 14 SO(3) ----------------------------------------------------------------------------------


def scenario_14(quick: bool, ctx: Context) -> Outcome:
    rng = np.random.default_rng(14)
    n = 60 if quick else 600
    veh = default_vehicle()
    ctrl = Controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), veh)
    worst_rot = worst_sign = 0.0
    for i in range(n):
        # attitude: random, near identity, or near pi about a random axis
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = (rng.uniform(0, math.pi), rng.uniform(0, 1e-7), math.pi - rng.uniform(0, 1e-7))[
            i % 3
        ]
        R = exp_so3(axis * angle)
        q = rot_to_quat(R)
        acc = rng.normal(scale=(3.0, 3.0, 3.0)) * (1e-6 if i % 5 == 0 else 1.0)
        pos = rng.normal(scale=0.3, size=3) + np.array([0.0, 0.0, 1.0])
        vel = rng.normal(scale=0.5, size=3)
        om = rng.normal(scale=1.0, size=3)
        out = []
        for sign in (1.0, -1.0):
            m = Measurement(position_w=pos, velocity_w=vel, quat_wb=sign * q, omega_b=om)
            ctrl.reset(m)
            cmd = ctrl.update(0.0, m, _Fixed(acc))
            worst_rot = max(worst_rot, _is_rotation(cmd.R_wb_sp))
            out.append(ctrl.rate_update(om).state)
        worst_sign = max(worst_sign, float(np.abs(out[0] - out[1]).max()))
    return Outcome(
        value=worst_rot,
        details={
            "max_rotation_error": worst_rot,
            "max_q_sign_difference": worst_sign,
            "cases": n,
        },
        seeds=(14,),
    )


# --- 15 NaN / Inf ------------------------------------------------------------------------------


class _NanAfter:
    """Hover reference that turns NaN from ``at_s``."""

    steady_start_s = 0.0

    def __init__(self, at_s: float) -> None:
        self.at_s = at_s

    def sample(self, t: float | np.ndarray) -> Reference:
        r = HOVER.sample(t)
        bad = np.asarray(t) >= self.at_s
        p = np.array(r.position, dtype=float)
        p[bad, ...] = np.nan
        return replace(r, position=p)


def scenario_15(quick: bool, ctx: Context) -> Outcome:
    k_s = 3.0
    nan, inf = float("nan"), float("inf")
    z = (0.0, 0.0, 0.0)
    cases = {
        "wind_nan": FlightSpec(
            HOVER,
            duration_s=6.0,
            disturbances=Disturbances.ramp(
                [0.0, k_s - 1e-3, k_s], wind_m_s=[z, z, (nan, 0.0, 0.0)]
            ),
        ),
        "force_inf": FlightSpec(
            HOVER,
            duration_s=6.0,
            disturbances=Disturbances.ramp([0.0, k_s - 1e-3, k_s], force_n=[z, z, (0.0, inf, 0.0)]),
        ),
        "reference_nan": FlightSpec(_NanAfter(k_s), duration_s=6.0),
    }
    specs = [*cases.values(), FlightSpec(HOVER, duration_s=6.0)]
    res = list(simulate_batch([s.prepare() for s in specs], histories=True))
    handled = 0
    info: dict[str, Any] = {}
    for name, r in zip(cases, res, strict=False):
        h = r.histories
        before = h.t_s < k_s - 0.015
        ok = (
            r.status is FlightStatus.NON_FINITE
            and abs(r.t_end_s - k_s) <= 0.02
            and bool(before.any())
            and bool(np.isfinite(h.data[before]).all())
            and bool(np.isfinite(h.rotor_speed_cmd_rad_s).all())
        )
        handled += int(ok)
        info[name] = {"status": r.status.value, "t_end_s": r.t_end_s, "samples": len(h)}
    # the controller API: a NaN measurement at tick k holds, motors stay finite
    veh = default_vehicle()
    ctrl = Controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), veh)
    good = Measurement(position_w=[0.0, 0.0, 1.0], velocity_w=z)
    bad = Measurement(position_w=[nan, 0.0, 1.0], velocity_w=z)
    ctrl.reset(good)
    statuses = []
    finite = True
    for k in range(40):
        cmd = ctrl.update(0.01 * k, bad if k >= 20 else good, HOVER)
        w = ctrl.rate_update([0.0, 0.0, 0.0]).rotor_speed_rad_s
        finite &= bool(np.isfinite(w).all())
        statuses.append(cmd.status)
    api_ok = (
        finite
        and statuses[19] is CommandStatus.OK
        and statuses[20] is CommandStatus.HOLD_LAST
        and statuses[-1] is CommandStatus.LEVEL_HOVER
    )
    handled += int(api_ok)
    info["measurement_nan_api"] = {"statuses": sorted({s.value for s in statuses})}
    return Outcome(
        value=float(handled),
        details={"nonfinite_cases_handled": handled, "cases": info},
        checks={"healthy_flight_in_batch_completed": res[-1].status is FlightStatus.COMPLETED},
    )
