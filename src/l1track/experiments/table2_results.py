"""What the Table II reproduction measured: the rows, the paper's numbers and the result types.

:mod:`l1track.experiments.table2` flies and fills these; :mod:`l1track.experiments.table2_report`
formats them. Both import this module and it imports neither, so there is no import cycle.
The names are re-exported from :mod:`l1track.experiments.table2`.

Example:
    >>> from l1track.experiments.table2_results import PAPER, ROWS
    >>> len(ROWS), PAPER[("circle", 2.0)]["adaptive"]
    (8, 0.047)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from l1track.control.config import L1Params
from l1track.engine.results import FlightResult
from l1track.experiments.identify import IdentificationResult
from l1track.vehicle.params import Vehicle

__all__ = [
    "ADAPTATION_GAIN",
    "COLUMNS",
    "LABELS",
    "PAPER",
    "PAPER_ADAPTATION_GAIN",
    "ROWS",
    "WN_ADAPTATION_GAIN",
    "Cell",
    "Row",
    "RowResult",
    "Table2Result",
]

Row = tuple[str, float]
ROWS: tuple[Row, ...] = (
    ("circle", 1.0),
    ("circle", 1.5),
    ("circle", 2.0),
    ("circle", 2.5),
    ("circle", 3.0),
    ("circle", 3.5),
    ("eight", 1.0),
    ("eight", 2.0),
)
# Table II (m); None = crash (the x marks).
PAPER: dict[Row, dict[str, float | None]] = {
    ("circle", 1.0): {"baseline": 0.039, "compensative": 0.019, "adaptive": 0.041},
    ("circle", 1.5): {"baseline": 0.087, "compensative": 0.041, "adaptive": 0.058},
    ("circle", 2.0): {"baseline": 0.170, "compensative": 0.112, "adaptive": 0.047},
    ("circle", 2.5): {"baseline": 0.294, "compensative": 0.205, "adaptive": 0.087},
    ("circle", 3.0): {"baseline": 0.338, "compensative": 0.268, "adaptive": 0.085},
    ("circle", 3.5): {"baseline": None, "compensative": None, "adaptive": 0.132},
    ("eight", 1.0): {"baseline": 0.045, "compensative": 0.050, "adaptive": 0.041},
    ("eight", 2.0): {"baseline": 0.287, "compensative": 0.233, "adaptive": 0.169},
}
# The Adaptive column flies the library default, the paper's tuning read literally
# (Gamma_SI = 100; docs/decisions.md D3); the earlier default, Gamma = 20 in the
# weight-normalised reading (Gamma_SI = 1,925 on 1 kg), is flown as "adaptive_wn20".
ADAPTATION_GAIN = L1Params().gamma[0]  # the library default, SI
PAPER_ADAPTATION_GAIN = L1Params.paper().gamma[0]
WN_ADAPTATION_GAIN = 20.0
COLUMNS = ("baseline", "compensative", "adaptive", "adaptive_wp", "adaptive_wn20")
LABELS = {
    "baseline": "Baseline",
    "compensative": "Compensative",
    "adaptive": f"Adaptive (paper, Γ_SI={ADAPTATION_GAIN:g})",
    "adaptive_wp": f"Adaptive + ω_p (Γ_SI={ADAPTATION_GAIN:g})",
    "adaptive_wn20": f"Adaptive, Γ={WN_ADAPTATION_GAIN:g} weight-normalised",
}


@dataclass(frozen=True)
class Cell:
    """One controller on one row: median over the repeats."""

    rmse_m: float
    crashed: bool
    saturation_fraction: float
    rmse_each_m: tuple[float, ...]
    crashed_each: tuple[bool, ...]

    @classmethod
    def from_results(cls, results: Sequence[FlightResult]) -> Cell:
        """Median RMSE of the completed repeats; crashed when most repeats crashed."""
        crashed = tuple(r.crashed for r in results)
        rmse = tuple(float(r.rmse_m) for r in results)
        ok = [x for x, c in zip(rmse, crashed, strict=True) if not c and math.isfinite(x)]
        is_crash = sum(crashed) * 2 > len(crashed)
        return cls(
            rmse_m=float(np.median(ok)) if ok and not is_crash else float("nan"),
            crashed=is_crash,
            saturation_fraction=float(np.median([r.saturation_fraction for r in results])),
            rmse_each_m=rmse,
            crashed_each=crashed,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``rmse_m`` null when crashed)."""
        return {
            "rmse_m": None if not math.isfinite(self.rmse_m) else self.rmse_m,
            "crashed": self.crashed,
            "saturation_fraction": self.saturation_fraction,
            "rmse_each_m": [None if not math.isfinite(x) else x for x in self.rmse_each_m],
            "crashed_each": list(self.crashed_each),
        }


@dataclass(frozen=True)
class RowResult:
    """One Table II row: a :class:`Cell` per column."""

    trajectory: str
    omega: float
    cells: dict[str, Cell]

    def improvement_pct(self, column: str) -> float | None:
        """100 (1 - RMSE_column / RMSE_baseline), None when either crashed."""
        b = self.cells["baseline"]
        c = self.cells.get(column)
        if c is None or b.crashed or c.crashed or not (b.rmse_m > 0):
            return None
        return 100.0 * (1.0 - c.rmse_m / b.rmse_m)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: the issue's shape plus improvements."""
        d: dict[str, Any] = {"trajectory": self.trajectory, "omega": self.omega}
        for k, c in self.cells.items():
            d[k] = c.to_dict()
        d["improvement_pct"] = {k: self.improvement_pct(k) for k in self.cells if k != "baseline"}
        return d


@dataclass(frozen=True)
class Table2Result:
    """Everything ``reproduce`` measured."""

    rows: list[RowResult]
    identification: IdentificationResult
    repeats: int
    wall_s: float
    vehicle: Vehicle
    envelope: dict[str, list[tuple[float, float, bool, float]]] = field(default_factory=dict)
    thrust: dict[str, list[tuple[float, float, bool, float]]] = field(default_factory=dict)
    gain_scan: list[dict[str, float]] = field(default_factory=list)
    figures: dict[str, str] = field(default_factory=dict)
    checks: dict[str, dict[str, Any]] = field(default_factory=dict)
    out_dir: str | None = None
    flights: dict[float, dict[str, FlightResult]] = field(default_factory=dict, repr=False)

    def row(self, trajectory: str, omega: float) -> RowResult:
        """The row for (trajectory, Omega)."""
        for r in self.rows:
            if r.trajectory == trajectory and abs(r.omega - omega) < 1e-9:
                return r
        raise KeyError((trajectory, omega))

    def to_dict(self) -> dict[str, Any]:
        """JSON shape of issue 4: ``rows``, ``paper``, ``wall_s`` (+ settings and extras)."""
        return {
            "rows": [r.to_dict() for r in self.rows],
            "paper": [
                {
                    "trajectory": k,
                    "omega": om,
                    **{c: {"rmse_m": v, "crashed": v is None} for c, v in PAPER[(k, om)].items()},
                }
                for k, om in ROWS
            ],
            "wall_s": self.wall_s,
            "repeats": self.repeats,
            "checks": self.checks,
            "identification": self.identification.to_dict(),
            "adaptation_gain": ADAPTATION_GAIN,
            "paper_adaptation_gain": PAPER_ADAPTATION_GAIN,
            "vehicle": {
                "thrust_to_weight": self.vehicle.thrust_to_weight,
                "rotor_drag_n_s_per_m": list(self.vehicle.aero.rotor_drag_n_s_per_m),
                "quadratic_drag_n_s2_per_m2": self.vehicle.aero.quadratic_drag_n_s2_per_m2,
            },
            "speed_envelope": {
                k: [
                    {"omega": o, "rmse_m": _num(e), "crashed": c, "saturation_fraction": s}
                    for o, e, c, s in v
                ]
                for k, v in self.envelope.items()
            },
            "thrust_sweep": {
                k: [
                    {
                        "thrust_to_weight": o,
                        "rmse_m": _num(e),
                        "crashed": c,
                        "saturation_fraction": s,
                    }
                    for o, e, c, s in v
                ]
                for k, v in self.thrust.items()
            },
            "hover_gain_scan": self.gain_scan,
            "figures": self.figures,
            "out_dir": self.out_dir,
        }


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)
