"""Command line: parses arguments, reads the files named by flags, calls the library, writes.

Besides parsing, this module reads and validates the ``--gains`` and ``--feedforward`` files
(``_load_gains``, ``_with_feedforward``), refuses unwritable ``--out`` folders before flying
(``_writable_dir``) and writes the output files (``summary.json``, ``tuning.json``, and
``gains.toml`` formatted here with an f-string); the configuration files themselves are read by
:mod:`l1track.io.config`. The core subcommands are here; each module of this package that defines
``register(subparsers)`` adds its own (for example ``cli/logs.py`` for ``l1track log``), so a
subcommand group lives in one file. Those modules use :class:`UsageError` and the helpers here.

Exit codes: 0 success; 1 a check failed (``check``); 2 bad input (one line on stderr naming
the file, flag or field; ``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

from l1track import __version__

__all__ = ["main"]


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _preset_names() -> list[str]:
    from l1track.vehicle.presets import PRESETS

    return sorted(PRESETS)


def _with_preset(cfg: Any, name: str | None) -> Any:
    """The configuration with its vehicle replaced by preset ``name`` (if given)."""
    if name is None:
        return cfg
    from l1track.vehicle.presets import preset

    return replace(cfg, vehicle=preset(name))


def _max_flights(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{value!r}: must be an integer >= 1")
    return n


def _add_max_flights(p: Any) -> None:
    from l1track.io.inputs import DEFAULT_MAX_FLIGHTS

    p.add_argument(
        "--max-flights",
        type=_max_flights,
        metavar="N",
        default=None,
        help=f"refuse jobs of more than N flights ({DEFAULT_MAX_FLIGHTS})",
    )


def _check_out(path: str | None) -> Path | None:
    """``--out`` checked (a folder, or creatable as one) without creating it."""
    if path is None:
        return None
    from l1track.io.inputs import check_out_dir

    return check_out_dir(path)


def _writable_dir(path: str | Path) -> Path:
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # raced after the check of _check_out
        raise UsageError(f"--out {path}: cannot create folder ({err.strerror})") from None
    if not os.access(p, os.W_OK):
        raise UsageError(f"--out {path}: folder is not writable")
    return p


# ----------------------------------------------------------------------------- fly
def _add_fly(sub: Any) -> None:
    p = sub.add_parser("fly", help="fly one trajectory in simulation and summarise it")
    p.add_argument(
        "--controller",
        choices=["baseline", "adaptive", "compensative"],
        default=None,
        help="position controller (default: baseline or the config's)",
    )
    p.add_argument(
        "--trajectory", choices=["circle", "eight", "hover", "waypoints"], default="circle"
    )
    p.add_argument("--omega", type=float, default=1.0, help="phase rate Omega [rad/s]")
    p.add_argument("--waypoints", metavar="CSV", help="time,x,y,z file for --trajectory waypoints")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (20)")
    p.add_argument("--seed", type=int, default=None, help="noise seed (0)")
    p.add_argument(
        "--noise",
        choices=["none", "mocap"],
        default="none",
        help="motion-capture noise on fed-back position/velocity",
    )
    p.add_argument("--config", metavar="TOML", help="configuration file")
    p.add_argument(
        "--vehicle",
        default=None,
        choices=_preset_names(),
        help="vehicle preset (default: the config's vehicle, else 'default')",
    )
    p.add_argument(
        "--gains",
        metavar="FILE|tuned",
        help="baseline gains: a TOML/JSON file with K_P, K_I, K_D [and units], "
        "or 'tuned' to run the H-infinity tuning first",
    )
    p.add_argument(
        "--feedforward",
        metavar="FILE|identified",
        help="Compensative drag feed-forward: a file written by 'l1track identify', or "
        "'identified' to identify it first on Circle 1 rad/s (the default for "
        "--controller compensative when the config has none)",
    )
    p.add_argument(
        "--planned-rate",
        action="store_true",
        help="use the omega_p feed-forward in the attitude law (13)",
    )
    p.add_argument("--unsafe", action="store_true", help="fly even if the stability checks fail")
    p.add_argument("--out", metavar="DIR", help="write flight.npz, summary.json and PNG plots")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--plant",
        choices=["l1track", "rotorpy"],
        default="l1track",
        help="simulator flown: l1track's engine, or RotorPy's Multirotor with its "
        "aerodynamics (extra l1track[rotorpy]; see 'l1track compare-rotorpy')",
    )
    from l1track.cli.rotorpy import add_fly_rotorpy_flags

    add_fly_rotorpy_flags(p)
    p.set_defaults(func=_cmd_fly)


def _load_gains(spec: str, vehicle: Any) -> Any:
    if spec == "tuned":
        from l1track.experiments.tuning import baseline_gains_from, tune_for_vehicle

        return baseline_gains_from(tune_for_vehicle(vehicle)[0])
    from l1track.io.inputs import load_gains_file

    return load_gains_file(spec)


def _with_feedforward(ctrl: Any, spec: str | None, cfg: Any) -> Any:
    """The controller with the Compensative feed-forward resolved (file, identified, config)."""
    from l1track.control.config import ControllerKind, DragFeedforward
    from l1track.io.inputs import load_feedforward_file

    ff = ctrl.feedforward
    unset = ff.linear_n_s_per_m == 0.0 and ff.quadratic_n_s2_per_m2 == 0.0
    if spec is None and not (ctrl.kind is ControllerKind.COMPENSATIVE and unset):
        return ctrl
    if spec is None or spec == "identified":
        from l1track.experiments.identify import identify_drag

        res = identify_drag(vehicle=cfg.vehicle, controller=ctrl)
        ff = DragFeedforward(
            linear_n_s_per_m=res.linear_n_s_per_m, quadratic_n_s2_per_m2=res.quadratic_n_s2_per_m2
        )
        return replace(ctrl, feedforward=ff)
    ff = load_feedforward_file(spec)
    return replace(ctrl, feedforward=ff)


def trajectory_from_args(args: argparse.Namespace, duration_s: float, command: str) -> Any:
    """The reference of ``--trajectory/--omega/--waypoints`` (fly, offboard), Assumption 2
    checked."""
    from l1track.trajectories.library import Circle, Eight, Hover, Waypoints, check_assumption2

    if args.trajectory == "circle":
        traj: Any = Circle(omega_rad_s=args.omega)
    elif args.trajectory == "eight":
        traj = Eight(omega_rad_s=args.omega)
    elif args.trajectory == "hover":
        traj = Hover()
    else:
        if not args.waypoints:
            raise UsageError(f"{command}: --trajectory waypoints needs --waypoints CSV")
        traj = Waypoints.from_csv(args.waypoints)
    check_assumption2(traj, duration_s)
    return traj


def _cmd_fly(args: argparse.Namespace) -> int:
    from l1track.control.config import ControllerKind
    from l1track.engine.options import Noise
    from l1track.engine.simulate import simulate
    from l1track.io.config import RunConfig, load_config
    from l1track.plain import to_plain

    cfg = _with_preset(load_config(args.config) if args.config else RunConfig(), args.vehicle)
    out = _check_out(args.out)  # created only once the flight has flown
    ctrl = cfg.controller
    if args.controller:
        ctrl = replace(ctrl, kind=ControllerKind(args.controller))
    if args.planned_rate:
        ctrl = replace(ctrl, attitude=replace(ctrl.attitude, use_planned_rate=True))
    if args.gains:
        ctrl = replace(ctrl, baseline=_load_gains(args.gains, cfg.vehicle))
    ctrl = _with_feedforward(ctrl, args.feedforward, cfg)
    duration = args.duration if args.duration is not None else cfg.flight.duration_s
    seed = args.seed if args.seed is not None else cfg.flight.seed
    traj = trajectory_from_args(args, duration, "fly")
    if args.plant == "rotorpy":
        from l1track.analysis.design_checks import require_flyable
        from l1track.cli.rotorpy import fly_in_rotorpy

        if not args.unsafe:
            require_flyable(cfg.vehicle, ctrl)
        return fly_in_rotorpy(args, cfg, ctrl, traj, duration, seed)
    from l1track.cli.rotorpy import refuse_rotorpy_flags

    refuse_rotorpy_flags(args)
    noise = Noise.mocap() if args.noise == "mocap" else cfg.noise
    res = simulate(
        traj,
        vehicle=cfg.vehicle,
        controller=ctrl,
        duration_s=duration,
        noise=noise,
        crash=cfg.crash,
        seed=seed,
        settle_s=cfg.flight.settle_s,
        unsafe=args.unsafe,
    )
    summary = {
        "controller": ctrl.kind.value,
        "trajectory": args.trajectory,
        "omega": args.omega if args.trajectory in ("circle", "eight") else None,
        "duration_s": duration,
        "feedforward": to_plain(ctrl.feedforward)
        if ctrl.kind is ControllerKind.COMPENSATIVE
        else None,
        **res.summary(),
    }
    if out is not None:
        from l1track.plotting.flight import save_flight_figures

        out = _writable_dir(out)
        res.save(out / "flight.npz")
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        summary["figures"] = [str(p) for p in save_flight_figures(res, out)]
    if args.json:
        print(json.dumps(summary))
    else:
        rm = summary["rmse_m"]
        rms = "n/a" if rm is None else f"{rm:.4f} m"
        print(
            f"{summary['controller']} on {args.trajectory}"
            + (f" at {args.omega:g} rad/s" if summary["omega"] is not None else "")
            + f": {res.status.value}"
            + (f" ({res.crash_reason.value} at t = {res.t_end_s:.2f} s)" if res.crashed else "")
            + f", RMSE {rms} over t in [{res.window_s[0]:g}, {res.window_s[1]:g}] s, "
            f"rotor limits {100 * res.saturation_fraction:.1f} % of updates, "
            f"{res.steps_per_second / 1e6:.2f} M steps/s"
        )
        if out is not None:
            print(f"wrote {out}/flight.npz, summary.json and plots")
    return 0


# --------------------------------------------------------------------------- check
def _add_check(sub: Any) -> None:
    p = sub.add_parser("check", help="stability checks (Theorem 1, predictor, L1-norm condition)")
    p.add_argument("--config", metavar="TOML", help="configuration file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_check)


def _cmd_check(args: argparse.Namespace) -> int:
    from l1track.analysis.design_checks import check_configuration
    from l1track.io.config import RunConfig, load_config

    cfg = load_config(args.config) if args.config else RunConfig()
    report = check_configuration(cfg.vehicle, cfg.controller)
    if args.json:
        print(json.dumps(report.to_dict()))
    else:
        print(report.format())
    if report.warnings():
        names = ", ".join(c.name.value for c in report.warnings())
        print(f"l1track check: warning: {names}", file=sys.stderr)
    if not report.passed:
        names = ", ".join(c.name.value for c in report.failed())
        print(f"l1track check: failed: {names}", file=sys.stderr)
        return 1
    return 0


# ---------------------------------------------------------------------------- tune
def _add_tune(sub: Any) -> None:
    p = sub.add_parser("tune", help="structured H-infinity tuning of the baseline (Table I)")
    p.add_argument(
        "--vehicle",
        default=None,
        choices=_preset_names(),
        help="vehicle preset to identify and tune for (default: the config's)",
    )
    p.add_argument("--config", metavar="TOML", help="configuration file (vehicle, gains)")
    p.add_argument(
        "--reading",
        choices=["weight_normalised", "si"],
        default="weight_normalised",
        help="units of the synthesised gains (docs/decisions.md D1)",
    )
    p.add_argument("--out", metavar="DIR", help="write tuning.json, gains.toml and bode.png")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_tune)


def _cmd_tune(args: argparse.Namespace) -> int:
    from l1track.analysis.hinf_types import GainReading
    from l1track.experiments.tuning import tune_for_vehicle
    from l1track.io.config import RunConfig, load_config
    from l1track.plotting.tuning import bode_figure

    cfg = _with_preset(load_config(args.config) if args.config else RunConfig(), args.vehicle)
    out = _check_out(args.out)
    result, fit = tune_for_vehicle(cfg.vehicle, cfg.controller, reading=GainReading(args.reading))
    d = result.to_dict()
    payload = {
        "K_P": d["K_P"],
        "K_I": d["K_I"],
        "K_D": d["K_D"],
        "gamma_S": d["gamma_S"],
        "gamma_Q": d["gamma_Q"],
        "stable": d["stable"],
        "reading": d["reading"],
        "meets_S": d["meets_S"],
        "meets_Q": d["meets_Q"],
        "gains_si": d["gains_si"],
        "attitude_model": fit.to_dict(),
        "details": d,
    }
    if out is not None:
        out = _writable_dir(out)
        (out / "tuning.json").write_text(json.dumps(payload, indent=2) + "\n")
        (out / "gains.toml").write_text(
            f'units = "{d["reading"]}"\nK_P = {d["K_P"]!r}\nK_I = {d["K_I"]!r}\n'
            f"K_D = {d['K_D']!r}\n"
        )
        fig = bode_figure(result)
        fig.savefig(out / "bode.png", dpi=110)
    if args.json:
        print(json.dumps(payload))
    else:
        ok = lambda b: "met" if b else "NOT met"  # noqa: E731
        print(
            f"attitude loop: first order tau = {fit.time_constant_s:.3f} s, "
            f"delay {fit.delay_s:.3f} s, gain {fit.gain:.3f}"
        )
        print(
            f"gains ({d['reading']}): K_P = {d['K_P']:.4f}, K_I = {d['K_I']:.4f}, "
            f"K_D = {d['K_D']:.4f}; stable: {d['stable']}"
        )
        print(
            f"gamma_S = {d['gamma_S']:.3f} ({ok(d['meets_S'])}), "
            f"gamma_Q = {d['gamma_Q']:.3f} ({ok(d['meets_Q'])})"
        )
        if out is not None:
            print(
                f"wrote {out}/tuning.json, gains.toml, bode.png "
                f"(fly with: l1track fly --gains {out}/gains.toml)"
            )
    return 0


# ----------------------------------------------------------------------- reproduce
def _add_reproduce(sub: Any) -> None:
    p = sub.add_parser(
        "reproduce", help="Table II and Figures 1-3 of the paper (identification included)"
    )
    p.add_argument(
        "--out", metavar="DIR", default="reproduction", help="output folder (./reproduction)"
    )
    p.add_argument("--repeats", type=int, default=3, help="flights per cell, median (3)")
    p.add_argument("--quick", action="store_true", help="one repeat, no speed envelope / T/W sweep")
    _add_max_flights(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from l1track.experiments.table2 import COLUMNS, ROWS, reproduce
    from l1track.experiments.table2_report import table_markdown
    from l1track.io.inputs import check_flight_budget
    from l1track.plotting.figures import write_reproduction

    if args.repeats < 1:
        raise UsageError(f"--repeats {args.repeats}: must be >= 1")
    repeats = 1 if args.quick else args.repeats
    check_flight_budget(
        len(ROWS) * len(COLUMNS) * repeats,
        args.max_flights,
        what=f"reproduce --repeats {args.repeats} (Table II flights)",
    )
    out = _check_out(args.out)
    assert out is not None  # internal invariant: --out has a default
    t0 = time.perf_counter()
    res = reproduce(repeats=repeats, progress=sys.stderr.isatty(), extras=not args.quick)
    out = _writable_dir(out)
    res = write_reproduction(replace(res, wall_s=time.perf_counter() - t0), out)
    res = replace(res, wall_s=time.perf_counter() - t0)
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print(table_markdown(res))
        print(f"\nwrote {out}/report.md, table2.md, table2.csv, table2.json and figures")
        print(f"wall time {res.wall_s:.1f} s")
    return 0


# ------------------------------------------------------------------------ identify
def _add_identify(sub: Any) -> None:
    p = sub.add_parser(
        "identify", help="Nelder-Mead identification of the Compensative feed-forward"
    )
    p.add_argument("--trajectory", choices=["circle", "eight"], default="circle")
    p.add_argument("--omega", type=float, default=1.0, help="phase rate Omega [rad/s] (1)")
    p.add_argument("--out", metavar="FILE", help="write the result (.json or .toml)")
    p.add_argument("--seed", type=int, default=0, help="noise seed of every flight (0)")
    p.add_argument("--config", metavar="TOML", help="configuration file (vehicle, gains)")
    p.add_argument("--vehicle", default=None, choices=_preset_names(), help="vehicle preset")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--log", metavar="FILE", help="identify a vehicle from a flight log instead")
    p.add_argument("--segment", metavar="T0:T1", help="with --log: log time window [s]")
    p.add_argument("--mass", type=float, metavar="KG", help="with --log: vehicle mass [kg]")
    p.set_defaults(func=_cmd_identify)


def _cmd_identify(args: argparse.Namespace) -> int:
    if args.log:
        from l1track.cli.logs import cmd_identify_log

        return cmd_identify_log(args)
    if args.segment or args.mass is not None:
        raise UsageError("identify: --segment and --mass need --log FILE")
    from l1track.experiments.identify import identify_drag

    if not (0 <= args.seed < 2**32):
        raise UsageError(f"--seed {args.seed}: must be in [0, 2^32)")
    from l1track.io.config import RunConfig, load_config

    cfg = _with_preset(load_config(args.config) if args.config else RunConfig(), args.vehicle)
    if args.out:
        from l1track.io.inputs import check_out_file

        check_out_file(args.out)
    res = identify_drag(
        trajectory=args.trajectory,
        omega_rad_s=args.omega,
        seed=args.seed,
        vehicle=cfg.vehicle,
        controller=cfg.controller,
    )
    if args.out:
        try:
            res.save(args.out)
        except OSError as err:
            raise UsageError(f"--out {args.out}: cannot write ({err.strerror})") from None
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print(
            f"c_l = {res.linear_n_s_per_m:.5f} N s/m, c_q = {res.quadratic_n_s2_per_m2:.5f} "
            f"N s^2/m^2 (c_l + c_q |v| = {res.observable_sum_n_s_per_m:.5f} N s/m)"
        )
        print(
            f"cost {res.cost_m:.5f} m (no feed-forward: {res.initial_cost_m:.5f} m), "
            f"{res.evaluations} flights, converged: {res.converged}"
        )
    return 0


# --------------------------------------------------------------------------- bench
def _add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench", help="performance benchmark: single flight, batch, memory, RotorPy ratio"
    )
    p.add_argument("--quick", action="store_true", help="small batch, no RotorPy, no fly timing")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    from l1track.experiments.bench import run_bench

    rep = run_bench(quick=args.quick)
    print(json.dumps(rep.to_dict(), indent=2) if args.json else rep.to_text())
    return 0


# --------------------------------------------------------------------------- sweep
def _add_sweep(sub: Any) -> None:
    p = sub.add_parser(
        "sweep", help="parameter sweep from a TOML spec, chunked, resumable, local or on Dask"
    )
    p.add_argument("spec", metavar="SPEC.toml", help="sweep spec (docs/sweeps.md)")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument("--resume", action="store_true", help="run only the chunks not yet in --out")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:8786)")
    where.add_argument(
        "--local-workers", type=int, metavar="N", help="Dask LocalCluster with N worker processes"
    )
    p.add_argument("--chunk-size", type=int, metavar="N", help="flights per chunk (the spec's)")
    _add_max_flights(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from l1track.experiments.progress import ProgressBar
    from l1track.experiments.sweep import run_sweep
    from l1track.experiments.sweep_spec import load_sweep
    from l1track.io.config import config_from_dict

    if args.local_workers is not None and args.local_workers < 1:
        raise UsageError(f"--local-workers {args.local_workers}: must be >= 1")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise UsageError(f"--chunk-size {args.chunk_size}: must be >= 1")
    out = _check_out(args.out)  # run_sweep creates it once the spec and the folder check out
    assert out is not None  # internal invariant: --out is required
    spec = load_sweep(args.spec, build_config=config_from_dict, max_flights=args.max_flights)
    with ProgressBar(
        enabled=sys.stderr.isatty(),
        total=None,
        description="sweep",
        unit="chunks",
        show_remaining=True,
    ) as bar:
        res = run_sweep(
            spec,
            out,
            resume=args.resume,
            scheduler=args.scheduler,
            local_workers=args.local_workers,
            chunk_size=args.chunk_size,
            progress=lambda done, total: bar.update(completed=done, total=total),
        )
    for w in res.warnings:
        print(f"l1track sweep: warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(res.summary()))
    else:
        print(res.format())
    return 0


# ---------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = _Parser(
        prog="l1track",
        description="L1 adaptive trajectory tracking of "
        "multirotor UAVs (Meraglia et al.) in simulation",
    )
    parser.add_argument("--version", action="version", version=f"l1track {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_fly(sub)
    _add_check(sub)
    _add_reproduce(sub)
    _add_identify(sub)
    _add_tune(sub)
    _add_bench(sub)
    _add_sweep(sub)
    _add_plugins(sub)
    return parser


def _add_plugins(sub: Any) -> None:
    """Subcommands defined by the other modules of this package (``register(subparsers)``)."""
    import importlib
    import pkgutil

    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        register = getattr(module, "register", None)
        if callable(register):
            register(sub)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``l1track`` console script."""
    from l1track.validation import ConfigError

    parser = build_parser()
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except (UsageError, ConfigError) as err:
        if debug:
            raise
        msg = str(err)
        if isinstance(err, ConfigError):
            msg = f"l1track: error: {msg}"
        print(msg.replace("\n", " "), file=sys.stderr)
        return 2
    except OSError as err:  # a file the checks could not foresee (raced, device full, ...)
        if debug:
            raise
        name = err.filename if err.filename is not None else "file"
        print(f"l1track: error: {name}: {err.strerror or err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("l1track: interrupted", file=sys.stderr)
        return 130
