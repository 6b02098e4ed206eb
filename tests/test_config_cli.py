"""Bad configuration and bad command lines are refused clearly; the CLI prints JSON."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from l1track.cli import main
from l1track.control.config import BaselineGains, ControllerConfig, GainUnits, L1Params, Rates
from l1track.io.config import config_from_dict, load_config
from l1track.validation import ConfigError
from l1track.vehicle.params import Vehicle


def test_every_bad_field_is_listed_in_one_error():
    with pytest.raises(ConfigError) as info:
        config_from_dict(
            {
                "vehicle": {
                    "mass_kg": -1.0,
                    "inertia_kg_m2": [0.01, 0.01, math.nan],
                    "rotors": {"arm": 0.2},
                },
                "controller": {"kind": "fuzzy", "rates": {"control_hz": 300.0}},
                "flight": {"duratoin_s": 5},
            }
        )
    msg = str(info.value)
    for part in (
        "vehicle.mass_kg = -1.0",
        "vehicle.inertia_kg_m2",
        "vehicle.rotors.arm",
        "unknown key",
        "controller.kind = 'fuzzy'",
        "controller.rates.control_hz",
        "flight.duratoin_s",
    ):
        assert part in msg, part
    assert len(info.value.problems) >= 6


def test_dataclasses_refuse_bad_values_naming_the_field():
    with pytest.raises(ConfigError, match=r"vehicle.inertia_kg_m2 .* triangle"):
        Vehicle(inertia_kg_m2=(0.001, 0.001, 0.01))
    with pytest.raises(ConfigError, match=r"rates.physics_hz = 0"):
        Rates(physics_hz=0.0)
    with pytest.raises(ConfigError, match=r"l1.filter_cutoff_rad_s = 400.0: must be below"):
        ControllerConfig(l1=L1Params(filter_cutoff_rad_s=400.0))
    with pytest.raises(ConfigError, match=r"l1.theta_upper\[3\]"):
        L1Params(theta_lower=(0, 0, 0, 1, 0), theta_upper=(1, 1, 1, 0.5, 1))


def test_malformed_and_missing_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\nmass_kg = 1")
    with pytest.raises(ConfigError, match=r"bad\.toml"):
        load_config(bad)
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.toml")


def _run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_fly_json_has_the_documented_keys(capsys):
    code, out, err = _run(
        ["fly", "--trajectory", "circle", "--omega", "1", "--duration", "10", "--json"], capsys
    )
    assert code == 0, err
    d = json.loads(out)
    for k in (
        "rmse_m",
        "status",
        "crashed",
        "controller",
        "trajectory",
        "omega",
        "duration_s",
        "saturation_fraction",
        "steps_per_second",
    ):
        assert k in d
    assert d["status"] == "completed" and not d["crashed"]


def test_fly_out_writes_log_and_plots(tmp_path, capsys):
    code, _, err = _run(
        ["fly", "--controller", "adaptive", "--duration", "9", "--out", str(tmp_path / "o")], capsys
    )
    assert code == 0, err
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert {
        "flight.npz",
        "summary.json",
        "xy.png",
        "error.png",
        "throttle.png",
        "adaptive.png",
    } <= names


@pytest.mark.parametrize(
    "args, needle",
    [
        (["fly", "--omega", "nan"], "omega_rad_s"),
        (["fly", "--omega", "fast"], "invalid float value"),
        (["fly", "--bogus"], "unrecognized arguments"),
        (["fly", "--config", "/nonexistent.toml"], "file not found"),
        (["fly", "--duration", "-3"], "duration_s"),
        (["fly", "--out", "/proc/forbidden"], "--out"),
    ],
)
def test_bad_command_lines_exit_2_with_one_line(args, needle, capsys):
    code, out, err = _run(args, capsys)
    assert code == 2
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert out == ""


def test_unstable_gains_are_refused_before_flying(tmp_path, capsys):
    cfg = tmp_path / "si.toml"
    cfg.write_text('[controller.baseline]\nunits = "si"\n')
    code, _, err = _run(["fly", "--config", str(cfg)], capsys)
    assert code == 2 and "A_ref is not Hurwitz" in err
    code, out, _ = _run(["check", "--config", str(cfg), "--json"], capsys)
    assert code == 1
    failed = {c["name"] for c in json.loads(out)["checks"] if not c["passed"]}
    assert "a_ref_hurwitz" in failed
    ok = BaselineGains(units=GainUnits.WEIGHT_NORMALISED)
    assert ok.si(1.0)[0][0] == pytest.approx(0.377 * 9.81)


def test_check_passes_for_paper_tuning_and_fails_for_low_cutoff(tmp_path, capsys):
    code, out, _ = _run(["check", "--json"], capsys)
    assert code == 0 and json.loads(out)["passed"]
    cfg = tmp_path / "wf.toml"
    # the L1-norm condition bounds the plant's drag class (twice the vehicle's drag, capped by the
    # projection box: docs/decisions.md D13): a draggy vehicle and a low cut-off fail it
    cfg.write_text(
        "[vehicle.aero]\nquadratic_drag_n_s2_per_m2 = 0.5\n"
        "[controller.l1]\nfilter_cutoff_rad_s = 0.5\ntheta_upper = [5, 5, 5, 2, 0.6]\n"
    )
    code, out, _ = _run(["check", "--config", str(cfg), "--json"], capsys)
    failed = {c["name"] for c in json.loads(out)["checks"] if not c["passed"]}
    assert code == 1 and "l1_norm_condition" in failed


def test_console_script_runs_as_a_process():
    r = subprocess.run(
        [sys.executable, "-m", "l1track.cli", "--version"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0 and "l1track" in r.stdout


def test_example_config_loads_checks_and_flies(capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "config_adaptive.toml"
    cfg = load_config(path)
    assert cfg.controller.kind.value == "adaptive"
    code, out, err = _run(["fly", "--config", str(path), "--duration", "9", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["status"] == "completed"
    code, _, _ = _run(["check", "--config", str(path)], capsys)
    assert code == 0


def test_compensative_flies_with_identified_or_given_feedforward(tmp_path, capsys):
    # no coefficients anywhere: the paper's procedure (Nelder-Mead on Circle 1) runs first
    code, out, err = _run(
        ["fly", "--controller", "compensative", "--duration", "10", "--json"], capsys
    )
    assert code == 0, err
    ff = json.loads(out)["feedforward"]
    assert ff["linear_n_s_per_m"] != 0.0
    path = tmp_path / "ff.toml"
    path.write_text("[feedforward]\nlinear_n_s_per_m = 0.25\n")
    code, out, err = _run(
        [
            "fly",
            "--controller",
            "compensative",
            "--feedforward",
            str(path),
            "--duration",
            "10",
            "--json",
        ],
        capsys,
    )
    assert code == 0, err
    assert json.loads(out)["feedforward"] == {
        "linear_n_s_per_m": 0.25,
        "quadratic_n_s2_per_m2": 0.0,
    }
