"""Tests of the stability checks: Routh vs Hurwitz, L1 norm, Lipschitz bound, the design report."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.signal

from l1track.analysis.l1_norm import (
    channel_l1_norms,
    critical_omega_f,
    drag_force_jacobian,
    drag_lipschitz_bound,
    g_realisation,
    l1_condition,
    l1_norm,
)
from l1track.analysis.stability import (
    DESIGN_CHECKS,
    Check,
    StabilityReport,
    UnstableDesignError,
    check_a_ref_hurwitz,
    check_attitude_gain,
    check_design,
    check_discrete_baseline,
)
from l1track.control.l1_design import reference_model, si_gains_from_normalised

MASS_KG = 1.0
K_P = si_gains_from_normalised(0.377, MASS_KG)
K_I = si_gains_from_normalised(0.129, MASS_KG)
K_D = si_gains_from_normalised(0.202, MASS_KG)

# The paper's tuning in the weight-normalised reading, with the projection bounds of the drag
# parameters used in the analysis (c_l_max in N s/m, c_q_max in N s^2/m^2, speed_max in m/s).
PAPER = {
    "mass_kg": MASS_KG,
    "K_P": K_P,
    "K_I": K_I,
    "K_D": K_D,
    "K_R": [2.8, 2.8, 17.2],
    "predictor_gain": 10.0,
    "Q": 1.0,
    "omega_f": 10.0,
    "Ts": 0.01,
    "c_l_max": 1.0,
    "c_q_max": 0.2,
    "speed_max": 5.0,
}


def _report(**changes: object) -> StabilityReport:
    return check_design(**{**PAPER, **changes})  # type: ignore[arg-type]


def _failed_names(report: StabilityReport) -> set[Check]:
    return {check.name for check in report.failed()}


# --- Theorem 1 ---------------------------------------------------------------------------------


def test_routh_condition_agrees_with_hurwitz_check_on_a_grid() -> None:
    values = [-0.5, 0.05, 0.3, 0.9, 2.7, 8.1]
    outcomes = set()
    for mass, k_i, k_p, k_d in itertools.product([0.3, 1.0, 2.5], values, values, values):
        routh_margin = k_d * k_p - mass * k_i
        if abs(routh_margin) < 1e-6 * max(1.0, mass * abs(k_i)):
            continue  # on the boundary the poles sit on the imaginary axis: no reliable sign
        routh = k_i > 0 and k_p > 0 and k_d > 0 and routh_margin > 0
        assert check_a_ref_hurwitz(mass, k_i, k_p, k_d).passed == routh, (mass, k_i, k_p, k_d)
        outcomes.add(routh)
    assert outcomes == {True, False}  # the grid exercises both sides


def test_one_unstable_axis_makes_a_ref_not_hurwitz() -> None:
    result = check_a_ref_hurwitz(MASS_KG, K_I, K_P, [K_D[0], K_D[1], 0.01])
    assert not result.passed
    assert result.value > 0
    assert "z: K_D K_P" in result.detail


def test_attitude_gain_condition() -> None:
    paper = check_attitude_gain([2.8, 2.8, 17.2])
    assert paper.passed
    assert paper.value == pytest.approx(5.6, rel=1e-12)  # diag(20, 20, 5.6): round-off only
    # diag(1, 1, 10) gives tr(K_R) I - K_R = diag(11, 11, 2): positive definite. A positive diagonal
    # K_R always passes; the condition needs k_i + k_j <= 0 for some pair to fail.
    assert check_attitude_gain([1.0, 1.0, 10.0]).passed
    failing = check_attitude_gain([1.0, 1.0, -2.0])
    assert not failing.passed
    assert failing.value == pytest.approx(-1.0, rel=1e-12)
    # Symmetric K_R: min eig(tr(K) I - K) = sum of the two smallest eigenvalues of K.
    rotation = scipy.linalg.expm(np.array([[0.0, -0.3, 0.2], [0.3, 0.0, -0.5], [-0.2, 0.5, 0.0]]))
    K = rotation @ np.diag([3.0, -3.5, 6.0]) @ rotation.T
    result = check_attitude_gain(0.5 * (K + K.T))
    assert not result.passed
    assert result.value == pytest.approx(-0.5, abs=1e-12)  # 3 - 3.5; round-off of a 3x3 eigvalsh


# --- sampled loops -------------------------------------------------------------------------------


def test_discrete_baseline_matches_cont2discrete_and_detects_sampling_instability() -> None:
    result = check_discrete_baseline(MASS_KG, K_I, K_P, K_D, 0.01)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    B = np.array([[0.0], [0.0], [1.0 / MASS_KG]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(3), np.zeros((3, 1))), 0.01)
    closed = Ad - Bd @ np.array([[K_I[0], K_P[0], K_D[0]]])
    # Same per-axis loop computed independently: round-off only.
    assert result.value == pytest.approx(np.abs(np.linalg.eigvals(closed)).max(), abs=1e-12)
    assert result.passed
    # A derivative gain with K_D Ts / m = 3 is Hurwitz in continuous time but unstable sampled.
    k_d = 300.0
    assert check_a_ref_hurwitz(MASS_KG, K_I, K_P, k_d).passed
    assert not check_discrete_baseline(MASS_KG, K_I, K_P, k_d, 0.01).passed


# --- L1 norm ------------------------------------------------------------------------------------

# The L1 norm integrates |g| on a sampled grid: trapezoid error about 2e-5 relative (docstring), so
# closed forms are compared at 1e-4 relative.
L1_RTOL = 1e-4


@pytest.mark.parametrize(("gain", "pole"), [(3.0, 2.0), (0.5, 0.01), (7.0, 300.0)])
def test_l1_norm_of_first_order_system_is_k_over_a(gain: float, pole: float) -> None:
    assert l1_norm([[-pole]], [[1.0]], [[gain]]) == pytest.approx(gain / pole, rel=L1_RTOL)


def test_l1_norm_counts_the_feedthrough_impulse() -> None:
    # s / (s + a) = 1 - a / (s + a): the Dirac impulse has mass 1, the tail a / a = 1.
    assert l1_norm([[-4.0]], [[1.0]], [[-4.0]], [[1.0]]) == pytest.approx(2.0, rel=L1_RTOL)


@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.4])
def test_l1_norm_of_lightly_damped_second_order_system(zeta: float) -> None:
    omega = 3.0
    A = [[0.0, 1.0], [-(omega**2), -2.0 * zeta * omega]]
    B, C = [[0.0], [omega**2]], [[1.0, 0.0]]
    norm = l1_norm(A, B, C)
    # Closed form: sum of the lobes of e^(-σt) sin(ω_d t), = coth(π ζ / (2 sqrt(1 - ζ^2))).
    exact = 1.0 / math.tanh(math.pi * zeta / (2.0 * math.sqrt(1.0 - zeta**2)))
    assert norm == pytest.approx(exact, rel=3 * L1_RTOL)  # slower decay: more lobes, 3x looser
    # Theory: ||G||_L1 >= ||G||_Hinf >= |G(0)|, with H-infinity 1/(2 ζ sqrt(1 - ζ^2)), DC gain 1.
    h_infinity = 1.0 / (2.0 * zeta * math.sqrt(1.0 - zeta**2))
    assert norm > h_infinity > 1.0


def test_l1_norm_is_infinite_for_unstable_systems() -> None:
    assert l1_norm([[0.1]], [[1.0]], [[1.0]]) == math.inf
    assert l1_norm([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]]) == math.inf


def test_l1_norm_of_G_agrees_with_scipy_impulse_and_simpson() -> None:
    """Independent computation: scipy.signal.impulse per input channel, Simpson's rule."""
    scale = np.array([1.0, 1.3, 0.7])  # different axes, so the maximum over rows matters
    model = reference_model(MASS_KG, K_I * scale, K_P * scale, K_D * scale**0.5)
    system = g_realisation(model.A_ref, model.B_e, 10.0)
    times = np.linspace(0.0, 120.0, 48_001)  # slowest pole about -0.3 1/s: e^-36 at 120 s
    independent = np.empty((9, 3))
    for j in range(3):
        single = (system.A, system.B[:, [j]], system.C, system.D[:, [j]])
        t, y = scipy.signal.impulse(single, T=times)
        independent[:, j] = scipy.integrate.simpson(np.abs(y), x=t, axis=0)
    norms = channel_l1_norms(system.A, system.B, system.C)
    # Off-diagonal channels are exactly zero (decoupled axes); the others agree to the two rules'
    # discretisation errors (Simpson on kinks of |g|, trapezoid on the sampled grid): 1e-3.
    np.testing.assert_allclose(norms, independent, rtol=1e-3, atol=1e-12)
    assert l1_norm(system.A, system.B, system.C) == pytest.approx(
        independent.sum(axis=1).max(), rel=1e-3
    )


def test_g_realisation_frequency_response() -> None:
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    omega_f = 10.0
    system = g_realisation(model.A_ref, model.B_e, omega_f)
    for omega in [0.1, 1.0, 7.0, 100.0]:
        s = 1j * omega
        from_realisation = system.C @ np.linalg.solve(s * np.eye(12) - system.A, system.B)
        H = np.linalg.solve(s * np.eye(9) - model.A_ref, model.B_e)
        # Two solves of well-conditioned complex systems: round-off only.
        np.testing.assert_allclose(from_realisation, H * s / (s + omega_f), rtol=1e-10, atol=1e-14)


# --- Lipschitz bound ------------------------------------------------------------------------------


def test_lipschitz_bound_is_the_exact_max_of_the_jacobian_norm() -> None:
    c_l, c_q, speed = 0.8, 0.3, 4.0

    def negative_norm(angles: np.ndarray) -> float:
        theta, psi = angles
        v = speed * np.array(
            [np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi), np.cos(theta)]
        )
        return -float(np.abs(drag_force_jacobian(v, c_l, c_q)).sum(axis=1).max())

    starts = itertools.product(np.linspace(0.1, 3.0, 7), np.linspace(0.0, 6.0, 7))
    best = min(
        -scipy.optimize.minimize(negative_norm, np.array(x0), method="Nelder-Mead").fun
        for x0 in starts
    )
    bound = drag_lipschitz_bound(c_l_max=c_l, c_q_max=c_q, speed_max=speed)
    assert bound == pytest.approx(best, rel=1e-6)  # Nelder-Mead converges to ~1e-8 relative
    assert bound <= c_l + c_q * speed * (1.0 + math.sqrt(3.0))  # the simpler bound is looser


def test_lipschitz_bound_holds_for_random_pairs() -> None:
    rng = np.random.default_rng(2024)
    c_l_max, c_q_max, speed_max = 1.0, 0.2, 5.0
    bound = drag_lipschitz_bound(c_l_max=c_l_max, c_q_max=c_q_max, speed_max=speed_max)
    worst = 0.0
    for _ in range(2000):
        v1, v2 = rng.standard_normal((2, 3))
        v1 *= speed_max * rng.uniform() ** (1 / 3) / np.linalg.norm(v1)
        v2 *= speed_max * rng.uniform() ** (1 / 3) / np.linalg.norm(v2)
        c_l, c_q = rng.uniform(0, c_l_max), rng.uniform(0, c_q_max)
        f1 = -c_l * v1 - c_q * np.linalg.norm(v1) * v1
        f2 = -c_l * v2 - c_q * np.linalg.norm(v2) * v2
        worst = max(worst, np.abs(f1 - f2).max() / np.abs(v1 - v2).max())
    assert worst <= bound
    assert worst > 0.5 * bound  # the bound is not vacuous


# --- the design report ----------------------------------------------------------------------------


def test_paper_tuning_passes_every_check() -> None:
    report = _report()
    assert report.passed, report.format()
    assert report.failed() == ()
    assert [c.name for c in report.checks] == list(DESIGN_CHECKS)
    l1 = report[Check.L1_NORM_CONDITION]
    assert 0 < l1.margin < 1
    assert l1.margin == pytest.approx(1.0 - l1.value, abs=1e-15)


def test_published_gains_read_as_si_fail_on_a_ref() -> None:
    report = _report(K_P=0.377, K_I=0.129, K_D=0.202)  # K_D K_P = 0.076 < m K_I = 0.129
    assert not report.passed
    assert Check.A_REF_HURWITZ in _failed_names(report)
    assert report[Check.A_REF_HURWITZ].value > 0
    with pytest.raises(UnstableDesignError, match="a_ref_hurwitz"):
        report.require_passed()


def test_attitude_gain_with_negative_entry_fails_only_that_check() -> None:
    report = _report(K_R=[1.0, 1.0, -2.0])
    assert _failed_names(report) == {Check.ATTITUDE_GAIN_PD}


def test_filter_beyond_nyquist_fails() -> None:
    report = _report(omega_f=400.0)  # π / 0.01 = 314 rad/s
    assert _failed_names(report) == {Check.FILTER_BELOW_NYQUIST}


def test_slow_filter_violates_the_l1_condition() -> None:
    report = _report(omega_f=5.0)
    assert _failed_names(report) == {Check.L1_NORM_CONDITION}
    assert report[Check.L1_NORM_CONDITION].margin < 0


def test_critical_omega_f_brackets_the_sign_change() -> None:
    model = reference_model(MASS_KG, K_I, K_P, K_D)
    bound = drag_lipschitz_bound(c_l_max=1.0, c_q_max=0.2, speed_max=5.0)
    critical = critical_omega_f(model.A_ref, model.B_e, lipschitz_bound=bound, points=25)
    assert critical is not None and 5.0 < critical < 10.0
    margins = [
        l1_condition(model.A_ref, model.B_e, omega_f=w, lipschitz_bound=bound).margin
        for w in (0.99 * critical, 1.01 * critical)
    ]
    assert margins[0] < 0 < margins[1]
    # Without uncertainty the condition never fails.
    assert critical_omega_f(model.A_ref, model.B_e, lipschitz_bound=0.0, points=5) is None


def test_report_serialises_to_strict_json_and_formats_a_table() -> None:
    report = _report(K_P=0.377, K_I=0.129, K_D=0.202, omega_f=400.0)
    data = json.loads(json.dumps(report.to_dict(), allow_nan=False))
    assert data["passed"] is False
    assert data["parameters"]["omega_f"] == 400.0
    names = [check["name"] for check in data["checks"] if not check["passed"]]
    assert "a_ref_hurwitz" in names and "filter_below_nyquist" in names
    table = report.format()
    assert len(table.splitlines()) == len(DESIGN_CHECKS) + 2  # header, one line each, overall
    assert "FAIL" in table and "overall: FAIL" in table


def test_check_design_rejects_malformed_inputs() -> None:
    with pytest.raises(ValueError, match=r"^mass_kg = -1\.0: must be a finite number > 0$"):
        _report(mass_kg=-1.0)
    with pytest.raises(ValueError, match=r"^speed_max = "):
        _report(speed_max=-5.0)
    with pytest.raises(ValueError, match=r"^predictor_gain with shape \(3, 3\)"):
        _report(predictor_gain=np.eye(3))
