"""The report of ``l1track robustness``: plain data (JSON) and Markdown.

Example:
    >>> from l1track.experiments.robustness import run_robustness
    >>> from l1track.experiments.robustness_report import report_dict, report_markdown
    >>> run = run_robustness(quick=True, only=[14, 19])
    >>> d = report_dict(run)
    >>> [(s["scenario"], s["passed"]) for s in d["scenarios"]]
    [(14, True), (19, True)]
    >>> report_markdown(run).splitlines()[0]
    '# l1track robustness (quick)'
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from l1track.experiments.robustness import RobustnessRun, ScenarioResult
from l1track.plain import to_plain

__all__ = ["report_dict", "report_markdown", "scenario_dict"]


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _clean(x: Any) -> Any:
    """JSON-ready: NaN/inf -> None, arrays -> lists."""
    if isinstance(x, Mapping):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, float | np.floating):
        return _num(float(x))
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    return to_plain(x) if not isinstance(x, str) else x


def scenario_dict(r: ScenarioResult, figure_file: str | None = None) -> dict[str, Any]:
    """One scenario as plain data."""
    return {
        "scenario": int(r.scenario),
        "title": r.title,
        "metric": r.metric,
        "value": _num(r.value),
        "unit": r.unit,
        "passed": r.passed,
        "gates": [
            {
                "metric": g.metric,
                "value": _num(v),
                "unit": g.unit,
                "op": g.op.value,
                "limit": g.limit,
                "passed": ok,
                "reason": g.reason,
            }
            for g, v, ok in r.gate_results()
        ],
        "checks": dict(r.checks),
        "seeds": list(r.seeds),
        "figure": figure_file,
        "wall_s": r.wall_s,
        "details": _clean(r.details),
    }


def report_dict(run: RobustnessRun, figures: Mapping[int, str] | None = None) -> dict[str, Any]:
    """The whole run as plain data (the ``--json`` output and ``robustness.json``).

    Args:
        run: the run.
        figures: scenario number -> figure file name (relative to the report).
    """
    figs = figures or {}
    return {
        "quick": run.quick,
        "gates_version": run.gates_version,
        "n_scenarios": len(run.results),
        "n_passed": run.n_passed,
        "wall_s": run.wall_s,
        "scenarios": [scenario_dict(r, figs.get(int(r.scenario))) for r in run.results],
    }


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return str(v)
    if v == 0.0 or 1e-3 <= abs(v) < 1e4:
        return f"{v:.4g}"
    return f"{v:.3e}"


def report_markdown(run: RobustnessRun, figures: Mapping[int, str] | None = None) -> str:
    """The run as a Markdown report: one table row per gate, then per-scenario notes."""
    figs = figures or {}
    form = "quick" if run.quick else "full"
    lines = [
        f"# l1track robustness ({form})",
        "",
        f"{run.n_passed} of {len(run.results)} scenarios pass; gates version "
        f"{run.gates_version}; {run.wall_s:.1f} s. Scenarios: docs/reliability.md; gates and "
        "their reasons: l1track/data/robustness_gates.toml; docs/robustness.md.",
        "",
        "| # | scenario | metric | value | gate | pass | figure |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in run.results:
        fig = (
            f"[{figs[int(r.scenario)]}]({figs[int(r.scenario)]})" if int(r.scenario) in figs else ""
        )
        for i, (g, v, ok) in enumerate(r.gate_results()):
            head = (str(int(r.scenario)), r.title) if i == 0 else ("", "")
            lines.append(
                f"| {head[0]} | {head[1]} | {g.metric} | {_fmt(v)} {g.unit} | "
                f"{g.op.value} {_fmt(g.limit)} | {'pass' if ok else 'FAIL'} | "
                f"{fig if i == 0 else ''} |"
            )
        bad = [k for k, ok in r.checks.items() if not ok]
        if bad:
            lines.append(f"| | | checks failed: {', '.join(bad)} | | | FAIL | |")
    lines += ["", "## Failures", ""]
    failed = [r for r in run.results if not r.passed]
    if not failed:
        lines.append("None.")
    for r in failed:
        why = [
            f"{g.metric} = {_fmt(v)} {g.unit} (gate {g.op.value} {_fmt(g.limit)})"
            for g, v, ok in r.gate_results()
            if not ok
        ] + [f"check {k} failed" for k, ok in r.checks.items() if not ok]
        if "exception" in r.details:
            why.append(f"exception: {r.details['exception']}")
        lines.append(f"- #{int(r.scenario)} {r.title}: " + "; ".join(why))
    return "\n".join(lines) + "\n"
