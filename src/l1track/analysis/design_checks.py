"""Stability checks of a whole configuration (vehicle + controller), as ``l1track check`` runs.

Example:
    >>> from l1track.analysis.design_checks import check_configuration
    >>> from l1track.control.config import ControllerConfig
    >>> from l1track.vehicle.params import default_vehicle
    >>> check_configuration(default_vehicle(), ControllerConfig()).passed
    True
"""

from __future__ import annotations

import functools

from l1track.analysis.stability import Check, StabilityReport, check_design
from l1track.control.config import ControllerConfig
from l1track.control.resolve import resolve_controller
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = ["check_configuration", "require_flyable", "require_theorem1"]

THEOREM1 = (Check.A_REF_HURWITZ, Check.ATTITUDE_GAIN_PD)


def check_configuration(vehicle: Vehicle, controller: ControllerConfig) -> StabilityReport:
    """Theorem 1, predictor, sampling and L1-norm checks for this vehicle and tuning.

    The L1-norm condition bounds the plant's drag by the upper projection bounds of c_l and
    c_q (physical drag is c_l, c_q >= 0; a negative lower bound only leaves the estimator room
    for the attitude-lag force, which is not drag) over ``controller.l1.speed_range_m_s``.
    """
    rc = resolve_controller(controller, vehicle, with_l1_matrices=False)
    l1 = controller.l1
    hi = rc.theta_upper
    return check_design(
        mass_kg=rc.model_mass_kg,
        K_P=rc.K_P,
        K_I=rc.K_I,
        K_D=rc.K_D,
        K_R=controller.attitude.K_R,
        predictor_gain=l1.predictor_gain,
        Q=l1.lyapunov_weight,
        omega_f=l1.filter_cutoff_rad_s,
        Ts=rc.period_s,
        c_l_max=max(float(hi[3]), 0.0),
        c_q_max=max(float(hi[4]), 0.0),
        speed_max=l1.speed_range_m_s,
    )


def require_theorem1(vehicle: Vehicle, controller: ControllerConfig) -> None:
    """Refuse gains for which Theorem 1 does not apply, naming the gains and the condition.

    Raises:
        ConfigError: A_ref not Hurwitz, or tr(K_R) I - K_R not positive definite.
    """
    report = check_configuration(vehicle, controller)
    problems = []
    b = controller.baseline
    if not report[Check.A_REF_HURWITZ].passed:
        r = report[Check.A_REF_HURWITZ]
        problems.append(
            FieldProblem(
                "controller.baseline",
                f"K_P={b.K_P}, K_I={b.K_I}, K_D={b.K_D} ({b.units.value})",
                f"A_ref is not Hurwitz (max Re eig = {r.value:.4g} 1/s; Theorem 1): {r.detail}",
            )
        )
    if not report[Check.ATTITUDE_GAIN_PD].passed:
        r = report[Check.ATTITUDE_GAIN_PD]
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
