"""``fly --plant rotorpy`` and ``compare-rotorpy``."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("rotorpy", reason="RotorPy is the optional extra l1track[rotorpy]")

from l1track.cli import main
from l1track.interop import compare_rotorpy as cr

FLY_KEYS = {
    "status",
    "crashed",
    "crash_reason",
    "t_end_s",
    "rmse_m",
    "max_error_m",
    "saturation_fraction",
    "limited_fraction",
    "fallback_events",
    "max_tilt_deg",
    "steps",
    "wall_s",
    "steps_per_second",
    "rmse_window_s",
    "seed",
    "controller",
    "trajectory",
    "omega",
    "duration_s",
}


def _fly(capsys, *extra):
    rc = main(["fly", "--json", "--vehicle", "hummingbird", "--controller", "adaptive", *extra])
    out = capsys.readouterr().out
    return rc, json.loads(out)


def test_fly_plant_rotorpy_prints_fly_keys_and_flies_in_wind(capsys):
    """8 s of hover in RotorPy with a 2 m/s constant wind: completes, fly's keys."""
    rc, s = _fly(
        capsys,
        "--plant",
        "rotorpy",
        "--duration",
        "8",
        "--trajectory",
        "hover",
        "--wind",
        "constant",
        "--wind-velocity",
        "2",
        "0",
        "0",
    )
    _, ref = _fly(capsys, "--duration", "8", "--trajectory", "hover")
    assert rc == 0
    assert set(s) >= set(ref) - {"feedforward"} >= FLY_KEYS - {"feedforward"}
    assert s["status"] == "completed" and s["plant"] == "rotorpy" and s["wind"] == "constant"
    # the hover is held against 2 m/s of wind: measured 0.054 m RMSE over [2, 8] s on the
    # Hummingbird with the D3 default (Gamma_SI = 0.5^2 x 100 = 25: the estimate converges over
    # several seconds; the earlier, 19x faster default held 1 cm in 2.5 s). Bound 1.5x.
    assert s["rmse_m"] < 0.08, s


def test_rotorpy_flags_without_the_plant_are_refused(capsys):
    assert main(["fly", "--wind", "constant"]) == 2
    assert "fly: --wind needs --plant rotorpy" in capsys.readouterr().err


def test_bad_sim_rate_exits_2_with_one_line(capsys):
    rc = main(["fly", "--plant", "rotorpy", "--vehicle", "hummingbird", "--sim-rate", "750"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "sim_rate = 750" in err


def test_comparison_case_and_table():
    """One 1.2 s hover case: five controllers fly and the table states the ratio to SE3."""
    res = cr.run_case(
        cr.Case(vehicle="hummingbird", trajectory="hover", condition="wind3", duration_s=1.2),
        tuned=True,
    )
    assert set(res.rmse_m) == {"se3", "baseline", "adaptive", "baseline_fast", "adaptive_fast"}
    assert all(v is not None for v in res.rmse_m.values())
    table = cr.markdown_table([res])
    assert "Adaptive/SE3" in table and f"{res.ratio('adaptive'):.2f}" in table
    assert "Adaptive-fast/SE3" in table and f"{res.ratio('adaptive_fast'):.2f}" in table
    # without the tuned columns the table has none of them
    plain = cr.CaseResult(case=res.case, rmse_m={k: res.rmse_m[k] for k in ("se3", "baseline")})
    assert "fast" not in cr.markdown_table([plain])


def test_tuned_without_a_setting_for_the_vehicle_exits_2(capsys):
    assert main(["compare-rotorpy", "--quick", "--tuned", "--vehicle", "crazyflie"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--tuned" in err and "crazyflie" in err


@pytest.mark.slow
def test_compare_rotorpy_quick_writes_table_and_figure(tmp_path, capsys):
    """``--quick --tuned``: 4 cases x 5 controllers x 3 s (slow: 115 s on the loaded machine)."""
    assert main(["compare-rotorpy", "--quick", "--tuned", "--out", str(tmp_path)]) == 0
    table = (tmp_path / "table.md").read_text()
    assert table.count("| hummingbird |") == 4 and "Adaptive-fast/SE3" in table
    assert (tmp_path / "ratios.png").stat().st_size > 1000
    rows = json.loads((tmp_path / "results.json").read_text())["rows"]
    # calm hover starts on the reference: every RMSE is 0 and it has no ratio; every other row has
    flown = [r for r in rows if r["rmse_m"]["se3"] > 0.0]
    assert len(flown) == 3
    assert all(r["adaptive_over_se3"] is not None for r in flown)
    assert all(r["adaptive_fast_over_se3"] is not None for r in flown)
