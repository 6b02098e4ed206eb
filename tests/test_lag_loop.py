"""The linearised hover axis with the attitude lag (analysis/lag_loop.py) against flight.

Numbers measured on this branch (docs/checks.md): linear critical Gamma_SI 4270 on the default
1 kg vehicle (flight: hover tilt 9.3 deg at 4000, 21.3 deg at 4500), 2271 on the 2.6 kg vehicle
(flight: 1.0 deg at 2000, 8.7 deg at 2500, a 61 deg cycle at 3000); linear delay margin 226 ms at
Gamma_SI = 100 and 50 ms at Gamma_n = 20 (flight, delay_margin: 202.5 and 41 ms).
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from l1track.analysis.design_checks import axis_loop_from_config, check_configuration
from l1track.analysis.lag_loop import (
    AxisLoop,
    DerivedLag,
    IdentifiedLag,
    critical_gamma,
    delay_margin,
)
from l1track.analysis.stability import Check
from l1track.control.config import BaselineGains, ControllerConfig, ControllerKind, L1Params
from l1track.engine.options import Noise
from l1track.engine.simulate import FlightSpec
from l1track.experiments.check_grid import (
    config_for,
    heavy_controller,
    heavy_vehicle,
    heavy_wind_flights,
    limit_cycles,
)
from l1track.experiments.delay_margin import delay_margin as flown_delay_margin
from l1track.experiments.delay_margin import diverges
from l1track.experiments.runner import fly_many
from l1track.trajectories.library import Hover
from l1track.vehicle.params import GRAVITY_M_S2, default_vehicle

G = GRAVITY_M_S2
ADAPTIVE = ControllerConfig(kind=ControllerKind.ADAPTIVE)


def _loop(gamma_si: float) -> AxisLoop:
    return axis_loop_from_config(default_vehicle(), config_for(gamma_si, 10.0))


def test_baseline_alone_has_the_pid_poles_when_the_lag_is_fast() -> None:
    """With a very fast lag the Baseline axis has the poles of m s^3 + K_D s^2 + K_P s + K_I.

    Compared as z = exp(s Ts); tolerance 5e-3 in z: the remaining lag (1 ms motors, stiff rate
    loop) and the ZOH of the sampled PID move them by less (measured 2e-3).
    """
    from l1track.analysis.lag_loop import one_tick_matrix

    fast = DerivedLag(
        attitude_gain_rad_s=200.0,
        rate_kp=400.0,
        rate_ki=10.0,
        rate_kd=0.0,
        inertia_kg_m2=0.0085,
        motor_time_constant_s=0.001,
        rate_loop_hz=1000.0,
    )
    KP, KI, KD = 0.377 * G, 0.129 * G, 0.202 * G
    loop = AxisLoop(
        mass_kg=1.0,
        K_P=KP,
        K_I=KI,
        K_D=KD,
        gamma_si=100.0,
        omega_f=10.0,
        predictor_gain=10.0,
        lag=fast,
        adaptive=False,
    )
    z = np.linalg.eigvals(one_tick_matrix(loop))
    for s_pole in np.roots([1.0, KD, KP, KI]):
        assert np.min(np.abs(z - np.exp(s_pole * 0.01))) < 5e-3


def test_identified_lag_equivalent_to_derived_lag_order_of_magnitude() -> None:
    """An identified second-order model of the default lag gives a similar critical Gamma.

    The fit (16 rad/s, damping 0.54, 29 ms delay: lowfit on the continuous derived model) drops
    the sampling of the attitude law; a factor 1.5 covers that.
    """
    loop = _loop(100.0)
    ident = replace(
        loop, lag=IdentifiedLag(natural_frequency_rad_s=16.2, damping_ratio=0.54, delay_s=0.029)
    )
    g_d = critical_gamma(loop)
    g_i = critical_gamma(ident)
    assert g_d is not None and g_i is not None
    assert 1 / 1.5 < g_i / g_d < 1.5


def test_delay_is_exact_in_the_identified_model() -> None:
    """A pure input delay of the force lag costs the same as that much measurement latency.

    Both delay the loop by the same time (the attitude is not fed back by this model), so the
    delay margins differ by the input delay, to the 1 ms resolution (tolerance 2 ms).
    """
    base = replace(_loop(100.0), lag=IdentifiedLag(time_constant_s=0.05))
    delayed = replace(base, lag=IdentifiedLag(time_constant_s=0.05, delay_s=0.04))
    assert abs(delay_margin(base) - delay_margin(delayed) - 0.04) <= 0.002


def test_identified_lag_uses_python_control_realisation() -> None:
    lag = IdentifiedLag(natural_frequency_rad_s=7.0, damping_ratio=0.5)
    ss = lag.rational()
    # DC gain 1, poles at wn (-zeta +- j sqrt(1 - zeta^2)); 1e-9: exact realisation
    assert abs(float(control.dcgain(ss)) - 1.0) < 1e-9
    assert np.allclose(np.sort(np.abs(ss.poles())), [7.0, 7.0], atol=1e-9)


def test_onset_gamma_agrees_with_flight_within_factor_1p3() -> None:
    """Flown hovers (mocap noise, 20 s) are clean at crit/1.3 and limit-cycle at 1.3 crit.

    Factor 1.3: flight onset is between 4000 and 4500 on the 1 kg vehicle (linear 4270) and
    between 2000 and 3000 on the 2.6 kg vehicle (linear 2271); near the onset the cycle grows
    slowly, so 20 s flights need some distance from it.
    """
    v1 = default_vehicle()
    v2, c2 = heavy_vehicle(), heavy_controller()
    crit1 = critical_gamma(_loop(100.0))
    crit2 = critical_gamma(axis_loop_from_config(v2, config_for(100.0, 10.0, vehicle=v2, base=c2)))
    assert crit1 is not None and crit2 is not None
    assert 3500 < crit1 < 5000 and 1800 < crit2 < 3000  # the measured onsets (docstring)
    specs = []
    for v, c, crit in ((v1, None, crit1), (v2, c2, crit2)):
        for g in (crit / 1.3, crit * 1.3):
            specs.append(
                FlightSpec(
                    Hover(),
                    unsafe=True,  # a study of where the loop goes unstable
                    vehicle=v,
                    controller=config_for(g, 10.0, vehicle=v, base=c),
                    noise=Noise.mocap(),
                    duration_s=20.0,
                )
            )
    res = fly_many(specs)
    cycles = [r.crashed or limit_cycles(r.saturation_fraction, r.max_tilt_rad) for r in res]
    assert cycles == [False, True, False, True]


def test_delay_margin_vs_flight() -> None:
    """Linear delay margin vs the flown one: clean at 0.7x, lost at 1.2x the linear margin.

    The flight criterion (decay to 1 cm within 20 s) is stricter than marginal stability, so the
    flown margin is below the linear one (202.5 vs 226 ms at Gamma_SI = 100, 41 vs 50 ms at
    the earlier default Gamma_n = 20): 0.7x is inside it, 1.2x outside.
    """
    for gamma_si in (100.0, 20.0 * G**2):
        cfg = config_for(gamma_si, 10.0)
        lin = delay_margin(axis_loop_from_config(default_vehicle(), cfg))
        assert not diverges(0.7 * lin, controller=cfg)
        assert diverges(1.2 * lin, controller=cfg)


def test_check_acceptance_1kg() -> None:
    """Gamma_n = 100 (Gamma_SI 9624) fails naming attitude_lag_margin; Gamma_SI = 100 passes."""
    v = default_vehicle()
    bad = check_configuration(v, replace(ADAPTIVE, l1=L1Params.weight_normalised(100.0)))
    assert not bad.passed
    assert [c.name for c in bad.failed()] == [Check.ATTITUDE_LAG_MARGIN]
    literal = L1Params(
        adaptation_gain=100.0,
        theta_lower=(-20 / G,) * 3 + (-5 / G,) * 2,
        theta_upper=(20 / G,) * 3 + (5 / G,) * 2,
    )
    assert check_configuration(v, replace(ADAPTIVE, l1=literal)).passed
    assert check_configuration(v, config_for(100.0, 10.0)).passed


def test_check_acceptance_heavy_vehicle_and_wind_flights() -> None:
    """2.6 kg, slow attitude (issue 10 acceptance, last bullet).

    The earlier default ``L1Params.weight_normalised(20.0)`` (Gamma_SI = (m g)^2 20 = 13,000 on
    2.6 kg) fails naming the lag condition; the D3 default (Gamma = 100 mass-normalised,
    Gamma_SI = m^2 100 = 676) passes and flies a hover and a Circle 1 in 8 m/s wind with
    rotor-limit share < 5 % (the written limit-cycle criterion).
    """
    v, c = heavy_vehicle(), heavy_controller()
    earlier = replace(c, kind=ControllerKind.ADAPTIVE, l1=L1Params.weight_normalised(20.0))
    old = check_configuration(v, earlier)
    assert [x.name for x in old.failed()] == [Check.ATTITUDE_LAG_MARGIN]
    default = replace(c, kind=ControllerKind.ADAPTIVE)
    assert default.l1 == L1Params()
    assert check_configuration(v, default).passed
    res = fly_many(list(heavy_wind_flights(default)))
    for r in res:
        assert not r.crashed
        assert r.saturation_fraction < 0.05


def test_flown_delay_margin_reports_no_margin_for_gamma_n_100() -> None:
    """Gamma_n = 100 weight-normalised (Gamma_SI 9624) limit-cycles without latency (issue 10).

    ``L1Params.paper()`` is now Gamma_SI = 100 (the literal reading), which has a margin.
    """
    gamma_n_100 = replace(ADAPTIVE, l1=L1Params.weight_normalised(100.0))
    m = flown_delay_margin(ControllerKind.ADAPTIVE, controller=gamma_n_100, duration_s=12.0)
    assert m.unstable_without_latency and m.margin_s == 0.0


def test_force_authority_in_newtons() -> None:
    """Force authorities against the drag of a 10 m/s wind (2.91 N) on the 1 kg vehicle.

    D3 default: integrator 0.5 m g = 4.905 N and c0 bound 0.6 m g = 5.886 N both hold it;
    14 m/s (5.70 N) exceeds the integrator only, 15 m/s (6.54 N) both. The earlier setting
    (clamp 2 m s x 0.129 m g = 0.258 m g = 2.53 N, c0 5 N) warned at 10 m/s. 1e-9: arithmetic.
    """
    w = default_vehicle().mass_kg * G
    r = check_configuration(default_vehicle(), ADAPTIVE)
    integ = r[Check.INTEGRATOR_FORCE_AUTHORITY]
    c0 = r[Check.ADAPTATION_FORCE_AUTHORITY]
    assert math.isclose(integ.value, 0.5 * w, rel_tol=1e-9)
    assert math.isclose(integ.threshold, 0.001 * 10 + 0.029 * 100, rel_tol=1e-9)
    assert integ.passed and c0.passed and r.passed
    assert math.isclose(c0.value, 0.6 * w, rel_tol=1e-9)
    gusty = check_configuration(default_vehicle(), ADAPTIVE, wind_speed_m_s=14.0)
    assert [x.name for x in gusty.warnings()] == [Check.INTEGRATOR_FORCE_AUTHORITY]
    weak = check_configuration(default_vehicle(), ADAPTIVE, wind_speed_m_s=15.0)
    # both authorities are advisory: a wind envelope, not a stability condition
    assert [x.name for x in weak.warnings()] == [
        Check.INTEGRATOR_FORCE_AUTHORITY,
        Check.ADAPTATION_FORCE_AUTHORITY,
    ]
    assert weak.passed
    earlier = replace(
        ADAPTIVE,
        baseline=BaselineGains(integrator_authority=0.258),
        l1=replace(
            L1Params.weight_normalised(20.0),
            theta_lower=(-5 / G,) * 3 + (-1 / G, -0.2 / G),
            theta_upper=(5 / G,) * 3 + (1 / G, 0.2 / G),
        ),
    )
    old = check_configuration(default_vehicle(), earlier)
    old_integ = old[Check.INTEGRATOR_FORCE_AUTHORITY]
    assert math.isclose(old_integ.value, 0.129 * G * 2.0, rel_tol=1e-9)
    assert old_integ.advisory and not old_integ.passed
    assert math.isclose(old[Check.ADAPTATION_FORCE_AUTHORITY].value, 5.0, rel_tol=1e-9)


@pytest.mark.parametrize("n", [0, 1, 9, 10, 11, 25])
def test_latency_steps_shape(n: int) -> None:
    """The state grows by 2 per controller tick of latency (the buffered p, v samples)."""
    from l1track.analysis.lag_loop import one_tick_matrix

    A = one_tick_matrix(_loop(100.0), n)
    d = -1 if n == 0 else (n - 1) // 10
    assert A.shape == (13 + 2 * (d + 1), 13 + 2 * (d + 1))


# Points that pass check and fly a clean hover but cycle on Circle 2 (docs/checks.md): the drag
# channels' effective gain grows with speed, which the hover-axis model does not include.
KNOWN_CIRCLE_MISSES = {(300.0, 40.0), (1000.0, 20.0), (1000.0, 40.0)}


def _agrees(rows: list) -> None:
    for r in rows:
        cycles = r.hover_cycles or r.circle_cycles
        # the acceptance: no configuration that passes check limit-cycles in the hover ...
        assert not (r.check_passed and r.hover_cycles), r
        # ... on the Circle only at the known points (a stated limit of the check) ...
        if r.check_passed and r.circle_cycles:
            assert (r.gamma_si, r.omega_f) in KNOWN_CIRCLE_MISSES, r
        # ... and on this grid none that fails flies cleanly (the lag condition is tight)
        assert r.check_passed or cycles, r


def test_check_agrees_with_flight_on_a_reduced_grid() -> None:
    """Reduced version of the docs/checks.md grid (6 of 35 points)."""
    from l1track.experiments.check_grid import run_grid

    _agrees(run_grid((100.0, 3000.0, 1.0e4), (5.0, 20.0)))


@pytest.mark.slow
def test_check_agrees_with_flight_on_the_full_grid() -> None:
    """The 35-point grid of docs/checks.md (about 30 s)."""
    from l1track.experiments.check_grid import run_grid

    _agrees(run_grid())


def test_heavy_vehicle_has_the_identified_slow_attitude_response() -> None:
    """Flown identification (tune's excitation, second order + delay): about 7 rad/s, 0.5, 0.1 s.

    Measured 7.01 rad/s, 0.49, 110 ms; the bounds are the issue's "about" (roughly +-15 %).
    """
    from l1track.analysis.lowfit import ModelStructure, fit_low_order
    from l1track.engine.simulate import simulate
    from l1track.trajectories.library import Waypoints

    pts = np.array(
        [[0, 0, 1], [0, 0, 1], [0.3, 0, 1], [-0.3, 0, 1], [0.2, 0, 1], [0, 0, 1], [0, 0, 1]],
        dtype=float,
    )
    times = np.array([0.0, 1.0, 1.6, 2.6, 3.4, 4.2, 6.0])
    res = simulate(
        Waypoints(times, pts),
        vehicle=heavy_vehicle(),
        controller=heavy_controller(),
        duration_s=6.0,
        rmse_window_s=(0.0, 6.0),
    )
    h = res.histories
    delivered = h.rotor_thrust_n.sum(axis=1) * h.R_wb[:, 0, 2]
    fit = fit_low_order(
        h.t_s,
        h.force_des_w[:, 0],
        delivered,
        structure=ModelStructure.SECOND_ORDER,
        with_delay=True,
    )
    assert fit.natural_frequency_rad_s is not None and fit.damping_ratio is not None
    assert 6.0 < fit.natural_frequency_rad_s < 8.0
    assert 0.4 < fit.damping_ratio < 0.6
    assert 0.08 < fit.delay_s < 0.14


def test_cli_check_names_the_attitude_lag_condition(tmp_path, capsys) -> None:
    """`l1track check` exits 1 for Gamma_n = 100 naming attitude_lag_margin; 0 for Gamma_SI 100."""
    from l1track.cli import main

    bad = tmp_path / "gn100.toml"
    bad.write_text(
        '[controller]\nkind = "adaptive"\n[controller.l1]\nadaptation_gain = 100.0\n'
        'adaptation_gain_units = "weight_normalised"\n'
    )
    assert main(["check", "--config", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "failed: attitude_lag_margin" in err
    good = tmp_path / "gsi100.toml"
    good.write_text(
        '[controller]\nkind = "adaptive"\n[controller.l1]\nadaptation_gain = 100.0\n'
        'adaptation_gain_units = "si"\n'
    )
    assert main(["check", "--config", str(good)]) == 0
    out = capsys.readouterr()
    assert "attitude_lag_margin         PASS" in out.out
    assert "warning" not in out.err  # the default authorities hold a 10 m/s wind
