"""Reproduce Table II and Figures 1-3 of the paper, plus a speed envelope and a T/W sweep.

``reproduce()`` identifies the Compensative feed-forward (Nelder-Mead on Circle 1 rad/s), flies
all eight rows with each controller ``repeats`` times with different motion-capture noise
seeds, takes the median as the paper does, and marks crashes; with ``out_dir`` it writes the
table and a report (:mod:`l1track.experiments.table2_report` formats and writes them);
``l1track.plotting.figures.write_reproduction`` adds the figures. See
``docs/reproduction.md`` for what it shows and why.

Example (a reduced run; the full one is ``l1track reproduce``):
    >>> from l1track.experiments.table2 import reproduce
    >>> res = reproduce(repeats=1, rows=[("circle", 2.0)], progress=False, extras=False)
    >>> row = res.to_dict()["rows"][0]
    >>> row["adaptive"]["rmse_m"] < row["baseline"]["rmse_m"]
    True
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from l1track.control.config import AttitudeGains, ControllerConfig, ControllerKind, L1Params
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult
from l1track.engine.simulate import simulate
from l1track.experiments.identify import IdentificationResult, compensative_config, identify_drag
from l1track.experiments.runner import FlightSpec, fly_many
from l1track.trajectories.library import Circle, Eight
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = [
    "ADAPTATION_GAIN",
    "PAPER",
    "ROWS",
    "RowResult",
    "Table2Result",
    "controllers",
    "hover_gain_scan",
    "reproduce",
    "speed_envelope",
    "thrust_sweep",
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


def trajectory_for(row: Row) -> Circle | Eight:
    """The Table II trajectory of a row (radius 1 m, 1 m above ground, hover 2 s, ramp 3 s)."""
    kind, omega = row
    return Circle(omega_rad_s=omega) if kind == "circle" else Eight(omega_rad_s=omega)


def controllers(identification: IdentificationResult | None) -> dict[str, ControllerConfig]:
    """The flown controllers by column name (the Compensative one needs the identification)."""
    adaptive = ControllerConfig(kind=ControllerKind.ADAPTIVE, l1=L1Params())
    out = {"baseline": ControllerConfig(kind=ControllerKind.BASELINE)}
    if identification is not None:
        out["compensative"] = compensative_config(identification.feedforward)
    out["adaptive"] = adaptive
    out["adaptive_wp"] = replace(adaptive, attitude=AttitudeGains(use_planned_rate=True))
    out["adaptive_wn20"] = ControllerConfig(
        kind=ControllerKind.ADAPTIVE, l1=L1Params.weight_normalised(WN_ADAPTATION_GAIN)
    )
    return out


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


class _Progress:
    """A rich progress bar over flights (or nothing)."""

    def __init__(self, enabled: bool, total: int) -> None:
        self._bar: Any = None
        self._task: Any = None
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

            self._bar = Progress(
                "[progress.description]{task.description}",
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task("flights", total=total)

    def stage(self, text: str) -> None:
        if self._bar is not None:
            self._bar.update(self._task, description=text)

    def advance(self, k: int) -> None:
        if self._bar is not None:
            self._bar.advance(self._task, k)

    def grow(self, k: int) -> None:
        if self._bar is not None:
            total = self._bar.tasks[0].total or 0
            self._bar.update(self._task, total=total + k)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


def hover_gain_scan(
    gains: Sequence[float] = (100.0, 300.0, 1000.0, 2000.0, 4000.0, 10000.0),
    *,
    vehicle: Vehicle | None = None,
    seeds: Sequence[int] = (0, 1, 2),
    on_done: Callable[[int], None] | None = None,
) -> list[dict[str, float]]:
    """Hover under motion-capture noise for each adaptation gain Gamma_SI: RMSE and max tilt.

    The limit cycle of the L1 loop with the attitude lag (a Hopf instability, D3) shows as a
    jump of the hover RMSE and tilt.
    """
    from l1track.trajectories.library import Hover

    specs = [
        FlightSpec(
            Hover(),
            unsafe=True,  # the scan crosses the limit-cycle onset on purpose
            vehicle=vehicle,
            controller=ControllerConfig(
                kind=ControllerKind.ADAPTIVE, l1=replace(L1Params(), adaptation_gain=float(g))
            ),
            noise=Noise.mocap(),
            seed=s,
            rmse_window_s=(5.0, 20.0),
        )
        for g in gains
        for s in seeds
    ]
    res = fly_many(specs, chunk=len(seeds) * 2, on_done=on_done)
    out = []
    for i, g in enumerate(gains):
        part = res[i * len(seeds) : (i + 1) * len(seeds)]
        out.append(
            {
                "adaptation_gain": float(g),
                "rmse_m": float(np.median([r.rmse_m for r in part])),
                "max_tilt_deg": float(np.degrees(max(r.max_tilt_rad for r in part))),
                "saturation_fraction": float(np.median([r.saturation_fraction for r in part])),
            }
        )
    return out


def speed_envelope(
    configs: dict[str, ControllerConfig],
    *,
    omegas: Sequence[float] = tuple(np.round(np.arange(0.5, 4.51, 0.25), 2)),
    vehicle: Vehicle | None = None,
    seed: int = 0,
    on_done: Callable[[int], None] | None = None,
) -> dict[str, list[tuple[float, float, bool, float]]]:
    """RMSE against Omega on the Circle for each controller: (Omega, RMSE, crashed, sat)."""
    specs = [
        FlightSpec(
            Circle(omega_rad_s=float(o)),
            vehicle=vehicle,
            controller=cfg,
            noise=Noise.mocap(),
            seed=seed,
        )
        for cfg in configs.values()
        for o in omegas
    ]
    res = fly_many(specs, chunk=12, on_done=on_done)
    out: dict[str, list[tuple[float, float, bool, float]]] = {}
    n = len(omegas)
    for i, k in enumerate(configs):
        out[k] = [
            (float(o), float(r.rmse_m), r.crashed, r.saturation_fraction)
            for o, r in zip(omegas, res[i * n : (i + 1) * n], strict=True)
        ]
    return out


def vehicle_with_thrust_to_weight(vehicle: Vehicle, thrust_to_weight: float) -> Vehicle:
    """The vehicle with the maximum rotor speed set for a thrust-to-weight ratio."""
    r = vehicle.rotors
    t_max = thrust_to_weight * vehicle.weight_n / (4.0 * vehicle.control_effectiveness)
    w_max = math.sqrt(t_max / r.thrust_coeff_n_per_rad2_s2)
    return replace(vehicle, rotors=replace(r, speed_max_rad_s=w_max))


def thrust_sweep(
    configs: dict[str, ControllerConfig],
    *,
    ratios: Sequence[float] = (1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2),
    omega_rad_s: float = 3.5,
    vehicle: Vehicle | None = None,
    seeds: Sequence[int] = (0, 1, 2),
    on_done: Callable[[int], None] | None = None,
) -> dict[str, list[tuple[float, float, bool, float]]]:
    """Circle ``omega_rad_s`` per thrust-to-weight ratio: (T/W, RMSE, crashed, sat).

    Each point is the Table II rule over ``seeds``: median RMSE, crashed by majority.
    """
    base = vehicle if vehicle is not None else default_vehicle()
    specs = [
        FlightSpec(
            Circle(omega_rad_s=omega_rad_s),
            vehicle=vehicle_with_thrust_to_weight(base, tw),
            controller=cfg,
            noise=Noise.mocap(),
            seed=s,
        )
        for cfg in configs.values()
        for tw in ratios
        for s in seeds
    ]
    res = fly_many(specs, chunk=12, on_done=on_done)
    out: dict[str, list[tuple[float, float, bool, float]]] = {}
    n, k = len(ratios), len(seeds)
    for i, name in enumerate(configs):
        vals = []
        for j, tw in enumerate(ratios):
            start = (i * n + j) * k
            cell = Cell.from_results(res[start : start + k])
            vals.append((float(tw), cell.rmse_m, cell.crashed, cell.saturation_fraction))
        out[name] = vals
    return out


def reproduce(
    *,
    repeats: int = 3,
    rows: Sequence[Row] = ROWS,
    out_dir: str | Path | None = None,
    progress: bool = True,
    extras: bool = True,
    figures: bool = True,
    vehicle: Vehicle | None = None,
) -> Table2Result:
    """Identify, fly Table II, and (with ``out_dir``) write the table, CSV, JSON and report.

    The figures are drawn by the plotting layer (the architecture keeps experiments free of
    matplotlib): :func:`l1track.plotting.figures.write_reproduction` writes them and the
    report that shows them; ``l1track reproduce`` does both.

    Args:
        repeats: flights per cell, noise seeds 0..repeats-1 (the paper: 3, median).
        rows: (trajectory, Omega) rows to fly (default all eight).
        out_dir: write table2.md, table2.csv, table2.json and report.md here.
        progress: show a rich progress bar.
        extras: also fly the speed envelope, the thrust-to-weight sweep and the hover gain
            scan (their figures need them).
        figures: also fly the logged Circle 3 and 3.5 flights of Figs. 1-3 (``flights``).
        vehicle: the plant (default vehicle).

    Returns:
        A :class:`Table2Result`.
    """
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    rows = [(str(k), float(o)) for k, o in rows]
    for r in rows:
        if r not in PAPER:
            raise ValueError(f"row {r} is not a Table II row; choose from {list(ROWS)}")
    t0 = time.perf_counter()
    veh = vehicle if vehicle is not None else default_vehicle()
    n_table = len(rows) * len(COLUMNS) * repeats
    bar = _Progress(progress, n_table + 60)
    bar.stage("identify (Nelder-Mead)")
    ident = identify_drag(vehicle=veh)
    bar.advance(60)
    cfgs = controllers(ident)
    specs = [
        FlightSpec(trajectory_for(r), vehicle=veh, controller=cfgs[c], noise=Noise.mocap(), seed=s)
        for r in rows
        for c in COLUMNS
        for s in range(repeats)
    ]
    bar.stage("Table II")
    res = fly_many(specs, chunk=12, on_done=bar.advance)
    results: list[RowResult] = []
    i = 0
    for r in rows:
        cells = {}
        for c in COLUMNS:
            cells[c] = Cell.from_results(res[i : i + repeats])
            i += repeats
        results.append(RowResult(trajectory=r[0], omega=r[1], cells=cells))
    envelope: dict[str, list[tuple[float, float, bool, float]]] = {}
    thrust: dict[str, list[tuple[float, float, bool, float]]] = {}
    scan: list[dict[str, float]] = []
    if extras:
        main3 = {k: cfgs[k] for k in ("baseline", "compensative", "adaptive", "adaptive_wn20")}
        n_env = 17 * len(main3)
        bar.grow(n_env + 24 * len(main3) + 18)
        bar.stage("speed envelope")
        envelope = speed_envelope(main3, vehicle=veh, on_done=bar.advance)
        bar.stage("thrust-to-weight sweep")
        thrust = thrust_sweep(main3, vehicle=veh, on_done=bar.advance)
        bar.stage("hover gain scan")
        scan = hover_gain_scan(vehicle=veh, on_done=bar.advance)
    logged: dict[float, dict[str, FlightResult]] = {}
    if figures:
        bar.stage("flights for Figs. 1-3")
        for om in (3.0, 3.5):
            logged[om] = {
                k: simulate(
                    Circle(omega_rad_s=om), vehicle=veh, controller=cfgs[k], noise=Noise.mocap()
                )
                for k in ("baseline", "compensative", "adaptive")
            }
    bar.stage("done")
    bar.close()
    out = Table2Result(
        rows=results,
        identification=ident,
        repeats=repeats,
        wall_s=time.perf_counter() - t0,
        vehicle=veh,
        envelope=envelope,
        thrust=thrust,
        gain_scan=scan,
        flights=logged,
    )
    if out_dir is not None:
        # the writer imports this module's result types, so it is imported when needed
        from l1track.experiments.table2_report import write_outputs

        out = write_outputs(out, Path(out_dir))
    return out
