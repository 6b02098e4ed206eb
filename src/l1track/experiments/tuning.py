"""Tune the baseline PID for a simulated vehicle: identify its attitude loop, then H-infinity.

The paper tunes with "identified closed-loop linear models of the attitude dynamics" [21].
Here the identification is part of the command: a short flight excites the horizontal force
demand f_d,x with a few quick waypoints, and a first-order-plus-delay model is fitted from the
demanded to the delivered horizontal force ``(sum of rotor thrusts) R[0, 2]`` (the path through
the attitude law, the rate loop and the motors). The synthesis then uses that model.

Example:
    >>> from l1track.experiments.tuning import identify_attitude_model
    >>> fit = identify_attitude_model()
    >>> 0.05 < fit.time_constant_s + fit.delay_s < 0.25 and 0.9 < fit.gain < 1.1
    True
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from l1track.analysis.hinf_result import TuningResult
from l1track.analysis.hinf_tuning import tune_baseline
from l1track.analysis.hinf_types import GainReading
from l1track.analysis.lowfit import LowOrderFit, ModelStructure, fit_low_order
from l1track.control.config import BaselineGains, ControllerConfig, ControllerKind, GainUnits
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Waypoints
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = ["baseline_gains_from", "identify_attitude_model", "tune_for_vehicle"]


def identify_attitude_model(
    vehicle: Vehicle | None = None,
    controller: ControllerConfig | None = None,
    *,
    with_delay: bool = True,
) -> LowOrderFit:
    """Fit G_att(s) from demanded to delivered horizontal force on the simulated vehicle.

    Args:
        vehicle: the plant (default vehicle if None).
        controller: the attitude and rate-loop gains to identify with (default config);
            the position controller runs as Baseline.
        with_delay: fit a pure delay too (the 100 Hz sampling and the motor lag).

    Returns:
        The first-order (+ delay) fit; ``transfer_function`` feeds the synthesis.
    """
    vehicle = vehicle if vehicle is not None else default_vehicle()
    ctrl = controller if controller is not None else ControllerConfig()
    ctrl = replace(ctrl, kind=ControllerKind.BASELINE)
    pts = np.array(
        [[0, 0, 1], [0, 0, 1], [0.3, 0, 1], [-0.3, 0, 1], [0.2, 0, 1], [0, 0, 1], [0, 0, 1]],
        dtype=float,
    )
    times = np.array([0.0, 1.0, 1.6, 2.6, 3.4, 4.2, 6.0])
    res = simulate(
        Waypoints(times, pts),
        vehicle=vehicle,
        controller=ctrl,
        duration_s=6.0,
        rmse_window_s=(0.0, 6.0),
    )
    h = res.histories
    u = h.force_des_w[:, 0]
    delivered = h.rotor_thrust_n.sum(axis=1) * h.R_wb[:, 0, 2]
    return fit_low_order(
        h.t_s, u, delivered, structure=ModelStructure.FIRST_ORDER, with_delay=with_delay
    )


def tune_for_vehicle(
    vehicle: Vehicle | None = None,
    controller: ControllerConfig | None = None,
    *,
    reading: GainReading = GainReading.WEIGHT_NORMALISED,
    starts: int = 6,
    seed: int = 0,
) -> tuple[TuningResult, LowOrderFit]:
    """Identify the attitude loop of ``vehicle`` and run the Table I synthesis on it."""
    vehicle = vehicle if vehicle is not None else default_vehicle()
    fit = identify_attitude_model(vehicle, controller)
    m = vehicle.mass_kg
    if controller is not None and controller.model_mass_kg is not None:
        m = controller.model_mass_kg
    result = tune_baseline(mass_kg=m, attitude_model=fit, reading=reading, starts=starts, seed=seed)
    return result, fit


def baseline_gains_from(result: TuningResult) -> BaselineGains:
    """The synthesis result as :class:`BaselineGains` in the matching units."""
    units: GainUnits = result.reading  # GainReading is GainUnits: one enum
    return BaselineGains(
        K_P=(result.K_P,) * 3, K_I=(result.K_I,) * 3, K_D=(result.K_D,) * 3, units=units
    )
