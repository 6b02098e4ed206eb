"""The one resolve-to-SI step: (controller config, model vehicle) -> SI parameters.

Users write gains in the reading they choose (weight-normalised or SI PID gains, an
adaptation gain and projection bounds each in their own unit). :func:`resolve_controller`
turns a :class:`~l1track.control.config.ControllerConfig` and the controller's *model* of the
vehicle into SI numbers once: PID gains, integrator clamp, Gamma, projection bounds, the model
mass, the filter pole, the rotor limits and allocation of the model, and the exact
discretisation of the L1 law. The engine's pack, the stepwise controller, the design checks,
the tuning and the CLI all take their numbers from it.

Example:
    >>> from l1track.control.config import ControllerConfig, ControllerKind
    >>> from l1track.control.resolve import resolve_controller
    >>> from l1track.vehicle.params import default_vehicle
    >>> rc = resolve_controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), default_vehicle())
    >>> [round(k, 4) for k in rc.K_P]
    [3.6984, 3.6984, 3.6984]
    >>> rc.vector().shape == (CONTROLLER.size,)
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from l1track.control.config import AdaptationUnits, ControllerConfig, ControllerKind, GainUnits
from l1track.control.l1_design import discretize_predictor, lyapunov_P, reference_model
from l1track.control.step import (
    CONTROLLER,
    MODE_ADAPTIVE,
    MODE_BASELINE,
    MODE_COMPENSATIVE,
)
from l1track.vehicle.geometry import allocation_matrix
from l1track.vehicle.params import GRAVITY_M_S2, Vehicle

__all__ = ["CONTROLLER", "ResolvedController", "resolve_controller"]

_MODE = {
    ControllerKind.BASELINE: MODE_BASELINE,
    ControllerKind.ADAPTIVE: MODE_ADAPTIVE,
    ControllerKind.COMPENSATIVE: MODE_COMPENSATIVE,
}

Vec3 = tuple[float, float, float]
Vec5 = tuple[float, float, float, float, float]


@dataclass(frozen=True)
class L1Matrices:
    """Exact discretisation of the L1 law at the sub-step period (see ``control/l1.py``)."""

    Phi: np.ndarray  # (9, 9)
    G_Be: np.ndarray  # (9, 3)
    G_Bref: np.ndarray  # (9, 9)
    G_L: np.ndarray  # (9, 9)
    BeT_P: np.ndarray  # (3, 9)


@dataclass(frozen=True)
class ResolvedController:
    """A controller configuration resolved to SI for one model vehicle.

    Attributes:
        config: the configuration it came from.
        model: the controller's model of the vehicle.
        model_mass_kg: m used by the controller [kg] (``config.model_mass_kg`` or the model's).
        gravity_m_s2: g [m/s^2].
        period_s: controller period Ts [s]; rate_period_s: rate-loop period [s].
        K_P, K_I, K_D: PID gains [N/m, N/(m s), N s/m].
        integrator_limit_m_s: |x_i| clamp per axis [m s] (``integrator_authority`` m g / K_I).
        adaptation_gain: Gamma in SI (theta in N, N s/m, N s^2/m^2; B_e = [0; 0; I/m]).
        mass_error: (Gamma_m in SI, lower, upper bound [kg]) of the optional mass-error term.
        theta_lower, theta_upper: projection bounds in SI.
        filter_pole: exp(-omega_f Ts / substeps).
        thrust_min_n, thrust_max_n: collective thrust limits of the model [N].
        l1: discretised L1 matrices (None unless the kind is adaptive).
    """

    config: ControllerConfig
    model: Vehicle
    model_mass_kg: float
    gravity_m_s2: float
    period_s: float
    rate_period_s: float
    K_P: Vec3
    K_I: Vec3
    K_D: Vec3
    integrator_limit_m_s: Vec3
    adaptation_gain: np.ndarray
    mass_error: Vec3
    theta_lower: np.ndarray
    theta_upper: np.ndarray
    filter_pole: float
    thrust_min_n: float
    thrust_max_n: float
    l1: L1Matrices | None

    @property
    def weight_n(self) -> float:
        """m g of the controller's model [N]."""
        return self.model_mass_kg * self.gravity_m_s2

    def vector(self) -> np.ndarray:
        """The controller parameter vector ``cp`` (:data:`CONTROLLER` layout)."""
        c = self.config
        r = self.model.rotors
        values: dict[str, object] = {
            "mode": _MODE[c.kind],
            "model_mass_kg": self.model_mass_kg,
            "gravity_m_s2": self.gravity_m_s2,
            "period_s": self.period_s,
            "rate_period_s": self.rate_period_s,
            "K_P": self.K_P,
            "K_I": self.K_I,
            "K_D": self.K_D,
            "integrator_limit_m_s": self.integrator_limit_m_s,
            "K_R": c.attitude.K_R,
            "use_planned_rate": 1.0 if c.attitude.use_planned_rate else 0.0,
            "tilt_max_rad": c.limits.tilt_max_rad,
            "thrust_min_n": self.thrust_min_n,
            "thrust_max_n": self.thrust_max_n,
            "rate_kp": c.rate_loop.kp,
            "rate_ki": c.rate_loop.ki,
            "rate_kd": c.rate_loop.kd,
            "rate_integrator_limit_rad": c.rate_loop.integrator_limit_rad,
            "inertia_kg_m2": self.model.inertia_kg_m2,
            "ff_linear_n_s_per_m": c.feedforward.linear_n_s_per_m,
            "ff_quadratic_n_s2_per_m2": c.feedforward.quadratic_n_s2_per_m2,
            "adaptation_gain": self.adaptation_gain,
            "filter_pole": self.filter_pole,
            "filter_cutoff_rad_s": c.l1.filter_cutoff_rad_s,
            "projection_tolerance": c.l1.projection_tolerance,
            "theta_lower": self.theta_lower,
            "theta_upper": self.theta_upper,
            "mixer_inverse": np.linalg.inv(allocation_matrix(self.model)).ravel(),
            "rotor_thrust_min_n": r.thrust_min_n,
            "rotor_thrust_max_n": r.thrust_max_n,
            "thrust_coeff_n_per_rad2_s2": r.thrust_coeff_n_per_rad2_s2,
            "rotor_speed_min_rad_s": r.speed_min_rad_s,
            "rotor_speed_max_rad_s": r.speed_max_rad_s,
            "min_thrust_fraction": c.limits.min_thrust_fraction,
            "l1_substeps": c.l1.substeps,
            "limit_aware": 1.0 if c.l1.limit_aware else 0.0,
            "mass_error": self.mass_error,
        }
        if self.l1 is not None:
            values.update(
                Phi=self.l1.Phi,
                G_Be=self.l1.G_Be,
                G_Bref=self.l1.G_Bref,
                G_L=self.l1.G_L,
                BeT_P=self.l1.BeT_P,
            )
        return CONTROLLER.pack(values)  # type: ignore[arg-type]


def _vec(x: object) -> np.ndarray:
    return np.asarray(x, dtype=float)


def resolve_controller(
    config: ControllerConfig, model: Vehicle, *, with_l1_matrices: bool | None = None
) -> ResolvedController:
    """Resolve ``config`` to SI for the controller's model vehicle ``model``.

    Args:
        config: gains, limits, rates and kind.
        model: what the controller believes the vehicle is (mass, inertia, rotor limits,
            allocation); ``config.model_mass_kg`` overrides its mass.
        with_l1_matrices: compute the L1 discretisation (default: when the kind is adaptive).

    Returns:
        The :class:`ResolvedController`.
    """
    g = GRAVITY_M_S2
    m = config.model_mass_kg if config.model_mass_kg is not None else model.mass_kg
    rates = config.rates
    dt = 1.0 / rates.physics_hz
    # the periods as the engine's integer step counts give them (bit-identical timing)
    Ts = dt * rates.steps_per_control
    Tr = dt * rates.steps_per_rate_loop
    KP, KI, KD = config.baseline.si(m)
    l1 = config.l1
    gamma_scale = 1.0
    if l1.adaptation_gain_units is AdaptationUnits.WEIGHT_NORMALISED:
        gamma_scale = (m * g) ** 2
    elif l1.adaptation_gain_units is AdaptationUnits.MASS_NORMALISED:
        gamma_scale = m**2
    gamma = _vec(l1.adaptation_gain) * gamma_scale
    mass_error = (
        l1.mass_error_gain * gamma_scale,
        -l1.mass_error_bound * m,
        l1.mass_error_bound * m,
    )
    bound_scale = m * g if l1.bounds_units is GainUnits.WEIGHT_NORMALISED else 1.0
    lo = bound_scale * _vec(l1.theta_lower)
    hi = bound_scale * _vec(l1.theta_upper)
    Ts_sub = Ts / l1.substeps
    mats = None
    want = config.kind is ControllerKind.ADAPTIVE if with_l1_matrices is None else with_l1_matrices
    if want:
        ref = reference_model(m, KI, KP, KD)
        Lmat = l1.predictor_gain * np.eye(9)
        Pm = lyapunov_P(ref.A_ref, Lmat, l1.lyapunov_weight * np.eye(9))
        disc = discretize_predictor(ref.A_ref, Lmat, Ts_sub)
        mats = L1Matrices(
            Phi=disc.Phi,
            G_Be=disc.Gamma_d @ ref.B_e,
            G_Bref=disc.Gamma_d @ ref.B_ref,
            G_L=disc.Gamma_d @ Lmat,
            BeT_P=ref.B_e.T @ Pm,
        )
    r = model.rotors
    return ResolvedController(
        config=config,
        model=model,
        model_mass_kg=float(m),
        gravity_m_s2=g,
        period_s=Ts,
        rate_period_s=Tr,
        K_P=KP,  # type: ignore[arg-type]
        K_I=KI,  # type: ignore[arg-type]
        K_D=KD,  # type: ignore[arg-type]
        integrator_limit_m_s=tuple(  # type: ignore[arg-type]
            config.baseline.integrator_authority * m * g / k if k > 0.0 else 1.0e12 for k in KI
        ),
        adaptation_gain=gamma,
        mass_error=mass_error,
        theta_lower=lo,
        theta_upper=hi,
        filter_pole=math.exp(-l1.filter_cutoff_rad_s * Ts_sub),
        thrust_min_n=4.0 * r.thrust_min_n,
        thrust_max_n=4.0 * r.thrust_max_n,
        l1=mats,
    )
