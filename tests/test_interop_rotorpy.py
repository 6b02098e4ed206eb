"""l1track's controller in RotorPy 3.0: conversions, the interface, the rates, short flights."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

rotorpy = pytest.importorskip("rotorpy", reason="RotorPy is the optional extra l1track[rotorpy]")

from rotorpy.controllers.quadrotor_control import SE3Control  # noqa: E402
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

from l1track.control.config import ControllerConfig, ControllerKind  # noqa: E402
from l1track.interop import rotorpy as rp  # noqa: E402
from l1track.trajectories.library import Circle, Hover  # noqa: E402
from l1track.validation import ConfigError  # noqa: E402
from l1track.vehicle.geometry import allocation_matrix  # noqa: E402
from l1track.vehicle.presets import crazyflie, hummingbird  # noqa: E402

QP = rp.load_quad_params("hummingbird")
ADAPTIVE = ControllerConfig(kind=ControllerKind.ADAPTIVE)


def _state(x=(0.0, 0.0, 1.0), q=(0.0, 0.0, 0.0, 1.0), w=(0.0, 0.0, 0.0)):
    return {"x": np.array(x), "v": np.zeros(3), "q": np.array(q), "w": np.array(w)}


def test_rotor_permutation_matches_rotorpy_allocation_exactly():
    """PX4-order thrusts, re-ordered, give RotorPy's allocation the same wrench as ours.

    A wrong index flips a roll/pitch sign; a wrong spin flips the yaw torque.
    """
    veh = rp.vehicle_from_quad_params(QP)
    perm = rp.rotor_permutation(QP)
    assert perm.tolist() == [2, 0, 3, 1]  # r1 FL CW = PX4 3, r2 FR CCW = 1, r3 RR CW = 4, r4 RL = 2
    f_px4 = np.array([1.0, 1.3, 0.7, 1.9])  # four different thrusts [N]
    ours = allocation_matrix(veh) @ f_px4
    theirs = Multirotor(QP).f_to_TM @ rp.to_rotorpy_order(f_px4, perm)
    np.testing.assert_allclose(theirs, ours, rtol=1e-9, atol=1e-12)  # same linear algebra
    np.testing.assert_array_equal(rp.to_px4_order(rp.to_rotorpy_order(f_px4, perm), perm), f_px4)


def test_hover_command_is_rotorpy_hover():
    """At rest on the reference: collective = m g and every rotor at RotorPy's hover speed."""
    ctrl = rp.L1TrackControl(QP, ADAPTIVE, sim_rate=500.0)
    out = ctrl.update(0.0, _state(), {"x": np.array([0.0, 0.0, 1.0]), "yaw": 0.0})
    w_h = math.sqrt(QP["mass"] * 9.81 / (4 * QP["k_eta"]))
    np.testing.assert_allclose(out["cmd_thrust"], QP["mass"] * 9.81, rtol=1e-12)
    np.testing.assert_allclose(out["cmd_motor_speeds"], w_h, rtol=1e-9)  # rounding of sqrt
    np.testing.assert_allclose(out["cmd_q"], [0, 0, 0, 1], atol=1e-12)


def test_yaw_90_degrees_commands_a_positive_yaw_torque_and_rotorpy_agrees():
    """Vehicle at yaw 0, reference yaw +90 deg: l1track's torque is +z, and RotorPy's wrench of
    the re-ordered rotor speeds is that torque; the attitude setpoint is a +90 deg yaw."""
    ctrl = rp.L1TrackControl(QP, ControllerConfig(), sim_rate=500.0)
    flat = {"x": np.array([0.0, 0.0, 1.0]), "yaw": math.pi / 2}
    out = ctrl.update(0.0, _state(), flat)
    s = math.sqrt(0.5)
    q = np.asarray(out["cmd_q"])
    np.testing.assert_allclose(q * np.sign(q[3]), [0, 0, s, s], atol=1e-9)
    assert out["cmd_moment"][2] > 0.0 and out["cmd_w"][2] > 0.0
    veh = Multirotor(QP)
    w = np.asarray(out["cmd_motor_speeds"])
    _, moment = veh.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    assert moment[2] > 0.0
    # the mixer may scale yaw to fit; roll/pitch stay zero
    np.testing.assert_allclose(moment[:2], 0.0, atol=1e-12)
    # the measured state at yaw 90 deg is read as a 90 deg heading
    m = rp.measurement_from_state(_state(q=(0.0, 0.0, s, s)))
    np.testing.assert_allclose(m.quat_wb, [0, 0, s, s], atol=1e-15)


def test_update_returns_every_key_se3control_returns():
    flat = ThreeDCircularTraj().update(0.0)
    se3_keys = set(SE3Control(QP).update(0.0, _state(), flat))
    for ab in rp.SUPPORTED_ABSTRACTIONS:
        ctrl = rp.L1TrackControl(QP, ADAPTIVE, sim_rate=500.0, control_abstraction=ab)
        out = ctrl.update(0.0, _state(x=flat["x"]), flat)
        assert set(out) >= se3_keys, ab
        assert all(np.isfinite(np.asarray(v)).all() for v in out.values())


def test_sim_rate_not_a_multiple_is_refused_naming_it():
    with pytest.raises(
        ConfigError, match=r"^sim_rate = 150(\.0)?: must be a whole multiple of the "
    ):
        rp.L1TrackControl(QP, ADAPTIVE, sim_rate=150.0)
    # 100 Hz suits the controller but not the 500 Hz rate loop of the motor abstractions ...
    with pytest.raises(ConfigError, match=r"rate-loop rate \(500 Hz\)"):
        rp.L1TrackControl(QP, ADAPTIVE, sim_rate=100.0)
    # ... and is accepted where RotorPy closes the inner loop
    rp.L1TrackControl(QP, ADAPTIVE, sim_rate=100.0, control_abstraction="cmd_ctatt")
    with pytest.raises(ConfigError, match=r"control_abstraction = .cmd_vel.: must be one of"):
        rp.L1TrackControl(QP, ADAPTIVE, sim_rate=500.0, control_abstraction="cmd_vel")


def test_decimation_ticks_at_the_controller_and_rate_loop_rates():
    ctrl = rp.L1TrackControl(QP, ADAPTIVE, sim_rate=1000.0)
    flat = {"x": np.array([0.0, 0.0, 1.0]), "yaw": 0.0}
    for k in range(100):
        ctrl.update(k / 1000.0, _state(), flat)
    assert (ctrl.ticks, ctrl.rate_updates) == (10, 50)  # 100 Hz and 500 Hz over 0.1 s


def test_presets_are_rotorpy_parameter_files():
    """vehicle/presets.py's copies fail this test if they drift from the installed RotorPy."""
    # the Hummingbird preset carries RotorPy's per-hub aerodynamics (plant parity, issue 11)
    for name, make, hub in (("hummingbird", hummingbird, True), ("crazyflie", crazyflie, False)):
        got = make()
        want = rp.vehicle_from_quad_params(rp.load_quad_params(name), name=name, hub_aero=hub)
        # rtol 1e-9: RotorPy writes the arm as d * 0.70710678118 (11 digits of 1/sqrt 2)
        np.testing.assert_allclose(_numbers(got), _numbers(want), rtol=1e-9, err_msg=name)
        assert got.name == want.name


def _numbers(v):
    """Every number of a Vehicle, nested dataclasses flattened (the name skipped)."""
    return _numbers_of(dataclasses.astuple(v))


def _numbers_of(t):
    out = []
    for x in t:
        if isinstance(x, tuple):
            out.extend(_numbers_of(x))
        elif isinstance(x, (bool, int, float)):
            out.append(float(x))
    return out


def test_quad_params_round_trip():
    veh = rp.vehicle_from_quad_params(QP, name="hummingbird")
    back = rp.quad_params_from_vehicle(veh)
    for key in ("mass", "Ixx", "Iyy", "Izz", "k_eta", "k_m", "k_d", "k_z", "tau_m", "c_Dx"):
        np.testing.assert_allclose(back[key], QP[key], rtol=1e-12, err_msg=key)
    for key in QP["rotor_pos"]:
        np.testing.assert_allclose(back["rotor_pos"][key], QP["rotor_pos"][key], rtol=1e-9)
    np.testing.assert_array_equal(back["rotor_directions"], QP["rotor_directions"])
    assert rp.vehicle_from_quad_params(back, name="hummingbird") == veh


def test_rotorpy_trajectory_is_a_reference_for_the_stepwise_controller():
    traj = ThreeDCircularTraj(radius=np.array([1.0, 1.0, 0.0]), freq=np.full(3, 0.5))
    ref = rp.RotorPyTrajectory(traj).sample(0.3)
    flat = traj.update(0.3)
    np.testing.assert_array_equal(ref.position, flat["x"])
    np.testing.assert_array_equal(ref.acceleration, flat["x_ddot"])
    back = rp.FlatOutputTrajectory(Circle(omega_rad_s=1.0)).update(2.0)
    np.testing.assert_array_equal(back["x"], Circle(omega_rad_s=1.0).sample(2.0).position)


@pytest.mark.parametrize("abstraction", rp.SUPPORTED_ABSTRACTIONS)
def test_short_closed_loop_flight_in_rotorpy(abstraction):
    """1.5 s of hover-and-ramp of Circle 1 rad/s: every abstraction flies and tracks.

    Tolerance: 5 cm RMSE on the hover and ramp is loose for every abstraction; a sign or index
    error diverges within 0.2 s (metres).
    """
    rate = 500.0
    # RotorPy's stock Hummingbird closes cmd_ctbr with a body-rate gain k_w = 1 /s, too slow
    # for any attitude law (0.116 m RMSE here, measured); a 30 /s rate loop flies.
    plant = {**QP, "k_w": 30.0} if abstraction == "cmd_ctbr" else QP
    ctrl = rp.L1TrackControl(QP, ADAPTIVE, sim_rate=rate, control_abstraction=abstraction)
    f = rp.fly_rotorpy(
        Circle(omega_rad_s=1.0, hover_s=0.5, ramp_s=1.0),
        quad_params=plant,
        controller=ctrl,
        duration_s=1.5,
        sim_rate=rate,
        control_abstraction=abstraction,
        window_s=(0.0, 1.5),
    )
    assert f.summary["status"] == "completed"
    assert f.summary["rmse_m"] < 0.05, f.summary


def test_mocap_flight_in_rotorpy():
    """use_mocap=True: RotorPy's motion-capture noise, seeded; hover within 2 cm."""
    ctrl = rp.L1TrackControl(QP, ADAPTIVE, sim_rate=500.0, control_abstraction="cmd_ctbm")
    f = rp.fly_rotorpy(
        Hover(),
        quad_params=QP,
        controller=ctrl,
        duration_s=1.5,
        control_abstraction="cmd_ctbm",
        use_mocap=True,
        seed=4,
        window_s=(0.0, 1.5),
    )
    assert f.summary["status"] == "completed" and f.summary["rmse_m"] < 0.02, f.summary


def test_hub_damping_is_rotorpys_moment_from_hub_airspeed():
    """RotorPy's body moment from a body rate at hover rotor speed, no airspeed, is -D omega.

    The moment is linear in omega (rotor drag of omega x r; translational lift is quadratic
    and 1e-9 smaller at 0.1 rad/s), so rtol 1e-6.
    """
    veh = rp.vehicle_from_quad_params(QP, hub_damping=True)
    d = np.asarray(veh.aero.angular_damping_n_m_s)
    mr = Multirotor(QP)
    w_h = np.full(4, veh.hover_speed_rad_s)
    _, m0 = mr.compute_body_wrench(np.zeros(3), w_h, np.zeros(3))
    for axis in range(3):
        om = np.zeros(3)
        om[axis] = 0.1
        _, m = mr.compute_body_wrench(om, w_h, np.zeros(3))
        np.testing.assert_allclose(m - m0, -d * om, rtol=1e-6, atol=1e-12)
