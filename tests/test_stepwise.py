"""The stepwise Controller is the engine's controller: a Python loop flies simulate's flight bit
for bit, and the API refuses what it must refuse."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from l1track.control import step as st
from l1track.control.config import AttitudeGains, ControllerConfig, ControllerKind, DragFeedforward
from l1track.control.stepwise import CommandStatus, Controller, ControllerState, Measurement
from l1track.engine.options import Noise
from l1track.engine.simulate import simulate
from l1track.engine.stepper import Plant
from l1track.trajectories.library import Circle, Eight
from l1track.validation import ConfigError
from l1track.vehicle.params import default_vehicle

DURATION_S = 4.0


def fly_python(traj, cfg, *, noise=None, seed=0, duration_s=DURATION_S, window=(0.0, 1e9)):
    """The engine's loop written in Python around Controller and Plant."""
    veh = default_vehicle()
    plant = Plant(veh, cfg.rates, start=traj.sample(0.0), noise=noise, seed=seed)
    ctrl = Controller(cfg, veh)
    ctrl.reset(plant.true_state())
    rows, sq, n = [], 0.0, 0
    cmd = None
    for k in range(plant.steps(duration_s)):
        if plant.is_control_step(k):
            t = plant.t
            cmd = ctrl.update(t, plant.measure(), traj)
            d = plant.true_state().position_w - traj.sample(t).position
            e = float(np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]))
            if window[0] <= t <= window[1]:
                sq += e * e
                n += 1
            rows.append(np.r_[plant.true_state().vector, cmd.state])
        if plant.is_rate_step(k):
            cmd = ctrl.rate_update(plant.true_state().omega_b)
        plant.step(cmd.rotor_speed_rad_s)
    return np.array(rows), float(np.sqrt(sq / n))


def engine_rows(res):
    h = res.histories
    return np.c_[h.position_w, h.velocity_w, h.quat_wb, h.omega_b]


CASES = [
    ("baseline", ControllerConfig()),
    (
        "compensative",
        ControllerConfig(
            kind=ControllerKind.COMPENSATIVE, feedforward=DragFeedforward(linear_n_s_per_m=-0.07)
        ),
    ),
    ("adaptive", ControllerConfig(kind=ControllerKind.ADAPTIVE)),
    (
        "adaptive+omega_p",
        ControllerConfig(
            kind=ControllerKind.ADAPTIVE, attitude=AttitudeGains(use_planned_rate=True)
        ),
    ),
    ("baseline+omega_p", ControllerConfig(attitude=AttitudeGains(use_planned_rate=True))),
]


@pytest.mark.parametrize("noisy", [False, True], ids=["no-noise", "mocap"])
@pytest.mark.parametrize(("name", "cfg"), CASES, ids=[c[0] for c in CASES])
def test_python_loop_is_the_engine_bit_for_bit(name, cfg, noisy):
    traj = Circle(omega_rad_s=2.0, hover_s=0.5, ramp_s=1.0)
    noise = Noise.mocap() if noisy else None
    res = simulate(traj, controller=cfg, duration_s=DURATION_S, noise=noise, seed=3, settle_s=0.5)
    rows, rmse = fly_python(traj, cfg, noise=noise, seed=3, window=res.window_s)
    h = res.histories
    # exact equality: the same compiled step on the same inputs in the same order
    np.testing.assert_array_equal(rows[:, :13], engine_rows(res))
    cs = rows[:, 13:]
    np.testing.assert_array_equal(cs[:, st.S_THETA : st.S_THETA_END], h.theta_hat)
    np.testing.assert_array_equal(cs[:, st.S_WC : st.S_WC_END], h.omega_cmd_b)
    np.testing.assert_array_equal(cs[:, st.S_XHAT : st.S_XHAT_END], h.predictor_state)
    assert rmse == res.rmse_m


def test_eight_with_noise_matches_to_all_digits():
    traj = Eight(omega_rad_s=1.0, hover_s=0.5, ramp_s=1.0)
    cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    res = simulate(traj, controller=cfg, duration_s=DURATION_S, noise=Noise.mocap(), seed=11)
    _, rmse = fly_python(traj, cfg, noise=Noise.mocap(), seed=11, window=res.window_s)
    assert repr(rmse) == repr(res.rmse_m)


def _ctrl(kind=ControllerKind.ADAPTIVE):
    ctrl = Controller(ControllerConfig(kind=kind), default_vehicle())
    meas = Measurement(position_w=[0.0, 0.0, 1.0], velocity_w=[0.0, 0.0, 0.0])
    ctrl.reset(meas)
    return ctrl, meas


def test_off_period_call_is_refused_naming_t():
    ctrl, meas = _ctrl()
    traj = Circle(omega_rad_s=1.0)
    ctrl.update(0.0, meas, traj)
    with pytest.raises(ConfigError, match=r"^t = 0\.015: must be 0\.01 s"):
        ctrl.update(0.015, meas, traj)
    ctrl.update(0.01, meas, traj)  # the right time still works after a refusal


def test_not_a_rotation_is_refused():
    ctrl, _ = _ctrl()
    bad = Measurement(position_w=[0, 0, 1], velocity_w=[0, 0, 0], quat_wb=[0, 0, 0, 0.5])
    with pytest.raises(ConfigError, match=r"measurement\.quat_wb"):
        ctrl.update(0.0, bad, Circle(omega_rad_s=1.0))


def test_non_finite_input_holds_then_levels_and_leaves_the_state_alone():
    ctrl, meas = _ctrl()
    traj = Circle(omega_rad_s=1.0, hover_s=0.0, ramp_s=0.5)
    for k in range(50):
        good = ctrl.update(0.01 * k, meas, traj)
    before = ctrl.state.vector.copy()
    nan = Measurement(position_w=[np.nan, 0, 1], velocity_w=[0, 0, 0])
    held = ctrl.update(0.5, nan, traj)
    assert held.status is CommandStatus.HOLD_LAST
    np.testing.assert_array_equal(held.omega_sp_b, good.omega_sp_b)
    # the integrator, predictor and theta-hat did not see the NaN
    np.testing.assert_array_equal(ctrl.state.vector[: st.S_WC], before[: st.S_WC])
    for k in range(51, 62):  # 0.11 s of NaN: beyond hold_s = 0.1 s
        cmd = ctrl.update(0.01 * k, nan, traj)
    assert cmd.status is CommandStatus.LEVEL_HOVER
    np.testing.assert_allclose(cmd.R_wb_sp, np.eye(3), atol=0.0)
    np.testing.assert_allclose(cmd.thrust_n, 9.81, rtol=1e-12)  # model weight, 1 kg
    assert np.isfinite(ctrl.rate_update([0.0, 0.0, 0.0]).rotor_speed_rad_s).all()
    assert ctrl.update(0.62, meas, traj).status is CommandStatus.OK


def test_state_snapshot_restores_the_same_future(tmp_path):
    traj = Circle(omega_rad_s=2.0, hover_s=0.0, ramp_s=0.5)
    ctrl, meas = _ctrl()
    for k in range(30):
        ctrl.update(0.01 * k, meas, traj)
    snap = ctrl.state
    path = snap.save(tmp_path / "state.json")
    a = [ctrl.update(0.01 * k, meas, traj).omega_sp_b.copy() for k in range(30, 40)]
    ctrl2, _ = _ctrl()
    ctrl2.restore(ControllerState.load(path))
    b = [ctrl2.update(0.01 * k, meas, traj).omega_sp_b.copy() for k in range(30, 40)]
    np.testing.assert_array_equal(np.array(a), np.array(b))  # JSON keeps float64 exactly
    assert set(snap.fields()) >= {"integrator_m_s", "predictor_state", "theta_hat"}


def test_model_differs_from_plant():
    """A controller whose model mass is 30 % high commands 30 % more hover thrust."""
    veh = default_vehicle()
    heavy = dataclasses.replace(veh, mass_kg=1.3)
    ctrl = Controller(ControllerConfig(), heavy)
    meas = Measurement(position_w=[0, 0, 1], velocity_w=[0, 0, 0])
    ctrl.reset(meas)
    from l1track.trajectories.library import Hover

    cmd = ctrl.update(0.0, meas, Hover())
    np.testing.assert_allclose(cmd.thrust_n, 1.3 * 9.81, rtol=1e-12)


def test_readme_controller_loop_prints_fly_rmse_to_all_digits():
    """examples/controller_loop.py (the README's snippet) equals simulate, digit for digit."""
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "controller_loop.py"
    main = runpy.run_path(str(path))["main"]
    cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    res = simulate(Circle(omega_rad_s=2.0), controller=cfg, duration_s=9.0)
    assert repr(main(duration_s=9.0)) == repr(res.rmse_m)


def test_mass_error_term_estimates_an_unknown_payload_and_is_off_by_default():
    """Beyond the paper (D17): theta_m a_d in the regressor estimates -dm on Circle 2."""
    from l1track.control.config import L1Params

    heavy = dataclasses.replace(default_vehicle(), mass_kg=1.3)
    traj = Circle(omega_rad_s=2.0)
    on = ControllerConfig(
        kind=ControllerKind.ADAPTIVE,
        model_mass_kg=1.0,
        l1=dataclasses.replace(L1Params(), mass_error_gain=100.0),
    )
    off = dataclasses.replace(on, l1=L1Params())
    r_on = simulate(traj, vehicle=heavy, controller=on, duration_s=20.0)
    r_off = simulate(traj, vehicle=heavy, controller=off, duration_s=20.0)
    assert np.all(r_off.histories.mass_error_hat_kg == 0.0)
    # -0.3 kg within 20 %: the estimate also absorbs part of the attitude-lag force
    np.testing.assert_allclose(r_on.histories.mass_error_hat_kg[-1], -0.3, rtol=0.2)
    assert r_on.rmse_m < 0.5 * r_off.rmse_m  # measured 0.10 against 0.30 m (docs D17)
