"""Measurement latency, the payload (mass) step and the delay margin (scenarios 8 and 9).

Numbers and findings: ``docs/realism.md``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from l1track.control.config import BaselineGains, ControllerConfig, ControllerKind, L1Params
from l1track.control.resolve import resolve_controller
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import simulate
from l1track.experiments.delay_margin import delay_margin, diverges
from l1track.trajectories.library import Circle, Hover
from l1track.validation import ConfigError
from l1track.vehicle.params import GRAVITY_M_S2 as G
from l1track.vehicle.params import default_vehicle

BASELINE = ControllerConfig()
ADAPTIVE = ControllerConfig(kind=ControllerKind.ADAPTIVE)
# The library default before D3 was rewritten, reproduced exactly: Gamma = 20 weight-normalised
# (Gamma_SI 1,925 on 1 kg), bounds 5 N, 1 N s/m, 0.2 N s^2/m^2 per unit weight, integrator clamp
# 2 m s (= 0.258 m g / K_I). It flies the 2431fbb reference below bit for bit.
EARLIER_BASELINE = ControllerConfig(baseline=BaselineGains(integrator_authority=0.258))
EARLIER_ADAPTIVE = replace(
    EARLIER_BASELINE,
    kind=ControllerKind.ADAPTIVE,
    l1=replace(
        L1Params.weight_normalised(20.0),
        theta_lower=(-5 / G,) * 3 + (-1 / G, -0.2 / G),
        theta_upper=(5 / G,) * 3 + (1 / G, 0.2 / G),
    ),
)

# Flown at commit 2431fbb (before latency and payload existed) with the library default of that
# time (EARLIER_ADAPTIVE for "adaptive"; Baseline never reaches its integrator clamp here, so the
# D3 default Baseline flies it too), with this script's flight:
# Circle(2 rad/s), 8 s, mocap noise seed 3, motor 2 at 0.8 from 4 s. Bit-for-bit references:
# RMSE and max error as float.hex, and a few history samples (repr of float64, exact).
HEAD_REFERENCE = {
    "baseline": {
        "rmse": "0x1.01f405e03b01bp-2",
        "max_error": "0x1.20601e2b63236p-2",
        "position_w[555]": [-1.0469162099132958, -0.6211739197227601, 0.7784842887562987],
        "position_meas_w[333]": [0.22786943905767731, 0.9790239836620802, 1.0017140322529954],
        "theta_hat[777]": [0.0, 0.0, 0.0, 0.0, 0.0],
        "rotor_speed_rad_s[799]": [
            531.2353691200755,
            604.6954201240483,
            512.955425789802,
            509.14839604072745,
        ],
    },
    "adaptive": {
        "rmse": "0x1.18a6be088a026p-5",
        "max_error": "0x1.399748ae9193bp-5",
        "position_w[555]": [-0.8462813837208686, -0.6009102905166198, 0.9908455666310539],
        "position_meas_w[333]": [0.2530123457546038, 0.9773036380269401, 1.0013937808737785],
        "theta_hat[777]": [
            -0.06337384651838396,
            0.7969617300680779,
            -0.8147003270940514,
            -0.5667356138376388,
            -0.08177927674630499,
        ],
        "rotor_speed_rad_s[799]": [
            521.3719313831213,
            592.690927515401,
            527.122503535864,
            493.6081798687004,
        ],
    },
}


def _reference_flight(controller: ControllerConfig, noise: Noise) -> FlightResult:
    return simulate(
        Circle(omega_rad_s=2.0),
        controller=controller,
        duration_s=8.0,
        noise=noise,
        seed=3,
        disturbances=Disturbances.motor_fault(motor=2, factor=0.8, at_s=4.0),
    )


@pytest.mark.parametrize("name", ["baseline", "adaptive"])
def test_latency_zero_is_bit_identical_to_before(name: str) -> None:
    """No latency and no payload: the same flight, bit for bit, as before both existed.

    The controller is the one the reference was flown with (the D3 default changed Gamma, the
    bounds and the clamp, so its flight differs for reasons unrelated to latency).
    """
    ctrl = BASELINE if name == "baseline" else EARLIER_ADAPTIVE
    ref = HEAD_REFERENCE[name]
    for noise in (Noise.mocap(), Noise(position_std_m=1e-3, velocity_std_m_s=0.02, latency_s=0.0)):
        r = _reference_flight(ctrl, noise)
        h = r.histories
        assert r.rmse_m.hex() == ref["rmse"]
        assert r.max_error_m.hex() == ref["max_error"]
        # exact equality on purpose: the latency-0 path must not change a single rounding
        assert h.position_w[555].tolist() == ref["position_w[555]"]
        assert h.position_meas_w[333].tolist() == ref["position_meas_w[333]"]
        assert h.theta_hat[777].tolist() == ref["theta_hat[777]"]
        assert h.rotor_speed_rad_s[799].tolist() == ref["rotor_speed_rad_s[799]"]


@pytest.mark.parametrize("ticks", [1, 3, 7])
def test_latency_of_k_ticks_shifts_the_measurement_by_k_ticks(ticks: int) -> None:
    """Without noise, the fed-back position at tick j is the true position at tick j - k."""
    Ts = 1.0 / BASELINE.rates.control_hz
    r = simulate(
        Circle(omega_rad_s=2.0),
        controller=BASELINE,
        duration_s=8.0,
        noise=Noise(latency_s=ticks * Ts),
    )
    assert r.status is FlightStatus.COMPLETED
    p = r.histories.position_w
    pm = r.histories.position_meas_w
    # exact: the ring buffer copies the state, nothing is interpolated or recomputed
    np.testing.assert_array_equal(pm[ticks:], p[:-ticks])
    # before t = latency the controller sees the initial state
    np.testing.assert_array_equal(pm[:ticks], np.repeat(p[:1], ticks, axis=0))


def test_latency_is_resolved_to_the_physics_step() -> None:
    """4.4 ms rounds to 4 physics steps (1 kHz); the same flight as 4 ms exactly."""
    kw = {"controller": ADAPTIVE, "duration_s": 8.0}
    a = simulate(Circle(omega_rad_s=2.0), noise=Noise(latency_s=0.0044), **kw)
    b = simulate(Circle(omega_rad_s=2.0), noise=Noise(latency_s=0.004), **kw)
    c = simulate(Circle(omega_rad_s=2.0), **kw)
    np.testing.assert_array_equal(a.histories.data, b.histories.data)
    assert a.rmse_m != c.rmse_m


@pytest.mark.parametrize("bad", [-0.001, 1.5, float("nan")])
def test_latency_is_validated(bad: float) -> None:
    with pytest.raises(ConfigError, match=r"noise\.latency_s"):
        Noise(latency_s=bad)


def test_payload_is_validated_and_old_rows_still_load() -> None:
    with pytest.raises(ConfigError, match="payload_kg"):
        Disturbances.mass_step(added_kg=-0.1, at_s=5.0)
    with pytest.raises(ConfigError, match="at_s"):
        Disturbances.mass_step(added_kg=0.1, at_s=0.0)
    old = Disturbances(times_s=(0.0,), rows=((0.0,) * 3 + (1.0,) + (0.0,) * 6 + (1.0,) * 4,))
    assert old == Disturbances()


def test_payload_hover_equilibrium_needs_more_thrust() -> None:
    """A payload held from t = 0 settles (adaptive) at a collective of (m + dm) g."""
    veh = default_vehicle()
    dm = 0.2 * veh.mass_kg
    r = simulate(
        Hover(),
        controller=ADAPTIVE,
        duration_s=20.0,
        disturbances=Disturbances.constant(payload_kg=dm),
    )
    assert r.status is FlightStatus.COMPLETED
    # rotor thrusts sum to the weight at rest; 1e-3 relative: drag and residual motion
    np.testing.assert_allclose(
        r.histories.rotor_thrust_n[-1].sum(), (veh.mass_kg + dm) * 9.81, rtol=1e-3
    )


def _mass_step_metrics(r: FlightResult, at_s: float, band_m: float) -> tuple[float, float, float]:
    """(altitude drop [m], recovery time [s] to stay within band_m (inf: never), final error)."""
    h = r.histories
    t = h.t_s
    e = h.position_w[:, 2] - h.position_ref_w[:, 2]
    after = t >= at_s
    drop = float(-e[after].min())
    outside = np.nonzero(after & (np.abs(e) > band_m))[0]
    if outside.size == 0:
        recovery = 0.0
    elif outside[-1] == t.size - 1:
        recovery = float("inf")
    else:
        recovery = float(t[outside[-1] + 1] - at_s)
    return drop, recovery, float(e[-1])


def _fly_mass_step(ctrl: ControllerConfig, name: str) -> tuple[float, float, float, np.ndarray]:
    """Scenario 8 flight: (drop [m], recovery [s], final error [m], z error of the last 5 s)."""
    veh = default_vehicle()
    at_s = 10.0
    dist = Disturbances.mass_step(added_kg=0.3 * veh.mass_kg, at_s=at_s)
    band = 0.02  # m, "recovered": within 2 cm of the reference on every later sample
    r = simulate(Hover(), controller=ctrl, duration_s=30.0, disturbances=dist)
    assert r.status is FlightStatus.COMPLETED, name
    drop, recovery, final = _mass_step_metrics(r, at_s, band)
    print(f"{name}: drop {drop:.3f} m, recovery {recovery:.2f} s, final error {final:+.4f} m")
    assert drop > 0.01, f"{name}: the mass step did not act (drop {drop} m)"
    rc = resolve_controller(ctrl, veh)
    lo, hi = rc.theta_lower, rc.theta_upper
    th = r.histories.theta_hat
    # projection bound, 1e-9 absolute: rounding of the projection at the bound
    assert np.all(th >= lo - 1e-9) and np.all(th <= hi + 1e-9), name
    h = r.histories
    e = h.position_w[:, 2] - h.position_ref_w[:, 2]
    return drop, recovery, final, e[h.t_s >= 25.0]


def test_mass_step_30_percent_on_hover() -> None:
    """Scenario 8: +30 % mass at 10 s.

    Earlier setting (``EARLIER_*``, measured): baseline drop 0.836 m, never back within 2 cm
    (its clamp, 2 m s x K_I = 2.53 N, is short of the 2.94 N extra weight: 11.1 cm steady
    offset); adaptive drop 0.211 m, back within 2 cm after 4.1 s: adaptive drops less and
    recovers sooner. D3 default (Gamma_SI 100, c0 0.6 m g, integrator 0.5 m g, measured):
    baseline drop 0.836 m, back within 2 cm after 9.4 s (its integrator now covers 0.3 m g);
    adaptive drop 0.648 m, back after 14.8 s, final error +4.2 mm, still converging at 30 s
    (14 mm peak-to-peak over the last 5 s): it drops less but recovers more slowly than Baseline.
    """
    b_drop, b_rec, b_final, b_tail = _fly_mass_step(EARLIER_BASELINE, "earlier baseline")
    a_drop, a_rec, a_final, a_tail = _fly_mass_step(EARLIER_ADAPTIVE, "earlier adaptive")
    # settled: no motion left over the last 5 s (1 mm), whatever the offset
    assert np.ptp(b_tail) < 1e-3 and np.ptp(a_tail) < 1e-3
    assert a_rec < 10.0 and abs(a_final) < 1e-3  # adaptive recovers (to 1 mm at the end)
    assert abs(b_final) < 0.2  # baseline bounded: 11.1 cm steady offset (integrator clamp)
    assert a_drop < b_drop
    assert a_rec < b_rec
    # the D3 default: both recover (2 cm band, so finite recovery; 1 cm final: measured
    # 0.3 and 4.2 mm); adaptive still drops less, but recovers after Baseline, within 20 s
    d_b_drop, d_b_rec, d_b_final, _ = _fly_mass_step(BASELINE, "default baseline")
    d_a_drop, d_a_rec, d_a_final, _ = _fly_mass_step(ADAPTIVE, "default adaptive")
    assert abs(d_b_final) < 0.01 and abs(d_a_final) < 0.01
    assert d_a_drop < d_b_drop
    assert d_b_rec < d_a_rec < 20.0  # the D3 default loses here (measured 9.4 vs 14.8 s)


def test_diverges_distinguishes_stable_from_unstable() -> None:
    """D3 default: flown delay margin 186 ms, so 0 s is stable and 0.3 s diverges.

    (The earlier setting, margin 41 ms, diverges at 0.1 s already.)
    """
    assert not diverges(0.0, controller=ADAPTIVE, duration_s=8.0)
    assert diverges(0.3, controller=ADAPTIVE, duration_s=8.0)


def test_delay_margin_coarse() -> None:
    """Coarse scenario 9 (10 ms bracket, 12 s flights); the 2 ms margins are in the docs.

    Measured with this test (D3 default): baseline 206 ms, adaptive 190 ms. Earlier, at 2 ms
    (20 s flights, absolute criteria): baseline 0.2275 s, adaptive with the earlier setting
    (Gamma = 20 weight-normalised) 0.04125 s.
    """
    b = delay_margin(ControllerKind.BASELINE, tolerance_s=0.01, scan_step_s=0.05, duration_s=12.0)
    a = delay_margin(ControllerKind.ADAPTIVE, tolerance_s=0.01, scan_step_s=0.02, duration_s=12.0)
    print(f"delay margin: baseline {b.margin_s * 1e3:.0f} ms, adaptive {a.margin_s * 1e3:.0f} ms")
    for m in (a, b):
        assert m.hi_s - m.lo_s <= 0.01
        assert not diverges(m.lo_s, controller=ControllerConfig(kind=m.kind), duration_s=12.0)
        assert diverges(m.hi_s, controller=ControllerConfig(kind=m.kind), duration_s=12.0)
    # a motion-capture latency (Vicon 6-7 ms) is well inside both margins
    assert a.margin_s > 0.02 and b.margin_s > 0.02
