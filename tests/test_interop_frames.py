"""Frame and thrust conversions between l1track (ENU world, FLU body, scalar-last) and
PX4/MAVLink (NED, FRD, scalar-first), pinned against hand-computed cases in both directions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from l1track.interop.frames import (
    ThrustMap,
    quat_flu_enu_to_frd_ned,
    quat_frd_ned_to_flu_enu,
    vec_enu_to_ned,
    vec_flu_to_frd,
    vec_frd_to_flu,
    vec_ned_to_enu,
)
from l1track.interop.px4 import Px4Mode, custom_mode, mode_of
from l1track.validation import ConfigError

S45 = math.sqrt(0.5)
C15, S15 = math.cos(math.radians(15.0)), math.sin(math.radians(15.0))

# (name, l1track quaternion (x, y, z, w) FLU->ENU, MAVLink quaternion (w, x, y, z) FRD->NED)
# worked by hand: heading 0 in ENU faces east = NED yaw +90 deg -> (cos 45, 0, 0, sin 45);
# heading +90 deg (north) = NED yaw 0 -> identity; roll +30 deg about the forward axis (right
# side down in both FLU and FRD) while facing north -> (cos 15, sin 15, 0, 0).
CASES = [
    ("level hover facing east", [0.0, 0.0, 0.0, 1.0], [S45, 0.0, 0.0, S45]),
    ("yaw 90 deg (north)", [0.0, 0.0, S45, S45], [1.0, 0.0, 0.0, 0.0]),
    (
        "roll 30 deg facing north",
        # q_z(90 deg) * q_x(30 deg) = (cos45 sin15, sin45 sin15, sin45 cos15, cos45 cos15)
        [S45 * S15, S45 * S15, S45 * C15, S45 * C15],
        [C15, S15, 0.0, 0.0],
    ),
    ("roll 30 deg facing east", [S15, 0.0, 0.0, C15], [S45 * C15, S45 * S15, S45 * S15, S45 * C15]),
]

TOL = 1e-12  # exact permutations and sign flips: only rounding in the quaternion extraction


@pytest.mark.parametrize(("name", "q_l1", "q_mav"), CASES, ids=[c[0] for c in CASES])
def test_quaternion_both_directions(name, q_l1, q_mav):
    np.testing.assert_allclose(quat_flu_enu_to_frd_ned(q_l1), q_mav, atol=TOL)
    back = quat_frd_ned_to_flu_enu(q_mav)
    # q and -q are the same attitude: compare up to sign
    sign = 1.0 if np.dot(back, q_l1) >= 0 else -1.0
    np.testing.assert_allclose(sign * back, q_l1, atol=TOL)


def test_roll_30_tilts_the_thrust_axis_the_same_way_in_both_frames():
    """Facing north, roll +30 deg: the thrust leans east in ENU and in NED alike."""
    from l1track.math.so3 import quat_to_rot

    q_l1 = np.array(CASES[2][1])
    up_w = quat_to_rot(q_l1) @ np.array([0.0, 0.0, 1.0])
    # facing north, the right side is east (+x ENU): roll right leans the thrust east by sin 30
    np.testing.assert_allclose(up_w, [0.5, 0.0, math.cos(math.radians(30.0))], atol=TOL)
    # NED: body -z (thrust) of FRD
    w, x, y, z = CASES[2][2]
    q_ned_xyzw = np.array([x, y, z, w])
    thrust_ned = quat_to_rot(q_ned_xyzw) @ np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(vec_ned_to_enu(thrust_ned), up_w, atol=TOL)


def test_vectors_both_directions():
    np.testing.assert_array_equal(vec_enu_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(vec_ned_to_enu([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(vec_flu_to_frd([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3])
    np.testing.assert_array_equal(vec_frd_to_flu([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3])


def test_thrust_map_hand_cases_both_directions():
    m = ThrustMap(hover_throttle=0.4, mass_kg=1.5)  # full thrust 1.5 * 9.81 / 0.4 = 36.7875 N
    assert m.full_thrust_n == pytest.approx(36.7875, rel=1e-12)
    assert m.normalised(1.5 * 9.81) == pytest.approx(0.4, rel=1e-12)  # level hover
    # 30 deg roll holding altitude needs T = m g / cos 30: u = 0.4 / cos 30 = 0.46188
    t30 = 1.5 * 9.81 / math.cos(math.radians(30.0))
    assert m.normalised(t30) == pytest.approx(0.4 / math.cos(math.radians(30.0)), rel=1e-12)
    assert m.newtons(0.4 / math.cos(math.radians(30.0))) == pytest.approx(t30, rel=1e-12)
    assert m.newtons(0.4) == pytest.approx(1.5 * 9.81, rel=1e-12)
    assert m.normalised(-3.0) == 0.0 and m.normalised(100.0) == 1.0  # clamped
    with pytest.raises(ConfigError, match="hover_throttle"):
        ThrustMap(hover_throttle=1.2)


def test_px4_custom_modes():
    assert custom_mode(Px4Mode.OFFBOARD) == 6 << 16
    assert custom_mode(Px4Mode.HOLD) == (4 << 16) | (3 << 24)
    for mode in (Px4Mode.OFFBOARD, Px4Mode.HOLD, Px4Mode.POSITION):
        assert mode_of(custom_mode(mode)) is mode
    assert mode_of(1 << 16) is Px4Mode.OTHER
