"""``l1track robustness [--out DIR] [--json] [--quick] [--only N ...]``: the 21 scenarios.

Runs the scenarios of ``docs/reliability.md`` for Baseline, Compensative and Adaptive against
the frozen gates (``l1track/data/robustness_gates.toml``) and prints the table (Markdown, or one
JSON object with ``--json``); ``--out DIR`` also writes ``robustness.md``, ``robustness.json``
and one figure per scenario. Exit code 0 when every scenario passes, 1 when one fails, 2 on
bad input. What each scenario measures: ``docs/robustness.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add ``l1track robustness``."""
    p = sub.add_parser("robustness", help="the 21 reliability scenarios against their frozen gates")
    p.add_argument("--out", metavar="DIR", help="write robustness.md, robustness.json, figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--quick", action="store_true", help="fewer seeds and shorter flights (the CI form)"
    )
    p.add_argument(
        "--only", type=int, nargs="+", metavar="N", help="run only these scenario numbers"
    )
    p.set_defaults(func=_cmd_robustness)


def _cmd_robustness(args: argparse.Namespace) -> int:
    from l1track.cli import UsageError, _writable_dir, main
    from l1track.experiments.robustness import Context, ScenarioId, run_robustness
    from l1track.experiments.robustness_report import report_dict, report_markdown
    from l1track.io.config import config_from_dict

    known = {int(s) for s in ScenarioId}
    if args.only is not None:
        bad = [n for n in args.only if n not in known]
        if bad:
            raise UsageError(f"robustness: --only {bad[0]}: no such scenario (allowed: 1..21)")
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {args.out}: exists and is not a folder")

    def progress(r: Any) -> None:
        if not args.json:
            mark = "pass" if r.passed else "FAIL"
            print(f"#{int(r.scenario):2d} {mark} {r.title} ({r.wall_s:.1f} s)", file=sys.stderr)

    run = run_robustness(
        quick=args.quick,
        context=Context(build_config=config_from_dict, cli_main=main),
        only=args.only,
        on_done=progress,
    )
    figures: dict[int, str] = {}
    if args.out is not None:
        from l1track.plotting.robustness import write_figures

        folder = _writable_dir(args.out)
        figures = write_figures(run, folder)
        (folder / "robustness.json").write_text(
            json.dumps(report_dict(run, figures), indent=2) + "\n"
        )
        (folder / "robustness.md").write_text(report_markdown(run, figures))
    if args.json:
        print(json.dumps(report_dict(run, figures), indent=2))
    else:
        print(report_markdown(run, figures), end="")
    return 0 if run.n_passed == len(run.results) else 1
