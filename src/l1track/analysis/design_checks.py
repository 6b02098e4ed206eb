"""Stability checks of a whole configuration (vehicle + controller), as ``l1track check`` runs.

:func:`check_configuration` resolves the configuration to SI (:func:`axis_loop_from_config` and
the one resolve-to-SI step, :func:`l1track.control.resolve.resolve_controller`) and runs the SI
checks of :mod:`l1track.analysis.stability` and :mod:`l1track.analysis.lag_loop`.

Example:
    >>> from l1track.analysis.design_checks import check_configuration
    >>> from l1track.control.config import ControllerConfig
    >>> from l1track.vehicle.params import default_vehicle
    >>> check_configuration(default_vehicle(), ControllerConfig()).passed
    True
"""

from __future__ import annotations

import functools
from types import MappingProxyType

from l1track.analysis.lag_loop import AxisLoop, DerivedLag, IdentifiedLag
from l1track.analysis.stability import (
    Check,
    StabilityReport,
    check_a_ref_hurwitz,
    check_attitude_gain,
    check_attitude_lag_margin,
    check_design,
    check_force_authority,
    wind_force_n,
)
from l1track.control.config import ControllerConfig
from l1track.control.resolve import ResolvedController, resolve_controller
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = [
    "DRAG_CLASS_FACTOR",
    "LATENCY_BUDGET_S",
    "WIND_SPEED_M_S",
    "axis_loop_from_config",
    "check_configuration",
    "derived_lag",
    "require_flyable",
    "require_theorem1",
]

THEOREM1 = (Check.A_REF_HURWITZ, Check.ATTITUDE_GAIN_PD)

LATENCY_BUDGET_S = 0.020
"""Measurement latency the hover loop must tolerate, s: a motion-capture system's own latency
(a few ms at 100-360 Hz) plus the ground-station radio link (docs/checks.md)."""

WIND_SPEED_M_S = 10.0
"""Steady wind whose drag the integrator and the c0 bound must be able to hold, m/s."""

DRAG_CLASS_FACTOR = 2.0
"""The L1-norm condition's uncertainty class: drag up to this multiple of the configured
vehicle's, capped by the projection box (docs/decisions.md D13)."""


def _resolved(vehicle: Vehicle, controller: ControllerConfig) -> ResolvedController:
    return resolve_controller(controller, vehicle, with_l1_matrices=False)


def derived_lag(vehicle: Vehicle, controller: ControllerConfig) -> DerivedLag:
    """The pitch axis's attitude/rate/motor path from the vehicle and the configured gains."""
    K_R = controller.attitude.K_R
    rl = controller.rate_loop
    a = vehicle.aero
    return DerivedLag(
        attitude_gain_rad_s=0.5 * (K_R[0] + K_R[2]),  # (tr(K_R) - K_R[1]) / 2, pitch
        rate_kp=rl.kp[1],
        rate_ki=rl.ki[1],
        rate_kd=rl.kd[1],
        inertia_kg_m2=vehicle.inertia_kg_m2[1],
        motor_time_constant_s=vehicle.rotors.motor_time_constant_s,
        angular_damping_n_m_s=vehicle.drag_equivalents().angular_damping_n_m_s[1],
        offset_coupling_n_s=a.offset_coupling_n_s,
        flex_coupling_n_s=a.flex_coupling_n_s,
        control_effectiveness=vehicle.control_effectiveness,
        rate_loop_hz=controller.rates.rate_loop_hz,
    )


def axis_loop_from_config(
    vehicle: Vehicle,
    controller: ControllerConfig,
    *,
    attitude_model: IdentifiedLag | None = None,
) -> AxisLoop:
    """The x-axis hover loop of this configuration in SI (Gamma_SI of c0, gains in N/m ...).

    Args:
        vehicle: the plant.
        controller: the configuration (units resolved with today's pack helpers).
        attitude_model: an identified force lag to use instead of the derived one.
    """
    rc = _resolved(vehicle, controller)
    m, KP, KI, KD = rc.model_mass_kg, rc.K_P, rc.K_I, rc.K_D
    l1 = controller.l1
    return AxisLoop(
        mass_kg=vehicle.mass_kg,
        model_mass_kg=m,
        K_P=KP[0],
        K_I=KI[0],
        K_D=KD[0],
        gamma_si=float(rc.adaptation_gain[0]),
        omega_f=l1.filter_cutoff_rad_s,
        predictor_gain=l1.predictor_gain,
        lyapunov_weight=l1.lyapunov_weight,
        linear_drag_n_s_per_m=vehicle.drag_equivalents().linear_n_s_per_m[0],
        lag=attitude_model if attitude_model is not None else derived_lag(vehicle, controller),
        control_hz=controller.rates.control_hz,
        physics_hz=controller.rates.physics_hz,
        substeps=l1.substeps,
    )


def check_configuration(
    vehicle: Vehicle,
    controller: ControllerConfig,
    *,
    latency_budget_s: float = LATENCY_BUDGET_S,
    wind_speed_m_s: float = WIND_SPEED_M_S,
    attitude_model: IdentifiedLag | None = None,
) -> StabilityReport:
    """Theorem 1, predictor, sampling, L1-norm, attitude-lag and force-authority checks.

    The L1-norm condition bounds the plant's drag by an uncertainty class: up to
    ``DRAG_CLASS_FACTOR`` times the configured vehicle's drag (rotor drag, largest axis, and
    c_q), capped by the upper projection bounds of c_l and c_q, over
    ``controller.l1.speed_range_m_s``. The projection box itself is an estimator constraint (it
    also leaves room for the attitude-lag force, which is not drag), not the plant's uncertainty
    (``docs/decisions.md`` D13).

    Args:
        vehicle: the plant.
        controller: the configuration.
        latency_budget_s: measurement latency the hover loop must tolerate, s.
        wind_speed_m_s: the wind whose drag the force authorities are compared with, m/s.
        attitude_model: an identified force lag instead of the one derived from the gains.
    """
    rc = _resolved(vehicle, controller)
    m, KP, KI, KD = rc.model_mass_kg, rc.K_P, rc.K_I, rc.K_D
    l1 = controller.l1
    hi = rc.theta_upper
    drag = vehicle.drag_equivalents()  # A, c_q, D at hover, per-hub terms included
    c_l_class = min(max(float(hi[3]), 0.0), DRAG_CLASS_FACTOR * max(drag.linear_n_s_per_m))
    c_q_class = min(max(float(hi[4]), 0.0), DRAG_CLASS_FACTOR * drag.quadratic_n_s2_per_m2)
    base = check_design(
        mass_kg=m,
        K_P=KP,
        K_I=KI,
        K_D=KD,
        K_R=controller.attitude.K_R,
        predictor_gain=l1.predictor_gain,
        Q=l1.lyapunov_weight,
        omega_f=l1.filter_cutoff_rad_s,
        Ts=rc.period_s,
        c_l_max=c_l_class,
        c_q_max=c_q_class,
        speed_max=l1.speed_range_m_s,
    )
    loop = axis_loop_from_config(vehicle, controller, attitude_model=attitude_model)
    wind = wind_force_n(
        wind_speed_m_s,
        linear_drag_n_s_per_m=max(drag.linear_n_s_per_m[:2]),
        quadratic_drag_n_s2_per_m2=drag.quadratic_n_s2_per_m2,
    )
    integ = min(k * x for k, x in zip(KI[:2], rc.integrator_limit_m_s[:2], strict=True))
    c0 = float(min(hi[0], hi[1]))
    extra = (
        check_attitude_lag_margin(loop, latency_budget_s=latency_budget_s),
        check_force_authority(
            Check.INTEGRATOR_FORCE_AUTHORITY,
            integ,
            wind_force=wind,
            wind_speed_m_s=wind_speed_m_s,
            what="integrator authority (integrator_authority m g)",
            advisory=True,
        ),
        check_force_authority(
            Check.ADAPTATION_FORCE_AUTHORITY,
            c0,
            wind_force=wind,
            wind_speed_m_s=wind_speed_m_s,
            what="adaptation authority (c0 projection bound)",
            advisory=True,
        ),
    )
    parameters = {
        **dict(base.parameters),
        "gamma_si_c0": loop.gamma_si,
        "latency_budget_s": latency_budget_s,
        "wind_speed_m_s": wind_speed_m_s,
        "wind_force_n": wind,
    }
    return StabilityReport(checks=base.checks + extra, parameters=MappingProxyType(parameters))


def require_theorem1(vehicle: Vehicle, controller: ControllerConfig) -> None:
    """Refuse gains for which Theorem 1 does not apply, naming the gains and the condition.

    Raises:
        ConfigError: A_ref not Hurwitz, or tr(K_R) I - K_R not positive definite.
    """
    rc = _resolved(vehicle, controller)
    m, KP, KI, KD = rc.model_mass_kg, rc.K_P, rc.K_I, rc.K_D
    hurwitz = check_a_ref_hurwitz(m, KI, KP, KD)
    attitude = check_attitude_gain(controller.attitude.K_R)
    problems = []
    b = controller.baseline
    if not hurwitz.passed:
        r = hurwitz
        problems.append(
            FieldProblem(
                "controller.baseline",
                f"K_P={b.K_P}, K_I={b.K_I}, K_D={b.K_D} ({b.units.value})",
                f"A_ref is not Hurwitz (max Re eig = {r.value:.4g} 1/s; Theorem 1): {r.detail}",
            )
        )
    if not attitude.passed:
        r = attitude
        problems.append(
            FieldProblem(
                "controller.attitude.K_R",
                controller.attitude.K_R,
                f"tr(K_R) I - K_R is not positive definite (min eig = {r.value:.4g}; Theorem 1)",
            )
        )
    if problems:
        raise ConfigError(problems)


@functools.lru_cache(maxsize=256)
def _flyable_problems(vehicle: Vehicle, controller: ControllerConfig) -> tuple[FieldProblem, ...]:
    try:
        require_theorem1(vehicle, controller)
    except ConfigError as err:
        return err.problems
    if controller.kind.value != "adaptive":
        return ()
    report = check_configuration(vehicle, controller)
    if report.passed:
        return ()
    names = ", ".join(c.name.value for c in report.failed())
    return (
        FieldProblem(
            "controller.l1",
            names,
            "the adaptive design fails these stability checks (l1track check shows them); "
            "pass unsafe=True (--unsafe) to fly it anyway",
        ),
    )


def require_flyable(vehicle: Vehicle, controller: ControllerConfig) -> None:
    """What ``simulate`` and ``l1track fly`` refuse without ``unsafe``: Theorem 1 always, and
    for the adaptive controller every design check of :func:`check_configuration`.

    Cached per (vehicle, controller), so a batch of many seeds checks once.

    Raises:
        ConfigError: naming the gains and the failed conditions.
    """
    problems = _flyable_problems(vehicle, controller)
    if problems:
        raise ConfigError(list(problems))
