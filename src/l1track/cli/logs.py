"""``l1track log inspect FILE`` (what a PX4 ULog or ETH CSV holds) and ``log replay FILE``.

Also ``identify --log`` (called from :func:`l1track.cli._cmd_identify`): a vehicle file from a
log (docs/logs.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["cmd_identify_log", "register"]


def register(sub: Any) -> None:
    """Add ``l1track log`` and its subcommands."""
    p = sub.add_parser("log", help="flight logs (PX4 ULog, ETH CSV): inspect, replay")
    logsub = p.add_subparsers(dest="log_command", required=True, parser_class=type(p))
    q = logsub.add_parser("inspect", help="duration, topics, phases, supported identifications")
    q.add_argument(
        "files",
        metavar="FILE",
        nargs="+",
        help=".ulg or .csv flight logs, or folders of them (one line per log when several)",
    )
    q.add_argument("--all-topics", action="store_true", help="list every topic")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=_cmd_inspect)
    r = logsub.add_parser(
        "replay", help="fly the log's setpoints (or path) with Baseline and Adaptive"
    )
    r.add_argument("file", metavar="FILE", help="a .ulg or .csv flight log")
    r.add_argument("--config", metavar="TOML", help="vehicle/controller (identify --log --out)")
    r.add_argument("--segment", metavar="T0:T1", help="log time window [s]")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=_cmd_replay)


def _log_files(items: list[str]) -> list[Path]:
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.suffix.lower() in (".ulg", ".csv"))
        else:
            out.append(p)
    return out


def _cmd_inspect(args: argparse.Namespace) -> int:
    from l1track.cli import UsageError
    from l1track.logs.inspect import inspect_log
    from l1track.logs.reader import load_log
    from l1track.validation import ConfigError

    files = _log_files(args.files)
    if len(files) == 1 and not Path(args.files[0]).is_dir():
        summary = inspect_log(load_log(files[0]))
        if args.json:
            print(json.dumps(summary.to_dict()))
        else:
            print(summary.format(all_topics=args.all_topics))
        return 0
    if not files:
        raise UsageError(f"log inspect {' '.join(args.files)}: no .ulg or .csv files")
    failed = 0
    rows = []
    for path in files:
        try:
            summary = inspect_log(load_log(path))
        except ConfigError as err:
            failed += 1
            print(f"l1track: error: {err}", file=sys.stderr)
            continue
        if args.json:
            rows.append(summary.to_dict())
        else:
            yes = [s.capability.value for s in summary.support if s.supported]
            print(
                f"{path.name}: {summary.log.duration_s:.1f} s, airborne "
                f"{summary.phases.airborne_s:.1f} s, supports: {', '.join(yes) or 'nothing'}"
            )
    if args.json:
        print(json.dumps(rows))
    return 2 if failed else 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from l1track.io.config import RunConfig, load_config
    from l1track.logs.reader import load_log
    from l1track.logs.replay import replay_log
    from l1track.logs.segment import parse_segment

    cfg = load_config(args.config) if args.config else RunConfig()
    segment = parse_segment(args.segment) if args.segment else None
    res = replay_log(load_log(args.file), cfg.vehicle, segment=segment, controller=cfg.controller)
    print(json.dumps(res.to_dict()) if args.json else "\n".join(res.lines()))
    return 0


def cmd_identify_log(args: argparse.Namespace) -> int:
    """``l1track identify --log FILE [--segment T0:T1] [--mass KG] [--config TOML] --out FILE``."""
    from l1track.cli import UsageError, _with_preset
    from l1track.io.config import RunConfig, load_config
    from l1track.logs.identify import identify_log
    from l1track.logs.reader import load_log
    from l1track.logs.segment import parse_segment

    if args.out and not args.out.endswith(".toml"):
        raise UsageError(f"--out {args.out}: with --log the output is a vehicle file (.toml)")
    if args.mass is not None and not 0.0 < args.mass <= 1000.0:
        raise UsageError(f"--mass {args.mass}: must be in (0, 1000] kg")
    cfg = _with_preset(load_config(args.config) if args.config else RunConfig(), args.vehicle)
    segment = parse_segment(args.segment) if args.segment else None
    res = identify_log(load_log(args.log), segment=segment, mass_kg=args.mass, base=cfg.vehicle)
    written: tuple[Any, ...] = ()
    if args.out:
        try:
            written = res.save(args.out)
        except OSError as err:
            raise UsageError(f"--out {args.out}: cannot write ({err.strerror})") from None
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print("\n".join(res.lines()))
        if written:
            print(
                f"wrote {written[0]} and {written[1]} (fly with: l1track fly --config {written[0]})"
            )
    return 0
