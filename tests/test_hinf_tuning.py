"""Tests of the structured mixed-sensitivity H-infinity tuning of the baseline PID."""

from __future__ import annotations

import io
import itertools
import json
import math

import control
import numpy as np
import pytest
from matplotlib.figure import Figure

from l1track.analysis import hinf_tuning
from l1track.analysis.hinf_norm import hinf_norm, hinf_norm_hamiltonian
from l1track.analysis.hinf_result import TuningResult
from l1track.analysis.hinf_tuning import evaluate_gains, tune_baseline
from l1track.analysis.hinf_types import (
    GRAVITY_M_S2,
    PUBLISHED_GAINS,
    AxisPlant,
    ControlSignal,
    GainReading,
    Objective,
    PidGains,
    VelocityReference,
    WeightRole,
)
from l1track.analysis.lowfit import (
    ModelStructure,
    SampledResponse,
    first_order_lag,
    second_order_lag,
)
from l1track.analysis.weights import TABLE_I_WQ, TABLE_I_WS, makeweight
from l1track.plotting.tuning import bode_figure

NORMALISED = GainReading.WEIGHT_NORMALISED
LAG = first_order_lag(0.1)  # roll/pitch bandwidth of about 10 rad/s (paper notes §1b)
# Small optimiser budget for tests: one deterministic start, one restart.
FAST = {"starts": 1, "max_evaluations": 300, "restarts": 1}


def _weighted(result: TuningResult) -> tuple[control.TransferFunction, control.TransferFunction]:
    """W_S S and W_Q Q of a result built from public pieces (W = 1/makeweight(row))."""
    ws = 1 / makeweight(TABLE_I_WS)
    wq = 1 / makeweight(TABLE_I_WQ)
    return ws * result.sensitivity(), wq * result.control_sensitivity()


# --- H-infinity norm -------------------------------------------------------------------------


def test_hinf_norm_second_order_analytic() -> None:
    # |1/(s^2 + 2 zeta s + 1)| peaks at 1/(2 zeta sqrt(1 - zeta^2)) at w = sqrt(1 - 2 zeta^2).
    zeta = 0.05
    est = hinf_norm(control.tf([1.0], [1.0, 2 * zeta, 1.0]))
    np.testing.assert_allclose(est.value, 1 / (2 * zeta * math.sqrt(1 - zeta**2)), rtol=1e-9)
    np.testing.assert_allclose(est.peak_frequency_rad_s, math.sqrt(1 - 2 * zeta**2), rtol=1e-6)


def test_hinf_norm_special_cases() -> None:
    assert hinf_norm(control.tf([1.0], [1.0, -1.0])).value == math.inf  # unstable
    est = hinf_norm(control.tf([3.0, 1.0], [1.0, 1.0]))  # peak at infinity: |H(j inf)| = 3
    np.testing.assert_allclose(est.value, 3.0, rtol=1e-12)
    assert est.peak_frequency_rad_s == math.inf


def test_hinf_norm_matches_hamiltonian_on_random_systems() -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        poles = -rng.uniform(0.05, 5.0, 2) + 1j * rng.uniform(0.0, 10.0, 2)
        den = np.real(np.poly(np.concatenate([poles, poles.conj()])))
        num = rng.normal(size=rng.integers(1, 5))
        sys = control.tf(num, den)
        # The brief's tolerance (1e-3 relative); the two usually agree to about 1e-8.
        np.testing.assert_allclose(hinf_norm(sys).value, hinf_norm_hamiltonian(sys), rtol=1e-3)


@pytest.mark.parametrize(
    ("reading", "mass_kg", "velocity_reference"),
    [
        (NORMALISED, 1.0, VelocityReference.DERIVATIVE),
        (NORMALISED, 1.0, VelocityReference.ZERO),
        (GainReading.SI, 0.3, VelocityReference.DERIVATIVE),
    ],
)
def test_weighted_norms_match_hamiltonian(
    reading: GainReading, mass_kg: float, velocity_reference: VelocityReference
) -> None:
    r = evaluate_gains(
        PUBLISHED_GAINS,
        mass_kg=mass_kg,
        attitude_model=LAG,
        reading=reading,
        velocity_reference=velocity_reference,
    )
    assert r.stable and r.gamma_S_check is not None and r.gamma_Q_check is not None
    np.testing.assert_allclose(r.gamma_S, r.gamma_S_check, rtol=1e-3)
    np.testing.assert_allclose(r.gamma_Q, r.gamma_Q_check, rtol=1e-3)
    # And against W S, W Q assembled with python-control's own algebra.
    ws_s, wq_q = _weighted(r)
    np.testing.assert_allclose(r.gamma_S, hinf_norm_hamiltonian(ws_s.minreal()), rtol=1e-3)
    np.testing.assert_allclose(r.gamma_Q, hinf_norm_hamiltonian(wq_q.minreal()), rtol=1e-3)


# --- closed-loop algebra ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("velocity_reference", "filter_s", "signal"),
    [
        (VelocityReference.ZERO, 0.0, ControlSignal.DEMANDED),
        (VelocityReference.DERIVATIVE, 0.1, ControlSignal.DEMANDED),
        (VelocityReference.DERIVATIVE, 0.0, ControlSignal.DELIVERED),
    ],
)
def test_s_and_q_match_block_diagram(
    velocity_reference: VelocityReference, filter_s: float, signal: ControlSignal
) -> None:
    # u = -K_I/s (p - p_d) - K_P (p - p_d) - K_D (s p - F p_d),  p = k G_att / s^2 u,
    # with F = 0 (v_d = 0) or s / (T_f s + 1): built with python-control interconnections.
    g = PidGains(0.4, 0.15, 0.25)
    att = second_order_lag(12.0, 0.7, delay_s=0.02)
    r = evaluate_gains(
        g,
        mass_kg=0.8,
        attitude_model=att,
        reading=NORMALISED,
        velocity_reference=velocity_reference,
        reference_filter_s=filter_s,
        control_signal=signal,
        cross_check=False,
    )
    s = control.tf("s")
    plant = GRAVITY_M_S2 * att / s**2
    c_pi = g.K_P + g.K_I / s
    f = 0 * s if velocity_reference is VelocityReference.ZERO else s / (filter_s * s + 1)
    loop = plant * (c_pi + g.K_D * s)
    u_from_pd = (c_pi + g.K_D * f) / (1 + loop)
    sens = plant * u_from_pd - 1
    q = u_from_pd * att if signal is ControlSignal.DELIVERED else u_from_pd
    for w in (0.01, 0.3, 1.0, 4.0, 30.0):
        np.testing.assert_allclose(r.sensitivity()(1j * w), sens(1j * w), rtol=1e-9)
        np.testing.assert_allclose(r.control_sensitivity()(1j * w), q(1j * w), rtol=1e-9)


def test_routh_stability_boundary_without_lag() -> None:
    # G_att = 1: m s^3 + K_D s^2 + K_P s + K_I is Hurwitz iff m < K_D K_P / K_I = 0.590 kg.
    static = control.tf([1.0], [1.0])
    m_crit = 0.202 * 0.377 / 0.129
    kw = {"attitude_model": static, "reading": GainReading.SI, "cross_check": False}
    assert evaluate_gains(PUBLISHED_GAINS, mass_kg=0.99 * m_crit, **kw).stable
    unstable = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.01 * m_crit, **kw)
    assert not unstable.stable and unstable.gamma_S == math.inf


def test_si_at_inverse_g_equals_normalised() -> None:
    # The normalised reading is the SI reading with an effective mass 1/g (input gain g).
    a = evaluate_gains(PUBLISHED_GAINS, mass_kg=1 / GRAVITY_M_S2, attitude_model=LAG,
                       reading=GainReading.SI, cross_check=False)  # fmt: skip
    b = evaluate_gains(PUBLISHED_GAINS, mass_kg=2.0, attitude_model=LAG, cross_check=False)
    np.testing.assert_allclose([a.gamma_S, a.gamma_Q], [b.gamma_S, b.gamma_Q], rtol=1e-9)


def test_gain_unit_conversion() -> None:
    plant = AxisPlant(mass_kg=1.5, reading=NORMALISED, attitude_model=LAG)
    si = plant.to_si(PUBLISHED_GAINS)
    np.testing.assert_allclose(si.K_P, 0.377 * 1.5 * GRAVITY_M_S2, rtol=1e-12)
    r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.5, attitude_model=LAG, cross_check=False)
    d = r.to_dict()
    assert {"K_P", "K_I", "K_D", "gamma_S", "gamma_Q", "stable"} <= d.keys()
    np.testing.assert_allclose(d["gains_si"]["K_D"], 0.202 * 1.5 * GRAVITY_M_S2, rtol=1e-12)  # type: ignore[index]
    json.dumps(d)  # plain types only
    si_plant = AxisPlant(mass_kg=1.5, reading=GainReading.SI, attitude_model=LAG)
    np.testing.assert_allclose(si_plant.to_normalised(si).K_I, 0.129, rtol=1e-12)


# --- paper-specific facts (quoted in docs/tuning.md) -----------------------------------------


def test_literal_weights_cannot_be_met() -> None:
    # W_S = makeweight(Table I) literally: |W_S(j inf)| = 2 and |S(j inf)| = 1, so gamma_S >= 2.
    for g in (PUBLISHED_GAINS, PidGains(1.0, 0.3, 0.8), PidGains(0.1, 0.01, 0.1)):
        r = evaluate_gains(g, mass_kg=1.0, attitude_model=LAG, weight_role=WeightRole.WEIGHT,
                           cross_check=False)  # fmt: skip
        assert r.stable and r.gamma_S >= 2.0 - 1e-9


def test_published_gains_normalised_meet_table_i() -> None:
    # Weight-normalised, tau = 0.08 s, v_d = s/(0.1 s + 1) p_d: both requirements met.
    r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=first_order_lag(0.08))
    assert r.meets_S and r.meets_Q
    np.testing.assert_allclose([r.gamma_S, r.gamma_Q], [0.934, 0.959], atol=1e-3)
    # In SI units on a 0.3 kg vehicle they miss both by a factor > 4.
    si = evaluate_gains(PUBLISHED_GAINS, mass_kg=0.3, attitude_model=LAG, reading=GainReading.SI)
    assert si.stable and si.gamma_S > 4.0 and si.gamma_Q > 4.0


def test_improper_q_is_refused() -> None:
    with pytest.raises(ValueError, match="improper"):
        tune_baseline(mass_kg=1.0, attitude_model=LAG, reference_filter_s=0.0)
    r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=LAG, reference_filter_s=0.0)
    assert r.gamma_Q == math.inf and r.gamma_Q_check is None


def test_invalid_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="mass_kg"):
        tune_baseline(mass_kg=0.0, attitude_model=LAG)
    with pytest.raises(ValueError, match="right half-plane"):
        tune_baseline(mass_kg=1.0, attitude_model=control.tf([1.0], [0.1, -1.0]))
    with pytest.raises(ValueError, match="reference_filter_s"):
        tune_baseline(mass_kg=1.0, attitude_model=LAG, reference_filter_s=-0.1)
    with pytest.raises(ValueError, match="starts"):
        tune_baseline(mass_kg=1.0, attitude_model=LAG, starts=0)
    with pytest.raises(ValueError, match="must be > 0"):
        tune_baseline(mass_kg=1.0, attitude_model=LAG, starts=[PidGains(1.0, -1.0, 1.0)])


# --- synthesis -------------------------------------------------------------------------------


def _grid_best(**kw: object) -> float:
    """Brute force: max(gamma_S, gamma_Q) on a coarse log grid of gains (no optimiser).

    Uses the module's fast (grid + parabola) norm evaluation directly, white-box, to keep the
    11^3 evaluations within a second.
    """
    problem = hinf_tuning._make_problem(**{**_PROBLEM_DEFAULTS, **kw})  # type: ignore[arg-type]
    best = math.inf
    kp = np.geomspace(0.1, 0.6, 11)
    ki = np.geomspace(0.04, 0.4, 11)
    kd = np.geomspace(0.08, 0.5, 11)
    for p, i, d in itertools.product(kp, ki, kd):
        ev = problem.evaluate(PidGains(p, i, d), points_per_decade=30, refine=False)
        if ev.abscissa < 0.0:
            best = min(best, max(ev.gamma_S, ev.gamma_Q))
    return best


_PROBLEM_DEFAULTS: dict[str, object] = {
    "mass_kg": 1.0,
    "attitude_model": LAG,
    "reading": NORMALISED,
    "weights_S": TABLE_I_WS,
    "weights_Q": TABLE_I_WQ,
    "weight_role": WeightRole.UPPER_BOUND,
    "velocity_reference": VelocityReference.DERIVATIVE,
    "reference_filter_s": 0.1,
    "control_signal": ControlSignal.DEMANDED,
    "objective": Objective.MAX,
    "gravity_m_s2": GRAVITY_M_S2,
    "attitude_structure": ModelStructure.FIRST_ORDER,
    "attitude_with_delay": False,
}


def test_synthesis_beats_brute_force_grid() -> None:
    r = tune_baseline(mass_kg=1.0, attitude_model=LAG, **FAST)  # type: ignore[arg-type]
    grid = _grid_best()
    assert r.stable and all(p.real < 0 for p in r.closed_loop_poles)
    # The optimiser must be at least as good as the best grid point (grid spacing ~25 %, so the
    # grid optimum is typically a few per cent worse); 1e-3 allows for the norm tolerance.
    assert r.gamma <= grid * (1 + 1e-3), (r.gamma, grid)
    # At the minimax optimum the two requirements are equalised.
    np.testing.assert_allclose(r.gamma_S, r.gamma_Q, rtol=1e-2)
    assert r.meets_S and r.meets_Q
    np.testing.assert_allclose(r.gamma_S, r.gamma_S_check, rtol=1e-3)  # type: ignore[arg-type]
    # And it is a local minimum: small perturbations of the gains do not improve it.
    rng = np.random.default_rng(1)
    for _ in range(20):
        f = np.exp(rng.normal(0.0, 0.02, 3))
        g = PidGains(r.K_P * f[0], r.K_I * f[1], r.K_D * f[2])
        other = evaluate_gains(g, mass_kg=1.0, attitude_model=LAG, cross_check=False)
        assert other.gamma >= r.gamma * (1 - 1e-3)


def test_synthesis_is_deterministic_and_reading_invariant() -> None:
    a = tune_baseline(mass_kg=1.0, attitude_model=LAG, cross_check=False, **FAST)  # type: ignore[arg-type]
    b = tune_baseline(mass_kg=1.0, attitude_model=LAG, cross_check=False, **FAST)  # type: ignore[arg-type]
    assert a.gains == b.gains
    # The normalised result does not depend on the mass; only its SI conversion does.
    c = tune_baseline(mass_kg=2.0, attitude_model=LAG, cross_check=False, **FAST)  # type: ignore[arg-type]
    assert c.gains == a.gains
    np.testing.assert_allclose(c.si_gains.K_P, 2.0 * a.si_gains.K_P, rtol=1e-12)


def test_stacked_objective_and_sampled_attitude_model() -> None:
    t = np.arange(0.0, 1.5, 0.005)
    u = np.where(t >= 0.05, 1.0, 0.0)
    y = np.asarray(control.forced_response(LAG, t, u).outputs)
    data = SampledResponse(t_s=t, u=u, y=y)
    from_data = tune_baseline(mass_kg=1.0, attitude_model=data, cross_check=False, **FAST)  # type: ignore[arg-type]
    from_tf = tune_baseline(mass_kg=1.0, attitude_model=LAG, cross_check=False, **FAST)  # type: ignore[arg-type]
    # The identified lag equals the true one to ~1e-5, so the gains agree to the NM tolerance.
    np.testing.assert_allclose(
        [from_data.K_P, from_data.K_I, from_data.K_D],
        [from_tf.K_P, from_tf.K_I, from_tf.K_D],
        rtol=1e-2,
    )
    stacked = tune_baseline(mass_kg=1.0, attitude_model=LAG, objective=Objective.STACKED,
                            cross_check=False, **FAST)  # type: ignore[arg-type]  # fmt: skip
    # sqrt(a^2 + b^2) >= max(a, b) pointwise, so the stacked optimum is above the max optimum.
    assert stacked.gamma_stacked >= from_tf.gamma - 1e-6
    assert stacked.gamma == stacked.gamma_stacked


def test_bode_figure() -> None:
    r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=LAG, cross_check=False)
    fig = bode_figure(r, n_points=100)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert all(len(ax.get_lines()) == 2 for ax in fig.axes)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    assert buffer.getvalue()[:4] == b"\x89PNG"


def test_loop_magnitudes_peak_at_the_norms() -> None:
    """max |W S| and max |W Q| on a dense grid reach gamma_S and gamma_Q (the figure's data).

    Tolerance: the grid (20,000 points over 1e-4..1e4 rad/s) may miss the peak by < 0.5 %, and
    cannot exceed the norm by more than the norm's own relative accuracy (1e-3).
    """
    r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=LAG, cross_check=False)
    m = r.loop_magnitudes(np.geomspace(1e-4, 1e4, 20_000))
    for loop, bound, gamma in (
        (m.sensitivity, m.sensitivity_bound, r.gamma_S),
        (m.control, m.control_bound, r.gamma_Q),
    ):
        peak = float(np.max(loop / bound))
        assert gamma * 0.995 <= peak <= gamma * 1.001, (peak, gamma)
