"""The 21 reliability scenarios of ``docs/reliability.md`` as one run with frozen gates.

Each scenario is one small function returning a :class:`ScenarioResult`: its metric, value,
unit, the gates it is held to (from the versioned file ``l1track/data/robustness_gates.toml``),
pass/fail, details and the seeds it flew. Baseline, Compensative (a fixed drag feed-forward,
:data:`COMPENSATIVE_FEEDFORWARD`) and Adaptive fly the same (paired) seeds. ``quick`` flies
fewer seeds and shorter flights (the CI form); the gates are the same. What each scenario
measures and why its gate is what it is: ``docs/robustness.md``.

Scenarios 17, 18 and 20 read configuration files and run the command line, which live in
higher layers; the caller passes them in a :class:`Context` (``l1track robustness`` does).

Example:
    >>> from l1track.experiments.robustness import ScenarioId, load_gates, run_scenario
    >>> r = run_scenario(ScenarioId.SO3, quick=True)
    >>> r.passed, r.gate.metric, len(load_gates())
    (True, 'max_rotation_error', 21)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from l1track.experiments import robustness_flights as flights
from l1track.experiments import robustness_inputs as inputs
from l1track.experiments import robustness_limits as limits
from l1track.experiments.robustness_core import (
    COMPENSATIVE_FEEDFORWARD,
    TITLES,
    Context,
    Figure,
    Gate,
    GateOp,
    Outcome,
    RobustnessRun,
    ScenarioId,
    ScenarioResult,
    controllers,
    gates_version,
    load_gates,
)
from l1track.experiments.robustness_limits import Glitch, MeasurementGuard, fly_with_glitch

__all__ = [
    "COMPENSATIVE_FEEDFORWARD",
    "SCENARIOS",
    "Context",
    "Figure",
    "Gate",
    "GateOp",
    "Glitch",
    "MeasurementGuard",
    "RobustnessRun",
    "ScenarioId",
    "ScenarioResult",
    "controllers",
    "fly_with_glitch",
    "load_gates",
    "run_robustness",
    "run_scenario",
]

# --- registry ----------------------------------------------------------------------------------

SCENARIOS: dict[ScenarioId, Callable[[bool, Context], Outcome]] = {
    ScenarioId(i): f
    for i, f in enumerate(
        (
            flights.scenario_1,
            flights.scenario_2,
            flights.scenario_3,
            flights.scenario_4,
            flights.scenario_5,
            flights.scenario_6,
            flights.scenario_7,
            flights.scenario_8,
            flights.scenario_9,
            flights.scenario_10,
            limits.scenario_11,
            limits.scenario_12,
            limits.scenario_13,
            limits.scenario_14,
            limits.scenario_15,
            inputs.scenario_16,
            inputs.scenario_17,
            inputs.scenario_18,
            inputs.scenario_19,
            inputs.scenario_20,
            inputs.scenario_21,
        ),
        start=1,
    )
}
"""Scenario number -> its function (quick, context) -> Outcome."""


def run_scenario(
    scenario: ScenarioId,
    *,
    quick: bool = False,
    context: Context | None = None,
    gates: dict[int, tuple[Gate, tuple[Gate, ...]]] | None = None,
) -> ScenarioResult:
    """Run one scenario and hold it to its gates.

    Args:
        scenario: which row of the table.
        quick: the CI form (fewer seeds, shorter flights).
        context: loaders and CLI for scenarios 17, 18, 20 and 21 (default: none; those
            checks then fail).
        gates: the gates (default :func:`load_gates`).
    """
    ctx = context if context is not None else Context()
    g = gates if gates is not None else load_gates()
    gate, also = g[int(scenario)]
    t0 = time.perf_counter()
    try:
        out = SCENARIOS[scenario](quick, ctx)
    except Exception as err:
        out = Outcome(
            value=math.nan,
            details={"exception": f"{type(err).__name__}: {err}"},
            checks={"no_exception": False},
        )
    wall = time.perf_counter() - t0
    out.details.setdefault(gate.metric, out.value)
    res = ScenarioResult(
        scenario=scenario,
        title=TITLES[int(scenario)],
        metric=gate.metric,
        value=float(out.value),
        unit=gate.unit,
        gate=gate,
        also=also,
        passed=False,
        checks=out.checks,
        details=out.details,
        seeds=out.seeds,
        figure=out.figure,
        wall_s=wall,
    )
    passed = all(ok for _, _, ok in res.gate_results()) and all(out.checks.values())
    return replace(res, passed=passed)


def run_robustness(
    *,
    quick: bool = False,
    context: Context | None = None,
    only: Sequence[int] | None = None,
    on_done: Callable[[ScenarioResult], None] | None = None,
) -> RobustnessRun:
    """Run every scenario (or ``only`` those numbers) and return the run.

    ``on_done(result)`` is called after each scenario (for progress output).
    """
    gates = load_gates()
    t0 = time.perf_counter()
    results = []
    for sid in ScenarioId:
        if only is not None and int(sid) not in only:
            continue
        r = run_scenario(sid, quick=quick, context=context, gates=gates)
        results.append(r)
        if on_done is not None:
            on_done(r)
    return RobustnessRun(
        quick=quick,
        results=tuple(results),
        gates_version=gates_version(),
        wall_s=time.perf_counter() - t0,
    )
