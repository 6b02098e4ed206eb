"""Calibrate the default vehicle's unknown physical parameters to Table II's Baseline column.

The paper does not publish its drone's parameters. The default vehicle stands in for it: its
unknown parameters are fitted to the **Baseline** column of Table II only (the Circle rows that
completed, 1 to 3 rad/s), so that the Compensative and Adaptive columns are predictions, not
fits. The Eight rows are held out as a check. See ``docs/reproduction.md``.

Fitted (log-parameters, box-bounded to plausible physical ranges):

- ``aero.rotor_drag_n_s_per_m[0:2]``: horizontal rotor drag a_xy [N s/m], 0.001 to 0.6;
- ``aero.quadratic_drag_n_s2_per_m2``: parasitic drag c_q [N s^2/m^2], 0.005 to 0.2.

The motor time constant and the rate-loop gains were probed and barely move the Baseline
errors (the 10 rad/s attitude loop of K_R dominates the lag, docs/paper-notes.md §1b), so they
stay at their defaults; the thrust limit is not fitted (Table II has no number at 3.5 rad/s) and is
swept instead (:func:`l1track.experiments.table2.thrust_sweep`).

Cost: sum over the rows of log(RMSE_sim / RMSE_paper)^2, noise-free flights (deterministic).

Re-run the calibration (about 3 s warm): ``python scripts/calibrate.py``.

Example:
    >>> from l1track.experiments.calibrate import apply_parameters, baseline_rmse
    >>> from l1track.vehicle.params import default_vehicle
    >>> v = apply_parameters(default_vehicle(), [0.001, 0.029])
    >>> v.aero.rotor_drag_n_s_per_m, v.aero.quadratic_drag_n_s2_per_m2
    ((0.001, 0.001, 0.1), 0.029)
    >>> [round(x, 2) for x in baseline_rmse(v, [("circle", 3.0)])]
    [0.39]
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.experiments.runner import FlightSpec, fly_many
from l1track.trajectories.library import Circle, Eight
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = [
    "BASELINE_PAPER",
    "CalibrationResult",
    "apply_parameters",
    "baseline_rmse",
    "calibrate",
]

# Table II, Baseline column (m); None = crash.
BASELINE_PAPER: dict[tuple[str, float], float | None] = {
    ("circle", 1.0): 0.039,
    ("circle", 1.5): 0.087,
    ("circle", 2.0): 0.170,
    ("circle", 2.5): 0.294,
    ("circle", 3.0): 0.338,
    ("circle", 3.5): None,
    ("eight", 1.0): 0.045,
    ("eight", 2.0): 0.287,
}
FIT_ROWS: tuple[tuple[str, float], ...] = (
    ("circle", 1.0),
    ("circle", 1.5),
    ("circle", 2.0),
    ("circle", 2.5),
    ("circle", 3.0),
)
CHECK_ROWS: tuple[tuple[str, float], ...] = (("eight", 1.0), ("eight", 2.0))
PARAMETERS = ("rotor_drag_xy_n_s_per_m", "quadratic_drag_n_s2_per_m2")
BOUNDS = ((1.0e-3, 0.6), (5.0e-3, 0.2))


def apply_parameters(vehicle: Vehicle, values: Sequence[float]) -> Vehicle:
    """The vehicle with the fitted parameters (in the order of ``PARAMETERS``) replaced."""
    a_xy, c_q = (float(v) for v in values)
    a = vehicle.aero.rotor_drag_n_s_per_m
    aero = replace(
        vehicle.aero, rotor_drag_n_s_per_m=(a_xy, a_xy, a[2]), quadratic_drag_n_s2_per_m2=c_q
    )
    return replace(vehicle, aero=aero)


def _trajectory(kind: str, omega: float) -> Circle | Eight:
    return Circle(omega_rad_s=omega) if kind == "circle" else Eight(omega_rad_s=omega)


def baseline_rmse(
    vehicle: Vehicle, rows: Sequence[tuple[str, float]], *, duration_s: float = 20.0
) -> list[float]:
    """Baseline RMSE (31) [m] of each row, noise-free; NaN when the flight crashed."""
    cfg = ControllerConfig(kind=ControllerKind.BASELINE)
    specs = [
        FlightSpec(_trajectory(k, om), vehicle=vehicle, controller=cfg, duration_s=duration_s)
        for k, om in rows
    ]
    return [float("nan") if r.crashed else r.rmse_m for r in fly_many(specs, chunk=len(specs))]


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes:
        parameters: fitted values by name (``PARAMETERS``).
        rows: per row (fit and check rows): paper and simulated RMSE [m], relative residual.
        cost: final sum of squared log residuals over the fit rows.
        evaluations: cost evaluations (each = one Baseline flight per fit row).
        wall_s: wall time [s].
    """

    parameters: dict[str, float]
    rows: list[dict[str, Any]]
    cost: float
    evaluations: int
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "parameters": dict(self.parameters),
            "rows": [dict(r) for r in self.rows],
            "cost": self.cost,
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
        }

    def table(self) -> str:
        """Residuals as a Markdown table."""
        lines = [
            "| row | used | paper [m] | simulated [m] | residual |",
            "|---|---|---|---|---|",
        ]
        for r in self.rows:
            lines.append(
                f"| {r['trajectory']} {r['omega']:g} | {r['use']} | {r['paper_m']:.3f} | "
                f"{r['sim_m']:.3f} | {100 * r['relative_residual']:+.0f} % |"
            )
        return "\n".join(lines)


def calibrate(
    *,
    start: Sequence[float] = (0.05, 0.05),
    vehicle: Vehicle | None = None,
    max_evaluations: int = 150,
) -> CalibrationResult:
    """Fit ``PARAMETERS`` of ``vehicle`` (default: the default vehicle) to the Baseline rows.

    Nelder-Mead on the log of the parameters, clipped to ``BOUNDS``.
    """
    from scipy.optimize import minimize

    base = vehicle if vehicle is not None else default_vehicle()
    paper = np.array([BASELINE_PAPER[r] for r in FIT_ROWS], dtype=float)
    lo = np.log([b[0] for b in BOUNDS])
    hi = np.log([b[1] for b in BOUNDS])
    n_eval = 0

    def values(z: np.ndarray) -> np.ndarray:
        return np.exp(np.clip(z, lo, hi))

    def cost(z: np.ndarray) -> float:
        nonlocal n_eval
        n_eval += 1
        sim = np.asarray(
            baseline_rmse(apply_parameters(base, values(z).tolist()), FIT_ROWS), dtype=float
        )
        if not np.isfinite(sim).all():
            return 1.0e3
        return float(np.sum(np.log(sim / paper) ** 2))

    t0 = time.perf_counter()
    res = minimize(
        cost,
        np.log(np.asarray(start, dtype=float)),
        method="Nelder-Mead",
        options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-5, "initial_simplex": None},
    )
    best = values(res.x)
    fitted = apply_parameters(base, best.tolist())
    rows_all = FIT_ROWS + CHECK_ROWS
    sim_all = baseline_rmse(fitted, rows_all)
    rows = []
    for (k, om), s in zip(rows_all, sim_all, strict=True):
        p = BASELINE_PAPER[(k, om)]
        assert p is not None  # fit and check rows all have a paper value
        rows.append(
            {
                "trajectory": k,
                "omega": om,
                "use": "fit" if (k, om) in FIT_ROWS else "check",
                "paper_m": p,
                "sim_m": s,
                "relative_residual": (s - p) / p if math.isfinite(s) else float("nan"),
            }
        )
    return CalibrationResult(
        parameters={name: float(v) for name, v in zip(PARAMETERS, best, strict=True)},
        rows=rows,
        cost=float(res.fun),
        evaluations=n_eval,
        wall_s=time.perf_counter() - t0,
    )


def main() -> int:
    """Run the calibration and print the parameters and residuals."""
    res = calibrate()
    print("fitted parameters (freeze these into l1track.vehicle.params.default_vehicle):")
    for k, v in res.parameters.items():
        print(f"  {k} = {v:.4g}")
    print(f"cost {res.cost:.4g} after {res.evaluations} evaluations, {res.wall_s:.1f} s")
    print(res.table())
    return 0
