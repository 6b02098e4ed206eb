"""``l1track offboard`` (fly a PX4 vehicle over MAVLink) and ``l1track sitl`` (a MAVLink test
vehicle flying l1track's plant). See ``docs/offboard.md``."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from typing import Any

from l1track.cli import (
    UsageError,
    _load_gains,
    _preset_names,
    _with_feedforward,
    _with_preset,
    _writable_dir,
    trajectory_from_args,
)

__all__ = ["register"]

_EXIT_FAILSAFE = 1


def _need_pymavlink(cmd: str) -> None:
    try:
        import pymavlink  # noqa: F401
    except ImportError:
        raise UsageError(f"{cmd}: needs pymavlink (pip install 'l1track[mavlink]')") from None


def _add_flight_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="TOML", help="configuration file (vehicle, controller)")
    p.add_argument(
        "--vehicle",
        default=None,
        choices=_preset_names(),
        help="vehicle preset: the controller's model (offboard) or the plant (sitl)",
    )
    p.add_argument(
        "--controller",
        choices=["baseline", "adaptive", "compensative"],
        default=None,
        help="position controller (default: baseline or the config's)",
    )
    p.add_argument("--gains", metavar="FILE|tuned", help="baseline gains, as for 'fly'")


def register(sub: Any) -> None:
    """Add the ``offboard`` and ``sitl`` subcommands."""
    p = sub.add_parser(
        "offboard",
        help="fly a trajectory on a PX4 vehicle over MAVLink (attitude + thrust setpoints)",
        description="Runs l1track's controller at the controller rate on the vehicle's "
        "LOCAL_POSITION_NED / ATTITUDE_QUATERNION and sends SET_ATTITUDE_TARGET (quaternion "
        "NED/FRD, normalised thrust). Fails safe to the autopilot's HOLD mode on stale "
        "telemetry, position error, tilt, a non-finite command or Ctrl-C. Exit 0: flown; "
        "1: ended by a failsafe or no vehicle; 2: bad input. See docs/offboard.md.",
    )
    p.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="pymavlink URL: udpin:0.0.0.0:14540 (PX4 SITL offboard port), "
        "udpout:HOST:PORT, /dev/ttyACM0,921600 ...",
    )
    p.add_argument(
        "--trajectory", choices=["circle", "eight", "hover", "waypoints"], default="circle"
    )
    p.add_argument("--omega", type=float, default=1.0, help="phase rate Omega [rad/s] (1)")
    p.add_argument("--waypoints", metavar="CSV", help="time,x,y,z file for --trajectory waypoints")
    p.add_argument("--duration", type=float, default=None, help="trajectory time flown [s] (20)")
    _add_flight_options(p)
    p.add_argument("--feedforward", metavar="FILE", help="Compensative drag feed-forward file")
    p.add_argument(
        "--planned-rate",
        action="store_true",
        help="send the attitude setpoint's body rate as feed-forward (type_mask bits 0-2 clear)",
    )
    p.add_argument(
        "--hover-throttle",
        type=float,
        default=0.5,
        metavar="U",
        help="normalised thrust that holds the vehicle (PX4 MPC_THR_HOVER) [0..1] (0.5)",
    )
    p.add_argument(
        "--telemetry-hz", type=float, default=100.0, help="telemetry rate requested [Hz] (100)"
    )
    p.add_argument(
        "--stale",
        type=float,
        default=0.25,
        metavar="S",
        help="fail safe when telemetry is older than this [s] (0.25)",
    )
    p.add_argument(
        "--max-error",
        type=float,
        default=1.0,
        metavar="M",
        help="fail safe beyond this position error [m] (1.0)",
    )
    p.add_argument(
        "--max-tilt",
        type=float,
        default=70.0,
        metavar="DEG",
        help="fail safe beyond this measured tilt [deg] (70)",
    )
    p.add_argument(
        "--preamble",
        type=float,
        default=1.0,
        metavar="S",
        help="setpoint stream before the mode switch [s] (1.0)",
    )
    p.add_argument(
        "--wait",
        type=float,
        default=30.0,
        metavar="S",
        help="longest wait for heartbeat, telemetry, ACKs or the pilot's OFFBOARD switch [s] (30)",
    )
    p.add_argument("--arm", action="store_true", help="send the arm command (off: never arms)")
    p.add_argument(
        "--set-offboard",
        action="store_true",
        help="switch the vehicle to OFFBOARD after the preamble (off: wait for the pilot)",
    )
    p.add_argument(
        "--odometry",
        action="store_true",
        help="ask for ODOMETRY instead of LOCAL_POSITION_NED + ATTITUDE_QUATERNION",
    )
    p.add_argument(
        "--no-age-compensation",
        action="store_true",
        help="use telemetry positions as they are (default: predict forward by velocity x age)",
    )
    p.add_argument(
        "--target-system", type=int, default=0, help="vehicle system id (0: first heartbeat's)"
    )
    p.add_argument(
        "--inject-bad-at",
        type=float,
        default=None,
        metavar="S",
        help="test option: send malformed and out-of-range messages at this flight time [s]",
    )
    p.add_argument("--settle", type=float, default=None, help="RMSE window settle time [s] (2)")
    p.add_argument("--unsafe", action="store_true", help="fly even if the stability checks fail")
    p.add_argument("--out", metavar="DIR", help="write offboard.npz (the log) and summary.json")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=_cmd_offboard)

    s = sub.add_parser(
        "sitl",
        help="a MAVLink test vehicle flying l1track's plant in real time (not PX4)",
        description="l1track's plant with its attitude law, rate loop and mixer as inner "
        "loops, speaking PX4's MAVLink dialect for offboard tests. It is a test vehicle, "
        "not PX4. Starts airborne, armed, in HOLD. See docs/offboard.md.",
    )
    s.add_argument(
        "--listen",
        required=True,
        metavar="URL",
        help="pymavlink URL, e.g. udpin:127.0.0.1:14540 (offboard connects with udpout:)",
    )
    _add_flight_options(s)
    s.add_argument("--duration", type=float, default=120.0, help="stop after this wall time [s]")
    s.add_argument(
        "--idle-exit",
        type=float,
        default=3.0,
        metavar="S",
        help="stop this long after the last ground-station message [s] (3)",
    )
    s.add_argument("--telemetry-hz", type=float, default=100.0, help="telemetry rate [Hz] (100)")
    s.add_argument("--latency", type=float, default=0.0, metavar="S", help="telemetry latency [s]")
    s.add_argument("--noise", choices=["none", "mocap"], default="none", help="telemetry noise")
    s.add_argument("--seed", type=int, default=0, help="noise seed (0)")
    s.add_argument(
        "--hover-throttle",
        type=float,
        default=0.5,
        metavar="U",
        help="normalised thrust holding the plant's weight (MPC_THR_HOVER) [0..1] (0.5)",
    )
    s.add_argument(
        "--offboard-loss",
        type=float,
        default=0.5,
        metavar="S",
        help="no setpoint this long in OFFBOARD -> HOLD (COM_OF_LOSS_T) [s] (0.5)",
    )
    s.add_argument(
        "--start",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 1.0),
        metavar=("X", "Y", "Z"),
        help="start position, world ENU [m] (0 0 1)",
    )
    s.add_argument(
        "--dropout-at",
        type=float,
        default=None,
        metavar="S",
        help="test fault: stop all output this long after the first OFFBOARD switch [s]",
    )
    s.add_argument(
        "--dropout-s", type=float, default=0.5, metavar="S", help="drop-out length [s] (0.5)"
    )
    s.add_argument(
        "--inject-bad-at",
        type=float,
        default=None,
        metavar="S",
        help="test fault: send malformed/out-of-range telemetry this long after OFFBOARD [s]",
    )
    s.add_argument(
        "--odometry",
        action="store_true",
        help="stream ODOMETRY instead of LOCAL_POSITION_NED + ATTITUDE_QUATERNION",
    )
    s.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    s.set_defaults(func=_cmd_sitl)


def _config(args: argparse.Namespace) -> tuple[Any, Any]:
    from l1track.control.config import ControllerKind
    from l1track.io.config import RunConfig, load_config

    cfg = _with_preset(load_config(args.config) if args.config else RunConfig(), args.vehicle)
    ctrl = cfg.controller
    if args.controller:
        ctrl = replace(ctrl, kind=ControllerKind(args.controller))
    if getattr(args, "planned_rate", False):
        ctrl = replace(ctrl, attitude=replace(ctrl.attitude, use_planned_rate=True))
    if args.gains:
        ctrl = replace(ctrl, baseline=_load_gains(args.gains, cfg.vehicle))
    return cfg, ctrl


def _cmd_offboard(args: argparse.Namespace) -> int:
    from l1track.analysis.design_checks import require_flyable
    from l1track.interop.mavlink_offboard import EndReason, OffboardOptions, run_offboard

    _need_pymavlink("offboard")
    cfg, ctrl = _config(args)
    ctrl = _with_feedforward(ctrl, args.feedforward, cfg)
    duration = args.duration if args.duration is not None else cfg.flight.duration_s
    traj = trajectory_from_args(args, duration, "offboard")
    if not args.unsafe:
        require_flyable(cfg.vehicle, ctrl)  # what fly and simulate refuse (Theorem 1, checks)
    opts = OffboardOptions(
        connect=args.connect,
        duration_s=duration,
        settle_s=args.settle if args.settle is not None else cfg.flight.settle_s,
        hover_throttle=args.hover_throttle,
        telemetry_hz=args.telemetry_hz,
        stale_s=args.stale,
        max_error_m=args.max_error,
        max_tilt_rad=math.radians(args.max_tilt),
        preamble_s=args.preamble,
        wait_s=args.wait,
        arm=args.arm,
        set_offboard=args.set_offboard,
        planned_rate_ff=args.planned_rate,
        age_compensation=not args.no_age_compensation,
        odometry=args.odometry,
        target_system=args.target_system,
        inject_bad_at_s=args.inject_bad_at,
    )
    out = _writable_dir(args.out) if args.out else None  # only once every input is valid
    res = run_offboard(traj, ctrl, cfg.vehicle, opts)
    summary = {
        "controller": ctrl.kind.value,
        "trajectory": args.trajectory,
        "omega": args.omega if args.trajectory in ("circle", "eight") else None,
        "duration_s": duration,
        **res.summary,
    }
    if out is not None:
        from l1track.plain import to_plain
        from l1track.plotting.flight import save_flight_figures

        res.save(out)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        tr = {"type": f"{args.trajectory} (offboard)", "omega_rad_s": summary["omega"]}
        flight = res.flight_result(
            {"controller": to_plain(ctrl), "vehicle": to_plain(cfg.vehicle), "trajectory": tr}
        )
        if len(flight.histories):
            flight.save(out / "flight.npz")  # the library's result: same RMSE and plots as fly
            summary["figures"] = [str(p) for p in save_flight_figures(flight, out)]
    if args.json:
        print(json.dumps(summary))
    else:
        rm = summary["rmse_m"]
        per = summary["period_s"]
        age = summary["telemetry_age_s"]
        print(
            f"{summary['controller']} on {args.trajectory}: {res.reason.value}, RMSE "
            + ("n/a" if rm is None else f"{rm:.4f} m")
            + f" over t in {summary['rmse_window_s']} s; period mean "
            + ("n/a" if per["mean"] is None else f"{1e3 * per['mean']:.2f} ms")
            + f", jitter {1e3 * (summary['period_jitter_s'] or 0.0):.2f} ms, telemetry age max "
            + ("n/a" if age["max"] is None else f"{1e3 * age['max']:.1f} ms")
            + f"; rejected {summary['messages_rejected']}"
        )
    return 0 if res.reason is EndReason.COMPLETED else _EXIT_FAILSAFE


def _cmd_sitl(args: argparse.Namespace) -> int:
    from l1track.engine.options import Noise
    from l1track.interop.mavlink_sitl import SitlOptions, run_sitl

    _need_pymavlink("sitl")
    cfg, ctrl = _config(args)
    opts = SitlOptions(
        listen=args.listen,
        duration_s=args.duration,
        idle_exit_s=args.idle_exit,
        telemetry_hz=args.telemetry_hz,
        latency_s=args.latency,
        noise=Noise.mocap() if args.noise == "mocap" else Noise(),
        seed=args.seed,
        hover_throttle=args.hover_throttle,
        offboard_loss_s=args.offboard_loss,
        start_m=tuple(args.start),
        dropout_at_s=args.dropout_at,
        dropout_s=args.dropout_s,
        inject_bad_at_s=args.inject_bad_at,
        odometry=args.odometry,
    )
    res = run_sitl(cfg.vehicle, ctrl, opts)
    if args.json:
        print(json.dumps(res.summary))
    else:
        s = res.summary
        print(
            f"sitl: ended ({s['ended']}) after {s['sim_time_s']:.2f} s in {s['final_mode']}, "
            f"{s['setpoints']} setpoints, rejected {s['messages_rejected']}, "
            f"max lag {1e3 * s['max_lag_s']:.1f} ms"
        )
    return 0
