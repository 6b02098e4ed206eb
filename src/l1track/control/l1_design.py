"""Design quantities of the L1 adaptive position controller (paper Sec. V, eqs. (21), (27)-(29)).

Everything here is in SI units and follows the project's reading of the paper
(paper notes §2-5):

- Extended state ``x_e = [x_i, p, v]`` (9,), with ``x_i`` the integral of the position error (m s),
  ``p`` the position (m) and ``v`` the velocity (m/s).
- Gains are diagonal matrices given as vectors (3,) in SI units: ``K_I`` in N/(m s), ``K_P`` in
  N/m, ``K_D`` in N s/m. The paper's published gains are weight-normalised (SI gain = m g K);
  convert them with :func:`si_gains_from_normalised`.
- ``B_e = [0; 0; I3/m]`` carries the 1/m, so the regressor term ``phi^T theta`` is a force in N.
- The predictor injection gain, the paper's ``L`` in (27), is called ``predictor_gain`` here.

The functions are pure numpy/scipy; results are frozen dataclasses holding read-only arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from l1track.vehicle.params import GRAVITY_M_S2

FloatArray = NDArray[np.float64]

STANDARD_GRAVITY = GRAVITY_M_S2
"""Gravitational acceleration used by the paper's gain normalisation, m/s^2."""

N_AXES = 3
"""Number of translational axes."""

N_STATES = 9
"""Size of the extended state ``x_e = [x_i, p, v]``."""

_SYMMETRY_RTOL = 1e-9  # relative asymmetry tolerated in P and Q: round-off level of a 9x9 solve


def _frozen(array: ArrayLike) -> FloatArray:
    """Return a read-only float64 copy of ``array``."""
    out = np.array(array, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


def _format_value(value: object) -> str:
    """Render a user value for an error message (arrays on one line)."""
    if isinstance(value, np.ndarray):
        return np.array2string(value, separator=", ", max_line_width=10_000)
    return repr(value)


def positive_number(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Validate a finite real number that must be positive (or non-negative).

    Args:
        name: Field name used in the error message.
        value: Value to check.
        allow_zero: Accept 0 as well.

    Returns:
        ``value`` as a Python float.

    Raises:
        ValueError: If ``value`` is not a finite number in the allowed range.

    Example:
        >>> positive_number("mass_kg", -1.0)
        Traceback (most recent call last):
        ...
        ValueError: mass_kg = -1.0: must be a finite number > 0
    """
    bound = ">= 0" if allow_zero else "> 0"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}: must be a finite number {bound}") from None
    if not math.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        raise ValueError(f"{name} = {value!r}: must be a finite number {bound}")
    return number


def gain_vector(name: str, value: ArrayLike) -> FloatArray:
    """Validate a diagonal gain given as a scalar (same on all axes) or a vector (3,).

    Args:
        name: Field name used in the error message.
        value: Scalar or array of shape (3,), finite. The sign is not restricted, so that unstable
            designs can be analysed.

    Returns:
        Read-only float64 array of shape (3,).

    Raises:
        ValueError: On a wrong shape or a non-finite entry.
    """
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        array = np.full(N_AXES, float(array))
    if array.shape != (N_AXES,) or not np.all(np.isfinite(array)):
        raise ValueError(
            f"{name} = {_format_value(np.asarray(value))}: must be a finite scalar or a vector "
            f"of shape ({N_AXES},) (the diagonal of the gain matrix)"
        )
    return _frozen(array)


def square_matrix(name: str, value: ArrayLike, size: int = N_STATES) -> FloatArray:
    """Validate a finite square matrix of the given size.

    Args:
        name: Field name used in the error message.
        value: Array of shape (size, size).
        size: Required number of rows and columns.

    Returns:
        Read-only float64 array of shape (size, size).

    Raises:
        ValueError: On a wrong shape or a non-finite entry.
    """
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size, size) or not np.all(np.isfinite(array)):
        raise ValueError(
            f"{name} with shape {array.shape}: must be a finite matrix of shape ({size}, {size})"
        )
    return _frozen(array)


def predictor_gain_matrix(predictor_gain: ArrayLike) -> FloatArray:
    """Expand the predictor injection gain (paper's ``L`` in (27)) to a (9, 9) matrix.

    Args:
        predictor_gain: Scalar ``l >= 0`` (meaning ``l * I9``, 1/s) or a finite (9, 9) matrix.

    Returns:
        Read-only (9, 9) matrix, 1/s.

    Raises:
        ValueError: On a negative or non-finite scalar, or a matrix of the wrong shape.

    Example:
        >>> predictor_gain_matrix(10.0)[0, 0], predictor_gain_matrix(10.0)[0, 1]
        (np.float64(10.0), np.float64(0.0))
    """
    if np.ndim(predictor_gain) == 0:
        gain = positive_number("predictor_gain", float(np.asarray(predictor_gain)), allow_zero=True)
        return _frozen(gain * np.eye(N_STATES))
    return square_matrix("predictor_gain", predictor_gain)


def dissipation_matrix(Q: ArrayLike) -> FloatArray:
    """Expand and validate the Lyapunov dissipation matrix ``Q = Q^T > 0`` (paper's Q, Sec. V-B).

    Args:
        Q: Scalar ``q > 0`` (meaning ``q * I9``) or a symmetric positive definite (9, 9) matrix.

    Returns:
        Read-only (9, 9) matrix.

    Raises:
        ValueError: If ``Q`` is not a positive scalar or a symmetric positive definite matrix.
    """
    if np.ndim(Q) == 0:
        return _frozen(positive_number("Q", float(np.asarray(Q))) * np.eye(N_STATES))
    matrix = square_matrix("Q", Q)
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=_SYMMETRY_RTOL * np.abs(matrix).max()):
        raise ValueError("Q is not symmetric: must be a symmetric positive definite (9, 9) matrix")
    min_eig = float(np.linalg.eigvalsh(matrix).min())
    if min_eig <= 0:
        raise ValueError(
            f"Q has minimum eigenvalue {min_eig:.6g}: must be symmetric positive definite"
        )
    return matrix


def si_gains_from_normalised(
    K: ArrayLike, mass_kg: float, g: float = STANDARD_GRAVITY
) -> FloatArray:
    """Convert weight-normalised position gains to SI gains, ``K_SI = m g K``.

    The paper's gains (``K_P = 0.377, K_I = 0.129, K_D = 0.202``) are read as normalised by the
    weight ``m g`` (paper notes §1, reading (b)).

    Args:
        K: Normalised gain, scalar or (3,): 1/m for K_P, 1/(m s) for K_I, s/m for K_D.
        mass_kg: Vehicle mass m, kg.
        g: Gravitational acceleration, m/s^2.

    Returns:
        SI gain (3,): N/m for K_P, N/(m s) for K_I, N s/m for K_D.

    Example:
        >>> si_gains_from_normalised(0.377, mass_kg=1.0).round(4)
        array([3.6984, 3.6984, 3.6984])
    """
    mass = positive_number("mass_kg", mass_kg)
    gravity = positive_number("g", g)
    return _frozen(mass * gravity * gain_vector("K", K))


def normalised_gains_from_si(
    K_si: ArrayLike, mass_kg: float, g: float = STANDARD_GRAVITY
) -> FloatArray:
    """Inverse of :func:`si_gains_from_normalised`, ``K = K_SI / (m g)``.

    Args:
        K_si: SI gain, scalar or (3,).
        mass_kg: Vehicle mass m, kg.
        g: Gravitational acceleration, m/s^2.

    Returns:
        Normalised gain (3,).

    Example:
        >>> normalised_gains_from_si(9.81, mass_kg=2.0)
        array([0.5, 0.5, 0.5])
    """
    mass = positive_number("mass_kg", mass_kg)
    gravity = positive_number("g", g)
    return _frozen(gain_vector("K_si", K_si) / (mass * gravity))


@dataclass(frozen=True)
class ReferenceModel:
    """Closed-loop reference model (21) of the baseline PID position loop.

    ``x_e' = A_ref x_e + B_ref r + B_e (u_ad + phi^T theta)``, with ``x_e = [x_i, p, v]`` (9,),
    ``r = [p_d, v_d, a_d]`` (9,) and the force input in N.

    Attributes:
        A_ref: (9, 9) state matrix ``[[0, I, 0], [0, 0, I], [-K_I/m, -K_P/m, -K_D/m]]``.
        B_ref: (9, 9) reference input matrix ``[[-I, 0, 0], [0, 0, 0], [K_P/m, K_D/m, I]]``
            (first block -I, not -I/m: paper notes §4).
        B_e: (9, 3) force input matrix ``[0; 0; I/m]``, 1/kg.
        mass_kg: Vehicle mass, kg.
        K_I: Integral gain diagonal (3,), N/(m s).
        K_P: Proportional gain diagonal (3,), N/m.
        K_D: Derivative gain diagonal (3,), N s/m.
    """

    A_ref: FloatArray
    B_ref: FloatArray
    B_e: FloatArray
    mass_kg: float
    K_I: FloatArray
    K_P: FloatArray
    K_D: FloatArray


def reference_model(
    mass_kg: float, K_I: ArrayLike, K_P: ArrayLike, K_D: ArrayLike
) -> ReferenceModel:
    """Build the reference model (21) from the SI baseline gains.

    Args:
        mass_kg: Vehicle mass m, kg.
        K_I: Integral gain, scalar or (3,), N/(m s).
        K_P: Proportional gain, scalar or (3,), N/m.
        K_D: Derivative gain, scalar or (3,), N s/m.

    Returns:
        The :class:`ReferenceModel`.

    Raises:
        ValueError: On a non-positive mass or a malformed gain.

    Example:
        >>> model = reference_model(1.0, K_I=1.0, K_P=3.0, K_D=3.0)
        >>> np.poly(model.A_ref[0::3, 0::3]).round(6)  # per-axis m s^3 + K_D s^2 + K_P s + K_I
        array([1., 3., 3., 1.])
    """
    mass = positive_number("mass_kg", mass_kg)
    k_i, k_p, k_d = gain_vector("K_I", K_I), gain_vector("K_P", K_P), gain_vector("K_D", K_D)
    eye, zero = np.eye(N_AXES), np.zeros((N_AXES, N_AXES))
    A_ref = np.block(
        [
            [zero, eye, zero],
            [zero, zero, eye],
            [-np.diag(k_i) / mass, -np.diag(k_p) / mass, -np.diag(k_d) / mass],
        ]
    )
    B_ref = np.block(
        [
            [-eye, zero, zero],
            [zero, zero, zero],
            [np.diag(k_p) / mass, np.diag(k_d) / mass, eye],
        ]
    )
    B_e = np.vstack([zero, zero, eye / mass])
    return ReferenceModel(
        A_ref=_frozen(A_ref),
        B_ref=_frozen(B_ref),
        B_e=_frozen(B_e),
        mass_kg=mass,
        K_I=k_i,
        K_P=k_p,
        K_D=k_d,
    )


def lyapunov_solution(A_cl: ArrayLike, Q: ArrayLike) -> FloatArray:
    """Solve ``P A_cl + A_cl^T P = -Q`` without checking the result.

    Args:
        A_cl: (n, n) state matrix.
        Q: (n, n) right-hand side.

    Returns:
        The symmetrised solution P (n, n). It is positive definite only if ``A_cl`` is Hurwitz and Q
        is positive definite; use :func:`lyapunov_P` for the checked version.

    Raises:
        numpy.linalg.LinAlgError: If the equation is singular (``λ_i + λ_j = 0`` for two
            eigenvalues of A_cl).
    """
    a = np.asarray(A_cl, dtype=np.float64)
    # scipy solves a X + X a^H = q; with a = A_cl^T this is the equation above.
    P = scipy.linalg.solve_continuous_lyapunov(a.T, -np.asarray(Q, dtype=np.float64))
    if not np.all(np.isfinite(P)):
        raise np.linalg.LinAlgError("Lyapunov equation is singular: A_cl has eigenvalues λi = -λj")
    return _frozen(0.5 * (P + P.T))


def lyapunov_P(A_ref: ArrayLike, predictor_gain: ArrayLike, Q: ArrayLike) -> FloatArray:
    """Solve the predictor's Lyapunov equation ``P (A_ref - L) + (A_ref - L)^T P = -Q`` (Sec. V-B).

    Args:
        A_ref: (9, 9) reference model state matrix, 1/s.
        predictor_gain: The paper's ``L`` in (27): scalar ``l`` (meaning ``l * I9``) or (9, 9), 1/s.
        Q: Dissipation matrix: scalar ``q > 0`` (meaning ``q * I9``) or symmetric PD (9, 9).

    Returns:
        P = P^T > 0, (9, 9).

    Raises:
        ValueError: On malformed inputs, or if P is not positive definite (then ``A_ref - L`` is
            not Hurwitz).

    Example:
        >>> model = reference_model(1.0, K_I=1.0, K_P=3.0, K_D=3.0)
        >>> P = lyapunov_P(model.A_ref, 10.0, 1.0)
        >>> bool(np.linalg.eigvalsh(P).min() > 0)
        True
    """
    A_cl = square_matrix("A_ref", A_ref) - predictor_gain_matrix(predictor_gain)
    try:
        P = lyapunov_solution(A_cl, dissipation_matrix(Q))
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError) as error:
        raise ValueError(
            f"P: no unique solution ({error}); A_ref - predictor_gain must be Hurwitz"
        ) from error
    min_eig = float(np.linalg.eigvalsh(P).min())
    if not min_eig > 0:
        raise ValueError(
            f"P has minimum eigenvalue {min_eig:.6g}: must be positive definite; "
            "A_ref - predictor_gain is not Hurwitz"
        )
    return P


@dataclass(frozen=True)
class DiscreteLTI:
    """Zero-order-hold discretisation ``x[k+1] = state_matrix x[k] + input_matrix u[k]``.

    Attributes:
        state_matrix: (n, n) ``expm(A Ts)``.
        input_matrix: (n, m) ``int_0^Ts expm(A s) ds B``.
        sample_period_s: Ts, s.
    """

    state_matrix: FloatArray
    input_matrix: FloatArray
    sample_period_s: float


def zoh_discretize(A: ArrayLike, B: ArrayLike, Ts: float) -> DiscreteLTI:
    """Exact zero-order-hold discretisation by the augmented-matrix exponential.

    ``expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]]``, which needs no inverse of A (A may be
    singular, as for the double integrator).

    Args:
        A: (n, n) continuous state matrix.
        B: (n, m) continuous input matrix.
        Ts: Sample period, s.

    Returns:
        The :class:`DiscreteLTI`.

    Example:
        >>> zoh = zoh_discretize([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.1)
        >>> zoh.input_matrix.round(6).tolist()  # [Ts^2/2, Ts]
        [[0.005], [0.1]]
    """
    period = positive_number("Ts", Ts)
    a = np.atleast_2d(np.asarray(A, dtype=np.float64))
    b = np.asarray(B, dtype=np.float64).reshape(a.shape[0], -1)
    n, m = b.shape
    if a.shape != (n, n):
        raise ValueError(f"A with shape {a.shape}: must be square with as many rows as B ({n})")
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = a
    augmented[:n, n:] = b
    exponential = scipy.linalg.expm(augmented * period)
    return DiscreteLTI(
        state_matrix=_frozen(exponential[:n, :n]),
        input_matrix=_frozen(exponential[:n, n:]),
        sample_period_s=period,
    )


@dataclass(frozen=True)
class DiscretePredictor:
    """Exact sampled version of the predictor error dynamics ``e' = (A_ref - L) e + w``.

    With the input ``w`` held over a sample, ``e[k+1] = Phi e[k] + Gamma_d w[k]``; the predictor
    (27) itself is
    ``xhat[k+1] = Phi xhat[k] + Gamma_d (B_e (u_ad + phi^T thetahat) + B_ref r + L x)[k]``.

    Attributes:
        Phi: (9, 9) ``expm((A_ref - L) Ts)``.
        Gamma_d: (9, 9) ``int_0^Ts expm((A_ref - L) s) ds``, s.
        sample_period_s: Ts, s.
    """

    Phi: FloatArray
    Gamma_d: FloatArray
    sample_period_s: float


def discretize_predictor(
    A_ref: ArrayLike, predictor_gain: ArrayLike, Ts: float
) -> DiscretePredictor:
    """Discretise the predictor (27) exactly with a zero-order hold on its inputs.

    Args:
        A_ref: (9, 9) reference model state matrix, 1/s.
        predictor_gain: The paper's ``L``: scalar (meaning ``l * I9``) or (9, 9), 1/s.
        Ts: Controller sample period, s.

    Returns:
        The :class:`DiscretePredictor`.

    Example:
        >>> model = reference_model(1.0, K_I=1.0, K_P=3.0, K_D=3.0)
        >>> pred = discretize_predictor(model.A_ref, 10.0, 0.01)
        >>> bool(np.abs(np.linalg.eigvals(pred.Phi)).max() < 1)
        True
    """
    A_cl = square_matrix("A_ref", A_ref) - predictor_gain_matrix(predictor_gain)
    zoh = zoh_discretize(A_cl, np.eye(N_STATES), Ts)
    return DiscretePredictor(
        Phi=zoh.state_matrix, Gamma_d=zoh.input_matrix, sample_period_s=zoh.sample_period_s
    )


@dataclass(frozen=True)
class DiscreteFilter:
    """Exact sampled low-pass filter (29), ``u_ad' = -ω_f (u_ad + sigma)``, ``C(s) = ω_f/(s+ω_f)``.

    ``u_ad[k+1] = pole * u_ad[k] + input_gain * sigma[k]`` with ``sigma = phi^T thetahat`` held.

    Attributes:
        pole: ``a_f = exp(-omega_f Ts)``, dimensionless.
        input_gain: ``-(1 - a_f)``, dimensionless.
        omega_f: Cut-off frequency, rad/s.
        sample_period_s: Ts, s.
    """

    pole: float
    input_gain: float
    omega_f: float
    sample_period_s: float

    def step(self, u_ad: ArrayLike, sigma: ArrayLike) -> FloatArray:
        """Advance the filter by one sample.

        Args:
            u_ad: Filter state (3,), N.
            sigma: Estimated uncertainty ``phi^T thetahat`` (3,), N, held over the sample.

        Returns:
            Next filter state (3,), N.
        """
        return self.pole * np.asarray(u_ad, dtype=np.float64) + self.input_gain * np.asarray(
            sigma, dtype=np.float64
        )


def discretize_filter(omega_f: float, Ts: float) -> DiscreteFilter:
    """Discretise the filter (29) exactly with a zero-order hold on ``phi^T thetahat``.

    Args:
        omega_f: Cut-off frequency ω_f, rad/s.
        Ts: Controller sample period, s.

    Returns:
        The :class:`DiscreteFilter`.

    Example:
        >>> f = discretize_filter(10.0, 0.01)
        >>> round(f.pole, 6), round(f.input_gain, 6)
        (0.904837, -0.095163)
    """
    cutoff = positive_number("omega_f", omega_f)
    period = positive_number("Ts", Ts)
    one_minus_pole = -math.expm1(-cutoff * period)  # 1 - exp(-ω_f Ts) without cancellation
    return DiscreteFilter(
        pole=math.exp(-cutoff * period),
        input_gain=-one_minus_pole,
        omega_f=cutoff,
        sample_period_s=period,
    )
