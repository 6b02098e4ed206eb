"""l1track's controller driven from a Python loop around l1track's own plant.

The loop below is what the engine does, written out: it prints the same RMSE as
``l1track fly --controller adaptive --omega 2 --json``, to all digits (README, "The controller").
"""

from __future__ import annotations

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.control.stepwise import Controller
from l1track.engine.stepper import Plant
from l1track.trajectories.library import Circle
from l1track.vehicle.params import default_vehicle


def main(duration_s: float = 20.0) -> float:
    """Fly Circle 2 rad/s for ``duration_s`` and return the RMSE over [7 s, end] [m]."""
    traj, vehicle = Circle(omega_rad_s=2.0), default_vehicle()
    cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    plant = Plant(vehicle, cfg.rates, start=traj.sample(0.0))  # or your simulator / vehicle
    ctrl = Controller(cfg, vehicle)  # the controller's model of the vehicle
    ctrl.reset(plant.true_state())
    sq, n = 0.0, 0
    for k in range(plant.steps(duration_s)):
        if plant.is_control_step(k):  # 100 Hz: position law, L1, attitude law
            cmd = ctrl.update(plant.t, plant.measure(), traj)
            d = plant.true_state().position_w - traj.sample(plant.t).position
            if 7.0 <= plant.t <= duration_s:
                e = np.sqrt(np.sum(d * d))  # |p - p_d|, summed as the engine sums it
                sq, n = sq + e * e, n + 1
        if plant.is_rate_step(k):  # 500 Hz: rate loop and mixer
            cmd = ctrl.rate_update(plant.true_state().omega_b)
        plant.step(cmd.rotor_speed_rad_s)  # 1 kHz physics
    rmse = float(np.sqrt(sq / n))
    print(rmse)
    return rmse


if __name__ == "__main__":
    main()
