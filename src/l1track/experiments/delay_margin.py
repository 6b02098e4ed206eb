"""Delay margin by bisection: the smallest measurement latency at which hover diverges.

Scenario 9 of the reliability guide: the margin is measured, not assumed. A hover at
(0, 0, 1) m is pushed by a short force pulse (0.5 N on each axis for 0.2 s from t = 0.5 s,
a few centimetres of offset) and flown for ``duration_s`` with the fed-back position and
velocity delayed by a latency L (:attr:`l1track.engine.options.Noise.latency_s`, resolved to
the 1 ms physics step). The flight has *lost its margin* (:func:`diverges`) when any of these
absolute criteria holds, so that a limit cycle bounded by the projection or the rotor limits
counts as a loss of margin:

- it crashes (position error beyond 1 m) or goes non-finite;
- its largest tilt exceeds ``TILT_LIMIT_DEG`` = 20 deg (the push needs about 3 deg);
- its rotor-limit share (``saturation_fraction``) exceeds ``SATURATION_LIMIT`` = 5 %;
- it does not decay to the band: the largest position error in the last quarter of the flight
  exceeds ``DECAY_BAND_M`` = 1 cm (the push displaces the vehicle by a few cm; a decaying
  response without noise ends below 1 mm), or is at least the largest error of the second
  quarter (neutral or growing).

The response is not monotonic in L for the adaptive law, so latencies from ``lo_s`` are first
scanned in steps of ``scan_step_s`` up to the first that loses its margin, and that bracket is
bisected down to ``tolerance_s``; the smallest such latency found is reported. A loop that
already loses it at ``lo_s = 0`` has no margin: the result says so (``margin_s = 0``,
``unstable_without_latency``).

Example:
    >>> from l1track.control.config import ControllerKind
    >>> from l1track.experiments.delay_margin import delay_margin
    >>> m = delay_margin(ControllerKind.BASELINE, tolerance_s=0.05, duration_s=8.0)
    >>> m.kind.value, m.margin_s > 0.0, m.hi_s - m.lo_s <= 0.05
    ('baseline', True, True)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.options import CrashCriteria, Links, Noise
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Hover
from l1track.validation import Collector, check_in_range
from l1track.vehicle.params import Vehicle

__all__ = ["DelayMargin", "DelayPath", "delay_margin", "diverges"]

PUSH_START_S = 0.5
PUSH_LENGTH_S = 0.2
PUSH_FORCE_N = 0.5
TILT_LIMIT_DEG = 20.0
SATURATION_LIMIT = 0.05
DECAY_BAND_M = 0.01


@dataclass(frozen=True)
class DelayMargin:
    """Result of :func:`delay_margin`.

    Attributes:
        kind: the controller.
        margin_s: smallest latency found to diverge [s] (= ``hi_s``).
        lo_s: largest latency found not to diverge [s].
        hi_s: smallest latency found to diverge [s]; ``hi_s - lo_s <= tolerance_s``.
        flights: number of flights flown.
        unstable_without_latency: the hover loses its margin already at zero latency (then
            ``margin_s = lo_s = hi_s = 0``).
    """

    kind: ControllerKind
    margin_s: float
    lo_s: float
    hi_s: float
    flights: int
    unstable_without_latency: bool = False


def _push() -> Disturbances:
    f = (PUSH_FORCE_N,) * 3
    t0 = PUSH_START_S
    t1 = PUSH_START_S + PUSH_LENGTH_S
    return Disturbances.ramp(
        (0.0, t0 - 1e-3, t0, t1 - 1e-3, t1),
        force_n=[(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), f, f, (0.0, 0.0, 0.0)],
    )


class DelayPath(enum.Enum):
    """Where the delay sits: on the fed-back measurement or on the control input."""

    MEASUREMENT = "measurement"  # Noise.latency_s: position and velocity arrive late
    INPUT = "input"  # Links.input_delay_s: rotor commands reach the motors late


def diverges(
    latency_s: float,
    *,
    controller: ControllerConfig,
    vehicle: Vehicle | None = None,
    duration_s: float = 20.0,
    path: DelayPath = DelayPath.MEASUREMENT,
) -> bool:
    """True when the pushed hover with delay ``latency_s`` [s] loses its margin (module doc)."""
    on_input = path is DelayPath.INPUT
    res = simulate(
        Hover(),
        unsafe=True,  # margins are measured past the point of failure
        vehicle=vehicle,
        controller=controller,
        duration_s=duration_s,
        noise=Noise(latency_s=0.0 if on_input else latency_s),
        links=Links(input_delay_s=latency_s if on_input else 0.0),
        disturbances=_push(),
        crash=CrashCriteria(position_error_max_m=1.0),
        settle_s=0.0,
        log=True,
    )
    if res.status.value != "completed":
        return True
    if res.max_tilt_rad > np.radians(TILT_LIMIT_DEG) or res.saturation_fraction > SATURATION_LIMIT:
        return True
    t = res.histories.t_s
    err = res.histories.error_norm_m
    quarter = 0.25 * duration_s
    second = err[(t >= quarter) & (t < 2.0 * quarter)]
    last = err[t >= duration_s - quarter]
    return bool(np.max(last) > DECAY_BAND_M or np.max(last) >= np.max(second))


def delay_margin(
    kind: ControllerKind,
    *,
    controller: ControllerConfig | None = None,
    vehicle: Vehicle | None = None,
    lo_s: float = 0.0,
    hi_s: float = 0.4,
    scan_step_s: float = 0.01,
    tolerance_s: float = 0.002,
    duration_s: float = 20.0,
    path: DelayPath = DelayPath.MEASUREMENT,
) -> DelayMargin:
    """Bisect the measurement latency [s] at which the pushed hover diverges.

    Args:
        kind: controller kind (its default gains), unless ``controller`` is given.
        controller: explicit controller configuration (its kind overrides ``kind``).
        vehicle: the plant (default vehicle).
        lo_s: a latency expected stable [s]; checked.
        hi_s: the scan ends here [s]; a latency expected to diverge.
        scan_step_s: step of the upward scan from ``lo_s`` [s].
        tolerance_s: stop when the bracket is this narrow [s].
        duration_s: length of each flight [s].
        path: measurement latency (default) or input delay.

    Returns:
        A :class:`DelayMargin`.

    Raises:
        ValueError: when ``lo_s > 0`` diverges or no latency up to ``hi_s`` does (no bracket).
    """
    c = Collector()
    c.run(check_in_range, "lo_s", lo_s, 0.0, 1.0)
    c.run(check_in_range, "hi_s", hi_s, 0.0, 1.0, lo_open=True)
    c.run(check_in_range, "scan_step_s", scan_step_s, 0.0, 1.0, lo_open=True)
    c.run(check_in_range, "tolerance_s", tolerance_s, 0.0, 1.0, lo_open=True)
    c.run(check_in_range, "duration_s", duration_s, 2.0, 1.0e4)
    c.raise_if_any()
    ctrl = controller if controller is not None else ControllerConfig(kind=kind)
    flights = 1
    if diverges(lo_s, controller=ctrl, vehicle=vehicle, duration_s=duration_s, path=path):
        if lo_s == 0.0:
            return DelayMargin(
                kind=ctrl.kind,
                margin_s=0.0,
                lo_s=0.0,
                hi_s=0.0,
                flights=1,
                unstable_without_latency=True,
            )
        raise ValueError(f"latency lo_s = {lo_s} s already diverges: no bracket")
    lo = lo_s
    hi = lo_s
    while True:
        hi = min(lo + scan_step_s, hi_s)
        flights += 1
        if diverges(hi, controller=ctrl, vehicle=vehicle, duration_s=duration_s, path=path):
            break
        if hi >= hi_s:
            raise ValueError(f"no latency up to hi_s = {hi_s} s diverges: no bracket")
        lo = hi
    while hi - lo > tolerance_s:
        mid = 0.5 * (lo + hi)
        flights += 1
        if diverges(mid, controller=ctrl, vehicle=vehicle, duration_s=duration_s, path=path):
            hi = mid
        else:
            lo = mid
    return DelayMargin(kind=ctrl.kind, margin_s=hi, lo_s=lo, hi_s=hi, flights=flights)
