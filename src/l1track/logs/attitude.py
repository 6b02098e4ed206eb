"""Attitude response per axis from a log (setpoint tilt -> tilt), the low-order model of ``tune``.

``tune`` (``experiments/tuning.py``) identifies a first-order-plus-delay model
``K exp(-T s) / (tau s + 1)`` of the attitude loop by flying the simulated vehicle; here the
same structure (``analysis/lowfit.py:fit_low_order``) is fitted to the logged roll and pitch
setpoints (``vehicle_attitude_setpoint``) and the logged attitude, per axis, on the longest
airborne run of the segment resampled uniformly at the slower of the two topics' rates. Roll
and pitch are the tilts of the thrust axis in the heading frame (:func:`tilt_angles`).

Held out: the model is fitted on the first 70 % of the run, then simulated over the whole run
with those parameters; its R^2 on the last 30 % is the held-out quality (reference model: the
attitude equals its setpoint, ``y = u``).

An axis is refused, with the reason, when its setpoint RMS is below 1 degree (no excitation),
when the fitted tau + T is shorter than two samples (the sample rate cannot resolve it), or when
the held-out R^2 is below 0.5. A tau or T that ends on its bound is not a refusal: a lag and a
delay of similar size fit such a record equally well (the same holds for ``tune``'s own fit,
tau = 1 ms and T = 97 ms on the default vehicle); their sum ``effective_lag_s`` is what the
record determines, and :attr:`AttitudeAxisFit.note` says so.

Example (``tune`` fits 97 ms to the default vehicle's loop):
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.logs.simlog import log_from_simulation
    >>> from l1track.trajectories.library import Eight
    >>> log = log_from_simulation(simulate(Eight(omega_rad_s=1.5), duration_s=12.0))
    >>> [(a.axis, a.identified, round(a.effective_lag_s, 2)) for a in fit_attitude(log)]
    [('roll', True, 0.09), ('pitch', True, 0.1)]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from l1track.analysis.lowfit import LowOrderFit, ModelStructure, fit_low_order, simulate_low_order
from l1track.logs.estimate import Refusal
from l1track.logs.flightlog import FlightLog
from l1track.logs.linfit import FitQuality, r_squared
from l1track.logs.phases import MIN_TILT_EXCITATION_RAD, flight_phases

__all__ = ["AttitudeAxisFit", "fit_attitude", "tilt_angles"]

FloatArray = NDArray[np.float64]
MIN_HELD_OUT_R2 = 0.5


@dataclass(frozen=True, kw_only=True)
class AttitudeAxisFit:
    """One axis: the fit and its held-out quality, or the refusal.

    Attributes:
        axis: ``"roll"`` or ``"pitch"`` (about body x / y, FLU).
        fit: the first-order-plus-delay model (None when refused before fitting).
        quality: held-out quality (None when not fitted).
        refusal: why the axis is not identified (None when it is).
        setpoint_rms_rad: excitation, RMS of the setpoint about its mean [rad].
        rate_hz: sample rate used [Hz].
    """

    axis: str
    fit: LowOrderFit | None
    quality: FitQuality | None
    refusal: Refusal | None
    setpoint_rms_rad: float
    rate_hz: float

    @property
    def effective_lag_s(self) -> float | None:
        """tau + T [s], the lag the record determines (None when not fitted)."""
        if self.fit is None:
            return None
        return float((self.fit.time_constant_s or 0.0) + self.fit.delay_s)

    @property
    def note(self) -> str:
        """Which parameters ended on a bound, and what that means ('' if none)."""
        if self.fit is None or not self.fit.parameters_at_bounds:
            return ""
        return (
            f"{', '.join(self.fit.parameters_at_bounds)} on a search bound: lag and delay are "
            f"not separable here, their sum {1000 * (self.effective_lag_s or 0.0):.0f} ms is"
        )

    @property
    def identified(self) -> bool:
        """True when the axis has an accepted model."""
        return self.refusal is None and self.fit is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "axis": self.axis,
            "identified": self.identified,
            "model": None if self.fit is None else self.fit.to_dict(),
            "quality": None if self.quality is None else self.quality.to_dict(),
            "refusal": None if self.refusal is None else self.refusal.to_dict(),
            "effective_lag_s": self.effective_lag_s,
            "note": self.note,
            "setpoint_rms_deg": float(np.rad2deg(self.setpoint_rms_rad)),
            "rate_hz": self.rate_hz,
        }


def tilt_angles(quat_wb: FloatArray, yaw_rad: FloatArray) -> FloatArray:
    """Roll and pitch as tilts of the thrust axis in the heading frame of ``yaw_rad``, (N, 2) [rad].

    ``roll = asin(-b3 . h_left)``, ``pitch = asin(b3 . h_forward)`` with ``h`` the level axes
    at the vehicle's heading: the Euler roll and pitch for small tilts, without their coupling
    through yaw at large ones. Setpoint and attitude use the same (the vehicle's) heading.
    """
    b3 = Rotation.from_quat(quat_wb).as_matrix()[:, :, 2]
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    roll = np.arcsin(np.clip(-(-s * b3[:, 0] + c * b3[:, 1]), -1.0, 1.0))
    pitch = np.arcsin(np.clip(c * b3[:, 0] + s * b3[:, 1], -1.0, 1.0))
    return np.stack([roll, pitch], axis=1)


def _longest_run(t: FloatArray, keep: NDArray[np.bool_]) -> tuple[int, int]:
    best, start = (0, 0), None
    for i, k in enumerate(np.append(keep, False)):
        if k and start is None:
            start = i
        elif not k and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    return best


def fit_attitude(
    log: FlightLog, segment: tuple[float, float] | None = None
) -> list[AttitudeAxisFit]:
    """Fit roll and pitch (setpoint -> attitude) of ``log``; refusals carry their reason.

    Returns:
        Two :class:`AttitudeAxisFit` (roll, pitch); both refused when the log has no
        attitude setpoint or no airborne run of at least 40 samples.
    """
    names = ("roll", "pitch")
    if log.quat_wb is None or log.quat_sp_wb is None:
        r = Refusal(name="attitude model", reason="the log has no attitude setpoint")
        return [
            AttitudeAxisFit(
                axis=a, fit=None, quality=None, refusal=r, setpoint_rms_rad=0.0, rate_hz=0.0
            )
            for a in names
        ]
    rate = min(log.quat_wb.rate_hz, log.quat_sp_wb.rate_hz)
    t_lo = max(log.quat_wb.t_s[0], log.quat_sp_wb.t_s[0])
    t_hi = min(log.quat_wb.t_s[-1], log.quat_sp_wb.t_s[-1])
    if segment is not None:
        t_lo, t_hi = max(t_lo, segment[0]), min(t_hi, segment[1])
    t = np.arange(t_lo, t_hi, 1.0 / rate) if rate > 0 and t_hi > t_lo else np.zeros(0)
    keep = np.zeros(t.size, dtype=bool)
    for a, b in flight_phases(log).airborne:
        keep |= (t >= a) & (t <= b)
    i0, i1 = _longest_run(t, keep)
    if i1 - i0 < 40:
        r = Refusal(
            name="attitude model",
            reason=f"longest airborne run has {i1 - i0} samples at {rate:.0f} Hz (needs 40)",
        )
        return [
            AttitudeAxisFit(
                axis=a, fit=None, quality=None, refusal=r, setpoint_rms_rad=0.0, rate_hz=rate
            )
            for a in names
        ]
    t = t[i0:i1]

    def unit(q: FloatArray) -> FloatArray:
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    q_att = unit(log.quat_wb.at(t))
    yaw = Rotation.from_quat(q_att).as_euler("ZYX")[:, 0]
    sp = tilt_angles(unit(log.quat_sp_wb.at(t)), yaw)
    att = tilt_angles(q_att, yaw)
    dt = 1.0 / rate
    k = int(0.7 * t.size)
    out = []
    for j, axis in enumerate(names):
        u, y = sp[:, j], att[:, j]
        rms = float(np.std(u))
        refusal = None
        fit = None
        quality = None
        if rms < MIN_TILT_EXCITATION_RAD:
            refusal = Refusal(
                name=f"attitude {axis}",
                reason=f"setpoint RMS {np.rad2deg(rms):.2f} deg (needs >= "
                f"{np.rad2deg(MIN_TILT_EXCITATION_RAD):.0f} deg): too little excitation",
            )
        else:
            fit = fit_low_order(
                t[:k], u[:k], y[:k], structure=ModelStructure.FIRST_ORDER, with_delay=True
            )
            sim = simulate_low_order(t, u, fit, y0=float(y[0]))
            quality = FitQuality(
                r2_train=r_squared(y[:k], sim[:k]),
                r2_test=r_squared(y[k:], sim[k:]),
                rms_train=float(np.sqrt(np.mean((y[:k] - sim[:k]) ** 2))),
                rms_test=float(np.sqrt(np.mean((y[k:] - sim[k:]) ** 2))),
                rms_reference_test=float(np.sqrt(np.mean((y[k:] - u[k:]) ** 2))),
                n_train=k,
                n_test=int(t.size - k),
                held_out_s=((float(t[k]), float(t[-1])),),
            )
            tau = fit.time_constant_s or 0.0
            if tau + fit.delay_s < 2.0 * dt:
                refusal = Refusal(
                    name=f"attitude {axis}",
                    reason=f"fitted tau + delay = {1000 * (tau + fit.delay_s):.0f} ms is shorter "
                    f"than 2 samples at {rate:.0f} Hz: the rate cannot resolve the response",
                )
            elif quality.r2_test < MIN_HELD_OUT_R2:
                refusal = Refusal(
                    name=f"attitude {axis}",
                    reason=f"held-out R^2 {quality.r2_test:.2f} (needs >= {MIN_HELD_OUT_R2})",
                )
        out.append(
            AttitudeAxisFit(
                axis=axis,
                fit=fit,
                quality=quality,
                refusal=refusal,
                setpoint_rms_rad=rms,
                rate_hz=rate,
            )
        )
    return out
