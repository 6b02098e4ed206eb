"""Planned attitude (10), planned rate, attitude law (13), rate loop, projection operator."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from l1track.control.attitude import attitude_law, planned_attitude, planned_rate
from l1track.control.l1 import projection
from l1track.control.rate_loop import rate_loop
from l1track.math.so3 import exp_so3, vee

force = (
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=3, max_size=3)
    .map(np.array)
    .filter(lambda f: np.linalg.norm(f) > 1e-6)
)
heading = st.floats(-np.pi, np.pi)


@settings(max_examples=400)
@given(force, heading)
def test_planned_attitude_is_in_so3_and_aligns_thrust(f, psi):
    bd1 = np.array([np.cos(psi), np.sin(psi), 0.0])
    R = planned_attitude(f, bd1)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert abs(np.linalg.det(R) - 1) < 1e-9
    np.testing.assert_allclose(R[:, 2], f / np.linalg.norm(f), atol=1e-9)


def test_planned_attitude_near_degenerate_heading_is_finite():
    # thrust along the heading: b3 x b_d1 = 0, the documented fallback heading is used
    for f in (np.array([1.0, 0, 1e-12]), np.array([1.0, 1e-9, 0.0])):
        R = planned_attitude(f, np.array([1.0, 0, 0]))
        assert np.isfinite(R).all()
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)


def test_planned_rate_matches_finite_difference():
    rng = np.random.default_rng(3)
    bd1 = np.array([1.0, 0.0, 0.0])
    for _ in range(20):
        f = np.array([0.0, 0.0, 9.81]) + rng.normal(scale=3, size=3)
        fd = rng.normal(scale=5, size=3)
        h = 1e-6
        Rm = planned_attitude(f - h * fd, bd1)
        Rp = planned_attitude(f + h * fd, bd1)
        R = planned_attitude(f, bd1)
        w_fd = vee(R.T @ (Rp - Rm) / (2 * h))
        # central difference error O(h^2) plus rounding O(eps/h): 1e-6 absolute
        np.testing.assert_allclose(planned_rate(f, fd, bd1), w_fd, atol=1e-6)


def test_attitude_law_small_angle_gains():
    K_R = np.array([2.8, 2.8, 17.2])
    for axis, gain in ((0, 10.0), (1, 10.0), (2, 2.8)):
        eta = np.zeros(3)
        eta[axis] = 1e-4
        wc = attitude_law(exp_so3(eta), np.eye(3), K_R, np.zeros(3))
        # omega_c = -1/2 (tr(K) I - K) eta to first order (paper notes §1b)
        np.testing.assert_allclose(wc[axis], -gain * eta[axis], rtol=1e-6)


def test_rate_loop_tracks_a_step():
    J = np.array([0.0085, 0.0085, 0.015])
    w = np.zeros(3)
    wprev = np.zeros(3)
    integ = np.zeros(3)
    tau = np.empty(3)
    wc = np.array([1.0, -0.5, 0.3])
    dt = 0.002
    lag = np.zeros(3)  # first-order torque lag of the motors (30 ms)
    for _ in range(1500):  # 3 s
        rate_loop(
            wc,
            w,
            wprev,
            integ,
            np.array([20.0, 20, 8]),
            np.array([10.0, 10, 2]),
            np.array([0.15, 0.15, 0]),
            0.3,
            J,
            dt,
            tau,
        )
        wprev = w.copy()
        lag += dt / 0.03 * (tau - lag)
        w = w + dt * lag / J
    np.testing.assert_allclose(
        w, wc, rtol=0.02
    )  # settled within 2 % after 3 s (integral action, ki = 10)


bounds = st.tuples(st.floats(-10, 0), st.floats(0.1, 10))


@settings(max_examples=300)
@given(st.floats(-1, 1), st.floats(-100, 100), bounds, st.floats(0.01, 0.5))
def test_projection_properties(u, y, b, eps):
    lo = np.array([b[0]])
    hi = np.array([b[0] + b[1]])
    c = 0.5 * (lo + hi)
    r = 0.5 * (hi - lo)
    theta = c + u * r  # inside the outer box
    p = projection(theta, np.array([y]), lo, hi, eps)
    # key inequality: (theta - theta*)(Proj - y) <= 0 for theta* in the inner set
    inner = r / np.sqrt(1 + eps)
    for s in (-1.0, -0.3, 0.0, 0.5, 1.0):
        star = c + s * inner
        assert float((theta - star) @ (p - y)) <= 1e-9
    # on the outer boundary, an outward update is cancelled
    if abs(u) == 1.0 and y * u > 0:
        assert abs(p[0]) < 1e-9


def test_projection_is_continuous_and_keeps_estimate_bounded():
    rng = np.random.default_rng(7)
    lo = np.array([-5.0, -5, -5, 0, 0])
    hi = np.array([5.0, 5, 5, 1, 0.2])
    theta = np.zeros(5)
    for _ in range(20000):  # long random input, Euler steps as in the engine, then clipped
        y = rng.normal(scale=50, size=5)
        theta = np.clip(theta + 0.001 * 100 * projection(theta, y, lo, hi, 0.1), lo, hi)
        assert np.all(theta >= lo) and np.all(theta <= hi)
    # continuity in theta: a tiny change gives a tiny change
    t = np.array([0.0, 0, 0, 0.97, 0.1])
    yv = np.ones(5)
    d = projection(t + 1e-9, yv, lo, hi, 0.1) - projection(t, yv, lo, hi, 0.1)
    assert np.abs(d).max() < 1e-6
