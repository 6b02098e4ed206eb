"""Structured (fixed-order PID) mixed-sensitivity H-infinity tuning of the baseline controller.

Section VI-B of the paper tunes ``K_P, K_I, K_D`` of the baseline law (18)-(19) by structured
H-infinity synthesis on the uncertainty-free, per-axis model, with two frequency-domain
requirements shaped by the weights of Table I:

- performance: the sensitivity ``S`` from the position reference p_d to the error e_p = p - p_d;
- control moderation: the control sensitivity ``Q`` from p_d to the feedback force u.

Per axis the plant is ``p'' = k G_att(s) u`` with ``G_att`` the closed attitude loop (demanded ->
delivered horizontal force, dimensionless) and ``k`` the input gain of the gain reading
(:class:`GainReading`): ``k = 1/m`` when the gains are in SI units (u in newtons), ``k = g`` when
they are weight-normalised (u in units of m g, SI gain = m g K). With
``C(s) = K_P + K_I/s + K_D s`` the closed-loop characteristic polynomial is
``s^3 D_att + k N_att (K_D s^2 + K_P s + K_I)`` (G_att = N_att / D_att).

In the stabilisation scenario of the synthesis the acceleration feed-forward is zero; the velocity
reference of e_v = v - v_d is chosen by :class:`VelocityReference`:

- ``DERIVATIVE`` (default): v_d = s / (T_f s + 1) p_d, the reference differentiated through a
  first-order filter of time constant T_f (default 0.1 s). Then
  ``S = -s^3 ((T_f s + 1) D_att + k K_D T_f N_att) / ((T_f s + 1) char)`` (S ~ s^3 at low
  frequency, matching the order-3 W_S) and Q tends to ``K_P + K_D / T_f`` at high frequency.
  With T_f = 0 (exact derivative) Q ~ K_D s is improper and ||W_Q Q|| is infinite, unless Q
  ends at the delivered force (``ControlSignal.DELIVERED``: Q G_att instead of Q);
- ``ZERO``: v_d = 0, the D term acts on the measured velocity. Then
  ``S = -s^2 (s D_att + k K_D N_att) / char`` and ``Q = (K_P s + K_I) s^2 D_att / char``.

The cost (:class:`Objective`) is ``max(||W_S S||_inf, ||W_Q Q||_inf)`` (two separate
requirements, as systune treats tuning goals) or the stacked ``||[W_S S; W_Q Q]||_inf`` of
classical mixed sensitivity, minimised over log-gains by Nelder-Mead from a small deterministic
set of starts (unstable closed loops are penalised), followed by restarts from the best point.
H-infinity norms are computed on a dense logarithmic frequency grid (plus the closed-loop pole
magnitudes) and refined around the largest local maxima; the final result is cross-checked with
python-control's Hamiltonian bisection ``control.norm(sys, p="inf", method="scipy")``, which
does not need slycot (slycot is not installed here).

Which function of a Table I row enters the norm is :class:`WeightRole`: by default
(``UPPER_BOUND``) the Table I row is the *bound* on the closed-loop gain, as in MATLAB's
``TuningGoal.Gain(..., makeweight(...))``, so ``W = 1 / makeweight(row)`` and the bound is
``1/|W| = |makeweight(row)|``; ``WEIGHT`` takes the text literally (``W = makeweight(row)``),
which makes ``||W_S S||_inf >= 2`` for every controller because ``|S(j inf)| = 1``.

``docs/tuning.md`` explains these choices and reports what the synthesis gives for the two gain
readings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import control
import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from l1track.analysis.hinf_norm import NormEstimate, hinf_norm, hinf_norm_hamiltonian
from l1track.analysis.hinf_result import LoopMagnitudes, TuningResult, _Problem
from l1track.analysis.hinf_types import (
    DEFAULT_REFERENCE_FILTER_S,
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
    LowOrderFit,
    ModelStructure,
    SampledResponse,
    fit_low_order,
)
from l1track.analysis.weights import TABLE_I_WQ, TABLE_I_WS, WeightSpec

# The result and plant types (hinf_result, hinf_types) and the norms (hinf_norm) are re-exported:
# ``from l1track.analysis.hinf_tuning import ...`` gives the whole tuning API (docs/tuning.md).
__all__ = [
    "DEFAULT_REFERENCE_FILTER_S",
    "GRAVITY_M_S2",
    "PUBLISHED_GAINS",
    "TABLE_I_WQ",
    "TABLE_I_WS",
    "AttitudeModel",
    "AxisPlant",
    "ControlSignal",
    "GainReading",
    "LoopMagnitudes",
    "NormEstimate",
    "Objective",
    "PidGains",
    "TuningResult",
    "VelocityReference",
    "WeightRole",
    "evaluate_gains",
    "hinf_norm",
    "hinf_norm_hamiltonian",
    "tune_baseline",
]

FloatArray = NDArray[np.float64]

_UNSTABLE_PENALTY = 1e6  # cost offset of a closed loop that is not Hurwitz (gammas are far below)


#: What a caller may pass as G_att: a transfer function, a fit, or data to fit.
AttitudeModel: TypeAlias = control.TransferFunction | LowOrderFit | SampledResponse


def _attitude_tf(
    attitude_model: AttitudeModel, structure: ModelStructure, with_delay: bool
) -> control.TransferFunction:
    if isinstance(attitude_model, LowOrderFit):
        return attitude_model.transfer_function
    if isinstance(attitude_model, SampledResponse):
        fit = fit_low_order(
            attitude_model.t_s,
            attitude_model.u,
            attitude_model.y,
            structure=structure,
            with_delay=with_delay,
        )
        return fit.transfer_function
    return attitude_model


def _make_problem(
    *,
    mass_kg: float,
    attitude_model: AttitudeModel,
    reading: GainReading,
    weights_S: WeightSpec,
    weights_Q: WeightSpec,
    weight_role: WeightRole,
    velocity_reference: VelocityReference,
    reference_filter_s: float,
    control_signal: ControlSignal,
    objective: Objective,
    gravity_m_s2: float,
    attitude_structure: ModelStructure,
    attitude_with_delay: bool,
) -> _Problem:
    plant = AxisPlant(
        mass_kg=mass_kg,
        reading=reading,
        attitude_model=_attitude_tf(attitude_model, attitude_structure, attitude_with_delay),
        gravity_m_s2=gravity_m_s2,
    )
    return _Problem(
        plant=plant,
        weights_S=weights_S,
        weights_Q=weights_Q,
        weight_role=weight_role,
        velocity_reference=velocity_reference,
        reference_filter_s=reference_filter_s,
        control_signal=control_signal,
        objective=objective,
    )


def _result(
    problem: _Problem,
    gains: PidGains,
    *,
    cross_check: bool,
    evaluations: int,
    n_starts: int,
    seed: int,
) -> TuningResult:
    ev = problem.evaluate(gains, points_per_decade=200, refine=True)
    check_s: float | None = None
    check_q: float | None = None
    if cross_check and ev.abscissa < 0.0 and problem.q_is_proper():
        a_num, a_den, b_num, b_den = problem.weighted(gains)
        check_s = hinf_norm_hamiltonian(control.tf(a_num, a_den))
        check_q = hinf_norm_hamiltonian(control.tf(b_num, b_den))
    return TuningResult(
        K_P=gains.K_P,
        K_I=gains.K_I,
        K_D=gains.K_D,
        gamma_S=ev.gamma_S,
        gamma_Q=ev.gamma_Q,
        gamma_stacked=ev.gamma_stacked,
        stable=ev.abscissa < 0.0,
        reading=problem.plant.reading,
        plant=problem.plant,
        weights_S=problem.weights_S,
        weights_Q=problem.weights_Q,
        weight_role=problem.weight_role,
        velocity_reference=problem.velocity_reference,
        reference_filter_s=problem.reference_filter_s,
        control_signal=problem.control_signal,
        objective=problem.objective,
        peak_frequency_S_rad_s=ev.peak_S_rad_s,
        peak_frequency_Q_rad_s=ev.peak_Q_rad_s,
        closed_loop_poles=tuple(complex(p) for p in ev.poles),
        gamma_S_check=check_s,
        gamma_Q_check=check_q,
        evaluations=evaluations,
        n_starts=n_starts,
        seed=seed,
    )


def evaluate_gains(
    gains: PidGains,
    *,
    mass_kg: float,
    attitude_model: AttitudeModel,
    reading: GainReading = GainReading.WEIGHT_NORMALISED,
    weights_S: WeightSpec = TABLE_I_WS,
    weights_Q: WeightSpec = TABLE_I_WQ,
    weight_role: WeightRole = WeightRole.UPPER_BOUND,
    velocity_reference: VelocityReference = VelocityReference.DERIVATIVE,
    reference_filter_s: float = DEFAULT_REFERENCE_FILTER_S,
    control_signal: ControlSignal = ControlSignal.DEMANDED,
    objective: Objective = Objective.MAX,
    gravity_m_s2: float = GRAVITY_M_S2,
    attitude_structure: ModelStructure = ModelStructure.FIRST_ORDER,
    attitude_with_delay: bool = False,
    cross_check: bool = True,
) -> TuningResult:
    """gamma_S, gamma_Q and stability of given gains (no optimisation).

    Args:
        gains: the gains, in the units of ``reading``.
        mass_kg: vehicle mass [kg].
        attitude_model: G_att as a transfer function, a :class:`LowOrderFit`, or a
            :class:`SampledResponse` to fit with ``attitude_structure``/``attitude_with_delay``.
        reading: units of ``gains`` and of u.
        weights_S, weights_Q: Table I rows.
        weight_role: how the rows enter the norms.
        velocity_reference: v_d of the stabilisation scenario.
        reference_filter_s: T_f [s] of the ``DERIVATIVE`` velocity reference.
        control_signal: the force at the end of Q (demanded u or delivered G_att u).
        objective: which value ``TuningResult.gamma`` reports.
        gravity_m_s2: g [m/s^2].
        attitude_structure, attitude_with_delay: model fitted to a :class:`SampledResponse`.
        cross_check: also compute the norms by Hamiltonian bisection.

    Returns:
        A :class:`TuningResult` with ``evaluations == 0``.

    Example:
        >>> from l1track.analysis.lowfit import first_order_lag
        >>> r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=first_order_lag(0.08))
        >>> r.stable, round(r.gamma_S, 3), round(r.gamma_Q, 3), r.meets_S and r.meets_Q
        (True, 0.934, 0.959, True)
        >>> round(r.si_gains.K_P, 4)  # N/m for the 1 kg vehicle
        3.6984
    """
    problem = _make_problem(
        mass_kg=mass_kg,
        attitude_model=attitude_model,
        reading=reading,
        weights_S=weights_S,
        weights_Q=weights_Q,
        weight_role=weight_role,
        velocity_reference=velocity_reference,
        reference_filter_s=reference_filter_s,
        control_signal=control_signal,
        objective=objective,
        gravity_m_s2=gravity_m_s2,
        attitude_structure=attitude_structure,
        attitude_with_delay=attitude_with_delay,
    )
    return _result(problem, gains, cross_check=cross_check, evaluations=0, n_starts=0, seed=0)


def _deterministic_starts(input_gain: float) -> list[PidGains]:
    """Pole-placement starts for the rigid double integrator, bandwidths 1, 0.5, 2 rad/s.

    Two shapes: a triple pole at -w, and (s + w/3)(s^2 + 1.4 w s + w^2) (slower integral).
    """
    starts = []
    for shape in ("triple", "slow_integral"):
        for w in (1.0, 0.5, 2.0):
            if shape == "triple":
                c2, c1, c0 = 3.0 * w, 3.0 * w * w, w**3
            else:
                c2, c1, c0 = (1.4 + 1.0 / 3.0) * w, (1.0 + 1.4 / 3.0) * w * w, w**3 / 3.0
            starts.append(PidGains(K_P=c1 / input_gain, K_I=c0 / input_gain, K_D=c2 / input_gain))
    return starts


def tune_baseline(
    *,
    mass_kg: float,
    attitude_model: AttitudeModel,
    reading: GainReading = GainReading.WEIGHT_NORMALISED,
    weights_S: WeightSpec = TABLE_I_WS,
    weights_Q: WeightSpec = TABLE_I_WQ,
    starts: int | Sequence[PidGains] = 6,
    seed: int = 0,
    weight_role: WeightRole = WeightRole.UPPER_BOUND,
    velocity_reference: VelocityReference = VelocityReference.DERIVATIVE,
    reference_filter_s: float = DEFAULT_REFERENCE_FILTER_S,
    control_signal: ControlSignal = ControlSignal.DEMANDED,
    objective: Objective = Objective.MAX,
    gravity_m_s2: float = GRAVITY_M_S2,
    max_evaluations: int = 600,
    restarts: int = 2,
    points_per_decade: int = 30,
    attitude_structure: ModelStructure = ModelStructure.FIRST_ORDER,
    attitude_with_delay: bool = False,
    cross_check: bool = True,
) -> TuningResult:
    """Structured mixed-sensitivity H-infinity tuning of the baseline PID (18)-(19).

    Minimises ``max(||W_S S||_inf, ||W_Q Q||_inf)`` (or the stacked norm) over
    ``(K_P, K_I, K_D) > 0`` by Nelder-Mead on the log-gains (so positivity is built in), for the
    plant ``k G_att(s) / s^2``; closed loops that are not Hurwitz cost more than any stable one.
    The best of the starts is refined by ``restarts`` further Nelder-Mead runs from the
    incumbent, and the final gammas are recomputed on a 200-points-per-decade grid with bounded
    scalar refinement (and by Hamiltonian bisection when ``cross_check``).

    Args:
        mass_kg: vehicle mass [kg].
        attitude_model: G_att (demanded -> delivered horizontal force) as a transfer function,
            a :class:`LowOrderFit`, or a :class:`SampledResponse` to fit.
        reading: units of the gains and of u (SI, or per unit weight m g).
        weights_S, weights_Q: Table I rows (default: the paper's).
        starts: number of starts (the first six are deterministic pole placements at 1, 0.5 and
            2 rad/s; further ones are log-normal perturbations of them drawn with ``seed``), or
            explicit starting gains in the units of ``reading``.
        seed: seed of the extra random starts.
        weight_role: how a Table I row enters the norm (default: as the bound on the gain).
        velocity_reference: v_d of the stabilisation scenario (default: filtered derivative).
        reference_filter_s: T_f [s] of the ``DERIVATIVE`` velocity reference.
        control_signal: the force at the end of Q (default: the demanded u).
        objective: max of the two norms (systune-like) or the stacked norm (hinfstruct-like).
        gravity_m_s2: g [m/s^2] of the weight normalisation.
        max_evaluations: cost evaluations per Nelder-Mead run.
        restarts: Nelder-Mead restarts from the best point.
        points_per_decade: frequency-grid density during the optimisation.
        attitude_structure, attitude_with_delay: model fitted to a :class:`SampledResponse`.
        cross_check: compute the final norms also by Hamiltonian bisection.

    Returns:
        The tuned gains (in ``reading`` units), gamma_S, gamma_Q and stability.

    Raises:
        ValueError: for invalid inputs, or when ||W_Q Q||_inf is infinite for every gain
            (``DERIVATIVE`` with ``reference_filter_s == 0`` and the demanded u).

    Example:
        >>> from l1track.analysis.lowfit import first_order_lag
        >>> r = tune_baseline(mass_kg=1.0, attitude_model=first_order_lag(0.1), starts=1,
        ...                   max_evaluations=200, restarts=0, cross_check=False)
        >>> r.stable, r.meets_S, r.meets_Q
        (True, True, True)
    """
    problem = _make_problem(
        mass_kg=mass_kg,
        attitude_model=attitude_model,
        reading=reading,
        weights_S=weights_S,
        weights_Q=weights_Q,
        weight_role=weight_role,
        velocity_reference=velocity_reference,
        reference_filter_s=reference_filter_s,
        control_signal=control_signal,
        objective=objective,
        gravity_m_s2=gravity_m_s2,
        attitude_structure=attitude_structure,
        attitude_with_delay=attitude_with_delay,
    )
    if not problem.q_is_proper():
        raise ValueError(
            "reference_filter_s=0.0 with VelocityReference.DERIVATIVE and ControlSignal.DEMANDED "
            "makes Q improper (Q ~ K_D s at high frequency), so ||W_Q Q||_inf is infinite for "
            "every gain: use reference_filter_s > 0, ControlSignal.DELIVERED or "
            "VelocityReference.ZERO"
        )
    if max_evaluations < 10:
        raise ValueError(f"max_evaluations={max_evaluations!r} is not allowed: need >= 10")
    if restarts < 0:
        raise ValueError(f"restarts={restarts!r} is not allowed: need >= 0")
    if isinstance(starts, int):
        if starts < 1:
            raise ValueError(f"starts={starts!r} is not allowed: need >= 1")
        base = _deterministic_starts(problem.plant.input_gain)
        start_gains = base[:starts]
        rng = np.random.default_rng(seed)
        for i in range(starts - len(start_gains)):
            g = base[i % len(base)]
            f = np.exp(rng.normal(0.0, 0.7, size=3))
            start_gains.append(PidGains(g.K_P * f[0], g.K_I * f[1], g.K_D * f[2]))
    else:
        start_gains = list(starts)
        if not start_gains:
            raise ValueError("starts is an empty sequence: need at least one start")
        for g in start_gains:
            if not min(g.K_P, g.K_I, g.K_D) > 0.0:
                raise ValueError(f"start {g!r} is not allowed: all gains must be > 0")

    evaluations = 0

    def cost(x: FloatArray) -> float:
        nonlocal evaluations
        evaluations += 1
        if np.any(np.abs(x) > 50.0):  # gains beyond e^50: outside any sensible design
            return _UNSTABLE_PENALTY * 10.0
        g = PidGains(*(float(v) for v in np.exp(x)))
        ev = problem.evaluate(g, points_per_decade=points_per_decade, refine=False, need="cost")
        if ev.abscissa >= 0.0:
            return _UNSTABLE_PENALTY * (1.0 + min(ev.abscissa, 1e3))
        return problem.cost(ev)

    options = {"maxfev": max_evaluations, "xatol": 1e-5, "fatol": 1e-7}
    best_x: FloatArray | None = None
    best_f = math.inf
    for g in start_gains:
        sol = optimize.minimize(
            cost, np.log([g.K_P, g.K_I, g.K_D]), method="Nelder-Mead", options=options
        )
        if sol.fun < best_f:
            best_f, best_x = float(sol.fun), np.asarray(sol.x, dtype=np.float64)
    assert best_x is not None  # at least one start ran
    for _ in range(restarts):
        sol = optimize.minimize(cost, best_x, method="Nelder-Mead", options=options)
        if sol.fun < best_f:
            best_f, best_x = float(sol.fun), np.asarray(sol.x, dtype=np.float64)
    gains = PidGains(*(float(v) for v in np.exp(best_x)))
    return _result(
        problem,
        gains,
        cross_check=cross_check,
        evaluations=evaluations,
        n_starts=len(start_gains),
        seed=seed,
    )
