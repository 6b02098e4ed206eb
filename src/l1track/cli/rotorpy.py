"""RotorPy on the command line: ``fly --plant rotorpy`` and ``compare-rotorpy``.

Both need the optional extra ``l1track[rotorpy]``; without it they exit 2 with one line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from l1track.cli import UsageError, _writable_dir

__all__ = ["add_fly_rotorpy_flags", "fly_in_rotorpy", "refuse_rotorpy_flags", "register"]

_FLAGS = ("wind", "wind_velocity", "sim_rate", "abstraction")


def _require() -> None:
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        raise UsageError(
            "--plant rotorpy: RotorPy is not installed (pip install l1track[rotorpy])"
        ) from None


def add_fly_rotorpy_flags(p: argparse.ArgumentParser) -> None:
    """The flags of ``fly`` that only ``--plant rotorpy`` reads."""
    from l1track.interop.rotorpy import SUPPORTED_ABSTRACTIONS, WIND_MODELS

    g = p.add_argument_group("--plant rotorpy")
    g.add_argument("--wind", choices=WIND_MODELS, default=None, help="RotorPy wind model (none)")
    g.add_argument(
        "--wind-velocity",
        type=float,
        nargs=3,
        metavar=("WX", "WY", "WZ"),
        default=None,
        help="constant wind, sinusoid amplitudes or ladder bounds [m/s] (3 0 0)",
    )
    g.add_argument("--sim-rate", type=float, default=None, help="RotorPy sim_rate [Hz] (500)")
    g.add_argument(
        "--abstraction",
        choices=SUPPORTED_ABSTRACTIONS,
        default=None,
        help="RotorPy control abstraction (cmd_motor_speeds)",
    )


def refuse_rotorpy_flags(args: argparse.Namespace) -> None:
    """RotorPy flags on ``--plant l1track`` are a usage error (they would be ignored)."""
    for name in _FLAGS:
        if getattr(args, name, None) is not None:
            flag = "--" + name.replace("_", "-")
            raise UsageError(f"fly: {flag} needs --plant rotorpy")


def fly_in_rotorpy(
    args: argparse.Namespace, cfg: Any, ctrl: Any, traj: Any, duration: float, seed: int
) -> int:
    """``fly --plant rotorpy``: the same flight in RotorPy's Multirotor, aerodynamics on.

    The plant is RotorPy's own parameter file for ``--vehicle hummingbird|crazyflie``, else the
    l1track vehicle converted by ``quad_params_from_vehicle``; the controller's model is the
    l1track vehicle. ``--noise mocap`` flies on RotorPy's motion-capture measurement.
    """
    _require()
    from l1track.interop import rotorpy as rp

    name = cfg.vehicle.name
    qp = rp.load_quad_params(name) if name in rp.ROTORPY_VEHICLES else None
    if qp is None:
        qp = rp.quad_params_from_vehicle(cfg.vehicle)
    abstraction = args.abstraction or "cmd_motor_speeds"
    sim_rate = args.sim_rate if args.sim_rate is not None else 500.0
    controller = rp.L1TrackControl(
        cfg.vehicle, ctrl, sim_rate=sim_rate, control_abstraction=abstraction
    )
    wind = rp.make_wind(args.wind or "none", tuple(args.wind_velocity or (3.0, 0.0, 0.0)))
    steady = float(getattr(traj, "steady_start_s", 0.0))
    start = steady + cfg.flight.settle_s
    if duration <= start:
        from l1track.validation import ConfigError, FieldProblem

        raise ConfigError(
            FieldProblem(
                "duration_s",
                float(duration),
                f"must exceed the RMSE window start {start:g} s (steady start + settle)",
            )
        )
    flight = rp.fly_rotorpy(
        traj,
        quad_params=qp,
        controller=controller,
        duration_s=duration,
        sim_rate=sim_rate,
        control_abstraction=abstraction,
        wind=wind,
        use_mocap=args.noise == "mocap",
        seed=seed,
        window_s=(start, float(duration)),
    )
    summary = {
        "controller": ctrl.kind.value,
        "trajectory": args.trajectory,
        "omega": args.omega if args.trajectory in ("circle", "eight") else None,
        "duration_s": duration,
        "feedforward": None,
        **flight.summary,
        "wind": args.wind or "none",
    }
    if args.out:
        import numpy as np

        out = Path(args.out)
        np.savez_compressed(
            out / "flight_rotorpy.npz",
            time_s=flight.time_s,
            position_w=flight.position_w,
            reference_w=flight.reference_w,
        )
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary))
    else:
        rm = summary["rmse_m"]
        rms = "n/a" if rm is None else f"{rm:.4f} m"
        w = summary["rmse_window_s"]
        print(
            f"{summary['controller']} on {args.trajectory} in RotorPy ({abstraction}, "
            f"{sim_rate:g} Hz): {summary['status']}, RMSE {rms} over t in [{w[0]:g}, {w[1]:g}] s, "
            f"{summary['steps_per_second']:.0f} steps/s"
        )
    return 0


# --------------------------------------------------------------------------- compare-rotorpy
def register(sub: Any) -> None:
    """Add ``compare-rotorpy``."""
    p = sub.add_parser(
        "compare-rotorpy",
        help="RotorPy's SE3Control vs l1track Baseline and Adaptive, in RotorPy's plant",
    )
    p.add_argument("--quick", action="store_true", help="4 short cases (a few minutes)")
    p.add_argument("--full", action="store_true", help="add Eight 1-2, 10 s flights (slow)")
    p.add_argument(
        "--tuned",
        action="store_true",
        help="also fly the documented faster per-vehicle setting (compare_rotorpy.tuned_config; "
        "examples/hummingbird_fast.toml): columns Baseline-fast and Adaptive-fast",
    )
    p.add_argument(
        "--vehicle",
        action="append",
        choices=["hummingbird", "crazyflie"],
        help="RotorPy vehicle (repeatable; default hummingbird)",
    )
    p.add_argument(
        "--parity",
        action="store_true",
        help="plant parity instead: Baseline and Adaptive on Circle 1-4 rad/s, 8 s, in RotorPy's "
        "plant and in l1track's (the vehicle converted with hub_aero)",
    )
    p.add_argument("--out", metavar="DIR", help="write table.md, results.json, ratios.png")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    _require()
    from l1track.interop import compare_rotorpy as cr

    out = _writable_dir(args.out) if args.out else None
    vehicles = tuple(args.vehicle or ["hummingbird"])
    import sys

    if args.parity:
        return _parity(args, out, vehicles)
    if args.tuned:
        missing = [v for v in vehicles if v not in cr.TUNED_VEHICLES]
        if missing:
            raise UsageError(
                f"compare-rotorpy: --tuned has a setting for {list(cr.TUNED_VEHICLES)} only, "
                f"not --vehicle {missing[0]}"
            )
    results = []
    for case in cr.grid(quick=args.quick, full=args.full, vehicles=vehicles):
        res = cr.run_case(case, tuned=args.tuned)
        results.append(res)
        rm = " ".join(f"{k} {'n/a' if v is None else f'{v:.4f}'}" for k, v in res.rmse_m.items())
        print(f"{case.label}: RMSE [m] {rm}", file=sys.stderr, flush=True)  # progress
    table = cr.markdown_table(results)
    note = (
        ""
        if cr.turbulence_available()
        else "RotorPy's Dryden turbulence needs PyTorch, which is not installed: no turbulence "
        "rows.\n"
    )
    data = {
        "sim_rate_hz": cr.SIM_RATE_HZ,
        "tuned": bool(args.tuned),
        "rows": [
            {
                "vehicle": r.case.vehicle,
                "trajectory": r.case.trajectory,
                "condition": r.case.condition,
                "duration_s": r.case.duration_s,
                "rmse_m": r.rmse_m,
                "baseline_over_se3": r.ratio("baseline"),
                "adaptive_over_se3": r.ratio("adaptive"),
                **(
                    {
                        "baseline_fast_over_se3": r.ratio("baseline_fast"),
                        "adaptive_fast_over_se3": r.ratio("adaptive_fast"),
                    }
                    if args.tuned
                    else {}
                ),
            }
            for r in results
        ],
        "note": note.strip() or None,
    }
    if out is not None:
        (out / "table.md").write_text(table + ("\n" + note if note else ""))
        (out / "results.json").write_text(json.dumps(data, indent=1) + "\n")
        _figure(results, out / "ratios.png")
    if args.json:
        print(json.dumps(data))
    else:
        print(table + note, end="")
    return 0


def _parity(args: argparse.Namespace, out: Path | None, vehicles: tuple[str, ...]) -> int:
    import sys

    from l1track.interop import compare_rotorpy as cr

    rows = []
    for v in vehicles:
        for w in (1.0, 2.0, 3.0, 4.0):
            for kind in ("baseline", "adaptive"):
                r = cr.parity_row(w, kind, vehicle=v)
                rows.append((v, r))
                print(
                    f"{v} circle-{w:g} {kind}: RotorPy {r.rotorpy_rmse_m:.4f} m, "
                    f"l1track {r.l1track_rmse_m:.4f} m",
                    file=sys.stderr,
                    flush=True,
                )
    table = "".join(
        f"{v}\n\n" + cr.parity_table([r for vv, r in rows if vv == v]) for v in vehicles
    )
    data = {
        "rows": [
            {
                "vehicle": v,
                "omega_rad_s": r.omega_rad_s,
                "controller": r.controller,
                "rotorpy_rmse_m": r.rotorpy_rmse_m,
                "l1track_rmse_m": r.l1track_rmse_m,
                "ratio": r.ratio,
                "window_s": list(r.window_s),
            }
            for v, r in rows
        ]
    }
    if out is not None:
        (out / "parity.md").write_text(table)
        (out / "parity.json").write_text(json.dumps(data, indent=1) + "\n")
    if args.json:
        print(json.dumps(data))
    else:
        print(table, end="")
    return 0


def _figure(results: list[Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [
        r.case.label.replace("hummingbird ", "hb ").replace("crazyflie ", "cf ") for r in results
    ]
    x = np.arange(len(results))
    names = [
        n
        for n in ("baseline", "adaptive", "baseline_fast", "adaptive_fast")
        if any(n in r.rmse_m for r in results)
    ]
    w = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * len(results)), 4.0))
    for i, name in enumerate(names):
        vals = [r.ratio(name) or np.nan for r in results]
        ax.bar(x + (i - (len(names) - 1) / 2) * w, vals, width=w, label=f"{name} / SE3")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_yscale("log")
    ax.set_xticks(x, labels, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("RMSE ratio to RotorPy SE3Control")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
