"""Stability checks of the L1 adaptive position controller: Theorem 1, predictor, sampling, L1 norm.

:func:`check_design` runs every check on one tuning and returns a :class:`StabilityReport`:

1. ``A_ref`` Hurwitz (Theorem 1).
2. ``tr(K_R) I3 - K_R`` positive definite (Theorem 1, attitude law (13)).
3. ``A_ref - L`` Hurwitz (predictor (27)).
4. ``P = P^T > 0`` solving ``P (A_ref - L) + (A_ref - L)^T P = -Q``.
5. Sampled loops at ``Ts``: the predictor ``expm((A_ref - L) Ts)`` and the baseline PID closed
   around the zero-order-hold plant, both with spectral radius < 1.
6. The filter cut-off ω_f below the Nyquist frequency π/Ts.
7. The L1-norm condition of [12, eq. 2.165], ``||G||_L1 * lipschitz_bound < 1`` with
   ``G(s) = H(s)(1 - C(s))``, ``H(s) = (sI - A_ref)^{-1} B_e``, ``C(s) = ω_f/(s + ω_f)``.

Checked by :mod:`l1track.analysis.design_checks` on a whole configuration, besides these:

8. ``attitude_lag_margin``: the hover axis with the attitude lag (:mod:`l1track.analysis.lag_loop`)
   is stable with a delay margin above a latency budget (:func:`check_attitude_lag_margin`).
9. ``integrator_force_authority`` (advisory) and ``adaptation_force_authority``: the integrator
   clamp times K_I and the c0 projection bound, in N, against the drag of a stated wind
   (:func:`check_force_authority`).

Units are SI throughout; gains are the SI diagonals (3,) (see :mod:`l1track.control.l1_design`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike

from l1track.analysis.l1_norm import (  # re-exported: the checks below use them
    drag_lipschitz_bound,
    l1_condition,
)
from l1track.analysis.lag_loop import AxisLoop, analyse_axis_loop
from l1track.control.l1_design import (
    N_AXES,
    FloatArray,
    discretize_predictor,
    dissipation_matrix,
    gain_vector,
    lyapunov_solution,
    positive_number,
    predictor_gain_matrix,
    reference_model,
    square_matrix,
    zoh_discretize,
)


class Check(StrEnum):
    """Names of the stability conditions checked by :func:`check_design`."""

    A_REF_HURWITZ = "a_ref_hurwitz"
    ATTITUDE_GAIN_PD = "attitude_gain_pd"
    PREDICTOR_HURWITZ = "predictor_hurwitz"
    LYAPUNOV_P_PD = "lyapunov_p_pd"
    DISCRETE_PREDICTOR_STABLE = "discrete_predictor_stable"
    DISCRETE_BASELINE_STABLE = "discrete_baseline_stable"
    FILTER_BELOW_NYQUIST = "filter_below_nyquist"
    L1_NORM_CONDITION = "l1_norm_condition"
    ATTITUDE_LAG_MARGIN = "attitude_lag_margin"
    INTEGRATOR_FORCE_AUTHORITY = "integrator_force_authority"
    ADAPTATION_FORCE_AUTHORITY = "adaptation_force_authority"


DESIGN_CHECKS = (
    Check.A_REF_HURWITZ,
    Check.ATTITUDE_GAIN_PD,
    Check.PREDICTOR_HURWITZ,
    Check.LYAPUNOV_P_PD,
    Check.DISCRETE_PREDICTOR_STABLE,
    Check.DISCRETE_BASELINE_STABLE,
    Check.FILTER_BELOW_NYQUIST,
    Check.L1_NORM_CONDITION,
)
"""The checks :func:`check_design` runs, in order (the others need the vehicle)."""


@dataclass(frozen=True)
class CheckResult:
    """Outcome of one stability condition.

    Attributes:
        name: Which condition.
        passed: True if the condition holds (``margin > 0``; NaN fails).
        value: The measured quantity (units in ``detail``).
        threshold: The bound it is compared with.
        detail: Human-readable statement of the condition and the numbers.
        margin: Distance to the bound, positive when passed: ``threshold - value`` for upper bounds,
            ``value - threshold`` for lower bounds.
        advisory: a warning only: a failed advisory check does not fail the report.
    """

    name: Check
    passed: bool
    value: float
    threshold: float
    detail: str
    margin: float
    advisory: bool = False


def _upper_bound(name: Check, value: float, threshold: float, detail: str) -> CheckResult:
    margin = threshold - value
    return CheckResult(name, bool(margin > 0), float(value), float(threshold), detail, margin)


def _lower_bound(name: Check, value: float, threshold: float, detail: str) -> CheckResult:
    margin = value - threshold
    return CheckResult(name, bool(margin > 0), float(value), float(threshold), detail, margin)


def _json_number(value: float) -> float | None:
    return value if math.isfinite(value) else None


class UnstableDesignError(ValueError):
    """A tuning fails one or more stability conditions (raised by ``require_passed``)."""


@dataclass(frozen=True)
class StabilityReport:
    """All checks of one tuning.

    Attributes:
        checks: One :class:`CheckResult` per condition, in the order of the module docstring.
        parameters: The inputs the checks were run with (SI units), for the record.
    """

    checks: tuple[CheckResult, ...]
    parameters: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def passed(self) -> bool:
        """True if every check passed (a failed advisory check only warns)."""
        return all(check.passed or check.advisory for check in self.checks)

    def failed(self) -> tuple[CheckResult, ...]:
        """The checks that did not pass (advisory ones excluded)."""
        return tuple(check for check in self.checks if not (check.passed or check.advisory))

    def warnings(self) -> tuple[CheckResult, ...]:
        """The advisory checks that did not pass."""
        return tuple(check for check in self.checks if check.advisory and not check.passed)

    def __getitem__(self, name: Check | str) -> CheckResult:
        """The result of the check called ``name``."""
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary; non-finite numbers become ``None``."""
        return {
            "passed": self.passed,
            "parameters": dict(self.parameters),
            "checks": [
                {
                    "name": check.name.value,
                    "passed": check.passed,
                    "value": _json_number(check.value),
                    "threshold": _json_number(check.threshold),
                    "margin": _json_number(check.margin),
                    "advisory": check.advisory,
                    "detail": check.detail,
                }
                for check in self.checks
            ],
        }

    def format(self) -> str:
        """Plain-text table, one line per check."""
        header = ("check", "status", "value", "threshold", "margin", "detail")
        rows = [
            (
                c.name.value,
                "PASS" if c.passed else ("WARN" if c.advisory else "FAIL"),
                f"{c.value:.6g}",
                f"{c.threshold:.6g}",
                f"{c.margin:.6g}",
                c.detail,
            )
            for c in self.checks
        ]
        widths = [max(len(row[i]) for row in [header, *rows]) for i in range(5)]
        lines = [
            "  ".join(cell.ljust(width) for cell, width in zip(row[:5], widths, strict=True))
            + "  "
            + row[5]
            for row in [header, *rows]
        ]
        lines.append(f"overall: {'PASS' if self.passed else 'FAIL'}")
        return "\n".join(lines)

    def require_passed(self) -> None:
        """Raise :class:`UnstableDesignError` naming every failed condition, if any."""
        failed = self.failed()
        if failed:
            reasons = "; ".join(f"{c.name.value}: {c.detail}" for c in failed)
            raise UnstableDesignError(f"the tuning fails {len(failed)} condition(s): {reasons}")


def _spectral_abscissa(A: FloatArray) -> float:
    return float(np.linalg.eigvals(A).real.max())


def check_a_ref_hurwitz(
    mass_kg: float, K_I: ArrayLike, K_P: ArrayLike, K_D: ArrayLike
) -> CheckResult:
    """Theorem 1: ``A_ref`` Hurwitz, i.e. per axis ``m s^3 + K_D s^2 + K_P s + K_I`` stable.

    Args:
        mass_kg: Vehicle mass, kg.
        K_I: Integral gain, scalar or (3,), N/(m s).
        K_P: Proportional gain, scalar or (3,), N/m.
        K_D: Derivative gain, scalar or (3,), N s/m.

    Returns:
        Value = max real part of the eigenvalues of A_ref (1/s), threshold 0.

    Example:
        >>> check_a_ref_hurwitz(1.0, K_I=0.129, K_P=0.377, K_D=0.202).passed  # paper gains as SI
        False
    """
    model = reference_model(mass_kg, K_I, K_P, K_D)
    abscissa = _spectral_abscissa(model.A_ref)
    routh = [
        f"{'xyz'[i]}: K_D K_P = {model.K_D[i] * model.K_P[i]:.4g} vs m K_I = "
        f"{model.mass_kg * model.K_I[i]:.4g}"
        for i in range(N_AXES)
    ]
    detail = (
        f"max Re eig(A_ref) = {abscissa:.4g} 1/s, must be < 0; Routh needs K_P, K_I, K_D > 0 and "
        f"K_D K_P > m K_I ({'; '.join(routh)})"
    )
    return _upper_bound(Check.A_REF_HURWITZ, abscissa, 0.0, detail)


def check_attitude_gain(K_R: ArrayLike) -> CheckResult:
    """Theorem 1: ``tr(K_R) I3 - K_R`` positive definite (attitude law (13)).

    For a diagonal ``K_R = diag(k1, k2, k3)`` this is ``k_i + k_j > 0`` for every pair, so any
    positive diagonal K_R passes; it fails only with a gain ``k_i <= -k_j``.

    Args:
        K_R: Attitude gain, diagonal (3,) or symmetric (3, 3), 1/s.

    Returns:
        Value = min eigenvalue of ``tr(K_R) I3 - K_R`` (1/s), threshold 0.

    Example:
        >>> round(check_attitude_gain([2.8, 2.8, 17.2]).value, 9)
        5.6
    """
    if np.ndim(K_R) == 2:
        K = square_matrix("K_R", K_R, size=N_AXES)
        if not np.allclose(K, K.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(K).max())):
            raise ValueError("K_R is not symmetric: must be a diagonal (3,) or symmetric (3, 3)")
    else:
        K = np.diag(gain_vector("K_R", K_R))
    matrix = np.trace(K) * np.eye(N_AXES) - K
    min_eig = float(np.linalg.eigvalsh(matrix).min())
    detail = f"min eig(tr(K_R) I - K_R) = {min_eig:.4g} 1/s, must be > 0"
    return _lower_bound(Check.ATTITUDE_GAIN_PD, min_eig, 0.0, detail)


def check_predictor_hurwitz(A_ref: ArrayLike, predictor_gain: ArrayLike) -> CheckResult:
    """``A_ref - L`` Hurwitz, so the prediction error of (27) decays.

    Args:
        A_ref: (9, 9) reference model state matrix, 1/s.
        predictor_gain: The paper's ``L``: scalar (``l * I9``) or (9, 9), 1/s.

    Returns:
        Value = max real part of the eigenvalues of ``A_ref - L`` (1/s), threshold 0.
    """
    A_cl = square_matrix("A_ref", A_ref) - predictor_gain_matrix(predictor_gain)
    abscissa = _spectral_abscissa(A_cl)
    detail = f"max Re eig(A_ref - L) = {abscissa:.4g} 1/s, must be < 0"
    return _upper_bound(Check.PREDICTOR_HURWITZ, abscissa, 0.0, detail)


def check_lyapunov_P(A_ref: ArrayLike, predictor_gain: ArrayLike, Q: ArrayLike) -> CheckResult:
    """``P = P^T > 0`` solving ``P (A_ref - L) + (A_ref - L)^T P = -Q`` (adaptation law (28)).

    Args:
        A_ref: (9, 9) reference model state matrix, 1/s.
        predictor_gain: The paper's ``L``: scalar (``l * I9``) or (9, 9), 1/s.
        Q: Scalar ``q > 0`` (``q * I9``) or symmetric positive definite (9, 9).

    Returns:
        Value = min eigenvalue of P (NaN if the equation is singular), threshold 0.
    """
    A_cl = square_matrix("A_ref", A_ref) - predictor_gain_matrix(predictor_gain)
    try:
        P = lyapunov_solution(A_cl, dissipation_matrix(Q))
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError):
        detail = "the Lyapunov equation is singular (A_ref - L has eigenvalues λi = -λj)"
        return _lower_bound(Check.LYAPUNOV_P_PD, math.nan, 0.0, detail)
    eigs = np.linalg.eigvalsh(P)
    detail = f"eig(P) in [{eigs.min():.4g}, {eigs.max():.4g}], must be > 0"
    return _lower_bound(Check.LYAPUNOV_P_PD, float(eigs.min()), 0.0, detail)


def check_discrete_predictor(A_ref: ArrayLike, predictor_gain: ArrayLike, Ts: float) -> CheckResult:
    """The sampled predictor error dynamics ``Phi = expm((A_ref - L) Ts)`` are stable.

    Args:
        A_ref: (9, 9) reference model state matrix, 1/s.
        predictor_gain: The paper's ``L``: scalar (``l * I9``) or (9, 9), 1/s.
        Ts: Controller sample period, s.

    Returns:
        Value = spectral radius of Phi, threshold 1.
    """
    predictor = discretize_predictor(A_ref, predictor_gain, Ts)
    radius = float(np.abs(np.linalg.eigvals(predictor.Phi)).max())
    detail = f"spectral radius of expm((A_ref - L) Ts) = {radius:.6g} at Ts = {Ts:g} s, must be < 1"
    return _upper_bound(Check.DISCRETE_PREDICTOR_STABLE, radius, 1.0, detail)


def check_discrete_baseline(
    mass_kg: float, K_I: ArrayLike, K_P: ArrayLike, K_D: ArrayLike, Ts: float
) -> CheckResult:
    """The baseline PID (18)-(19) sampled at Ts, closed around the zero-order-hold plant, is stable.

    The continuous plant per axis is the integrator and the double integrator
    ``x_i' = p, p' = v, m v' = u`` (state ``[x_i, p, v]``); it is discretised exactly with the
    force u held over a sample, and closed with ``u[k] = -K_I x_i[k] - K_P p[k] - K_D v[k]``.

    Args:
        mass_kg: Vehicle mass, kg.
        K_I: Integral gain, scalar or (3,), N/(m s).
        K_P: Proportional gain, scalar or (3,), N/m.
        K_D: Derivative gain, scalar or (3,), N s/m.
        Ts: Controller sample period, s.

    Returns:
        Value = spectral radius of the sampled closed loop, threshold 1.
    """
    model = reference_model(mass_kg, K_I, K_P, K_D)
    plant = np.zeros((9, 9))
    plant[0:6, 3:9] = np.eye(6)  # x_i' = p, p' = v
    gain = np.hstack([np.diag(model.K_I), np.diag(model.K_P), np.diag(model.K_D)])  # (3, 9)
    zoh = zoh_discretize(plant, model.B_e, Ts)
    closed = zoh.state_matrix - zoh.input_matrix @ gain
    radius = float(np.abs(np.linalg.eigvals(closed)).max())
    rate = math.log(radius) / Ts if radius > 0 else -math.inf
    detail = (
        f"spectral radius of the sampled PID loop = {radius:.6g} at Ts = {Ts:g} s "
        f"(ln(ρ)/Ts = {rate:.4g} 1/s), must be < 1"
    )
    return _upper_bound(Check.DISCRETE_BASELINE_STABLE, radius, 1.0, detail)


def check_filter_nyquist(omega_f: float, Ts: float) -> CheckResult:
    """The filter cut-off (29) lies below the Nyquist frequency, ``ω_f < π/Ts``.

    Args:
        omega_f: Filter cut-off ω_f, rad/s.
        Ts: Controller sample period, s.

    Returns:
        Value = ω_f (rad/s), threshold π/Ts (rad/s).

    Example:
        >>> check_filter_nyquist(400.0, 0.01).passed
        False
    """
    cutoff = positive_number("omega_f", omega_f)
    nyquist = math.pi / positive_number("Ts", Ts)
    detail = f"ω_f = {cutoff:.4g} rad/s, must be < π/Ts = {nyquist:.4g} rad/s"
    return _upper_bound(Check.FILTER_BELOW_NYQUIST, cutoff, nyquist, detail)


def check_l1_condition(
    A_ref: ArrayLike, B_e: ArrayLike, *, omega_f: float, lipschitz_bound: float
) -> CheckResult:
    """Check ``||G||_L1 lipschitz_bound < 1`` (see :func:`l1_condition`).

    Returns:
        Value = ``||G||_L1 lipschitz_bound``, threshold 1; margin ``1 - value``.
    """
    cond = l1_condition(A_ref, B_e, omega_f=omega_f, lipschitz_bound=lipschitz_bound)
    detail = (
        f"||G||_L1 = {cond.g_l1_norm:.4g} m/N (velocity rows {cond.velocity_l1_norm:.4g}) x "
        f"lipschitz_bound = {cond.lipschitz_bound:.4g} N s/m = {cond.product:.4g}, must be < 1 "
        f"(margin {cond.margin:.4g}) at ω_f = {omega_f:g} rad/s"
    )
    return _upper_bound(Check.L1_NORM_CONDITION, cond.product, 1.0, detail)


def check_design(
    *,
    mass_kg: float,
    K_P: ArrayLike,
    K_I: ArrayLike,
    K_D: ArrayLike,
    K_R: ArrayLike,
    predictor_gain: ArrayLike,
    Q: ArrayLike,
    omega_f: float,
    Ts: float,
    c_l_max: float,
    c_q_max: float,
    speed_max: float,
) -> StabilityReport:
    """Run every stability check on one tuning of the adaptive position controller.

    Args:
        mass_kg: Vehicle mass m, kg.
        K_P: Proportional gain (SI), scalar or (3,), N/m.
        K_I: Integral gain (SI), scalar or (3,), N/(m s).
        K_D: Derivative gain (SI), scalar or (3,), N s/m.
        K_R: Attitude gain, diagonal (3,) or symmetric (3, 3), 1/s.
        predictor_gain: The paper's ``L`` in (27): scalar (``l * I9``) or (9, 9), 1/s.
        Q: Lyapunov dissipation matrix: scalar (``q * I9``) or symmetric PD (9, 9).
        omega_f: Filter cut-off ω_f of (29), rad/s.
        Ts: Controller sample period, s.
        c_l_max: Upper projection bound on the linear drag c_l, N s/m.
        c_q_max: Upper projection bound on the quadratic drag c_q, N s^2/m^2.
        speed_max: Largest speed |v| the condition must cover, m/s.

    Returns:
        The :class:`StabilityReport`.

    Raises:
        ValueError: On malformed inputs (the message names the field).

    Example:
        >>> from l1track.control.l1_design import si_gains_from_normalised as si
        >>> report = check_design(
        ...     mass_kg=1.0, K_P=si(0.377, 1.0), K_I=si(0.129, 1.0), K_D=si(0.202, 1.0),
        ...     K_R=[2.8, 2.8, 17.2], predictor_gain=10.0, Q=1.0, omega_f=10.0, Ts=0.01,
        ...     c_l_max=1.0, c_q_max=0.2, speed_max=5.0)
        >>> report.passed
        True
        >>> round(report[Check.L1_NORM_CONDITION].margin, 3)
        0.246
    """
    model = reference_model(mass_kg, K_I, K_P, K_D)
    lipschitz = drag_lipschitz_bound(c_l_max=c_l_max, c_q_max=c_q_max, speed_max=speed_max)
    checks = (
        check_a_ref_hurwitz(mass_kg, K_I, K_P, K_D),
        check_attitude_gain(K_R),
        check_predictor_hurwitz(model.A_ref, predictor_gain),
        check_lyapunov_P(model.A_ref, predictor_gain, Q),
        check_discrete_predictor(model.A_ref, predictor_gain, Ts),
        check_discrete_baseline(mass_kg, K_I, K_P, K_D, Ts),
        check_filter_nyquist(omega_f, Ts),
        check_l1_condition(model.A_ref, model.B_e, omega_f=omega_f, lipschitz_bound=lipschitz),
    )
    parameters = {
        "mass_kg": model.mass_kg,
        "K_P": model.K_P.tolist(),
        "K_I": model.K_I.tolist(),
        "K_D": model.K_D.tolist(),
        "K_R": np.asarray(K_R, dtype=np.float64).tolist(),
        "predictor_gain": np.asarray(predictor_gain, dtype=np.float64).tolist(),
        "Q": np.asarray(Q, dtype=np.float64).tolist(),
        "omega_f": float(omega_f),
        "Ts": float(Ts),
        "c_l_max": float(c_l_max),
        "c_q_max": float(c_q_max),
        "speed_max": float(speed_max),
        "lipschitz_bound": lipschitz,
    }
    return StabilityReport(checks=checks, parameters=MappingProxyType(parameters))


def check_attitude_lag_margin(loop: AxisLoop, *, latency_budget_s: float) -> CheckResult:
    """The hover axis with the attitude lag is stable and tolerates ``latency_budget_s``.

    See :mod:`l1track.analysis.lag_loop`: the loop of one horizontal axis with the attitude law,
    rate loop, motors, PID and the discrete L1 law, linearised about hover.

    Args:
        loop: the axis model (SI).
        latency_budget_s: extra measurement latency the loop must tolerate, s.

    Returns:
        Value = delay margin (s; 0 when unstable without latency), threshold = the budget.
    """
    a = analyse_axis_loop(loop, latency_budget_s=latency_budget_s)
    crit = "none up to 1e6" if a.critical_gamma_si is None else f"{a.critical_gamma_si:.4g}"
    state = "stable" if a.stable else f"UNSTABLE (oscillation {a.oscillation_hz:.3g} Hz)"
    detail = (
        f"hover axis with attitude lag {state}, spectral radius {a.spectral_radius:.6g}; "
        f"delay margin {1e3 * a.delay_margin_s:.0f} ms (Baseline alone "
        f"{1e3 * a.baseline_delay_margin_s:.0f} ms), must be > {1e3 * latency_budget_s:.0f} ms; "
        f"Gamma_SI = {loop.gamma_si:.4g}, critical Gamma_SI = {crit}"
    )
    return _lower_bound(Check.ATTITUDE_LAG_MARGIN, a.delay_margin_s, latency_budget_s, detail)


def wind_force_n(
    wind_speed_m_s: float, *, linear_drag_n_s_per_m: float, quadratic_drag_n_s2_per_m2: float
) -> float:
    """Horizontal drag force of a steady wind on a hovering vehicle, ``a V + c_q V^2``, N.

    Example:
        >>> f = wind_force_n(10.0, linear_drag_n_s_per_m=0.001, quadratic_drag_n_s2_per_m2=0.029)
        >>> round(f, 3)
        2.91
    """
    v = positive_number("wind_speed_m_s", wind_speed_m_s, allow_zero=True)
    return linear_drag_n_s_per_m * v + quadratic_drag_n_s2_per_m2 * v * v


def check_force_authority(
    name: Check,
    authority_n: float,
    *,
    wind_force: float,
    wind_speed_m_s: float,
    what: str,
    advisory: bool,
) -> CheckResult:
    """``authority_n`` [N] of a force channel covers the force of a stated wind [N]."""
    detail = (
        f"{what} = {authority_n:.4g} N, must be >= the drag of a {wind_speed_m_s:g} m/s wind "
        f"= {wind_force:.4g} N"
    )
    margin = authority_n - wind_force
    return CheckResult(
        name, bool(margin >= 0), authority_n, wind_force, detail, margin, advisory=advisory
    )
