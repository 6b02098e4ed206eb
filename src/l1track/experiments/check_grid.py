"""Does ``l1track check`` predict the flight? Its verdict against flown hovers on a grid.

For each adaptation gain Gamma_SI (theta in N, B_e = [0; 0; I/m]) and filter cut-off omega_f, the
configuration is checked (:func:`l1track.analysis.design_checks.check_configuration`) and flown:
a 20 s hover under motion-capture noise (``Noise.mocap()``) and a Circle at 2 rad/s, all in one
compiled batch. A flight *limit-cycles* when its rotor-limit share (``saturation_fraction``)
exceeds 5 % or, in the hover, its largest tilt exceeds 20 deg (the hover starts settled at its
set-point, so the whole flight counts as "after settling"; a Circle at 2 rad/s needs 22 deg of
tilt by itself, so only its rotor-limit share is judged).

Also here: a 2.6 kg vehicle whose roll/pitch response is slow (about 7 rad/s, damping 0.5,
plus delay), as identified on a real PX4 quadrotor (:func:`heavy_vehicle`).

Example:
    >>> from l1track.experiments.check_grid import config_for
    >>> round(config_for(100.0, 10.0).l1.adaptation_gain[0], 6)
    100.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from l1track.analysis.design_checks import check_configuration
from l1track.analysis.stability import Check
from l1track.control.config import (
    AdaptationUnits,
    AttitudeGains,
    ControllerConfig,
    ControllerKind,
    RateLoopGains,
)
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.options import Noise
from l1track.engine.simulate import FlightSpec
from l1track.experiments.runner import fly_many
from l1track.trajectories.library import Circle, Hover
from l1track.vehicle.params import GRAVITY_M_S2, Aerodynamics, Rotors, Vehicle, default_vehicle

__all__ = [
    "GAMMAS_SI",
    "OMEGAS_F",
    "GridRow",
    "config_for",
    "format_table",
    "heavy_controller",
    "heavy_vehicle",
    "heavy_wind_flights",
    "limit_cycles",
    "run_grid",
]

GAMMAS_SI = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 1.0e4)
OMEGAS_F = (2.5, 5.0, 10.0, 20.0, 40.0)
SATURATION_LIMIT = 0.05  # rotor-limit share above which a flight limit-cycles [-]
TILT_LIMIT_RAD = math.radians(20.0)  # hover tilt above which a flight limit-cycles [rad]
G = GRAVITY_M_S2


def config_for(
    gamma_si: float,
    omega_f: float,
    *,
    vehicle: Vehicle | None = None,
    base: ControllerConfig | None = None,
) -> ControllerConfig:
    """Adaptive controller with Gamma_SI and omega_f (``vehicle`` kept for the call signature)."""
    del vehicle  # Gamma is in SI: the same value for every vehicle
    c = base if base is not None else ControllerConfig()
    l1 = replace(
        c.l1,
        adaptation_gain=float(gamma_si),
        adaptation_gain_units=AdaptationUnits.SI,
        filter_cutoff_rad_s=float(omega_f),
    )
    return replace(c, kind=ControllerKind.ADAPTIVE, l1=l1)


def limit_cycles(saturation_fraction: float, max_tilt_rad: float | None = None) -> bool:
    """The written criterion: rotor-limit share > 5 % or (hover) tilt > 20 deg."""
    if saturation_fraction > SATURATION_LIMIT:
        return True
    return max_tilt_rad is not None and max_tilt_rad > TILT_LIMIT_RAD


@dataclass(frozen=True)
class GridRow:
    """One grid point.

    Attributes:
        gamma_si: adaptation gain, SI.
        omega_f: filter cut-off, rad/s.
        check_passed: the whole ``check`` verdict.
        failed: names of the failed checks.
        delay_margin_s: the ``attitude_lag_margin`` value, s.
        hover_saturation: rotor-limit share of the hover, -.
        hover_max_tilt_deg: largest tilt of the hover, deg.
        circle_saturation: rotor-limit share of Circle 2 rad/s, -.
        circle_rmse_m: its RMSE, m.
        hover_cycles: the hover limit-cycles (criterion above).
        circle_cycles: the circle limit-cycles.
    """

    gamma_si: float
    omega_f: float
    check_passed: bool
    failed: tuple[str, ...]
    delay_margin_s: float
    hover_saturation: float
    hover_max_tilt_deg: float
    circle_saturation: float
    circle_rmse_m: float
    hover_cycles: bool
    circle_cycles: bool


def run_grid(
    gammas_si: Sequence[float] = GAMMAS_SI,
    omegas_f: Sequence[float] = OMEGAS_F,
    *,
    vehicle: Vehicle | None = None,
    base: ControllerConfig | None = None,
    duration_s: float = 20.0,
    circle_rad_s: float | None = 2.0,
    seed: int = 0,
) -> list[GridRow]:
    """Check and fly every (Gamma_SI, omega_f); see the module docstring."""
    v = vehicle if vehicle is not None else default_vehicle()
    points = [(g, w) for g in gammas_si for w in omegas_f]
    configs = [config_for(g, w, vehicle=v, base=base) for g, w in points]
    specs = []
    for c in configs:
        specs.append(
            FlightSpec(
                Hover(),
                unsafe=True,  # a study of where the loop goes unstable
                vehicle=v,
                controller=c,
                duration_s=duration_s,
                noise=Noise.mocap(),
                seed=seed,
            )
        )
        if circle_rad_s is not None:
            specs.append(
                FlightSpec(
                    Circle(omega_rad_s=circle_rad_s),
                    unsafe=True,  # a study of where the loop goes unstable
                    vehicle=v,
                    controller=c,
                    duration_s=duration_s,
                    noise=Noise.mocap(),
                    seed=seed,
                )
            )
    results = fly_many(specs)
    per = 2 if circle_rad_s is not None else 1
    rows = []
    for i, ((g, w), c) in enumerate(zip(points, configs, strict=True)):
        report = check_configuration(v, c)
        hover = results[per * i]
        circ = results[per * i + 1] if circle_rad_s is not None else None
        rows.append(
            GridRow(
                gamma_si=g,
                omega_f=w,
                check_passed=report.passed,
                failed=tuple(r.name.value for r in report.failed()),
                delay_margin_s=report[Check.ATTITUDE_LAG_MARGIN].value,
                hover_saturation=hover.saturation_fraction,
                hover_max_tilt_deg=math.degrees(hover.max_tilt_rad),
                circle_saturation=circ.saturation_fraction if circ is not None else math.nan,
                circle_rmse_m=circ.rmse_m if circ is not None else math.nan,
                hover_cycles=hover.crashed
                or limit_cycles(hover.saturation_fraction, hover.max_tilt_rad),
                circle_cycles=circ is not None
                and (circ.crashed or limit_cycles(circ.saturation_fraction)),
            )
        )
    return rows


def heavy_vehicle() -> Vehicle:
    """A 2.6 kg quadrotor with a slow roll/pitch response (about 7 rad/s, damping 0.5, ~0.1 s).

    Modelled on a PX4 quadrotor whose attitude response was identified from flight logs (roll/
    pitch second order near 7.3 rad/s, damping 0.5, or a 62 ms lag plus about 100 ms delay):
    slow motors (90 ms) and, with :func:`heavy_controller`, soft attitude and rate gains; the
    flown identification gives 7.0 rad/s, damping 0.49, 110 ms delay (``docs/checks.md``).
    Drag scaled from the default vehicle by frontal area (mass^(2/3)).
    """
    d = default_vehicle()
    scale = 2.6 ** (2.0 / 3.0)
    return replace(
        d,
        mass_kg=2.6,
        inertia_kg_m2=(0.035, 0.035, 0.06),
        rotors=Rotors(
            arm_length_m=0.25,
            thrust_coeff_n_per_rad2_s2=2.6e-5,
            torque_to_thrust_m=0.016,
            motor_time_constant_s=0.09,
            speed_min_rad_s=60.0,
            speed_max_rad_s=664.5,
        ),
        aero=Aerodynamics(
            rotor_drag_n_s_per_m=tuple(scale * a for a in d.aero.rotor_drag_n_s_per_m),
            quadratic_drag_n_s2_per_m2=scale * d.aero.quadratic_drag_n_s2_per_m2,
        ),
    )


def heavy_controller(base: ControllerConfig | None = None) -> ControllerConfig:
    """Soft attitude and rate gains for :func:`heavy_vehicle` (see there)."""
    c = base if base is not None else ControllerConfig()
    return replace(
        c,
        attitude=AttitudeGains(K_R=(1.5, 1.5, 6.0)),
        rate_loop=RateLoopGains(kp=(7.0, 7.0, 4.0), ki=(3.0, 3.0, 1.0), kd=(0.05, 0.05, 0.0)),
    )


def heavy_wind_flights(
    controller: ControllerConfig, *, wind_m_s: float = 8.0, seed: int = 0
) -> tuple[FlightSpec, FlightSpec]:
    """A hover and a Circle 1 rad/s in a steady ``wind_m_s`` [m/s] along x on the heavy vehicle."""
    v = heavy_vehicle()
    wind = Disturbances.constant(wind_m_s=(wind_m_s, 0.0, 0.0))
    kw = {"vehicle": v, "controller": controller, "noise": Noise.mocap(), "seed": seed}
    return (
        FlightSpec(Hover(), disturbances=wind, **kw),  # type: ignore[arg-type]
        FlightSpec(Circle(omega_rad_s=1.0), disturbances=wind, **kw),  # type: ignore[arg-type]
    )


def format_table(rows: Sequence[GridRow]) -> str:
    """Markdown table of :func:`run_grid` rows (verdict, margin, hover and circle metrics)."""
    lines = [
        "| Gamma_SI | omega_f [rad/s] | check | delay margin [ms] | hover rotor-limit [%] "
        "| hover max tilt [deg] | circle rotor-limit [%] | circle RMSE [m] | flight |",
        "|---:|---:|:---|---:|---:|---:|---:|---:|:---|",
    ]
    for r in rows:
        verdict = "PASS" if r.check_passed else "FAIL " + ", ".join(r.failed)
        flight = "limit cycle" if (r.hover_cycles or r.circle_cycles) else "clean"
        lines.append(
            f"| {r.gamma_si:g} | {r.omega_f:g} | {verdict} | {1e3 * r.delay_margin_s:.0f} "
            f"| {100 * r.hover_saturation:.1f} | {r.hover_max_tilt_deg:.1f} "
            f"| {100 * r.circle_saturation:.1f} | {r.circle_rmse_m:.3f} | {flight} |"
        )
    return "\n".join(lines)
