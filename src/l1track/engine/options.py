"""Flight options that are neither vehicle nor controller: measurement (noise, latency), crashes."""

from __future__ import annotations

import math
from dataclasses import dataclass

from l1track.validation import Collector, check_in_range, check_positive

__all__ = ["CrashCriteria", "Links", "Noise"]


@dataclass(frozen=True, kw_only=True)
class Noise:
    """The fed-back position and velocity (motion capture): Gaussian noise and latency.

    Attributes:
        position_std_m: position noise, 1 sigma [m].
        velocity_std_m_s: velocity noise, 1 sigma [m/s].
        latency_s: measurement latency [s] (0 <= latency_s <= 1): the controller sees the
            position and velocity of ``latency_s`` ago, rounded to the nearest physics step
            (a ring buffer in the kernel). Attitude and body rates stay undelayed (onboard
            IMU). Before t = latency_s the controller sees the initial state.
    """

    position_std_m: float = 0.0
    velocity_std_m_s: float = 0.0
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "noise.position_std_m", self.position_std_m, 0.0, 1.0)
        c.run(check_in_range, "noise.velocity_std_m_s", self.velocity_std_m_s, 0.0, 10.0)
        c.run(check_in_range, "noise.latency_s", self.latency_s, 0.0, 1.0)
        c.raise_if_any()

    @classmethod
    def mocap(cls) -> Noise:
        """A motion-capture arena at 100 Hz: 1 mm position, 2 cm/s differentiated velocity."""
        return cls(position_std_m=1.0e-3, velocity_std_m_s=0.02)


@dataclass(frozen=True, kw_only=True)
class CrashCriteria:
    """When a flight ends as crashed (checked at every controller tick, on the true state).

    Attributes:
        ground_z_m: ground contact when z < this [m] (the references fly at z = 1 m).
        tilt_max_rad: loss of control when the tilt stays beyond this ...
        tilt_time_s: ... for this long [s].
        position_error_max_m: divergence when |p - p_d| exceeds this [m].
    """

    ground_z_m: float = 0.0
    tilt_max_rad: float = math.radians(80.0)
    tilt_time_s: float = 0.3
    position_error_max_m: float = 2.0

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "crash.ground_z_m", self.ground_z_m, -1000.0, 1000.0)
        c.run(check_in_range, "crash.tilt_max_rad", self.tilt_max_rad, 0.0, math.pi, lo_open=True)
        c.run(check_positive, "crash.tilt_time_s", self.tilt_time_s, allow_zero=True)
        c.run(check_positive, "crash.position_error_max_m", self.position_error_max_m)
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class Links:
    """The links between controller and vehicle besides the measurement (D10).

    Attributes:
        input_delay_s: the rotor commands reach the motors this late [s] (0 <= . <= 1),
            rounded to the nearest physics step: a transport delay on the control input
            (radio, ESC protocol), on top of the motors' own lag.
        reference_rate_hz: the reference reaches the controller at this rate and is held
            between samples, as the paper's ground station streamed waypoints at 20 Hz; must
            divide the controller rate. None: the reference is evaluated at every controller
            tick. The RMSE is always measured against the continuous reference.
    """

    input_delay_s: float = 0.0
    reference_rate_hz: float | None = None

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "links.input_delay_s", self.input_delay_s, 0.0, 1.0)
        if self.reference_rate_hz is not None:
            c.run(check_in_range, "links.reference_rate_hz", self.reference_rate_hz, 0.1, 10000.0)
        c.raise_if_any()

    @classmethod
    def ground_station(cls) -> Links:
        """The paper's ground station: waypoints streamed at 20 Hz (paper notes §8)."""
        return cls(reference_rate_hz=20.0)
