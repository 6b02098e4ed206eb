"""Tests of the L1 design quantities: reference model, Lyapunov P, exact discretisations."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from l1track.control.l1_design import (
    discretize_filter,
    discretize_predictor,
    lyapunov_P,
    normalised_gains_from_si,
    predictor_gain_matrix,
    reference_model,
    si_gains_from_normalised,
    zoh_discretize,
)

MASS_KG = 1.0
# The paper's gains, weight-normalised (docs/paper-notes.md §1, reading (b)), converted to SI for
# m = 1 kg.
K_I = si_gains_from_normalised(0.129, MASS_KG)
K_P = si_gains_from_normalised(0.377, MASS_KG)
K_D = si_gains_from_normalised(0.202, MASS_KG)


def test_gain_conversion_round_trips_and_scales_by_weight() -> None:
    normalised = np.array([0.377, 0.4, 0.5])
    si = si_gains_from_normalised(normalised, mass_kg=1.3, g=9.81)
    # Exact arithmetic up to two float roundings.
    np.testing.assert_allclose(si, 1.3 * 9.81 * normalised, rtol=1e-15)
    np.testing.assert_allclose(normalised_gains_from_si(si, 1.3), normalised, rtol=1e-15)


def test_reference_model_blocks_and_characteristic_polynomial() -> None:
    model = reference_model(0.8, K_I=[1.0, 2.0, 3.0], K_P=[4.0, 5.0, 6.0], K_D=[7.0, 8.0, 9.0])
    assert model.A_ref.shape == (9, 9) and model.B_ref.shape == (9, 9)
    assert model.B_e.shape == (9, 3)
    np.testing.assert_array_equal(model.B_ref[0:3, 0:3], -np.eye(3))  # -I, not -I/m
    np.testing.assert_array_equal(model.B_e[6:9], np.eye(3) / 0.8)
    np.testing.assert_array_equal(model.B_ref[6:9, 6:9], np.eye(3))
    # Axis y: states (x_i, p, v) of y are indices 1, 4, 7; characteristic polynomial
    # s^3 + (K_D/m) s^2 + (K_P/m) s + K_I/m. Tolerance: eigenvalue round-off of a 3x3 matrix.
    axis = model.A_ref[np.ix_([1, 4, 7], [1, 4, 7])]
    np.testing.assert_allclose(np.poly(axis), [1.0, 8.0 / 0.8, 5.0 / 0.8, 2.0 / 0.8], rtol=1e-12)
    with pytest.raises(ValueError):
        model.A_ref[0, 0] = 1.0  # results are read-only


def test_reference_model_tracks_a_consistent_reference_with_zero_error() -> None:
    """x_e' = A_ref x_e + B_ref r vanishes at x_e = [x_i, p_d, v_d] with the integrator at rest."""
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    p_d, v_d, a_d = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -0.2]), np.zeros(3)
    state = np.concatenate([np.zeros(3), p_d, v_d])
    derivative = model.A_ref @ state + model.B_ref @ np.concatenate([p_d, v_d, a_d])
    # p' = v_d and v' = a_d = 0 on the reference; x_i' = p - p_d = 0. Round-off only.
    np.testing.assert_allclose(derivative, np.concatenate([np.zeros(3), v_d, a_d]), atol=1e-12)


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("mass_kg", {"mass_kg": -1.0, "K_I": 1.0, "K_P": 1.0, "K_D": 1.0}),
        ("mass_kg", {"mass_kg": math.nan, "K_I": 1.0, "K_P": 1.0, "K_D": 1.0}),
        ("K_P", {"mass_kg": 1.0, "K_I": 1.0, "K_P": [1.0, 2.0], "K_D": 1.0}),
        ("K_D", {"mass_kg": 1.0, "K_I": 1.0, "K_P": 1.0, "K_D": [1.0, math.inf, 1.0]}),
    ],
)
def test_reference_model_rejects_bad_inputs_naming_the_field(
    field: str, kwargs: dict[str, object]
) -> None:
    with pytest.raises(ValueError, match=rf"^{field} = "):
        reference_model(**kwargs)  # type: ignore[arg-type]


def test_validation_message_states_value_and_allowed_range() -> None:
    with pytest.raises(ValueError, match=r"^mass_kg = -1\.0: must be a finite number > 0$"):
        reference_model(-1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"^predictor_gain = -2\.0: must be a finite number >= 0$"):
        predictor_gain_matrix(-2.0)
    with pytest.raises(ValueError, match=r"^Ts = 0\.0: must be a finite number > 0$"):
        discretize_filter(10.0, 0.0)


@pytest.mark.parametrize("full_matrix", [False, True])
def test_lyapunov_P_solves_the_equation(full_matrix: bool) -> None:
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    rng = np.random.default_rng(7)
    gain = 10.0 * np.eye(9) + 0.5 * rng.standard_normal((9, 9)) if full_matrix else 10.0
    M = rng.standard_normal((9, 9))
    Q = M @ M.T + np.eye(9)
    P = lyapunov_P(model.A_ref, gain, Q)
    A_cl = model.A_ref - predictor_gain_matrix(gain)
    # Residual at round-off level of a 9x9 Bartels-Stewart solve with O(1)-O(10) entries.
    np.testing.assert_allclose(P @ A_cl + A_cl.T @ P, -Q, rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0


def test_lyapunov_P_scalar_Q_means_multiple_of_identity() -> None:
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    # Same linear equation, so identical up to round-off.
    np.testing.assert_allclose(
        lyapunov_P(model.A_ref, 10.0, 2.0),
        lyapunov_P(model.A_ref, 10.0, 2.0 * np.eye(9)),
        atol=1e-14,
    )


def test_lyapunov_P_refuses_unstable_predictor_and_bad_Q() -> None:
    unstable = reference_model(MASS_KG, K_I=0.129, K_P=0.377, K_D=0.202)  # K_D K_P < m K_I
    with pytest.raises(ValueError, match="not Hurwitz"):
        lyapunov_P(unstable.A_ref, 0.0, 1.0)
    stable = reference_model(MASS_KG, K_I, K_P, K_D)
    with pytest.raises(ValueError, match=r"^Q "):
        lyapunov_P(stable.A_ref, 10.0, -np.eye(9))
    with pytest.raises(ValueError, match=r"^Q = "):
        lyapunov_P(stable.A_ref, 10.0, 0.0)


@pytest.mark.parametrize("Ts", [0.001, 0.01, 0.05])
def test_discrete_predictor_matches_scipy_cont2discrete(Ts: float) -> None:
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    predictor = discretize_predictor(model.A_ref, 10.0, Ts)
    A_cl = model.A_ref - 10.0 * np.eye(9)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A_cl, np.eye(9), np.eye(9), np.zeros((9, 9))), Ts)
    # Two expm evaluations of the same augmented matrix: agreement to round-off.
    np.testing.assert_allclose(predictor.Phi, Ad, rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(predictor.Gamma_d, Bd, rtol=0.0, atol=1e-10)
    # Independent formula (A_cl is invertible here): Gamma_d = A_cl^{-1} (Phi - I).
    np.testing.assert_allclose(
        predictor.Gamma_d, np.linalg.solve(A_cl, predictor.Phi - np.eye(9)), rtol=0.0, atol=1e-10
    )


def test_zoh_of_double_integrator_is_exact() -> None:
    zoh = zoh_discretize([[0.0, 1.0], [0.0, 0.0]], [[0.0], [2.0]], 0.3)
    # Closed form [[1, T], [0, 1]], [b T^2 / 2, b T]; round-off only.
    np.testing.assert_allclose(zoh.state_matrix, [[1.0, 0.3], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(zoh.input_matrix, [[0.09], [0.6]], atol=1e-15)


@pytest.mark.parametrize(("omega_f", "Ts"), [(10.0, 0.01), (1.0, 0.002), (250.0, 0.01)])
def test_discrete_filter_matches_exact_ode_solution(omega_f: float, Ts: float) -> None:
    """u' = -ω_f (u + σ) with σ constant: u(t) = -σ + (u0 + σ) exp(-ω_f t)."""
    filt = discretize_filter(omega_f, Ts)
    sigma = np.array([0.7, -1.3, 2.0])
    u0 = np.array([-0.2, 0.4, 1.0])
    u = u0.copy()
    steps = 250
    for _ in range(steps):
        u = filt.step(u, sigma)
    exact = -sigma + (u0 + sigma) * math.exp(-omega_f * steps * Ts)
    # 250 exact steps: only round-off accumulates (a few ulp per step).
    np.testing.assert_allclose(u, exact, rtol=0.0, atol=1e-12)
    assert filt.pole == pytest.approx(math.exp(-omega_f * Ts), rel=1e-15)
    assert filt.input_gain == pytest.approx(filt.pole - 1.0, rel=1e-12)  # -(1 - a_f)
