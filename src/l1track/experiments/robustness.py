"""The 21 reliability scenarios of ``docs/reliability.md`` as one run with frozen gates.

Each scenario is one small function returning a :class:`ScenarioResult`: its metric, value,
unit, the gates it is held to (from the versioned file ``l1track/data/robustness_gates.toml``),
pass/fail, details and the seeds it flew. Baseline, Compensative (a fixed drag feed-forward,
:data:`COMPENSATIVE_FEEDFORWARD`) and Adaptive fly the same (paired) seeds. ``quick`` flies
fewer seeds and shorter flights (the CI form); the gates are the same. What each scenario
measures and why its gate is what it is: ``docs/robustness.md``.

Scenarios 17, 18 and 20 read configuration files and run the command line, which live in
higher layers; the caller passes them in a :class:`Context` (``l1track robustness`` does).

Example:
    >>> from l1track.experiments.robustness import ScenarioId, load_gates, run_scenario
    >>> r = run_scenario(ScenarioId.SO3, quick=True)
    >>> r.passed, r.gate.metric, len(load_gates())
    (True, 'max_rotation_error', 21)
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
import io
import math
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from l1track.analysis.design_checks import require_flyable
from l1track.control.config import (
    BaselineGains,
    ControllerConfig,
    ControllerKind,
    DragFeedforward,
    L1Params,
    Rates,
)
from l1track.control.resolve import resolve_controller
from l1track.control.stepwise import CommandStatus, Controller, Measurement
from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.wind import (
    DrydenTurbulence,
    GustShape,
    MeanWind,
    OneMinusCosineGust,
    turbulence_statistics,
    with_wind,
)
from l1track.engine import kernel as kn
from l1track.engine.batch import simulate_batch
from l1track.engine.options import CrashCriteria, Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import FlightSpec, simulate
from l1track.engine.stepper import Plant
from l1track.experiments.delay_margin import DelayPath, delay_margin
from l1track.math.so3 import exp_so3, rot_to_quat
from l1track.trajectories.library import (
    Circle,
    Eight,
    Hover,
    Reference,
    SampledTrajectory,
    Waypoints,
    check_assumption2,
)
from l1track.validation import ConfigError
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = [
    "COMPENSATIVE_FEEDFORWARD",
    "Context",
    "Figure",
    "Gate",
    "GateOp",
    "RobustnessRun",
    "ScenarioId",
    "ScenarioResult",
    "controllers",
    "load_gates",
    "run_robustness",
    "run_scenario",
]

COMPENSATIVE_FEEDFORWARD = DragFeedforward(linear_n_s_per_m=-0.068)
"""The Compensative controller's drag feed-forward: what ``experiments.identify`` finds on
Circle 1 (fixed here so the run does not identify every time)."""

GATES_FILE = "robustness_gates.toml"
HOVER = Hover()
G = 9.81


class ScenarioId(enum.IntEnum):
    """The rows of the table in ``docs/reliability.md``."""

    NOMINAL = 1
    CONSTANT_WIND = 2
    DRYDEN = 3
    GUST = 4
    MOTOR_LOSS = 5
    ROTOR_FAILURE = 6
    BATTERY_SAG = 7
    MASS_STEP = 8
    DELAY = 9
    SENSOR_NOISE = 10
    GLITCHES = 11
    SATURATION = 12
    DEGENERATE_THRUST = 13
    SO3 = 14
    NON_FINITE = 15
    DETERMINISM = 16
    BAD_CONFIG = 17
    BAD_COMMAND_LINE = 18
    BAD_TRAJECTORY = 19
    INTERRUPTED_SWEEP = 20
    FAILURE_ISOLATION = 21


TITLES = {
    1: "nominal hover and figure-eight",
    2: "constant wind",
    3: "Dryden turbulence",
    4: "discrete 1-cos gust",
    5: "motor loss of effectiveness",
    6: "total loss of one rotor",
    7: "battery sag (lambda)",
    8: "mass step",
    9: "time delay",
    10: "sensor noise",
    11: "outliers, frozen or missing measurements",
    12: "saturation and anti-windup",
    13: "degenerate thrust direction",
    14: "SO(3) properties",
    15: "NaN / Inf injection",
    16: "determinism",
    17: "bad configuration",
    18: "bad command line",
    19: "bad trajectory",
    20: "interrupted sweep",
    21: "failure isolation",
}


class GateOp(enum.Enum):
    """How a value is compared with a gate's limit."""

    LE = "<="
    GE = ">="
    EQ = "=="


@dataclass(frozen=True, kw_only=True)
class Gate:
    """One frozen gate: ``value op limit`` passes.

    Attributes:
        metric: the metric's name (a key of the scenario's details).
        unit: the metric's unit.
        op: the comparison.
        limit: the limit, in ``unit``.
        reason: why the limit is what it is (how it was calibrated).
    """

    metric: str
    unit: str
    op: GateOp
    limit: float
    reason: str

    def check(self, value: float) -> bool:
        """True when ``value`` passes (a NaN never does)."""
        if not math.isfinite(value):
            return False
        if self.op is GateOp.LE:
            return value <= self.limit
        if self.op is GateOp.GE:
            return value >= self.limit
        return value == self.limit


@dataclass(frozen=True, kw_only=True)
class Figure:
    """The data of the figure a reader would look at (rendered by ``plotting.robustness``).

    Attributes:
        title: figure title; xlabel, ylabel: axis labels with units.
        series: name -> (x, y) lines; ``bars`` draws them as grouped bars at x.
        bars: draw bars instead of lines.
        hline: a horizontal line (the gate) in y units, or None.
        log_y: logarithmic y axis.
    """

    title: str
    xlabel: str
    ylabel: str
    series: dict[str, tuple[np.ndarray, np.ndarray]]
    bars: bool = False
    hline: float | None = None
    log_y: bool = False


@dataclass(frozen=True, kw_only=True)
class ScenarioResult:
    """The outcome of one scenario.

    Attributes:
        scenario: which row.
        title: the row's name.
        metric: the headline metric's name; value: its value; unit: its unit.
        gate: the headline gate; also: further gates (on ``details``).
        passed: every gate and every check holds.
        checks: name -> True/False of the scenario's qualitative checks.
        details: every measured number (JSON-ready).
        seeds: the seeds flown (paired across the controllers).
        figure: the figure's data (or None).
        wall_s: wall time of the scenario [s].
    """

    scenario: ScenarioId
    title: str
    metric: str
    value: float
    unit: str
    gate: Gate
    also: tuple[Gate, ...]
    passed: bool
    checks: dict[str, bool]
    details: dict[str, Any]
    seeds: tuple[int, ...]
    figure: Figure | None
    wall_s: float

    def gate_results(self) -> list[tuple[Gate, float, bool]]:
        """(gate, value, passed) of the headline gate and the further gates."""
        out = [(self.gate, self.value, self.gate.check(self.value))]
        for g in self.also:
            v = float(self.details.get(g.metric, float("nan")))
            out.append((g, v, g.check(v)))
        return out


@dataclass(frozen=True, kw_only=True)
class Context:
    """What scenarios 17, 18 and 20 need from the layers above the experiments.

    Attributes:
        build_config: ``io.config.config_from_dict`` (a dict -> run configuration).
        cli_main: ``cli.main`` (argv -> exit code).
    """

    build_config: Callable[..., Any] | None = None
    cli_main: Callable[[list[str]], int] | None = None


@dataclass(frozen=True, kw_only=True)
class RobustnessRun:
    """All scenarios of one run.

    Attributes:
        quick: the CI form (fewer seeds, shorter flights).
        results: one per scenario, in order.
        gates_version: version of the gates file.
        wall_s: wall time of the run [s].
    """

    quick: bool
    results: tuple[ScenarioResult, ...]
    gates_version: int
    wall_s: float

    @property
    def n_passed(self) -> int:
        """Number of scenarios that passed."""
        return sum(r.passed for r in self.results)


# --- gates -------------------------------------------------------------------------------------


def _gate(d: dict[str, Any]) -> Gate:
    return Gate(
        metric=str(d["metric"]),
        unit=str(d["unit"]),
        op=GateOp(d["op"]),
        limit=float(d["limit"]),
        reason=str(d["reason"]),
    )


def load_gates(
    path: str | Path | None = None,
) -> dict[int, tuple[Gate, tuple[Gate, ...]]]:
    """The frozen gates: scenario number -> (headline gate, further gates).

    Args:
        path: a gates file (default: the one shipped, ``l1track/data/robustness_gates.toml``).
    """
    if path is None:
        text = (resources.files("l1track") / "data" / GATES_FILE).read_text()
    else:
        text = Path(path).read_text()
    data = tomllib.loads(text)
    out = {}
    for key, d in data["scenario"].items():
        out[int(key)] = (_gate(d), tuple(_gate(a) for a in d.get("also", [])))
    return out


def gates_version(path: str | Path | None = None) -> int:
    """The ``version`` of the gates file."""
    if path is None:
        text = (resources.files("l1track") / "data" / GATES_FILE).read_text()
    else:
        text = Path(path).read_text()
    return int(tomllib.loads(text)["version"])


# --- helpers -----------------------------------------------------------------------------------


def controllers() -> dict[str, ControllerConfig]:
    """Baseline, Compensative (fixed feed-forward) and Adaptive, default gains."""
    return {
        "baseline": ControllerConfig(),
        "compensative": ControllerConfig(
            kind=ControllerKind.COMPENSATIVE, feedforward=COMPENSATIVE_FEEDFORWARD
        ),
        "adaptive": ControllerConfig(kind=ControllerKind.ADAPTIVE),
    }


def _seeds(quick: bool, full: int = 20, short: int = 3) -> list[int]:
    return list(range(short if quick else full))


def _fly(
    specs: Sequence[FlightSpec],
    reduce: Callable[[FlightResult], Any],
    *,
    histories: bool = True,
    chunk: int = 8,
) -> list[Any]:
    """Fly in parallel chunks and keep only ``reduce(result)`` of each flight (memory)."""
    out: list[Any] = []
    for k in range(0, len(specs), chunk):
        part = [s.prepare() for s in specs[k : k + chunk]]
        out.extend(reduce(r) for r in simulate_batch(part, histories=histories))
    return out


def _f(x: Any) -> float:
    return float(x)


def _curve(t: np.ndarray, y: np.ndarray, n: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, len(t) // n)
    return np.asarray(t[::step], dtype=float), np.asarray(y[::step], dtype=float)


@dataclass
class _Out:
    """What a scenario function returns before the gates are applied."""

    value: float
    details: dict[str, Any]
    checks: dict[str, bool] = field(default_factory=dict)
    seeds: tuple[int, ...] = ()
    figure: Figure | None = None


# --- 1 nominal ---------------------------------------------------------------------------------


def _s1(quick: bool, ctx: Context) -> _Out:
    seeds = _seeds(quick, 10, 2)
    T = 10.0 if quick else 60.0
    eight = Eight(omega_rad_s=1.5)
    specs, keys = [], []
    for name, c in controllers().items():
        for traj_name, traj in (("hover", HOVER), ("eight", eight)):
            for s in seeds:
                specs.append(
                    FlightSpec(traj, controller=c, duration_s=T, noise=Noise.mocap(), seed=s)
                )
                keys.append((name, traj_name, s))

    def red(r: FlightResult) -> tuple[str, float, float, bool, Any]:
        h = r.histories
        fin = bool(np.isfinite(h.data).all())
        curve = _curve(h.t_s, h.error_norm_m) if r.seed == seeds[0] else None
        return r.status.value, r.max_error_m, r.rmse_m, fin, curve

    res = _fly(specs, red)
    worst: dict[str, float] = {}
    rmse_eight: dict[str, float] = {}
    series = {}
    ok_status = ok_finite = True
    for (name, tn, _s), (status, mx, rm, fin, curve) in zip(keys, res, strict=True):
        ok_status &= status == "completed"
        ok_finite &= fin
        if tn == "hover":
            worst[name] = max(worst.get(name, 0.0), mx)
            if curve is not None:
                series[name] = curve
        else:
            rmse_eight[name] = max(rmse_eight.get(name, 0.0), rm)
    value = max(worst.values())
    return _Out(
        value=value,
        details={
            "hover_max_error_m": value,
            "hover_max_error_by_controller_m": worst,
            "eight_worst_rmse_m": rmse_eight,
            "duration_s": T,
        },
        checks={"all_completed": ok_status, "all_outputs_finite": ok_finite},
        seeds=tuple(seeds),
        figure=Figure(
            title="#1 hover error, mocap noise (seed 0)",
            xlabel="t [s]",
            ylabel="|p - p_d| [m]",
            series=series,
            hline=0.02,
        ),
    )


# --- 2 constant wind ---------------------------------------------------------------------------


def _s2(quick: bool, ctx: Context) -> _Out:
    T = 40.0  # the adaptive wind estimate needs ~30 s to settle to 10 um (quick too)
    winds = (0.0, 3.0, 6.0)
    specs, keys = [], []
    for name, c in controllers().items():
        for w in winds:
            d = with_wind(Disturbances(), MeanWind(velocity_w_m_s=(w, 0.0, 0.0)), duration_s=T)
            specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=d))
            keys.append((name, w))

    def red(r: FlightResult) -> tuple[float, float, str]:
        h = r.histories
        late = h.t_s >= T - 5.0
        return float(np.mean(h.error_norm_m[late])), r.saturation_fraction, r.status.value

    res = _fly(specs, red)
    steady: dict[str, dict[str, float]] = {}
    sat: dict[str, dict[str, float]] = {}
    ok = True
    for (name, w), (e, sf, status) in zip(keys, res, strict=True):
        steady.setdefault(name, {})[f"{w:g}"] = e
        sat.setdefault(name, {})[f"{w:g}"] = sf
        ok &= status == "completed"
    value = steady["adaptive"]["6"]
    x = np.array(winds)
    return _Out(
        value=value,
        details={
            "adaptive_steady_error_6ms_m": value,
            "steady_error_m": steady,
            "saturation_fraction": sat,
            "duration_s": T,
        },
        checks={
            "all_completed": ok,
        },
        figure=Figure(
            title="#2 steady hover error in constant wind (mean of the last 5 s)",
            xlabel="wind [m/s]",
            ylabel="mean |p - p_d| [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in steady.items()},
            bars=True,
        ),
    )


# --- 3 Dryden ----------------------------------------------------------------------------------


def _s3(quick: bool, ctx: Context) -> _Out:
    seeds = _seeds(quick)
    T = 20.0 if quick else 60.0
    turb = DrydenTurbulence.light()
    winds = {s: with_wind(Disturbances(), turb.generate(T, seed=s), duration_s=T) for s in seeds}
    specs, keys = [], []
    for name, c in controllers().items():
        for s in seeds:
            specs.append(
                FlightSpec(HOVER, controller=c, duration_s=T, disturbances=winds[s], seed=s)
            )
            keys.append((name, s))
    res = _fly(specs, lambda r: (r.status.value, r.rmse_m, r.max_error_m), histories=False)
    rmse: dict[str, list[float]] = {}
    worst: dict[str, float] = {}
    ok = True
    for (name, _s), (status, rm, mx) in zip(keys, res, strict=True):
        ok &= status == "completed"
        rmse.setdefault(name, []).append(rm)
        worst[name] = max(worst.get(name, 0.0), mx)
    med = {n: float(np.median(v)) for n, v in rmse.items()}
    ratio = med["adaptive"] / med["baseline"]
    # the generator against its specification: 600 s at V = 10 m/s (~390 u-time-scales; at
    # hover, 600 s holds too few time scales for a per-seed 10 % test, tests/test_wind.py)
    gen = DrydenTurbulence.light(airspeed_m_s=10.0)
    sig_err = 0.0
    for s in seeds:
        stats = turbulence_statistics(gen, gen.generate_axes(600.0, seed=s), 100.0)
        sig_err = max(
            sig_err,
            *(
                abs(a - b) / b
                for a, b in zip(stats.sigma_m_s, stats.sigma_expected_m_s, strict=True)
            ),
        )
    return _Out(
        value=ratio,
        details={
            "adaptive_over_baseline_median_rmse": ratio,
            "median_rmse_m": med,
            "worst_max_error_m": worst,
            "adaptive_worst_max_error_m": worst["adaptive"],
            "generator_sigma_rel_error": sig_err,
            "duration_s": T,
        },
        checks={
            "no_divergence": ok,
            "wind_acted": min(rmse["baseline"]) > 0.01,
        },
        seeds=tuple(seeds),
        figure=Figure(
            title=f"#3 light Dryden turbulence, {len(seeds)} seeds x {T:g} s",
            xlabel="seed",
            ylabel="RMSE [m]",
            series={n: (np.array(seeds, dtype=float), np.array(v)) for n, v in rmse.items()},
            bars=True,
        ),
    )


# --- 4 gust ------------------------------------------------------------------------------------


def _s4(quick: bool, ctx: Context) -> _Out:
    T, t0 = 20.0, 5.0
    rises = (0.5, 1.0, 2.0)
    specs, keys = [], []
    for name, c in controllers().items():
        for rise in rises:
            gust = OneMinusCosineGust(
                amplitude_m_s=3.5, rise_time_s=rise, start_s=t0, shape=GustShape.STEP
            )
            d = with_wind(Disturbances(), gust, duration_s=T)
            specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=d))
            keys.append((name, rise))

    def red(r: FlightResult) -> tuple[float, float, Any]:
        h = r.histories
        e = h.error_norm_m
        after = h.t_s >= t0
        above = np.nonzero(after & (e > 0.01))[0]
        rec = float(h.t_s[above[-1]] - t0) if above.size else 0.0
        return float(e[after].max()), rec, _curve(h.t_s, e)

    res = _fly(specs, red)
    peak: dict[str, dict[str, float]] = {}
    recovery: dict[str, dict[str, float]] = {}
    series = {}
    for (name, rise), (p, rec, curve) in zip(keys, res, strict=True):
        peak.setdefault(name, {})[f"{rise:g}"] = p
        recovery.setdefault(name, {})[f"{rise:g}"] = rec
        if rise == 1.0:
            series[name] = curve
    ratio = max(peak["adaptive"][k] / peak["baseline"][k] for k in peak["adaptive"])
    return _Out(
        value=ratio,
        details={
            "adaptive_over_baseline_peak": ratio,
            "adaptive_peak_m": max(peak["adaptive"].values()),
            "peak_m": peak,
            "recovery_to_1cm_s": recovery,
        },
        checks={"gust_acted": min(peak["baseline"].values()) > 0.05},
        figure=Figure(
            title="#4 3.5 m/s step gust, rise 1 s, at 5 s",
            xlabel="t [s]",
            ylabel="|p - p_d| [m]",
            series=series,
        ),
    )


# --- 5 motor loss of effectiveness -------------------------------------------------------------


def _s5(quick: bool, ctx: Context) -> _Out:
    seeds = _seeds(quick, 20, 2)
    factors = (0.9, 0.75, 0.65, 0.5)
    specs, keys = [], []
    for name, c in controllers().items():
        for f in factors:
            d = Disturbances.motor_fault(motor=1, factor=f, at_s=5.0)
            for s in seeds:
                specs.append(
                    FlightSpec(
                        HOVER,
                        controller=c,
                        duration_s=35.0,
                        noise=Noise.mocap(),
                        disturbances=d,
                        seed=s,
                        rmse_window_s=(5.0, 35.0),
                    )
                )
                keys.append((name, f, s))
    res = _fly(
        specs,
        lambda r: (r.status.value, r.max_error_m, r.saturation_fraction),
        histories=False,
    )
    worst: dict[str, dict[str, float]] = {}
    sat: dict[str, dict[str, float]] = {}
    status: dict[str, dict[str, str]] = {}
    for (name, f, _s), (st_, mx, sf) in zip(keys, res, strict=True):
        k = f"{f:g}"
        worst.setdefault(name, {})
        worst[name][k] = max(worst[name].get(k, 0.0), mx if st_ == "completed" else math.inf)
        sat.setdefault(name, {})
        sat[name][k] = max(sat[name].get(k, 0.0), sf)
        status.setdefault(name, {})
        if st_ != "completed":
            status[name][k] = st_
    value = worst["adaptive"]["0.65"]
    sat_begins = {
        n: next((f"{f:g}" for f in factors if v[f"{f:g}"] > 0.0), "none") for n, v in sat.items()
    }
    x = np.array(factors)
    return _Out(
        value=value,
        details={
            "adaptive_max_error_at_0p65_m": value,
            "saturation_at_0p65": sat["adaptive"]["0.65"],
            "max_error_m": worst,
            "saturation_fraction": sat,
            "saturation_begins_at_factor": sat_begins,
            "not_completed": status,
        },
        checks={
            "all_completed_at_0p65": all("0.65" not in v for v in status.values()),
            "fault_acted": worst["baseline"]["0.65"] > 0.02,
        },
        seeds=tuple(seeds),
        figure=Figure(
            title="#5 motor 1 loss of effectiveness at 5 s: largest error in [5, 35] s",
            xlabel="motor effectiveness [-]",
            ylabel="max |p - p_d| [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in worst.items()},
            bars=True,
            hline=0.20,
        ),
    )


# --- 6 total rotor loss ------------------------------------------------------------------------


def _s6(quick: bool, ctx: Context) -> _Out:
    d = Disturbances.motor_fault(motor=1, factor=0.0, at_s=5.0)
    specs = [
        FlightSpec(HOVER, controller=c, duration_s=15.0, disturbances=d)
        for c in controllers().values()
    ]
    specs.append(FlightSpec(HOVER, duration_s=15.0))
    try:
        res = list(simulate_batch([s.prepare() for s in specs], histories=True))
        raised = ""
    except Exception as err:
        res, raised = [], f"{type(err).__name__}: {err}"
    flagged = 0
    info = {}
    series = {}
    for name, r in zip(controllers(), res[:3], strict=False):
        h = r.histories
        kept = len(h) > 0 and abs(h.t_s[-1] - r.t_end_s) < 0.02 and bool(np.isfinite(h.data).all())
        good = r.status is not FlightStatus.COMPLETED and r.t_end_s >= 5.0 and kept
        flagged += int(good)
        info[name] = {
            "status": r.status.value,
            "reason": r.crash_reason.value,
            "t_end_s": r.t_end_s,
            "samples_kept": len(h),
        }
        series[name] = _curve(h.t_s, h.position_w[:, 2])
    healthy = bool(res) and res[3].status is FlightStatus.COMPLETED
    return _Out(
        value=float(flagged),
        details={"faults_flagged": flagged, "flights": info, "raised": raised},
        checks={"no_exception": not raised, "healthy_flight_completed": healthy},
        figure=Figure(
            title="#6 rotor 1 lost at 5 s: altitude until the loss-of-control status",
            xlabel="t [s]",
            ylabel="z [m]",
            series=series,
        ),
    )


# --- 7 battery sag -----------------------------------------------------------------------------


def _s7(quick: bool, ctx: Context) -> _Out:
    T = 120.0
    sag = Disturbances.ramp([0.0, T], control_effectiveness=[1.0, 0.74])
    step = Disturbances.ramp([0.0, 9.999, 10.0], control_effectiveness=[1.0, 1.0, 0.8])
    specs, keys = [], []
    for name, c in controllers().items():
        specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=sag))
        keys.append((name, "ramp"))
        specs.append(FlightSpec(HOVER, controller=c, duration_s=30.0, disturbances=step))
        keys.append((name, "step"))

    def red(r: FlightResult) -> tuple[float, float, Any, str]:
        h = r.histories
        dz = np.abs(h.position_w[:, 2] - 1.0)
        gap = float("nan")
        if r.config["controller"]["kind"] == "adaptive" and h.t_s[-1] > 100.0:
            lam = np.interp(h.t_s, [0.0, T], [1.0, 0.74])
            late = h.t_s >= 5.0
            gap = float(np.abs(h.theta_hat[late, 2] - ((lam - 1.0) * h.thrust_cmd_n)[late]).max())
        return float(dz.max()), gap, _curve(h.t_s, h.position_w[:, 2] - 1.0), r.status.value

    res = _fly(specs, red)
    dz: dict[str, dict[str, float]] = {}
    series = {}
    gap = float("nan")
    ok = True
    for (name, kind), (m, g, curve, status) in zip(keys, res, strict=True):
        dz.setdefault(name, {})[kind] = m
        ok &= status == "completed"
        if kind == "ramp":
            series[name] = curve
            if name == "adaptive":
                gap = g
    return _Out(
        value=dz["adaptive"]["ramp"],
        details={
            "adaptive_max_altitude_error_m": dz["adaptive"]["ramp"],
            "adaptive_c0z_gap_n": gap,
            "max_altitude_error_m": dz,
        },
        checks={"all_completed": ok},
        figure=Figure(
            title="#7 battery sag: lambda 1.0 -> 0.74 over 120 s",
            xlabel="t [s]",
            ylabel="z - z_d [m]",
            series=series,
        ),
    )


# --- 8 mass step -------------------------------------------------------------------------------


def _s8(quick: bool, ctx: Context) -> _Out:
    veh = default_vehicle()
    at = 10.0
    d = Disturbances.mass_step(added_kg=0.3 * veh.mass_kg, at_s=at)
    ctrls = controllers()
    specs = [
        FlightSpec(HOVER, controller=c, duration_s=30.0, disturbances=d) for c in ctrls.values()
    ]
    bounds = {n: resolve_controller(c, veh) for n, c in ctrls.items()}

    def red(r: FlightResult) -> tuple[float, float, np.ndarray, Any]:
        h = r.histories
        e = h.position_w[:, 2] - h.position_ref_w[:, 2]
        after = h.t_s >= at
        drop = float(-e[after].min())
        out = np.nonzero(after & (np.abs(e) > 0.02))[0]
        rec = float(h.t_s[out[-1]] - at) if out.size else 0.0
        return drop, rec, h.theta_hat.copy(), _curve(h.t_s, e)

    res = _fly(specs, red)
    drop, rec, series = {}, {}, {}
    outside = 0.0
    for (name, rc), (dr, rv, th, curve) in zip(bounds.items(), res, strict=True):
        drop[name], rec[name], series[name] = dr, rv, curve
        if name == "adaptive":
            lo, hi = rc.theta_lower, rc.theta_upper
            outside = float(max(np.max(lo - 1e-9 - th), np.max(th - hi - 1e-9), 0.0))
    return _Out(
        value=drop["adaptive"],
        details={
            "adaptive_drop_m": drop["adaptive"],
            "adaptive_over_baseline_drop": drop["adaptive"] / drop["baseline"],
            "theta_outside_bounds": outside,
            "drop_m": drop,
            "recovery_to_2cm_s": rec,
        },
        checks={
            "step_acted": drop["baseline"] > 0.01,
            "adaptive_recovers_faster": rec["adaptive"] <= rec["baseline"],
        },
        figure=Figure(
            title="#8 +30 % mass at 10 s", xlabel="t [s]", ylabel="z - z_d [m]", series=series
        ),
    )


# --- 9 delay -----------------------------------------------------------------------------------


def _s9(quick: bool, ctx: Context) -> _Out:
    tol, scan, dur = (0.01, 0.02, 12.0) if quick else (0.002, 0.01, 20.0)
    margins: dict[str, dict[str, float]] = {}
    flights = 0
    for name, c in controllers().items():
        for path in DelayPath:
            m = delay_margin(
                c.kind, controller=c, path=path, tolerance_s=tol, scan_step_s=scan, duration_s=dur
            )
            margins.setdefault(name, {})[path.value] = m.margin_s
            flights += m.flights
    value = min(min(v.values()) for v in margins.values())
    names = list(margins)
    return _Out(
        value=value,
        details={
            "smallest_delay_margin_s": value,
            "margin_s": margins,
            "bracket_s": tol,
            "flights": flights,
        },
        figure=Figure(
            title="#9 delay margins (pushed hover, bisection)",
            xlabel="controller (0 baseline, 1 compensative, 2 adaptive)",
            ylabel="delay margin [s]",
            series={
                p.value: (
                    np.arange(len(names), dtype=float),
                    np.array([margins[n][p.value] for n in names]),
                )
                for p in DelayPath
            },
            bars=True,
            hline=0.02,
        ),
    )


# --- 10 sensor noise ---------------------------------------------------------------------------


def _s10(quick: bool, ctx: Context) -> _Out:
    seeds = _seeds(quick, 10, 2)
    T = 10.0 if quick else 30.0
    sigmas = (0.0005, 0.002, 0.005)
    specs, keys = [], []
    for name, c in controllers().items():
        for sg in sigmas:
            for s in seeds:
                nz = Noise(position_std_m=sg, velocity_std_m_s=2.0 * sg)
                specs.append(FlightSpec(HOVER, controller=c, duration_s=T, noise=nz, seed=s))
                keys.append((name, sg, s))

    def red(r: FlightResult) -> tuple[float, float]:
        h = r.histories
        late = h.t_s >= 2.0
        dw = np.diff(h.rotor_speed_cmd_rad_s[late], axis=0)
        return r.rmse_m, float(np.sqrt(np.mean(dw * dw)))

    res = _fly(specs, red)
    rm: dict[str, dict[float, list[float]]] = {}
    ch: dict[str, dict[float, list[float]]] = {}
    for (name, sg, _s), (r_, c_) in zip(keys, res, strict=True):
        rm.setdefault(name, {}).setdefault(sg, []).append(r_)
        ch.setdefault(name, {}).setdefault(sg, []).append(c_)
    med = {n: {f"{sg * 1e3:g}mm": float(np.median(v[sg])) for sg in sigmas} for n, v in rm.items()}
    ratio = max(float(np.median(v[sg])) / sg for v in rm.values() for sg in sigmas)
    chatter = {
        n: {f"{sg * 1e3:g}mm": float(np.median(v[sg])) for sg in sigmas} for n, v in ch.items()
    }
    worst_chatter = max(v["5mm"] for v in chatter.values())
    monotone = all(
        np.all(np.diff([float(np.median(v[sg])) for sg in sigmas]) > 0) for v in rm.values()
    )
    x = np.array(sigmas) * 1e3
    return _Out(
        value=ratio,
        details={
            "worst_rmse_over_sigma": ratio,
            "worst_chatter_rad_s": worst_chatter,
            "median_rmse_m": med,
            "median_chatter_rad_s": chatter,
            "velocity_noise": "2 x sigma [m/s per m]",
        },
        checks={"rmse_grows_with_sigma": monotone},
        seeds=tuple(seeds),
        figure=Figure(
            title="#10 hover RMSE vs motion-capture noise (median over seeds)",
            xlabel="position noise sigma [mm]",
            ylabel="RMSE [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in med.items()},
        ),
    )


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


def _s11(quick: bool, ctx: Context) -> _Out:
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
                        series[g.value] = _curve(arr[:, 0], arr[:, 1])
    value = max(max(v.values()) for v in dev.values())
    detected = all(rej[n][g.value] > 0 for n in rej for g in Glitch)
    return _Out(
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


def _s12(quick: bool, ctx: Context) -> _Out:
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
            "curve": _curve(h.t_s, cmd[:, 0]),
        }

    res = _fly(specs, red)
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
    return _Out(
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


def _s13(quick: bool, ctx: Context) -> _Out:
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
    return _Out(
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


def _s14(quick: bool, ctx: Context) -> _Out:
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
    return _Out(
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


def _s15(quick: bool, ctx: Context) -> _Out:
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
    return _Out(
        value=float(handled),
        details={"nonfinite_cases_handled": handled, "cases": info},
        checks={"healthy_flight_in_batch_completed": res[-1].status is FlightStatus.COMPLETED},
    )


# --- 16 determinism ----------------------------------------------------------------------------

_CHILD = """
import hashlib
from l1track.experiments.robustness import _determinism_flight
print(hashlib.sha256(_determinism_flight({seed}).histories.data.tobytes()).hexdigest())
"""


def _determinism_spec(seed: int, turbulence: bool = True) -> FlightSpec:
    T = 6.0
    d = Disturbances.motor_fault(motor=2, factor=0.8, at_s=3.0)
    if turbulence:
        d = with_wind(d, DrydenTurbulence.light().generate(T, seed=seed), duration_s=T)
    return FlightSpec(
        HOVER,
        controller=ControllerConfig(kind=ControllerKind.ADAPTIVE),
        duration_s=T,
        noise=Noise.mocap(),
        disturbances=d,
        seed=seed,
    )


def _determinism_flight(seed: int) -> FlightResult:
    s = _determinism_spec(seed)
    return simulate(
        s.trajectory,
        **{k: getattr(s, k) for k in ("controller", "duration_s", "noise", "disturbances", "seed")},
    )


def _digest(r: FlightResult) -> str:
    return hashlib.sha256(r.histories.data.tobytes()).hexdigest()


def _s16(quick: bool, ctx: Context) -> _Out:
    seed = 21
    a, b = _digest(_determinism_flight(seed)), _digest(_determinism_flight(seed))
    batch = simulate_batch(
        [_determinism_spec(s).prepare() for s in (3, seed, 5, 6)], histories=True
    )
    c = _digest(batch[1])
    mismatches = int(a != b) + int(a != c)
    checks: dict[str, str] = {
        "twice": "equal" if a == b else "differ",
        "batch": "equal" if a == c else "differ",
    }
    if not quick:
        out = subprocess.run(
            [sys.executable, "-c", _CHILD.format(seed=seed)],
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        same = out.stdout.strip() == a
        mismatches += int(not same)
        checks["other_process"] = "equal" if same else f"differ ({out.stderr.strip()[-200:]})"
    else:
        checks["other_process"] = "not run in --quick"
    # adding turbulence leaves the measurement-noise stream unchanged
    plain = simulate_batch([_determinism_spec(seed, turbulence=False).prepare()], histories=True)[0]
    h1, h2 = plain.histories, batch[1].histories
    n1 = h1.position_meas_w - h1.position_w
    n2 = h2.position_meas_w - h2.position_w
    # the noise is added to a different true position: equal to rounding of the sum
    same_noise = bool(np.allclose(n1, n2, rtol=0.0, atol=1e-12))
    mismatches += int(not same_noise)
    checks["noise_unchanged_by_turbulence"] = "equal" if same_noise else "differ"
    return _Out(
        value=float(mismatches),
        details={"determinism_mismatches": mismatches, "comparisons": checks},
        checks={"different_seeds_differ": _digest(batch[0]) != c},
        seeds=(3, seed, 5, 6),
    )


# --- 17 bad configuration ----------------------------------------------------------------------


def _refused(fn: Callable[[], Any], needle: str) -> tuple[bool, str]:
    try:
        fn()
    except ConfigError as err:
        return needle in str(err), str(err).splitlines()[0][:160]
    except Exception as err:
        return False, f"{type(err).__name__}: {err}"[:160]
    return False, "accepted"


def _s17(quick: bool, ctx: Context) -> _Out:
    build = ctx.build_config
    veh = default_vehicle()
    many = {
        "vehicle": {"mass_kg": -1.0, "inertia_kg_m2": [0.01, 0.01, math.nan]},
        "controller": {"kind": "fuzzy"},
        "flight": {"duratoin_s": 5},
    }

    def listing() -> None:
        if build is None:
            raise RuntimeError("no build_config in the Context")
        try:
            build(many)
        except ConfigError as err:
            n = len(err.problems)
            if n < 4:
                raise RuntimeError(f"only {n} problems listed") from None
            raise

    def hurwitz() -> None:
        require_flyable(veh, ControllerConfig(baseline=BaselineGains(K_P=(-1.0, -1.0, -1.0))))

    cases = {
        "unknown_key_and_all_fields_listed": (listing, "duratoin_s"),
        "nan": (lambda: Vehicle(inertia_kg_m2=(0.01, 0.01, math.nan)), "inertia_kg_m2"),
        "mass_le_0": (lambda: Vehicle(mass_kg=0.0), "mass_kg"),
        "non_spd_inertia": (lambda: Vehicle(inertia_kg_m2=(0.001, 0.001, 0.01)), "inertia"),
        "dt_le_0": (lambda: Rates(physics_hz=0.0), "physics_hz"),
        "non_hurwitz": (hurwitz, "K_P"),
        "cutoff_beyond_nyquist": (
            lambda: ControllerConfig(l1=L1Params(filter_cutoff_rad_s=400.0)),
            "filter_cutoff_rad_s",
        ),
    }
    info = {}
    n = 0
    for name, (fn, needle) in cases.items():
        ok, msg = _refused(fn, needle)
        n += int(ok)
        info[name] = {"refused": ok, "message": msg}
    return _Out(value=float(n), details={"bad_configs_refused": n, "cases": info})


# --- 18 bad command line -----------------------------------------------------------------------


def _s18(quick: bool, ctx: Context) -> _Out:
    main = ctx.cli_main
    info = {}
    n = 0
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "bad.toml").write_text("[vehicle\nmass_kg = 1")
        (d / "type.toml").write_text('[vehicle]\nmass_kg = "heavy"\n')
        cases = {
            "missing_config": (
                ["fly", "--config", str(d / "nope.toml"), "--out", str(d / "o1")],
                "nope.toml",
                d / "o1",
            ),
            "malformed_config": (
                ["fly", "--config", str(d / "bad.toml"), "--out", str(d / "o2")],
                "bad.toml",
                d / "o2",
            ),
            "wrong_type": (
                ["fly", "--config", str(d / "type.toml"), "--out", str(d / "o3")],
                "mass_kg",
                d / "o3",
            ),
            "unknown_flag": (["fly", "--bogus"], "unrecognized", None),
            "malformed_number": (["fly", "--omega", "fast"], "invalid float", None),
            "bad_value": (
                ["fly", "--duration", "-3", "--out", str(d / "o4")],
                "duration_s",
                d / "o4",
            ),
            "unwritable_out": (["fly", "--out", "/proc/forbidden"], "--out", None),
        }
        for name, (argv, needle, out_dir) in cases.items():
            if main is None:
                info[name] = {"ok": False, "stderr": "no cli_main in the Context"}
                continue
            err, out = io.StringIO(), io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                try:
                    code: int | str = main(argv)
                except SystemExit as e:
                    code = e.code if isinstance(e.code, int) else str(e.code)
                except Exception as e:
                    code = f"{type(e).__name__}: {e}"
            text = err.getvalue()
            ok = (
                code == 2
                and needle in text
                and text.count("\n") == 1
                and "Traceback" not in text
                and out.getvalue() == ""
                and (out_dir is None or not out_dir.exists())
            )
            n += int(ok)
            info[name] = {"ok": ok, "exit": code, "stderr": text.strip()[:200]}
    return _Out(value=float(n), details={"bad_command_lines_refused": n, "cases": info})


# --- 19 bad trajectory -------------------------------------------------------------------------


class _FreeFall:
    steady_start_s = 0.0

    def sample(self, t: float | np.ndarray) -> Reference:
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        z = np.zeros((ts.size, 3))
        acc = z.copy()
        acc[:, 2] = -G
        return Reference(
            t=ts,
            position=z + np.array([0.0, 0.0, 1.0]),
            velocity=z,
            acceleration=acc,
            jerk=z,
            snap=z,
            heading=np.zeros(ts.size),
        )


def _s19(quick: bool, ctx: Context) -> _Out:
    z3 = np.zeros((3, 3))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "w.csv"
        p.write_text("time,x,y,z\n0,0,0,1\n2,1,0,1\nbad,1,2\n")
        cases = {
            "non_finite_time": (
                lambda: Waypoints(np.array([0, math.nan, 2]), z3),
                "waypoints[1].time",
            ),
            "non_increasing_time": (
                lambda: Waypoints(np.array([0.0, 1, 1]), z3),
                "waypoints[2].time",
            ),
            "non_finite_position": (
                lambda: Waypoints(
                    np.array([0.0, 1, 2]), np.array([[0, 0, 1], [0, math.nan, 1], [0, 0, 1]])
                ),
                "waypoints[1].y",
            ),
            "bad_csv_row": (lambda: Waypoints.from_csv(p), "w.csv:4"),
            "infeasible_acceleration": (
                lambda: check_assumption2(SampledTrajectory(_FreeFall()), 5.0),
                "trajectory.acceleration",
            ),
        }
        info = {}
        n = 0
        for name, (fn, needle) in cases.items():
            ok, msg = _refused(fn, needle)
            n += int(ok)
            info[name] = {"refused": ok, "message": msg}
    return _Out(value=float(n), details={"bad_trajectories_refused": n, "cases": info})


# --- 20 interrupted sweep ----------------------------------------------------------------------


def _sweep_data() -> dict[str, Any]:
    return {
        "sweep": {"name": "robustness", "chunk_size": 3},
        "base": {
            "flight": {"duration_s": 2.0, "settle_s": 0.5},
            "trajectory": {"type": "circle", "hover_s": 0.5, "ramp_s": 0.5},
        },
        "grid": {
            "controller": {"kind": ["baseline", "adaptive"]},
            "trajectory": {"omega_rad_s": [1.0, 12.0]},
            "flight": {"seed": [0, 1, 2]},
        },
    }


def _s20(quick: bool, ctx: Context) -> _Out:
    from l1track.experiments.sweep import run_chunk, run_sweep
    from l1track.experiments.sweep_spec import SweepChunk, sweep_from_dict

    if ctx.build_config is None:
        return _Out(value=math.nan, details={"error": "no build_config in the Context"})
    spec = sweep_from_dict(_sweep_data(), build_config=ctx.build_config)
    fails: dict[str, bool] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ref, out = Path(tmp) / "ref", Path(tmp) / "run"
        run_sweep(spec, ref)

        def interrupted(chunk: SweepChunk) -> list[dict[str, Any]]:
            if chunk.index == 2:
                raise KeyboardInterrupt
            return run_chunk(chunk)

        try:
            run_sweep(spec, out, runner=interrupted)
            fails["interrupt_propagated"] = True
        except KeyboardInterrupt:
            fails["interrupt_propagated"] = False
        (out / "chunks" / ".chunk-000002.json.999.tmp").write_text('{"rows": [')
        damaged = out / "chunks" / "chunk-000001.json"
        damaged.write_text(damaged.read_text()[:100])
        ran: list[int] = []

        def counting(chunk: SweepChunk) -> list[dict[str, Any]]:
            ran.append(chunk.index)
            return run_chunk(chunk)

        res = run_sweep(spec, out, resume=True, runner=counting)
        fails["ran_only_missing_or_damaged"] = ran != [1, 2, 3]
        fails["chunk_counts"] = (res.chunks_run, res.n_chunks) != (3, 4)
        same = all(
            (out / f).read_bytes() == (ref / f).read_bytes()
            for f in ("results.csv", "summary.json")
        )
        fails["table_equals_uninterrupted"] = not same
        fails["temporary_files_left"] = bool(list((out / "chunks").glob(".*.tmp")))
    n = sum(fails.values())
    return _Out(
        value=float(n),
        details={
            "resume_mismatches": n,
            "failed_checks": [k for k, v in fails.items() if v],
            "chunks_rerun": ran,
        },
    )


# --- 21 failure isolation ----------------------------------------------------------------------


def _s21(quick: bool, ctx: Context) -> _Out:
    from l1track.control import step as cst

    traj = Circle(omega_rad_s=2.0, hover_s=0.5, ramp_s=0.5)
    kw: dict[str, Any] = {"duration_s": 3.0, "settle_s": 0.5, "noise": Noise.mocap()}
    good = [FlightSpec(traj, seed=s, **kw).prepare() for s in range(3)]
    P = good[0].P.copy()
    P[kn.P_C0 + cst.C_KP : kn.P_C0 + cst.C_KP_END] *= -10.0
    P[kn.P_C0 + cst.C_KD : kn.P_C0 + cst.C_KD_END] *= -10.0
    unstable = replace(good[0], P=P)
    nan_force = FlightSpec(
        traj, disturbances=Disturbances.constant(force_n=(math.nan, 0.0, 0.0)), seed=9, **kw
    ).prepare()
    batch = simulate_batch([good[0], unstable, good[1], nan_force, good[2]])
    fails: dict[str, bool] = {
        "diverging_flight_flagged": batch[1].status is FlightStatus.COMPLETED,
        "nan_flight_flagged": batch[3].status is not FlightStatus.NON_FINITE,
    }
    for i, g in ((0, 0), (2, 1), (4, 2)):
        alone = simulate_batch([good[g]])[0]
        fails[f"flight_{i}_unchanged"] = not (
            batch[i].status is FlightStatus.COMPLETED and batch[i].rmse_m == alone.rmse_m
        )
    details: dict[str, Any] = {
        "statuses": [r.status.value for r in batch],
        "reasons": [r.crash_reason.value for r in batch],
    }
    if ctx.build_config is not None:
        from l1track.experiments.sweep import run_chunk, run_sweep
        from l1track.experiments.sweep_spec import SweepChunk, sweep_from_dict

        spec = sweep_from_dict(_sweep_data(), build_config=ctx.build_config)

        def failing(chunk: SweepChunk) -> list[dict[str, Any]]:
            if chunk.index == 1:
                raise RuntimeError("worker lost")
            return run_chunk(chunk)

        with tempfile.TemporaryDirectory() as tmp:
            res = run_sweep(spec, Path(tmp), runner=failing)
        fails["raising_chunk_isolated"] = res.counts.get("error") != 3 or res.failed_chunks != (
            (1, "RuntimeError: worker lost"),
        )
        details["sweep_counts"] = res.counts
    else:
        fails["raising_chunk_isolated"] = True
    details["timeout"] = (
        "no wall-clock time-out exists: every flight ends by its simulated duration; a "
        "diverging flight ends by its crash criteria (the diverging case above)"
    )
    n = sum(fails.values())
    details["isolation_failures"] = n
    details["failed_checks"] = [k for k, v in fails.items() if v]
    return _Out(value=float(n), details=details)


# --- registry ----------------------------------------------------------------------------------

SCENARIOS: dict[ScenarioId, Callable[[bool, Context], _Out]] = {
    ScenarioId(i): f
    for i, f in enumerate(
        (
            _s1,
            _s2,
            _s3,
            _s4,
            _s5,
            _s6,
            _s7,
            _s8,
            _s9,
            _s10,
            _s11,
            _s12,
            _s13,
            _s14,
            _s15,
            _s16,
            _s17,
            _s18,
            _s19,
            _s20,
            _s21,
        ),
        start=1,
    )
}


def run_scenario(
    scenario: ScenarioId,
    *,
    quick: bool = False,
    context: Context | None = None,
    gates: dict[int, tuple[Gate, tuple[Gate, ...]]] | None = None,
) -> ScenarioResult:
    """Run one scenario and hold it to its gates.

    Args:
        scenario: which row of the table.
        quick: the CI form (fewer seeds, shorter flights).
        context: loaders and CLI for scenarios 17, 18, 20 and 21 (default: none; those
            checks then fail).
        gates: the gates (default :func:`load_gates`).
    """
    ctx = context if context is not None else Context()
    g = gates if gates is not None else load_gates()
    gate, also = g[int(scenario)]
    t0 = time.perf_counter()
    try:
        out = SCENARIOS[scenario](quick, ctx)
    except Exception as err:
        out = _Out(
            value=math.nan,
            details={"exception": f"{type(err).__name__}: {err}"},
            checks={"no_exception": False},
        )
    wall = time.perf_counter() - t0
    out.details.setdefault(gate.metric, out.value)
    res = ScenarioResult(
        scenario=scenario,
        title=TITLES[int(scenario)],
        metric=gate.metric,
        value=float(out.value),
        unit=gate.unit,
        gate=gate,
        also=also,
        passed=False,
        checks=out.checks,
        details=out.details,
        seeds=out.seeds,
        figure=out.figure,
        wall_s=wall,
    )
    passed = all(ok for _, _, ok in res.gate_results()) and all(out.checks.values())
    return replace(res, passed=passed)


def run_robustness(
    *,
    quick: bool = False,
    context: Context | None = None,
    only: Sequence[int] | None = None,
    on_done: Callable[[ScenarioResult], None] | None = None,
) -> RobustnessRun:
    """Run every scenario (or ``only`` those numbers) and return the run.

    ``on_done(result)`` is called after each scenario (for progress output).
    """
    gates = load_gates()
    t0 = time.perf_counter()
    results = []
    for sid in ScenarioId:
        if only is not None and int(sid) not in only:
            continue
        r = run_scenario(sid, quick=quick, context=context, gates=gates)
        results.append(r)
        if on_done is not None:
            on_done(r)
    return RobustnessRun(
        quick=quick,
        results=tuple(results),
        gates_version=gates_version(),
        wall_s=time.perf_counter() - t0,
    )
