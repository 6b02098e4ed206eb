"""l1track's controller as an object any loop can call: another simulator, a ROS node, an
autopilot's offboard loop, a hardware-in-the-loop rig.

:class:`Controller` runs the same compiled step as the engine
(:mod:`l1track.control.step`), so a flight driven from Python with it is the engine's flight
bit for bit (``tests/test_stepwise.py``). Two rates, as on a real flight computer:

- :meth:`Controller.update` at the controller rate (``config.rates.control_hz``): position law
  (14), (17)-(19), the L1 term (27)-(29) or the drag feed-forward, tilt and thrust limits,
  planned attitude (10) and attitude law (13). Its :class:`Command` carries the desired force,
  the collective thrust (newtons and normalised), the attitude setpoint (quaternion and R) and
  the body-rate setpoint: what an autopilot's attitude/rate interface takes.
- :meth:`Controller.rate_update` at the rate-loop rate (``config.rates.rate_loop_hz``): the
  body-rate PID and the mixer of the controller's *model* vehicle; its command adds the body
  torque, per-rotor thrusts and rotor speeds (PX4 rotor order), for a simulator that takes
  motor commands. Skip it when the vehicle's own autopilot closes the rate loop.

Frames and units are those of ``docs/conventions.md``: world z up, body FLU, quaternion
scalar-last ``(x, y, z, w)``, SI.

Refusals and fallback (``docs/controller.md``): a call off the controller's period, or a
quaternion that is not unit-norm, raises :class:`~l1track.validation.ConfigError`. A
non-finite measurement or reference leaves the state untouched and returns a command with
status ``HOLD_LAST`` (the last command computed from finite inputs) for up to ``hold_s``,
then ``LEVEL_HOVER`` (level attitude at the model's hover thrust, zero rate setpoint).

Example:
    >>> import numpy as np
    >>> from l1track.control.config import ControllerConfig, ControllerKind
    >>> from l1track.control.stepwise import Controller, Measurement
    >>> from l1track.trajectories.library import Hover
    >>> from l1track.vehicle.params import default_vehicle
    >>> ctrl = Controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), default_vehicle())
    >>> at_rest = Measurement(position_w=[0.0, 0.0, 1.0], velocity_w=[0.0, 0.0, 0.0])
    >>> ctrl.reset(at_rest)
    >>> cmd = ctrl.update(0.0, at_rest, Hover())
    >>> round(cmd.thrust_n, 3), cmd.status.value
    (9.81, 'ok')
    >>> cmd = ctrl.rate_update(np.zeros(3))
    >>> cmd.rotor_thrust_n.round(4).tolist()
    [2.4525, 2.4525, 2.4525, 2.4525]
"""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from l1track.control import step as st
from l1track.control.config import ControllerConfig
from l1track.control.resolve import ResolvedController, resolve_controller
from l1track.math.so3 import rot_to_quat
from l1track.trajectories import kernels as tk
from l1track.trajectories.library import Reference
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = [
    "Command",
    "CommandStatus",
    "Controller",
    "ControllerState",
    "Measurement",
    "reference_row",
]


def _vec(name: str, value: ArrayLike, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ConfigError(FieldProblem(name, value, f"must be {n} numbers"))
    return arr


@dataclass(frozen=True, init=False)
class Measurement:
    """What the controller is given at a tick (world z up, body FLU, SI).

    Attributes:
        vector: the packed measurement (:data:`l1track.control.step.MEASUREMENT`).
    """

    vector: np.ndarray = field(repr=False)

    def __init__(
        self,
        *,
        position_w: ArrayLike,
        velocity_w: ArrayLike,
        quat_wb: ArrayLike = (0.0, 0.0, 0.0, 1.0),
        omega_b: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        """Pack position [m], velocity [m/s], quaternion (x, y, z, w) and body rate [rad/s]."""
        v = np.empty(st.Y_SIZE)
        v[st.Y_POS : st.Y_POS + 3] = _vec("measurement.position_w", position_w, 3)
        v[st.Y_VEL : st.Y_VEL + 3] = _vec("measurement.velocity_w", velocity_w, 3)
        v[st.Y_QUAT : st.Y_QUAT_END] = _vec("measurement.quat_wb", quat_wb, 4)
        v[st.Y_OMEGA : st.Y_OMEGA_END] = _vec("measurement.omega_b", omega_b, 3)
        object.__setattr__(self, "vector", v)

    @classmethod
    def from_vector(cls, vector: ArrayLike) -> Measurement:
        """A measurement from a packed vector (no copy checks beyond the size)."""
        v = np.asarray(vector, dtype=float)
        if v.shape != (st.Y_SIZE,):
            raise ConfigError(FieldProblem("measurement", v.shape, f"must be ({st.Y_SIZE},)"))
        obj = cls.__new__(cls)
        object.__setattr__(obj, "vector", v)
        return obj

    @property
    def position_w(self) -> np.ndarray:
        """Position [m] (3)."""
        return self.vector[st.Y_POS : st.Y_POS + 3]

    @property
    def velocity_w(self) -> np.ndarray:
        """Velocity [m/s] (3)."""
        return self.vector[st.Y_VEL : st.Y_VEL + 3]

    @property
    def quat_wb(self) -> np.ndarray:
        """Attitude quaternion (x, y, z, w) (4)."""
        return self.vector[st.Y_QUAT : st.Y_QUAT_END]

    @property
    def omega_b(self) -> np.ndarray:
        """Body rate [rad/s] (3)."""
        return self.vector[st.Y_OMEGA : st.Y_OMEGA_END]


class CommandStatus(enum.Enum):
    """Where a command came from."""

    OK = "ok"  # computed from this call's inputs
    HOLD_LAST = "hold_last"  # inputs not finite: the last good command, held
    LEVEL_HOVER = "level_hover"  # inputs not finite for longer than hold_s: level, hover thrust


@dataclass(frozen=True)
class Command:
    """Every layer of the controller's output at one call.

    ``state`` is the controller-state vector after the call (a copy); the properties read it.
    The rate-loop layers (``torque_b``, ``rotor_thrust_n``, ``rotor_speed_rad_s``) are those of
    the last :meth:`Controller.rate_update` (at reset: hover).
    """

    t_s: float
    status: CommandStatus
    state: np.ndarray = field(repr=False)
    thrust_max_n: float = field(repr=False)

    @property
    def force_des_w(self) -> np.ndarray:
        """Desired force f_d after the tilt and thrust limits [N] (world)."""
        return self.state[st.S_FD : st.S_FD_END]

    @property
    def thrust_n(self) -> float:
        """Collective thrust command T_c [N]."""
        return float(self.state[st.S_TC])

    @property
    def thrust_normalised(self) -> float:
        """T_c over the model's maximum collective thrust, in [0, 1].

        This is *not* PX4's normalised thrust, which maps through the motors' thrust curve and
        the hover throttle: the offboard interface converts (``docs/offboard.md``).
        """
        return min(max(self.thrust_n / self.thrust_max_n, 0.0), 1.0)

    @property
    def R_wb_sp(self) -> np.ndarray:
        """Attitude setpoint R_p of (10) (3, 3), body to world."""
        return self.state[st.S_RSP : st.S_RSP_END].reshape(3, 3)

    @property
    def quat_wb_sp(self) -> np.ndarray:
        """Attitude setpoint as a quaternion (x, y, z, w), w >= 0."""
        return rot_to_quat(np.ascontiguousarray(self.R_wb_sp))

    @property
    def omega_sp_b(self) -> np.ndarray:
        """Body-rate setpoint omega_c of (13) [rad/s]."""
        return self.state[st.S_WC : st.S_WC_END]

    @property
    def torque_b(self) -> np.ndarray:
        """Rate-loop torque command [N m] (body)."""
        return self.state[st.S_TAU : st.S_TAU_END]

    @property
    def rotor_thrust_n(self) -> np.ndarray:
        """Per-rotor thrust commands [N], PX4 order (``docs/conventions.md``)."""
        return self.state[st.S_TROT : st.S_TROT_END]

    @property
    def rotor_speed_rad_s(self) -> np.ndarray:
        """Per-rotor speed commands [rad/s], PX4 order."""
        return self.state[st.S_WCMD : st.S_WCMD_END]

    @property
    def limited(self) -> bool:
        """A tilt or collective-thrust limit acted at the last controller tick."""
        return bool(self.state[st.S_LIMITED] > 0.5)

    @property
    def fallback(self) -> bool:
        """The degenerate-thrust fallback (level, minimum thrust) acted at the last tick."""
        return bool(self.state[st.S_FALLBACK] > 0.5)


@dataclass(frozen=True)
class ControllerState:
    """A copyable snapshot of everything the controller remembers.

    Attributes:
        vector: the controller-state vector (:data:`l1track.control.step.CONTROLLER_STATE`).
        t_last_s: time of the last :meth:`Controller.update` (None before the first).
        t_good_s: time of the last update with finite inputs (None before the first).
    """

    vector: np.ndarray = field(repr=False)
    t_last_s: float | None = None
    t_good_s: float | None = None

    def fields(self) -> dict[str, float | np.ndarray]:
        """Field name -> value: integrator, predictor, theta-hat, filter, rate loop, commands."""
        return st.CONTROLLER_STATE.unpack(self.vector)

    @property
    def theta_hat(self) -> np.ndarray:
        """theta-hat [c0 (N, 3), c_l (N s/m), c_q (N s^2/m^2)]."""
        return self.vector[st.S_THETA : st.S_THETA_END].copy()

    def save(self, path: str | Path) -> Path:
        """Write the snapshot as JSON (named fields)."""
        path = Path(path)
        data = {
            "t_last_s": self.t_last_s,
            "t_good_s": self.t_good_s,
            "fields": {
                k: (v if isinstance(v, float) else v.tolist()) for k, v in self.fields().items()
            },
        }
        path.write_text(json.dumps(data, indent=1))
        return path

    @classmethod
    def load(cls, path: str | Path) -> ControllerState:
        """Read a snapshot written by :meth:`save`."""
        data = json.loads(Path(path).read_text())
        fields = data.get("fields") if isinstance(data, dict) else None
        if not isinstance(fields, dict):
            raise ConfigError(FieldProblem(str(path), "", "is not a controller-state file"))
        try:
            vec = st.CONTROLLER_STATE.pack(fields)
        except (KeyError, ValueError, TypeError) as err:
            raise ConfigError(FieldProblem(str(path), "fields", str(err))) from None
        return cls(vector=vec, t_last_s=data.get("t_last_s"), t_good_s=data.get("t_good_s"))


def reference_row(reference: Any, t: float, out: np.ndarray | None = None) -> np.ndarray:
    """The reference row (``trajectories.kernels.REF_*``) of a reference at time ``t``.

    ``reference`` is a :class:`~l1track.trajectories.library.Reference` (scalar time), a
    trajectory (anything with ``sample(t)``; Circle, Eight and Hover evaluate through the
    engine's compiled code) or a row of ``REF_SIZE`` numbers.
    """
    row = np.empty(tk.REF_SIZE) if out is None else out
    kp = getattr(reference, "kernel_params", None)
    if kp is not None:
        tk.eval_reference(kp(), _EMPTY_TABLE, 0, float(t), row)
        return row
    if not isinstance(reference, Reference) and hasattr(reference, "sample"):
        reference = reference.sample(float(t))
    if isinstance(reference, Reference):
        row[tk.REF_POS : tk.REF_POS + 3] = reference.position
        row[tk.REF_VEL : tk.REF_VEL + 3] = reference.velocity
        row[tk.REF_ACC : tk.REF_ACC + 3] = reference.acceleration
        row[tk.REF_JERK : tk.REF_JERK + 3] = reference.jerk
        row[tk.REF_SNAP : tk.REF_SNAP + 3] = reference.snap
        row[tk.REF_HEADING] = float(np.asarray(reference.heading))
        return row
    arr = np.asarray(reference, dtype=float)
    if arr.shape != (tk.REF_SIZE,):
        raise ConfigError(
            FieldProblem(
                "reference",
                type(reference).__name__,
                f"must be a Reference, a trajectory with sample(t) or {tk.REF_SIZE} numbers",
            )
        )
    row[:] = arr
    return row


_EMPTY_TABLE = np.zeros((0, tk.REF_SIZE))


class Controller:
    """The stepwise controller: explicit state, one compiled step, two rates.

    Args:
        config: gains, limits, rates and kind (Baseline, Compensative or Adaptive).
        model: the controller's model of the vehicle (mass, inertia, rotor limits and layout);
            it may differ from the vehicle actually flown.
        hold_s: how long a non-finite input holds the last command before the level-hover
            fallback [s].
        period_tolerance: accepted deviation of the time between updates from the period,
            as a fraction of the period.
    """

    def __init__(
        self,
        config: ControllerConfig,
        model: Vehicle,
        *,
        hold_s: float = 0.1,
        period_tolerance: float = 0.01,
    ) -> None:
        if not isinstance(config, ControllerConfig):
            raise ConfigError(
                FieldProblem("config", type(config).__name__, "must be a ControllerConfig")
            )
        if not isinstance(model, Vehicle):
            raise ConfigError(FieldProblem("model", type(model).__name__, "must be a Vehicle"))
        if not (math.isfinite(hold_s) and hold_s >= 0.0):
            raise ConfigError(FieldProblem("hold_s", hold_s, "must be a finite number >= 0"))
        if not (0.0 < period_tolerance < 0.5):
            raise ConfigError(
                FieldProblem("period_tolerance", period_tolerance, "must be in (0, 0.5)")
            )
        self.resolved: ResolvedController = resolve_controller(config, model)
        self.config = config
        self.model = model
        self.hold_s = float(hold_s)
        self.period_tolerance = float(period_tolerance)
        self._cp = self.resolved.vector()
        self._decoupled = bool(st.l1_decoupled(self._cp))
        self._work = np.empty(st.W_SIZE)
        self._mats = np.empty(st.MATS_SHAPE)
        self._ref = np.empty(tk.REF_SIZE)
        self._tmax = self.resolved.thrust_max_n
        self._cs = np.zeros(st.CS_SIZE)
        self._good = self._cs.copy()
        self._t_last: float | None = None
        self._t_good: float | None = None
        self._ref_obj: Any = None
        self._ref_tp: Any = None
        self.reset()

    @property
    def period_s(self) -> float:
        """Controller period Ts [s] (:meth:`update` is called at this period)."""
        return self.resolved.period_s

    @property
    def rate_period_s(self) -> float:
        """Rate-loop period [s] (:meth:`rate_update` is called at this period)."""
        return self.resolved.rate_period_s

    @property
    def parameters(self) -> np.ndarray:
        """The controller parameter vector (a copy; ``CONTROLLER.describe`` prints it)."""
        return self._cp.copy()

    def reset(self, measurement: Measurement | None = None) -> None:
        """Controller at rest: hover thrust, predictor at the measured state, rotors at hover."""
        pos = np.zeros(3) if measurement is None else measurement.position_w
        vel = np.zeros(3) if measurement is None else measurement.velocity_w
        m = self.resolved.model_mass_kg
        rotors = self.model.rotors
        # hover speed of the model's rotors for the controller's mass (the expression of
        # Vehicle.hover_speed_rad_s: the same float when the masses agree)
        w_h = min(
            math.sqrt(self.resolved.weight_n / (4.0 * rotors.thrust_coeff_n_per_rad2_s2)),
            rotors.speed_max_rad_s,
        )
        self._cs = st.initial_controller_state(m, pos, vel, w_h)
        self._good = self._cs.copy()
        self._t_last = None
        self._t_good = None

    @property
    def state(self) -> ControllerState:
        """A snapshot of the controller state (copy)."""
        return ControllerState(vector=self._cs.copy(), t_last_s=self._t_last, t_good_s=self._t_good)

    def restore(self, state: ControllerState) -> None:
        """Continue from a snapshot taken with :attr:`state` (or loaded from a file)."""
        vec = np.asarray(state.vector, dtype=float)
        if vec.shape != (st.CS_SIZE,) or not np.isfinite(vec).all():
            raise ConfigError(
                FieldProblem("state.vector", vec.shape, f"must be {st.CS_SIZE} finite numbers")
            )
        self._cs = vec.copy()
        self._good = vec.copy()
        self._t_last = state.t_last_s
        self._t_good = state.t_good_s

    def _command(self, t: float, status: CommandStatus, vec: np.ndarray) -> Command:
        return Command(t_s=t, status=status, state=vec.copy(), thrust_max_n=self._tmax)

    def update(self, t: float, measurement: Measurement, reference: Any) -> Command:
        """One controller tick at time ``t`` [s]: returns the :class:`Command`.

        Args:
            t: time [s]; consecutive calls must be one period apart (within the tolerance).
            measurement: the measured state.
            reference: a trajectory (``sample(t)``), a ``Reference`` or a reference row.

        Raises:
            ConfigError: off-period call, or a quaternion that is not a rotation.
        """
        t = float(t)
        if self._t_last is not None:
            Ts = self.resolved.period_s
            if abs((t - self._t_last) - Ts) > self.period_tolerance * Ts:
                raise ConfigError(
                    FieldProblem(
                        "t",
                        t,
                        f"must be {self._t_last + Ts:.6g} s: one controller period "
                        f"({Ts:g} s) after the last update at {self._t_last:.6g} s",
                    )
                )
        if reference is self._ref_obj:  # the same compiled trajectory as last time
            tk.eval_reference(self._ref_tp, _EMPTY_TABLE, 0, t, self._ref)
            ref = self._ref
        else:
            ref = reference_row(reference, t, self._ref)
            kp = getattr(reference, "kernel_params", None)
            self._ref_obj, self._ref_tp = (reference, kp()) if kp is not None else (None, None)
        code = st.controller_update(
            self._cp, self._cs, measurement.vector, ref, self._work, self._mats, self._decoupled
        )
        if code == st.UPDATE_NOT_ROTATION:
            q = measurement.quat_wb
            raise ConfigError(
                FieldProblem(
                    "measurement.quat_wb",
                    q.tolist(),
                    f"must be a unit quaternion (norm {np.linalg.norm(q):.6g}, tolerance 1e-3)",
                )
            )
        self._t_last = t
        if code == st.UPDATE_NON_FINITE:
            return self._fallback(t)
        self._t_good = t
        self._good[:] = self._cs
        return self._command(t, CommandStatus.OK, self._cs)

    def _fallback(self, t: float) -> Command:
        if self._t_good is not None and t - self._t_good <= self.hold_s:
            return self._command(t, CommandStatus.HOLD_LAST, self._good)
        level = self._good.copy()
        level[st.S_RSP : st.S_RSP_END] = np.eye(3).ravel()
        level[st.S_WC : st.S_WC_END] = 0.0
        level[st.S_TC] = self.resolved.weight_n
        level[st.S_FD : st.S_FD_END] = (0.0, 0.0, self.resolved.weight_n)
        self._cs[st.S_WC : st.S_WC_END] = 0.0
        self._cs[st.S_TC] = self.resolved.weight_n
        return self._command(t, CommandStatus.LEVEL_HOVER, level)

    def rate_update(self, omega_b: ArrayLike) -> Command:
        """One rate-loop tick on the measured body rate [rad/s]: torque and rotor commands.

        A non-finite rate holds the last rotor commands (status ``HOLD_LAST``).
        """
        om = np.asarray(omega_b, dtype=float)
        if om.shape != (3,):
            raise ConfigError(FieldProblem("omega_b", omega_b, "must be 3 numbers [rad/s]"))
        t = -1.0 if self._t_last is None else self._t_last
        if not np.isfinite(om).all():
            return self._command(t, CommandStatus.HOLD_LAST, self._cs)
        st.controller_rate_update(self._cp, self._cs, om)
        return self._command(t, CommandStatus.OK, self._cs)

    def attitude_update(
        self,
        measurement: Measurement,
        R_wb_sp: ArrayLike,
        thrust_n: float,
        omega_ff_b: ArrayLike = (0.0, 0.0, 0.0),
    ) -> Command:
        """Attitude law (13) on an external attitude + thrust setpoint (an autopilot's inner loop).

        Leaves the position law and the L1 state untouched; :meth:`rate_update` then turns the
        rate setpoint into rotor commands.
        """
        R = np.ascontiguousarray(np.asarray(R_wb_sp, dtype=float))
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
            raise ConfigError(FieldProblem("R_wb_sp", R.tolist(), "must be a rotation matrix"))
        st.attitude_setpoint_update(
            self._cp,
            self._cs,
            measurement.vector,
            R,
            float(thrust_n),
            _vec("omega_ff_b", omega_ff_b, 3),
        )
        return self._command(
            -1.0 if self._t_last is None else self._t_last, CommandStatus.OK, self._cs
        )
