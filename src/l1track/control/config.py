"""Controller parameters: baseline PID (18)-(19), attitude law (13), rate loop, L1 (27)-(29).

Gains are immutable; controller *state* lives in the compiled engine and is logged.

Example:
    >>> from l1track.control.config import ControllerConfig, ControllerKind
    >>> cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    >>> cfg.baseline.K_P
    (0.377, 0.377, 0.377)
    >>> cfg.l1.filter_cutoff_rad_s
    10.0
"""

from __future__ import annotations

import enum
import math
import typing
from dataclasses import dataclass, field

from l1track.validation import Collector, check_in_range, check_positive, check_vector
from l1track.vehicle.params import GRAVITY_M_S2 as G

__all__ = [
    "AdaptationUnits",
    "AttitudeGains",
    "BaselineGains",
    "ControllerConfig",
    "ControllerKind",
    "DragFeedforward",
    "GainUnits",
    "L1Params",
    "Limits",
    "RateLoopGains",
    "Rates",
]

GAIN_MAX = 1.0e6
"""Largest gain accepted (any reading): far beyond any flyable tuning, and small enough that
the design checks stay finite (a gain of 1e79 overflowed them into LinAlgError)."""


class ControllerKind(enum.Enum):
    """Which position controller flies: the paper's three."""

    BASELINE = "baseline"
    ADAPTIVE = "adaptive"
    COMPENSATIVE = "compensative"


class GainUnits(enum.Enum):
    """How the PID gains are read (paper notes §1; ``docs/decisions.md`` D1).

    ``WEIGHT_NORMALISED``: the gains act on normalised thrust, u = m g (K e), so the SI gain is
    m g K (K_P in 1/m, K_I in 1/(m s), K_D in s/m). ``SI``: N/m, N/(m s), N s/m.
    """

    WEIGHT_NORMALISED = "weight_normalised"
    SI = "si"


class AdaptationUnits(enum.Enum):
    """How the adaptation gain Gamma is read (``docs/decisions.md`` D3).

    ``SI``: theta in N, N s/m, N s^2/m^2 with B_e = [0; 0; I/m], as (27)-(28) are printed.
    ``MASS_NORMALISED``: the law written in acceleration units (theta / m, B_e = [0; 0; I]),
    Gamma_SI = m^2 Gamma: the estimate then converges equally fast on any mass, as the
    weight-normalised PID gains do. Equal to SI on the paper's 1 kg vehicle.
    ``WEIGHT_NORMALISED``: theta per unit weight, Gamma_SI = (m g)^2 Gamma (the library's
    reading before D3 was rewritten: g^2 = 96 times the literal value on any vehicle).
    """

    SI = "si"
    MASS_NORMALISED = "mass_normalised"
    WEIGHT_NORMALISED = "weight_normalised"


@dataclass(frozen=True, kw_only=True)
class BaselineGains:
    """PID gains of (19), diagonal, in ``units``; anti-windup clamp on the integrator."""

    K_P: tuple[float, float, float] = (0.377, 0.377, 0.377)
    K_I: tuple[float, float, float] = (0.129, 0.129, 0.129)
    K_D: tuple[float, float, float] = (0.202, 0.202, 0.202)
    units: GainUnits = GainUnits.WEIGHT_NORMALISED
    # integral authority as a force: |K_I x_i| <= integrator_authority * m g per axis [-];
    # 0.5 holds a 10 m/s wind on the default vehicle (2.9 N of drag; docs/decisions.md D11)
    integrator_authority: float = 0.5

    def __post_init__(self) -> None:
        c = Collector()
        for name in ("K_P", "K_I", "K_D"):
            v = c.run(check_vector, f"baseline.{name}", getattr(self, name), 3, nonnegative=True)
            if v is not None and max(v) > GAIN_MAX:
                c.add(f"baseline.{name}", getattr(self, name), f"must be <= {GAIN_MAX:g}")
            elif v is not None:  # a scalar is broadcast to three gains, like K_R
                object.__setattr__(self, name, v)
        c.run(
            check_in_range,
            "baseline.integrator_authority",
            self.integrator_authority,
            0.0,
            10.0,
            lo_open=True,
        )
        if not isinstance(self.units, GainUnits):
            c.add("baseline.units", self.units, f"must be one of {[u.value for u in GainUnits]}")
        c.raise_if_any()

    def si(self, mass_kg: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(K_P, K_I, K_D) in SI units [N/m, N/(m s), N s/m] for a controller mass."""
        s = mass_kg * G if self.units is GainUnits.WEIGHT_NORMALISED else 1.0
        return (
            tuple(s * k for k in self.K_P),
            tuple(s * k for k in self.K_I),
            tuple(s * k for k in self.K_D),
        )


@dataclass(frozen=True, kw_only=True)
class AttitudeGains:
    """Attitude law (13): K_R diagonal [rad/s]; omega_p feed-forward on/off (paper: off).

    The heading b_d1 = (cos psi, sin psi, 0) comes from the trajectory's heading psi.
    """

    K_R: tuple[float, float, float] = (2.8, 2.8, 17.2)
    use_planned_rate: bool = False

    def __post_init__(self) -> None:
        c = Collector()
        kr = c.run(check_vector, "attitude.K_R", self.K_R, 3, nonnegative=True)
        if kr is not None and max(kr) > GAIN_MAX:
            c.add("attitude.K_R", self.K_R, f"must be <= {GAIN_MAX:g}")
        elif kr is not None:
            object.__setattr__(self, "K_R", kr)
        if not isinstance(self.use_planned_rate, bool):
            c.add("attitude.use_planned_rate", self.use_planned_rate, "must be true or false")
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class RateLoopGains:
    """Inner body-rate PID (PX4-like), in angular-acceleration units, D on measurement.

    torque = J (kp (w_c - w) + ki int(w_c - w) - kd dw/dt) + w x J w.
    """

    kp: tuple[float, float, float] = (20.0, 20.0, 8.0)  # 1/s
    ki: tuple[float, float, float] = (10.0, 10.0, 2.0)  # 1/s^2
    kd: tuple[float, float, float] = (0.15, 0.15, 0.0)  # -
    integrator_limit_rad: float = 0.3  # |int(w_c - w)| per axis [rad]

    def __post_init__(self) -> None:
        c = Collector()
        for name in ("kp", "ki", "kd"):
            v = c.run(check_vector, f"rate_loop.{name}", getattr(self, name), 3, nonnegative=True)
            if v is not None and max(v) > GAIN_MAX:
                c.add(f"rate_loop.{name}", getattr(self, name), f"must be <= {GAIN_MAX:g}")
            elif v is not None:
                object.__setattr__(self, name, v)
        c.run(
            check_positive,
            "rate_loop.integrator_limit_rad",
            self.integrator_limit_rad,
            allow_zero=True,
        )
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class L1Params:
    """L1 adaptive augmentation (27)-(29); theta = [c0 (N, 3), c_l (N s/m), c_q (N s^2/m^2)].

    Attributes:
        adaptation_gain: Gamma_theta, scalar or 5 values, in ``adaptation_gain_units``
            (default 100 mass-normalised: the paper's 100 read literally on its 1 kg vehicle,
            scaled by m^2 elsewhere; docs/decisions.md D3).
        adaptation_gain_units: an :class:`AdaptationUnits`.
        filter_cutoff_rad_s: omega_f of (29) [rad/s] (paper: 10).
        predictor_gain: the paper's L (state-predictor injection), L = k I9 [1/s] (paper: 10).
        lyapunov_weight: Q = q I9 of the Lyapunov equation [-] (paper: 1).
        theta_lower, theta_upper: projection bounds per component in ``bounds_units``:
            ``WEIGHT_NORMALISED`` (default), per unit weight m g (c0 [m g], c_l [m g s/m], c_q
            [m g s^2/m^2]), so one tuning fits vehicles of any mass; ``SI``: N, N s/m,
            N s^2/m^2. The defaults are 5.9 N, 1.96 N s/m, 0.98 N s^2/m^2 on the 1 kg vehicle.
            theta-hat itself is logged in SI.
        bounds_units: units of the projection bounds.
        mass_error_gain: Gamma_m of the optional mass-error term of the regressor (beyond the
            paper, D17), in ``adaptation_gain_units``; 0 (default) leaves the paper's regressor.
            The term estimates dm [kg] with phi^T theta += dm a_d: the force a wrong model mass
            leaves when the reference accelerates, which c0, c_l, c_q cannot represent.
        mass_error_bound: projection bound of dm as a fraction of the model mass [-].
        limit_aware: when the tilt or collective-thrust limit changes the demanded force, the
            predictor is driven by the force actually applied (the difference enters (27) at
            the next tick), so theta-hat does not wind up against its bounds (D12).
        projection_tolerance: epsilon of the smooth projection operator [-].
        substeps: the predictor/adaptation ODE (27)-(28) and the filter (29) are integrated
            in this many exact sub-steps per controller period, the measurement held
            (``docs/decisions.md`` D4): the internal loop stays stable at high Gamma.
        speed_range_m_s: the speed range over which the L1-norm condition is checked [m/s].
    """

    # A scalar is accepted and stored as five equal gains (docs/decisions.md D3).
    adaptation_gain: float | tuple[float, float, float, float, float] = (100.0,) * 5
    adaptation_gain_units: AdaptationUnits = AdaptationUnits.MASS_NORMALISED
    filter_cutoff_rad_s: float = 10.0
    predictor_gain: float = 10.0
    lyapunov_weight: float = 1.0
    # c_l, c_q may be negative: the position loop also sees the attitude-lag force, which
    # pushes along the velocity (paper notes §1b); see docs/reproduction.md.
    # per unit weight: 5.9 N, 1.96 N s/m, 0.98 N s^2/m^2 on the 1 kg vehicle. c0: 0.6 m g holds
    # a 10 m/s wind on the default vehicle and the Hummingbird (D11); c_l, c_q: the bounds of
    # 1 and 0.2 pinned theta-hat on Eight 2, where Adaptive then lost to Baseline (D3)
    theta_lower: tuple[float, float, float, float, float] = (
        -0.6,
        -0.6,
        -0.6,
        -0.2,
        -0.1,
    )
    theta_upper: tuple[float, float, float, float, float] = (
        0.6,
        0.6,
        0.6,
        0.2,
        0.1,
    )
    bounds_units: GainUnits = GainUnits.WEIGHT_NORMALISED
    limit_aware: bool = False
    mass_error_gain: float = 0.0
    mass_error_bound: float = 0.5
    projection_tolerance: float = 0.1
    substeps: int = 10
    speed_range_m_s: float = 4.0

    @property
    def gamma(self) -> tuple[float, float, float, float, float]:
        """The five adaptation gains (a scalar given at construction, broadcast)."""
        return typing.cast(tuple[float, float, float, float, float], self.adaptation_gain)

    @classmethod
    def paper(cls) -> L1Params:
        """The paper's tuning read literally: Gamma_SI = 100, omega_f = 10 rad/s, L = 10 I9, Q = I9.

        The paper prints no projection bounds and no limit handling: the library's default
        bounds and the paper's plain predictor (no limit awareness) are used. This is the
        library default (docs/decisions.md D3).
        """
        return cls(
            adaptation_gain=100.0, adaptation_gain_units=AdaptationUnits.SI, limit_aware=False
        )

    @classmethod
    def weight_normalised(cls, gamma: float = 20.0) -> L1Params:
        """Gamma in the weight-normalised reading, Gamma_SI = (m g)^2 gamma (the earlier default).

        ``L1Params.weight_normalised(20)`` was the library's default before D3 was rewritten
        (Gamma_SI = 1,925 on the 1 kg vehicle); ``weight_normalised(100)`` limit-cycles.
        """
        return cls(adaptation_gain=gamma, adaptation_gain_units=AdaptationUnits.WEIGHT_NORMALISED)

    def __post_init__(self) -> None:
        c = Collector()
        ag = self.adaptation_gain
        if isinstance(ag, int | float) and not isinstance(ag, bool):
            object.__setattr__(self, "adaptation_gain", (float(ag),) * 5)
        gam = c.run(check_vector, "l1.adaptation_gain", self.adaptation_gain, 5, positive=True)
        if gam is not None:  # a list (e.g. from TOML) is stored as a tuple
            object.__setattr__(self, "adaptation_gain", gam)
        for name, enum_type in (
            ("adaptation_gain_units", AdaptationUnits),
            ("bounds_units", GainUnits),
        ):
            if not isinstance(getattr(self, name), enum_type):
                allowed = f"must be one of {[u.value for u in enum_type]}"
                c.add(f"l1.{name}", getattr(self, name), allowed)
        c.run(check_in_range, "l1.mass_error_gain", self.mass_error_gain, 0.0, 1.0e9)
        c.run(check_in_range, "l1.mass_error_bound", self.mass_error_bound, 0.0, 10.0, lo_open=True)
        if not isinstance(self.limit_aware, bool):
            c.add("l1.limit_aware", self.limit_aware, "must be true or false")
        c.run(check_positive, "l1.filter_cutoff_rad_s", self.filter_cutoff_rad_s)
        c.run(check_positive, "l1.predictor_gain", self.predictor_gain)
        c.run(check_positive, "l1.lyapunov_weight", self.lyapunov_weight)
        lo = c.run(check_vector, "l1.theta_lower", self.theta_lower, 5)
        hi = c.run(check_vector, "l1.theta_upper", self.theta_upper, 5)
        for name, vec in (("theta_lower", lo), ("theta_upper", hi)):
            if vec is not None:
                object.__setattr__(self, name, vec)
        if lo is not None and hi is not None:
            for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
                if not a < b:
                    c.add(f"l1.theta_upper[{i}]", b, f"must be > theta_lower[{i}] = {a}")
        c.run(
            check_in_range,
            "l1.projection_tolerance",
            self.projection_tolerance,
            0.0,
            1.0,
            lo_open=True,
        )
        if (
            isinstance(self.substeps, bool)
            or not isinstance(self.substeps, int)
            or not (1 <= self.substeps <= 1000)
        ):
            c.add("l1.substeps", self.substeps, "must be an integer in [1, 1000]")
        c.run(check_in_range, "l1.speed_range_m_s", self.speed_range_m_s, 0.0, 100.0, lo_open=True)
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class DragFeedforward:
    """Compensative comparator: f_ff = c_l v_d + c_q |v_d| v_d, from the reference velocity."""

    linear_n_s_per_m: float = 0.0
    quadratic_n_s2_per_m2: float = 0.0

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "feedforward.linear_n_s_per_m", self.linear_n_s_per_m, -10.0, 10.0)
        c.run(
            check_in_range,
            "feedforward.quadratic_n_s2_per_m2",
            self.quadratic_n_s2_per_m2,
            -10.0,
            10.0,
        )
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class Limits:
    """Position-controller limits and the degenerate-thrust fallback."""

    tilt_max_rad: float = math.radians(60.0)
    min_thrust_fraction: float = 0.1  # T_c >= this * m g; below it: level fallback

    def __post_init__(self) -> None:
        c = Collector()
        c.run(
            check_in_range,
            "limits.tilt_max_rad",
            self.tilt_max_rad,
            0.0,
            math.radians(89.0),
            lo_open=True,
        )
        c.run(
            check_in_range,
            "limits.min_thrust_fraction",
            self.min_thrust_fraction,
            0.0,
            1.0,
            lo_open=True,
            hi_open=True,
        )
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class Rates:
    """Loop rates [Hz]; each must divide the physics rate."""

    physics_hz: float = 1000.0
    rate_loop_hz: float = 500.0
    control_hz: float = 100.0

    def __post_init__(self) -> None:
        c = Collector()
        ph = c.run(check_in_range, "rates.physics_hz", self.physics_hz, 50.0, 100000.0)
        for name in ("rate_loop_hz", "control_hz"):
            v = c.run(check_in_range, f"rates.{name}", getattr(self, name), 1.0, 100000.0)
            if ph is not None and v is not None:
                ratio = ph / v
                if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                    c.add(
                        f"rates.{name}",
                        v,
                        f"must divide rates.physics_hz = {ph:g} into a whole number of steps",
                    )
        c.raise_if_any()

    @property
    def steps_per_rate_loop(self) -> int:
        """Physics steps per rate-loop update."""
        return round(self.physics_hz / self.rate_loop_hz)

    @property
    def steps_per_control(self) -> int:
        """Physics steps per position/attitude update."""
        return round(self.physics_hz / self.control_hz)


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Everything the flight computer knows: gains, limits, rates and its model mass."""

    kind: ControllerKind = ControllerKind.BASELINE
    baseline: BaselineGains = field(default_factory=BaselineGains)
    attitude: AttitudeGains = field(default_factory=AttitudeGains)
    rate_loop: RateLoopGains = field(default_factory=RateLoopGains)
    l1: L1Params = field(default_factory=L1Params)
    feedforward: DragFeedforward = field(default_factory=DragFeedforward)
    limits: Limits = field(default_factory=Limits)
    rates: Rates = field(default_factory=Rates)
    model_mass_kg: float | None = None  # the controller's m; None: the vehicle's true mass

    def __post_init__(self) -> None:
        c = Collector()
        if not isinstance(self.kind, ControllerKind):
            c.add(
                "controller.kind", self.kind, f"must be one of {[k.value for k in ControllerKind]}"
            )
        if self.model_mass_kg is not None:
            c.run(
                check_in_range,
                "controller.model_mass_kg",
                self.model_mass_kg,
                0.0,
                1000.0,
                lo_open=True,
            )
        if isinstance(self.rates, Rates) and isinstance(self.l1, L1Params):
            nyq = math.pi * self.rates.control_hz
            if self.l1.filter_cutoff_rad_s >= nyq:
                c.add(
                    "l1.filter_cutoff_rad_s",
                    self.l1.filter_cutoff_rad_s,
                    f"must be below the controller Nyquist frequency {nyq:.1f} rad/s",
                )
        c.raise_if_any()
