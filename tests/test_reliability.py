"""Reliability scenarios (``docs/reliability.md``) on the default vehicle.

#3 Dryden turbulence, #4 1-cos gust, #5 motor loss of effectiveness, #7 battery sag,
#16 determinism. Bands hold on every sample after a settle window; each stochastic check
prints its seeds when it fails. Bands marked "calibrated" were measured on the current code
(how: in the comment next to each) and frozen; do not loosen them without a written reason.
Numbers and findings: ``docs/wind.md``. The CI versions fly fewer seeds or shorter flights;
the full versions are ``@pytest.mark.slow``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest

from l1track.control.config import BaselineGains, ControllerConfig, ControllerKind, L1Params
from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.wind import DrydenTurbulence, GustShape, OneMinusCosineGust, with_wind
from l1track.engine.batch import simulate_batch
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import prepare_flight, simulate
from l1track.trajectories.library import Hover
from l1track.vehicle.params import GRAVITY_M_S2 as G

BASELINE = ControllerConfig()
ADAPTIVE = ControllerConfig(kind=ControllerKind.ADAPTIVE)
# The library default before D3 was rewritten, reproduced exactly (it flies the earlier
# reference flights bit for bit, tests/test_realism.py): Gamma = 20 weight-normalised (Gamma_SI
# 1,925 on 1 kg), bounds 5 N, 1 N s/m, 0.2 N s^2/m^2, integrator clamp 2 m s = 0.258 m g / K_I.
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
CONTROLLERS = {"baseline": BASELINE, "adaptive": ADAPTIVE}
HOVER = Hover()  # (0, 0, 1) m, heading 0
SETTLE_S = 2.0


def _fly_turbulence(
    turbulence: DrydenTurbulence, seeds: list[int], duration_s: float
) -> dict[str, list[FlightResult]]:
    """Hover in turbulence, one realisation per seed, both controllers, via simulate_batch."""
    winds = {
        s: with_wind(Disturbances(), turbulence.generate(duration_s, seed=s), duration_s=duration_s)
        for s in seeds
    }
    out = {}
    for name, ctrl in CONTROLLERS.items():
        flights = [
            prepare_flight(
                HOVER,
                controller=ctrl,
                duration_s=duration_s,
                disturbances=winds[s],
                seed=s,
                settle_s=SETTLE_S,
            )
            for s in seeds
        ]
        out[name] = list(simulate_batch(flights, histories=True))
    return out


def _check_turbulence(
    runs: dict[str, list[FlightResult]], seeds: list[int], band_m: dict[str, float]
) -> dict[str, float]:
    medians = {}
    for name, results in runs.items():
        for s, r in zip(seeds, results, strict=True):
            h = r.histories
            assert r.status is FlightStatus.COMPLETED, f"{name} seed={s}: {r.status}"
            assert np.isfinite(h.data).all(), f"{name} seed={s}: non-finite history"
            late = h.t_s >= SETTLE_S
            worst = h.error_norm_m[late].max()
            assert worst < band_m[name], f"{name} seed={s}: |p - p_d| = {worst:.4f} m"
        medians[name] = float(np.median([r.rmse_m for r in results]))
    # the disturbance acted: baseline RMSE of at least 1 cm in every flight
    for s, r in zip(seeds, runs["baseline"], strict=True):
        assert r.rmse_m > 0.01, f"baseline seed={s}: rmse {r.rmse_m:.4f} m, did the wind act?"
    assert medians["adaptive"] <= medians["baseline"], f"seeds={seeds}: median RMSE {medians}"
    return medians


# --- #3 Dryden turbulence ---------------------------------------------------------------------

# Bands calibrated on 20 seeds x 60 s (seeds 0..19, docs/wind.md): largest |p - p_d| after
# 2 s. Baseline (unchanged by D3: its clamp is not reached): light 0.211 m, moderate 0.858 m.
# Adaptive recalibrated for the D3 default (Gamma_SI 100, c0 0.6 m g, integrator 0.5 m g):
# light 0.204 m, moderate 0.889 m (the earlier setting: 0.058 and 0.233 m). Median RMSE,
# adaptive / baseline: light 0.0379 / 0.0405 m, moderate 0.1191 / 0.1339 m (earlier setting
# 0.0117 and 0.0369 m). Frozen at about 1.3x.
LIGHT_BAND_M = {"adaptive": 0.265, "baseline": 0.28}
MODERATE_BAND_M = {"adaptive": 1.15, "baseline": 1.10}


def test_dryden_light_hover_no_divergence_and_adaptive_median_rmse_below_baseline():
    # measured, seeds 0..9 x 30 s: median RMSE adaptive 0.0302 m, baseline 0.0332 m (earlier
    # setting 0.0103 m); largest error adaptive 0.136 m, baseline 0.128 m
    seeds = list(range(10))
    runs = _fly_turbulence(DrydenTurbulence.light(), seeds, 30.0)
    med = _check_turbulence(runs, seeds, LIGHT_BAND_M)
    print(f"#3 light, seeds {seeds}, 30 s: median RMSE {med}")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("level", "band"), [("light", LIGHT_BAND_M), ("moderate", MODERATE_BAND_M)]
)
def test_dryden_20_seeds_x_60_s(level, band):
    seeds = list(range(20))
    runs = _fly_turbulence(getattr(DrydenTurbulence, level)(), seeds, 60.0)
    med = _check_turbulence(runs, seeds, band)
    print(f"#3 {level}, 20 seeds x 60 s: median RMSE {med}")


# --- #4 discrete gust -------------------------------------------------------------------------

GUST_START_S = 5.0
RECOVERY_BAND_M = 0.01


def gust_response(ctrl: ControllerConfig, rise_s: float, shape: GustShape) -> tuple[float, float]:
    """Peak |p - p_d| [m] after a 3.5 m/s x-gust at 5 s, and the recovery time [s]: from the
    onset until the error stays below 1 cm."""
    gust = OneMinusCosineGust(
        amplitude_m_s=3.5, rise_time_s=rise_s, start_s=GUST_START_S, shape=shape
    )
    res = simulate(
        HOVER,
        controller=ctrl,
        duration_s=25.0,
        disturbances=with_wind(Disturbances(), gust, duration_s=25.0),
    )
    assert res.status is FlightStatus.COMPLETED
    h = res.histories
    after = h.t_s >= GUST_START_S
    e = h.error_norm_m
    above = np.nonzero(after & (e > RECOVERY_BAND_M))[0]
    recovery = float(h.t_s[above[-1]] - GUST_START_S) if above.size else 0.0
    # recovered before the end of the flight, with margin
    assert recovery < 25.0 - GUST_START_S - 5.0
    return float(e[after].max()), recovery


# Earlier setting (EARLIER_*), calibrated (deterministic flights, no noise; docs/wind.md table):
# 8785C step gust, peak adaptive 3.05 / 2.73 / 2.03 cm, baseline 10.10 / 9.95 / 9.40 cm for
# rise 0.5 / 1 / 2 s; recovery to 1 cm adaptive 3.4 / 3.7 / 4.2 s, baseline 6.6 / 6.9 / 7.6 s.
# Frozen at ~1.15x.
GUST_PEAK_MAX_M = {0.5: 0.035, 1.0: 0.032, 2.0: 0.024}
GUST_RECOVERY_MAX_S = {0.5: 4.0, 1.0: 4.3, 2.0: 4.9}
# D3 default (Gamma_SI 100, c0 0.6 m g, integrator 0.5 m g), recalibrated for the D3 default
# the same way: adaptive peak 8.45 / 8.26 / 7.58 cm, recovery 9.75 / 10.06 / 10.69 s; Baseline
# unchanged (its integrator clamp is not reached). Adaptive still peaks below Baseline but
# recovers 1.41..1.47x slower than Baseline. Frozen at ~1.15x.
DEFAULT_GUST_PEAK_MAX_M = {0.5: 0.097, 1.0: 0.095, 2.0: 0.087}
DEFAULT_GUST_RECOVERY_MAX_S = {0.5: 11.2, 1.0: 11.6, 2.0: 12.3}


@pytest.mark.parametrize("rise_s", [0.5, 1.0, 2.0])
def test_one_minus_cosine_gust_adaptive_peak_below_baseline(rise_s):
    """Peak below Baseline for both settings; faster recovery only for the earlier setting."""
    peak_b, rec_b = gust_response(BASELINE, rise_s, GustShape.STEP)
    assert peak_b > 0.05, "the gust acted on the baseline (peak above 5 cm)"
    # the earlier setting: adaptive peaks lower and recovers sooner than Baseline
    peak_e, rec_e = gust_response(EARLIER_ADAPTIVE, rise_s, GustShape.STEP)
    peak_eb, rec_eb = gust_response(EARLIER_BASELINE, rise_s, GustShape.STEP)
    # the D3 default: adaptive peaks lower, but recovers after Baseline (pinned, within 1.6x)
    peak_a, rec_a = gust_response(ADAPTIVE, rise_s, GustShape.STEP)
    print(
        f"#4 gust rise {rise_s} s: peak adaptive {peak_a:.4f} m, earlier {peak_e:.4f} m, "
        f"baseline {peak_b:.4f} m; recovery adaptive {rec_a:.2f} s, earlier {rec_e:.2f} s, "
        f"baseline {rec_b:.2f} s"
    )
    assert peak_e <= peak_eb
    assert rec_e <= rec_eb
    assert peak_e < GUST_PEAK_MAX_M[rise_s]
    assert rec_e < GUST_RECOVERY_MAX_S[rise_s]
    assert peak_a <= peak_b
    assert rec_b < rec_a < 1.6 * rec_b  # the D3 default loses on recovery here
    assert peak_a < DEFAULT_GUST_PEAK_MAX_M[rise_s]
    assert rec_a < DEFAULT_GUST_RECOVERY_MAX_S[rise_s]


# --- #5 motor loss of effectiveness -----------------------------------------------------------

FAULT_AT_S = 5.0
# Calibrated on 20 mocap-noise seeds (0..19), motor 1 at 0.65 from 5 s, 30 s after the fault:
# largest |z - 1| and horizontal drift on every sample in [5, 35] s, and after the recovery
# in [15, 35] s. Frozen at ~1.25x of the largest over the seeds (measured values in
# docs/wind.md).
FAULT_BAND_M = {
    # name: (|dz| in [5, 35], drift in [5, 35], |dz| in [15, 35], drift in [15, 35])
    # recalibrated for the D3 default: Gamma_SI 100, c0 0.6 m g, integrator 0.5 m g; measured
    # max over seeds 0..19: adaptive (0.2804, 0.3258, 0.0339, 0.0330) m (seeds 100..139:
    # 0.2802, 0.3245, 0.0356, 0.0337): the slower adaptation is still converging after 15 s,
    # 3x Baseline's late error; baseline (0.3477, 0.3982, 0.0105, 0.0117) m, unchanged (its
    # clamp is not reached); late baseline drift is mostly the 1 mm mocap noise
    "adaptive": (0.35, 0.41, 0.043, 0.042),
    "baseline": (0.435, 0.50, 0.0135, 0.015),
    # the earlier setting (EARLIER_ADAPTIVE), as calibrated before D3: measured max over seeds
    # 0..19 (0.0908, 0.1269, 0.0073, 0.0119) m (seeds 100..139: 0.0916, 0.1262, 0.0088, 0.0101)
    "earlier adaptive": (0.115, 0.16, 0.0095, 0.015),
}
FAULT_CONTROLLERS = {**CONTROLLERS, "earlier adaptive": EARLIER_ADAPTIVE}


def _fly_fault(seeds: list[int], factor: float = 0.65) -> dict[str, list[FlightResult]]:
    d = Disturbances.motor_fault(motor=1, factor=factor, at_s=FAULT_AT_S)
    out = {}
    for name, ctrl in FAULT_CONTROLLERS.items():
        flights = [
            prepare_flight(
                HOVER, controller=ctrl, duration_s=35.0, noise=Noise.mocap(), disturbances=d, seed=s
            )
            for s in seeds
        ]
        out[name] = list(simulate_batch(flights, histories=True))
    return out


def fault_deviations(r: FlightResult) -> tuple[float, float, float, float]:
    """(max |dz|, max drift) over [5, 35] s and over [15, 35] s [m]."""
    h = r.histories
    p = h.position_w
    out = []
    for t0 in (FAULT_AT_S, 15.0):
        m = h.t_s >= t0
        out += [np.abs(p[m, 2] - 1.0).max(), np.hypot(p[m, 0], p[m, 1]).max()]
    return out[0], out[1], out[2], out[3]


@pytest.mark.parametrize(
    "seeds",
    [
        list(range(10)),
        # seeds outside the calibration set
        pytest.param(list(range(100, 140)), marks=pytest.mark.slow),
    ],
    ids=["10-seeds", "40-new-seeds"],
)
def test_motor_at_65_percent_stays_in_calibrated_band_for_30_s(seeds):
    runs = _fly_fault(seeds)
    for name, results in runs.items():
        for s, r in zip(seeds, results, strict=True):
            assert r.status is FlightStatus.COMPLETED, f"{name} seed={s}"
            dev = fault_deviations(r)
            assert all(d < b for d, b in zip(dev, FAULT_BAND_M[name], strict=True)), (
                f"{name} seed={s}: deviations {np.round(dev, 4)} m, band {FAULT_BAND_M[name]}"
            )
            # the fault acted: at least 2 cm of altitude loss
            assert dev[0] > 0.02, f"{name} seed={s}: did the fault act?"
            # 0.65 is inside the thrust margin: no rotor limit reached (saturation begins
            # between 0.65 and 0.5, docs/wind.md)
            assert r.saturation_fraction == 0.0, f"{name} seed={s}"


# --- #7 battery sag ---------------------------------------------------------------------------

# lambda 1.0 -> 0.74 over the full 120 s (a 120 s flight takes ~0.1 s in the engine).
SAG = Disturbances.ramp([0.0, 120.0], control_effectiveness=[1.0, 0.74])


def _sag_flight(ctrl: ControllerConfig):
    res = simulate(HOVER, controller=ctrl, duration_s=120.0, disturbances=SAG)
    assert res.status is FlightStatus.COMPLETED
    return res.histories


def _c0z_gap(h) -> float:
    """Largest |c0_z - (lambda - 1) T_cmd| after 5 s [N]: theta-hat vs the lost thrust."""
    lam = np.interp(h.t_s, [0.0, 120.0], [1.0, 0.74])
    late = h.t_s >= 5.0
    deficit = (lam - 1.0) * h.thrust_cmd_n
    return float(np.abs(h.theta_hat[late, 2] - deficit[late]).max())


def test_battery_sag_adaptive_altitude_bounded_and_c0z_follows_the_thrust_deficit():
    # theta-hat's c0_z estimates the lost thrust (lambda - 1) T_cmd [N] (it reaches -3.44 N).
    # Earlier setting, calibrated (deterministic flight): largest |z - 1| 1.49 mm, frozen at
    # 2 mm; c0_z within 0.0051 N of the deficit after 5 s, frozen at 0.007 N.
    h = _sag_flight(EARLIER_ADAPTIVE)
    assert np.abs(h.position_w[:, 2] - 1.0).max() < 2.0e-3
    gap = _c0z_gap(h)
    assert gap < 0.007, f"earlier: c0_z - (lambda - 1) T: {gap:.4f} N"
    assert h.theta_hat[-1, 2] < -3.0  # the estimate moved, it did not sit at zero
    # D3 default, recalibrated for the D3 default (Gamma_SI 100, c0 0.6 m g, integrator 0.5 m g):
    # the slower adaptation lags the deficit: largest |z - 1| 8.05 mm (frozen at 10 mm; Baseline
    # 30.2 mm), c0_z within 0.1145 N (frozen at 0.14 N), c0_z -3.33 N at 120 s
    h = _sag_flight(ADAPTIVE)
    assert np.abs(h.position_w[:, 2] - 1.0).max() < 10.0e-3
    gap = _c0z_gap(h)
    assert gap < 0.14, f"default: c0_z - (lambda - 1) T: {gap:.4f} N"
    assert h.theta_hat[-1, 2] < -3.0


def test_battery_sag_baseline_integrator_clamp_limits_the_compensation():
    # Finding (docs/wind.md), earlier setting: the baseline's integrator clamp (2 m s) is reached
    # at t = 97.5 s, lambda = 0.789, after which the altitude error grows to ~24 cm at
    # lambda = 0.74. The flight stays bounded; calibrated: largest |z - 1| 0.242 m, frozen at
    # 0.30 m.
    h = _sag_flight(EARLIER_BASELINE)
    dz = np.abs(h.position_w[:, 2] - 1.0)
    assert dz.max() < 0.30
    early = h.t_s <= 90.0
    # before the clamp the error is the PID's ramp lag: calibrated 0.0255 m, frozen at 0.032 m
    assert dz[early].max() < 0.032
    assert np.abs(h.integrator_m_s[-1, 2]) == pytest.approx(2.0)
    # D3 default: the clamp (0.5 m g / K_I = 3.88 m s) is not reached (|x_i| 2.64 m s at
    # 120 s), so the error stays the ramp lag: recalibrated for the D3 default, largest
    # |z - 1| 0.0302 m, frozen at 0.038 m
    h = _sag_flight(BASELINE)
    dz = np.abs(h.position_w[:, 2] - 1.0)
    assert dz.max() < 0.038
    limit = 0.5 / 0.129  # integrator_authority m g / K_I [m s], K_I = 0.129 m g
    assert np.abs(h.integrator_m_s[:, 2]).max() < 0.75 * limit


# --- #16 determinism ------------------------------------------------------------------------

_CHILD = textwrap.dedent(
    """
    import hashlib
    from l1track.control.config import BaselineGains, ControllerConfig, ControllerKind, L1Params
    from l1track.dynamics.disturbances import Disturbances
    from l1track.dynamics.wind import DrydenTurbulence, with_wind
    from l1track.engine.options import Noise
    from l1track.engine.simulate import simulate
    from l1track.trajectories.library import Hover
    w = DrydenTurbulence.light().generate(8.0, seed={seed})
    d = with_wind(Disturbances.motor_fault(motor=2, factor=0.8, at_s=4.0), w, duration_s=8.0)
    r = simulate(Hover(), controller=ControllerConfig(kind=ControllerKind.ADAPTIVE),
                 duration_s=8.0, noise=Noise.mocap(), disturbances=d, seed={seed})
    print(hashlib.sha256(w.velocity_w_m_s.tobytes()).hexdigest(),
          hashlib.sha256(r.histories.data.tobytes()).hexdigest())
    """
)


def _digests_here(seed: int) -> str:
    w = DrydenTurbulence.light().generate(8.0, seed=seed)
    d = with_wind(Disturbances.motor_fault(motor=2, factor=0.8, at_s=4.0), w, duration_s=8.0)
    r = simulate(
        HOVER, controller=ADAPTIVE, duration_s=8.0, noise=Noise.mocap(), disturbances=d, seed=seed
    )
    return (
        hashlib.sha256(w.velocity_w_m_s.tobytes()).hexdigest()
        + " "
        + hashlib.sha256(r.histories.data.tobytes()).hexdigest()
    )


def test_turbulent_flight_is_bit_identical_in_another_process():
    seed = 21
    env = dict(os.environ)
    out = subprocess.run(
        [sys.executable, "-c", _CHILD.format(seed=seed)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        timeout=300,
    )
    assert out.stdout.strip() == _digests_here(seed), f"seed={seed}"


def test_turbulent_flights_are_bit_identical_alone_and_in_a_parallel_batch():
    seeds = [3, 4, 5, 6]
    flights, alone = [], []
    for s in seeds:
        d = with_wind(
            Disturbances(), DrydenTurbulence.light().generate(6.0, seed=s), duration_s=6.0
        )
        kw = dict(controller=ADAPTIVE, duration_s=6.0, noise=Noise.mocap(), disturbances=d, seed=s)
        flights.append(prepare_flight(HOVER, **kw))
        alone.append(simulate(HOVER, **kw))
    batch = simulate_batch(flights, histories=True, threads=None)
    for s, a, b in zip(seeds, alone, batch, strict=True):
        assert np.array_equal(a.histories.data, b.histories.data), f"seed={s}"
        assert a.rmse_m == b.rmse_m, f"seed={s}"
    # different turbulence seeds give different flights
    assert not np.array_equal(alone[0].histories.data, alone[1].histories.data)
