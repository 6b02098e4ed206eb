"""Rotor geometry of the quad-X vehicle and its allocation matrix (``docs/conventions.md``).

Example:
    >>> from l1track.vehicle.geometry import allocation_matrix
    >>> from l1track.vehicle.params import default_vehicle
    >>> allocation_matrix(default_vehicle())[0].tolist()  # collective = sum of rotor thrusts
    [1.0, 1.0, 1.0, 1.0]
"""

from __future__ import annotations

import math

import numpy as np

from l1track.vehicle.params import Vehicle

__all__ = ["allocation_matrix", "rotor_layout"]


def rotor_layout(arm_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotor positions x, y [m] (body FLU) and spin (+1 CCW from above), PX4 quad-X order.

    1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
    """
    a = arm_m / math.sqrt(2.0)
    x = np.array([a, -a, a, -a])
    y = np.array([-a, a, a, -a])
    spin = np.array([1.0, 1.0, -1.0, -1.0])
    return x, y, spin


def allocation_matrix(vehicle: Vehicle) -> np.ndarray:
    """M with (T, tau_x, tau_y, tau_z) = M (T_1..T_4), nominal (lambda = eta = 1)."""
    x, y, spin = rotor_layout(vehicle.rotors.arm_length_m)
    km = vehicle.rotors.torque_to_thrust_m
    return np.vstack([np.ones(4), y, -x, -spin * km])
