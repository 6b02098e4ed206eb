"""Reproduce Table II and Figures 1-3 of the paper, plus a speed envelope and a T/W sweep.

``reproduce()`` identifies the Compensative feed-forward (Nelder-Mead on Circle 1 rad/s), flies
all eight rows with each controller ``repeats`` times with different motion-capture noise
seeds, takes the median as the paper does, and marks crashes; with ``out_dir`` it writes the
table and a report (:mod:`l1track.experiments.table2_report` formats and writes them; the
result types and the paper's numbers live in :mod:`l1track.experiments.table2_results` and
are re-exported here);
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
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from l1track.control.config import AttitudeGains, ControllerConfig, ControllerKind, L1Params
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult
from l1track.engine.simulate import simulate
from l1track.experiments.identify import IdentificationResult, compensative_config, identify_drag
from l1track.experiments.progress import ProgressBar
from l1track.experiments.runner import FlightSpec, fly_many
from l1track.experiments.table2_report import write_outputs
from l1track.experiments.table2_results import (
    ADAPTATION_GAIN,
    COLUMNS,
    LABELS,
    PAPER,
    PAPER_ADAPTATION_GAIN,
    ROWS,
    WN_ADAPTATION_GAIN,
    Cell,
    Row,
    RowResult,
    Table2Result,
)
from l1track.trajectories.library import Circle, Eight
from l1track.vehicle.params import Vehicle, default_vehicle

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
    "controllers",
    "hover_gain_scan",
    "reproduce",
    "speed_envelope",
    "thrust_sweep",
]


def column_checks(
    configs: dict[str, ControllerConfig], vehicle: Vehicle
) -> dict[str, dict[str, Any]]:
    """``l1track check``'s verdict for each column's controller on the reproduction vehicle.

    The delay margin is the attitude-lag loop's: with the L1 law for the adaptive columns, of
    the PID alone for the others.
    """
    from l1track.analysis.design_checks import axis_loop_from_config, check_configuration
    from l1track.analysis.lag_loop import analyse_axis_loop

    out: dict[str, dict[str, Any]] = {}
    for name, cfg in configs.items():
        rep = check_configuration(vehicle, cfg)
        lag = analyse_axis_loop(axis_loop_from_config(vehicle, cfg))
        adaptive = cfg.kind is ControllerKind.ADAPTIVE
        out[name] = {
            "passed": rep.passed,
            "failed": [c.name.value for c in rep.failed()],
            "delay_margin_s": lag.delay_margin_s if adaptive else lag.baseline_delay_margin_s,
        }
    return out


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
    bar = ProgressBar(enabled=progress, total=n_table + 60, description="flights")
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
        checks=column_checks(cfgs, veh),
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
        out = write_outputs(out, Path(out_dir))
    return out
