"""L1 adaptive augmentation (27)-(29), discretised exactly at the controller rate.

theta = [c0 (3) N, c_l N s/m, c_q N s^2/m^2]; phi^T theta = c0 - c_l v - c_q |v| v [N].
Per controller tick k (period Ts), with x_e = [x_i, p, v]:

1. prediction error e = x_e - xhat_e;
2. adaptation (28): theta <- clip(theta + Ts Gamma Proj(theta, phi(v) B_e^T P e));
3. filter (29), exact for a held input: u_ad <- a u_ad - (1 - a) phi^T theta, a = exp(-w_f Ts);
4. predictor (27), exact for held inputs: xhat <- Phi xhat + G_Be (u_ad + phi^T theta)
   + G_Bref r + G_L x_e, where Phi = exp((A_ref - L) Ts) and G_* = int_0^Ts exp(.) ds (.).

The projection is the smooth, separable variant of Hovakimyan & Cao (2010, App. B) on a box:
for component i with centre c_i and half-width r_i, f_i = ((1 + eps)(theta_i - c_i)^2 - r_i^2)
/ (eps r_i^2), and Proj_i = y_i (1 - f_i) when f_i > 0 and y_i df_i > 0, else y_i. After the
Euler step the estimate is clipped to the box, so it never leaves the bound set.

Example:
    >>> import numpy as np
    >>> from l1track.control.l1 import projection
    >>> lo = np.zeros(1); hi = np.ones(1)
    >>> float(projection(np.array([1.0]), np.array([5.0]), lo, hi, 0.1)[0])
    0.0
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_THETA = 5


@njit(cache=True, error_model="numpy", inline="always")
def projection_into(
    theta: np.ndarray,
    y: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    eps: float,
    out: np.ndarray,
) -> None:
    """:func:`projection` written into ``out`` (may alias ``y``); no allocation."""
    for i in range(theta.size):
        c = 0.5 * (lo[i] + hi[i])
        r = 0.5 * (hi[i] - lo[i])
        d = theta[i] - c
        f = ((1.0 + eps) * d * d - r * r) / (eps * r * r)
        # grad f_i = 2 (1 + eps) d / (eps r^2) has the sign of d: test y_i d, no division
        yi = y[i]
        if f > 0.0 and yi * d > 0.0:
            out[i] = yi * (1.0 - min(f, 1.0))
        else:
            out[i] = yi


@njit(cache=True)
def projection(
    theta: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: float
) -> np.ndarray:
    """Smooth projection operator Proj(theta, y) on the box [lo, hi] with tolerance eps."""
    out = np.empty(theta.size)
    projection_into(theta, y, lo, hi, eps, out)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def regressor_transpose_times(v: np.ndarray, theta: np.ndarray, out: np.ndarray) -> None:
    """out = phi(v)^T theta = c0 - c_l v - c_q |v| v (3) [N]."""
    nv = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    for i in range(3):
        out[i] = theta[i] - theta[3] * v[i] - theta[4] * nv * v[i]


@njit(cache=True, error_model="numpy", inline="always")
def regressor_times(v: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """out = phi(v) w (5), phi = [I3; -v^T; -|v| v^T]."""
    nv = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    vw = v[0] * w[0] + v[1] * w[1] + v[2] * w[2]
    out[0] = w[0]
    out[1] = w[1]
    out[2] = w[2]
    out[3] = -vw
    out[4] = -nv * vw


L1_WORK_SIZE = 30
"""Scratch length :func:`l1_substeps` needs."""


@njit(cache=True)
def axes_decoupled(Phi: np.ndarray, G_Be: np.ndarray, BeT_P: np.ndarray) -> bool:
    """True when the three axes of model (9) decouple: every cross-axis entry is exactly 0.

    Extended state [x_i, p, v] puts axis a at indices a, 3 + a, 6 + a. With diagonal gains,
    L = l I and Q = q I (as :mod:`l1track.engine.pack` builds them) Phi, G_Be and B_e^T P
    have non-zeros only within an axis, two thirds of their entries being exact zeros.
    """
    for i in range(9):
        for j in range(9):
            if i % 3 != j % 3 and Phi[i, j] != 0.0:
                return False
        for j in range(3):
            if i % 3 != j and G_Be[i, j] != 0.0:
                return False
    for i in range(3):
        for j in range(9):
            if j % 3 != i and BeT_P[i, j] != 0.0:
                return False
    return True


@njit(cache=True, error_model="numpy")
def l1_substeps(
    xe: np.ndarray,
    r: np.ndarray,
    xhat: np.ndarray,
    theta: np.ndarray,
    u_ad: np.ndarray,
    Phi: np.ndarray,
    G_Be: np.ndarray,
    G_Bref: np.ndarray,
    G_L: np.ndarray,
    BeT_P: np.ndarray,
    gamma: np.ndarray,
    a_f: float,
    lo: np.ndarray,
    hi: np.ndarray,
    eps: float,
    Ts: float,
    e_out: np.ndarray,
    sigma_out: np.ndarray,
    n_sub: int,
    work: np.ndarray,
    decoupled: bool,
    u_extra: np.ndarray,
    mass_hat: np.ndarray,
    mass_par: np.ndarray,
) -> None:
    """``n_sub`` exact sub-steps of :func:`l1_step` (period ``Ts`` each), ``xe`` and ``r`` held.

    ``mass_hat`` (1) [kg] is the optional mass-error estimate and ``mass_par`` = (Gamma_m,
    lower, upper) its gain and projection bounds: the regressor gains the term
    ``mass_hat a_d`` (``a_d = r[6:9]``, the reference acceleration), the force a mass error
    leaves when the vehicle accelerates (beyond the paper: D17). Gamma_m = 0 turns it off.

    ``u_extra`` (3) [N] is added to the predictor's input u_ad + phi^T theta: the part of the
    last applied force that the limits changed, when the controller is limit-aware (zeros
    otherwise; see ``docs/decisions.md``).

    The held-input part of the predictor, G_Bref r + G_L x_e, is formed once for all
    sub-steps. When ``decoupled`` (:func:`axes_decoupled`), the products with Phi, G_Be and
    B_e^T P visit only the within-axis entries, in the same order as the full products: the
    skipped terms are exact zeros, whose products add +-0, so both ways give the same sums
    for finite states (``tests/test_jit_equivalence.py`` checks both ways).
    ``work`` is scratch of length >= ``L1_WORK_SIZE``; nothing is allocated.
    """
    w = work[0:3]
    y = work[3:8]
    drive = work[8:11]
    held = work[11:20]
    nx = work[20:29]
    ym = work[29:30]
    mass_on = mass_par[0] > 0.0
    a_d = r[6:9]
    for i in range(9):
        acc = 0.0
        for j in range(9):
            acc += G_Bref[i, j] * r[j] + G_L[i, j] * xe[j]
        held[i] = acc
    v = xe[6:9]
    for _ in range(n_sub):
        for i in range(9):
            e_out[i] = xe[i] - xhat[i]
        if decoupled:
            for i in range(3):
                w[i] = (
                    BeT_P[i, i] * e_out[i]
                    + BeT_P[i, 3 + i] * e_out[3 + i]
                    + BeT_P[i, 6 + i] * e_out[6 + i]
                )
        else:
            for i in range(3):
                acc = 0.0
                for j in range(9):
                    acc += BeT_P[i, j] * e_out[j]
                w[i] = acc
        regressor_times(v, w, y)
        projection_into(theta, y, lo, hi, eps, y)
        for i in range(N_THETA):
            theta[i] = min(max(theta[i] + Ts * gamma[i] * y[i], lo[i]), hi[i])
        regressor_transpose_times(v, theta, sigma_out)
        if mass_on:
            ym[0] = a_d[0] * w[0] + a_d[1] * w[1] + a_d[2] * w[2]
            projection_into(mass_hat, ym, mass_par[1:2], mass_par[2:3], eps, ym)
            mass_hat[0] = min(max(mass_hat[0] + Ts * mass_par[0] * ym[0], mass_par[1]), mass_par[2])
            for i in range(3):
                sigma_out[i] += mass_hat[0] * a_d[i]
        for i in range(3):
            u_ad[i] = a_f * u_ad[i] - (1.0 - a_f) * sigma_out[i]
        for i in range(3):
            drive[i] = u_ad[i] + sigma_out[i] + u_extra[i]
        if decoupled:
            for i in range(9):
                a = i % 3
                acc = held[i]
                acc += Phi[i, a] * xhat[a]
                acc += Phi[i, 3 + a] * xhat[3 + a]
                acc += Phi[i, 6 + a] * xhat[6 + a]
                nx[i] = acc + G_Be[i, a] * drive[a]
        else:
            for i in range(9):
                acc = held[i]
                for j in range(9):
                    acc += Phi[i, j] * xhat[j]
                for j in range(3):
                    acc += G_Be[i, j] * drive[j]
                nx[i] = acc
        for i in range(9):
            xhat[i] = nx[i]


@njit(cache=True)
def l1_step(
    xe: np.ndarray,
    r: np.ndarray,
    xhat: np.ndarray,
    theta: np.ndarray,
    u_ad: np.ndarray,
    Phi: np.ndarray,
    G_Be: np.ndarray,
    G_Bref: np.ndarray,
    G_L: np.ndarray,
    BeT_P: np.ndarray,
    gamma: np.ndarray,
    a_f: float,
    lo: np.ndarray,
    hi: np.ndarray,
    eps: float,
    Ts: float,
    e_out: np.ndarray,
    sigma_out: np.ndarray,
) -> None:
    """One controller tick of the L1 law; updates ``xhat``, ``theta``, ``u_ad`` in place.

    Args:
        xe: measured extended state [x_i, p, v] (9).
        r: reference [p_d, v_d, a_d] (9).
        xhat, theta, u_ad: controller state (9), (5), (3), updated in place.
        Phi, G_Be, G_Bref, G_L: exact discretisation (9x9, 9x3, 9x9, 9x9).
        BeT_P: B_e^T P (3x9).
        gamma: adaptation gains (5); a_f: filter pole exp(-w_f Ts); lo, hi, eps: projection.
        Ts: controller period [s].
        e_out: prediction error written here (9); sigma_out: phi^T theta written here (3) [N].

    Same code as :func:`l1_substeps` with one sub-step (the compiled loop calls that one).
    """
    work = np.empty(L1_WORK_SIZE)
    l1_substeps(
        xe,
        r,
        xhat,
        theta,
        u_ad,
        Phi,
        G_Be,
        G_Bref,
        G_L,
        BeT_P,
        gamma,
        a_f,
        lo,
        hi,
        eps,
        Ts,
        e_out,
        sigma_out,
        1,
        work,
        axes_decoupled(Phi, G_Be, BeT_P),
        np.zeros(3),
        np.zeros(1),
        np.zeros(3),
    )
