"""Plant parity with RotorPy 3.0: per-hub aerodynamics against RotorPy's own Multirotor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

rotorpy = pytest.importorskip("rotorpy", reason="RotorPy is the optional extra l1track[rotorpy]")

from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

from l1track.dynamics import plant as pl  # noqa: E402
from l1track.interop import rotorpy as rp  # noqa: E402
from l1track.interop.compare_rotorpy import parity_row  # noqa: E402
from l1track.math.so3 import quat_to_rot  # noqa: E402
from l1track.validation import ConfigError  # noqa: E402
from plant_helpers import derivative, env_row, random_state  # noqa: E402

ZERO_HUB: dict[str, object] = {
    "hub_drag_n_s2_per_rad_m": (0.0, 0.0, 0.0),
    "translational_lift_n_s2_per_m2": 0.0,
    "flapping_moment_n_m_s2_per_rad_m": 0.0,
    "parasitic_drag_body_n_s2_per_m2": (0.0, 0.0, 0.0),
}


@pytest.mark.parametrize("name", ["hummingbird", "crazyflie"])
def test_plant_derivative_equals_rotorpys_with_aero_on(name: str):
    """l1track's dv/dt and domega/dt equal RotorPy's ``_s_dot_fn`` (aero on) on random states.

    The oracle is RotorPy's own Multirotor on the same state (rotors re-ordered by
    ``rotor_permutation``). A nonzero k_flap is set on both so flapping is checked too.
    Tolerance: rtol 1e-9 (the two sum the same terms in a different order).
    """
    qp = dict(rp.load_quad_params(name))
    qp["k_flap"] = 2.0e-5
    if name == "crazyflie":  # l1track clamps Izz to the triangle inequality; use that body
        qp["Izz"] = min(qp["Izz"], qp["Ixx"] + qp["Iyy"])
    veh = rp.vehicle_from_quad_params(qp, hub_aero=True)
    perm = rp.rotor_permutation(qp)
    mr = Multirotor(qp, aero=True)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = random_state(rng, veh.hover_speed_rad_s)
        wind = rng.normal(scale=2.0, size=3)
        dx = derivative(veh, x, env_row(wind_m_s=wind))
        s = np.zeros(16 + 4)
        s[0:3] = x[pl.X_POS : pl.X_POS + 3]
        s[3:6] = x[pl.X_VEL : pl.X_VEL + 3]
        s[6:10] = x[pl.X_QUAT : pl.X_QUAT + 4]
        s[10:13] = x[pl.X_OMEGA : pl.X_OMEGA + 3]
        s[13:16] = wind
        w_rp = rp.to_rotorpy_order(x[pl.X_ROTOR : pl.X_ROTOR + 4], perm)
        s[16:] = w_rp
        sd = mr._s_dot_fn(0.0, s, w_rp)
        np.testing.assert_allclose(dx[pl.X_VEL : pl.X_VEL + 3], sd[3:6], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(dx[pl.X_OMEGA : pl.X_OMEGA + 3], sd[10:13], rtol=1e-9, atol=1e-9)


def test_hub_wrench_equals_rotorpys_compute_body_wrench():
    """The aero part alone: l1track (hub on) minus (hub off) equals RotorPy aero on minus off.

    Body force from dv/dt (rotated back to body) times m, moment from domega/dt times J at
    zero rate (no gyroscopic term): rtol 1e-9.
    """
    qp = rp.load_quad_params("hummingbird")
    veh = rp.vehicle_from_quad_params(qp, hub_aero=True)
    off = dataclasses.replace(veh, aero=dataclasses.replace(veh.aero, **ZERO_HUB))
    perm = rp.rotor_permutation(qp)
    on_rp, off_rp = Multirotor(qp, aero=True), Multirotor(qp, aero=False)
    rng = np.random.default_rng(11)
    for _ in range(10):
        x = random_state(rng, veh.hover_speed_rad_s)
        om = x[pl.X_OMEGA : pl.X_OMEGA + 3].copy()
        r = quat_to_rot(x[pl.X_QUAT : pl.X_QUAT + 4])
        vb = r.T @ x[pl.X_VEL : pl.X_VEL + 3]
        w_rp = rp.to_rotorpy_order(x[pl.X_ROTOR : pl.X_ROTOR + 4], perm)
        f1, m1 = on_rp.compute_body_wrench(om, w_rp, vb)
        f0, m0 = off_rp.compute_body_wrench(om, w_rp, vb)
        d = derivative(veh, x) - derivative(off, x)
        f = r.T @ d[pl.X_VEL : pl.X_VEL + 3] * veh.mass_kg
        m = d[pl.X_OMEGA : pl.X_OMEGA + 3] * np.asarray(veh.inertia_kg_m2)
        np.testing.assert_allclose(f, f1 - f0, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(m, m1 - m0, rtol=1e-9, atol=1e-12)


def test_converter_refuses_hub_damping_with_hub_aero():
    with pytest.raises(ConfigError, match="hub_damping"):
        rp.vehicle_from_quad_params(
            rp.load_quad_params("hummingbird"), hub_aero=True, hub_damping=True
        )


@pytest.mark.slow
def test_parity_circle_2_adaptive_within_15_percent():
    """Acceptance row: Hummingbird, Adaptive, Circle 2 rad/s, 8 s, both plants.

    Measured 0.0659 vs 0.0658 m (ratio 1.00); the issue's bound is 15 %. RotorPy's side takes
    15-90 s on a shared 2-core machine, hence slow.
    """
    row = parity_row(2.0, "adaptive")
    assert abs(row.ratio - 1.0) < 0.15, row


def test_hub_aero_round_trips_through_quad_params():
    """quad_params -> Vehicle (hub_aero) -> quad_params -> Vehicle keeps every per-hub term."""
    qp = dict(rp.load_quad_params("hummingbird"))
    qp["k_flap"] = 1.0e-5
    veh = rp.vehicle_from_quad_params(qp, hub_aero=True)
    back = rp.vehicle_from_quad_params(rp.quad_params_from_vehicle(veh), hub_aero=True)
    assert back.aero == veh.aero
    for key in ("k_d", "k_z", "k_h", "k_flap", "c_Dx", "c_Dy", "c_Dz"):
        assert rp.quad_params_from_vehicle(veh)[key] == qp[key], key
