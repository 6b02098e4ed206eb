"""The compiled controller step: position law, L1 term, limits, attitude law, rate loop, mixer.

This is the one implementation of l1track's controller. The engine's closed loop
(:func:`l1track.engine.kernel.run_flight`) and the stepwise Python API
(:class:`l1track.control.stepwise.Controller`) both call :func:`position_attitude_update` at
the controller rate and :func:`rate_update` at the rate-loop rate.

Three flat vectors, each declared once as a :class:`~l1track.layout.Layout`:

- :data:`CONTROLLER` (``cp``): the controller's parameters in SI, including its own *model* of
  the vehicle (mass, inertia, rotor limits, allocation), which may differ from the plant's;
  built by :func:`l1track.control.resolve.resolve_controller`.
- :data:`CONTROLLER_STATE` (``cs``): everything the controller remembers between calls
  (integrator, predictor, theta-hat, filter, rate-loop integrator, last commands).
- :data:`MEASUREMENT` (``meas``): what the controller is given at a tick: position and
  velocity (world, z up), attitude quaternion (x, y, z, w) and body rate.

Measurement noise, latency, throttle percentages and crash checks belong to the engine.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from l1track.control.attitude import attitude_law_into, planned_attitude_into, planned_rate_into
from l1track.control.l1 import L1_WORK_SIZE, N_THETA, axes_decoupled, l1_substeps
from l1track.control.rate_loop import rate_loop
from l1track.dynamics.mixer import mix
from l1track.layout import Layout
from l1track.math.so3 import quat_to_rot_into
from l1track.trajectories.kernels import REF_ACC, REF_HEADING, REF_JERK, REF_VEL
from l1track.vehicle.params import GRAVITY_M_S2

__all__ = [
    "CONTROLLER",
    "CONTROLLER_STATE",
    "MEASUREMENT",
    "MODE_ADAPTIVE",
    "MODE_BASELINE",
    "MODE_COMPENSATIVE",
    "initial_controller_state",
    "l1_matrices",
    "position_attitude_update",
    "rate_update",
]

MODE_BASELINE = 0
MODE_ADAPTIVE = 1
MODE_COMPENSATIVE = 2

N_X = 9  # extended state [x_i, p, v] of model (9)

CONTROLLER = Layout(
    "controller",
    [
        ("mode", 1),  # MODE_*
        ("model_mass_kg", 1),  # the controller's m
        ("gravity_m_s2", 1),
        ("period_s", 1),  # Ts, position/attitude loop
        ("rate_period_s", 1),  # rate-loop period
        ("K_P", 3),  # N/m
        ("K_I", 3),  # N/(m s)
        ("K_D", 3),  # N s/m
        ("integrator_limit_m_s", 3),  # |x_i| per axis
        ("K_R", 3),  # rad/s
        ("use_planned_rate", 1),  # 0/1: omega_p feed-forward of (13)
        ("tilt_max_rad", 1),
        ("thrust_min_n", 1),  # collective
        ("thrust_max_n", 1),  # collective
        ("rate_kp", 3),  # 1/s
        ("rate_ki", 3),  # 1/s^2
        ("rate_kd", 3),  # -
        ("rate_integrator_limit_rad", 1),
        ("inertia_kg_m2", 3),  # the controller's J (diagonal)
        ("ff_linear_n_s_per_m", 1),
        ("ff_quadratic_n_s2_per_m2", 1),
        ("adaptation_gain", N_THETA),  # Gamma, SI
        ("filter_pole", 1),  # exp(-omega_f Ts_sub)
        ("filter_cutoff_rad_s", 1),
        ("projection_tolerance", 1),
        ("theta_lower", N_THETA),  # SI
        ("theta_upper", N_THETA),  # SI
        ("mixer_inverse", 16),  # (4, 4) row-major, columns (T, tau_x, tau_y, tau_z)
        ("rotor_thrust_min_n", 1),
        ("rotor_thrust_max_n", 1),
        ("thrust_coeff_n_per_rad2_s2", 1),
        ("rotor_speed_min_rad_s", 1),
        ("rotor_speed_max_rad_s", 1),
        ("min_thrust_fraction", 1),
        ("l1_substeps", 1),
        ("limit_aware", 1),  # 0/1: the predictor sees the limited force (docs/decisions)
        ("mass_error", 3),  # Gamma_m (0: off), lower, upper bound [kg] of the mass-error term
        ("Phi", N_X * N_X),
        ("G_Be", N_X * 3),
        ("G_Bref", N_X * N_X),
        ("G_L", N_X * N_X),
        ("BeT_P", 3 * N_X),
    ],
)
C_MODE = CONTROLLER.at("mode")
C_M = CONTROLLER.at("model_mass_kg")
C_G = CONTROLLER.at("gravity_m_s2")
C_TS = CONTROLLER.at("period_s")
C_TR = CONTROLLER.at("rate_period_s")
C_KP, C_KP_END = CONTROLLER.span("K_P")
C_KI, C_KI_END = CONTROLLER.span("K_I")
C_KD, C_KD_END = CONTROLLER.span("K_D")
C_XI_MAX = CONTROLLER.at("integrator_limit_m_s")
C_KR, C_KR_END = CONTROLLER.span("K_R")
C_USE_WP = CONTROLLER.at("use_planned_rate")
C_TILT_MAX = CONTROLLER.at("tilt_max_rad")
C_TC_MIN = CONTROLLER.at("thrust_min_n")
C_TC_MAX = CONTROLLER.at("thrust_max_n")
C_RKP, C_RKP_END = CONTROLLER.span("rate_kp")
C_RKI, C_RKI_END = CONTROLLER.span("rate_ki")
C_RKD, C_RKD_END = CONTROLLER.span("rate_kd")
C_RI_MAX = CONTROLLER.at("rate_integrator_limit_rad")
C_J, C_J_END = CONTROLLER.span("inertia_kg_m2")
C_FF_CL = CONTROLLER.at("ff_linear_n_s_per_m")
C_FF_CQ = CONTROLLER.at("ff_quadratic_n_s2_per_m2")
C_GAMMA, C_GAMMA_END = CONTROLLER.span("adaptation_gain")
C_AF = CONTROLLER.at("filter_pole")
C_WF = CONTROLLER.at("filter_cutoff_rad_s")
C_EPS = CONTROLLER.at("projection_tolerance")
C_TH_LO, C_TH_LO_END = CONTROLLER.span("theta_lower")
C_TH_HI, C_TH_HI_END = CONTROLLER.span("theta_upper")
C_MINV, C_MINV_END = CONTROLLER.span("mixer_inverse")
C_T_ROT_MIN = CONTROLLER.at("rotor_thrust_min_n")
C_T_ROT_MAX = CONTROLLER.at("rotor_thrust_max_n")
C_KF = CONTROLLER.at("thrust_coeff_n_per_rad2_s2")
C_W_MIN = CONTROLLER.at("rotor_speed_min_rad_s")
C_W_MAX = CONTROLLER.at("rotor_speed_max_rad_s")
C_MIN_THRUST_FRAC = CONTROLLER.at("min_thrust_fraction")
C_L1_SUB = CONTROLLER.at("l1_substeps")
C_LIMIT_AWARE = CONTROLLER.at("limit_aware")
C_MASS, C_MASS_END = CONTROLLER.span("mass_error")
C_PHI, C_PHI_END = CONTROLLER.span("Phi")
C_GBE, C_GBE_END = CONTROLLER.span("G_Be")
C_GBREF, C_GBREF_END = CONTROLLER.span("G_Bref")
C_GL, C_GL_END = CONTROLLER.span("G_L")
C_BETP, C_BETP_END = CONTROLLER.span("BeT_P")
C_SIZE = CONTROLLER.size

CONTROLLER_STATE = Layout(
    "controller_state",
    [
        ("integrator_m_s", 3),  # x_i of (18)
        ("predictor_state", N_X),  # x-hat of (27)
        ("theta_hat", N_THETA),  # SI
        ("u_adaptive_n", 3),  # u_ad of (29)
        ("omega_cmd_b", 3),  # omega_c of (13) [rad/s]
        ("thrust_cmd_n", 1),  # T_c
        ("rate_integrator_rad", 3),
        ("omega_prev_b", 3),  # last body rate seen by the rate loop
        ("saturated_last", 1),  # 0/1: the last mixer call hit a rotor limit
        ("force_des_w", 3),  # f_d after limits [N]
        ("u_baseline_n", 3),
        ("disturbance_estimate_n", 3),  # phi^T theta-hat
        ("prediction_error", N_X),
        ("position_meas_w", 3),  # last measurement given
        ("velocity_meas_w", 3),
        ("rotor_speed_cmd_rad_s", 4),
        ("limited", 1),  # 0/1: a tilt or thrust limit acted at the last tick
        ("rotor_thrust_cmd_n", 4),
        ("torque_cmd_b", 3),  # rate-loop torque [N m]
        ("attitude_sp_wb", 9),  # planned attitude R_p (row-major)
        ("limit_excess_n", 3),  # limited minus unlimited f_d at the last tick [N]
        ("fallback", 1),  # 0/1: the degenerate-thrust fallback acted at the last tick
        ("mass_error_hat_kg", 1),  # optional mass-error estimate (D17)
    ],
)
S_XI, S_XI_END = CONTROLLER_STATE.span("integrator_m_s")
S_XHAT, S_XHAT_END = CONTROLLER_STATE.span("predictor_state")
S_THETA, S_THETA_END = CONTROLLER_STATE.span("theta_hat")
S_UAD, S_UAD_END = CONTROLLER_STATE.span("u_adaptive_n")
S_WC, S_WC_END = CONTROLLER_STATE.span("omega_cmd_b")
S_TC = CONTROLLER_STATE.at("thrust_cmd_n")
S_RI, S_RI_END = CONTROLLER_STATE.span("rate_integrator_rad")
S_WPREV, S_WPREV_END = CONTROLLER_STATE.span("omega_prev_b")
S_SAT_LAST = CONTROLLER_STATE.at("saturated_last")
S_FD, S_FD_END = CONTROLLER_STATE.span("force_des_w")
S_UBL = CONTROLLER_STATE.at("u_baseline_n")
S_SIGMA, S_SIGMA_END = CONTROLLER_STATE.span("disturbance_estimate_n")
S_EHAT, S_EHAT_END = CONTROLLER_STATE.span("prediction_error")
S_PMEAS = CONTROLLER_STATE.at("position_meas_w")
S_VMEAS = CONTROLLER_STATE.at("velocity_meas_w")
S_WCMD, S_WCMD_END = CONTROLLER_STATE.span("rotor_speed_cmd_rad_s")
S_LIMITED = CONTROLLER_STATE.at("limited")
S_TROT, S_TROT_END = CONTROLLER_STATE.span("rotor_thrust_cmd_n")
S_TAU, S_TAU_END = CONTROLLER_STATE.span("torque_cmd_b")
S_RSP, S_RSP_END = CONTROLLER_STATE.span("attitude_sp_wb")
S_EXCESS, S_EXCESS_END = CONTROLLER_STATE.span("limit_excess_n")
S_FALLBACK = CONTROLLER_STATE.at("fallback")
S_MHAT, S_MHAT_END = CONTROLLER_STATE.span("mass_error_hat_kg")
CS_SIZE = CONTROLLER_STATE.size

MEASUREMENT = Layout(
    "measurement",
    [("position_w", 3), ("velocity_w", 3), ("quat_wb", 4), ("omega_b", 3)],
)
Y_POS = MEASUREMENT.at("position_w")
Y_VEL = MEASUREMENT.at("velocity_w")
Y_QUAT, Y_QUAT_END = MEASUREMENT.span("quat_wb")
Y_OMEGA, Y_OMEGA_END = MEASUREMENT.span("omega_b")
Y_SIZE = MEASUREMENT.size

# ---- scratch of one tick (preallocated by the caller; nothing is allocated per tick) ----
SCRATCH = Layout(
    "controller_scratch",
    [
        ("e_p", 3),
        ("e_v", 3),
        ("u", 3),
        ("f_dot", 3),
        ("x_e", N_X),
        ("r", N_X),
        ("f_unlimited", 3),
        ("b_d1", 3),
        ("omega_p", 3),
        ("l1", L1_WORK_SIZE),
    ],
)
W_EP, W_EP_END = SCRATCH.span("e_p")
W_EV, W_EV_END = SCRATCH.span("e_v")
W_U, W_U_END = SCRATCH.span("u")
W_FDOT, W_FDOT_END = SCRATCH.span("f_dot")
W_XE, W_XE_END = SCRATCH.span("x_e")
W_R, W_R_END = SCRATCH.span("r")
W_FU, W_FU_END = SCRATCH.span("f_unlimited")
W_BD1, W_BD1_END = SCRATCH.span("b_d1")
W_WP, W_WP_END = SCRATCH.span("omega_p")
W_L1, W_L1_END = SCRATCH.span("l1")
W_SIZE = SCRATCH.size
MATS_SHAPE = (3, 3, 3)  # R_p, R, R_e


@njit(cache=True)
def l1_matrices(
    cp: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, G_Be, G_Bref, G_L, B_e^T P) of the L1 law as matrix views of ``cp``."""
    return (
        cp[C_PHI:C_PHI_END].reshape((N_X, N_X)),
        cp[C_GBE:C_GBE_END].reshape((N_X, 3)),
        cp[C_GBREF:C_GBREF_END].reshape((N_X, N_X)),
        cp[C_GL:C_GL_END].reshape((N_X, N_X)),
        cp[C_BETP:C_BETP_END].reshape((3, N_X)),
    )


@njit(cache=True)
def l1_decoupled(cp: np.ndarray) -> bool:
    """True when the adaptive law's axes decouple (:func:`l1track.control.l1.axes_decoupled`)."""
    if int(cp[C_MODE]) != MODE_ADAPTIVE:
        return False
    Phi, G_Be, _, _, BeT_P = l1_matrices(cp)
    return axes_decoupled(Phi, G_Be, BeT_P)


@njit(cache=True, error_model="numpy")
def position_attitude_update(
    cp: np.ndarray,
    cs: np.ndarray,
    meas: np.ndarray,
    ref: np.ndarray,
    work: np.ndarray,
    mats: np.ndarray,
    l1m: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    decoupled: bool,
) -> int:
    """Position and attitude control at one tick; returns 1 if the degenerate fallback acted.

    Implements (14), (17)-(19) with the L1 term (27)-(29) or the drag feed-forward, the tilt
    and thrust limits, the planned attitude (10) and the attitude law (13). Writes omega_c,
    T_c, f_d and R_p into the controller state ``cs``.

    Args:
        cp: controller parameters (:data:`CONTROLLER`).
        cs: controller state (:data:`CONTROLLER_STATE`), updated in place.
        meas: measurement (:data:`MEASUREMENT`): position, velocity, quaternion, body rate.
        ref: reference row (``trajectories.kernels.REF_*``): position to snap, heading.
        work: scratch (:data:`SCRATCH`); mats: scratch (3, 3, 3).
        l1m: :func:`l1_matrices` of ``cp``; decoupled: :func:`l1_decoupled` of ``cp``.
    """
    m = cp[C_M]
    g = cp[C_G]
    Ts = cp[C_TS]
    pm = meas[Y_POS : Y_POS + 3]
    vm = meas[Y_VEL : Y_VEL + 3]
    for i in range(3):
        cs[S_PMEAS + i] = pm[i]
        cs[S_VMEAS + i] = vm[i]
    ep = work[W_EP:W_EP_END]
    ev = work[W_EV:W_EV_END]
    u = work[W_U:W_U_END]
    for i in range(3):
        ep[i] = pm[i] - ref[i]
        ev[i] = vm[i] - ref[REF_VEL + i]
        ubl = -cp[C_KI + i] * cs[S_XI + i] - cp[C_KP + i] * ep[i] - cp[C_KD + i] * ev[i]
        cs[S_UBL + i] = ubl
        u[i] = ubl
    mode = int(cp[C_MODE])
    # d/dt of f_d for the planned rate: m j_d - K_I e_p - K_P e_v (d/dt of (19) with e_v' ~ 0)
    fdot = work[W_FDOT:W_FDOT_END]
    for i in range(3):
        fdot[i] = m * ref[REF_JERK + i] - cp[C_KI + i] * ep[i] - cp[C_KP + i] * ev[i]
    if mode == MODE_ADAPTIVE:
        xe = work[W_XE:W_XE_END]
        r = work[W_R:W_R_END]
        for i in range(3):
            xe[i] = cs[S_XI + i]
            xe[3 + i] = pm[i]
            xe[6 + i] = vm[i]
            r[i] = ref[i]
            r[3 + i] = ref[REF_VEL + i]
            r[6 + i] = ref[REF_ACC + i]
        n_sub = int(cp[C_L1_SUB])
        Phi, G_Be, G_Bref, G_L, BeT_P = l1m
        l1_substeps(
            xe,
            r,
            cs[S_XHAT:S_XHAT_END],
            cs[S_THETA:S_THETA_END],
            cs[S_UAD:S_UAD_END],
            Phi,
            G_Be,
            G_Bref,
            G_L,
            BeT_P,
            cp[C_GAMMA:C_GAMMA_END],
            cp[C_AF],
            cp[C_TH_LO:C_TH_LO_END],
            cp[C_TH_HI:C_TH_HI_END],
            cp[C_EPS],
            Ts / n_sub,
            cs[S_EHAT:S_EHAT_END],
            cs[S_SIGMA:S_SIGMA_END],
            n_sub,
            work[W_L1:W_L1_END],
            decoupled,
            cs[S_EXCESS:S_EXCESS_END],
            cs[S_MHAT:S_MHAT_END],
            cp[C_MASS:C_MASS_END],
        )
        for i in range(3):
            u[i] += cs[S_UAD + i]
            fdot[i] += -cp[C_WF] * (cs[S_UAD + i] + cs[S_SIGMA + i])
    elif mode == MODE_COMPENSATIVE:
        vd0 = ref[REF_VEL]
        vd1 = ref[REF_VEL + 1]
        vd2 = ref[REF_VEL + 2]
        nvd = np.sqrt(vd0 * vd0 + vd1 * vd1 + vd2 * vd2)
        for i in range(3):
            u[i] += (cp[C_FF_CL] + cp[C_FF_CQ] * nvd) * ref[REF_VEL + i]
    fd = cs[S_FD:S_FD_END]
    fu = work[W_FU:W_FU_END]
    for i in range(3):
        fd[i] = m * ref[REF_ACC + i] + u[i]
    fd[2] += m * g
    for i in range(3):
        fu[i] = fd[i]
    limited = False
    fallback = 0
    fmin = cp[C_MIN_THRUST_FRAC] * m * g
    if fd[2] < fmin:
        # degenerate or downward demand: level attitude, minimum collective (docs/conventions)
        fd[0] = 0.0
        fd[1] = 0.0
        fd[2] = fmin
        limited = True
        fallback = 1
    else:
        h = np.sqrt(fd[0] * fd[0] + fd[1] * fd[1])
        hmax = np.tan(cp[C_TILT_MAX]) * fd[2]
        if h > hmax:
            s = hmax / h
            fd[0] *= s
            fd[1] *= s
            limited = True
    nf = np.sqrt(fd[0] * fd[0] + fd[1] * fd[1] + fd[2] * fd[2])
    tc = nf
    if tc > cp[C_TC_MAX]:
        tc = cp[C_TC_MAX]
        limited = True
    elif tc < cp[C_TC_MIN]:
        tc = cp[C_TC_MIN]
    cs[S_TC] = tc
    cs[S_LIMITED] = 1.0 if limited else 0.0
    cs[S_FALLBACK] = float(fallback)
    # what the limits took away from the demanded force (the collective limit scales f_d):
    # with limit_aware on, the predictor is driven by it at the next tick (docs/decisions.md)
    aware = cp[C_LIMIT_AWARE] > 0.5 and mode == MODE_ADAPTIVE
    ts = tc / nf if nf > 0.0 else 1.0
    for i in range(3):
        cs[S_EXCESS + i] = (ts * fd[i] - fu[i]) if (aware and limited) else 0.0
    psi = ref[REF_HEADING]
    bd1 = work[W_BD1:W_BD1_END]
    bd1[0] = np.cos(psi)
    bd1[1] = np.sin(psi)
    bd1[2] = 0.0
    R_p = mats[0]
    R = mats[1]
    R_e = mats[2]
    planned_attitude_into(fd, bd1, R_p)
    for i in range(3):
        for j in range(3):
            cs[S_RSP + 3 * i + j] = R_p[i, j]
    wp = work[W_WP:W_WP_END]
    if cp[C_USE_WP] > 0.5 and fallback == 0:
        planned_rate_into(fd, fdot, bd1, wp)
    else:
        wp[0] = 0.0
        wp[1] = 0.0
        wp[2] = 0.0
    quat_to_rot_into(meas[Y_QUAT:Y_QUAT_END], R)
    attitude_law_into(R, R_p, cp[C_KR:C_KR_END], wp, R_e, cs[S_WC:S_WC_END])
    # integrator (18) with conditional anti-windup and clamp
    hold = limited or cs[S_SAT_LAST] > 0.5
    for i in range(3):
        if not (hold and cs[S_XI + i] * ep[i] > 0.0):
            xmax = cp[C_XI_MAX + i]
            cs[S_XI + i] = min(max(cs[S_XI + i] + Ts * ep[i], -xmax), xmax)
    return fallback


@njit(cache=True, error_model="numpy", inline="always")
def rate_update(cp: np.ndarray, cs: np.ndarray, omega_b: np.ndarray, minv: np.ndarray) -> bool:
    """Rate loop and mixer; writes torque, rotor thrust and speed commands; returns saturation.

    ``omega_b`` is the measured body rate [rad/s]; ``minv`` the inverse allocation matrix
    (4, 4), a view of ``cp`` made once by the caller.
    """
    tau = cs[S_TAU:S_TAU_END]
    rate_loop(
        cs[S_WC:S_WC_END],
        omega_b,
        cs[S_WPREV:S_WPREV_END],
        cs[S_RI:S_RI_END],
        cp[C_RKP:C_RKP_END],
        cp[C_RKI:C_RKI_END],
        cp[C_RKD:C_RKD_END],
        cp[C_RI_MAX],
        cp[C_J:C_J_END],
        cp[C_TR],
        tau,
    )
    for i in range(3):
        cs[S_WPREV + i] = omega_b[i]
    thr = cs[S_TROT:S_TROT_END]
    sat = mix(cs[S_TC], tau, minv, cp[C_T_ROT_MIN], cp[C_T_ROT_MAX], thr)
    wmin = cp[C_W_MIN]
    wmax = cp[C_W_MAX]
    for i in range(4):
        w = np.sqrt(max(thr[i], 0.0) / cp[C_KF])
        cs[S_WCMD + i] = min(max(w, wmin), wmax)
    cs[S_SAT_LAST] = 1.0 if sat else 0.0
    return sat


UPDATE_OK = 0
UPDATE_FALLBACK = 1  # the degenerate-thrust fallback acted
UPDATE_NON_FINITE = -1  # a non-finite measurement or reference: nothing was changed
UPDATE_NOT_ROTATION = -2  # the quaternion is not unit-norm (|1 - |q|| > 1e-3)


@njit(cache=True, error_model="numpy")
def controller_update(
    cp: np.ndarray,
    cs: np.ndarray,
    meas: np.ndarray,
    ref: np.ndarray,
    work: np.ndarray,
    mats: np.ndarray,
    decoupled: bool,
) -> int:
    """:func:`position_attitude_update` for callers outside the engine, inputs checked first.

    Returns ``UPDATE_OK`` or ``UPDATE_FALLBACK`` after the update, or, leaving ``cs``
    untouched, ``UPDATE_NON_FINITE`` / ``UPDATE_NOT_ROTATION``. The arithmetic of the update
    is the engine's, so the results are the same bit for bit.
    """
    ok = True
    for i in range(meas.size):
        ok &= meas[i] * 0.0 == 0.0
    for i in range(ref.size):
        ok &= ref[i] * 0.0 == 0.0
    if not ok:
        return UPDATE_NON_FINITE
    nq = 0.0
    for i in range(4):
        nq += meas[Y_QUAT + i] * meas[Y_QUAT + i]
    if abs(np.sqrt(nq) - 1.0) > 1e-3:
        return UPDATE_NOT_ROTATION
    return position_attitude_update(cp, cs, meas, ref, work, mats, l1_matrices(cp), decoupled)


@njit(cache=True, error_model="numpy")
def controller_rate_update(cp: np.ndarray, cs: np.ndarray, omega_b: np.ndarray) -> bool:
    """:func:`rate_update` for callers outside the engine."""
    return rate_update(cp, cs, omega_b, cp[C_MINV:C_MINV_END].reshape((4, 4)))


@njit(cache=True, error_model="numpy")
def attitude_setpoint_update(
    cp: np.ndarray,
    cs: np.ndarray,
    meas: np.ndarray,
    R_sp: np.ndarray,
    thrust_n: float,
    omega_ff_b: np.ndarray,
) -> None:
    """Attitude law (13) on an external setpoint (R_sp, collective thrust, rate feed-forward).

    For an autopilot-style inner loop (an attitude + thrust setpoint from elsewhere, as
    MAVLink's SET_ATTITUDE_TARGET carries): writes omega_c and T_c (clamped to the collective
    limits) into ``cs``; the position law and the L1 state are untouched.
    """
    R = np.empty((3, 3))
    R_e = np.empty((3, 3))
    quat_to_rot_into(meas[Y_QUAT:Y_QUAT_END], R)
    attitude_law_into(R, R_sp, cp[C_KR:C_KR_END], omega_ff_b, R_e, cs[S_WC:S_WC_END])
    cs[S_TC] = min(max(thrust_n, cp[C_TC_MIN]), cp[C_TC_MAX])
    for i in range(3):
        for j in range(3):
            cs[S_RSP + 3 * i + j] = R_sp[i, j]


def initial_controller_state(
    model_mass_kg: float,
    position_m: np.ndarray,
    velocity_m_s: np.ndarray,
    rotor_speed_rad_s: float,
) -> np.ndarray:
    """Controller at rest at a hover: hover thrust, predictor at the state, rotors at hover."""
    cs0 = np.zeros(CS_SIZE)
    weight = model_mass_kg * GRAVITY_M_S2
    cs0[S_TC] = weight
    cs0[S_XHAT + 3 : S_XHAT + 6] = position_m
    cs0[S_XHAT + 6 : S_XHAT_END] = velocity_m_s
    cs0[S_WCMD:S_WCMD_END] = rotor_speed_rad_s
    cs0[S_TROT:S_TROT_END] = 0.25 * weight
    # level attitude setpoint until the first tick
    cs0[S_RSP:S_RSP_END] = np.eye(3).ravel()
    return cs0
