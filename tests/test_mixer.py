"""Mixer: exact inside the limits, never outside them, attitude before thrust before yaw."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from l1track.dynamics.mixer import mix
from l1track.vehicle.geometry import allocation_matrix
from l1track.vehicle.params import default_vehicle

V = default_vehicle()
M = allocation_matrix(V)
MINV = np.linalg.inv(M)
TMIN = V.rotors.thrust_min_n
TMAX = V.rotors.thrust_max_n


@settings(max_examples=500)
@given(st.floats(-5, 40), st.floats(-2, 2), st.floats(-2, 2), st.floats(-0.5, 0.5))
def test_mixer_respects_limits(T, tx, ty, tz):
    out = np.empty(4)
    mix(T, np.array([tx, ty, tz]), MINV, TMIN, TMAX, out)
    assert np.all(out >= TMIN - 1e-12) and np.all(out <= TMAX + 1e-12)


def test_mixer_is_exact_inside_limits():
    tau = np.array([0.05, -0.03, 0.01])
    out = np.empty(4)
    sat = mix(9.81, tau, MINV, TMIN, TMAX, out)
    assert not sat
    np.testing.assert_allclose(M @ out, [9.81, *tau], rtol=1e-12, atol=1e-12)


def test_priority_keeps_roll_pitch_gives_up_thrust_then_yaw():
    tau = np.array([0.2, 0.0, 0.05])
    out = np.empty(4)
    sat = mix(4 * TMAX, tau, MINV, TMIN, TMAX, out)  # collective at the limit
    assert sat
    w = M @ out
    np.testing.assert_allclose(w[1:3], tau[:2], rtol=1e-9)  # roll/pitch kept exactly
    assert w[0] < 4 * TMAX  # thrust given up
    assert abs(w[3]) <= abs(tau[2]) + 1e-12  # yaw last: reduced or kept
