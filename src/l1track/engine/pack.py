"""Pack the typed configuration into the flat arrays the compiled kernel takes.

``P`` = [plant vehicle | controller | flight]: the vehicle block from the plant's
:class:`~l1track.vehicle.params.Vehicle`, the controller block from
:func:`l1track.control.resolve.resolve_controller` (the one resolve-to-SI step; its model of the
vehicle is the plant's unless a model is given) and the flight block from the options.
"""

from __future__ import annotations

import math

import numpy as np

from l1track.control import step as st
from l1track.control.config import ControllerConfig
from l1track.control.resolve import ResolvedController, resolve_controller
from l1track.dynamics import plant as pl
from l1track.engine import kernel as kn
from l1track.engine.options import CrashCriteria, Links, Noise
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.geometry import rotor_layout
from l1track.vehicle.params import GRAVITY_M_S2, Vehicle

__all__ = ["initial_states", "pack_params", "vehicle_vector"]


def vehicle_vector(vehicle: Vehicle) -> np.ndarray:
    """The plant's vehicle vector (``dynamics.plant.VEHICLE`` layout)."""
    r = vehicle.rotors
    a = vehicle.aero
    x, y, spin = rotor_layout(r.arm_length_m)
    return pl.VEHICLE.pack(
        {
            "mass_kg": vehicle.mass_kg,
            "gravity_m_s2": GRAVITY_M_S2,
            "inertia_kg_m2": vehicle.inertia_kg_m2,
            "rotor_drag_n_s_per_m": a.rotor_drag_n_s_per_m,
            "flex_coupling_n_s": a.flex_coupling_n_s,
            "angular_damping_n_m_s": a.angular_damping_n_m_s,
            "offset_coupling_n_s": a.offset_coupling_n_s,
            "quadratic_drag_n_s2_per_m2": a.quadratic_drag_n_s2_per_m2,
            "rotor_drag_scales_with_speed": 1.0 if a.rotor_drag_scales_with_speed else 0.0,
            "thrust_coeff_n_per_rad2_s2": r.thrust_coeff_n_per_rad2_s2,
            "torque_to_thrust_m": r.torque_to_thrust_m,
            "motor_time_constant_s": r.motor_time_constant_s,
            "speed_min_rad_s": r.speed_min_rad_s,
            "speed_max_rad_s": r.speed_max_rad_s,
            "hover_speed_rad_s": vehicle.hover_speed_rad_s,
            "rotor_x_m": x,
            "rotor_y_m": y,
            "rotor_spin": spin,
            "hub_aero_on": 1.0 if a.hub_aero_on else 0.0,
            "hub_drag_n_s2_per_rad_m": a.hub_drag_n_s2_per_rad_m,
            "translational_lift_n_s2_per_m2": a.translational_lift_n_s2_per_m2,
            "flapping_moment_n_m_s2_per_rad_m": a.flapping_moment_n_m_s2_per_rad_m,
            "parasitic_drag_body_n_s2_per_m2": a.parasitic_drag_body_n_s2_per_m2,
        }
    )


def pack_params(
    vehicle: Vehicle,
    controller: ControllerConfig | ResolvedController,
    *,
    noise: Noise,
    crash: CrashCriteria,
    window_s: tuple[float, float],
    links: Links | None = None,
) -> np.ndarray:
    """The parameter vector P (kernel.P_SIZE) of one flight.

    ``controller`` is a configuration (resolved here for the plant ``vehicle`` as the
    controller's model) or an already resolved controller (with a model of its own).
    """
    rc = (
        controller
        if isinstance(controller, ResolvedController)
        else resolve_controller(controller, vehicle)
    )
    rates = rc.config.rates
    links = links if links is not None else Links()
    ref_every = 1
    if links.reference_rate_hz is not None:
        ratio = rates.control_hz / links.reference_rate_hz
        ref_every = round(ratio)
        if abs(ratio - ref_every) > 1e-9 or ref_every < 1:
            raise ConfigError(
                FieldProblem(
                    "links.reference_rate_hz",
                    links.reference_rate_hz,
                    f"must divide the controller rate {rates.control_hz:g} Hz",
                )
            )
    flight = kn.FLIGHT.pack(
        {
            "physics_step_s": 1.0 / rates.physics_hz,
            "steps_per_rate_loop": rates.steps_per_rate_loop,
            "steps_per_control": rates.steps_per_control,
            "position_std_m": noise.position_std_m,
            "velocity_std_m_s": noise.velocity_std_m_s,
            "latency_steps": round(noise.latency_s * rates.physics_hz),
            "crash_tilt_rad": crash.tilt_max_rad,
            "crash_tilt_time_s": crash.tilt_time_s,
            "crash_error_m": crash.position_error_max_m,
            "ground_z_m": crash.ground_z_m,
            "window_start_s": window_s[0],
            "window_end_s": window_s[1],
            "input_delay_steps": round(links.input_delay_s * rates.physics_hz),
            "reference_every_ticks": ref_every,
        }
    )
    return np.concatenate([vehicle_vector(vehicle), rc.vector(), flight])


def initial_states(
    vehicle: Vehicle,
    controller: ControllerConfig,
    position_m: np.ndarray,
    velocity_m_s: np.ndarray,
    heading_rad: float,
    control_effectiveness: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(x0, cs0): level at the reference's start, rotors at hover, controller at rest."""
    x0 = np.zeros(pl.X_SIZE)
    x0[pl.X_POS : pl.X_POS + 3] = position_m
    x0[pl.X_VEL : pl.X_VEL + 3] = velocity_m_s
    x0[pl.X_QUAT + 2] = math.sin(0.5 * heading_rad)
    x0[pl.X_QUAT + 3] = math.cos(0.5 * heading_rad)
    lam = vehicle.control_effectiveness * control_effectiveness
    w_h = vehicle.hover_speed_rad_s / math.sqrt(max(lam, 1e-6))
    w_h = min(w_h, vehicle.rotors.speed_max_rad_s)
    x0[pl.X_ROTOR : pl.X_ROTOR + 4] = w_h
    m = controller.model_mass_kg if controller.model_mass_kg is not None else vehicle.mass_kg
    cs0 = st.initial_controller_state(m, position_m, velocity_m_s, w_h)
    return x0, cs0
