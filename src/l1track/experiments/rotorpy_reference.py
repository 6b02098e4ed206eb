"""Reference measurement of RotorPy on the project's benchmark workload.

The performance targets (``docs/performance.md``) compare l1track with RotorPy on
one workload: a quadrotor tracking a planar circle (1 m radius, 2 rad/s, 20 s simulated) with the
tool's stock geometric controller at its default rate. This module runs that flight in RotorPy, in
the calling process, so that a benchmark can print the ratio of its own figure to RotorPy's,
measured in the same run on the same machine.

RotorPy is an optional dependency (the ``l1track[rotorpy]`` extra). It is imported lazily inside
:func:`measure_rotorpy_circle`, which returns ``None`` when it is not installed. This module imports
nothing from l1track, so it loads without numba.

What is run, all of it stock RotorPy 3.0.0 and nothing of l1track:

* vehicle: ``rotorpy.vehicles.multirotor.Multirotor`` with the ``quad_params`` of
  ``rotorpy.vehicles.hummingbird_params`` (the parameter set ``multirotor.py`` itself imports as its
  default) or, on request, ``crazyflie_params``; its default ``cmd_motor_speeds`` control
  abstraction, aerodynamic drag on, and the default integrator: one ``scipy.integrate.solve_ivp``
  call with ``method="RK45"`` per simulator step;
* controller: ``rotorpy.controllers.quadrotor_control.SE3Control`` with its built-in gains;
* trajectory: ``rotorpy.trajectories.circular_traj.ThreeDCircularTraj`` made planar
  (``radius=[r, r, 0]``, all three frequencies ``omega / 2π``), centred on the origin, yaw 0;
* loop: ``rotorpy.environments.Environment`` at ``sim_rate`` Hz (RotorPy's default is 100 Hz) with
  its defaults (empty world, no wind, default IMU and motion-capture models, null estimator, control
  on the true state), run by ``Environment.run(terminate=False)`` with plotting, animation and
  printing off. ``Environment.run`` is ``rotorpy.simulate.simulate`` plus the construction of a
  ``Plotter`` that only unpacks the result (about 0.1 ms), so the timed call is the simulate loop.

The vehicle starts on the circle at its ``t = 0`` point with the circle's velocity, level, with
every rotor at the hover speed ``sqrt(m g / (n k_eta))``, so the position error measures tracking
and not the take-off transient.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as dist_version
from typing import Any

import numpy as np

__all__ = [
    "ROTORPY_VEHICLES",
    "RotorPyMeasurement",
    "main",
    "measure_rotorpy_circle",
]

ROTORPY_VEHICLES: tuple[str, ...] = ("hummingbird", "crazyflie")
"""Stock RotorPy parameter sets accepted here (modules ``rotorpy.vehicles.<name>_params``)."""

_GRAVITY_M_S2 = 9.81  # the value RotorPy's Multirotor and SE3Control use


@dataclass(frozen=True)
class RotorPyMeasurement:
    """Timing and tracking quality of one RotorPy circle flight, repeated.

    Attributes:
        rotorpy_version: Installed RotorPy distribution version, e.g. ``"3.0.0"``.
        vehicle: RotorPy parameter set flown (``"hummingbird"`` or ``"crazyflie"``).
        integrator: How RotorPy advanced the dynamics, e.g. ``"scipy solve_ivp RK45 per step"``.
        sim_rate_hz: Simulator rate: one controller update and one physics step per period.
        omega_rad_s: Angular rate of the reference circle.
        radius_m: Radius of the reference circle.
        duration_s: Requested flight duration (RotorPy's ``t_final``).
        simulated_s: Simulated time actually reached (RotorPy stops at the first step at or past
            ``duration_s``, so this can exceed it by up to one period).
        steps: Physics steps simulated in one flight.
        repeats: Number of timed flights.
        wall_s: Median wall time of the timed call over the repeats.
        wall_s_runs: Wall time of each timed call, in run order.
        steps_per_second: ``steps / wall_s``.
        real_time_factor: ``simulated_s / wall_s`` (simulated vehicle-seconds per wall second).
        position_rmse_m: Root mean square over the flight's samples of the Euclidean distance
            between RotorPy's simulated position and the circle (RotorPy's own ``flat['x']``).
        position_max_error_m: Largest such distance over the flight.
        exit_status: RotorPy's exit status of the last flight (``ExitStatus.TIMEOUT`` value).
    """

    rotorpy_version: str
    vehicle: str
    integrator: str
    sim_rate_hz: float
    omega_rad_s: float
    radius_m: float
    duration_s: float
    simulated_s: float
    steps: int
    repeats: int
    wall_s: float
    wall_s_runs: tuple[float, ...]
    steps_per_second: float
    real_time_factor: float
    position_rmse_m: float
    position_max_error_m: float
    exit_status: str

    def to_dict(self) -> dict[str, Any]:
        """Return the measurement as a JSON-serialisable dictionary.

        Returns:
            A dictionary with one key per attribute; ``wall_s_runs`` becomes a list.
        """
        out = asdict(self)
        out["wall_s_runs"] = list(self.wall_s_runs)
        return out


def _check_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")


def measure_rotorpy_circle(
    *,
    omega_rad_s: float = 2.0,
    radius_m: float = 1.0,
    duration_s: float = 20.0,
    sim_rate_hz: float = 100.0,
    repeats: int = 3,
    vehicle: str = "hummingbird",
) -> RotorPyMeasurement | None:
    """Fly RotorPy's stock SE3 controller around a circle and time RotorPy's simulate loop.

    Each repeat builds a fresh vehicle, controller, trajectory and ``Environment`` (untimed) and
    then times only ``Environment.run`` (RotorPy's simulate loop). Imports and set-up are never
    timed. The first repeat is timed like the others; the median damps a slow first run.

    Args:
        omega_rad_s: Angular rate of the circle, rad/s (its sign sets the direction).
        radius_m: Radius of the circle, m.
        duration_s: Simulated flight duration, s.
        sim_rate_hz: RotorPy's simulator rate, Hz (RotorPy's own default is 100).
        repeats: Number of timed flights; ``wall_s`` is their median.
        vehicle: RotorPy parameter set, one of :data:`ROTORPY_VEHICLES`.

    Returns:
        The measurement, or ``None`` when RotorPy cannot be imported.

    Raises:
        ValueError: If an argument is out of range or ``vehicle`` is unknown.
        RuntimeError: If RotorPy ends a flight early (the vehicle went unstable).
    """
    if not math.isfinite(omega_rad_s):
        raise ValueError(f"omega_rad_s must be finite, got {omega_rad_s!r}")
    _check_positive("radius_m", radius_m)
    _check_positive("duration_s", duration_s)
    _check_positive("sim_rate_hz", sim_rate_hz)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    if vehicle not in ROTORPY_VEHICLES:
        raise ValueError(f"vehicle must be one of {ROTORPY_VEHICLES}, got {vehicle!r}")

    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.simulate import ExitStatus
        from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
        from rotorpy.vehicles.multirotor import Multirotor

        quad_params = importlib.import_module(f"rotorpy.vehicles.{vehicle}_params").quad_params
    except ImportError:
        return None

    try:
        rotorpy_version = dist_version("rotorpy")
    except PackageNotFoundError:  # imported from a source tree, not installed
        import rotorpy

        rotorpy_version = str(getattr(rotorpy, "__version__", "unknown"))

    freq_hz = omega_rad_s / (2.0 * math.pi)
    hover_rad_s = math.sqrt(
        quad_params["mass"] * _GRAVITY_M_S2 / (quad_params["num_rotors"] * quad_params["k_eta"])
    )

    def build_environment() -> Any:
        trajectory = ThreeDCircularTraj(
            center=np.zeros(3),
            radius=np.array([radius_m, radius_m, 0.0]),
            freq=np.full(3, freq_hz),
        )
        start = trajectory.update(0.0)
        initial_state = {
            "x": np.array(start["x"], dtype=float),
            "v": np.array(start["x_dot"], dtype=float),
            "q": np.array([0.0, 0.0, 0.0, 1.0]),  # [i, j, k, w], level
            "w": np.zeros(3),
            "wind": np.zeros(3),  # overwritten by RotorPy's (no-)wind profile
            "rotor_speeds": np.full(quad_params["num_rotors"], hover_rad_s),
        }
        return Environment(
            vehicle=Multirotor(quad_params, initial_state=initial_state),
            controller=SE3Control(quad_params),
            trajectory=trajectory,
            sim_rate=sim_rate_hz,
        )

    walls: list[float] = []
    result: dict[str, Any] = {}
    integrator = ""
    for _ in range(repeats):
        env = build_environment()
        method = env.vehicle.integrator_kwargs.get("method", "RK45")
        integrator = f"scipy solve_ivp {method} per step"
        t0 = time.perf_counter()
        result = env.run(
            t_final=duration_s,
            use_mocap=False,
            terminate=False,
            plot=False,
            animate_bool=False,
            verbose=False,
        )
        walls.append(time.perf_counter() - t0)
        if result["exit"] is not ExitStatus.TIMEOUT:
            raise RuntimeError(f"RotorPy ended the circle flight early: {result['exit'].value}")

    t = np.asarray(result["time"], dtype=float)
    error = np.asarray(result["state"]["x"], dtype=float) - np.asarray(
        result["flat"]["x"], dtype=float
    )
    distance = np.linalg.norm(error, axis=1)
    steps = int(t.size - 1)
    simulated_s = float(t[-1])
    wall_s = float(statistics.median(walls))
    return RotorPyMeasurement(
        rotorpy_version=rotorpy_version,
        vehicle=vehicle,
        integrator=integrator,
        sim_rate_hz=float(sim_rate_hz),
        omega_rad_s=float(omega_rad_s),
        radius_m=float(radius_m),
        duration_s=float(duration_s),
        simulated_s=simulated_s,
        steps=steps,
        repeats=repeats,
        wall_s=wall_s,
        wall_s_runs=tuple(float(w) for w in walls),
        steps_per_second=steps / wall_s,
        real_time_factor=simulated_s / wall_s,
        position_rmse_m=float(np.sqrt(np.mean(distance**2))),
        position_max_error_m=float(np.max(distance)),
        exit_status=str(result["exit"].value),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run one measurement and print it as JSON.

    Invoked as ``python -m l1track.experiments.rotorpy_reference [--rate HZ] ...``.

    Args:
        argv: Command-line arguments; ``None`` reads ``sys.argv``.

    Returns:
        0 on success, 1 when RotorPy is not installed.
    """
    parser = argparse.ArgumentParser(
        description="Time RotorPy's stock SE3 controller on the benchmark circle."
    )
    parser.add_argument("--omega", type=float, default=2.0, help="circle rate, rad/s")
    parser.add_argument("--radius", type=float, default=1.0, help="circle radius, m")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time, s")
    parser.add_argument("--rate", type=float, default=100.0, help="RotorPy sim rate, Hz")
    parser.add_argument("--repeats", type=int, default=3, help="timed flights (median)")
    parser.add_argument("--vehicle", choices=ROTORPY_VEHICLES, default="hummingbird")
    args = parser.parse_args(argv)
    measurement = measure_rotorpy_circle(
        omega_rad_s=args.omega,
        radius_m=args.radius,
        duration_s=args.duration,
        sim_rate_hz=args.rate,
        repeats=args.repeats,
        vehicle=args.vehicle,
    )
    if measurement is None:
        print(json.dumps({"rotorpy": None, "reason": "rotorpy is not installed"}))
        return 1
    print(json.dumps(measurement.to_dict(), indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
