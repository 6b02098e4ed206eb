"""The L1 law (27)-(29) on the control-oriented model (9): a point mass, force delivered.

This isolates the adaptive law from attitude and rotor dynamics: theta-hat must converge to
the true constant parameters under a persistently exciting trajectory, and the tracking
error must shrink as Gamma and omega_f grow (claim (30)).
"""

from __future__ import annotations

import math

import numpy as np

from l1track.control.l1 import l1_step
from l1track.control.l1_design import discretize_predictor, lyapunov_P, reference_model

M = 1.0
G = 9.81
K_P, K_I, K_D = (np.full(3, k * M * G) for k in (0.377, 0.129, 0.202))
C0 = np.array([1.0, -0.5, 0.3])


def fly_model9(
    *,
    gamma_n: float,
    omega_f: float = 10.0,
    cl: float = 0.35,
    cq: float = 0.03,
    T: float = 30.0,
    excite: bool = True,
) -> tuple[float, np.ndarray]:
    """RMSE after 7 s and the final theta-hat, 100 Hz controller, 10 L1 sub-steps."""
    Ts, sub = 0.01, 10
    tsub = Ts / sub
    model = reference_model(M, K_I, K_P, K_D)
    Lm = 10.0 * np.eye(9)
    P = lyapunov_P(model.A_ref, Lm, np.eye(9))
    d = discretize_predictor(model.A_ref, Lm, tsub)
    args = (
        d.Phi,
        d.Gamma_d @ model.B_e,
        d.Gamma_d @ model.B_ref,
        d.Gamma_d @ Lm,
        model.B_e.T @ P,
        np.full(5, gamma_n * (M * G) ** 2),
        math.exp(-omega_f * tsub),
        np.array([-5.0, -5, -5, 0, 0]),
        np.array([5.0, 5, 5, 1, 0.2]),
        0.1,
        tsub,
    )
    p = np.array([0.0, 1.0, 1.0])
    v = np.zeros(3)
    xi = np.zeros(3)
    xhat = np.r_[xi, p, v]
    th = np.zeros(5)
    uad = np.zeros(3)
    e = np.zeros(9)
    sig = np.zeros(3)
    errs = []
    for k in range(round(T / Ts)):
        t = k * Ts
        # circle at a speed that varies between 1 and 3 m/s: c_l and c_q become separable
        om = 2.0 + (math.sin(0.3 * t) if excite else 0.0)
        ph = 2.0 * t - (math.cos(0.3 * t) - 1.0) / 0.3 if excite else om * t
        pd = np.array([math.sin(ph), math.cos(ph), 1.0])
        vd = om * np.array([math.cos(ph), -math.sin(ph), 0.0])
        ad = -om * om * np.array([math.sin(ph), math.cos(ph), 0.0])
        if excite:
            ad += 0.3 * math.cos(0.3 * t) * np.array([math.cos(ph), -math.sin(ph), 0.0])
        xe = np.r_[xi, p, v]
        for _ in range(sub):
            l1_step(xe, np.r_[pd, vd, ad], xhat, th, uad, *args, e, sig)
        f = M * ad - K_I * xi - K_P * (p - pd) - K_D * (v - vd) + uad
        xi = xi + Ts * (p - pd)
        for _ in range(10):  # plant (9) at 1 kHz, semi-implicit Euler
            acc = (f + C0 - cl * v - cq * np.linalg.norm(v) * v) / M
            v = v + 1e-3 * acc
            p = p + 1e-3 * v
        if t > 7.0:
            errs.append(float(np.linalg.norm(p - pd)))
    return float(np.sqrt(np.mean(np.square(errs)))), th


def test_theta_hat_converges_to_true_parameters_under_excitation():
    _, th = fly_model9(gamma_n=3.0, T=60.0)
    # c0 (constant force) converges to 3 %. The drag pair converges only as a combination:
    # the speed varies 1-3 m/s, and once the filter cancels the disturbance the prediction
    # error that drives c_l and c_q separately is tiny (weak excitation; paper notes §9).
    # Their drag force at the mean speed, 2 m/s, must match the truth to 25 %.
    np.testing.assert_allclose(th[:3], C0, rtol=0.03, atol=0.01)
    drag = th[3] * 2.0 + th[4] * 4.0
    np.testing.assert_allclose(drag, 0.35 * 2.0 + 0.03 * 4.0, rtol=0.25)
    assert 0.0 <= th[3] <= 1.0 and 0.0 <= th[4] <= 0.2  # inside the projection bounds


def test_error_shrinks_as_gamma_and_omega_f_grow():
    # claim (30): the bounds scale with 1/Gamma and 1/omega_f inside the robust range
    by_gamma = [fly_model9(gamma_n=g, T=20.0)[0] for g in (0.3, 3.0, 30.0)]
    assert by_gamma[0] > by_gamma[1] > by_gamma[2], by_gamma
    by_wf = [fly_model9(gamma_n=30.0, omega_f=w, T=20.0)[0] for w in (1.0, 3.0, 10.0)]
    assert by_wf[0] > by_wf[1] > by_wf[2], by_wf
