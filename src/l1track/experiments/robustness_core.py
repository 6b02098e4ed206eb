"""Types, gates and helpers of ``l1track robustness`` (:mod:`l1track.experiments.robustness`).

The gates are read from the versioned file ``l1track/data/robustness_gates.toml``.

Example:
    >>> from l1track.experiments.robustness_core import load_gates
    >>> gate, also = load_gates()[1]
    >>> gate.metric, gate.op.value, gate.limit
    ('hover_max_error_m', '<=', 0.02)
"""

from __future__ import annotations

import enum
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from l1track.control.config import (
    ControllerConfig,
    ControllerKind,
    DragFeedforward,
)
from l1track.engine.batch import simulate_batch
from l1track.engine.results import FlightResult
from l1track.engine.simulate import FlightSpec
from l1track.trajectories.library import (
    Hover,
)

__all__ = [
    "COMPENSATIVE_FEEDFORWARD",
    "Context",
    "Figure",
    "Gate",
    "GateOp",
    "Outcome",
    "RobustnessRun",
    "ScenarioId",
    "ScenarioResult",
    "controllers",
    "fly_reduced",
    "gates_version",
    "load_gates",
    "paired_seeds",
    "thin_curve",
]

COMPENSATIVE_FEEDFORWARD = DragFeedforward(linear_n_s_per_m=-0.068)
"""The Compensative controller's drag feed-forward: what ``experiments.identify`` finds on
Circle 1 (fixed here so the run does not identify every time)."""

GATES_FILE = "robustness_gates.toml"
HOVER = Hover()
G = 9.81


class ScenarioId(enum.IntEnum):
    """The rows of the table in ``docs/reliability.md``."""

    NOMINAL = 1
    CONSTANT_WIND = 2
    DRYDEN = 3
    GUST = 4
    MOTOR_LOSS = 5
    ROTOR_FAILURE = 6
    BATTERY_SAG = 7
    MASS_STEP = 8
    DELAY = 9
    SENSOR_NOISE = 10
    GLITCHES = 11
    SATURATION = 12
    DEGENERATE_THRUST = 13
    SO3 = 14
    NON_FINITE = 15
    DETERMINISM = 16
    BAD_CONFIG = 17
    BAD_COMMAND_LINE = 18
    BAD_TRAJECTORY = 19
    INTERRUPTED_SWEEP = 20
    FAILURE_ISOLATION = 21


TITLES = {
    1: "nominal hover and figure-eight",
    2: "constant wind",
    3: "Dryden turbulence",
    4: "discrete 1-cos gust",
    5: "motor loss of effectiveness",
    6: "total loss of one rotor",
    7: "battery sag (lambda)",
    8: "mass step",
    9: "time delay",
    10: "sensor noise",
    11: "outliers, frozen or missing measurements",
    12: "saturation and anti-windup",
    13: "degenerate thrust direction",
    14: "SO(3) properties",
    15: "NaN / Inf injection",
    16: "determinism",
    17: "bad configuration",
    18: "bad command line",
    19: "bad trajectory",
    20: "interrupted sweep",
    21: "failure isolation",
}


class GateOp(enum.Enum):
    """How a value is compared with a gate's limit."""

    LE = "<="
    GE = ">="
    EQ = "=="


@dataclass(frozen=True, kw_only=True)
class Gate:
    """One frozen gate: ``value op limit`` passes.

    Attributes:
        metric: the metric's name (a key of the scenario's details).
        unit: the metric's unit.
        op: the comparison.
        limit: the limit, in ``unit``.
        reason: why the limit is what it is (how it was calibrated).
    """

    metric: str
    unit: str
    op: GateOp
    limit: float
    reason: str

    def check(self, value: float) -> bool:
        """True when ``value`` passes (a NaN never does)."""
        if not math.isfinite(value):
            return False
        if self.op is GateOp.LE:
            return value <= self.limit
        if self.op is GateOp.GE:
            return value >= self.limit
        return value == self.limit


@dataclass(frozen=True, kw_only=True)
class Figure:
    """The data of the figure a reader would look at (rendered by ``plotting.robustness``).

    Attributes:
        title: figure title; xlabel, ylabel: axis labels with units.
        series: name -> (x, y) lines; ``bars`` draws them as grouped bars at x.
        bars: draw bars instead of lines.
        hline: a horizontal line (the gate) in y units, or None.
        log_y: logarithmic y axis.
    """

    title: str
    xlabel: str
    ylabel: str
    series: dict[str, tuple[np.ndarray, np.ndarray]]
    bars: bool = False
    hline: float | None = None
    log_y: bool = False


@dataclass(frozen=True, kw_only=True)
class ScenarioResult:
    """The outcome of one scenario.

    Attributes:
        scenario: which row.
        title: the row's name.
        metric: the headline metric's name; value: its value; unit: its unit.
        gate: the headline gate; also: further gates (on ``details``).
        passed: every gate and every check holds.
        checks: name -> True/False of the scenario's qualitative checks.
        details: every measured number (JSON-ready).
        seeds: the seeds flown (paired across the controllers).
        figure: the figure's data (or None).
        wall_s: wall time of the scenario [s].
    """

    scenario: ScenarioId
    title: str
    metric: str
    value: float
    unit: str
    gate: Gate
    also: tuple[Gate, ...]
    passed: bool
    checks: dict[str, bool]
    details: dict[str, Any]
    seeds: tuple[int, ...]
    figure: Figure | None
    wall_s: float

    def gate_results(self) -> list[tuple[Gate, float, bool]]:
        """(gate, value, passed) of the headline gate and the further gates."""
        out = [(self.gate, self.value, self.gate.check(self.value))]
        for g in self.also:
            v = float(self.details.get(g.metric, float("nan")))
            out.append((g, v, g.check(v)))
        return out


@dataclass(frozen=True, kw_only=True)
class Context:
    """What scenarios 17, 18 and 20 need from the layers above the experiments.

    Attributes:
        build_config: ``io.config.config_from_dict`` (a dict -> run configuration).
        cli_main: ``cli.main`` (argv -> exit code).
    """

    build_config: Callable[..., Any] | None = None
    cli_main: Callable[[list[str]], int] | None = None


@dataclass(frozen=True, kw_only=True)
class RobustnessRun:
    """All scenarios of one run.

    Attributes:
        quick: the CI form (fewer seeds, shorter flights).
        results: one per scenario, in order.
        gates_version: version of the gates file.
        wall_s: wall time of the run [s].
    """

    quick: bool
    results: tuple[ScenarioResult, ...]
    gates_version: int
    wall_s: float

    @property
    def n_passed(self) -> int:
        """Number of scenarios that passed."""
        return sum(r.passed for r in self.results)


# --- gates -------------------------------------------------------------------------------------


def _gate(d: dict[str, Any]) -> Gate:
    return Gate(
        metric=str(d["metric"]),
        unit=str(d["unit"]),
        op=GateOp(d["op"]),
        limit=float(d["limit"]),
        reason=str(d["reason"]),
    )


def load_gates(
    path: str | Path | None = None,
) -> dict[int, tuple[Gate, tuple[Gate, ...]]]:
    """The frozen gates: scenario number -> (headline gate, further gates).

    Args:
        path: a gates file (default: the one shipped, ``l1track/data/robustness_gates.toml``).
    """
    if path is None:
        text = (resources.files("l1track") / "data" / GATES_FILE).read_text()
    else:
        text = Path(path).read_text()
    data = tomllib.loads(text)
    out = {}
    for key, d in data["scenario"].items():
        out[int(key)] = (_gate(d), tuple(_gate(a) for a in d.get("also", [])))
    return out


def gates_version(path: str | Path | None = None) -> int:
    """The ``version`` of the gates file."""
    if path is None:
        text = (resources.files("l1track") / "data" / GATES_FILE).read_text()
    else:
        text = Path(path).read_text()
    return int(tomllib.loads(text)["version"])


# --- helpers -----------------------------------------------------------------------------------


def controllers() -> dict[str, ControllerConfig]:
    """Baseline, Compensative (fixed feed-forward) and Adaptive, default gains."""
    return {
        "baseline": ControllerConfig(),
        "compensative": ControllerConfig(
            kind=ControllerKind.COMPENSATIVE, feedforward=COMPENSATIVE_FEEDFORWARD
        ),
        "adaptive": ControllerConfig(kind=ControllerKind.ADAPTIVE),
    }


def paired_seeds(quick: bool, full: int = 20, short: int = 3) -> list[int]:
    return list(range(short if quick else full))


def fly_reduced(
    specs: Sequence[FlightSpec],
    reduce: Callable[[FlightResult], Any],
    *,
    histories: bool = True,
    chunk: int = 8,
) -> list[Any]:
    """Fly in parallel chunks and keep only ``reduce(result)`` of each flight (memory)."""
    out: list[Any] = []
    for k in range(0, len(specs), chunk):
        part = [s.prepare() for s in specs[k : k + chunk]]
        out.extend(reduce(r) for r in simulate_batch(part, histories=histories))
    return out


def thin_curve(t: np.ndarray, y: np.ndarray, n: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, len(t) // n)
    return np.asarray(t[::step], dtype=float), np.asarray(y[::step], dtype=float)


@dataclass
class Outcome:
    """What a scenario function returns before the gates are applied."""

    value: float
    details: dict[str, Any]
    checks: dict[str, bool] = field(default_factory=dict)
    seeds: tuple[int, ...] = ()
    figure: Figure | None = None
