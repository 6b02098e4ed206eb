"""RotorPy's SE3Control (stock gains) against l1track's Baseline and Adaptive, in RotorPy's plant.

Every flight is RotorPy's ``Multirotor`` with its aerodynamics on, ``cmd_motor_speeds``, at the
same ``sim_rate`` (500 Hz, so l1track's 500 Hz rate loop runs once per step), from the same start
(on the reference, level, rotors at hover). l1track's controllers run the paper's Table I gains
on the vehicle's RotorPy parameters (converted by
:func:`~l1track.interop.rotorpy.vehicle_from_quad_params`). With ``tuned=True`` they also fly
:func:`tuned_config`, a documented faster per-vehicle setting (columns Baseline-fast and
Adaptive-fast; ``examples/hummingbird_fast.toml`` is the same setting as a file). Conditions:

- ``calm``: no wind;
- ``wind3``: RotorPy's ``ConstantWind`` 3 m/s along world x;
- ``mass+30``: the plant's mass +30 %, unknown to every controller (each keeps the nominal
  ``quad_params``).

RotorPy's Dryden turbulence needs PyTorch (``rotorpy.wind.dryden_utils`` imports it); without it
the turbulence rows are left out and the table says so. No noise is on, so one flight per row.

Example:
    >>> from l1track.interop.compare_rotorpy import grid
    >>> [c.label for c in grid(quick=True)][:2]
    ['hummingbird hover calm', 'hummingbird hover wind3']
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from l1track.control.config import (
    AttitudeGains,
    BaselineGains,
    ControllerConfig,
    ControllerKind,
    L1Params,
    RateLoopGains,
)
from l1track.interop import rotorpy as rp
from l1track.trajectories.library import Circle, Eight, Hover
from l1track.validation import ConfigError, FieldProblem

__all__ = [
    "CONDITIONS",
    "TUNED_VEHICLES",
    "Case",
    "CaseResult",
    "ParityRow",
    "grid",
    "markdown_table",
    "parity_row",
    "parity_table",
    "run_case",
    "tuned_config",
]

CONDITIONS: tuple[str, ...] = ("calm", "wind3", "mass+30")
SIM_RATE_HZ = 500.0
TUNED_VEHICLES: tuple[str, ...] = ("hummingbird",)


def tuned_config(vehicle: str, kind: ControllerKind) -> ControllerConfig:
    """The documented faster per-vehicle setting of the comparison (``--tuned``).

    Hummingbird (0.5 kg, thrust-to-weight 10, 5 ms motors): PID placed at
    (s + 1)(s^2 + 2 0.9 4 s + 4^2) in acceleration units (weight-normalised K_P 2.37,
    K_I 1.63, K_D 0.836; the paper's Table I gains are about 1.9 rad/s), attitude gains
    K_R = (10, 10, 6) rad/s with the planned-rate feed-forward omega_p of (13) on (without it
    the faster PID loses Circle 4: 1.37 m in l1track's plant), rate loop kp = (60, 60, 20) 1/s,
    ki = (30, 30, 5) 1/s^2, and L1 with Gamma 1000 mass-normalised (Gamma_SI 250; the
    linear lag check's critical Gamma_SI is 1251 with these gains), omega_f 10 rad/s.
    ``l1track check`` passes it (``examples/hummingbird_fast.toml``: the same setting with the
    vehicle; delay margin 45 ms).

    Args:
        vehicle: a name in :data:`TUNED_VEHICLES`.
        kind: Baseline or Adaptive.

    Raises:
        ConfigError: no tuned setting for ``vehicle``.

    Example:
        >>> from l1track.control.config import ControllerKind
        >>> tuned_config("hummingbird", ControllerKind.ADAPTIVE).attitude.K_R
        (10.0, 10.0, 6.0)
    """
    if vehicle not in TUNED_VEHICLES:
        raise ConfigError(
            FieldProblem("vehicle", vehicle, f"tuned setting exists for {list(TUNED_VEHICLES)}")
        )
    return ControllerConfig(
        kind=kind,
        baseline=BaselineGains(K_P=(2.37,) * 3, K_I=(1.63,) * 3, K_D=(0.836,) * 3),
        attitude=AttitudeGains(K_R=(10.0, 10.0, 6.0), use_planned_rate=True),
        rate_loop=RateLoopGains(kp=(60.0, 60.0, 20.0), ki=(30.0, 30.0, 5.0), kd=(0.15, 0.15, 0.0)),
        l1=L1Params(adaptation_gain=1000.0, filter_cutoff_rad_s=10.0),
    )


@dataclass(frozen=True, kw_only=True)
class Case:
    """One row: vehicle, trajectory ('hover', 'circle-W', 'eight-W' with W in rad/s), condition.

    Attributes:
        duration_s: flight length [s]; the RMSE window is the last ``duration_s - steady_s``.
    """

    vehicle: str
    trajectory: str
    condition: str
    duration_s: float

    @property
    def label(self) -> str:
        """'vehicle trajectory condition'."""
        return f"{self.vehicle} {self.trajectory} {self.condition}"


@dataclass(frozen=True, kw_only=True)
class CaseResult:
    """RMSE [m] of each controller on one case (None: the flight did not complete)."""

    case: Case
    rmse_m: dict[str, float | None]

    def ratio(self, name: str) -> float | None:
        """RMSE of ``name`` over SE3's (None when either is missing)."""
        a, b = self.rmse_m.get(name), self.rmse_m.get("se3")
        return None if a is None or b is None or b <= 0.0 else a / b


def _trajectory(name: str) -> Any:
    if name == "hover":
        return Hover()
    kind, w = name.split("-")
    omega = float(w)
    if kind == "circle":
        return Circle(omega_rad_s=omega, hover_s=0.5, ramp_s=1.5)
    return Eight(omega_rad_s=omega, hover_s=0.5, ramp_s=1.5)


def grid(
    *, quick: bool = False, full: bool = False, vehicles: tuple[str, ...] = ("hummingbird",)
) -> list[Case]:
    """The cases.

    Default: hover and Circle 1-4 in every condition, 8 s flights (RotorPy runs about 150-250
    steps/s at 500 Hz, so about 20 min for the Hummingbird). ``full`` adds Eight 1-2 and flies
    10 s; ``quick`` is hover and Circle 2, calm and wind, 3 s (for CI).
    """
    trajs: tuple[str, ...] = ("hover", "circle-1", "circle-2", "circle-3", "circle-4")
    conds: tuple[str, ...] = CONDITIONS
    dur = 8.0
    if quick:
        trajs, conds, dur = ("hover", "circle-2"), ("calm", "wind3"), 3.0
    elif full:
        trajs, dur = (*trajs, "eight-1", "eight-2"), 10.0
    return [
        Case(vehicle=v, trajectory=t, condition=c, duration_s=dur)
        for v in vehicles
        for t in trajs
        for c in conds
    ]


def run_case(
    case: Case,
    *,
    sim_rate: float = SIM_RATE_HZ,
    tuned: bool = False,
    only: tuple[str, ...] | None = None,
) -> CaseResult:
    """Fly SE3, Baseline and Adaptive on one case in RotorPy's plant.

    Args:
        case: the row.
        sim_rate: RotorPy's step rate [Hz].
        tuned: also fly :func:`tuned_config` ('baseline_fast', 'adaptive_fast').
        only: fly just these controller names (None: all of the above).
    """
    from rotorpy.controllers.quadrotor_control import SE3Control

    nominal = rp.load_quad_params(case.vehicle)
    plant = dict(nominal)
    if case.condition == "mass+30":
        plant["mass"] = 1.3 * nominal["mass"]
    wind_model = "constant" if case.condition == "wind3" else "none"
    traj = _trajectory(case.trajectory)
    steady = float(getattr(traj, "steady_start_s", 0.0))
    window = (min(steady + 1.0, case.duration_s), case.duration_s)
    controllers: dict[str, Any] = {
        "se3": SE3Control(nominal),
        "baseline": rp.L1TrackControl(nominal, ControllerConfig(), sim_rate=sim_rate),
        "adaptive": rp.L1TrackControl(
            nominal, ControllerConfig(kind=ControllerKind.ADAPTIVE), sim_rate=sim_rate
        ),
    }
    if tuned:
        for name, kind in (
            ("baseline_fast", ControllerKind.BASELINE),
            ("adaptive_fast", ControllerKind.ADAPTIVE),
        ):
            controllers[name] = rp.L1TrackControl(
                nominal, tuned_config(case.vehicle, kind), sim_rate=sim_rate
            )
    out: dict[str, float | None] = {}
    for name, ctrl in controllers.items():
        if only is not None and name not in only:
            continue
        f = rp.fly_rotorpy(
            traj,
            quad_params=plant,
            controller=ctrl,
            duration_s=case.duration_s,
            sim_rate=sim_rate,
            wind=rp.make_wind(wind_model, (3.0, 0.0, 0.0)),
            window_s=window,
        )
        out[name] = f.summary["rmse_m"]
    return CaseResult(case=case, rmse_m=out)


def turbulence_available() -> bool:
    """RotorPy's Dryden model imports PyTorch; True when it loads."""
    try:
        importlib.import_module("rotorpy.wind.dryden_winds")
    except ImportError:
        return False
    return True


def _fmt(x: float | None, digits: int = 4) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def geometric_mean(values: list[float]) -> float | None:
    """Geometric mean of positive values (None if empty)."""
    v = [x for x in values if x is not None and x > 0.0]
    return math.exp(float(np.mean(np.log(v)))) if v else None


_COLUMNS: tuple[tuple[str, str], ...] = (
    ("baseline", "Baseline"),
    ("adaptive", "Adaptive"),
    ("baseline_fast", "Baseline-fast"),
    ("adaptive_fast", "Adaptive-fast"),
)


def markdown_table(results: list[CaseResult]) -> str:
    """The table: RMSE [m] per controller and the ratio to SE3 per row, geometric means last.

    Columns Baseline-fast and Adaptive-fast appear when some row has them (``tuned``).
    """
    cols = [(k, t) for k, t in _COLUMNS if any(k in r.rmse_m for r in results)]
    head = "| vehicle | trajectory | condition | SE3 RMSE [m] |"
    for _, t in cols:
        head += f" {t} [m] | {t}/SE3 |"
    head += " Adaptive/Baseline |"
    lines = [head, "|" + "---|" * (5 + 2 * len(cols))]
    for r in results:
        c = r.case
        a, b = r.rmse_m.get("adaptive"), r.rmse_m.get("baseline")
        ab = None if a is None or b is None or b <= 0 else a / b
        row = f"| {c.vehicle} | {c.trajectory} | {c.condition} | {_fmt(r.rmse_m.get('se3'))} |"
        for k, _ in cols:
            row += f" {_fmt(r.rmse_m.get(k))} | {_fmt(r.ratio(k), 2)} |"
        lines.append(row + f" {_fmt(ab, 2)} |")
    last = "| geometric mean | | | |"
    for k, _ in cols:
        g = geometric_mean([x for r in results if (x := r.ratio(k)) is not None])
        last += f" | {_fmt(g, 2)} |"
    lines.append(last + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True, kw_only=True)
class ParityRow:
    """One flight in both plants: RMSE [m] in RotorPy's ``Multirotor`` and in l1track's plant.

    Attributes:
        omega_rad_s: Circle angular rate [rad/s]; controller: 'baseline' or 'adaptive'.
        rotorpy_rmse_m, l1track_rmse_m: RMSE over ``window_s`` [m].
    """

    omega_rad_s: float
    controller: str
    rotorpy_rmse_m: float
    l1track_rmse_m: float
    window_s: tuple[float, float]

    @property
    def ratio(self) -> float:
        """l1track's RMSE over RotorPy's."""
        return self.l1track_rmse_m / self.rotorpy_rmse_m


def parity_row(
    omega_rad_s: float,
    controller: str,
    *,
    vehicle: str = "hummingbird",
    duration_s: float = 8.0,
    sim_rate: float = SIM_RATE_HZ,
    hub_aero: bool = True,
    hub_damping: bool = False,
) -> ParityRow:
    """The same controller and Circle flight in RotorPy's plant and in l1track's.

    RotorPy's side is :func:`run_case`'s calm flight (``cmd_motor_speeds`` at ``sim_rate``).
    l1track's side is :func:`~l1track.engine.simulate.simulate` of the RotorPy parameter file
    converted by :func:`~l1track.interop.rotorpy.vehicle_from_quad_params` (``hub_aero``: the
    per-hub model; ``hub_damping``: the older constant approximation), same trajectory,
    start and RMSE window, l1track's default rates (1 kHz physics, 500 Hz rate loop).
    """
    from l1track.engine.simulate import simulate

    if controller not in ("baseline", "adaptive"):
        raise ConfigError(
            FieldProblem("controller", controller, "must be 'baseline' or 'adaptive'")
        )
    cfg = (
        ControllerConfig()
        if controller == "baseline"
        else ControllerConfig(kind=ControllerKind.ADAPTIVE)
    )
    qp = rp.load_quad_params(vehicle)
    traj = _trajectory(f"circle-{omega_rad_s:g}")
    steady = float(getattr(traj, "steady_start_s", 0.0))
    window = (min(steady + 1.0, duration_s), duration_s)
    f = rp.fly_rotorpy(
        traj,
        quad_params=dict(qp),
        controller=rp.L1TrackControl(qp, cfg, sim_rate=sim_rate),
        duration_s=duration_s,
        sim_rate=sim_rate,
        wind=rp.make_wind("none", (3.0, 0.0, 0.0)),
        window_s=window,
    )
    veh = rp.vehicle_from_quad_params(qp, vehicle, hub_aero=hub_aero, hub_damping=hub_damping)
    res = simulate(traj, vehicle=veh, controller=cfg, duration_s=duration_s, rmse_window_s=window)
    return ParityRow(
        omega_rad_s=float(omega_rad_s),
        controller=controller,
        rotorpy_rmse_m=float(f.summary["rmse_m"]),
        l1track_rmse_m=float(res.rmse_m),
        window_s=window,
    )


def parity_table(rows: list[ParityRow]) -> str:
    """Markdown: RMSE [m] in each plant and l1track's over RotorPy's, per row."""
    lines = [
        "| Circle | controller | RotorPy plant [m] | l1track plant [m] | l1track/RotorPy |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.omega_rad_s:g} rad/s | {r.controller} | {r.rotorpy_rmse_m:.4f} "
            f"| {r.l1track_rmse_m:.4f} | {r.ratio:.3f} |"
        )
    return "\n".join(lines) + "\n"
