"""Input delay and the ground station's reference stream (engine options, D10)."""

from __future__ import annotations

import numpy as np
import pytest

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.engine.options import Links, Noise
from l1track.engine.simulate import simulate
from l1track.experiments.delay_margin import DelayPath, delay_margin
from l1track.trajectories.library import Circle
from l1track.validation import ConfigError

TRAJ = Circle(omega_rad_s=2.0, hover_s=0.5, ramp_s=1.0)
KW = {"duration_s": 6.0, "settle_s": 0.5, "noise": Noise.mocap(), "seed": 4}


def test_zero_delay_and_control_rate_stream_are_bit_identical_to_no_links():
    a = simulate(TRAJ, **KW)
    b = simulate(TRAJ, links=Links(input_delay_s=0.0, reference_rate_hz=100.0), **KW)
    np.testing.assert_array_equal(a.histories.data, b.histories.data)  # same code path, exact
    assert a.rmse_m == b.rmse_m


def test_input_delay_shifts_the_applied_rotor_commands():
    """Without noise: the rotor speed follows its (logged, undelayed) command 20 ms later."""
    ctrl = ControllerConfig()
    base = simulate(TRAJ, controller=ctrl, duration_s=4.0, settle_s=0.5)
    late = simulate(TRAJ, controller=ctrl, duration_s=4.0, settle_s=0.5,
                    links=Links(input_delay_s=0.02))  # fmt: skip
    assert late.rmse_m != base.rmse_m  # the delay acted (on the Baseline it may help or hurt)
    # the commanded speeds are logged undelayed; with 20 ms delay and a 30 ms motor the rotor
    # response to a command is later: its cross-correlation peak moves by about 20 ms
    h = late.histories
    cmd = h.rotor_speed_cmd_rad_s[:, 0] - h.rotor_speed_cmd_rad_s[:, 0].mean()
    rot = h.rotor_speed_rad_s[:, 0] - h.rotor_speed_rad_s[:, 0].mean()
    lags = np.arange(0, 12)
    corr = [float(np.dot(cmd[: len(cmd) - k], rot[k:])) for k in lags]
    hb = base.histories
    cmd0 = hb.rotor_speed_cmd_rad_s[:, 0] - hb.rotor_speed_cmd_rad_s[:, 0].mean()
    rot0 = hb.rotor_speed_rad_s[:, 0] - hb.rotor_speed_rad_s[:, 0].mean()
    corr0 = [float(np.dot(cmd0[: len(cmd0) - k], rot0[k:])) for k in lags]
    # log rows are 10 ms apart: the peak lag grows by 2 rows (20 ms), +-1 row for the motor lag
    assert 1 <= int(np.argmax(corr)) - int(np.argmax(corr0)) <= 3


def test_reference_stream_at_20_hz_holds_the_reference_and_costs_tracking():
    fast = simulate(TRAJ, **KW)
    slow = simulate(TRAJ, links=Links.ground_station(), **KW)
    assert slow.status.value == "completed"
    assert slow.rmse_m > fast.rmse_m  # a 50 ms zero-order hold lags a 2 rad/s circle
    # the RMSE is still measured against the continuous reference
    np.testing.assert_array_equal(slow.histories.position_ref_w, fast.histories.position_ref_w)


def test_reference_rate_must_divide_the_controller_rate():
    with pytest.raises(ConfigError, match=r"links\.reference_rate_hz = 30"):
        simulate(TRAJ, links=Links(reference_rate_hz=30.0), **KW)
    with pytest.raises(ConfigError, match=r"links\.input_delay_s"):
        Links(input_delay_s=-0.1)


@pytest.mark.slow
def test_input_delay_margin_is_measured_for_both_controllers():
    """Scenario 9: delay margins on the control input, by bisection (reported in docs)."""
    base = delay_margin(ControllerKind.BASELINE, path=DelayPath.INPUT, tolerance_s=0.005)
    adapt = delay_margin(ControllerKind.ADAPTIVE, path=DelayPath.INPUT, tolerance_s=0.005)
    assert 0.02 < adapt.margin_s and 0.02 < base.margin_s
