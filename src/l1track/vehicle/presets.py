"""Vehicle presets: the calibrated default, and RotorPy's two stock quadrotors.

RotorPy's parameter files (``rotorpy/vehicles/hummingbird_params.py`` and
``crazyflie_params.py``, RotorPy 3.0.0) are translated to this model:

- rotor drag: RotorPy applies ``-k_d w_i v_b`` (horizontal) and ``-k_z w_i v_z`` per rotor, so at
  hover the matrix A of (4) is ``diag(4 k_d w_h, 4 k_d w_h, 4 k_z w_h)``, scaling with rotor speed
  (``rotor_drag_scales_with_speed``), exactly RotorPy's model;
- parasitic drag: RotorPy's per-axis ``c_D |v| v`` becomes the isotropic ``c_q |v| v`` with
  ``c_q = c_Dx`` (the vertical ``c_Dz`` differs only by the factor RotorPy gives);
- reaction torque per thrust ``k_m / k_eta``; arm length ``|r_i|``; motor time constant ``tau_m``.

``tests/test_interop_rotorpy.py`` checks these copies against the installed RotorPy's files
(through ``l1track.interop.rotorpy.vehicle_from_quad_params``) and fails if they drift.

The Crazyflie's published principal moments (1.43, 1.43, 2.89) x 1e-5 kg m^2 violate the triangle
inequality by 1 %; the preset uses J_zz = J_xx + J_yy = 2.86e-5 (the physical limit).

Example:
    >>> from l1track.vehicle.presets import preset, PRESETS
    >>> sorted(PRESETS)
    ['crazyflie', 'default', 'hummingbird']
    >>> round(preset("hummingbird").thrust_to_weight, 1)
    10.2
"""

from __future__ import annotations

import math
from collections.abc import Callable

from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import GRAVITY_M_S2 as G
from l1track.vehicle.params import Aerodynamics, Rotors, Vehicle, default_vehicle

__all__ = ["PRESETS", "crazyflie", "hummingbird", "preset"]


def _hover_speed(mass_kg: float, k_eta: float) -> float:
    return math.sqrt(mass_kg * G / (4.0 * k_eta))


def hummingbird() -> Vehicle:
    """RotorPy's AscTec Hummingbird (0.5 kg, thrust-to-weight 10), with RotorPy's per-hub
    aerodynamics (rotor drag from each hub's airspeed, translational lift, parasitic drag)."""
    m, k_eta, k_d, k_z = 0.5, 5.57e-06, 1.19e-04, 2.32e-04
    return Vehicle(
        name="hummingbird",
        mass_kg=m,
        inertia_kg_m2=(0.00365, 0.00368, 0.00703),
        rotors=Rotors(
            arm_length_m=0.17,
            thrust_coeff_n_per_rad2_s2=k_eta,
            torque_to_thrust_m=1.36e-07 / k_eta,
            motor_time_constant_s=0.005,
            speed_min_rad_s=0.0,
            speed_max_rad_s=1500.0,
        ),
        aero=Aerodynamics(
            rotor_drag_n_s_per_m=(0.0, 0.0, 0.0),
            rotor_drag_scales_with_speed=False,
            quadratic_drag_n_s2_per_m2=0.0,
            angular_damping_n_m_s=(0.0, 0.0, 0.0),
            hub_drag_n_s2_per_rad_m=(k_d, k_d, k_z),
            translational_lift_n_s2_per_m2=3.39e-3,
            parasitic_drag_body_n_s2_per_m2=(0.005, 0.005, 0.01),
        ),
    )


def crazyflie() -> Vehicle:
    """RotorPy's Crazyflie 2.0 (30 g, thrust-to-weight 1.96, slow motors: tau_m = 72 ms)."""
    m, k_eta, k_d, k_z = 0.03, 2.3e-08, 1.02506e-06, 7.553e-07
    wh = _hover_speed(m, k_eta)
    return Vehicle(
        name="crazyflie",
        mass_kg=m,
        inertia_kg_m2=(1.43e-05, 1.43e-05, 2.86e-05),
        rotors=Rotors(
            arm_length_m=0.043,
            thrust_coeff_n_per_rad2_s2=k_eta,
            torque_to_thrust_m=7.8e-10 / k_eta,
            motor_time_constant_s=0.072,
            speed_min_rad_s=0.0,
            speed_max_rad_s=2500.0,
        ),
        aero=Aerodynamics(
            rotor_drag_n_s_per_m=(4 * k_d * wh, 4 * k_d * wh, 4 * k_z * wh),
            rotor_drag_scales_with_speed=True,
            quadratic_drag_n_s2_per_m2=0.0,
            angular_damping_n_m_s=(0.0, 0.0, 0.0),
        ),
    )


PRESETS: dict[str, Callable[[], Vehicle]] = {
    "default": default_vehicle,
    "hummingbird": hummingbird,
    "crazyflie": crazyflie,
}


def preset(name: str) -> Vehicle:
    """The preset called ``name``."""
    if name not in PRESETS:
        raise ConfigError(FieldProblem("vehicle", name, f"must be one of {sorted(PRESETS)}"))
    return PRESETS[name]()
