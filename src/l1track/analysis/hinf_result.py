"""The closed loop of given PID gains in the H-infinity tuning: S and Q, their norms, the result.

For a per-axis plant and the choices of :mod:`l1track.analysis.hinf_types`, ``_Problem``
holds everything fixed during one synthesis as polynomials and evaluates ``||W_S S||_inf``,
``||W_Q Q||_inf`` and the stacked norm of given gains; :class:`TuningResult` is what
:func:`~l1track.analysis.hinf_tuning.tune_baseline` and
:func:`~l1track.analysis.hinf_tuning.evaluate_gains` return, and
:meth:`TuningResult.loop_magnitudes` gives ``|S|`` and ``|Q|`` of a result and their bounds
(:func:`l1track.plotting.tuning.bode_figure` draws them; analysis does not import
matplotlib). The formulas are in the docstring of :mod:`l1track.analysis.hinf_tuning` and in
``docs/tuning.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import NDArray

from l1track.analysis.hinf_norm import (
    NormEstimate,
    frequency_bounds,
    hf_limit,
    log_grid,
    magnitude_fn,
    peak_magnitude,
    poly_add,
    poly_mul,
)
from l1track.analysis.hinf_types import (
    AxisPlant,
    ControlSignal,
    GainReading,
    Objective,
    PidGains,
    VelocityReference,
    WeightRole,
    _check_tf,
)
from l1track.analysis.weights import WeightSpec, makeweight

__all__ = ["LoopMagnitudes", "TuningResult"]

FloatArray = NDArray[np.float64]


def _weight_polys(spec: WeightSpec, role: WeightRole) -> tuple[FloatArray, FloatArray]:
    w = makeweight(spec.reciprocal() if role is WeightRole.UPPER_BOUND else spec)
    return np.asarray(w.num[0][0], dtype=np.float64), np.asarray(w.den[0][0], dtype=np.float64)


@dataclass(frozen=True)
class _Evaluation:
    gamma_S: float
    gamma_Q: float
    gamma_stacked: float
    peak_S_rad_s: float
    peak_Q_rad_s: float
    poles: NDArray[np.complex128]
    abscissa: float


@dataclass(frozen=True, kw_only=True, eq=False)
class _Problem:
    """Everything fixed during one synthesis, as polynomials."""

    plant: AxisPlant
    weights_S: WeightSpec
    weights_Q: WeightSpec
    weight_role: WeightRole
    velocity_reference: VelocityReference
    reference_filter_s: float
    control_signal: ControlSignal
    objective: Objective
    n_att: FloatArray = field(init=False)
    d_att: FloatArray = field(init=False)
    ws: tuple[FloatArray, FloatArray] = field(init=False)
    wq: tuple[FloatArray, FloatArray] = field(init=False)
    w_bounds: tuple[float, float] = field(init=False)
    _grids: dict[int, FloatArray] = field(init=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.reference_filter_s) and self.reference_filter_s >= 0.0):
            raise ValueError(
                f"reference_filter_s={self.reference_filter_s!r} is not allowed: need >= 0 [s]"
            )
        for name, enum_type in (
            ("weight_role", WeightRole),
            ("velocity_reference", VelocityReference),
            ("control_signal", ControlSignal),
            ("objective", Objective),
        ):
            if not isinstance(getattr(self, name), enum_type):
                raise ValueError(f"{name}={getattr(self, name)!r} must be a {enum_type.__name__}")
        n_att, d_att = _check_tf(self.plant.attitude_model, "attitude_model")
        object.__setattr__(self, "n_att", n_att)
        object.__setattr__(self, "d_att", d_att)
        object.__setattr__(self, "ws", _weight_polys(self.weights_S, self.weight_role))
        object.__setattr__(self, "wq", _weight_polys(self.weights_Q, self.weight_role))
        lo, hi = frequency_bounds([n_att, d_att, *self.ws, *self.wq])
        object.__setattr__(self, "w_bounds", (lo, hi))
        object.__setattr__(self, "_grids", {})  # base grid per points_per_decade (a cache)

    def characteristic(self, g: PidGains) -> FloatArray:
        """Closed-loop characteristic polynomial s^3 D_att + k N_att (K_D s^2 + K_P s + K_I)."""
        k = self.plant.input_gain
        return poly_add(
            poly_mul([1.0, 0.0, 0.0, 0.0], self.d_att),
            k * poly_mul(self.n_att, [g.K_D, g.K_P, g.K_I]),
        )

    def polys(self, g: PidGains) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(S_num, S_den, Q_num, Q_den); both denominators contain the characteristic polynomial."""
        k = self.plant.input_gain
        n, d = self.n_att, self.d_att
        char = self.characteristic(g)
        if self.velocity_reference is VelocityReference.ZERO:
            s_num = -poly_mul([1.0, 0.0, 0.0], poly_add(poly_mul([1.0, 0.0], d), k * g.K_D * n))
            q_num, s_den = poly_mul([g.K_P, g.K_I, 0.0, 0.0], d), char
        else:
            t_f = self.reference_filter_s
            filt = np.array([t_f, 1.0]) if t_f > 0.0 else np.array([1.0])
            s_den = poly_mul(filt, char)
            s_num = -poly_mul(
                [1.0, 0.0, 0.0, 0.0], poly_add(poly_mul(filt, d), k * g.K_D * t_f * n)
            )
            ff = poly_add(poly_mul([g.K_P, g.K_I], filt), np.array([g.K_D, 0.0, 0.0]))
            q_num = poly_mul(ff, [1.0, 0.0, 0.0], d)
        if self.control_signal is ControlSignal.DELIVERED:
            return s_num, s_den, poly_mul(q_num, n), poly_mul(s_den, d)
        return s_num, s_den, q_num, s_den

    def q_is_proper(self) -> bool:
        """Whether Q is proper (it is not for DERIVATIVE, T_f = 0 and the demanded u)."""
        _, _, q_num, q_den = self.polys(PidGains(1.0, 1.0, 1.0))
        return bool(q_num.size <= q_den.size)

    def weighted(self, g: PidGains) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Numerators and denominators of W_S S and W_Q Q."""
        s_num, s_den, q_num, q_den = self.polys(g)
        return (
            poly_mul(self.ws[0], s_num),
            poly_mul(self.ws[1], s_den),
            poly_mul(self.wq[0], q_num),
            poly_mul(self.wq[1], q_den),
        )

    def evaluate(
        self, g: PidGains, *, points_per_decade: int, refine: bool, need: str = "all"
    ) -> _Evaluation:
        """Gammas of ``g``; ``need`` = "cost" computes only what the objective needs."""
        a_num, a_den, b_num, b_den = self.weighted(g)
        poles = np.roots(self.characteristic(g)).astype(np.complex128)
        abscissa = float(np.max(poles.real))
        nan = math.nan
        if abscissa >= 0.0:
            return _Evaluation(math.inf, math.inf, math.inf, nan, nan, poles, abscissa)
        mags = np.abs(poles)
        lo, hi = self.w_bounds
        if 0.01 * mags.min() < lo or 100.0 * mags.max() > hi:
            lo, hi = min(lo, 0.01 * float(mags.min())), max(hi, 100.0 * float(mags.max()))
            base = log_grid(lo, hi, points_per_decade)
        else:
            if points_per_decade not in self._grids:
                self._grids[points_per_decade] = log_grid(lo, hi, points_per_decade)
            base = self._grids[points_per_decade]
        grid = np.unique(np.concatenate([base, mags[(mags > lo) & (mags < hi)]]))
        peak = functools.partial(peak_magnitude, grid=grid, refine=refine)
        stacked_only = need == "cost" and self.objective is Objective.STACKED
        est_s = est_q = NormEstimate(nan, nan)
        gamma_stacked = nan
        if not stacked_only:
            est_s = peak(magnitude_fn(a_num, a_den), hf_limit(a_num, a_den))
            est_q = peak(magnitude_fn(b_num, b_den), hf_limit(b_num, b_den))
        if need != "cost" or self.objective is Objective.STACKED:
            ms, mq = magnitude_fn(a_num, a_den), magnitude_fn(b_num, b_den)

            def stacked(w: FloatArray) -> FloatArray:
                out: FloatArray = np.hypot(ms(w), mq(w))
                return out

            hf = math.hypot(hf_limit(a_num, a_den), hf_limit(b_num, b_den))
            gamma_stacked = peak(stacked, hf).value
        return _Evaluation(
            est_s.value,
            est_q.value,
            gamma_stacked,
            est_s.peak_frequency_rad_s,
            est_q.peak_frequency_rad_s,
            poles,
            abscissa,
        )

    def cost(self, ev: _Evaluation) -> float:
        if self.objective is Objective.STACKED:
            return ev.gamma_stacked
        return max(ev.gamma_S, ev.gamma_Q)


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopMagnitudes:
    """|S| and |Q| of one closed loop on a frequency grid, with their bounds 1/|W_S|, 1/|W_Q|.

    Attributes:
        frequency_rad_s: the grid [rad/s], shape (N,).
        sensitivity: |S(jw)| from p_d to e_p [-], shape (N,).
        sensitivity_bound: 1/|W_S(jw)| (the requirement |S| <= it) [-], shape (N,).
        control: |Q(jw)| from p_d to u, shape (N,), in N/m (SI reading) or (m g)/m.
        control_bound: 1/|W_Q(jw)|, shape (N,), same units as ``control``.
    """

    frequency_rad_s: FloatArray
    sensitivity: FloatArray
    sensitivity_bound: FloatArray
    control: FloatArray
    control_bound: FloatArray


@dataclass(frozen=True, kw_only=True, eq=False)
class TuningResult:
    """Gains and achieved H-infinity levels of one synthesis (or one evaluation of given gains).

    Attributes:
        K_P, K_I, K_D: gains in the units of ``reading`` (see :class:`GainReading`).
        gamma_S: ||W_S S||_inf; the performance requirement is met iff gamma_S <= 1.
        gamma_Q: ||W_Q Q||_inf; the control-moderation requirement is met iff gamma_Q <= 1.
        gamma_stacked: ||[W_S S; W_Q Q]||_inf (the classical mixed-sensitivity norm).
        stable: whether the closed loop (with G_att) is Hurwitz.
        reading: units of the gains.
        plant: the per-axis plant used.
        weights_S, weights_Q: the Table I rows used.
        weight_role: how the rows enter the norms.
        velocity_reference, reference_filter_s: the stabilisation-scenario v_d and T_f [s].
        control_signal: which force Q ends at (demanded u, or delivered G_att u).
        objective: what the optimiser minimised.
        peak_frequency_S_rad_s, peak_frequency_Q_rad_s: where the two peaks are [rad/s]
            (``inf``: the high-frequency limit).
        closed_loop_poles: roots of the characteristic polynomial
            ``s^3 D_att + k N_att (K_D s^2 + K_P s + K_I)`` [rad/s] (the feedback loop only: not
            the reference filter, not the weights).
        gamma_S_check, gamma_Q_check: the same norms by Hamiltonian bisection
            (:func:`~l1track.analysis.hinf_norm.hinf_norm_hamiltonian`), or None when not
            computed.
        evaluations: cost evaluations spent by the optimiser (0 for
            :func:`~l1track.analysis.hinf_tuning.evaluate_gains`).
        n_starts: number of optimiser starts.
        seed: seed of the random extra starts.
    """

    K_P: float
    K_I: float
    K_D: float
    gamma_S: float
    gamma_Q: float
    gamma_stacked: float
    stable: bool
    reading: GainReading
    plant: AxisPlant
    weights_S: WeightSpec
    weights_Q: WeightSpec
    weight_role: WeightRole
    velocity_reference: VelocityReference
    reference_filter_s: float  # [s]
    control_signal: ControlSignal
    objective: Objective
    peak_frequency_S_rad_s: float  # [rad/s]
    peak_frequency_Q_rad_s: float  # [rad/s]
    closed_loop_poles: tuple[complex, ...]  # [rad/s]
    gamma_S_check: float | None
    gamma_Q_check: float | None
    evaluations: int
    n_starts: int
    seed: int

    @property
    def gamma(self) -> float:
        """The value of ``objective`` (max(gamma_S, gamma_Q), or gamma_stacked)."""
        if self.objective is Objective.STACKED:
            return self.gamma_stacked
        return max(self.gamma_S, self.gamma_Q)

    @property
    def meets_S(self) -> bool:
        """Performance requirement met (stable and gamma_S <= 1)."""
        return self.stable and self.gamma_S <= 1.0

    @property
    def meets_Q(self) -> bool:
        """Control-moderation requirement met (stable and gamma_Q <= 1)."""
        return self.stable and self.gamma_Q <= 1.0

    @property
    def gains(self) -> PidGains:
        """The gains in the units of ``reading``."""
        return PidGains(self.K_P, self.K_I, self.K_D)

    @property
    def si_gains(self) -> PidGains:
        """The gains in N/m, N/(m s), N s/m for ``plant.mass_kg``."""
        return self.plant.to_si(self.gains)

    @property
    def normalised_gains(self) -> PidGains:
        """The gains per unit weight m g (SI gain / (m g))."""
        return self.plant.to_normalised(self.gains)

    def loop_magnitudes(self, frequency_rad_s: FloatArray) -> LoopMagnitudes:
        """|S|, |Q| and their bounds on a frequency grid (what a Bode plot of the result shows).

        Args:
            frequency_rad_s: frequencies [rad/s], shape (N,), positive.

        Returns:
            A :class:`LoopMagnitudes`.

        Example:
            >>> import numpy as np
            >>> from l1track.analysis.hinf_tuning import PUBLISHED_GAINS, evaluate_gains
            >>> from l1track.analysis.lowfit import first_order_lag
            >>> r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0,
            ...                    attitude_model=first_order_lag(0.1), cross_check=False)
            >>> m = r.loop_magnitudes(np.geomspace(1e-3, 1e3, 2000))
            >>> bool(np.max(m.sensitivity / m.sensitivity_bound) <= r.gamma_S * 1.001)
            True
        """
        w = np.asarray(frequency_rad_s, dtype=np.float64)
        s = 1j * w
        problem = self._problem()
        s_num, s_den, q_num, q_den = problem.polys(self.gains)
        (ws_num, ws_den), (wq_num, wq_den) = problem.ws, problem.wq

        def mag(num: FloatArray, den: FloatArray) -> FloatArray:
            return np.asarray(np.abs(np.polyval(num, s) / np.polyval(den, s)), dtype=np.float64)

        return LoopMagnitudes(
            frequency_rad_s=w,
            sensitivity=mag(s_num, s_den),
            sensitivity_bound=mag(ws_den, ws_num),
            control=mag(q_num, q_den),
            control_bound=mag(wq_den, wq_num),
        )

    def _problem(self) -> _Problem:
        return _Problem(
            plant=self.plant,
            weights_S=self.weights_S,
            weights_Q=self.weights_Q,
            weight_role=self.weight_role,
            velocity_reference=self.velocity_reference,
            reference_filter_s=self.reference_filter_s,
            control_signal=self.control_signal,
            objective=self.objective,
        )

    def sensitivity(self) -> control.TransferFunction:
        """S(s), p_d -> e_p [-]."""
        s_num, s_den, _, _ = self._problem().polys(self.gains)
        return control.tf(s_num, s_den)

    def control_sensitivity(self) -> control.TransferFunction:
        """Q(s), p_d -> u [reading units of u per metre]."""
        _, _, q_num, q_den = self._problem().polys(self.gains)
        return control.tf(q_num, q_den)

    def to_dict(self) -> dict[str, object]:
        """Plain-type summary for JSON: gains in both units, gammas, verdicts, settings."""
        si, nz = self.si_gains, self.normalised_gains
        return {
            "K_P": self.K_P,
            "K_I": self.K_I,
            "K_D": self.K_D,
            "gamma_S": self.gamma_S,
            "gamma_Q": self.gamma_Q,
            "gamma_stacked": self.gamma_stacked,
            "stable": self.stable,
            "meets_S": self.meets_S,
            "meets_Q": self.meets_Q,
            "reading": self.reading.value,
            "mass_kg": self.plant.mass_kg,
            "gravity_m_s2": self.plant.gravity_m_s2,
            "gains_si": {"K_P": si.K_P, "K_I": si.K_I, "K_D": si.K_D},
            "gains_normalised": {"K_P": nz.K_P, "K_I": nz.K_I, "K_D": nz.K_D},
            "weights_S": dataclasses.asdict(self.weights_S),
            "weights_Q": dataclasses.asdict(self.weights_Q),
            "weight_role": self.weight_role.value,
            "velocity_reference": self.velocity_reference.value,
            "reference_filter_s": self.reference_filter_s,
            "control_signal": self.control_signal.value,
            "objective": self.objective.value,
            "peak_frequency_S_rad_s": self.peak_frequency_S_rad_s,
            "peak_frequency_Q_rad_s": self.peak_frequency_Q_rad_s,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.closed_loop_poles],
            "gamma_S_check": self.gamma_S_check,
            "gamma_Q_check": self.gamma_Q_check,
            "evaluations": self.evaluations,
            "n_starts": self.n_starts,
            "seed": self.seed,
        }
