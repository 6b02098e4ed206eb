"""``simulate``: one closed-loop flight in the compiled engine, returning a named result.

Example:
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.trajectories.library import Hover
    >>> res = simulate(Hover(), duration_s=3.0)
    >>> res.status.value, res.rmse_m < 1e-3
    ('completed', True)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from l1track.analysis.design_checks import require_flyable
from l1track.control.config import ControllerConfig
from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.plant import E_LAMBDA
from l1track.engine import kernel as kn
from l1track.engine.options import CrashCriteria, Links, Noise
from l1track.engine.pack import initial_states, pack_params
from l1track.engine.results import (
    REASON_FROM_CODE,
    STATUS_FROM_CODE,
    FlightResult,
    Histories,
)
from l1track.plain import to_plain
from l1track.trajectories.library import Trajectory, kernel_form
from l1track.validation import Collector, ConfigError, FieldProblem, check_in_range
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = ["FlightSpec", "PreparedFlight", "prepare_flight", "simulate"]


@dataclass(frozen=True)
class PreparedFlight:
    """The kernel's inputs for one flight, plus the plain-data description of them."""

    P: np.ndarray
    tp: np.ndarray
    table: np.ndarray
    sched_t: np.ndarray
    sched_v: np.ndarray
    x0: np.ndarray
    cs0: np.ndarray
    seed: int
    n_steps: int
    n_ctrl: int
    window_s: tuple[float, float]
    config: dict[str, Any]


@dataclass(frozen=True)
class FlightSpec:
    """One flight: the trajectory and every option of :func:`simulate`, in one place.

    ``simulate``, :func:`prepare_flight`, batches and sweeps all build their flights from this
    dataclass, so the options are declared once.

    Attributes:
        trajectory: any object with ``sample(t)``; Circle, Eight and Hover compile.
        vehicle: the plant (default :func:`l1track.vehicle.params.default_vehicle`).
        controller: gains, limits, rates and the controller kind.
        duration_s: simulated time [s].
        noise: motion-capture noise and latency on the fed-back position and velocity.
        disturbances: wind, control effectiveness, wrench, motor faults (default none).
        crash: crash criteria (default :class:`CrashCriteria`).
        links: input delay and the reference stream rate (default none; :class:`Links`).
        seed: noise seed; the same seed gives the same flight, bit for bit.
        settle_s: RMSE window starts this long after the trajectory's steady start [s].
        rmse_window_s: explicit (start, end) RMSE window [s], overriding the default.
        unsafe: fly a configuration that fails the design checks (Theorem 1; for the adaptive
            controller also the L1 checks), as ``l1track fly --unsafe`` does.

    Example:
        >>> from l1track.trajectories.library import Hover
        >>> FlightSpec(Hover(), duration_s=2.0).prepare().n_steps
        2000
    """

    trajectory: Any
    vehicle: Vehicle | None = None
    controller: ControllerConfig | None = None
    duration_s: float = 20.0
    noise: Noise | None = None
    disturbances: Disturbances | None = None
    crash: CrashCriteria | None = None
    links: Links | None = None
    seed: int = 0
    settle_s: float = 2.0
    rmse_window_s: tuple[float, float] | None = None
    unsafe: bool = False

    def prepare(self) -> PreparedFlight:
        """Validate and pack the flight."""
        return _prepare(self)


def spec_from(trajectory: Any, options: dict[str, Any]) -> FlightSpec:
    """A :class:`FlightSpec` from keyword options; an unknown option is a ConfigError."""
    known = {f.name for f in fields(FlightSpec)} - {"trajectory"}
    bad = sorted(set(options) - known)
    if bad:
        raise ConfigError(
            [
                FieldProblem(k, options[k], f"is not an option (allowed: {sorted(known)})")
                for k in bad
            ]
        )
    return FlightSpec(trajectory=trajectory, **options)


def prepare_flight(trajectory: Any, **options: Any) -> PreparedFlight:
    """Validate and pack one flight (the options are those of :class:`FlightSpec`)."""
    return spec_from(trajectory, options).prepare()


def _prepare(spec: FlightSpec) -> PreparedFlight:
    trajectory = spec.trajectory
    vehicle, controller, noise = spec.vehicle, spec.controller, spec.noise
    disturbances, crash, links = spec.disturbances, spec.crash, spec.links
    duration_s, seed, settle_s = spec.duration_s, spec.seed, spec.settle_s
    rmse_window_s, unsafe = spec.rmse_window_s, spec.unsafe
    links = links if links is not None else Links()
    vehicle = vehicle if vehicle is not None else default_vehicle()
    controller = controller if controller is not None else ControllerConfig()
    noise = noise if noise is not None else Noise()
    disturbances = disturbances if disturbances is not None else Disturbances()
    crash = crash if crash is not None else CrashCriteria()
    c = Collector()
    for name, obj, typ in (
        ("vehicle", vehicle, Vehicle),
        ("controller", controller, ControllerConfig),
        ("noise", noise, Noise),
        ("disturbances", disturbances, Disturbances),
        ("crash", crash, CrashCriteria),
        ("links", links, Links),
    ):
        if not isinstance(obj, typ):
            c.add(name, type(obj).__name__, f"must be a {typ.__name__}")
    if not hasattr(trajectory, "sample"):
        c.add("trajectory", type(trajectory).__name__, "must have a sample(t) method")
    c.run(check_in_range, "duration_s", duration_s, 0.0, 1.0e5, lo_open=True)
    c.run(check_in_range, "settle_s", settle_s, 0.0, 1.0e5)
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not (0 <= int(seed) < 2**32)
    ):
        c.add("seed", seed, "must be an integer in [0, 2^32)")
    c.raise_if_any()
    if not unsafe:
        require_flyable(vehicle, controller)
    rates = controller.rates
    n_steps = round(duration_s * rates.physics_hz)
    n_ctrl = n_steps // rates.steps_per_control + 1
    steady = float(getattr(trajectory, "steady_start_s", 0.0))
    if rmse_window_s is None:
        window = (steady + settle_s, float(duration_s))
    else:
        window = (float(rmse_window_s[0]), float(rmse_window_s[1]))
        if not (np.isfinite(window).all() and window[0] <= window[1]):
            raise ConfigError(
                FieldProblem(
                    "rmse_window_s", rmse_window_s, "must be two finite times, start <= end"
                )
            )
    if window[0] > duration_s:
        raise ConfigError(
            FieldProblem(
                "duration_s",
                duration_s,
                f"must exceed the RMSE window start {window[0]:g} s (steady start + settle)",
            )
        )
    P = pack_params(vehicle, controller, noise=noise, crash=crash, window_s=window, links=links)
    ctrl_times = np.arange(n_ctrl) / rates.control_hz
    tp, table = kernel_form(trajectory, ctrl_times)
    ref0 = trajectory.sample(0.0)
    sched_t, sched_v = disturbances.table()
    sched_v = sched_v.copy()
    sched_v[:, E_LAMBDA] *= vehicle.control_effectiveness
    x0, cs0 = initial_states(
        vehicle,
        controller,
        np.asarray(ref0.position, dtype=float),
        np.asarray(ref0.velocity, dtype=float),
        float(ref0.heading),
        control_effectiveness=float(sched_v[0, E_LAMBDA]) / vehicle.control_effectiveness,
    )
    config = {
        "trajectory": {"type": type(trajectory).__name__, **_traj_plain(trajectory)},
        "vehicle": to_plain(vehicle),
        "controller": to_plain(controller),
        "noise": to_plain(noise),
        "disturbances": to_plain(disturbances),
        "crash": to_plain(crash),
        "links": to_plain(links),
        "duration_s": float(duration_s),
        "settle_s": float(settle_s),
    }
    return PreparedFlight(
        P=P,
        tp=tp,
        table=table,
        sched_t=sched_t,
        sched_v=sched_v,
        x0=x0,
        cs0=cs0,
        seed=int(seed),
        n_steps=n_steps,
        n_ctrl=n_ctrl,
        window_s=window,
        config=config,
    )


def _traj_plain(traj: Any) -> dict[str, Any]:
    try:
        d = to_plain(traj)
        return d if isinstance(d, dict) else {}
    except Exception:  # a user object that is not a dataclass: describe it by name only
        return {}


def result_from_summary(
    prep: PreparedFlight, summary: np.ndarray, log: np.ndarray, wall_s: float
) -> FlightResult:
    """Turn the kernel's summary vector (and log rows) into a :class:`FlightResult`."""
    nwin = summary[kn.M_NWIN]
    rmse = float(np.sqrt(summary[kn.M_SUMSQ] / nwin)) if nwin > 0 else float("nan")
    nrate = max(summary[kn.M_NRATE], 1.0)
    nctrl = max(summary[kn.M_NCTRL], 1.0)
    return FlightResult(
        status=STATUS_FROM_CODE[int(summary[kn.M_STATUS])],
        crash_reason=REASON_FROM_CODE[int(summary[kn.M_REASON])],
        t_end_s=float(summary[kn.M_T_END]),
        rmse_m=rmse,
        max_error_m=float(summary[kn.M_MAXERR]),
        saturation_fraction=float(summary[kn.M_NSAT] / nrate),
        limited_fraction=float(summary[kn.M_NLIMITED] / nctrl),
        fallback_events=int(summary[kn.M_FALLBACK]),
        max_tilt_rad=float(summary[kn.M_MAXTILT]),
        steps=int(summary[kn.M_STEPS]),
        wall_s=wall_s,
        window_s=prep.window_s,
        seed=prep.seed,
        config=prep.config,
        histories=Histories(log[: int(summary[kn.M_NLOG])]),
    )


def simulate(
    trajectory: Trajectory,
    *,
    log: bool = True,
    log_every: int = 1,
    **options: Any,
) -> FlightResult:
    """Fly ``trajectory`` in closed loop and return the result; never raises for a bad flight.

    Args:
        trajectory: any object with ``sample(t)``; Circle, Eight and Hover compile.
        log: keep histories at controller ticks; ``log_every`` ticks per row.
        **options: the options of :class:`FlightSpec`: ``vehicle``, ``controller``,
            ``duration_s`` (20), ``noise``, ``disturbances``, ``crash``, ``links``, ``seed`` (0),
            ``settle_s`` (2), ``rmse_window_s``, ``unsafe`` (False).

    Returns:
        A :class:`FlightResult`. Bad inputs raise :class:`l1track.validation.ConfigError`
        before flying (an unknown option too); a flight that crashes or goes non-finite ends
        with a status.
    """
    if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 1:
        raise ConfigError(FieldProblem("log_every", log_every, "must be an integer >= 1"))
    prep = prepare_flight(trajectory, **options)
    rows = (prep.n_ctrl + log_every - 1) // log_every if log else 0
    logbuf = np.zeros((rows, kn.L_SIZE))
    summary = np.zeros(kn.M_SIZE)
    args = (prep.P, prep.tp, prep.table, prep.sched_t, prep.sched_v, prep.x0, prep.cs0, prep.seed)
    # a zero-step call first: compiling or loading the kernel from the cache is not flight time
    kn.run_flight(*args, 0, logbuf, log_every, np.zeros(kn.M_SIZE))
    t0 = time.perf_counter()
    kn.run_flight(*args, prep.n_steps, logbuf, log_every, summary)
    wall = time.perf_counter() - t0
    return result_from_summary(prep, summary, logbuf, wall)
