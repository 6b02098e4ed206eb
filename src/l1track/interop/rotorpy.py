"""l1track's controllers in RotorPy 3.0's simulator, and RotorPy's vehicles and trajectories here.

RotorPy (the optional extra ``l1track[rotorpy]``) is imported lazily: this module loads without
it, and only the functions that build RotorPy objects need it.

- :class:`L1TrackControl` has RotorPy's controller interface ``update(t, state, flat_output) ->
  dict`` and runs l1track's Baseline, Compensative or Adaptive controller through the stepwise
  :class:`~l1track.control.stepwise.Controller`. Supported control abstractions
  (:data:`SUPPORTED_ABSTRACTIONS`): ``cmd_motor_speeds`` and ``cmd_motor_thrusts`` (l1track's rate
  loop and mixer), ``cmd_ctbm`` (attitude law (13) and rate loop; RotorPy allocates),
  ``cmd_ctbr`` (body-rate setpoint of (13); RotorPy's rate loop), ``cmd_ctatt`` (attitude
  setpoint (10); RotorPy's attitude loop) and ``cmd_acc`` (desired force over the model mass).
  ``cmd_vel`` is refused: l1track has no velocity-command law.
- The rate problem: RotorPy calls ``update`` once per simulator step (``sim_rate`` Hz). The
  position/L1 tick runs every ``sim_rate / control_hz`` calls and the rate loop every
  ``sim_rate / rate_loop_hz`` calls; a ``sim_rate`` that is not a whole multiple of both is
  refused with a :class:`~l1track.validation.ConfigError` naming it.
- Conversions live in one place: :func:`measurement_from_state` (both scalar-last quaternions,
  both world z-up / body FLU, so only normalisation), :func:`rotor_permutation` (RotorPy's rotor
  numbering from its ``rotor_pos``/``rotor_directions`` to PX4 order) and
  :func:`reference_row_from_flat` (RotorPy's flat outputs to l1track's reference row).
- :func:`vehicle_from_quad_params` / :func:`quad_params_from_vehicle`: RotorPy's ``quad_params``
  dict and l1track's :class:`~l1track.vehicle.params.Vehicle` where the models overlap.
- :class:`RotorPyTrajectory` makes any RotorPy trajectory (``update(t) -> flat_output``) an
  l1track trajectory (``sample(t)``); :class:`FlatOutputTrajectory` goes the other way.
- :func:`fly_rotorpy` flies one flight in RotorPy's ``Multirotor`` (aerodynamics on) and returns
  the summary keys of ``l1track fly``.

Example:
    >>> import numpy as np
    >>> from l1track.interop.rotorpy import rotor_permutation
    >>> d = 0.17 * np.sqrt(0.5)
    >>> qp = {"rotor_pos": {"r1": np.array([d, d, 0.0]), "r2": np.array([d, -d, 0.0]),
    ...       "r3": np.array([-d, -d, 0.0]), "r4": np.array([-d, d, 0.0])},
    ...       "rotor_directions": np.array([1, -1, 1, -1])}
    >>> rotor_permutation(qp).tolist()  # RotorPy rotor i is PX4 motor perm[i] + 1
    [2, 0, 3, 1]
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from l1track.control import step as st
from l1track.control.config import ControllerConfig
from l1track.control.stepwise import Command, Controller, Measurement
from l1track.trajectories import kernels as tk
from l1track.trajectories.library import Reference
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.geometry import rotor_layout
from l1track.vehicle.params import Aerodynamics, Rotors, Vehicle

__all__ = [
    "ROTORPY_VEHICLES",
    "SUPPORTED_ABSTRACTIONS",
    "FlatOutputTrajectory",
    "L1TrackControl",
    "RotorPyTrajectory",
    "fly_rotorpy",
    "load_quad_params",
    "make_wind",
    "measurement_from_state",
    "quad_params_from_vehicle",
    "reference_row_from_flat",
    "rotor_permutation",
    "vehicle_from_quad_params",
]

ROTORPY_VEHICLES: tuple[str, ...] = ("hummingbird", "crazyflie")
SUPPORTED_ABSTRACTIONS: tuple[str, ...] = (
    "cmd_motor_speeds",
    "cmd_motor_thrusts",
    "cmd_ctbm",
    "cmd_ctbr",
    "cmd_ctatt",
    "cmd_acc",
)
WIND_MODELS: tuple[str, ...] = ("none", "constant", "sinusoid", "ladder")


def _require_rotorpy() -> Any:
    try:
        return importlib.import_module("rotorpy")
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise ConfigError(
            FieldProblem(
                "rotorpy", "not installed", "install the extra: pip install l1track[rotorpy]"
            )
        ) from None


def load_quad_params(name: str) -> dict[str, Any]:
    """RotorPy's stock ``quad_params`` (``rotorpy.vehicles.<name>_params``), a copy."""
    if name not in ROTORPY_VEHICLES:
        raise ConfigError(FieldProblem("vehicle", name, f"must be one of {list(ROTORPY_VEHICLES)}"))
    _require_rotorpy()
    mod = importlib.import_module(f"rotorpy.vehicles.{name}_params")
    qp = dict(mod.quad_params)
    qp["rotor_pos"] = {k: np.array(v, dtype=float) for k, v in qp["rotor_pos"].items()}
    return qp


# --------------------------------------------------------------------------- conversions
def rotor_permutation(quad_params: Mapping[str, Any]) -> np.ndarray:
    """RotorPy rotor index -> PX4 rotor index (0-based), from the geometry and spin directions.

    RotorPy's reaction torque is ``+rotor_directions[i] k_m w_i^2`` about z_b; l1track's is
    ``-spin_i k_m T_i`` (spin +1 = CCW), so a RotorPy direction d is l1track spin -d. Each RotorPy
    rotor is matched to the PX4 rotor in the same quadrant with that spin.

    Raises:
        ConfigError: not a quad-X whose rotors match PX4's layout one to one.
    """
    pos = [np.asarray(v, dtype=float) for v in quad_params["rotor_pos"].values()]
    dirs = np.asarray(quad_params["rotor_directions"], dtype=float)
    x, y, spin = rotor_layout(1.0)
    perm = []
    for r, d in zip(pos, dirs, strict=True):
        hits = [
            j
            for j in range(4)
            if np.sign(r[0]) == np.sign(x[j]) and np.sign(r[1]) == np.sign(y[j]) and -d == spin[j]
        ]
        if len(hits) != 1:
            raise ConfigError(
                FieldProblem(
                    "quad_params.rotor_pos",
                    [v.tolist() for v in pos],
                    "must be a quad-X whose rotors and spins match PX4's layout",
                )
            )
        perm.append(hits[0])
    if len(perm) != 4 or sorted(perm) != [0, 1, 2, 3]:
        raise ConfigError(
            FieldProblem("quad_params.rotor_directions", dirs.tolist(), "must match PX4 quad-X")
        )
    return np.array(perm, dtype=int)


def to_rotorpy_order(px4: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """A per-rotor vector in PX4 order re-ordered as RotorPy's rotors."""
    return np.asarray(px4, dtype=float)[perm].copy()


def to_px4_order(rotorpy: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """A per-rotor vector in RotorPy's order re-ordered as PX4's."""
    out = np.empty(4)
    out[perm] = np.asarray(rotorpy, dtype=float)
    return out


def measurement_from_state(state: Mapping[str, Any]) -> Measurement:
    """RotorPy state (true or ``use_mocap``) -> l1track :class:`Measurement`.

    Both use world z-up, body FLU, scalar-last quaternions and body rates: the quaternion is
    only renormalised (motion-capture noise keeps it unit to rounding).
    """
    q = np.asarray(state["q"], dtype=float)
    n = float(np.linalg.norm(q))
    return Measurement(
        position_w=np.asarray(state["x"], dtype=float),
        velocity_w=np.asarray(state["v"], dtype=float),
        quat_wb=q / n if n > 0.0 else q,
        omega_b=np.asarray(state["w"], dtype=float),
    )


def reference_row_from_flat(flat: Mapping[str, Any], out: np.ndarray | None = None) -> np.ndarray:
    """RotorPy flat output (x, x_dot, ..., x_ddddot, yaw) -> l1track reference row.

    ``yaw_dot`` has no place in the row: l1track's attitude law plans the heading rate from the
    heading itself.
    """
    row = np.empty(tk.REF_SIZE) if out is None else out
    row[tk.REF_POS : tk.REF_POS + 3] = flat["x"]
    row[tk.REF_VEL : tk.REF_VEL + 3] = flat.get("x_dot", 0.0)
    row[tk.REF_ACC : tk.REF_ACC + 3] = flat.get("x_ddot", 0.0)
    row[tk.REF_JERK : tk.REF_JERK + 3] = flat.get("x_dddot", 0.0)
    row[tk.REF_SNAP : tk.REF_SNAP + 3] = flat.get("x_ddddot", 0.0)
    row[tk.REF_HEADING] = float(flat.get("yaw", 0.0))
    return row


def vehicle_from_quad_params(
    quad_params: Mapping[str, Any],
    name: str = "rotorpy",
    *,
    hub_damping: bool = False,
    hub_aero: bool = False,
) -> Vehicle:
    """RotorPy ``quad_params`` -> l1track :class:`Vehicle`, where the models overlap.

    Rotor drag ``-k_d w_i v_b`` (horizontal) and ``-k_z w_i v_z`` per rotor become A = diag(4 k_d
    w_h, 4 k_d w_h, 4 k_z w_h) scaling with rotor speed; parasitic ``c_D |v| v`` becomes the
    isotropic ``c_q = c_Dx``. Not carried over (l1track's plant lacks them): the hub-airspeed part
    of rotor drag (omega x r, an angular damping), translational lift ``k_h``, flapping ``k_flap``,
    the anisotropic ``c_Dz``, products of inertia.

    ``hub_damping=True`` adds the angular damping that part gives at hover rotor speed: a body
    rate moves each hub at omega x r, and the rotor drag of that airspeed is a moment
    ``D = w_h diag(k_z sum y_i^2, k_z sum x_i^2, k_d sum (x_i^2 + y_i^2))`` [N m s] (about
    6.3e-3 and 6.5e-3 for the Hummingbird), as l1track's constant ``angular_damping_n_m_s``.

    ``hub_aero=True`` maps RotorPy's aerodynamics term by term onto l1track's per-hub model
    instead (it is exact, so it replaces A, c_q and ``hub_damping``, which it refuses with
    it): ``hub_drag_n_s2_per_rad_m = (k_d, k_d, k_z)``, ``translational_lift_n_s2_per_m2 =
    k_h``, ``flapping_moment_n_m_s2_per_rad_m = k_flap``, ``parasitic_drag_body_n_s2_per_m2 =
    (c_Dx, c_Dy, c_Dz)``. Then l1track's body wrench equals RotorPy's
    ``compute_body_wrench`` (aero on) for any state [test_plant_hub_aero]. Still not carried
    over: products of inertia, rotor positions off the body xy plane, RotorPy's ground model.

    Example:
        >>> import numpy as np
        >>> d = 0.17 * np.sqrt(0.5)
        >>> qp = {"num_rotors": 4, "mass": 0.5, "Ixx": 3.65e-3, "Iyy": 3.68e-3, "Izz": 7.03e-3,
        ...       "rotor_pos": {"r1": np.array([d, d, 0.0]), "r2": np.array([d, -d, 0.0]),
        ...                     "r3": np.array([-d, -d, 0.0]), "r4": np.array([-d, d, 0.0])},
        ...       "rotor_directions": np.array([1, -1, 1, -1]), "k_eta": 5.57e-6,
        ...       "k_m": 1.36e-7, "tau_m": 0.005, "rotor_speed_min": 0.0,
        ...       "rotor_speed_max": 1500.0, "k_d": 1.19e-4, "k_z": 2.32e-4, "k_h": 3.39e-3}
        >>> aero = vehicle_from_quad_params(qp, hub_aero=True).aero
        >>> aero.hub_drag_n_s2_per_rad_m, aero.translational_lift_n_s2_per_m2
        ((0.000119, 0.000119, 0.000232), 0.00339)
    """
    if hub_aero and hub_damping:
        raise ConfigError(
            FieldProblem(
                "hub_damping", True, "must be false with hub_aero (the per-hub drag contains it)"
            )
        )
    qp = quad_params
    if int(qp["num_rotors"]) != 4:
        raise ConfigError(FieldProblem("quad_params.num_rotors", qp["num_rotors"], "must be 4"))
    rotor_permutation(qp)
    arms = {round(float(np.linalg.norm(np.asarray(v)[:2])), 12) for v in qp["rotor_pos"].values()}
    if len(arms) != 1:
        raise ConfigError(FieldProblem("quad_params.rotor_pos", sorted(arms), "arms must be equal"))
    m, k_eta = float(qp["mass"]), float(qp["k_eta"])
    wh = math.sqrt(m * 9.81 / (4.0 * k_eta))
    k_d, k_z = float(qp.get("k_d", 0.0)), float(qp.get("k_z", 0.0))
    izz = float(qp["Izz"])
    ixx, iyy = float(qp["Ixx"]), float(qp["Iyy"])
    if izz > ixx + iyy:  # the Crazyflie's published moments violate the triangle inequality by 1 %
        izz = ixx + iyy
    return Vehicle(
        name=name,
        mass_kg=m,
        inertia_kg_m2=(ixx, iyy, izz),
        rotors=Rotors(
            arm_length_m=arms.pop(),
            thrust_coeff_n_per_rad2_s2=k_eta,
            torque_to_thrust_m=float(qp["k_m"]) / k_eta,
            motor_time_constant_s=float(qp["tau_m"]),
            speed_min_rad_s=float(qp["rotor_speed_min"]),
            speed_max_rad_s=float(qp["rotor_speed_max"]),
        ),
        aero=_hub_aero(qp)
        if hub_aero
        else Aerodynamics(
            rotor_drag_n_s_per_m=(4 * k_d * wh, 4 * k_d * wh, 4 * k_z * wh),
            rotor_drag_scales_with_speed=True,
            quadratic_drag_n_s2_per_m2=float(qp.get("c_Dx", 0.0)),
            angular_damping_n_m_s=_hub_damping(qp, wh) if hub_damping else (0.0, 0.0, 0.0),
        ),
    )


def _hub_aero(qp: Mapping[str, Any]) -> Aerodynamics:
    k_d, k_z = float(qp.get("k_d", 0.0)), float(qp.get("k_z", 0.0))
    return Aerodynamics(
        rotor_drag_n_s_per_m=(0.0, 0.0, 0.0),
        rotor_drag_scales_with_speed=False,
        angular_damping_n_m_s=(0.0, 0.0, 0.0),
        quadratic_drag_n_s2_per_m2=0.0,
        hub_drag_n_s2_per_rad_m=(k_d, k_d, k_z),
        translational_lift_n_s2_per_m2=float(qp.get("k_h", 0.0)),
        flapping_moment_n_m_s2_per_rad_m=float(qp.get("k_flap", 0.0)),
        parasitic_drag_body_n_s2_per_m2=(
            float(qp.get("c_Dx", 0.0)),
            float(qp.get("c_Dy", 0.0)),
            float(qp.get("c_Dz", 0.0)),
        ),
    )


def _hub_damping(qp: Mapping[str, Any], wh: float) -> tuple[float, float, float]:
    r = np.array([np.asarray(v, dtype=float) for v in qp["rotor_pos"].values()])
    k_d, k_z = float(qp.get("k_d", 0.0)), float(qp.get("k_z", 0.0))
    sx, sy = float(np.sum(r[:, 0] ** 2)), float(np.sum(r[:, 1] ** 2))
    return (k_z * wh * sy, k_z * wh * sx, k_d * wh * (sx + sy))


def quad_params_from_vehicle(vehicle: Vehicle) -> dict[str, Any]:
    """l1track :class:`Vehicle` -> RotorPy ``quad_params`` (PX4 rotors in RotorPy's numbering).

    RotorPy's rotor 1 is front-left, then clockwise seen from above (front-right, rear-right,
    rear-left); the inverse of :func:`vehicle_from_quad_params` on the overlapping fields. Terms
    l1track has and RotorPy lacks (flex/offset coupling, angular damping) are dropped. With the
    per-hub terms on (``Aerodynamics.hub_aero_on``) they are written instead of A and c_q:
    ``k_d`` from the hub drag's x entry (RotorPy has one k_d for x and y), ``k_z``, ``k_h``,
    ``k_flap``, ``c_Dx``, ``c_Dy``, ``c_Dz``.
    """
    r = vehicle.rotors
    d = r.arm_length_m / math.sqrt(2.0)
    wh = vehicle.hover_speed_rad_s
    a = vehicle.aero
    ax, _, az = a.rotor_drag_n_s_per_m
    k_eta = r.thrust_coeff_n_per_rad2_s2
    qp = {
        "mass": vehicle.mass_kg,
        "Ixx": vehicle.inertia_kg_m2[0],
        "Iyy": vehicle.inertia_kg_m2[1],
        "Izz": vehicle.inertia_kg_m2[2],
        "Ixy": 0.0,
        "Iyz": 0.0,
        "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {
            "r1": np.array([d, d, 0.0]),
            "r2": np.array([d, -d, 0.0]),
            "r3": np.array([-d, -d, 0.0]),
            "r4": np.array([-d, d, 0.0]),
        },
        "rotor_directions": np.array([1, -1, 1, -1]),
        "rI": np.zeros(3),
        "c_Dx": vehicle.aero.quadratic_drag_n_s2_per_m2,
        "c_Dy": vehicle.aero.quadratic_drag_n_s2_per_m2,
        "c_Dz": vehicle.aero.quadratic_drag_n_s2_per_m2,
        "k_eta": k_eta,
        "k_m": r.torque_to_thrust_m * k_eta,
        "k_d": ax / (4.0 * wh),
        "k_z": az / (4.0 * wh),
        "k_h": 0.0,
        "k_flap": 0.0,
        "tau_m": r.motor_time_constant_s,
        "rotor_speed_min": r.speed_min_rad_s,
        "rotor_speed_max": r.speed_max_rad_s,
        "motor_noise_std": 0.0,
    }
    if a.hub_aero_on:  # the per-hub model is RotorPy's own: its terms map one to one
        kx, _, kz = a.hub_drag_n_s2_per_rad_m
        cx, cy, cz = a.parasitic_drag_body_n_s2_per_m2
        qp.update(
            k_d=kx,
            k_z=kz,
            k_h=a.translational_lift_n_s2_per_m2,
            k_flap=a.flapping_moment_n_m_s2_per_rad_m,
            c_Dx=cx,
            c_Dy=cy,
            c_Dz=cz,
        )
    return qp


# --------------------------------------------------------------------------- trajectories
class RotorPyTrajectory:
    """A RotorPy trajectory (``update(t) -> flat_output``) as an l1track trajectory (scalar t)."""

    def __init__(self, trajectory: Any) -> None:
        if not callable(getattr(trajectory, "update", None)):
            raise ConfigError(
                FieldProblem("trajectory", type(trajectory).__name__, "must have update(t)")
            )
        self.trajectory = trajectory
        self.steady_start_s = 0.0

    def sample(self, t: float) -> Reference:
        """The reference at scalar time ``t`` [s]."""
        row = reference_row_from_flat(self.trajectory.update(float(t)))
        z = tk.REF_POS
        return Reference(
            t=np.asarray(float(t)),
            position=row[z : z + 3].copy(),
            velocity=row[tk.REF_VEL : tk.REF_VEL + 3].copy(),
            acceleration=row[tk.REF_ACC : tk.REF_ACC + 3].copy(),
            jerk=row[tk.REF_JERK : tk.REF_JERK + 3].copy(),
            snap=row[tk.REF_SNAP : tk.REF_SNAP + 3].copy(),
            heading=np.asarray(row[tk.REF_HEADING]),
        )


class FlatOutputTrajectory:
    """An l1track trajectory (``sample(t)``) as a RotorPy trajectory (``update(t) -> dict``)."""

    def __init__(self, trajectory: Any) -> None:
        self.trajectory = trajectory

    def update(self, t: float) -> dict[str, Any]:
        """RotorPy flat output at ``t`` [s] (``t = inf`` is held at a large finite time)."""
        t = float(t) if math.isfinite(t) else 1e6
        r = self.trajectory.sample(t)
        return {
            "x": np.asarray(r.position, dtype=float).copy(),
            "x_dot": np.asarray(r.velocity, dtype=float).copy(),
            "x_ddot": np.asarray(r.acceleration, dtype=float).copy(),
            "x_dddot": np.asarray(r.jerk, dtype=float).copy(),
            "x_ddddot": np.asarray(r.snap, dtype=float).copy(),
            "yaw": float(np.asarray(r.heading)),
            "yaw_dot": 0.0,
        }


# --------------------------------------------------------------------------- controller
def _ticks(sim_rate: float, loop_hz: float, what: str) -> int:
    ratio = sim_rate / loop_hz
    if not (math.isfinite(ratio) and abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1):
        raise ConfigError(
            FieldProblem(
                "sim_rate",
                sim_rate,
                f"must be a whole multiple of the {what} ({loop_hz:g} Hz), e.g. "
                f"{loop_hz * max(1, math.ceil(ratio)):g}",
            )
        )
    return round(ratio)


class L1TrackControl:
    """l1track's controller with RotorPy 3.0's controller interface.

    Args:
        quad_params: RotorPy parameters of the vehicle the controller *believes* it flies (its
            model; converted by :func:`vehicle_from_quad_params`), or an l1track ``Vehicle``.
        config: l1track controller configuration (kind, gains, rates).
        sim_rate: RotorPy's ``sim_rate`` [Hz]: ``update`` is called once per ``1 / sim_rate``.
        control_abstraction: the ``Multirotor`` abstraction (:data:`SUPPORTED_ABSTRACTIONS`).

    Raises:
        ConfigError: unsupported abstraction, or ``sim_rate`` not a whole multiple of the
            controller rate (and, for abstractions that use l1track's rate loop, of its rate).

    Example:
        >>> from l1track.control.config import ControllerConfig, ControllerKind
        >>> from l1track.interop.rotorpy import L1TrackControl
        >>> from l1track.vehicle.presets import hummingbird
        >>> ctrl = L1TrackControl(hummingbird(), ControllerConfig(kind=ControllerKind.ADAPTIVE),
        ...                       sim_rate=500.0)
        >>> state = {"x": [0.0, 0.0, 1.0], "v": [0.0] * 3, "q": [0.0, 0.0, 0.0, 1.0],
        ...          "w": [0.0] * 3}
        >>> out = ctrl.update(0.0, state, {"x": [0.0, 0.0, 1.0], "yaw": 0.0})
        >>> round(out["cmd_thrust"], 3)
        4.905
    """

    def __init__(
        self,
        quad_params: Mapping[str, Any] | Vehicle,
        config: ControllerConfig,
        *,
        sim_rate: float,
        control_abstraction: str = "cmd_motor_speeds",
    ) -> None:
        if control_abstraction not in SUPPORTED_ABSTRACTIONS:
            raise ConfigError(
                FieldProblem(
                    "control_abstraction",
                    control_abstraction,
                    f"must be one of {list(SUPPORTED_ABSTRACTIONS)}",
                )
            )
        if isinstance(quad_params, Vehicle):
            self.model = quad_params
            qp = quad_params_from_vehicle(quad_params)
        else:
            qp = dict(quad_params)
            self.model = vehicle_from_quad_params(qp)
        self.perm = rotor_permutation(qp)
        self.abstraction = control_abstraction
        self.config = config
        self.sim_rate = float(sim_rate)
        self.n_control = _ticks(self.sim_rate, config.rates.control_hz, "controller rate")
        uses_rate_loop = control_abstraction in (
            "cmd_motor_speeds",
            "cmd_motor_thrusts",
            "cmd_ctbm",
        )
        self.n_rate = (
            _ticks(self.sim_rate, config.rates.rate_loop_hz, "rate-loop rate")
            if uses_rate_loop
            else 0
        )
        self.controller = Controller(config, self.model)
        self._k = 0
        self._t_last = -math.inf
        self._ref = np.empty(tk.REF_SIZE)
        self._cmd: Command | None = None
        self.ticks = 0
        self.limited_ticks = 0
        self.fallback_ticks = 0
        self.saturated_updates = 0
        self.rate_updates = 0

    def reset(self) -> None:
        """Forget the flight: the next ``update`` starts a new one (also done at t <= 0)."""
        self._k = 0
        self._t_last = -math.inf
        self._cmd = None
        self.ticks = self.limited_ticks = self.fallback_ticks = 0
        self.saturated_updates = self.rate_updates = 0

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any]) -> dict:
        """One RotorPy simulator step: the command dict (every key ``SE3Control`` returns).

        ``state`` may be RotorPy's true state or its motion-capture measurement.
        """
        t = float(t)
        meas = measurement_from_state(state)
        if t <= 0.0 or t < self._t_last:
            self.reset()
            self.controller.reset(meas)
        self._t_last = t
        k = self._k
        self._k += 1
        ctrl = self.controller
        if k % self.n_control == 0:
            cmd = ctrl.update(t, meas, reference_row_from_flat(flat_output, self._ref))
            self.ticks += 1
            self.limited_ticks += int(cmd.limited)
            self.fallback_ticks += int(cmd.fallback)
            self._cmd = cmd
        if self.n_rate and k % self.n_rate == 0:
            cmd = ctrl.rate_update(meas.omega_b)
            self.rate_updates += 1
            self.saturated_updates += int(cmd.state[st.S_SAT_LAST] > 0.5)
            self._cmd = cmd
        assert self._cmd is not None
        return self._control_dict(self._cmd, flat_output)

    def _control_dict(self, cmd: Command, flat: Mapping[str, Any]) -> dict[str, Any]:
        m = self.controller.resolved.model_mass_kg
        return {
            "cmd_motor_speeds": to_rotorpy_order(cmd.rotor_speed_rad_s, self.perm),
            "cmd_motor_thrusts": to_rotorpy_order(cmd.rotor_thrust_n, self.perm),
            "cmd_thrust": cmd.thrust_n,
            "cmd_moment": cmd.torque_b.copy(),
            "cmd_q": cmd.quat_wb_sp,
            "cmd_w": cmd.omega_sp_b.copy(),
            # l1track has no velocity law: the reference velocity, for RotorPy's plotter only
            "cmd_v": np.asarray(flat.get("x_dot", np.zeros(3)), dtype=float).copy(),
            "cmd_acc": cmd.force_des_w / m,
        }


# --------------------------------------------------------------------------- flights
def make_wind(model: str, velocity_m_s: tuple[float, float, float] = (3.0, 0.0, 0.0)) -> Any:
    """A RotorPy wind profile: none, constant (velocity), sinusoid (amplitudes, 0.5 Hz), ladder."""
    if model not in WIND_MODELS:
        raise ConfigError(FieldProblem("wind", model, f"must be one of {list(WIND_MODELS)}"))
    _require_rotorpy()
    from rotorpy.wind.default_winds import ConstantWind, LadderWind, NoWind, SinusoidWind

    v = np.asarray(velocity_m_s, dtype=float)
    if model == "none":
        return NoWind()
    if model == "constant":
        return ConstantWind(*v)
    if model == "sinusoid":
        return SinusoidWind(amplitudes=v, frequencies=np.full(3, 0.5), phase=np.zeros(3))
    return LadderWind(min=-np.abs(v), max=np.abs(v), duration=np.full(3, 2.0), Nstep=np.full(3, 5))


@dataclass(frozen=True, kw_only=True)
class RotorPyFlight:
    """One flight in RotorPy's plant: the summary (``l1track fly``'s keys) and the histories.

    Attributes:
        summary: JSON-ready summary, the keys of ``FlightResult.summary``.
        time_s: RotorPy's step times (N,); position_w, reference_w: (N, 3) [m].
    """

    summary: dict[str, Any]
    time_s: np.ndarray
    position_w: np.ndarray
    reference_w: np.ndarray


def fly_rotorpy(
    trajectory: Any,
    *,
    quad_params: Mapping[str, Any],
    controller: Any,
    duration_s: float,
    sim_rate: float = 500.0,
    control_abstraction: str = "cmd_motor_speeds",
    wind: Any = None,
    use_mocap: bool = False,
    seed: int = 0,
    window_s: tuple[float, float] | None = None,
    aero: bool = True,
) -> RotorPyFlight:
    """Fly ``controller`` (an :class:`L1TrackControl` or any RotorPy controller) in RotorPy.

    The vehicle (``quad_params``: the *plant*, which may differ from the controller's model)
    starts on the reference at t = 0, level, rotors at hover. The RMSE is sampled every
    ``sim_rate / 100`` steps (l1track's controller ticks) over ``window_s`` (default: from the
    trajectory's ``steady_start_s`` + 5 s to the end, as ``l1track fly``).
    """
    _require_rotorpy()
    from rotorpy.environments import Environment
    from rotorpy.simulate import ExitStatus
    from rotorpy.vehicles.multirotor import Multirotor

    flat_traj = (
        trajectory
        if callable(getattr(trajectory, "update", None))
        else FlatOutputTrajectory(trajectory)
    )
    start = flat_traj.update(0.0)
    m, k_eta = float(quad_params["mass"]), float(quad_params["k_eta"])
    w_h = min(math.sqrt(m * 9.81 / (4 * k_eta)), float(quad_params["rotor_speed_max"]))
    psi = float(start.get("yaw", 0.0))
    initial_state = {
        "x": np.asarray(start["x"], dtype=float),
        "v": np.asarray(start["x_dot"], dtype=float),
        "q": np.array([0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi)]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, w_h),
    }
    vehicle = Multirotor(
        dict(quad_params),
        initial_state=initial_state,
        control_abstraction=control_abstraction,
        aero=aero,
    )
    env = Environment(
        vehicle=vehicle,
        controller=controller,
        trajectory=flat_traj,
        wind_profile=wind,
        sim_rate=sim_rate,
    )
    np.random.seed(seed)  # noqa: NPY002  (RotorPy's mocap and wind draw from the global generator)
    t0 = time.perf_counter()
    res = env.run(
        t_final=duration_s,
        use_mocap=use_mocap,
        terminate=False,
        plot=False,
        animate_bool=False,
        verbose=False,
    )
    wall = time.perf_counter() - t0
    tt = np.asarray(res["time"], dtype=float)
    pos = np.asarray(res["state"]["x"], dtype=float)
    ref = np.asarray(res["flat"]["x"], dtype=float)
    if window_s is None:
        steady = float(getattr(trajectory, "steady_start_s", 0.0))
        window_s = (steady + 5.0, float(duration_s))
    stride = max(1, round(sim_rate / 100.0))
    idx = np.arange(0, tt.size, stride)
    sel = idx[(tt[idx] >= window_s[0] - 1e-9) & (tt[idx] <= window_s[1] + 1e-9)]
    err = np.linalg.norm(pos - ref, axis=1)
    ok = res["exit"] is ExitStatus.TIMEOUT
    rmse = float(np.sqrt(np.mean(err[sel] ** 2))) if ok and sel.size else None
    q = np.asarray(res["state"]["q"], dtype=float)
    cos_tilt = np.clip(1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2), -1.0, 1.0)
    sat = _saturation_fraction(vehicle, res["state"], res["control"], control_abstraction)
    is_l1 = isinstance(controller, L1TrackControl)
    if is_l1 and controller.n_rate:
        sat = controller.saturated_updates / max(1, controller.rate_updates)
    summary = {
        "plant": "rotorpy",
        "status": "completed" if ok else "crashed",
        "crashed": not ok,
        "crash_reason": "none" if ok else str(res["exit"].value),
        "t_end_s": float(tt[-1]),
        "rmse_m": rmse,
        "max_error_m": float(err[sel].max()) if sel.size else None,
        "saturation_fraction": sat,
        "limited_fraction": controller.limited_ticks / max(1, controller.ticks) if is_l1 else None,
        "fallback_events": controller.fallback_ticks if is_l1 else None,
        "max_tilt_deg": float(np.degrees(np.arccos(cos_tilt.min()))),
        "steps": int(tt.size - 1),
        "wall_s": wall,
        "steps_per_second": (tt.size - 1) / wall,
        "rmse_window_s": [float(window_s[0]), float(window_s[1])],
        "seed": seed,
        "sim_rate_hz": float(sim_rate),
        "control_abstraction": control_abstraction,
        "use_mocap": bool(use_mocap),
    }
    return RotorPyFlight(summary=summary, time_s=tt, position_w=pos, reference_w=ref)


def _saturation_fraction(vehicle: Any, states: Any, controls: Any, abstraction: str) -> float:
    """Share of steps whose commanded rotor speeds left [min, max] (RotorPy's clip acted)."""
    if abstraction == "cmd_motor_speeds":
        w = np.asarray(controls["cmd_motor_speeds"], dtype=float)
    elif abstraction == "cmd_motor_thrusts":
        f = np.asarray(controls["cmd_motor_thrusts"], dtype=float) / vehicle.k_eta
        w = np.sign(f) * np.sqrt(np.abs(f))
    elif abstraction == "cmd_ctbm":
        tm = np.c_[np.asarray(controls["cmd_thrust"], dtype=float), controls["cmd_moment"]]
        f = tm @ vehicle.TM_to_f.T / vehicle.k_eta
        w = np.sign(f) * np.sqrt(np.abs(f))
    else:
        return float("nan")
    out = (w < vehicle.rotor_speed_min - 1e-9) | (w > vehicle.rotor_speed_max + 1e-9)
    return float(out.any(axis=1).mean())
