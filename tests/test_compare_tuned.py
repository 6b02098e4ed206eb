"""The comparison's faster per-vehicle setting: one place in code, the same in examples/."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from l1track.cli import main
from l1track.control.config import ControllerKind
from l1track.interop import compare_rotorpy as cr
from l1track.io.config import load_config
from l1track.validation import ConfigError
from l1track.vehicle.presets import hummingbird

FAST = Path(__file__).resolve().parents[1] / "examples" / "hummingbird_fast.toml"


def test_example_file_is_the_tuned_config_on_the_hummingbird_preset():
    cfg = load_config(FAST)
    assert cfg.controller == cr.tuned_config("hummingbird", ControllerKind.ADAPTIVE)
    # the written-out vehicle is the preset (the name included)
    assert cfg.vehicle == hummingbird()
    base = cr.tuned_config("hummingbird", ControllerKind.BASELINE)
    assert replace(base, kind=ControllerKind.ADAPTIVE) == cfg.controller


def test_l1track_check_passes_the_tuned_setting(capsys):
    assert main(["check", "--config", str(FAST)]) == 0
    out = capsys.readouterr().out
    assert "overall: PASS" in out and "attitude_lag_margin         PASS" in out


def test_no_tuned_setting_for_other_vehicles():
    with pytest.raises(ConfigError, match="vehicle"):
        cr.tuned_config("crazyflie", ControllerKind.ADAPTIVE)
