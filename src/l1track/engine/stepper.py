"""l1track's plant stepped from Python, for loops written outside the engine.

:class:`Plant` is the engine's plant (model (1)-(4), rotors, RK4, the disturbance schedule)
and its measurement (motion-capture noise drawn from the same per-flight generator as the
engine) one physics step at a time. Driving it with
:class:`l1track.control.stepwise.Controller` reproduces :func:`l1track.engine.simulate.simulate`
bit for bit (``tests/test_stepwise.py``); replace it by your own simulator or vehicle to take
the controller elsewhere.

Example:
    >>> from l1track.control.config import ControllerConfig, ControllerKind
    >>> from l1track.control.stepwise import Controller
    >>> from l1track.engine.stepper import Plant
    >>> from l1track.trajectories.library import Circle
    >>> from l1track.vehicle.params import default_vehicle
    >>> traj, veh = Circle(omega_rad_s=1.0), default_vehicle()
    >>> cfg = ControllerConfig(kind=ControllerKind.ADAPTIVE)
    >>> plant = Plant(veh, cfg.rates, start=traj.sample(0.0))
    >>> ctrl = Controller(cfg, veh)
    >>> ctrl.reset(plant.measure())
    >>> for k in range(plant.steps(2.0)):
    ...     if plant.is_control_step(k):
    ...         cmd = ctrl.update(plant.t, plant.measure(), traj)
    ...     if plant.is_rate_step(k):
    ...         cmd = ctrl.rate_update(plant.true_state().omega_b)
    ...     plant.step(cmd.rotor_speed_rad_s)
    >>> bool(abs(plant.true_state().position_w[2] - 1.0) < 0.01)
    True
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from l1track.control.config import Rates
from l1track.control.stepwise import Measurement
from l1track.dynamics import plant as pl
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.options import Noise
from l1track.engine.pack import vehicle_vector
from l1track.trajectories.library import Reference
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = ["Plant"]


@njit(cache=True)
def _seed(seed: int) -> None:
    np.random.seed(seed)  # noqa: NPY002  (the engine's per-flight generator, see kernel)


@njit(cache=True)
def _draw(out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = np.random.standard_normal()  # noqa: NPY002


@njit(cache=True, error_model="numpy")
def _step(
    x: np.ndarray,
    w_cmd: np.ndarray,
    vp: np.ndarray,
    t: float,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    env: np.ndarray,
    dt: float,
    work: np.ndarray,
) -> None:
    pl.environment_at(t, sched_t, sched_v, env)
    pl.rk4_step(x, w_cmd, vp, env, dt, work)


class Plant:
    """The engine's plant and measurement, one physics step at a time.

    Args:
        vehicle: the vehicle flown.
        rates: loop rates (the physics step and which steps are control / rate-loop steps).
        start: initial position and velocity (level, rotors at hover) from a reference sample,
            or None for hover at the origin.
        disturbances: wind, lambda, wrench, motor faults (default none).
        noise: motion-capture noise on the measured position and velocity (no latency).
        seed: noise seed (the engine's generator, so ``simulate(seed=...)`` draws the same).
    """

    def __init__(
        self,
        vehicle: Vehicle,
        rates: Rates,
        *,
        start: Reference | None = None,
        disturbances: Disturbances | None = None,
        noise: Noise | None = None,
        seed: int = 0,
    ) -> None:
        noise = noise if noise is not None else Noise()
        if noise.latency_s > 0.0:
            raise ConfigError(
                FieldProblem("noise.latency_s", noise.latency_s, "must be 0 in the stepper")
            )
        disturbances = disturbances if disturbances is not None else Disturbances()
        self.vehicle = vehicle
        self.rates = rates
        self.noise = noise
        self.dt = 1.0 / rates.physics_hz
        self._n_ctrl = rates.steps_per_control
        self._n_rate = rates.steps_per_rate_loop
        self._vp = vehicle_vector(vehicle)
        sched_t, sched_v = disturbances.table()
        sched_v = sched_v.copy()
        sched_v[:, pl.E_LAMBDA] *= vehicle.control_effectiveness
        self._sched_t = sched_t
        self._sched_v = sched_v
        self._env = np.empty(pl.E_SIZE)
        self._work = np.empty((5, pl.X_SIZE))
        self._noise = np.zeros(6)
        self._meas = np.empty(13)
        x = np.zeros(pl.X_SIZE)
        if start is not None:
            x[pl.X_POS : pl.X_POS + 3] = start.position
            x[pl.X_VEL : pl.X_VEL + 3] = start.velocity
            psi = float(np.asarray(start.heading))
        else:
            psi = 0.0
        x[pl.X_QUAT + 2] = math.sin(0.5 * psi)
        x[pl.X_QUAT + 3] = math.cos(0.5 * psi)
        lam = float(sched_v[0, pl.E_LAMBDA])
        w_h = min(
            vehicle.hover_speed_rad_s / math.sqrt(max(lam, 1e-6)), vehicle.rotors.speed_max_rad_s
        )
        x[pl.X_ROTOR : pl.X_ROTOR + 4] = w_h
        self.x = x
        self.k = 0
        _seed(int(seed))

    @property
    def t(self) -> float:
        """Simulated time [s] (step index times the physics step, as the engine counts)."""
        return self.k * self.dt

    def steps(self, duration_s: float) -> int:
        """Physics steps in ``duration_s`` (rounded as the engine rounds)."""
        return round(duration_s * self.rates.physics_hz)

    def is_control_step(self, k: int) -> bool:
        """True when step ``k`` is a controller tick."""
        return k % self._n_ctrl == 0

    def is_rate_step(self, k: int) -> bool:
        """True when step ``k`` is a rate-loop tick."""
        return k % self._n_rate == 0

    def true_state(self) -> Measurement:
        """The true state as a :class:`Measurement` (a copy)."""
        x = self.x
        return Measurement(
            position_w=x[pl.X_POS : pl.X_POS + 3],
            velocity_w=x[pl.X_VEL : pl.X_VEL + 3],
            quat_wb=x[pl.X_QUAT : pl.X_QUAT + 4],
            omega_b=x[pl.X_OMEGA : pl.X_OMEGA + 3],
        )

    def measure(self) -> Measurement:
        """The measurement at a controller tick: noisy position and velocity, true attitude.

        Draws the noise (when there is any) as the engine does at a tick: call it once per
        controller tick to keep the realisation the engine's.
        """
        n = self.noise
        if n.position_std_m != 0.0 or n.velocity_std_m_s != 0.0:
            _draw(self._noise)
        x = self.x
        m = self._meas
        for i in range(3):
            m[i] = x[pl.X_POS + i] + n.position_std_m * self._noise[i]
            m[3 + i] = x[pl.X_VEL + i] + n.velocity_std_m_s * self._noise[3 + i]
        m[6:10] = x[pl.X_QUAT : pl.X_QUAT + 4]
        m[10:13] = x[pl.X_OMEGA : pl.X_OMEGA + 3]
        return Measurement.from_vector(m.copy())

    def step(self, rotor_speed_cmd_rad_s: ArrayLike) -> None:
        """Advance one physics step with the rotor speed commands [rad/s] held."""
        w = np.asarray(rotor_speed_cmd_rad_s, dtype=float)
        if w.shape != (4,):
            raise ConfigError(FieldProblem("rotor_speed_cmd_rad_s", w.shape, "must be 4 numbers"))
        _step(
            self.x,
            w,
            self._vp,
            self.t,
            self._sched_t,
            self._sched_v,
            self._env,
            self.dt,
            self._work,
        )
        self.k += 1

    def __repr__(self) -> str:
        return f"Plant({self.vehicle.name}, t={self.t:.3f} s)"
