"""Identification from logs: a simulated flight identified back, the ETH flight, refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from l1track.cli import main
from l1track.engine.simulate import simulate
from l1track.io.config import load_config
from l1track.logs.identify import identify_log
from l1track.logs.reader import load_log
from l1track.logs.simlog import log_from_simulation
from l1track.trajectories.library import Eight
from l1track.vehicle.params import Aerodynamics, Vehicle

DATA = Path(__file__).parent / "data"
CSV = DATA / "eth-data-driven-dynamics" / "quadrotor_model_50hz.csv"
SITL = DATA / "px4-ulog" / "sample_px4_events.ulg"


@pytest.fixture(scope="module")
def known():
    """A vehicle with drag unlike the default's, flown on an Eight (speed varies 0-3.6 m/s)."""
    vehicle = Vehicle(
        mass_kg=1.2,
        aero=Aerodynamics(rotor_drag_n_s_per_m=(0.30, 0.42, 0.24), quadratic_drag_n_s2_per_m2=0.06),
    )
    res = simulate(Eight(omega_rad_s=1.5), vehicle=vehicle, duration_s=30.0)
    assert res.status.value == "completed"
    return vehicle, identify_log(log_from_simulation(res, vehicle), mass_kg=1.2, base=vehicle)


def test_simulated_flight_with_known_drag_is_identified_back(known):
    # The proof that the identification is right: the accelerometer of the synthetic log is
    # the numerical derivative of the simulated velocity (not the plant's force formula), and
    # the fit must return the plant's A and c_q. Tolerance 5 %: central differences at 100 Hz
    # and the rotor-speed ratio estimated from the fitted thrust curve (measured: <= 2 %).
    vehicle, r = known
    got = r.vehicle.aero
    np.testing.assert_allclose(
        got.rotor_drag_n_s_per_m[:2], vehicle.aero.rotor_drag_n_s_per_m[:2], rtol=0.05
    )
    np.testing.assert_allclose(
        got.quadratic_drag_n_s2_per_m2, vehicle.aero.quadratic_drag_n_s2_per_m2, rtol=0.05
    )
    assert r.forces.drag is not None and r.forces.drag.quality.r2_test > 0.99
    # thrust: k_f from T(1) = k_f w_max^2 with u = w / w_max (measured 0.5 %)
    np.testing.assert_allclose(
        r.vehicle.rotors.thrust_coeff_n_per_rad2_s2,
        vehicle.rotors.thrust_coeff_n_per_rad2_s2,
        rtol=0.02,
    )
    assert r.forces.thrust is not None
    np.testing.assert_allclose(
        r.forces.thrust.thrust_to_weight, vehicle.thrust_to_weight, rtol=0.02
    )


def test_simulated_attitude_lag_matches_tunes_fit(known):
    # tune fits the same vehicle's attitude loop from its own step flight: tau + delay
    # 0.097 s on this airframe; the log fit (different excitation, tilts instead of forces)
    # must agree within 20 % (measured 0.09-0.10 s on Eights of 1-2 rad/s).
    _, r = known
    fitted = [a for a in r.attitude if a.identified]
    assert fitted, [a.refusal for a in r.attitude]
    assert r.simulated_attitude is not None
    sim_lag = r.simulated_attitude["time_constant_s"] + r.simulated_attitude["delay_s"]
    for a in fitted:
        assert a.effective_lag_s == pytest.approx(sim_lag, rel=0.2), a.axis
        assert a.quality is not None and a.quality.r2_test > 0.9
        assert a.fit is not None and a.fit.gain == pytest.approx(1.0, abs=0.1)


def test_eth_flight_identification_is_plausible():
    r = identify_log(load_log(CSV), mass_kg=1.5)
    d, th = r.forces.drag, r.forces.thrust
    assert d is not None and th is not None
    # rotor drag: the full 100 Hz CSV gives 0.356 / 0.363 1/s; an isotropic rotor, so the two
    # axes within 10 % of each other, and in 0.30-0.42 1/s (the 50 Hz copy gives the same)
    assert 0.30 < d.a_x_per_kg.value < 0.42 and 0.30 < d.a_y_per_kg.value < 0.42
    assert abs(d.a_x_per_kg.value / d.a_y_per_kg.value - 1.0) < 0.1
    # Gazebo's multirotor model has rotor drag but no fuselage drag: c_q/m must be small
    assert d.c_q_per_kg.value < 0.01
    # held-out horizontal specific force: R^2 0.997, RMS 0.035 vs 0.70 m/s^2 for zero drag
    assert d.quality.r2_test > 0.99
    assert d.quality.rms_test < 0.1 * d.quality.rms_reference_test
    # hover: 4 T(u_h) = m g at the mean command of a level flight (0.712); T/W of a SITL iris
    assert th.hover_command == pytest.approx(0.712, abs=0.02)
    assert 1.6 < th.thrust_to_weight < 2.4
    # the mass is never claimed
    assert any(x.name == "mass_kg" for x in r.refusals)
    assert not any(a.identified for a in r.attitude)  # the CSV has no attitude setpoint


def test_sitl_takeoff_attitude_refused_with_reason():
    pytest.importorskip("pyulog", reason="ULog reading needs the logs extra (pyulog)")
    r = identify_log(load_log(SITL))
    for a in r.attitude:
        assert not a.identified
        assert a.refusal is not None and "too little excitation" in a.refusal.reason
    assert r.forces.drag is None  # hovering take-off: 0.03 m/s horizontal
    # the hover point is identified: PX4's own hover-thrust estimator says 0.488 over the
    # flight and the fit 0.490 (motor commands at 10 Hz; 0.02 is 4 % of the hover command)
    assert r.forces.thrust is not None and r.px4_hover_thrust is not None
    assert r.forces.thrust.hover_command == pytest.approx(r.px4_hover_thrust, abs=0.02)
    names = {x.name for x in r.refusals}
    assert "drag (a_x, a_y, c_q)" in names and "attitude roll" in names


def test_identify_cli_writes_a_vehicle_that_fly_check_and_tune_accept(tmp_path, capsys):
    out = tmp_path / "vehicle.toml"
    assert main(["identify", "--log", str(CSV), "--mass", "1.5", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "horizontal specific force: held-out R^2" in text
    cfg = load_config(out)
    assert cfg.vehicle.mass_kg == 1.5 and cfg.vehicle.aero.rotor_drag_scales_with_speed
    report = json.loads((tmp_path / "vehicle.identification.json").read_text())
    assert report["drag"]["quality"]["r2_test"] > 0.99
    assert main(["fly", "--config", str(out), "--trajectory", "circle", "--json"]) == 0
    flown = json.loads(capsys.readouterr().out)
    assert flown["status"] == "completed"
    assert main(["check", "--config", str(out)]) == 0
    capsys.readouterr()
    assert main(["tune", "--config", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stable"]


def test_identify_cli_refuses_bad_segment_and_mass(capsys):
    assert main(["identify", "--log", str(CSV), "--segment", "10:5"]) == 2
    assert "--segment" in capsys.readouterr().err
    assert main(["identify", "--log", str(CSV), "--mass", "-1"]) == 2
    assert "--mass" in capsys.readouterr().err
    assert main(["identify", "--log", str(CSV), "--segment", "100:200"]) == 2
    assert "no common samples" in capsys.readouterr().err


def test_segment_restricts_the_fit():
    full = identify_log(load_log(CSV), mass_kg=1.5)
    part = identify_log(load_log(CSV), mass_kg=1.5, segment=(20.0, 56.0))
    assert part.segment_s[0] >= 20.0
    assert part.forces.drag is not None and full.forces.drag is not None
    # same vehicle, fewer samples: same drag within 5 %
    assert part.forces.drag.a_x_per_kg.value == pytest.approx(
        full.forces.drag.a_x_per_kg.value, rel=0.05
    )
