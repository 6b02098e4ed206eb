"""NED/FRD -> ENU/FLU conversion (logs/frames.py), pinned on hand-computed cases and real data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from l1track.logs.frames import quat_ned_frd_to_enu_flu, vec_frd_to_flu, vec_ned_to_enu

DATA = Path(__file__).parent / "data"
C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
C15, S15 = math.cos(math.radians(15)), math.sin(math.radians(15))


def _r(q_px4):
    return Rotation.from_quat(quat_ned_frd_to_enu_flu(np.array(q_px4))).as_matrix()


def test_vectors_by_hand():
    # north 1, east 2, down 3 -> east 2, north 1, up -3
    assert vec_ned_to_enu(np.array([1.0, 2.0, 3.0])).tolist() == [2.0, 1.0, -3.0]
    # forward 1, right 2, down 3 -> forward 1, left -2, up -3
    assert vec_frd_to_flu(np.array([1.0, 2.0, 3.0])).tolist() == [1.0, -2.0, -3.0]
    # a hovering accelerometer reads -g along FRD z: +g along FLU z
    assert vec_frd_to_flu(np.array([0.0, 0.0, -9.81])).tolist() == [0.0, 0.0, 9.81]


@pytest.mark.parametrize(
    ("q_px4", "axis", "expected"),
    [
        # level, nose north: the nose points along ENU +y
        ([1.0, 0.0, 0.0, 0.0], 0, [0.0, 1.0, 0.0]),
        ([1.0, 0.0, 0.0, 0.0], 2, [0.0, 0.0, 1.0]),
        # PX4 yaw +90 deg (nose east): ENU +x, i.e. l1track's identity attitude
        ([math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)], 0, [1.0, 0.0, 0.0]),
        ([math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)], 1, [0.0, 1.0, 0.0]),
        # pitch up 30 deg, nose north: nose = north cos30 + up sin30
        ([C15, 0.0, S15, 0.0], 0, [0.0, C30, S30]),
        # roll right 30 deg, nose north: the left wing rises: left = west cos30 + up sin30
        ([C15, S15, 0.0, 0.0], 1, [-C30, 0.0, S30]),
    ],
)
def test_attitude_by_hand(q_px4, axis, expected):
    np.testing.assert_allclose(_r(q_px4)[:, axis], expected, atol=1e-12)  # exact up to rounding


def test_quaternion_is_scalar_last_unit_and_batched():
    q = quat_ned_frd_to_enu_flu(np.array([[2.0, 0.0, 0.0, 0.0], [C15, S15, 0.0, 0.0]]))
    assert q.shape == (2, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(q[0], [0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)


def test_real_flight_velocity_attitude_and_accelerometer_agree():
    # The ETH CSV logs NED velocity, the FRD->NED attitude and the FRD accelerometer separately:
    # after conversion, R^T (dv/dt + g e3) must reproduce the accelerometer in FLU. A sign or
    # axis mistake in any of the three conversions breaks the correlation.
    from l1track.logs.ethcsv import read_eth_csv

    log = read_eth_csv(DATA / "eth-data-driven-dynamics" / "quadrotor_model_50hz.csv")
    t = log.velocity_w.t_s
    acc = np.gradient(log.velocity_w.values, t, axis=0)
    acc[:, 2] += 9.81
    rot = Rotation.from_quat(log.quat_wb.values).as_matrix()
    f_from_v = np.einsum("nji,nj->ni", rot, acc)
    f = log.specific_force_b.values
    for j in range(3):
        # measured 0.99 for x and y, 0.98 for z at 50 Hz; 0.95 leaves margin for noise
        assert np.corrcoef(f_from_v[:, j], f[:, j])[0, 1] > 0.95, j
    assert abs(np.mean(f[:, 2]) - 9.81) < 0.5  # thrust up in FLU, about 1 g on average
