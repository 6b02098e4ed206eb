"""Vehicle presets: RotorPy's stock quadrotors fly the paper's controllers unchanged.

The weight-normalised reading (docs/decisions.md D1, D3) makes one tuning fit vehicles of any
mass: PID gains and projection bounds scale with m g, the adaptation gain with m^2 (D3).
"""

from __future__ import annotations

import numpy as np
import pytest

from l1track.analysis.design_checks import check_configuration
from l1track.control.config import ControllerConfig, ControllerKind
from l1track.control.resolve import resolve_controller
from l1track.engine.results import FlightStatus
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Circle
from l1track.validation import ConfigError
from l1track.vehicle.params import GRAVITY_M_S2, default_vehicle
from l1track.vehicle.presets import PRESETS, preset


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_passes_checks_and_adaptive_beats_baseline_at_speed(name):
    v = preset(name)
    assert check_configuration(v, ControllerConfig()).passed
    base = simulate(Circle(omega_rad_s=2.5), vehicle=v, log=False)
    adap = simulate(
        Circle(omega_rad_s=2.5),
        vehicle=v,
        log=False,
        controller=ControllerConfig(kind=ControllerKind.ADAPTIVE),
    )
    assert base.status is FlightStatus.COMPLETED and adap.status is FlightStatus.COMPLETED
    assert adap.rmse_m < base.rmse_m, (name, adap.rmse_m, base.rmse_m)


def test_projection_bounds_scale_with_weight():
    rc = resolve_controller(ControllerConfig(), default_vehicle())
    lo, hi = rc.theta_lower, rc.theta_upper
    # the D3 defaults are 0.6 m g, 0.2 m g s/m, 0.1 m g s^2/m^2: 5.886 N, 1.962 N s/m,
    # 0.981 N s^2/m^2 on the 1 kg vehicle (rtol 1e-12: one multiplication by m g)
    w = default_vehicle().mass_kg * GRAVITY_M_S2
    np.testing.assert_allclose(hi, [0.6 * w] * 3 + [0.2 * w, 0.1 * w], rtol=1e-12)
    np.testing.assert_allclose(lo, -hi, rtol=1e-12)
    rc_cf = resolve_controller(ControllerConfig(), preset("crazyflie"))
    lo_cf, hi_cf = rc_cf.theta_lower, rc_cf.theta_upper
    np.testing.assert_allclose(hi_cf, 0.03 * hi, rtol=1e-12)
    np.testing.assert_allclose(lo_cf, 0.03 * lo, rtol=1e-12)


def test_unknown_preset_is_refused():
    with pytest.raises(ConfigError, match="vehicle = 'hexa'"):
        preset("hexa")
