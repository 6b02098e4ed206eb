"""``l1track robustness``: the 21 scenarios of docs/reliability.md against frozen gates.

The quick form runs here through the CLI (the CI form); the full form is ``@pytest.mark.slow``.
Neither asserts that every scenario passes: the report states pass/fail per scenario (and the
exit code says whether all passed); the scenarios' own pass/fail is the product under test,
and docs/robustness.md lists where the current controllers fail a gate.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

from l1track.cli import main
from l1track.control.config import ControllerConfig
from l1track.control.stepwise import Measurement
from l1track.experiments.robustness import (
    Glitch,
    MeasurementGuard,
    ScenarioId,
    fly_with_glitch,
    load_gates,
)


def test_gates_file_has_one_gate_with_a_reason_per_scenario():
    gates = load_gates()
    assert sorted(gates) == list(range(1, 22))
    for n, (gate, also) in gates.items():
        for g in (gate, *also):
            assert math.isfinite(g.limit), n
            assert len(g.reason) > 20, f"scenario {n}: gate {g.metric} needs a reason"
            assert "CALIBRATE" not in g.reason, f"scenario {n}: gate {g.metric} not calibrated"


def test_guard_rejects_nan_stale_and_jumping_samples():
    g = MeasurementGuard()
    rng = np.random.default_rng(0)
    good = [
        Measurement(
            position_w=np.array([0.0, 0.0, 1.0]) + rng.normal(0, 1e-3, 3), velocity_w=[0, 0, 0]
        )
    ]
    for k in range(5):
        m = Measurement(
            position_w=np.array([0.0, 0.0, 1.0]) + rng.normal(0, 1e-3, 3), velocity_w=[0, 0, 0]
        )
        assert np.isfinite(g.filter(0.01 * k, m).position_w).all()
        good.append(m)
    # frozen: the third identical sample in a row is rejected
    assert np.isfinite(g.filter(0.05, good[-1]).position_w).all()
    assert not np.isfinite(g.filter(0.06, good[-1]).position_w).all()
    # a 0.5 m jump is outside the 0.2 m gate
    jump = Measurement(position_w=[0.5, 0, 1], velocity_w=[0, 0, 0])
    assert not np.isfinite(g.filter(0.07, jump).position_w).all()
    nan = Measurement(position_w=[np.nan, 0, 1], velocity_w=[0, 0, 0])
    assert not np.isfinite(g.filter(0.08, nan).position_w).all()
    assert g.rejected == 3


def test_long_freeze_is_detected_and_the_fallback_levels():
    mx, rejected, counts, _ = fly_with_glitch(
        ControllerConfig(), Glitch.FREEZE_LONG, duration_s=4.0
    )
    # 1 s of frozen samples at 100 Hz: all but the first two rejected
    assert rejected >= 98
    assert counts["hold_last"] == 10 or counts["hold_last"] == 11  # hold_s = 0.1 s
    assert counts["level_hover"] > 80
    assert mx < 1.0  # bounded: level hover for 0.9 s drifts, it does not diverge


def _check_report(report: dict, n: int) -> None:
    assert report["n_scenarios"] == n
    assert [s["scenario"] for s in report["scenarios"]] == list(range(1, n + 1))
    for s in report["scenarios"]:
        assert isinstance(s["passed"], bool)
        assert s["gates"] and all(isinstance(g["passed"], bool) for g in s["gates"])
        assert "exception" not in s["details"], (s["scenario"], s["details"])
        assert s["passed"] == (all(g["passed"] for g in s["gates"]) and all(s["checks"].values()))
    assert report["n_passed"] == sum(s["passed"] for s in report["scenarios"])


def test_quick_form_through_the_cli_lists_21_scenarios_with_pass_fail(tmp_path, capsys):
    t0 = time.perf_counter()
    code = main(["robustness", "--quick", "--json", "--out", str(tmp_path / "r")])
    wall = time.perf_counter() - t0
    out = capsys.readouterr().out
    report = json.loads(out)
    _check_report(report, len(ScenarioId))
    assert code == (0 if report["n_passed"] == 21 else 1)
    files = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"robustness.md", "robustness.json"} <= files
    for s in report["scenarios"]:
        if s["figure"] is not None:
            assert s["figure"] in files
    assert sum(s["figure"] is not None for s in report["scenarios"]) >= 10
    md = (tmp_path / "r" / "robustness.md").read_text()
    assert md.count("\n| ") >= 21
    print(f"quick robustness: {report['n_passed']}/21 pass, {wall:.1f} s")
    assert wall < 120.0  # CI budget; measured ~35 s on 2 shared cores


def test_bad_only_is_refused_with_one_line(tmp_path, capsys):
    assert main(["robustness", "--only", "22", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--only 22" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_full_form_lists_21_scenarios(capsys):
    code = main(["robustness", "--json"])
    report = json.loads(capsys.readouterr().out)
    _check_report(report, 21)
    assert code == (0 if report["n_passed"] == 21 else 1)
