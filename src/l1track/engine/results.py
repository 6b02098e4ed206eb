"""Named results of a flight: status enums, histories, summary, save and load."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from l1track.engine import kernel as kn

__all__ = ["CrashReason", "FlightResult", "FlightStatus", "Histories"]


class FlightStatus(enum.Enum):
    """How a flight ended."""

    COMPLETED = "completed"
    CRASHED = "crashed"
    NON_FINITE = "non_finite"


class CrashReason(enum.Enum):
    """Why a flight ended early (``NONE`` when it completed)."""

    NONE = "none"
    GROUND_CONTACT = "ground_contact"
    LOSS_OF_CONTROL = "loss_of_control"  # tilt beyond the limit for the set time
    POSITION_ERROR = "position_error"  # |p - p_d| beyond the bound
    NON_FINITE = "non_finite"


STATUS_FROM_CODE = {
    kn.STATUS_COMPLETED: FlightStatus.COMPLETED,
    kn.STATUS_CRASHED: FlightStatus.CRASHED,
    kn.STATUS_NON_FINITE: FlightStatus.NON_FINITE,
}
REASON_FROM_CODE = {
    kn.REASON_NONE: CrashReason.NONE,
    kn.REASON_GROUND: CrashReason.GROUND_CONTACT,
    kn.REASON_TILT: CrashReason.LOSS_OF_CONTROL,
    kn.REASON_POSITION_ERROR: CrashReason.POSITION_ERROR,
    kn.REASON_NON_FINITE: CrashReason.NON_FINITE,
}

COLUMNS: dict[str, tuple[int, int]] = {f.name: (f.start, f.width) for f in kn.LOG.fields}
"""name -> (first column, width) of the kernel log (generated from ``kernel.LOG``)."""


@dataclass(frozen=True)
class Histories:
    """Time-first histories at controller ticks (every ``log_every`` ticks).

    Each history is an array (N,) or (N, k), named as in ``kernel.LOG``; ``R_wb`` is
    (N, 3, 3).
    """

    data: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        if self.data.ndim != 2 or self.data.shape[1] != kn.L_SIZE:
            raise ValueError(
                f"histories need (N, {kn.L_SIZE}) log rows, got shape {self.data.shape} "
                "(a file written by another version of l1track?)"
            )

    def _col(self, name: str) -> np.ndarray:
        i, w = COLUMNS[name]
        col = self.data[:, i : i + w]
        return col[:, 0] if w == 1 else col

    def __len__(self) -> int:
        return int(self.data.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        """time of the logged controller tick [s]."""
        return self._col("t_s")

    @property
    def position_w(self) -> np.ndarray:
        """true position [m]."""
        return self._col("position_w")

    @property
    def velocity_w(self) -> np.ndarray:
        """true velocity [m/s]."""
        return self._col("velocity_w")

    @property
    def quat_wb(self) -> np.ndarray:
        """attitude quaternion (x, y, z, w)."""
        return self._col("quat_wb")

    @property
    def omega_b(self) -> np.ndarray:
        """body rate [rad/s]."""
        return self._col("omega_b")

    @property
    def position_ref_w(self) -> np.ndarray:
        """reference position [m]."""
        return self._col("position_ref_w")

    @property
    def velocity_ref_w(self) -> np.ndarray:
        """reference velocity [m/s]."""
        return self._col("velocity_ref_w")

    @property
    def acceleration_ref_w(self) -> np.ndarray:
        """reference acceleration [m/s^2]."""
        return self._col("acceleration_ref_w")

    @property
    def omega_cmd_b(self) -> np.ndarray:
        """body-rate command of (13) [rad/s]."""
        return self._col("omega_cmd_b")

    @property
    def thrust_cmd_n(self) -> np.ndarray:
        """collective thrust command T_c [N]."""
        return self._col("thrust_cmd_n")

    @property
    def force_des_w(self) -> np.ndarray:
        """desired force f_d after limits [N]."""
        return self._col("force_des_w")

    @property
    def u_baseline_n(self) -> np.ndarray:
        """PID force (19) [N]."""
        return self._col("u_baseline_n")

    @property
    def u_adaptive_n(self) -> np.ndarray:
        """L1 force u_ad (29) [N]."""
        return self._col("u_adaptive_n")

    @property
    def theta_hat(self) -> np.ndarray:
        """theta-hat [c0 (N, 3), c_l (N s/m), c_q (N s^2/m^2)]."""
        return self._col("theta_hat")

    @property
    def prediction_error(self) -> np.ndarray:
        """x_e - x-hat (9)."""
        return self._col("prediction_error")

    @property
    def disturbance_estimate_n(self) -> np.ndarray:
        """phi^T theta-hat [N]."""
        return self._col("disturbance_estimate_n")

    @property
    def integrator_m_s(self) -> np.ndarray:
        """position integrator x_i [m s]."""
        return self._col("integrator_m_s")

    @property
    def rotor_speed_rad_s(self) -> np.ndarray:
        """rotor speeds [rad/s]."""
        return self._col("rotor_speed_rad_s")

    @property
    def rotor_thrust_n(self) -> np.ndarray:
        """rotor thrusts [N]."""
        return self._col("rotor_thrust_n")

    @property
    def throttle_pct(self) -> np.ndarray:
        """commanded throttle of the plant's motor range [%]."""
        return self._col("throttle_pct")

    @property
    def saturated(self) -> np.ndarray:
        """1 when the last mixer call hit a rotor limit."""
        return self._col("saturated")

    @property
    def tilt_rad(self) -> np.ndarray:
        """tilt angle [rad]."""
        return self._col("tilt_rad")

    @property
    def error_norm_m(self) -> np.ndarray:
        """|p - p_d| [m]."""
        return self._col("error_norm_m")

    @property
    def position_meas_w(self) -> np.ndarray:
        """measured position fed back [m]."""
        return self._col("position_meas_w")

    @property
    def velocity_meas_w(self) -> np.ndarray:
        """measured velocity fed back [m/s]."""
        return self._col("velocity_meas_w")

    @property
    def predictor_state(self) -> np.ndarray:
        """L1 predictor state x-hat (9)."""
        return self._col("predictor_state")

    @property
    def rate_integrator_rad(self) -> np.ndarray:
        """rate-loop integrator [rad]."""
        return self._col("rate_integrator_rad")

    @property
    def torque_cmd_b(self) -> np.ndarray:
        """rate-loop torque command [N m]."""
        return self._col("torque_cmd_b")

    @property
    def rotor_speed_cmd_rad_s(self) -> np.ndarray:
        """rotor speed commands [rad/s]."""
        return self._col("rotor_speed_cmd_rad_s")

    @property
    def mass_error_hat_kg(self) -> np.ndarray:
        """Optional mass-error estimate [kg] (0 unless ``l1.mass_error_gain`` > 0)."""
        return self._col("mass_error_hat_kg")

    @property
    def R_wb(self) -> np.ndarray:
        """Attitude matrices (N, 3, 3)."""
        from scipy.spatial.transform import Rotation

        if len(self) == 0:
            return np.zeros((0, 3, 3))
        return Rotation.from_quat(self.quat_wb).as_matrix()

    def as_dict(self) -> dict[str, np.ndarray]:
        """Every named history."""
        return {k: self._col(k) for k in COLUMNS}


@dataclass(frozen=True)
class FlightResult:
    """Outcome of one flight.

    Attributes:
        status: how it ended; crash_reason: why it ended early.
        t_end_s: simulated time reached [s].
        rmse_m: RMSE (31) of |p - p_d| over the window ``window_s`` (NaN if the window was
            not reached).
        max_error_m: largest error in the window [m].
        saturation_fraction: fraction of rate-loop updates with a rotor limit active.
        limited_fraction: fraction of controller ticks with the tilt/thrust limit active.
        fallback_events: controller ticks that used the degenerate-thrust fallback.
        steps: physics steps simulated; wall_s: kernel wall time [s];
        steps_per_second: steps / wall_s.
        window_s: RMSE window [s]; seed: noise seed; config: the inputs, as plain data.
        histories: logged histories (empty when not logged).
    """

    status: FlightStatus
    crash_reason: CrashReason
    t_end_s: float
    rmse_m: float
    max_error_m: float
    saturation_fraction: float
    limited_fraction: float
    fallback_events: int
    max_tilt_rad: float
    steps: int
    wall_s: float
    window_s: tuple[float, float]
    seed: int
    config: dict[str, Any]
    histories: Histories

    @property
    def crashed(self) -> bool:
        """True unless the flight completed."""
        return self.status is not FlightStatus.COMPLETED

    @property
    def steps_per_second(self) -> float:
        """Physics steps per wall second of the kernel."""
        return self.steps / self.wall_s if self.wall_s > 0 else float("nan")

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "status": self.status.value,
            "crashed": self.crashed,
            "crash_reason": self.crash_reason.value,
            "t_end_s": self.t_end_s,
            "rmse_m": None if not np.isfinite(self.rmse_m) else self.rmse_m,
            "max_error_m": self.max_error_m,
            "saturation_fraction": self.saturation_fraction,
            "limited_fraction": self.limited_fraction,
            "fallback_events": self.fallback_events,
            "max_tilt_deg": float(np.degrees(self.max_tilt_rad)),
            "steps": self.steps,
            "wall_s": self.wall_s,
            "steps_per_second": self.steps_per_second,
            "rmse_window_s": list(self.window_s),
            "seed": self.seed,
        }

    def save(self, path: str | Path) -> Path:
        """Write the result to ``path`` (.npz: histories + JSON summary and config)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"summary": self.summary(), "config": self.config}
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, log=self.histories.data, meta=np.array(json.dumps(meta)))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> FlightResult:
        """Read a result written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            log = np.array(z["log"])
        s = meta["summary"]
        return cls(
            status=FlightStatus(s["status"]),
            crash_reason=CrashReason(s["crash_reason"]),
            t_end_s=float(s["t_end_s"]),
            rmse_m=float("nan") if s["rmse_m"] is None else float(s["rmse_m"]),
            max_error_m=float(s["max_error_m"]),
            saturation_fraction=float(s["saturation_fraction"]),
            limited_fraction=float(s["limited_fraction"]),
            fallback_events=int(s["fallback_events"]),
            max_tilt_rad=float(np.radians(s["max_tilt_deg"])),
            steps=int(s["steps"]),
            wall_s=float(s["wall_s"]),
            window_s=(float(s["rmse_window_s"][0]), float(s["rmse_window_s"][1])),
            seed=int(s["seed"]),
            config=meta["config"],
            histories=Histories(log),
        )
