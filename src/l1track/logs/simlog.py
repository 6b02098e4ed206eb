"""A FlightLog from one of l1track's own simulated flights (to test identification end to end).

The log holds what a PX4 log would: velocity, attitude, body rates, the accelerometer (specific
force, computed from the logged velocity by central differences, ``R^T (dv/dt + g e3)``, as an
accelerometer would measure it, not from the plant's force model), normalised motor commands
``u = w / w_max`` (so that ``T = k_f w_max^2 u^2`` exactly), the attitude setpoint (the planned
attitude: thrust axis along the demanded force, heading of the vehicle) and the reference as
the position setpoint.

Example:
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.trajectories.library import Circle
    >>> log = log_from_simulation(simulate(Circle(omega_rad_s=1.0), duration_s=8.0))
    >>> log.specific_force_b.values.shape[1], round(log.duration_s, 1)
    (3, 8.0)
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from l1track.engine.results import FlightResult
from l1track.logs.flightlog import FlightLog, LogFormat, Series
from l1track.vehicle.params import GRAVITY_M_S2 as G
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = ["log_from_simulation"]


def log_from_simulation(result: FlightResult, vehicle: Vehicle | None = None) -> FlightLog:
    """The flight ``result`` (flown with ``vehicle``, default vehicle) as a FlightLog."""
    vehicle = vehicle if vehicle is not None else default_vehicle()
    h = result.histories
    t = np.asarray(h.t_s, dtype=float)
    v = np.asarray(h.velocity_w, dtype=float)
    rot = h.R_wb
    acc = np.gradient(v, t, axis=0)
    acc[:, 2] += G
    f_b = np.einsum("nji,nj->ni", rot, acc)
    u = np.asarray(h.rotor_speed_rad_s) / vehicle.rotors.speed_max_rad_s
    # planned attitude: b3 along the demanded force, b1 toward the vehicle's heading
    fd = np.asarray(h.force_des_w, dtype=float)
    b3 = fd / np.linalg.norm(fd, axis=1, keepdims=True)
    yaw = Rotation.from_matrix(rot).as_euler("ZYX")[:, 0]
    b1d = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    b2 = np.cross(b3, b1d)
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    b1 = np.cross(b2, b3)
    q_sp = Rotation.from_matrix(np.stack([b1, b2, b3], axis=2)).as_quat()
    zeros = np.zeros(t.size)
    return FlightLog(
        source="simulation",
        format=LogFormat.SIMULATION,
        duration_s=float(t[-1] - t[0]),
        position_w=Series(t_s=t, values=np.asarray(h.position_w)),
        velocity_w=Series(t_s=t, values=v),
        quat_wb=Series(t_s=t, values=np.asarray(h.quat_wb)),
        quat_sp_wb=Series(t_s=t, values=q_sp),
        omega_b=Series(t_s=t, values=np.asarray(h.omega_b)),
        specific_force_b=Series(t_s=t, values=f_b),
        motor_command=Series(t_s=t, values=u),
        position_sp_w=Series(t_s=t, values=np.asarray(h.position_ref_w)),
        armed=Series(t_s=t, values=zeros + 1.0),
        landed=Series(t_s=t, values=zeros),
    )
