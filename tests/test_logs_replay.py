"""Replay of a log's reference in simulation, logged error beside the simulated ones."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from l1track.cli import main
from l1track.logs.reader import load_log
from l1track.logs.replay import replay_log
from l1track.vehicle.params import Aerodynamics, Rotors, Vehicle

DATA = Path(__file__).parent / "data"
# the vehicle identified from the ETH CSV (docs/logs.md), rounded
ETH = Vehicle(
    mass_kg=1.5,
    rotors=Rotors(thrust_coeff_n_per_rad2_s2=1.643e-05, motor_time_constant_s=0.04),
    aero=Aerodynamics(
        rotor_drag_n_s_per_m=(0.534, 0.545, 0.533), quadratic_drag_n_s2_per_m2=0.0025
    ),
)


def test_sitl_setpoints_replayed_with_logged_error():
    pytest.importorskip("pyulog", reason="ULog reading needs the logs extra (pyulog)")
    r = replay_log(load_log(DATA / "px4-ulog" / "sample_px4_events.ulg"), ETH)
    assert r.reference_from == "setpoints"
    # measured 0.041 m over the off-the-ground run 19.4-25.6 s
    assert r.logged_rmse_m is not None and 0.0 < r.logged_rmse_m < 0.2
    for name in ("baseline", "adaptive"):
        assert r.status[name] == "completed" and math.isfinite(r.rmse_m[name])


def test_csv_path_replayed_by_both_controllers(capsys):
    path = DATA / "eth-data-driven-dynamics" / "quadrotor_model_50hz.csv"
    r = replay_log(load_log(path), ETH)
    assert r.reference_from == "flown path" and r.logged_rmse_m is None
    assert r.max_speed_m_s > 5.0  # the ETH flight reaches 7 m/s
    assert r.status["baseline"] == "completed" and r.status["adaptive"] == "completed"
    # measured 0.19 m (Baseline) and 0.03 m (Adaptive): L1 removes most of the drag error
    assert r.rmse_m["adaptive"] < r.rmse_m["baseline"]
    assert main(["log", "replay", str(path)]) == 0
    assert "simulated adaptive: RMSE" in capsys.readouterr().out
