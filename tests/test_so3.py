"""SO(3) kernels against scipy's ``Rotation`` (the oracle), over random rotations near 0 and pi.

Rotations are drawn as an axis (a normalised Gaussian 3-vector) and an angle that is uniform on
[0, pi], or within 1e-12..1e-2 rad of 0, or within 1e-12..1e-2 rad of pi (hypothesis). Scalar-last
quaternions (docs/conventions.md) are scipy's own order, so ``from_quat``/``as_quat`` compare
directly.

Tolerances: these are closed-form float64 maps of unit-size numbers, so agreement with scipy is
a few ulps. 1e-12 is used where both sides are well-conditioned; log near pi is 1e-9: the axis
comes from a square root of ``1 + cos(th)``-sized differences (worst error measured over
20,000 seeded draws of this distribution: 1.7e-12 near pi, 2.6e-13 elsewhere).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from l1track.math.so3 import (
    attitude_error_vector,
    exp_so3,
    hat,
    log_so3,
    quat_to_rot,
    rot_to_quat,
    vee,
)

vec = st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=3).map(np.array)
axis = (
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3)
    .map(np.array)
    .filter(lambda a: np.linalg.norm(a) > 1e-3)
    .map(lambda a: a / np.linalg.norm(a))
)
small = st.floats(-12, -2).map(lambda e: 10.0**e)
angle = st.one_of(st.floats(0.0, np.pi), small, small.map(lambda d: np.pi - d))
rotvec = st.builds(lambda n, th: n * th, axis, angle)
quat = (
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 1e-3)
)
gains = st.lists(st.floats(0.1, 10.0), min_size=3, max_size=3).map(np.array)


def _matrix(w: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(Rotation.from_rotvec(w).as_matrix())


@given(vec, vec)
def test_hat_is_cross_product_and_vee_inverts_it(w, y):
    np.testing.assert_allclose(hat(w) @ y, np.cross(w, y), atol=1e-9)
    np.testing.assert_allclose(vee(hat(w)), w, atol=1e-12)


@given(quat)
def test_quat_to_rot_matches_scipy(q):
    """Any nonzero q (normalised on the fly, as scipy does); q and -q are the same rotation."""
    R = quat_to_rot(q)
    np.testing.assert_allclose(R, Rotation.from_quat(q).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat_to_rot(-q), R, atol=1e-12)


@settings(max_examples=300)
@given(rotvec)
def test_rot_to_quat_matches_scipy(w):
    R = _matrix(w)
    q = rot_to_quat(R)
    assert q[3] >= 0.0
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    ref = Rotation.from_matrix(R).as_quat()
    ref = ref if ref[3] >= 0.0 else -ref
    # at pi (w = 0) q and -q both have w >= 0
    err = min(np.max(np.abs(q - ref)), np.max(np.abs(q + ref)))
    assert err < 1e-12, (q, ref)
    np.testing.assert_allclose(quat_to_rot(q), R, atol=1e-12)


@settings(max_examples=300)
@given(rotvec)
def test_exp_so3_matches_scipy(w):
    np.testing.assert_allclose(exp_so3(w), _matrix(w), atol=1e-12)


@settings(max_examples=300)
@given(rotvec)
def test_log_so3_matches_scipy(w):
    R = _matrix(w)
    got = log_so3(R)
    ref = Rotation.from_matrix(R).as_rotvec()
    assert np.linalg.norm(got) <= np.pi + 1e-12
    if np.pi - np.linalg.norm(ref) > 1e-6:
        np.testing.assert_allclose(got, ref, atol=1e-9)
    else:  # at pi, w and -w are the same rotation: compare rotations and the angle
        assert abs(np.linalg.norm(got) - np.linalg.norm(ref)) < 1e-9
        np.testing.assert_allclose(_matrix(got), R, atol=1e-9)


def test_log_so3_at_exact_special_angles():
    for w in (np.zeros(3), np.array([1e-12, 0, 0]), np.array([0, 0, np.pi])):
        R = _matrix(w)
        np.testing.assert_allclose(_matrix(log_so3(R)), R, atol=1e-12)
    np.testing.assert_allclose(log_so3(np.eye(3)), np.zeros(3), atol=0)


@settings(max_examples=300)
@given(rotvec, st.floats(0.1, 10.0))
def test_attitude_error_with_equal_gains_is_2k_sin_th_n(w, k):
    """S^{-1}(k R - R^T k) = 2 k sin(th) n for R = exp(th S(n)) (scipy gives th n)."""
    got = attitude_error_vector(_matrix(w), np.full(3, k))
    th = np.linalg.norm(w)
    n = w / th if th > 0 else np.zeros(3)
    np.testing.assert_allclose(got, 2.0 * k * np.sin(th) * n, atol=1e-11)


@given(rotvec, gains)
def test_attitude_error_is_vee_of_the_law_13_matrix(w, K):
    """Diagonal K_R: the entries equal vee(K R - R^T K) formed with numpy."""
    R = _matrix(w)
    M = np.diag(K) @ R - R.T @ np.diag(K)
    expected = np.array([M[2, 1], M[0, 2], M[1, 0]])  # M is skew, so vee takes one triangle
    np.testing.assert_allclose(attitude_error_vector(R, K), expected, atol=1e-12)
