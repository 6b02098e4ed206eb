"""Linearised hover loop of ONE horizontal axis, with the attitude lag, as the kernel flies it.

The L1-norm and Theorem-1 checks see the position loop on model (9), where the force demanded is
the force delivered. The vehicle delivers it late: the attitude law (13), the body-rate PID, the
motors and the rigid body stand between ``f_d`` and the force, and at high adaptation gain the
L1 loop (predictor (27), c0 adaptation (28), filter (29)) and that lag fall into a Hopf
instability (a limit cycle near 1.3 Hz on the default vehicle, ``docs/checks.md``). This module
builds the small-signal model of that loop about hover and reports its stability, the critical
adaptation gain and the delay margin.

Model of the x axis (pitch), linearised about hover at zero velocity, all SI:

- translation ``m v' = W theta - a v + b omega`` (W = hover thrust = m g, a = rotor drag,
  b = flex coupling), ``p' = v``;
- rotation ``J omega' = tau - d omega - c v``, ``theta' = omega`` (d = angular damping,
  c = offset coupling); motor ``tau_m tau' = lambda tau_cmd - tau`` (first-order rotor speed,
  thrust ~ speed^2 linearised: the torque follows the command with the motor time constant);
- rate loop at its own rate, as ``control/rate_loop.py``: ``tau_cmd = J (kp e + ki int e
  - kd (omega - omega_prev)/dt_r)``, ``e = omega_c - omega`` (integral clamp not active);
- attitude law (13), small angle: ``omega_c = k_att (theta_p - theta)`` with
  ``k_att = (tr(K_R) - K_R[1]) / 2`` (for the pitch axis), planned tilt (10)
  ``theta_p = lambda u / W``;
- position PID (18)-(19) and the L1 law exactly as ``control/l1.py`` runs it: ``substeps``
  exact sub-steps of the predictor, the c0 adaptation and the filter per controller tick, the
  measurement held. About hover the regressor is ``phi(0) = [I; 0; 0]``: only c0 adapts (the
  c_l and c_q terms are second order in v), and the projection is inactive inside the box.

Timing is the kernel's (``engine/kernel.py``): the controller samples p, v (delayed by the
measurement latency, at physics-step resolution) and the undelayed attitude at each tick and holds
omega_c; the rate loop runs every ``physics_hz / rate_loop_hz`` physics steps; the plant is
discretised exactly (zero-order hold) at the physics step. The closed loop is therefore an exact
linear periodic system whose one-tick map (the monodromy matrix) is built here; it is stable when
its spectral radius is < 1 (exact when the rate-loop period divides the controller period, as
with the default 500 Hz / 100 Hz; otherwise the rate ticks are placed at the same phases in every
tick, an approximation). No Pade approximant of Ts is needed, and a latency of n physics steps
is exact (the state carries the p, v samples the controller will read later).

Instead of the derived rate-loop model, an identified attitude model (what ``l1track tune`` fits,
or what a user fits from a flight log) can be given: :class:`IdentifiedLag`, the transfer function
from demanded to delivered horizontal force with a pure delay (exact at physics-step resolution).

Example:
    >>> from l1track.analysis.lag_loop import AxisLoop, DerivedLag, analyse_axis_loop
    >>> loop = AxisLoop(mass_kg=1.0, K_P=3.698, K_I=1.265, K_D=1.982, gamma_si=100.0,
    ...                 omega_f=10.0, predictor_gain=10.0, lag=DerivedLag.default_1kg())
    >>> result = analyse_axis_loop(loop, latency_budget_s=0.02)
    >>> result.stable, result.delay_margin_s > 0.2
    (True, True)
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import NDArray

from l1track.control.l1_design import discretize_predictor, lyapunov_P, reference_model
from l1track.vehicle.params import GRAVITY_M_S2

__all__ = [
    "AxisLoop",
    "AxisLoopAnalysis",
    "DerivedLag",
    "IdentifiedLag",
    "analyse_axis_loop",
    "critical_gamma",
    "delay_margin",
    "one_tick_matrix",
    "spectral_radius",
]

FloatArray = NDArray[np.float64]
G = GRAVITY_M_S2
_AXIS = (0, 3, 6)  # indices of the x axis in x_e = [x_i, p, v]


@dataclass(frozen=True, kw_only=True)
class DerivedLag:
    """Attitude/rate/motor path of one tilt axis, from the configured gains and the vehicle.

    Attributes:
        attitude_gain_rad_s: k_att = (tr(K_R) - K_R[axis]) / 2 of the small-angle law (13), 1/s.
        rate_kp: rate-loop proportional gain, 1/s.
        rate_ki: rate-loop integral gain, 1/s^2.
        rate_kd: rate-loop derivative gain (on the measurement), -.
        inertia_kg_m2: J about the tilt axis, kg m^2.
        motor_time_constant_s: tau_m of the first-order rotors, s.
        angular_damping_n_m_s: d, N m s.
        offset_coupling_n_s: c (torque from airspeed), N s.
        flex_coupling_n_s: b (force from body rate), N s.
        control_effectiveness: lambda, -.
        rate_loop_hz: rate of the rate loop, Hz.
    """

    attitude_gain_rad_s: float
    rate_kp: float
    rate_ki: float
    rate_kd: float
    inertia_kg_m2: float
    motor_time_constant_s: float
    angular_damping_n_m_s: float = 0.0
    offset_coupling_n_s: float = 0.0
    flex_coupling_n_s: float = 0.0
    control_effectiveness: float = 1.0
    rate_loop_hz: float = 500.0

    @classmethod
    def default_1kg(cls) -> DerivedLag:
        """The default vehicle and gains: k_att = 10 1/s, kp 20, ki 10, kd 0.15, tau_m 30 ms."""
        return cls(
            attitude_gain_rad_s=10.0,
            rate_kp=20.0,
            rate_ki=10.0,
            rate_kd=0.15,
            inertia_kg_m2=0.0085,
            motor_time_constant_s=0.03,
            angular_damping_n_m_s=2.0e-4,
        )


@dataclass(frozen=True, kw_only=True)
class IdentifiedLag:
    """Identified force lag ``F/F_d = K wn^2 e^{-T s} / (s^2 + 2 zeta wn s + wn^2)`` (or 1st order).

    Attributes:
        natural_frequency_rad_s: wn, rad/s (second order); None for a first-order model.
        damping_ratio: zeta, - (second order).
        time_constant_s: tau, s (first order: ``K e^{-T s} / (tau s + 1)``).
        delay_s: T, s; applied exactly at the physics step.
        gain: K, -.
    """

    natural_frequency_rad_s: float | None = None
    damping_ratio: float | None = None
    time_constant_s: float | None = None
    delay_s: float = 0.0
    gain: float = 1.0

    def __post_init__(self) -> None:
        second = self.natural_frequency_rad_s is not None and self.damping_ratio is not None
        if second == (self.time_constant_s is not None):
            raise ValueError(
                "IdentifiedLag: give natural_frequency_rad_s and damping_ratio (second order) "
                "or time_constant_s (first order), not both"
            )
        if self.delay_s < 0.0 or not math.isfinite(self.delay_s):
            raise ValueError(f"IdentifiedLag.delay_s = {self.delay_s!r}: must be finite, >= 0")

    @classmethod
    def from_fit(cls, fit: object) -> IdentifiedLag:
        """From an :class:`l1track.analysis.lowfit.LowOrderFit` (duck-typed)."""
        return cls(
            natural_frequency_rad_s=getattr(fit, "natural_frequency_rad_s", None),
            damping_ratio=getattr(fit, "damping_ratio", None),
            time_constant_s=getattr(fit, "time_constant_s", None),
            delay_s=float(getattr(fit, "delay_s", 0.0)),
            gain=float(getattr(fit, "gain", 1.0)),
        )

    def rational(self) -> control.StateSpace:
        """The delay-free part as a python-control state-space system (input F_d, output F)."""
        if self.time_constant_s is not None:
            tf = control.tf([self.gain], [self.time_constant_s, 1.0])
        else:
            wn = float(self.natural_frequency_rad_s)  # type: ignore[arg-type]
            z = float(self.damping_ratio)  # type: ignore[arg-type]
            tf = control.tf([self.gain * wn * wn], [1.0, 2.0 * z * wn, wn * wn])
        return control.tf2ss(tf)


@dataclass(frozen=True, kw_only=True)
class AxisLoop:
    """One horizontal axis of the adaptive position loop, in SI.

    Attributes:
        mass_kg: vehicle mass m (translation and hover thrust W = m g), kg.
        K_P: proportional gain, N/m.
        K_I: integral gain, N/(m s).
        K_D: derivative gain, N s/m.
        gamma_si: adaptation gain of c0 (theta in N, B_e = [0; 0; I/m]), the SI Gamma.
        omega_f: filter cut-off of (29), rad/s.
        predictor_gain: the paper's L = l I9, 1/s.
        lyapunov_weight: Q = q I9, -.
        model_mass_kg: the controller's m (A_ref, B_e), kg; None: ``mass_kg``.
        linear_drag_n_s_per_m: a, rotor drag at hover, N s/m.
        lag: the force path (:class:`DerivedLag` or :class:`IdentifiedLag`).
        control_hz: controller rate, Hz.
        physics_hz: physics (and latency) resolution, Hz.
        substeps: L1 sub-steps per controller tick.
        adaptive: False models the Baseline PID alone (no predictor, adaptation, filter).
    """

    mass_kg: float
    K_P: float
    K_I: float
    K_D: float
    gamma_si: float
    omega_f: float
    predictor_gain: float
    lag: DerivedLag | IdentifiedLag
    lyapunov_weight: float = 1.0
    model_mass_kg: float | None = None
    linear_drag_n_s_per_m: float = 0.0
    control_hz: float = 100.0
    physics_hz: float = 1000.0
    substeps: int = 10
    adaptive: bool = True


class _Builder:
    """Linear functionals of the tick-start state X, combined by row arithmetic."""

    def __init__(self, n: int) -> None:
        self.n = n

    def zero(self) -> FloatArray:
        return np.zeros(self.n)

    def unit(self, i: int) -> FloatArray:
        e = np.zeros(self.n)
        e[i] = 1.0
        return e


def _plant_matrices(loop: AxisLoop, dt: float) -> tuple[FloatArray, FloatArray, int, int]:
    """ZOH plant at the physics step: x+ = Ad x + Bd u; indices of p and v in the plant state."""
    m = loop.mass_kg
    W = m * G
    a = loop.linear_drag_n_s_per_m
    lag = loop.lag
    if isinstance(lag, DerivedLag):
        J = lag.inertia_kg_m2
        # state [theta, omega, tau, p, v], input tau_cmd
        A = np.zeros((5, 5))
        B = np.zeros((5, 1))
        A[0, 1] = 1.0
        A[1, 1] = -lag.angular_damping_n_m_s / J
        A[1, 2] = 1.0 / J
        A[1, 4] = -lag.offset_coupling_n_s / J
        A[2, 2] = -1.0 / lag.motor_time_constant_s
        B[2, 0] = lag.control_effectiveness / lag.motor_time_constant_s
        A[3, 4] = 1.0
        A[4, 0] = W / m
        A[4, 1] = lag.flex_coupling_n_s / m
        A[4, 4] = -a / m
        i_p, i_v = 3, 4
    else:
        g = lag.rational()
        ng = g.nstates
        A = np.zeros((ng + 2, ng + 2))
        B = np.zeros((ng + 2, 1))
        A[:ng, :ng] = g.A
        B[:ng, :] = g.B
        A[ng, ng + 1] = 1.0
        A[ng + 1, :ng] = np.asarray(g.C).ravel() / m
        B[ng + 1, 0] = float(np.asarray(g.D).ravel()[0]) / m
        A[ng + 1, ng + 1] = -a / m
        i_p, i_v = ng, ng + 1
    sysd = control.c2d(control.ss(A, B, np.eye(A.shape[0]), 0.0), dt, method="zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B).ravel(), i_p, i_v


def _l1_axis(loop: AxisLoop) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Phi (3, 3), G_L (3, 3), G_Be (3,), B_e^T P (3,) of one axis at the sub-step."""
    m = loop.model_mass_kg if loop.model_mass_kg is not None else loop.mass_kg
    model = reference_model(m, loop.K_I, loop.K_P, loop.K_D)
    Lmat = loop.predictor_gain * np.eye(9)
    Pm = lyapunov_P(model.A_ref, Lmat, loop.lyapunov_weight * np.eye(9))
    Ts_sub = 1.0 / loop.control_hz / loop.substeps
    disc = discretize_predictor(model.A_ref, Lmat, Ts_sub)
    ix = np.array(_AXIS)
    Phi = disc.Phi[np.ix_(ix, ix)]
    G_L = (disc.Gamma_d @ Lmat)[np.ix_(ix, ix)]
    G_Be = (disc.Gamma_d @ model.B_e)[ix, 0]
    BeT_P = (model.B_e.T @ Pm)[0, ix]
    return Phi, G_L, G_Be, BeT_P


def _steps(loop: AxisLoop) -> tuple[int, int]:
    n_ctrl = round(loop.physics_hz / loop.control_hz)
    if isinstance(loop.lag, DerivedLag):
        n_rate = round(loop.physics_hz / loop.lag.rate_loop_hz)
    else:
        n_rate = 1
    return n_ctrl, n_rate


def one_tick_matrix(loop: AxisLoop, latency_steps: int = 0) -> FloatArray:
    """The closed loop's map from one controller tick to the next (the monodromy matrix).

    Args:
        loop: the axis model.
        latency_steps: measurement latency of p and v, in physics steps (>= 0).

    Returns:
        (n, n) matrix A with X[k+1] = A X[k]; the loop is stable iff its spectral radius < 1.
    """
    if latency_steps < 0:
        raise ValueError(f"latency_steps = {latency_steps!r}: must be >= 0")
    dt = 1.0 / loop.physics_hz
    Ts = 1.0 / loop.control_hz
    n_ctrl, n_rate = _steps(loop)
    Ad, Bd, i_p, i_v = _plant_matrices(loop, dt)
    n_plant = Ad.shape[0]
    derived = isinstance(loop.lag, DerivedLag)
    # measurement buffer: latency n = n_ctrl d + r with r in [1, n_ctrl]; the controller at tick
    # k reads y[k - d], y[j] = (p, v) at physics step n_ctrl j - r, i.e. phase n_ctrl - r of
    # period j - 1.
    if latency_steps == 0:
        d, r = -1, 0
    else:
        d = (latency_steps - 1) // n_ctrl
        r = latency_steps - n_ctrl * d
    n_meas = 2 * (d + 1)
    # command buffer (identified lag with delay): delivered input at step j of period k is
    # F_d[k - q] if j >= s else F_d[k - q - 1], with D = n_ctrl q + s physics steps of delay
    if not derived:
        D = round(loop.lag.delay_s * loop.physics_hz)  # type: ignore[union-attr]
        q, s = divmod(D, n_ctrl)
        n_cmd = q + 1 if D > 0 else 0
    else:
        q = s = n_cmd = 0
    names = ["xi", "xh0", "xh1", "xh2", "c0", "uad"]
    if derived:
        names += ["integ", "om_prev"]
    idx: dict[str, int] = {}
    pos = n_plant
    for nm in names:
        idx[nm] = pos
        pos += 1
    meas0 = pos
    pos += n_meas
    cmd0 = pos  # cmd buffer holds F_d[k-1], ..., F_d[k-1-q]
    pos += n_cmd
    n = pos
    b = _Builder(n)
    plant = [b.unit(i) for i in range(n_plant)]
    st = {nm: b.unit(i) for nm, i in idx.items()}
    meas = [b.unit(meas0 + i) for i in range(n_meas)]
    cmds = [b.unit(cmd0 + i) for i in range(n_cmd)]

    # ---- controller tick
    if latency_steps == 0:
        p_m, v_m = plant[i_p].copy(), plant[i_v].copy()
    else:
        p_m, v_m = meas[2 * d].copy(), meas[2 * d + 1].copy()
    xi = st["xi"]
    u = -loop.K_I * xi - loop.K_P * p_m - loop.K_D * v_m
    if loop.adaptive:
        Phi, G_L, G_Be, BeT_P = _l1_axis(loop)
        Ts_sub = Ts / loop.substeps
        a_f = math.exp(-loop.omega_f * Ts_sub)
        xe = [xi, p_m, v_m]
        xh = [st["xh0"], st["xh1"], st["xh2"]]
        c0 = st["c0"]
        uad = st["uad"]
        for _ in range(loop.substeps):
            e = [xe[i] - xh[i] for i in range(3)]
            w = BeT_P[0] * e[0] + BeT_P[1] * e[1] + BeT_P[2] * e[2]
            c0 = c0 + Ts_sub * loop.gamma_si * w
            uad = a_f * uad - (1.0 - a_f) * c0
            drive = uad + c0
            xh = [
                sum(Phi[i, j] * xh[j] + G_L[i, j] * xe[j] for j in range(3)) + G_Be[i] * drive
                for i in range(3)
            ]
        u = u + uad
        new_l1 = {"xh0": xh[0], "xh1": xh[1], "xh2": xh[2], "c0": c0, "uad": uad}
    else:
        new_l1 = {nm: b.zero() for nm in ("xh0", "xh1", "xh2", "c0", "uad")}
    new_xi = xi + Ts * p_m
    dlag = loop.lag if isinstance(loop.lag, DerivedLag) else None
    om_c = integ = om_prev = b.zero()
    dt_r = dt * n_rate
    if dlag is not None:
        theta_p = dlag.control_effectiveness * u / (loop.mass_kg * G)
        om_c = dlag.attitude_gain_rad_s * (theta_p - plant[0])
        integ = st["integ"]
        om_prev = st["om_prev"]
    # ---- physics steps of the period
    y_new: list[FloatArray] | None = None
    capture_phase = n_ctrl - r if latency_steps > 0 else -1
    if capture_phase == 0:
        y_new = [plant[i_p].copy(), plant[i_v].copy()]
    tau_cmd = b.zero()
    for j in range(n_ctrl):
        if dlag is not None:
            if j % n_rate == 0:
                e_r = om_c - plant[1]
                integ = integ + dt_r * e_r
                alpha = (
                    dlag.rate_kp * e_r
                    + dlag.rate_ki * integ
                    - dlag.rate_kd * (plant[1] - om_prev) / dt_r
                )
                om_prev = plant[1].copy()
                tau_cmd = dlag.inertia_kg_m2 * alpha
            inp = tau_cmd
        elif n_cmd == 0:
            inp = u
        else:
            # F_d[k - q] (u itself when q = 0) from step s on, F_d[k - q - 1] before
            older = cmds[q]
            newer = u if q == 0 else cmds[q - 1]
            inp = newer if j >= s else older
        plant = [
            sum(Ad[i, jj] * plant[jj] for jj in range(n_plant)) + Bd[i] * inp
            for i in range(n_plant)
        ]
        if j + 1 == capture_phase:
            y_new = [plant[i_p].copy(), plant[i_v].copy()]
    # ---- assemble X[k+1]
    rows: list[FloatArray] = list(plant)
    new = {"xi": new_xi, **new_l1}
    if derived:
        new["integ"] = integ
        new["om_prev"] = om_prev
    rows += [new[nm] for nm in names]
    if n_meas:
        assert y_new is not None
        rows += y_new + meas[: n_meas - 2]
    if n_cmd:
        rows += [u, *cmds[: n_cmd - 1]]
    return np.vstack(rows)


def spectral_radius(loop: AxisLoop, latency_steps: int = 0) -> float:
    """Largest |eigenvalue| of :func:`one_tick_matrix` (stable when < 1)."""
    return float(np.abs(np.linalg.eigvals(one_tick_matrix(loop, latency_steps))).max())


def _dominant_frequency_hz(loop: AxisLoop, latency_steps: int = 0) -> float:
    eig = np.linalg.eigvals(one_tick_matrix(loop, latency_steps))
    osc = eig[np.abs(np.angle(eig)) > 1e-9]
    if osc.size == 0:
        return 0.0
    z = osc[np.argmax(np.abs(osc))]
    return float(abs(np.angle(z)) * loop.control_hz / (2.0 * math.pi))


def critical_gamma(
    loop: AxisLoop, *, gamma_min: float = 1.0, gamma_max: float = 1.0e6, points: int = 41
) -> float | None:
    """Smallest Gamma_SI in [gamma_min, gamma_max] at which the zero-latency loop is unstable.

    Scanned on a logarithmic grid from ``gamma_min`` upward, the first unstable point bisected
    (in log Gamma) to 0.5 %.

    Returns:
        The critical Gamma_SI, or None if stable on the whole grid.
    """

    def unstable(gamma: float) -> bool:
        return spectral_radius(replace(loop, gamma_si=gamma, adaptive=True)) >= 1.0

    grid = np.geomspace(gamma_min, gamma_max, points)
    if unstable(float(grid[0])):
        return float(grid[0])
    for lo, hi in itertools.pairwise(grid):
        if unstable(float(hi)):
            a, c = math.log(lo), math.log(hi)
            while c - a > 0.005:
                mid = 0.5 * (a + c)
                if unstable(math.exp(mid)):
                    c = mid
                else:
                    a = mid
            return math.exp(c)
    return None


def delay_margin(loop: AxisLoop, *, max_latency_s: float = 0.5) -> float:
    """Smallest measurement latency (physics-step resolution) at which the loop is unstable, s.

    Returns:
        0.0 when unstable without latency; ``inf`` when stable up to ``max_latency_s``.
        Latencies are scanned in strides of 5 steps and the first unstable stride step by step.
    """
    n_max = round(max_latency_s * loop.physics_hz)
    if spectral_radius(loop, 0) >= 1.0:
        return 0.0
    stride = 5  # coarse scan, then every step of the first unstable stride
    for n in range(stride, n_max + stride, stride):
        n = min(n, n_max)
        if spectral_radius(loop, n) >= 1.0:
            for k in range(n - stride + 1, n):
                if spectral_radius(loop, k) >= 1.0:
                    return k / loop.physics_hz
            return n / loop.physics_hz
        if n == n_max:
            break
    return math.inf


@dataclass(frozen=True)
class AxisLoopAnalysis:
    """Result of :func:`analyse_axis_loop`.

    Attributes:
        spectral_radius: of the one-tick map at zero latency (stable < 1), -.
        stable: spectral radius < 1.
        oscillation_hz: frequency of the least-damped oscillatory mode, Hz.
        critical_gamma_si: smallest unstable Gamma_SI (others fixed), or None.
        delay_margin_s: smallest unstable measurement latency, s (0 when unstable; inf above
            the scanned range).
        baseline_delay_margin_s: the same for the Baseline PID alone, s.
        latency_budget_s: the latency the loop must tolerate, s.
        passed: stable with ``delay_margin_s > latency_budget_s``.
    """

    spectral_radius: float
    stable: bool
    oscillation_hz: float
    critical_gamma_si: float | None
    delay_margin_s: float
    baseline_delay_margin_s: float
    latency_budget_s: float
    passed: bool


def analyse_axis_loop(
    loop: AxisLoop, *, latency_budget_s: float = 0.02, max_latency_s: float = 0.5
) -> AxisLoopAnalysis:
    """Stability, critical Gamma and delay margin of the axis loop.

    Args:
        loop: the axis model.
        latency_budget_s: measurement latency the loop must tolerate, s.
        max_latency_s: the delay-margin scan stops here, s.

    Returns:
        The :class:`AxisLoopAnalysis`.
    """
    rho = spectral_radius(loop)
    margin = 0.0 if rho >= 1.0 else delay_margin(loop, max_latency_s=max_latency_s)
    base = delay_margin(replace(loop, adaptive=False), max_latency_s=max_latency_s)
    return AxisLoopAnalysis(
        spectral_radius=rho,
        stable=rho < 1.0,
        oscillation_hz=_dominant_frequency_hz(loop),
        critical_gamma_si=critical_gamma(loop) if loop.adaptive else None,
        delay_margin_s=margin,
        baseline_delay_margin_s=base,
        latency_budget_s=latency_budget_s,
        passed=bool(rho < 1.0 and margin > latency_budget_s),
    )
