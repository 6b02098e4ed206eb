"""The typed flight log every reader returns: library frames, SI units, one time base.

Time: seconds since the start of the log (ULog: its header timestamp; CSV: its first row).
Frames: world ENU (z up), body FLU, quaternions scalar-last (``l1track.logs.frames`` converts).
A quantity the log does not hold is ``None``; each present one is a :class:`Series` with its own
sample times (PX4 topics have different rates).

Example:
    >>> import numpy as np
    >>> from l1track.logs.flightlog import FlightLog, LogFormat, Series
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> log = FlightLog(source="demo", format=LogFormat.ETH_CSV, duration_s=1.0,
    ...                 velocity_w=Series(t_s=t, values=np.zeros((11, 3))))
    >>> log.velocity_w.rate_hz, log.position_w is None
    (10.0, True)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from l1track.validation import Collector, ConfigError, FieldProblem

__all__ = ["FlightLog", "LogFormat", "ModeChange", "Series", "TopicInfo"]

FloatArray = NDArray[np.float64]
# columns of each FlightLog quantity (1 = a scalar series)
_WIDTHS = {
    "position_w": 3,
    "velocity_w": 3,
    "quat_wb": 4,
    "quat_sp_wb": 4,
    "omega_b": 3,
    "specific_force_b": 3,
    "motor_command": 4,
    "thrust_sp": 1,
    "position_sp_w": 3,
    "hover_thrust": 1,
    "armed": 1,
    "landed": 1,
}


class LogFormat(enum.Enum):
    """Where a :class:`FlightLog` came from."""

    ULOG = "ulog"
    ETH_CSV = "eth_csv"
    SIMULATION = "simulation"


@dataclass(frozen=True, kw_only=True, eq=False)
class Series:
    """Samples of one quantity.

    Attributes:
        t_s: sample times [s since log start], shape (N,), non-decreasing.
        values: shape (N,) or (N, k), in the unit its FlightLog field names.
    """

    t_s: FloatArray  # [s] (N,)
    values: FloatArray  # (N,) or (N, k)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=np.float64)
        v = np.asarray(self.values, dtype=np.float64)
        if t.ndim != 1 or v.shape[:1] != t.shape:
            raise ConfigError(
                FieldProblem("Series.values", v.shape, f"must have {t.size} rows like t_s")
            )
        if t.size > 1 and np.any(np.diff(t) < 0.0):
            raise ConfigError(FieldProblem("Series.t_s", "decreasing", "must be non-decreasing"))
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values", v)

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def rate_hz(self) -> float:
        """Mean sample rate [Hz] (0 for fewer than two samples)."""
        if self.t_s.size < 2 or self.t_s[-1] <= self.t_s[0]:
            return 0.0
        return float((self.t_s.size - 1) / (self.t_s[-1] - self.t_s[0]))

    def at(self, t_s: FloatArray) -> FloatArray:
        """Linear interpolation at ``t_s`` (held outside the samples), shape (M,) or (M, k)."""
        t_q = np.asarray(t_s, dtype=np.float64)
        if self.values.ndim == 1:
            return np.interp(t_q, self.t_s, self.values)
        cols = [np.interp(t_q, self.t_s, self.values[:, j]) for j in range(self.values.shape[1])]
        return np.stack(cols, axis=-1)

    def window(self, t0_s: float, t1_s: float) -> Series:
        """The samples with ``t0_s <= t <= t1_s``."""
        keep = (self.t_s >= t0_s) & (self.t_s <= t1_s)
        return Series(t_s=self.t_s[keep], values=self.values[keep])


@dataclass(frozen=True, kw_only=True)
class TopicInfo:
    """One logged topic (a ULog message or a CSV column group).

    Attributes:
        name: topic name (``vehicle_attitude``, or the CSV columns).
        instance: multi-instance id (0 for most).
        samples: number of samples.
        rate_hz: mean rate [Hz].
    """

    name: str
    instance: int
    samples: int
    rate_hz: float  # [Hz]


@dataclass(frozen=True, kw_only=True)
class ModeChange:
    """The flight mode from ``t_s`` on (PX4 ``nav_state`` name)."""

    t_s: float  # [s]
    mode: str


@dataclass(frozen=True, kw_only=True, eq=False)
class FlightLog:
    """A flight log in l1track's frames and units.

    Attributes:
        source: file name it was read from.
        format: reader that produced it.
        duration_s: last minus first timestamp [s].
        topics: what the file holds (for ``l1track log inspect``).
        position_w: position [m] ENU (N, 3).
        velocity_w: velocity [m/s] ENU (N, 3).
        quat_wb: attitude, scalar-last, body FLU -> world ENU (N, 4).
        quat_sp_wb: attitude setpoint, same convention (N, 4).
        omega_b: body rates [rad/s] FLU (N, 3).
        specific_force_b: accelerometer (specific force) [m/s^2] FLU (N, 3); hover reads +g z.
        motor_command: normalised motor commands [0-1], PX4 motor order (N, 4).
        thrust_sp: collective thrust setpoint, normalised [0-1] along body +z (N,).
        position_sp_w: position setpoint [m] ENU (N, 3) (NaN where PX4 did not set it).
        hover_thrust: PX4's hover thrust estimate [0-1] (N,).
        armed: 1 when armed, else 0 (N,).
        landed: 1 when the land detector says landed, else 0 (N,).
        modes: flight-mode changes, in time order.
        parameters: PX4 parameters (name -> value), empty for CSV.
    """

    source: str
    format: LogFormat
    duration_s: float  # [s]
    topics: tuple[TopicInfo, ...] = ()
    position_w: Series | None = None
    velocity_w: Series | None = None
    quat_wb: Series | None = None
    quat_sp_wb: Series | None = None
    omega_b: Series | None = None
    specific_force_b: Series | None = None
    motor_command: Series | None = None
    thrust_sp: Series | None = None
    position_sp_w: Series | None = None
    hover_thrust: Series | None = None
    armed: Series | None = None
    landed: Series | None = None
    modes: tuple[ModeChange, ...] = ()
    parameters: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        c = Collector()
        if not (np.isfinite(self.duration_s) and self.duration_s >= 0.0):
            c.add(f"{self.source}: duration_s", self.duration_s, "must be finite and >= 0")
        for name, width in _WIDTHS.items():
            s = getattr(self, name)
            if s is None:
                continue
            if not isinstance(s, Series):
                c.add(f"{self.source}: {name}", type(s).__name__, "must be a Series or None")
            elif (s.values.shape[1:] or (1,))[0] != width or s.values.ndim > 2:
                c.add(f"{self.source}: {name}", s.values.shape, f"must have {width} columns")
        c.raise_if_any()

    def present(self) -> list[str]:
        """Names of the quantities this log holds."""
        return [n for n in _WIDTHS if getattr(self, n) is not None]
