"""Reference trajectories: the paper's Circle and Eight, hover, waypoint splines, any sampler.

World frame is ENU-like, z up (``docs/conventions.md``): the paper's test trajectories at
z = -1 m (NED habit) are placed 1 m above ground, z = +1 m.

Every trajectory has ``sample(t) -> Reference`` (scalar or array ``t``) with position and its
derivatives up to snap, and heading. Analytic ones also compile into the engine.

Example:
    >>> from l1track.trajectories.library import Circle
    >>> c = Circle(omega_rad_s=2.0)
    >>> ref = c.sample(c.steady_start_s + 10.0)
    >>> round(float(abs(ref.velocity[0] ** 2 + ref.velocity[1] ** 2) ** 0.5), 6)
    2.0
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from l1track.trajectories import kernels as tk
from l1track.validation import (
    Collector,
    ConfigError,
    FieldProblem,
    check_in_range,
    check_positive,
    check_vector,
)
from l1track.vehicle.params import GRAVITY_M_S2 as G

__all__ = [
    "Circle",
    "Eight",
    "Hover",
    "Reference",
    "SampledTrajectory",
    "Trajectory",
    "Waypoints",
    "check_assumption2",
    "kernel_form",
]


@dataclass(frozen=True)
class Reference:
    """Reference at time(s) ``t``: arrays are (3,) for scalar t or (N, 3) time-first."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    heading: np.ndarray


@runtime_checkable
class Trajectory(Protocol):
    """Anything with ``sample(t) -> Reference`` can be flown."""

    def sample(self, t: float | np.ndarray) -> Reference:  # pragma: no cover - protocol
        """Reference at time(s) t [s]."""
        ...


def _rows_to_reference(t: np.ndarray, rows: np.ndarray, scalar: bool) -> Reference:
    def pick(i: int) -> np.ndarray:
        x = rows[:, i : i + 3]
        return x[0] if scalar else x

    head = rows[:, tk.REF_HEADING]
    return Reference(
        t=t[0] if scalar else t,
        position=pick(tk.REF_POS),
        velocity=pick(tk.REF_VEL),
        acceleration=pick(tk.REF_ACC),
        jerk=pick(tk.REF_JERK),
        snap=pick(tk.REF_SNAP),
        heading=head[0] if scalar else head,
    )


@dataclass(frozen=True, kw_only=True)
class _Periodic:
    """Common part of Circle and Eight: smooth start from hover, then constant phase rate."""

    omega_rad_s: float
    radius_m: float = 1.0
    center_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    hover_s: float = 2.0
    ramp_s: float = 3.0
    heading_rad: float = 0.0
    _kind: int = field(default=tk.KIND_CIRCLE, init=False, repr=False)

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "trajectory.omega_rad_s", self.omega_rad_s, 0.0, 20.0)
        c.run(check_positive, "trajectory.radius_m", self.radius_m)
        c.run(check_vector, "trajectory.center_m", self.center_m, 3)
        c.run(check_positive, "trajectory.hover_s", self.hover_s, allow_zero=True)
        c.run(check_positive, "trajectory.ramp_s", self.ramp_s, allow_zero=True)
        c.run(check_in_range, "trajectory.heading_rad", self.heading_rad, -7.0, 7.0)
        c.raise_if_any()

    @property
    def steady_start_s(self) -> float:
        """Time at which the phase rate reaches Omega (end of hover and ramp) [s]."""
        return self.hover_s + self.ramp_s

    def kernel_params(self) -> np.ndarray:
        """Parameter vector for :func:`l1track.trajectories.kernels.eval_reference`."""
        tp = np.zeros(tk.TP_SIZE)
        tp[tk.TP_KIND] = self._kind
        tp[tk.TP_OMEGA] = self.omega_rad_s
        tp[tk.TP_HOVER] = self.hover_s
        tp[tk.TP_RAMP] = self.ramp_s
        tp[tk.TP_CENTER : tk.TP_CENTER + 3] = self.center_m
        tp[tk.TP_RADIUS] = self.radius_m
        tp[tk.TP_HEADING] = self.heading_rad
        return tp

    def sample(self, t: float | np.ndarray) -> Reference:
        """Reference at time(s) t [s] (evaluated by the same compiled code the engine uses)."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        tp = self.kernel_params()
        rows = np.empty((ts.size, tk.REF_SIZE))
        empty = np.zeros((0, tk.REF_SIZE))
        for i, ti in enumerate(ts):
            tk.eval_reference(tp, empty, 0, float(ti), rows[i])
        return _rows_to_reference(ts, rows, np.ndim(t) == 0)


@dataclass(frozen=True, kw_only=True)
class Circle(_Periodic):
    """Table II Circle: p_d = c + r [sin(Omega t), cos(Omega t), 0], c = (0, 0, 1) m."""

    _kind: int = field(default=tk.KIND_CIRCLE, init=False, repr=False)


@dataclass(frozen=True, kw_only=True)
class Eight(_Periodic):
    """Table II Eight: p_d = c + r [0.5 sin(2 Omega t), cos(Omega t), 0]."""

    _kind: int = field(default=tk.KIND_EIGHT, init=False, repr=False)


@dataclass(frozen=True, kw_only=True)
class Hover:
    """Hold a position [m] with a heading [rad]."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    heading_rad: float = 0.0
    steady_start_s: float = 0.0

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_vector, "trajectory.position_m", self.position_m, 3)
        c.run(check_in_range, "trajectory.heading_rad", self.heading_rad, -7.0, 7.0)
        c.raise_if_any()

    def kernel_params(self) -> np.ndarray:
        """Parameter vector for the compiled evaluator."""
        tp = np.zeros(tk.TP_SIZE)
        tp[tk.TP_KIND] = tk.KIND_HOVER
        tp[tk.TP_CENTER : tk.TP_CENTER + 3] = self.position_m
        tp[tk.TP_HEADING] = self.heading_rad
        return tp

    def sample(self, t: float | np.ndarray) -> Reference:
        """Constant reference."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        rows = np.zeros((ts.size, tk.REF_SIZE))
        rows[:, 0:3] = self.position_m
        rows[:, tk.REF_HEADING] = self.heading_rad
        return _rows_to_reference(ts, rows, np.ndim(t) == 0)


class Waypoints:
    """A quintic (C^4) interpolating spline through (time, x, y, z) waypoints.

    Starts and ends at rest (zero velocity and acceleration) and holds the last waypoint.

    Args:
        times_s: strictly increasing, finite waypoint times [s], shape (N,), N >= 2.
        points_m: waypoint positions [m], shape (N, 3).
        heading_rad: constant heading [rad].
    """

    def __init__(
        self, times_s: np.ndarray, points_m: np.ndarray, *, heading_rad: float = 0.0
    ) -> None:
        from scipy.interpolate import make_interp_spline

        t = np.asarray(times_s, dtype=float)
        p = np.asarray(points_m, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ConfigError(FieldProblem("waypoints.time", t.tolist(), "needs >= 2 times"))
        if p.shape != (t.size, 3):
            raise ConfigError(
                FieldProblem("waypoints.points", p.shape, f"must have shape ({t.size}, 3)")
            )
        for i in range(t.size):
            if not math.isfinite(t[i]):
                raise ConfigError(FieldProblem(f"waypoints[{i}].time", t[i], "must be finite"))
            for j, ax in enumerate("xyz"):
                if not math.isfinite(p[i, j]):
                    raise ConfigError(
                        FieldProblem(f"waypoints[{i}].{ax}", p[i, j], "must be finite")
                    )
            if i > 0 and not t[i] > t[i - 1]:
                raise ConfigError(
                    FieldProblem(
                        f"waypoints[{i}].time",
                        t[i],
                        f"must be > waypoints[{i - 1}].time = {t[i - 1]}",
                    )
                )
        bc = ([(1, np.zeros(3)), (2, np.zeros(3))], [(1, np.zeros(3)), (2, np.zeros(3))])
        if t.size < 3:
            # two points: a quintic needs both end conditions, which already fix it
            pass
        self._spline = make_interp_spline(t, p, k=5, bc_type=bc)
        self._derivs = [self._spline.derivative(n) for n in range(1, 5)]
        self.times_s = t
        self.points_m = p
        self.heading_rad = float(heading_rad)
        self.steady_start_s = float(t[0])

    @classmethod
    def from_csv(cls, path: str | Path, *, heading_rad: float = 0.0) -> Waypoints:
        """Read ``time,x,y,z`` rows (a header line is allowed) [s, m]."""
        rows: list[list[float]] = []
        p = Path(path)
        if not p.is_file():
            what = "is a folder" if p.is_dir() else "file not found"
            raise ConfigError(FieldProblem("--waypoints", str(p), f"{what}; must be a CSV file"))
        try:
            text = p.read_text()
        except UnicodeDecodeError:
            raise ConfigError(
                FieldProblem(str(p), "binary file", "must be UTF-8 CSV rows time,x,y,z")
            ) from None
        except OSError as err:
            raise ConfigError(
                FieldProblem("--waypoints", str(p), f"cannot read ({err.strerror})")
            ) from None
        if "\x00" in text:
            raise ConfigError(
                FieldProblem(str(p), "binary file", "must be UTF-8 CSV rows time,x,y,z")
            )
        try:
            records = list(csv.reader(io.StringIO(text, newline="")))
        except csv.Error as err:
            raise ConfigError(FieldProblem(str(p), "malformed CSV", str(err))) from None
        for lineno, rec in enumerate(records, start=1):
            if not rec or rec[0].strip().startswith("#"):
                continue
            try:
                vals = [float(x) for x in rec]
            except ValueError:
                if lineno == 1:
                    continue  # header
                raise ConfigError(
                    FieldProblem(f"{path}:{lineno}", rec, "must be four numbers time,x,y,z")
                ) from None
            if len(vals) != 4:
                raise ConfigError(
                    FieldProblem(f"{path}:{lineno}", rec, "must be four numbers time,x,y,z")
                )
            rows.append(vals)
        arr = np.array(rows, dtype=float).reshape(-1, 4)
        return cls(arr[:, 0], arr[:, 1:], heading_rad=heading_rad)

    def sample(self, t: float | np.ndarray) -> Reference:
        """Spline value and derivatives; before the first/after the last time it holds."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(ts, self.times_s[0], self.times_s[-1])
        inside = (ts >= self.times_s[0]) & (ts <= self.times_s[-1])
        rows = np.zeros((ts.size, tk.REF_SIZE))
        rows[:, 0:3] = self._spline(tc)
        for n, d in enumerate(self._derivs, start=1):
            rows[:, 3 * n : 3 * n + 3] = d(tc) * inside[:, None]
        rows[:, tk.REF_HEADING] = self.heading_rad
        return _rows_to_reference(ts, rows, np.ndim(t) == 0)


class SampledTrajectory:
    """Wraps any object with ``sample(t)`` for the engine (it is tabulated at control ticks)."""

    def __init__(self, inner: Trajectory) -> None:
        if not hasattr(inner, "sample"):
            raise ConfigError(
                FieldProblem("trajectory", type(inner).__name__, "must have a sample(t) method")
            )
        self.inner = inner
        self.steady_start_s = float(getattr(inner, "steady_start_s", 0.0))

    def sample(self, t: float | np.ndarray) -> Reference:
        """Delegate to the wrapped object."""
        return self.inner.sample(t)


def _table(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    ref = traj.sample(times)
    rows = np.zeros((times.size, tk.REF_SIZE))
    rows[:, tk.REF_POS : tk.REF_POS + 3] = np.reshape(ref.position, (-1, 3))
    rows[:, tk.REF_VEL : tk.REF_VEL + 3] = np.reshape(ref.velocity, (-1, 3))
    rows[:, tk.REF_ACC : tk.REF_ACC + 3] = np.reshape(ref.acceleration, (-1, 3))
    rows[:, tk.REF_JERK : tk.REF_JERK + 3] = np.reshape(ref.jerk, (-1, 3))
    rows[:, tk.REF_SNAP : tk.REF_SNAP + 3] = np.reshape(ref.snap, (-1, 3))
    rows[:, tk.REF_HEADING] = np.broadcast_to(np.asarray(ref.heading, dtype=float), times.shape)
    return rows


def kernel_form(traj: Trajectory, control_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tp, table) for the engine: analytic trajectories compile, others are tabulated."""
    if isinstance(traj, _Periodic | Hover):
        return traj.kernel_params(), np.zeros((0, tk.REF_SIZE))
    tp = np.zeros(tk.TP_SIZE)
    tp[tk.TP_KIND] = tk.KIND_TABLE
    return tp, _table(traj, control_times)


def check_assumption2(
    traj: Trajectory,
    t_end_s: float,
    *,
    dt_s: float = 0.01,
    min_thrust_accel_m_s2: float = 0.1 * G,
    max_jerk_m_s3: float = 500.0,
) -> None:
    """Refuse a trajectory that violates Assumption 2, naming the time and the quantity.

    Checks on a grid of step ``dt_s``: every output finite; |a_d + g e3| (the thrust direction
    feed-forward, z up) at least ``min_thrust_accel_m_s2``; jerk bounded by ``max_jerk_m_s3``;
    and C^3 consistency: the sampled velocity, acceleration and jerk agree with finite
    differences of the level below (a jump would show as a mismatch).

    Raises:
        ConfigError: naming ``trajectory.<quantity>`` at ``t = ...``.
    """
    check_in_range("duration_s", t_end_s, 0.0, 1.0e5, lo_open=True)
    # at least two samples, so that a flight shorter than dt_s is checked on [0, dt_s]
    times = np.arange(0.0, max(t_end_s, dt_s) + 0.5 * dt_s, dt_s)
    rows = _table(traj, times)
    bad = ~np.isfinite(rows)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        names = ["position"] * 3 + ["velocity"] * 3 + ["acceleration"] * 3 + ["jerk"] * 3
        names += ["snap"] * 3 + ["heading"]
        raise ConfigError(
            FieldProblem(
                f"trajectory.{names[j]} at t = {times[i]:.3f} s",
                float(rows[i, j]),
                "must be finite",
            )
        )
    acc = rows[:, tk.REF_ACC : tk.REF_ACC + 3].copy()
    acc[:, 2] += G
    na = np.linalg.norm(acc, axis=1)
    i = int(np.argmin(na))
    if na[i] < min_thrust_accel_m_s2:
        raise ConfigError(
            FieldProblem(
                f"trajectory.acceleration at t = {times[i]:.3f} s",
                rows[i, 6:9].round(4).tolist(),
                f"|a_d + g e3| = {na[i]:.4f} m/s^2 must be >= {min_thrust_accel_m_s2:.4f} "
                "(Assumption 2: thrust direction defined)",
            )
        )
    nj = np.linalg.norm(rows[:, tk.REF_JERK : tk.REF_JERK + 3], axis=1)
    i = int(np.argmax(nj))
    if nj[i] > max_jerk_m_s3:
        raise ConfigError(
            FieldProblem(
                f"trajectory.jerk at t = {times[i]:.3f} s",
                float(nj[i]),
                f"must be <= {max_jerk_m_s3} m/s^3",
            )
        )
    # C^3 consistency: trapezoid integral of each derivative reproduces the level below.
    for lo, name in ((tk.REF_POS, "velocity"), (tk.REF_VEL, "acceleration"), (tk.REF_ACC, "jerk")):
        x = rows[:, lo : lo + 3]
        dx = rows[:, lo + 3 : lo + 6]
        pred = x[:-1] + 0.5 * dt_s * (dx[:-1] + dx[1:])
        scale = 1.0 + np.abs(x[1:]).max()
        err = np.abs(pred - x[1:]).max(axis=1)
        # trapezoid error is O(dt^3 * third derivative); allow a generous bound
        tol = 1e-3 * scale + 50.0 * dt_s**2 * (1.0 + np.abs(dx).max())
        k = int(np.argmax(err - tol))
        if err[k] > tol:
            raise ConfigError(
                FieldProblem(
                    f"trajectory.{name} at t = {times[k + 1]:.3f} s",
                    float(err[k]),
                    "is not the derivative of the level below (trajectory must be C^3)",
                )
            )
