"""The compiled closed loop: plant, rotors, the controller step, measurement, crashes, logs.

This is the one implementation of a flight. :func:`run_flight` advances physics at a fixed
step, calls the controller's rate loop and mixer (:func:`l1track.control.step.rate_update`)
every ``n_rate`` steps and its position/attitude step
(:func:`l1track.control.step.position_attitude_update`) every ``n_ctrl`` steps, with the
measurement (noise, latency) formed here; checks crash criteria and logs at controller ticks.
:func:`run_batch` runs many flights in parallel threads through the same function.

The flat parameter vector ``P`` is three blocks, each a :class:`~l1track.layout.Layout`:
the plant's vehicle (``dynamics.plant.VEHICLE``), the controller
(``control.step.CONTROLLER``) and the flight options (:data:`FLIGHT`);
:mod:`l1track.engine.pack` builds it from the typed dataclasses.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from l1track.control.step import (
    C_MINV,
    C_MINV_END,
    C_SIZE,
    CONTROLLER,
    CS_SIZE,
    MATS_SHAPE,
    S_EHAT,
    S_FD,
    S_LIMITED,
    S_MHAT,
    S_PMEAS,
    S_RI,
    S_SAT_LAST,
    S_SIGMA,
    S_TAU,
    S_TC,
    S_THETA,
    S_UAD,
    S_UBL,
    S_VMEAS,
    S_WC,
    S_WCMD,
    S_XHAT,
    S_XI,
    W_SIZE,
    Y_OMEGA,
    Y_POS,
    Y_QUAT,
    Y_SIZE,
    Y_VEL,
    l1_decoupled,
    l1_matrices,
    position_attitude_update,
    rate_update,
)
from l1track.dynamics.plant import (
    E_ETA,
    E_LAMBDA,
    E_SIZE,
    V_KF,
    V_SIZE,
    V_W_MAX,
    V_W_MIN,
    VEHICLE,
    X_OMEGA,
    X_POS,
    X_QUAT,
    X_ROTOR,
    X_SIZE,
    X_VEL,
    environment_at,
    rk4_step,
)
from l1track.layout import Layout
from l1track.math.so3 import quat_to_rot_entries
from l1track.trajectories.kernels import REF_ACC, REF_SIZE, REF_VEL, eval_reference

__all__ = ["CS_SIZE", "FLIGHT", "LOG", "P_SIZE", "SUMMARY", "describe", "run_batch", "run_flight"]

FLIGHT = Layout(
    "flight",
    [
        ("physics_step_s", 1),  # dt
        ("steps_per_rate_loop", 1),
        ("steps_per_control", 1),
        ("position_std_m", 1),
        ("velocity_std_m_s", 1),
        ("latency_steps", 1),  # measurement latency in physics steps (0: none)
        ("crash_tilt_rad", 1),
        ("crash_tilt_time_s", 1),
        ("crash_error_m", 1),
        ("ground_z_m", 1),
        ("window_start_s", 1),  # RMSE window
        ("window_end_s", 1),
        ("input_delay_steps", 1),  # rotor commands reach the motors this many steps late
        ("reference_every_ticks", 1),  # the reference is sampled every k controller ticks
    ],
)
"""Flight options: timing, measurement, crash criteria, RMSE window, links."""

# P = [vehicle | controller | flight]
P_C0 = V_SIZE
P_F0 = V_SIZE + C_SIZE
P_SIZE = P_F0 + FLIGHT.size
F_DT = P_F0 + FLIGHT.at("physics_step_s")
F_N_RATE = P_F0 + FLIGHT.at("steps_per_rate_loop")
F_N_CTRL = P_F0 + FLIGHT.at("steps_per_control")
F_SIG_P = P_F0 + FLIGHT.at("position_std_m")
F_SIG_V = P_F0 + FLIGHT.at("velocity_std_m_s")
F_LATENCY = P_F0 + FLIGHT.at("latency_steps")
F_CRASH_TILT = P_F0 + FLIGHT.at("crash_tilt_rad")
F_CRASH_TILT_TIME = P_F0 + FLIGHT.at("crash_tilt_time_s")
F_CRASH_ERR = P_F0 + FLIGHT.at("crash_error_m")
F_GROUND_Z = P_F0 + FLIGHT.at("ground_z_m")
F_WIN_T0 = P_F0 + FLIGHT.at("window_start_s")
F_WIN_T1 = P_F0 + FLIGHT.at("window_end_s")
F_INPUT_DELAY = P_F0 + FLIGHT.at("input_delay_steps")
F_REF_EVERY = P_F0 + FLIGHT.at("reference_every_ticks")

STATUS_COMPLETED = 0
STATUS_CRASHED = 1
STATUS_NON_FINITE = 2

REASON_NONE = 0
REASON_GROUND = 1
REASON_TILT = 2
REASON_POSITION_ERROR = 3
REASON_NON_FINITE = 4

SUMMARY = Layout(
    "summary",
    [
        ("status", 1),  # STATUS_*
        ("reason", 1),  # REASON_*
        ("t_end_s", 1),
        ("sum_sq_error_m2", 1),  # over the RMSE window
        ("n_window", 1),
        ("n_saturated", 1),  # rate-loop updates with a rotor at a limit
        ("n_rate", 1),
        ("max_error_m", 1),
        ("steps", 1),
        ("fallback_events", 1),
        ("max_tilt_rad", 1),
        ("n_log", 1),
        ("n_limited", 1),  # controller ticks with a tilt/thrust limit acting
        ("n_ctrl", 1),
    ],
)
M_STATUS = SUMMARY.at("status")
M_REASON = SUMMARY.at("reason")
M_T_END = SUMMARY.at("t_end_s")
M_SUMSQ = SUMMARY.at("sum_sq_error_m2")
M_NWIN = SUMMARY.at("n_window")
M_NSAT = SUMMARY.at("n_saturated")
M_NRATE = SUMMARY.at("n_rate")
M_MAXERR = SUMMARY.at("max_error_m")
M_STEPS = SUMMARY.at("steps")
M_FALLBACK = SUMMARY.at("fallback_events")
M_MAXTILT = SUMMARY.at("max_tilt_rad")
M_NLOG = SUMMARY.at("n_log")
M_NLIMITED = SUMMARY.at("n_limited")
M_NCTRL = SUMMARY.at("n_ctrl")
M_SIZE = SUMMARY.size

LOG = Layout(
    "log",
    [
        ("t_s", 1),
        ("position_w", 3),
        ("velocity_w", 3),
        ("quat_wb", 4),
        ("omega_b", 3),
        ("position_ref_w", 3),
        ("velocity_ref_w", 3),
        ("acceleration_ref_w", 3),
        ("omega_cmd_b", 3),
        ("thrust_cmd_n", 1),
        ("force_des_w", 3),
        ("u_baseline_n", 3),
        ("u_adaptive_n", 3),
        ("theta_hat", 5),
        ("prediction_error", 9),
        ("disturbance_estimate_n", 3),
        ("integrator_m_s", 3),
        ("rotor_speed_rad_s", 4),
        ("rotor_thrust_n", 4),
        ("throttle_pct", 4),
        ("saturated", 1),
        ("tilt_rad", 1),
        ("error_norm_m", 1),
        ("position_meas_w", 3),
        ("velocity_meas_w", 3),
        ("predictor_state", 9),
        ("rate_integrator_rad", 3),
        ("torque_cmd_b", 3),
        ("rotor_speed_cmd_rad_s", 4),
        ("mass_error_hat_kg", 1),
    ],
)
"""One row per logged controller tick (names of :class:`~l1track.engine.results.Histories`)."""
L_T = LOG.at("t_s")
L_POS = LOG.at("position_w")
L_VEL = LOG.at("velocity_w")
L_QUAT = LOG.at("quat_wb")
L_OMEGA = LOG.at("omega_b")
L_PD = LOG.at("position_ref_w")
L_VD = LOG.at("velocity_ref_w")
L_AD = LOG.at("acceleration_ref_w")
L_WC = LOG.at("omega_cmd_b")
L_TC = LOG.at("thrust_cmd_n")
L_FD = LOG.at("force_des_w")
L_UBL = LOG.at("u_baseline_n")
L_UAD = LOG.at("u_adaptive_n")
L_THETA = LOG.at("theta_hat")
L_EHAT = LOG.at("prediction_error")
L_SIGMA = LOG.at("disturbance_estimate_n")
L_XI = LOG.at("integrator_m_s")
L_ROTW = LOG.at("rotor_speed_rad_s")
L_ROTT = LOG.at("rotor_thrust_n")
L_THR = LOG.at("throttle_pct")
L_SAT = LOG.at("saturated")
L_TILT = LOG.at("tilt_rad")
L_ERR = LOG.at("error_norm_m")
L_PMEAS = LOG.at("position_meas_w")
L_VMEAS = LOG.at("velocity_meas_w")
L_XHAT = LOG.at("predictor_state")
L_RI = LOG.at("rate_integrator_rad")
L_TAU = LOG.at("torque_cmd_b")
L_WCMD = LOG.at("rotor_speed_cmd_rad_s")
L_MHAT = LOG.at("mass_error_hat_kg")
L_SIZE = LOG.size


def describe(P: np.ndarray) -> str:
    """Every field of a parameter vector ``P`` with its index range and value, for debugging.

    Example:
        >>> from l1track.engine.simulate import prepare_flight
        >>> from l1track.trajectories.library import Hover
        >>> text = describe(prepare_flight(Hover(), duration_s=3.0).P)
        >>> print(text.splitlines()[0])
        vehicle[0] mass_kg = 1
    """
    P = np.asarray(P, dtype=float)
    if P.shape != (P_SIZE,):
        raise ValueError(f"P has shape {P.shape}, not ({P_SIZE},)")
    return "\n".join(
        (
            VEHICLE.describe(P[:P_C0]),
            CONTROLLER.describe(P[P_C0:P_F0]),
            FLIGHT.describe(P[P_F0:]),
        )
    )


@njit(cache=True, inline="always")
def _all_finite(a: np.ndarray) -> bool:
    """True when every entry is finite (x * 0 == 0 fails for inf and NaN); vectorisable."""
    ok = True
    for i in range(a.size):
        ok &= a[i] * 0.0 == 0.0
    return ok


@njit(cache=True)
def _log_row(
    row: np.ndarray,
    t: float,
    x: np.ndarray,
    ref: np.ndarray,
    cs: np.ndarray,
    vp: np.ndarray,
    env: np.ndarray,
    tilt: float,
    err: float,
) -> None:
    row[L_T] = t
    for i in range(3):
        row[L_POS + i] = x[X_POS + i]
        row[L_VEL + i] = x[X_VEL + i]
        row[L_OMEGA + i] = x[X_OMEGA + i]
        row[L_PD + i] = ref[i]
        row[L_VD + i] = ref[REF_VEL + i]
        row[L_AD + i] = ref[REF_ACC + i]
        row[L_WC + i] = cs[S_WC + i]
        row[L_FD + i] = cs[S_FD + i]
        row[L_UBL + i] = cs[S_UBL + i]
        row[L_UAD + i] = cs[S_UAD + i]
        row[L_SIGMA + i] = cs[S_SIGMA + i]
        row[L_XI + i] = cs[S_XI + i]
        row[L_PMEAS + i] = cs[S_PMEAS + i]
        row[L_VMEAS + i] = cs[S_VMEAS + i]
        row[L_RI + i] = cs[S_RI + i]
        row[L_TAU + i] = cs[S_TAU + i]
    wmin = vp[V_W_MIN]
    wmax = vp[V_W_MAX]
    for i in range(4):
        row[L_QUAT + i] = x[X_QUAT + i]
        w = x[X_ROTOR + i]
        row[L_ROTW + i] = w
        row[L_ROTT + i] = env[E_LAMBDA] * env[E_ETA + i] * vp[V_KF] * w * w
        wc = cs[S_WCMD + i]
        row[L_WCMD + i] = wc
        # throttle of the plant's motor range (an engine quantity, not the controller's)
        row[L_THR + i] = 100.0 * (wc - wmin) / (wmax - wmin)
    for i in range(5):
        row[L_THETA + i] = cs[S_THETA + i]
    for i in range(9):
        row[L_EHAT + i] = cs[S_EHAT + i]
        row[L_XHAT + i] = cs[S_XHAT + i]
    row[L_TC] = cs[S_TC]
    row[L_MHAT] = cs[S_MHAT]
    row[L_SAT] = cs[S_SAT_LAST]
    row[L_TILT] = tilt
    row[L_ERR] = err


@njit(cache=True, error_model="numpy")
def run_flight(
    P: np.ndarray,
    tp: np.ndarray,
    table: np.ndarray,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    x0: np.ndarray,
    cs0: np.ndarray,
    seed: int,
    n_steps: int,
    log: np.ndarray,
    log_every: int,
    summary: np.ndarray,
) -> None:
    """Fly one closed loop for ``n_steps`` physics steps; fill ``log`` rows and ``summary``.

    Args:
        P: parameter vector (P_SIZE): vehicle, controller and flight blocks.
        tp, table: trajectory (see trajectories.kernels).
        sched_t (K,), sched_v (K, E_SIZE): disturbance schedule (wind, lambda, f_e, tau_e, eta,
            payload).
        x0: initial plant state (X_SIZE). cs0: initial controller state (CS_SIZE).
        seed: measurement-noise seed (numba's per-thread generator, seeded here per flight).
        n_steps: physics steps. log: (rows, L_SIZE), may have 0 rows. log_every: controller
            ticks per log row. summary: (M_SIZE) output.
    """
    # numba's generator is per thread; seeding it here, per flight, makes every flight a pure
    # function of its seed, in one process or in a parallel batch (docs/architecture.md).
    np.random.seed(seed)  # noqa: NPY002
    dt = P[F_DT]
    n_rate = int(P[F_N_RATE])
    n_ctrl = int(P[F_N_CTRL])
    vp = P[0:P_C0]
    cp = P[P_C0:P_F0]
    x = x0.copy()
    cs = cs0.copy()
    # all scratch of the flight, allocated once here (the step functions allocate nothing)
    work = np.empty((5, X_SIZE))
    cwork = np.empty(W_SIZE)
    mats = np.empty(MATS_SHAPE)
    meas = np.empty(Y_SIZE)
    # matrix views of cp, made once (a reshape is a runtime call, too slow for every tick)
    l1m = l1_matrices(cp)
    minv = cp[C_MINV:C_MINV_END].reshape((4, 4))
    decoupled = l1_decoupled(cp)
    w_cmd = cs[S_WCMD : S_WCMD + 4]
    env = np.empty(E_SIZE)
    ref = np.empty(REF_SIZE)
    # the reference streamed at a lower rate and held (ref_c, what the controller sees); the
    # error is measured against the continuous reference ref
    ref_every = max(int(P[F_REF_EVERY]), 1)
    held = ref_every > 1
    ref_c = np.empty(REF_SIZE) if held else ref
    # input delay: a ring buffer of the last n_in rotor commands (prefilled with the initial
    # ones); the plant integrates the command of n_in steps ago
    n_in = int(P[F_INPUT_DELAY])
    in_delayed = n_in > 0
    in_buf = np.empty((max(n_in, 1), 4))
    for j in range(in_buf.shape[0]):
        for i in range(4):
            in_buf[j, i] = w_cmd[i]
    i_in = 0
    w_applied = np.empty(4) if in_delayed else w_cmd
    noise = np.zeros(6)
    sig_p = P[F_SIG_P]
    sig_v = P[F_SIG_V]
    # without noise the draws would be multiplied by 0: skip them (same result, bit for bit)
    noisy = sig_p != 0.0 or sig_v != 0.0
    # measurement latency: a ring buffer of the true positions and velocities of the last
    # n_delay physics steps, prefilled with the initial state (what the controller sees before
    # t = latency); slot i_buf holds the state of n_delay steps ago, read at a controller tick
    # and then overwritten with this step's. Without latency the controller reads x itself.
    n_delay = int(P[F_LATENCY])
    delayed = n_delay > 0
    n_buf = max(n_delay, 1)
    meas_buf = np.empty((n_buf, X_VEL + 3))
    for j in range(n_buf):
        for i in range(X_VEL + 3):
            meas_buf[j, i] = x[i]
    i_buf = 0
    for i in range(M_SIZE):
        summary[i] = 0.0
    n_log = 0
    status = STATUS_COMPLETED
    reason = REASON_NONE
    t = 0.0
    step = 0
    tilt_timer = 0.0
    max_err = 0.0
    max_tilt = 0.0
    t0 = P[F_WIN_T0]
    t1 = P[F_WIN_T1]
    # a one-row schedule is constant: evaluate it once, not at every step
    env_varies = sched_t.shape[0] > 1
    environment_at(0.0, sched_t, sched_v, env)
    # countdowns replace step % n_ctrl and step % n_rate (integer division per step)
    to_ctrl = 0
    to_rate = 0
    k = 0
    for step in range(n_steps):
        t = step * dt
        if to_ctrl == 0:
            to_ctrl = n_ctrl
            eval_reference(tp, table, k, t, ref)
            if held and k % ref_every == 0:
                for i in range(REF_SIZE):
                    ref_c[i] = ref[i]
            if noisy:
                for i in range(6):
                    noise[i] = np.random.standard_normal()  # noqa: NPY002
            r22 = quat_to_rot_entries(x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3])[8]
            tilt = np.arccos(min(1.0, max(-1.0, r22)))
            err = 0.0
            for i in range(3):
                d = x[X_POS + i] - ref[i]
                err += d * d
            err = np.sqrt(err)
            if not _all_finite(ref):
                status = STATUS_NON_FINITE
                reason = REASON_NON_FINITE
                break
            # the measurement: position and velocity from motion capture (noisy, possibly
            # delayed), attitude and body rate from the onboard estimate (true, undelayed)
            xm = meas_buf[i_buf] if delayed else x
            for i in range(3):
                meas[Y_POS + i] = xm[X_POS + i] + sig_p * noise[i]
                meas[Y_VEL + i] = xm[X_VEL + i] + sig_v * noise[3 + i]
                meas[Y_OMEGA + i] = x[X_OMEGA + i]
            for i in range(4):
                meas[Y_QUAT + i] = x[X_QUAT + i]
            summary[M_FALLBACK] += position_attitude_update(
                cp, cs, meas, ref_c, cwork, mats, l1m, decoupled
            )
            summary[M_NCTRL] += 1.0
            summary[M_NLIMITED] += cs[S_LIMITED]
            if not _all_finite(cs):
                status = STATUS_NON_FINITE
                reason = REASON_NON_FINITE
                break
            if t >= t0 and t <= t1:
                summary[M_SUMSQ] += err * err
                summary[M_NWIN] += 1.0
                max_err = max(max_err, err)
            max_tilt = max(max_tilt, tilt)
            if log.shape[0] > 0 and k % log_every == 0 and n_log < log.shape[0]:
                if env_varies:
                    environment_at(t, sched_t, sched_v, env)
                _log_row(log[n_log], t, x, ref, cs, vp, env, tilt, err)
                n_log += 1
            # crash criteria (docs/conventions.md)
            if x[X_POS + 2] < P[F_GROUND_Z]:
                status = STATUS_CRASHED
                reason = REASON_GROUND
                break
            if tilt > P[F_CRASH_TILT]:
                tilt_timer += dt * n_ctrl
                if tilt_timer >= P[F_CRASH_TILT_TIME]:
                    status = STATUS_CRASHED
                    reason = REASON_TILT
                    break
            else:
                tilt_timer = 0.0
            if err > P[F_CRASH_ERR]:
                status = STATUS_CRASHED
                reason = REASON_POSITION_ERROR
                break
            k += 1
        to_ctrl -= 1
        if delayed:
            for i in range(X_VEL + 3):
                meas_buf[i_buf, i] = x[i]
            i_buf += 1
            if i_buf == n_buf:
                i_buf = 0
        if to_rate == 0:
            to_rate = n_rate
            if rate_update(cp, cs, x[X_OMEGA : X_OMEGA + 3], minv):
                summary[M_NSAT] += 1.0
            summary[M_NRATE] += 1.0
        to_rate -= 1
        if env_varies:
            environment_at(t, sched_t, sched_v, env)
        if in_delayed:
            for i in range(4):
                w_applied[i] = in_buf[i_in, i]
                in_buf[i_in, i] = w_cmd[i]
            i_in += 1
            if i_in == n_in:
                i_in = 0
        rk4_step(x, w_applied, vp, env, dt, work)
        if not _all_finite(x):
            status = STATUS_NON_FINITE
            reason = REASON_NON_FINITE
            step += 1
            t = step * dt
            break
    else:
        step = n_steps
        t = n_steps * dt
    summary[M_STATUS] = status
    summary[M_REASON] = reason
    summary[M_T_END] = t
    summary[M_MAXERR] = max_err
    summary[M_STEPS] = step
    summary[M_MAXTILT] = max_tilt
    summary[M_NLOG] = n_log


@njit(cache=True, parallel=True)
def run_batch(
    P: np.ndarray,
    tp: np.ndarray,
    x0: np.ndarray,
    cs0: np.ndarray,
    param_idx: np.ndarray,
    tables: np.ndarray,
    table_idx: np.ndarray,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    sched_idx: np.ndarray,
    seeds: np.ndarray,
    n_steps: np.ndarray,
    logs: np.ndarray,
    log_every: int,
    summaries: np.ndarray,
) -> None:
    """Run ``seeds.shape[0]`` flights in parallel threads through :func:`run_flight`.

    Inputs are shared between flights and indexed, so that N flights that differ only in
    their seed hold one parameter set: flight i flies P, tp, x0, cs0 row ``param_idx[i]``
    (P (S, P_SIZE), tp (S, TP_SIZE), x0 (S, X_SIZE), cs0 (S, CS_SIZE)), trajectory table
    ``tables[table_idx[i]]`` (rows, REF_SIZE) and schedule ``sched_idx[i]`` of sched_t
    (K-sets, K) and sched_v (K-sets, K, E_SIZE). Per flight: seeds (N,), n_steps (N,), logs
    (N, rows, L_SIZE) (rows may be 0: no histories) and summaries (N, M_SIZE).
    """
    n = seeds.shape[0]
    for i in prange(n):
        pi = param_idx[i]
        ti = table_idx[i]
        si = sched_idx[i]
        run_flight(
            P[pi],
            tp[pi],
            tables[ti],
            sched_t[si],
            sched_v[si],
            x0[pi],
            cs0[pi],
            seeds[i],
            n_steps[i],
            logs[i],
            log_every,
            summaries[i],
        )
