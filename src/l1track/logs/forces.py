"""Thrust curve, hover thrust, motor lag and body drag from velocity and specific force.

Model, mass-normalised (the accelerometer measures specific force; the mass is not observable
from it and comes from the user), in body FLU with airspeed = ground velocity (no wind estimate
in the log), the structure of the plant (``dynamics/plant.py``, model (4)):

    f_b = sum_i T(u_i)/m e3 - s A/m v_b - c_q/m |v| v_b,    T(u)/m = k2 u^2 + k1 u,

with u the normalised motor command through a first-order lag tau (the motor), and
``s = mean_i sqrt(T(u_i) / T(u_hover))`` the rotor-speed ratio by which the plant scales its
rotor drag A = diag(a_x, a_y, a_z). Horizontal rows (x, y) give a_x, a_y, c_q; the vertical row
gives k2, k1, a_z and (by a grid search on the training part) tau.

Each parameter is kept only when the excitation identifies it (significant at 3 sigma, the
regressor varied enough); otherwise it is refused with the reason and the vehicle keeps its
base value.

Example (the default vehicle: thrust-to-weight 1.8):
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.logs.simlog import log_from_simulation
    >>> from l1track.trajectories.library import Eight
    >>> log = log_from_simulation(simulate(Eight(omega_rad_s=1.5), duration_s=12.0))
    >>> fits = fit_forces(log)
    >>> round(fits.thrust.thrust_to_weight, 2), fits.drag.quality.r2_test > 0.99
    (1.8, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

from l1track.logs.estimate import Estimate, Refusal
from l1track.logs.flightlog import FlightLog
from l1track.logs.linfit import FitQuality, LinearFit, fit_linear
from l1track.logs.segment import Grid, box_mean, uniform_grid
from l1track.validation import ConfigError, FieldProblem

__all__ = ["DragFit", "ThrustFit", "fit_forces"]

FloatArray = NDArray[np.float64]
G = 9.81
MOTOR_TAUS_S = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.07, 0.1, 0.15, 0.2)
MIN_SPEED_M_S = 1.0  # horizontal speed needed for drag [m/s]
MIN_AXIS_SPEED_RMS_M_S = 0.3  # body x or y speed RMS needed for its own a [m/s]
MIN_VZ_RMS_M_S = 0.3  # body vertical speed RMS needed for a_z [m/s]
MIN_COMMAND_SPREAD = 0.05  # std / mean of the summed command needed for the curve shape


@dataclass(frozen=True, kw_only=True)
class ThrustFit:
    """Per-rotor thrust curve T(u)/m = k2 u^2 + k1 u [m/s^2], hover command, lag, a_z.

    Attributes:
        k2, k1: estimates [m/s^2] (k1 may be refused: then 0).
        a_z_per_kg: a_z / m [1/s] or None (refused).
        motor_time_constant_s: tau [s] or None (refused).
        hover_command: u with 4 T(u)/m = g [-].
        thrust_to_weight: 4 T(1) / (m g) [-] (extrapolated if u never reached 1).
        max_command: largest airborne command in the segment [-].
        px4_hover_thrust: PX4's hover_thrust_estimate mean over the segment, or None.
        quality: vertical specific force, reference = its training mean.
    """

    k2: Estimate
    k1: Estimate
    a_z_per_kg: Estimate | None
    motor_time_constant_s: float | None
    hover_command: float
    thrust_to_weight: float
    max_command: float
    px4_hover_thrust: float | None
    quality: FitQuality

    def thrust_per_kg(self, u: FloatArray) -> FloatArray:
        """T(u)/m per rotor [m/s^2]."""
        u = np.asarray(u, dtype=float)
        return self.k2.value * u * u + self.k1.value * u

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "k2": self.k2.to_dict(),
            "k1": self.k1.to_dict(),
            "a_z_per_kg": None if self.a_z_per_kg is None else self.a_z_per_kg.to_dict(),
            "motor_time_constant_s": self.motor_time_constant_s,
            "hover_command": self.hover_command,
            "thrust_to_weight": self.thrust_to_weight,
            "max_command": self.max_command,
            "px4_hover_thrust": self.px4_hover_thrust,
            "quality": self.quality.to_dict(),
        }


@dataclass(frozen=True, kw_only=True)
class DragFit:
    """Body drag per unit mass: rotor drag a_x, a_y [1/s] at hover speed, parasitic c_q [1/m].

    Attributes:
        a_x_per_kg, a_y_per_kg: A_xx/m, A_yy/m [1/s].
        c_q_per_kg: c_q/m [1/m] (0 with a refusal when not significant).
        accelerometer_bias_m_s2: the constant body x, y offsets fitted alongside (nuisance).
        max_speed_m_s: largest horizontal speed in the segment [m/s].
        quality: horizontal body specific force (x and y pooled), reference = zero drag.
    """

    a_x_per_kg: Estimate
    a_y_per_kg: Estimate
    c_q_per_kg: Estimate
    accelerometer_bias_m_s2: tuple[float, float]
    max_speed_m_s: float
    quality: FitQuality

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "a_x_per_kg": self.a_x_per_kg.to_dict(),
            "a_y_per_kg": self.a_y_per_kg.to_dict(),
            "c_q_per_kg": self.c_q_per_kg.to_dict(),
            "accelerometer_bias_m_s2": list(self.accelerometer_bias_m_s2),
            "max_speed_m_s": self.max_speed_m_s,
            "quality": self.quality.to_dict(),
        }


@dataclass(frozen=True, kw_only=True)
class ForceFits:
    """Both fits, the refusals and the grid they used."""

    thrust: ThrustFit | None
    drag: DragFit | None
    refusals: tuple[Refusal, ...]
    grid: Grid


def _lagged(u: FloatArray, tau: float, dt: float) -> FloatArray:
    if tau <= 0.0:
        return u
    a = math.exp(-dt / tau)
    out: FloatArray = lfilter([1.0 - a], [1.0, -a], u - u[0], axis=0) + u[0]
    return out


def _est(fit: LinearFit, name: str, unit: str, label: str | None = None) -> Estimate:
    return Estimate(name=label or name, value=fit.values[name], std=fit.std[name], unit=unit)


def _thrust_fit(
    u: FloatArray,
    f_z: FloatArray,
    s: FloatArray,
    vbz: FloatArray,
    grid: Grid,
    with_k1: bool,
    with_az: bool,
    tau: float,
) -> LinearFit:
    ul = _lagged(u, tau, 1.0 / grid.rate_hz)
    cols = [np.sum(ul * ul, axis=1)]
    names = ["k2"]
    if with_k1:
        cols.append(np.sum(ul, axis=1))
        names.append("k1")
    if with_az:
        cols.append(-s * vbz)
        names.append("a_z")
    a = np.stack(cols, axis=1)
    m = grid.airborne
    ref = np.full(int(m.sum()), float(np.mean(f_z[grid.train])))
    return fit_linear(
        a[m],
        f_z[m],
        names=tuple(names),
        train=grid.train[m],
        held_out_s=grid.held_out_s,
        reference=ref,
    )


def fit_forces(log: FlightLog, segment: tuple[float, float] | None = None) -> ForceFits:
    """Identify the thrust curve and the drag of ``log`` (see the module docstring).

    Raises:
        ConfigError: the log lacks velocity, attitude, accelerometer or motor commands.
    """
    need = {
        "velocity_w": log.velocity_w,
        "quat_wb": log.quat_wb,
        "specific_force_b": log.specific_force_b,
        "motor_command": log.motor_command,
    }
    missing = [k for k, v in need.items() if v is None]
    if missing:
        raise ConfigError(
            FieldProblem(log.source, f"missing {missing}", "thrust and drag need all four")
        )
    assert log.velocity_w and log.quat_wb and log.specific_force_b and log.motor_command
    grid = uniform_grid(log, [log.velocity_w, log.quat_wb, log.motor_command], segment)
    t = grid.t_s
    v_w = log.velocity_w.at(t)
    q = log.quat_wb.at(t)
    rot = Rotation.from_quat(q / np.linalg.norm(q, axis=1, keepdims=True)).as_matrix()
    v_b = np.einsum("nji,nj->ni", rot, v_w)
    f_b = box_mean(log.specific_force_b, t)
    u = log.motor_command.at(t)
    speed = np.linalg.norm(v_w, axis=1)
    air = grid.airborne
    refusals: list[Refusal] = []

    # --- vertical: thrust curve (first pass without a_z, s = 1) ---
    usum = np.sum(u[air], axis=1)
    spread = float(np.std(usum) / np.mean(usum)) if np.mean(usum) > 0 else 0.0
    with_k1 = spread >= MIN_COMMAND_SPREAD
    if not with_k1:
        refusals.append(
            Refusal(
                name="thrust curve shape (k1)",
                reason=f"summed motor command varies by {100 * spread:.1f} % (needs "
                f">= {100 * MIN_COMMAND_SPREAD:.0f} %): only the hover point is seen",
                kept="T(u) = k2 u^2",
            )
        )
    vz_rms = float(np.sqrt(np.mean(v_b[air, 2] ** 2)))
    with_az = vz_rms >= MIN_VZ_RMS_M_S
    if not with_az:
        refusals.append(
            Refusal(
                name="a_z (vertical rotor drag)",
                reason=f"body vertical speed RMS {vz_rms:.2f} m/s (needs >= {MIN_VZ_RMS_M_S:g})",
                kept="the base vehicle's a_z",
            )
        )
    ones = np.ones(t.size)
    first = _thrust_fit(u, f_b[:, 2], ones, v_b[:, 2], grid, with_k1, False, 0.0)

    def thrust_per_kg(fit: LinearFit, uu: FloatArray) -> FloatArray:
        return fit.values["k2"] * uu * uu + fit.values.get("k1", 0.0) * uu

    def hover_u(fit: LinearFit) -> float:
        k2, k1 = fit.values["k2"], fit.values.get("k1", 0.0)
        if abs(k2) < 1e-12:
            return G / (4.0 * k1)
        return float((-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * G / 4.0)) / (2.0 * k2))

    def speed_ratio(fit: LinearFit) -> FloatArray:
        th = np.clip(thrust_per_kg(fit, u), 0.0, None)
        th_h = G / 4.0
        return np.asarray(np.mean(np.sqrt(th / th_h), axis=1))

    s = speed_ratio(first)
    if not (np.all(np.isfinite(s)) and 0.5 < float(np.mean(s[air])) < 2.0):
        # the first thrust pass is not usable (it is refused below): no rotor-speed scaling
        s = ones

    # --- horizontal: drag ---
    drag: DragFit | None = None
    vmax = float(np.max(np.linalg.norm(v_w[air, :2], axis=1)))
    c_q = 0.0
    if vmax < MIN_SPEED_M_S:
        refusals.append(
            Refusal(
                name="drag (a_x, a_y, c_q)",
                reason=f"horizontal speed only up to {vmax:.2f} m/s (needs >= {MIN_SPEED_M_S:g})",
                kept="the base vehicle's drag",
            )
        )
    else:
        n = int(air.sum())
        z = np.zeros(n)
        o = np.ones(n)
        # columns: a_x, a_y, accelerometer biases b_x, b_y (nuisance), c_q
        ax_rows = np.stack([-s[air] * v_b[air, 0], z, o, z, -speed[air] * v_b[air, 0]], axis=1)
        ay_rows = np.stack([z, -s[air] * v_b[air, 1], z, o, -speed[air] * v_b[air, 1]], axis=1)
        a = np.vstack([ax_rows, ay_rows])
        y = np.concatenate([f_b[air, 0], f_b[air, 1]])
        train = np.concatenate([grid.train[air], grid.train[air]])
        names = ("a_x", "a_y", "b_x", "b_y", "c_q")
        dfit = fit_linear(a, y, names=names, train=train, held_out_s=grid.held_out_s)
        if not (dfit.significant("c_q") and dfit.values["c_q"] > 0.0):
            refusals.append(
                Refusal(
                    name="c_q (quadratic drag)",
                    reason=f"estimate {dfit.values['c_q']:.3g} +- {3 * dfit.std['c_q']:.2g} 1/m "
                    f"(3 sigma) is not a positive value distinguishable from 0 at speeds up to "
                    f"{vmax:.1f} m/s",
                    kept="c_q = 0",
                )
            )
            dfit = fit_linear(a[:, :4], y, names=names[:4], train=train, held_out_s=grid.held_out_s)
            c_q_est = Estimate(name="c_q_per_kg", value=0.0, std=0.0, unit="1/m")
        else:
            c_q_est = _est(dfit, "c_q", "1/m", "c_q_per_kg")
            c_q = c_q_est.value
        est = {ax: _est(dfit, ax, "1/s", f"{ax}_per_kg") for ax in ("a_x", "a_y")}
        for j, ax in enumerate(("a_x", "a_y")):
            rms = float(np.sqrt(np.mean(v_b[grid.train, j] ** 2)))
            if rms < MIN_AXIS_SPEED_RMS_M_S:
                other = "a_y" if ax == "a_x" else "a_x"
                refusals.append(
                    Refusal(
                        name=ax,
                        reason=f"body {'xy'[j]} speed RMS {rms:.2f} m/s in the training part "
                        f"(needs >= {MIN_AXIS_SPEED_RMS_M_S:g})",
                        kept=f"{ax} = {other} (isotropic)",
                    )
                )
                est[ax] = Estimate(
                    name=f"{ax}_per_kg", value=dfit.values[other], std=dfit.std[other], unit="1/s"
                )
        for ax in ("a_x", "a_y"):
            if est[ax].value <= 0.0:
                raise ConfigError(
                    FieldProblem(
                        f"{log.source}: {ax}",
                        est[ax].value,
                        "identified drag is not positive (drag would push along the velocity); "
                        "the segment may include wind or bad velocity",
                    )
                )
        drag = DragFit(
            a_x_per_kg=est["a_x"],
            a_y_per_kg=est["a_y"],
            accelerometer_bias_m_s2=(dfit.values["b_x"], dfit.values["b_y"]),
            c_q_per_kg=c_q_est,
            max_speed_m_s=vmax,
            quality=dfit.quality,
        )

    # --- vertical again: with s, c_q known, a_z, and the motor lag ---
    f_z = f_b[:, 2] + c_q * speed * v_b[:, 2]
    taus = [tau for tau in MOTOR_TAUS_S if tau == 0.0 or tau >= 0.5 / grid.rate_hz]
    fits = [(_thrust_fit(u, f_z, s, v_b[:, 2], grid, with_k1, with_az, tau), tau) for tau in taus]
    best, tau_best = min(fits, key=lambda ft: ft[0].quality.rms_train)
    gain = 1.0 - best.quality.rms_train / fits[0][0].quality.rms_train
    motor_tau: float | None = tau_best
    why = []
    if tau_best in (0.0, taus[-1]):
        why.append(f"the best lag {1000 * tau_best:.0f} ms is at the end of the 0-200 ms grid")
    if tau_best < 2.0 / grid.rate_hz:
        why.append(f"it is shorter than 2 samples at {grid.rate_hz:.0f} Hz")
    if gain < 0.02:
        why.append(f"it reduces the vertical residual by only {100 * gain:.1f} % (needs 2 %)")
    if why:
        motor_tau = None
        refusals.append(
            Refusal(
                name="motor_time_constant_s",
                reason="; ".join(why),
                kept="the base vehicle's motor time constant",
            )
        )
    thrust_fit = best
    k2 = _est(thrust_fit, "k2", "m/s^2")
    k1 = (
        _est(thrust_fit, "k1", "m/s^2")
        if with_k1
        else Estimate(name="k1", value=0.0, std=0.0, unit="m/s^2")
    )
    a_z = _est(thrust_fit, "a_z", "1/s", "a_z_per_kg") if with_az else None
    if a_z is not None and not (a_z.value > 0.0 and a_z.value > 3.0 * a_z.std):
        refusals.append(
            Refusal(
                name="a_z (vertical rotor drag)",
                reason=f"estimate {a_z.value:.3g} +- {3 * a_z.std:.2g} 1/s is not positive "
                "at 3 sigma",
                kept="the base vehicle's a_z",
            )
        )
        a_z = None
    u_air = u[air]
    px4_hover = None
    if log.hover_thrust is not None:
        h = log.hover_thrust.window(*grid.segment_s)
        if len(h) and np.any(np.isfinite(h.values)):
            px4_hover = float(np.nanmean(h.values))
    t_w = 4.0 * (k2.value + k1.value) / G
    monotonic = k1.value >= 0.0 and 2.0 * k2.value + k1.value > 0.0
    if not (monotonic and t_w > 1.0 and thrust_fit.quality.r2_test > 0.0):
        refusals.append(
            Refusal(
                name="thrust curve",
                reason=f"fit k2 = {k2.value:.3g}, k1 = {k1.value:.3g} m/s^2 gives thrust-to-weight "
                f"{t_w:.2f} and held-out R^2 {thrust_fit.quality.r2_test:.2f} (needs a thrust "
                f"rising with the command, T/W > 1 and R^2 > 0); vertical specific force at "
                f"{grid.rate_hz:.0f} Hz with {100 * spread:.1f} % command spread does not "
                f"determine it",
                kept="the base vehicle's rotors",
            )
        )
        return ForceFits(thrust=None, drag=drag, refusals=tuple(refusals), grid=grid)
    thrust = ThrustFit(
        k2=k2,
        k1=k1,
        a_z_per_kg=a_z,
        motor_time_constant_s=motor_tau,
        hover_command=hover_u(thrust_fit),
        thrust_to_weight=t_w,
        max_command=float(np.max(u_air)),
        px4_hover_thrust=px4_hover,
        quality=thrust_fit.quality,
    )
    return ForceFits(thrust=thrust, drag=drag, refusals=tuple(refusals), grid=grid)
