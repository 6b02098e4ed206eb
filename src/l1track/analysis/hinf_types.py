"""What the H-infinity tuning of the baseline PID works on: gains, readings, the per-axis plant.

The gains of (19) (:class:`PidGains`, in the units of a :class:`GainReading`), the per-axis
position plant ``p'' = k G_att(s) u`` (:class:`AxisPlant`), and the choices of the
stabilisation scenario and of the norm (:class:`VelocityReference`, :class:`WeightRole`,
:class:`ControlSignal`, :class:`Objective`). The synthesis itself is
:mod:`l1track.analysis.hinf_tuning`; ``docs/tuning.md`` explains the choices.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from l1track.control.config import GainUnits
from l1track.vehicle.params import GRAVITY_M_S2 as G_SI

__all__ = [
    "DEFAULT_REFERENCE_FILTER_S",
    "GRAVITY_M_S2",
    "PUBLISHED_GAINS",
    "AxisPlant",
    "ControlSignal",
    "GainReading",
    "Objective",
    "PidGains",
    "VelocityReference",
    "WeightRole",
]

FloatArray = NDArray[np.float64]


GRAVITY_M_S2 = G_SI  # [m/s^2], the library's one gravity constant

#: Default T_f [s] of the filtered-derivative velocity reference (see docs/tuning.md).
DEFAULT_REFERENCE_FILTER_S = 0.1


GainReading = GainUnits
"""How PID gains are read in the synthesis: the controller's own enum
(:class:`l1track.control.config.GainUnits`, ``SI`` or ``WEIGHT_NORMALISED``); one enum for both."""


class VelocityReference(enum.Enum):
    """v_d used in the stabilisation scenario of the synthesis."""

    ZERO = "zero"  # v_d = 0: derivative on the measured velocity
    DERIVATIVE = "derivative"  # v_d = s/(T_f s + 1) p_d


class WeightRole(enum.Enum):
    """How a Table I row enters the H-infinity norm."""

    UPPER_BOUND = "upper_bound"  # makeweight(row) bounds |S| (|Q|); W = 1/makeweight(row)
    WEIGHT = "weight"  # W = makeweight(row); 1/makeweight(row) bounds |S| (|Q|)


class ControlSignal(enum.Enum):
    """The force at the output end of the control sensitivity Q."""

    DEMANDED = "demanded"  # u, the output of (19) (the paper's definition)
    DELIVERED = "delivered"  # G_att(s) u, the force after the attitude loop


class Objective(enum.Enum):
    """What the optimiser minimises."""

    MAX = "max"  # max(||W_S S||, ||W_Q Q||): two separate requirements (systune soft goals)
    STACKED = "stacked"  # ||[W_S S; W_Q Q]||: the classical mixed-sensitivity norm (hinfstruct)


@dataclass(frozen=True)
class PidGains:
    """Gains of (19), in the units of a :class:`GainReading`.

    Attributes:
        K_P: proportional gain [N/m, or 1/m per unit weight].
        K_I: integral gain [N/(m s), or 1/(m s) per unit weight].
        K_D: derivative gain [N s/m, or s/m per unit weight].
    """

    K_P: float
    K_I: float
    K_D: float

    def scaled(self, factor: float) -> PidGains:
        """All three gains multiplied by ``factor``."""
        return PidGains(self.K_P * factor, self.K_I * factor, self.K_D * factor)


#: The gains of Section VI-B, as printed (units not stated by the paper).
PUBLISHED_GAINS = PidGains(K_P=0.377, K_I=0.129, K_D=0.202)


def _check_tf(tf: control.TransferFunction, name: str) -> tuple[FloatArray, FloatArray]:
    if not isinstance(tf, control.TransferFunction) or tf.ninputs != 1 or tf.noutputs != 1:
        raise ValueError(f"{name} must be a SISO control.TransferFunction, got {tf!r}")
    if tf.isdtime(strict=True):
        raise ValueError(f"{name} must be continuous-time, got a sampled system (dt={tf.dt})")
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], dtype=np.float64)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], dtype=np.float64)), "f")
    if num.size == 0:
        raise ValueError(f"{name} is identically zero")
    if num.size > den.size:
        raise ValueError(f"{name} is improper (numerator degree > denominator degree)")
    if den.size > 1 and np.max(np.roots(den).real) >= 0.0:
        raise ValueError(f"{name} has poles in the closed right half-plane; need a stable model")
    return num / den[0], den / den[0]


@dataclass(frozen=True, kw_only=True, eq=False)
class AxisPlant:
    """Per-axis position plant ``p'' = k G_att(s) u`` of the synthesis.

    Attributes:
        mass_kg: vehicle mass m [kg] (sets k in the SI reading and the SI <-> normalised
            conversion in both readings).
        reading: units of u and of the gains.
        attitude_model: G_att(s), demanded -> delivered horizontal force [-], SISO, stable,
            proper.
        gravity_m_s2: g [m/s^2] of the weight normalisation.

    Example:
        >>> from l1track.analysis.lowfit import first_order_lag
        >>> plant = AxisPlant(mass_kg=1.0, reading=GainReading.WEIGHT_NORMALISED,
        ...                   attitude_model=first_order_lag(0.1))
        >>> plant.input_gain, plant.to_si(PUBLISHED_GAINS).K_P
        (9.81, 3.69837)
    """

    mass_kg: float  # [kg]
    reading: GainReading
    attitude_model: control.TransferFunction  # [-]
    gravity_m_s2: float = GRAVITY_M_S2  # [m/s^2]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise ValueError(f"AxisPlant.mass_kg={self.mass_kg!r} is not allowed: need > 0")
        if not (math.isfinite(self.gravity_m_s2) and self.gravity_m_s2 > 0.0):
            raise ValueError(
                f"AxisPlant.gravity_m_s2={self.gravity_m_s2!r} is not allowed: need > 0"
            )
        if not isinstance(self.reading, GainReading):
            raise ValueError(f"AxisPlant.reading={self.reading!r} must be a GainReading")
        _check_tf(self.attitude_model, "AxisPlant.attitude_model")

    @property
    def input_gain(self) -> float:
        """k in ``p'' = k G_att u``: 1/m [1/kg] (SI) or g [m/s^2] (weight-normalised)."""
        if self.reading is GainReading.SI:
            return 1.0 / self.mass_kg
        return self.gravity_m_s2

    @property
    def weight_n(self) -> float:
        """m g [N], the unit of u in the weight-normalised reading."""
        return self.mass_kg * self.gravity_m_s2

    def transfer_function(self) -> control.TransferFunction:
        """P(s) = k G_att(s) / s^2, from u (reading units) to position [m]."""
        return self.input_gain * self.attitude_model * control.tf([1.0], [1.0, 0.0, 0.0])

    def to_si(self, gains: PidGains) -> PidGains:
        """Gains in this plant's reading -> SI gains (N/m, N/(m s), N s/m)."""
        if self.reading is GainReading.SI:
            return gains
        return gains.scaled(self.weight_n)

    def to_normalised(self, gains: PidGains) -> PidGains:
        """Gains in this plant's reading -> weight-normalised gains (SI gain / (m g))."""
        if self.reading is GainReading.WEIGHT_NORMALISED:
            return gains
        return gains.scaled(1.0 / self.weight_n)
