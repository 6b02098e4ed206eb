"""Per-hub aerodynamics of the plant (RotorPy 3.0's model) against RotorPy's own Multirotor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.dynamics import plant as pl
from l1track.engine.pack import vehicle_vector
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Circle
from l1track.validation import ConfigError
from l1track.vehicle.params import Aerodynamics, default_vehicle
from plant_helpers import derivative, env_row, random_state

HUB = Aerodynamics(
    rotor_drag_n_s_per_m=(0.0, 0.0, 0.0),
    angular_damping_n_m_s=(0.0, 0.0, 0.0),
    quadratic_drag_n_s2_per_m2=0.0,
    hub_drag_n_s2_per_rad_m=(1.19e-4, 1.19e-4, 2.32e-4),
    translational_lift_n_s2_per_m2=3.39e-3,
    flapping_moment_n_m_s2_per_rad_m=2.0e-5,
    parasitic_drag_body_n_s2_per_m2=(0.5e-2, 0.5e-2, 1e-2),
)


def test_hub_aero_is_off_by_default_and_validated():
    a = Aerodynamics()
    assert not a.hub_aero_on and HUB.hub_aero_on
    assert vehicle_vector(default_vehicle())[pl.V_HUB_ON] == 0.0
    with pytest.raises(ConfigError, match="hub_drag_n_s2_per_rad_m"):
        Aerodynamics(hub_drag_n_s2_per_rad_m=(-1e-4, 0.0, 0.0))
    with pytest.raises(ConfigError, match="translational_lift_n_s2_per_m2"):
        Aerodynamics(translational_lift_n_s2_per_m2=-1.0)
    with pytest.raises(ConfigError, match="parasitic_drag_body_n_s2_per_m2"):
        Aerodynamics(parasitic_drag_body_n_s2_per_m2=(0.0, 0.0))


def test_zero_hub_options_leave_the_flight_bit_identical():
    """Defaults: a vehicle with every per-hub field given as zero flies bit for bit the same."""
    traj = Circle(omega_rad_s=2.0)
    explicit = dataclasses.replace(
        default_vehicle(), aero=dataclasses.replace(Aerodynamics(), **_zero_hub())
    )
    cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    a = simulate(traj, controller=cfg, duration_s=8.0)
    b = simulate(traj, vehicle=explicit, controller=cfg, duration_s=8.0)
    assert a.rmse_m == b.rmse_m
    np.testing.assert_array_equal(a.histories.data, b.histories.data)


def test_hub_branch_with_zero_coefficients_changes_no_bit():
    """The per-hub branch forced on with zero coefficients adds exact zeros: same derivative.

    So switching the options off (the default) is the old plant exactly, not to rounding.
    """
    v = default_vehicle()
    vp_off = vehicle_vector(v)
    vp_on = vp_off.copy()
    vp_on[pl.V_HUB_ON] = 1.0
    rng = np.random.default_rng(5)
    for _ in range(50):
        x = random_state(rng, v.hover_speed_rad_s)
        env = env_row(wind_m_s=rng.normal(scale=2.0, size=3))
        d_off = np.empty(pl.X_SIZE)
        d_on = np.empty(pl.X_SIZE)
        w = x[pl.X_ROTOR :].copy()
        pl.plant_derivative(x, w, vp_off, env, d_off)
        pl.plant_derivative(x, w, vp_on, env, d_on)
        np.testing.assert_array_equal(d_on, d_off)


def test_hub_aero_is_zero_at_zero_airspeed_and_rate():
    """Hovering level with no airspeed and no rate, the hub terms add nothing (exact zero)."""
    v = dataclasses.replace(default_vehicle(), aero=HUB)
    off = dataclasses.replace(default_vehicle(), aero=dataclasses.replace(HUB, **_zero_hub()))
    x = np.zeros(pl.X_SIZE)
    x[pl.X_POS + 2] = 1.0
    x[pl.X_QUAT + 3] = 1.0
    x[pl.X_ROTOR : pl.X_ROTOR + 4] = v.hover_speed_rad_s * np.array([0.9, 1.0, 1.1, 1.05])
    np.testing.assert_array_equal(derivative(v, x), derivative(off, x))


def _zero_hub() -> dict[str, object]:
    return {
        "hub_drag_n_s2_per_rad_m": (0.0, 0.0, 0.0),
        "translational_lift_n_s2_per_m2": 0.0,
        "flapping_moment_n_m_s2_per_rad_m": 0.0,
        "parasitic_drag_body_n_s2_per_m2": (0.0, 0.0, 0.0),
    }


def test_hub_drag_opposes_airspeed_and_damps_rate():
    """Drag only (no lift, no flap): the force does negative work on v_a, the moment on omega.

    Rotor speeds positive, K and c_D nonnegative: power -sum w_i v_i^T K v_i - |v_b|^3 c <= 0;
    split into the translational and rotational parts each is <= 0 when the other is zero.
    """
    aero = dataclasses.replace(
        HUB, translational_lift_n_s2_per_m2=0.0, flapping_moment_n_m_s2_per_rad_m=0.0
    )
    v = dataclasses.replace(default_vehicle(), aero=aero)
    off = dataclasses.replace(default_vehicle(), aero=dataclasses.replace(HUB, **_zero_hub()))
    rng = np.random.default_rng(7)
    for _ in range(100):
        x = random_state(rng, v.hover_speed_rad_s)
        om = x[pl.X_OMEGA : pl.X_OMEGA + 3].copy()
        wind = rng.normal(scale=2.0, size=3)
        env = env_row(wind_m_s=wind)
        # translation only: no body rate
        xt = x.copy()
        xt[pl.X_OMEGA : pl.X_OMEGA + 3] = 0.0
        df = (derivative(v, xt, env) - derivative(off, xt, env))[
            pl.X_VEL : pl.X_VEL + 3
        ] * v.mass_kg
        va = xt[pl.X_VEL : pl.X_VEL + 3] - wind
        assert df @ va < 0.0
        # rotation only: no airspeed
        xr = x.copy()
        xr[pl.X_VEL : pl.X_VEL + 3] = 0.0
        dm = (derivative(v, xr) - derivative(off, xr))[pl.X_OMEGA : pl.X_OMEGA + 3]
        dm = dm * np.asarray(v.inertia_kg_m2)
        assert dm @ om < 0.0
