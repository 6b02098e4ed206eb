"""offboard's telemetry intake without a network: the same state through LOCAL_POSITION_NED +
ATTITUDE_QUATERNION and through ODOMETRY lands in the same l1track frames; implausible messages
are counted and ignored."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pymavlink", reason="offboard needs the mavlink extra")

from pymavlink.dialects.v20 import common as mavlink

from l1track.interop.frames import quat_flu_enu_to_frd_ned, vec_enu_to_ned
from l1track.interop.mavlink_offboard import TelemetryFilter
from l1track.math.so3 import quat_to_rot

S45 = math.sqrt(0.5)
C15, S15 = math.cos(math.radians(15.0)), math.sin(math.radians(15.0))
# 30 deg roll facing north (tests/test_interop_frames.py), moving east at 1 m/s, climbing 0.2 m/s
Q_L1 = np.array([S45 * S15, S45 * S15, S45 * C15, S45 * C15])
POS_W, VEL_W, OMEGA_B = np.array([1.0, 2.0, 3.0]), np.array([1.0, 0.0, 0.2]), np.array([0.1, 0, 0])


def _wire(msgs):
    """Pack on a vehicle's link (system 1) and parse as offboard would."""
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    out = []
    for m in msgs:
        out.extend(rx.parse_buffer(m.pack(tx)) or [])
    return out


def _heartbeat():
    return mavlink.MAVLink_heartbeat_message(2, 12, 129, 6 << 16, 4, 3)


def _feed(msgs):
    tel = TelemetryFilter()
    for i, m in enumerate(_wire([_heartbeat(), *msgs])):
        tel.accept(m, 100.0 + 0.001 * i, 0)
    return tel


def test_local_position_and_attitude_quaternion_land_in_l1track_frames():
    q = quat_flu_enu_to_frd_ned(Q_L1)
    p, v, w = vec_enu_to_ned(POS_W), vec_enu_to_ned(VEL_W), OMEGA_B * [1, -1, -1]
    tel = _feed(
        [
            mavlink.MAVLink_local_position_ned_message(1000, *p, *v),
            mavlink.MAVLink_attitude_quaternion_message(1000, *q, *w, [0.0] * 4),
        ]
    )
    np.testing.assert_allclose(tel.position_w, POS_W, atol=1e-6)  # float32 on the wire
    np.testing.assert_allclose(tel.velocity_w, VEL_W, atol=1e-6)
    np.testing.assert_allclose(tel.omega_b, OMEGA_B, atol=1e-6)
    np.testing.assert_allclose(quat_to_rot(tel.quat_wb), quat_to_rot(Q_L1), atol=1e-6)
    assert tel.rejected == {} and tel.heartbeat_mode.name == "OFFBOARD" and tel.armed


def test_odometry_with_body_frd_velocity_gives_the_same_state():
    q = quat_flu_enu_to_frd_ned(Q_L1)
    R_ned_frd = quat_to_rot(np.array([q[1], q[2], q[3], q[0]]))
    v_frd = R_ned_frd.T @ vec_enu_to_ned(VEL_W)
    nan21 = [float("nan")] * 21
    odo = mavlink.MAVLink_odometry_message(
        1_000_000, 1, 12, *vec_enu_to_ned(POS_W), q, *v_frd, *(OMEGA_B * [1, -1, -1]),
        nan21, nan21, 0, 0, 0,
    )  # fmt: skip
    tel = _feed([odo])
    np.testing.assert_allclose(tel.position_w, POS_W, atol=1e-6)
    np.testing.assert_allclose(tel.velocity_w, VEL_W, atol=1e-6)
    np.testing.assert_allclose(tel.omega_b, OMEGA_B, atol=1e-6)
    np.testing.assert_allclose(quat_to_rot(tel.quat_wb), quat_to_rot(Q_L1), atol=1e-6)
    assert tel.t_pos is not None and tel.t_att is not None


def test_implausible_telemetry_is_counted_and_ignored():
    nan = float("nan")
    nan21 = [nan] * 21
    good = mavlink.MAVLink_local_position_ned_message(1000, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0)
    tel = _feed(
        [
            good,
            mavlink.MAVLink_local_position_ned_message(1001, nan, 0.0, 0.0, 0.0, 0.0, 0.0),
            mavlink.MAVLink_local_position_ned_message(1002, 1e9, 0.0, 0.0, 0.0, 0.0, 0.0),
            mavlink.MAVLink_local_position_ned_message(1003, 0.0, 0.0, 0.0, 500.0, 0.0, 0.0),
            mavlink.MAVLink_attitude_quaternion_message(1004, 0.3, 0, 0, 0, 0, 0, 0, [0.0] * 4),
            mavlink.MAVLink_attitude_quaternion_message(1005, 1.0, 0, 0, 0, 99.0, 0, 0, [0.0] * 4),
            mavlink.MAVLink_odometry_message(
                1, 8, 12, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0, 0, 0, nan21, nan21, 0, 0, 0
            ),  # frame_id 8 (BODY_NED) is not a local frame we read
        ]
    )
    np.testing.assert_allclose(tel.position_w, [2.0, 1.0, 3.0])  # the good one, kept
    assert tel.rejected == {"local_position_ned": 3, "attitude_quaternion": 2, "odometry": 1}
    assert tel.t_att is None  # no attitude accepted: the loop would not start on this


def test_bytes_that_do_not_parse_are_counted():
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    tel = TelemetryFilter()
    for m in rx.parse_buffer(b"\xfd\x09garbage-not-mavlink\x00" + bytes(range(256))) or []:
        tel.accept(m, 0.0, 0)
    assert tel.rejected.get("bad_data", 0) >= 1 and tel.t_pos is None
