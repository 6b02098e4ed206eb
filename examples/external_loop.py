"""l1track's controller flying a plant that is not l1track's: a rigid body written in numpy here.

This is how the controller goes to another simulator or a vehicle: build a
:class:`~l1track.control.stepwise.Controller` from a configuration and *your* model of the
vehicle, call ``update`` at the controller rate with the measured state and ``rate_update`` at
the rate-loop rate, and apply the rotor thrusts (PX4 order, ``docs/conventions.md``). The plant
below has its own mass (5 % heavier than the controller believes), linear drag and first-order
motors, integrated by semi-implicit Euler at 1 kHz.
"""

from __future__ import annotations

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.control.stepwise import Controller, Measurement
from l1track.trajectories.library import Circle
from l1track.vehicle.params import default_vehicle


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _quat(R: np.ndarray) -> np.ndarray:
    """Scalar-last quaternion of a rotation matrix (trace branch; the attitude stays near level)."""
    w = 0.5 * np.sqrt(max(1.0 + np.trace(R), 1e-12))
    return np.array([(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                     (R[1, 0] - R[0, 1]) / (4 * w), w])  # fmt: skip


def main(duration_s: float = 15.0, omega_rad_s: float = 1.5) -> float:
    """Fly a Circle in the numpy plant; return the RMSE after the ramp [m]."""
    model = default_vehicle()
    ctrl = Controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), model)
    traj = Circle(omega_rad_s=omega_rad_s)
    # the plant: its own parameters, not the controller's
    m, J, g, drag, tau_m = 1.05 * model.mass_kg, np.diag(model.inertia_kg_m2), 9.81, 0.1, 0.03
    a = model.rotors.arm_length_m / np.sqrt(2.0)
    rx, ry = np.array([a, -a, a, -a]), np.array([-a, a, a, -a])
    spin, km = np.array([1.0, 1.0, -1.0, -1.0]), model.rotors.torque_to_thrust_m
    ref0 = traj.sample(0.0)
    p, v = np.array(ref0.position, dtype=float), np.array(ref0.velocity, dtype=float)
    R, w = np.eye(3), np.zeros(3)
    thrust = np.full(4, m * g / 4.0)  # rotor thrusts [N]
    dt, per_ctrl, per_rate = 1e-3, 10, 2
    ctrl.reset(Measurement(position_w=p, velocity_w=v))
    errors = []
    cmd = None
    for k in range(round(duration_s / dt)):
        t = k * dt
        meas = Measurement(position_w=p, velocity_w=v, quat_wb=_quat(R), omega_b=w)
        if k % per_ctrl == 0:
            cmd = ctrl.update(t, meas, traj)
            if t >= traj.steady_start_s + 2.0:
                errors.append(np.linalg.norm(p - traj.sample(t).position))
        if k % per_rate == 0:
            cmd = ctrl.rate_update(w)
        assert cmd is not None
        thrust += (np.asarray(cmd.rotor_thrust_n) - thrust) * (dt / tau_m)  # first-order motors
        force_w = R @ np.array([0.0, 0.0, thrust.sum()]) - m * g * np.array([0, 0, 1.0]) - drag * v
        torque_b = np.array([ry @ thrust, -rx @ thrust, -(spin * km) @ thrust])
        v = v + dt * force_w / m
        p = p + dt * v
        w = w + dt * np.linalg.solve(J, torque_b - np.cross(w, J @ w))
        R = R @ (np.eye(3) + _hat(w) * dt)
        u, _, vt = np.linalg.svd(R)  # back onto SO(3)
        R = u @ vt
    rmse = float(np.sqrt(np.mean(np.square(errors))))
    print(f"numpy plant, Circle {omega_rad_s:g} rad/s, model mass 5 % low: RMSE {rmse:.4f} m")
    return rmse


if __name__ == "__main__":
    main()
