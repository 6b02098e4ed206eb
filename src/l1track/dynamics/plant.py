"""Multirotor model (1)-(4) with rotors, integrated by fixed-step RK4.

State ``x`` (``X_SIZE`` = 17): position p_w (3) [m], velocity v_w (3) [m/s], attitude
quaternion q_wb scalar-last (4), body rate omega_b (3) [rad/s], rotor speeds (4) [rad/s].

(4)  m v' = -m g e3 + lambda T R e3 - R A R^T v_a - c_q |v_a| v_a - R B omega + f_e
(2)  J omega' = -omega x J omega + tau_c - D omega - C R^T v_a + tau_e
with v_a = v - v_w, B = b S(e3), C = c S(e3), T and tau_c from the rotor thrusts, each
rotor's thrust and torque scaled by lambda and by its own effectiveness eta_i (faults).
A payload dm (``E_PAYLOAD``, a point mass at the centre of mass) makes m = m_vehicle + dm in (4),
weight included; J is unchanged.
Rotor drag A scales with mean rotor speed when enabled (RotorPy's rotor-drag model).

Per-hub aerodynamics (RotorPy 3.0's ``Multirotor.compute_body_wrench``, off unless
``hub_aero_on``): each hub i at r_i = (x_i, y_i, 0) sees the local airspeed
v_i = R^T v_a + omega x r_i and adds, in body axes, the rotor drag H_i = -w_i K v_i and the
translational lift k_h (v_i,x^2 + v_i,y^2) e3 (both applied at the hub, so with moment
r_i x F_i), the flapping moment -k_flap w_i v_i x e3, and at the CoM the parasitic drag
-|v_b| diag(c_D) v_b. None is scaled by lambda or eta_i (RotorPy's are not).

Vehicle vector ``vp`` (``V_SIZE``) and environment row ``env`` (``E_SIZE``) layouts are the
``V_*`` and ``E_*`` constants; :mod:`l1track.engine.pack` fills them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from l1track.layout import Layout
from l1track.math.so3 import quat_to_rot_entries

STATE = Layout(
    "state",
    [("position_w", 3), ("velocity_w", 3), ("quat_wb", 4), ("omega_b", 3), ("rotor_speed", 4)],
)
"""Plant state x: position [m], velocity [m/s], quaternion (x, y, z, w), body rate [rad/s],
rotor speeds [rad/s]."""
X_POS = STATE.at("position_w")
X_VEL = STATE.at("velocity_w")
X_QUAT = STATE.at("quat_wb")
X_OMEGA = STATE.at("omega_b")
X_ROTOR = STATE.at("rotor_speed")
X_SIZE = STATE.size

VEHICLE = Layout(
    "vehicle",
    [
        ("mass_kg", 1),
        ("gravity_m_s2", 1),
        ("inertia_kg_m2", 3),
        ("rotor_drag_n_s_per_m", 3),  # A (diagonal, body)
        ("flex_coupling_n_s", 1),  # B = b S(e3)
        ("angular_damping_n_m_s", 3),  # D
        ("offset_coupling_n_s", 1),  # C = c S(e3)
        ("quadratic_drag_n_s2_per_m2", 1),  # c_q
        ("rotor_drag_scales_with_speed", 1),  # 0 or 1
        ("thrust_coeff_n_per_rad2_s2", 1),
        ("torque_to_thrust_m", 1),
        ("motor_time_constant_s", 1),
        ("speed_min_rad_s", 1),
        ("speed_max_rad_s", 1),
        ("hover_speed_rad_s", 1),
        ("rotor_x_m", 4),
        ("rotor_y_m", 4),
        ("rotor_spin", 4),  # +1 counter-clockwise seen from above
        ("hub_aero_on", 1),  # 0 or 1: the per-hub terms below are evaluated
        ("hub_drag_n_s2_per_rad_m", 3),  # K: H_i = -w_i K (v_b + omega x r_i), at hub i
        ("translational_lift_n_s2_per_m2", 1),  # k_h: T_i += k_h |v_i,xy|^2
        ("flapping_moment_n_m_s2_per_rad_m", 1),  # k_flap: M_i = -k_flap w_i v_i x e3
        ("parasitic_drag_body_n_s2_per_m2", 3),  # -|v_b| diag(c) v_b, body, at the CoM
    ],
)
"""The plant's vehicle vector vp (filled by :mod:`l1track.engine.pack`)."""
V_MASS = VEHICLE.at("mass_kg")
V_G = VEHICLE.at("gravity_m_s2")
V_J = VEHICLE.at("inertia_kg_m2")
V_A = VEHICLE.at("rotor_drag_n_s_per_m")
V_B = VEHICLE.at("flex_coupling_n_s")
V_D = VEHICLE.at("angular_damping_n_m_s")
V_C = VEHICLE.at("offset_coupling_n_s")
V_CQ = VEHICLE.at("quadratic_drag_n_s2_per_m2")
V_DRAG_SCALES = VEHICLE.at("rotor_drag_scales_with_speed")
V_KF = VEHICLE.at("thrust_coeff_n_per_rad2_s2")
V_KM = VEHICLE.at("torque_to_thrust_m")
V_TAU_MOTOR = VEHICLE.at("motor_time_constant_s")
V_W_MIN = VEHICLE.at("speed_min_rad_s")
V_W_MAX = VEHICLE.at("speed_max_rad_s")
V_W_HOVER = VEHICLE.at("hover_speed_rad_s")
V_RX = VEHICLE.at("rotor_x_m")
V_RY = VEHICLE.at("rotor_y_m")
V_SPIN = VEHICLE.at("rotor_spin")
V_HUB_ON = VEHICLE.at("hub_aero_on")
V_HUB_K = VEHICLE.at("hub_drag_n_s2_per_rad_m")
V_LIFT = VEHICLE.at("translational_lift_n_s2_per_m2")
V_FLAP = VEHICLE.at("flapping_moment_n_m_s2_per_rad_m")
V_CD_BODY = VEHICLE.at("parasitic_drag_body_n_s2_per_m2")
V_SIZE = VEHICLE.size

ENVIRONMENT = Layout(
    "environment",
    [
        ("wind_w", 3),  # [m/s]
        ("control_effectiveness", 1),  # lambda
        ("force_w", 3),  # f_e [N]
        ("torque_b", 3),  # tau_e [N m]
        ("rotor_effectiveness", 4),  # eta_i (faults)
        ("payload_kg", 1),  # point mass at the centre of mass
    ],
)
"""One row of the disturbance schedule."""
E_WIND = ENVIRONMENT.at("wind_w")
E_LAMBDA = ENVIRONMENT.at("control_effectiveness")
E_FORCE = ENVIRONMENT.at("force_w")
E_TORQUE = ENVIRONMENT.at("torque_b")
E_ETA = ENVIRONMENT.at("rotor_effectiveness")
E_PAYLOAD = ENVIRONMENT.at("payload_kg")
E_SIZE = ENVIRONMENT.size


@njit(cache=True, error_model="numpy")
def rotor_wrench_entries(
    w0: float, w1: float, w2: float, w3: float, vp: np.ndarray, env: np.ndarray
) -> tuple[float, float, float, float]:
    """(T, tau_x, tau_y, tau_z) of :func:`rotor_wrench`, as scalars (no allocation)."""
    kf = vp[V_KF]
    km = vp[V_KM]
    lam = env[E_LAMBDA]
    t = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    for i in range(4):
        wi = w0 if i == 0 else (w1 if i == 1 else (w2 if i == 2 else w3))
        ti = lam * env[E_ETA + i] * kf * wi * wi
        t += ti
        tx += vp[V_RY + i] * ti
        ty -= vp[V_RX + i] * ti
        tz -= vp[V_SPIN + i] * km * ti
    return t, tx, ty, tz


@njit(cache=True, error_model="numpy")
def rotor_wrench(w: np.ndarray, vp: np.ndarray, env: np.ndarray, out: np.ndarray) -> None:
    """Collective thrust [N] and body torques [N m] of the rotors at speeds ``w``.

    ``out`` = (T, tau_x, tau_y, tau_z). Rotor i at (x_i, y_i) in body FLU axes pushes
    T_i e3: tau = (y_i T_i, -x_i T_i, -spin_i k_m T_i), spin +1 = counter-clockwise seen
    from above (its reaction torque on the body is clockwise, -z).
    """
    t, tx, ty, tz = rotor_wrench_entries(w[0], w[1], w[2], w[3], vp, env)
    out[0] = t
    out[1] = tx
    out[2] = ty
    out[3] = tz


@njit(cache=True, error_model="numpy", inline="always")
def plant_derivative(
    x: np.ndarray, w_cmd: np.ndarray, vp: np.ndarray, env: np.ndarray, dx: np.ndarray
) -> None:
    """dx/dt of model (1)-(4) with first-order motors toward ``w_cmd`` [rad/s].

    Allocation-free: the rotation, airspeed and wrench are scalars (called 4x per step).
    """
    # reciprocals once: a division costs several multiplications (rounding-level change);
    # the payload is a point mass at the CoM: it adds to m (and so to the weight), not to J
    inv_m = 1.0 / (vp[V_MASS] + env[E_PAYLOAD])
    qx = x[X_QUAT]
    qy = x[X_QUAT + 1]
    qz = x[X_QUAT + 2]
    qw = x[X_QUAT + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_rot_entries(qx, qy, qz, qw)
    om0 = x[X_OMEGA]
    om1 = x[X_OMEGA + 1]
    om2 = x[X_OMEGA + 2]
    w0 = x[X_ROTOR]
    w1 = x[X_ROTOR + 1]
    w2 = x[X_ROTOR + 2]
    w3 = x[X_ROTOR + 3]
    thrust, wr1, wr2, wr3 = rotor_wrench_entries(w0, w1, w2, w3, vp, env)
    va0 = x[X_VEL] - env[E_WIND]
    va1 = x[X_VEL + 1] - env[E_WIND + 1]
    va2 = x[X_VEL + 2] - env[E_WIND + 2]
    # body-frame airspeed R^T v_a
    vb0 = r00 * va0 + r10 * va1 + r20 * va2
    vb1 = r01 * va0 + r11 * va1 + r21 * va2
    vb2 = r02 * va0 + r12 * va1 + r22 * va2
    scale = 1.0
    if vp[V_DRAG_SCALES] > 0.5:
        scale = 0.25 * (abs(w0) + abs(w1) + abs(w2) + abs(w3)) / vp[V_W_HOVER]
    # A R^T v_a in body, then rotate: R A R^T v_a
    ab0 = scale * vp[V_A] * vb0
    ab1 = scale * vp[V_A + 1] * vb1
    ab2 = scale * vp[V_A + 2] * vb2
    nva = np.sqrt(va0 * va0 + va1 * va1 + va2 * va2)
    # B omega = b e3 x omega = b (-w_y, w_x, 0) in body
    bw0 = -vp[V_B] * om1
    bw1 = vp[V_B] * om0
    cq = vp[V_CQ]
    # per-hub aerodynamics in body axes: force (hf*) and moment (hm*) about the CoM
    hf0 = 0.0
    hf1 = 0.0
    hf2 = 0.0
    hm0 = 0.0
    hm1 = 0.0
    hm2 = 0.0
    if vp[V_HUB_ON] > 0.5:
        k0 = vp[V_HUB_K]
        k1 = vp[V_HUB_K + 1]
        k2 = vp[V_HUB_K + 2]
        kh = vp[V_LIFT]
        kfl = vp[V_FLAP]
        for i in range(4):
            wi = w0 if i == 0 else (w1 if i == 1 else (w2 if i == 2 else w3))
            rx = vp[V_RX + i]
            ry = vp[V_RY + i]
            # v_i = v_b + omega x r_i, r_i = (rx, ry, 0)
            u0 = vb0 - om2 * ry
            u1 = vb1 + om2 * rx
            u2 = vb2 + om0 * ry - om1 * rx
            g0 = -wi * k0 * u0
            g1 = -wi * k1 * u1
            g2 = -wi * k2 * u2 + kh * (u0 * u0 + u1 * u1)
            hf0 += g0
            hf1 += g1
            hf2 += g2
            # r_i x F_i, plus flapping -k_flap w_i (u1, -u0, 0)
            hm0 += ry * g2 - kfl * wi * u1
            hm1 += -rx * g2 + kfl * wi * u0
            hm2 += rx * g1 - ry * g0
        nvb = np.sqrt(vb0 * vb0 + vb1 * vb1 + vb2 * vb2)
        hf0 -= nvb * vp[V_CD_BODY] * vb0
        hf1 -= nvb * vp[V_CD_BODY + 1] * vb1
        hf2 -= nvb * vp[V_CD_BODY + 2] * vb2
    dx[X_POS] = x[X_VEL]
    dx[X_POS + 1] = x[X_VEL + 1]
    dx[X_POS + 2] = x[X_VEL + 2]
    f = thrust * r02
    f -= r00 * (ab0 + bw0) + r01 * (ab1 + bw1) + r02 * ab2
    f -= cq * nva * va0
    f += env[E_FORCE]
    f += r00 * hf0 + r01 * hf1 + r02 * hf2
    dx[X_VEL] = f * inv_m
    f = thrust * r12
    f -= r10 * (ab0 + bw0) + r11 * (ab1 + bw1) + r12 * ab2
    f -= cq * nva * va1
    f += env[E_FORCE + 1]
    f += r10 * hf0 + r11 * hf1 + r12 * hf2
    dx[X_VEL + 1] = f * inv_m
    f = thrust * r22
    f -= r20 * (ab0 + bw0) + r21 * (ab1 + bw1) + r22 * ab2
    f -= cq * nva * va2
    f += env[E_FORCE + 2]
    f += r20 * hf0 + r21 * hf1 + r22 * hf2
    dx[X_VEL + 2] = f * inv_m
    dx[X_VEL + 2] -= vp[V_G]
    # quaternion kinematics q' = 1/2 q (x) [omega, 0]  (scalar-last)
    dx[X_QUAT + 0] = 0.5 * (qw * om0 + qy * om2 - qz * om1)
    dx[X_QUAT + 1] = 0.5 * (qw * om1 + qz * om0 - qx * om2)
    dx[X_QUAT + 2] = 0.5 * (qw * om2 + qx * om1 - qy * om0)
    dx[X_QUAT + 3] = -0.5 * (qx * om0 + qy * om1 + qz * om2)
    # rotational dynamics (2), J diagonal
    jx = vp[V_J]
    jy = vp[V_J + 1]
    jz = vp[V_J + 2]
    hx = jx * om0
    hy = jy * om1
    hz = jz * om2
    # C R^T v_a = c e3 x vb = c (-vb_y, vb_x, 0)
    cv0 = -vp[V_C] * vb1
    cv1 = vp[V_C] * vb0
    tx = wr1 - (om1 * hz - om2 * hy) - vp[V_D] * om0 - cv0 + env[E_TORQUE]
    ty = wr2 - (om2 * hx - om0 * hz) - vp[V_D + 1] * om1 - cv1 + env[E_TORQUE + 1]
    tz = wr3 - (om0 * hy - om1 * hx) - vp[V_D + 2] * om2 + env[E_TORQUE + 2]
    tx += hm0
    ty += hm1
    tz += hm2
    dx[X_OMEGA] = tx / jx
    dx[X_OMEGA + 1] = ty / jy
    dx[X_OMEGA + 2] = tz / jz
    inv_tau = 1.0 / vp[V_TAU_MOTOR]
    dx[X_ROTOR] = (w_cmd[0] - w0) * inv_tau
    dx[X_ROTOR + 1] = (w_cmd[1] - w1) * inv_tau
    dx[X_ROTOR + 2] = (w_cmd[2] - w2) * inv_tau
    dx[X_ROTOR + 3] = (w_cmd[3] - w3) * inv_tau


@njit(cache=True, error_model="numpy", inline="always")
def rk4_step(
    x: np.ndarray,
    w_cmd: np.ndarray,
    vp: np.ndarray,
    env: np.ndarray,
    dt: float,
    work: np.ndarray,
) -> None:
    """Advance ``x`` in place by one classical RK4 step of ``dt`` [s]; renormalise q.

    ``work`` is scratch of shape (5, X_SIZE). Inputs (rotor commands, environment) are held
    constant over the step. The quaternion is renormalised after the step (an O(dt^5) change
    that keeps R in SO(3) to machine precision).
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    plant_derivative(x, w_cmd, vp, env, k1)
    for i in range(X_SIZE):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    plant_derivative(xt, w_cmd, vp, env, k2)
    for i in range(X_SIZE):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    plant_derivative(xt, w_cmd, vp, env, k3)
    for i in range(X_SIZE):
        xt[i] = x[i] + dt * k3[i]
    plant_derivative(xt, w_cmd, vp, env, k4)
    for i in range(X_SIZE):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    inv_n = 1.0 / np.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for i in range(4):
        x[X_QUAT + i] *= inv_n


@njit(cache=True, error_model="numpy")
def environment_at(t: float, sched_t: np.ndarray, sched_v: np.ndarray, out: np.ndarray) -> None:
    """Linear interpolation of the disturbance schedule, held beyond its ends."""
    n = sched_t.shape[0]
    if n == 1 or t <= sched_t[0]:
        for j in range(E_SIZE):
            out[j] = sched_v[0, j]
        return
    if t >= sched_t[n - 1]:
        for j in range(E_SIZE):
            out[j] = sched_v[n - 1, j]
        return
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if sched_t[mid] <= t:
            lo = mid
        else:
            hi = mid
    a = (t - sched_t[lo]) / (sched_t[hi] - sched_t[lo])
    for j in range(E_SIZE):
        out[j] = (1.0 - a) * sched_v[lo, j] + a * sched_v[hi, j]
