"""Wind generators against their specification (docs/reliability.md #3, #4, #16).

Dryden (MIL-F-8785C): sigma and length scales over 600 s, the exact autocorrelation over an
ensemble, stationarity from t = 0, seeds and per-axis streams; 1-cos gust shape; mean wind;
composition with the other schedule columns. Every stochastic check names its seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.plant import E_ETA, E_LAMBDA, E_WIND
from l1track.dynamics.wind import (
    KNOT_M_S,
    DrydenTurbulence,
    GustShape,
    MeanWind,
    OneMinusCosineGust,
    WindSeries,
    dryden_autocorrelation,
    turbulence_statistics,
    wind_disturbances,
    with_wind,
)
from l1track.validation import ConfigError

RATE_HZ = 100.0


def test_low_altitude_formulas_give_the_light_values_of_the_reliability_table():
    t = DrydenTurbulence.light()
    # MIL-F-8785C 3.7.2.3 at h = 2 m, W20 = 15 kt; the table quotes 1.52/1.52/0.77, 15.4, 2
    np.testing.assert_allclose(t.sigma_m_s, (1.52, 1.52, 0.77), atol=0.005)
    np.testing.assert_allclose(t.length_scale_m, (15.4, 15.4, 2.0), atol=0.05)
    m = DrydenTurbulence.moderate()
    np.testing.assert_allclose(m.sigma_m_s, 2.0 * np.asarray(t.sigma_m_s), rtol=1e-12)
    assert m.length_scale_m == t.length_scale_m
    assert math.isclose(0.1 * 15.0 * KNOT_M_S, t.sigma_m_s[2], rel_tol=1e-12)
    # hover in still air: the airspeed floor of 1 m/s sets T = L / V
    assert t.effective_airspeed_m_s == 1.0
    assert DrydenTurbulence.light(airspeed_m_s=8.0).time_scales_s[0] == pytest.approx(
        15.41 / 8.0, rel=1e-3
    )


# 600 s holds ~390 u-time-scales at V = 10 m/s (T_u = 1.54 s): the per-seed spread of the
# sample sigma is then ~5 % and of the fitted length scale ~8 % (20 seeds measured, docs/wind.md)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_600_s_sigma_within_10_percent_and_length_scale_within_20_percent(seed):
    tb = DrydenTurbulence.light(airspeed_m_s=10.0)
    st = turbulence_statistics(tb, tb.generate_axes(600.0, seed=seed), RATE_HZ)
    for axis in range(3):
        s, s0 = st.sigma_m_s[axis], st.sigma_expected_m_s[axis]
        ls, l0 = st.length_scale_m[axis], st.length_scale_expected_m[axis]
        assert abs(s / s0 - 1.0) < 0.10, f"seed={seed} axis={axis}: sigma {s:.3f} vs {s0:.3f}"
        assert abs(ls / l0 - 1.0) < 0.20, f"seed={seed} axis={axis}: L {ls:.2f} vs {l0:.2f}"


def test_hover_floor_sigma_pooled_over_seeds_within_10_percent():
    # at V = 1 m/s, T_u = 15.4 s: 600 s holds only 39 time scales and one series' sigma
    # scatters by ~16 % (measured 0.76..1.19 of sigma over 20 seeds), so a per-seed 10 % gate
    # would reject a correct generator. Pooled over 8 seeds the scatter is ~6 %.
    tb = DrydenTurbulence.light()
    seeds = range(8)
    var = np.mean([np.var(tb.generate_axes(600.0, seed=s), axis=0) for s in seeds], axis=0)
    ratio = np.sqrt(var) / np.asarray(tb.sigma_m_s)
    assert np.all(np.abs(ratio - 1.0) < 0.10), f"seeds={list(seeds)}: sigma ratios {ratio}"


def test_exact_discretisation_reproduces_the_dryden_autocorrelation_from_t0():
    # ensemble of 300 seeds x 6 s at V = 20 m/s (T_u = 0.77 s, T_w = 0.1 s), products averaged
    # over seeds and the first 3 s of origins: the model's rho at every lag to 3 s within 0.09.
    # Measured deviation 0.03-0.045; swapping the first- and second-order shapes deviates by
    # 0.18-0.22, so the gate tells the shapes apart.
    tb = DrydenTurbulence.light(airspeed_m_s=20.0)
    seeds = range(300)
    ys = np.stack([tb.generate_axes(6.0, seed=s) for s in seeds]) / np.asarray(tb.sigma_m_s)
    m = 300
    tau = np.arange(m + 1) / RATE_HZ
    for axis in range(3):
        y = ys[:, :, axis]
        # stationary from the first sample (no warm-up): unit variance at t = 0 and at the end
        # (300 samples of a chi-square: standard error 0.08)
        assert abs(np.var(y[:, 0]) - 1.0) < 0.25, f"seeds 0..299 axis={axis}"
        assert abs(np.var(y[:, -1]) - 1.0) < 0.25, f"seeds 0..299 axis={axis}"
        n0 = y.shape[1] - m
        rho = np.array([np.mean(y[:, :n0] * y[:, k : k + n0]) for k in range(m + 1)])
        model = dryden_autocorrelation(axis, tau, tb.time_scales_s[axis])
        dev = np.max(np.abs(rho - model))
        assert dev < 0.09, f"seeds 0..299 axis={axis}: max |rho - model| = {dev:.3f}"


def test_same_seed_same_gusts_and_seeds_differ():
    tb = DrydenTurbulence.light()
    a = tb.generate(20.0, seed=11)
    b = tb.generate(20.0, seed=11)
    c = tb.generate(20.0, seed=12)
    assert np.array_equal(a.velocity_w_m_s, b.velocity_w_m_s)
    assert not np.array_equal(a.velocity_w_m_s, c.velocity_w_m_s)
    assert a.seed == 11
    # a longer series starts with the shorter one (draws are sequential per axis)
    long = tb.generate(40.0, seed=11)
    np.testing.assert_array_equal(long.velocity_w_m_s[: a.times_s.size], a.velocity_w_m_s)


def test_changing_one_axis_leaves_the_other_axes_unchanged():
    # only v's sigma and length scale differ
    other = DrydenTurbulence(sigma_m_s=(1.52, 3.0, 0.77), length_scale_m=(15.4, 40.0, 2.0))
    tb = DrydenTurbulence(sigma_m_s=(1.52, 1.52, 0.77), length_scale_m=(15.4, 15.4, 2.0))
    a = tb.generate_axes(30.0, seed=3)
    b = other.generate_axes(30.0, seed=3)
    np.testing.assert_array_equal(a[:, 0], b[:, 0])
    np.testing.assert_array_equal(a[:, 2], b[:, 2])
    assert not np.array_equal(a[:, 1], b[:, 1])
    # a zero sigma switches an axis off without touching the others
    off = DrydenTurbulence(sigma_m_s=(1.52, 0.0, 0.77), length_scale_m=(15.4, 15.4, 2.0))
    c = off.generate_axes(30.0, seed=3)
    assert np.all(c[:, 1] == 0.0)
    np.testing.assert_array_equal(a[:, 0], c[:, 0])


def test_generator_seed_forms_and_heading_rotation():
    tb = DrydenTurbulence.light()
    a = tb.generate(5.0, seed=np.random.SeedSequence(4))
    b = tb.generate(5.0, seed=4)
    np.testing.assert_array_equal(a.velocity_w_m_s, b.velocity_w_m_s)
    g = tb.generate(5.0, seed=np.random.default_rng(4))
    assert g.velocity_w_m_s.shape == (501, 3) and g.seed is None
    rot = DrydenTurbulence.light(airspeed_m_s=0.0)
    turned = DrydenTurbulence(
        sigma_m_s=rot.sigma_m_s, length_scale_m=rot.length_scale_m, heading_rad=math.pi / 2
    )
    u = rot.generate(5.0, seed=4).velocity_w_m_s
    w = turned.generate(5.0, seed=4).velocity_w_m_s
    # u along world y, v along -x, w unchanged (rounding of cos(pi/2) ~ 6e-17)
    np.testing.assert_allclose(w[:, 1], u[:, 0], atol=1e-12)
    np.testing.assert_allclose(w[:, 0], -u[:, 1], atol=1e-12)
    np.testing.assert_array_equal(w[:, 2], u[:, 2])


def test_one_minus_cosine_gust_shapes():
    g = OneMinusCosineGust(amplitude_m_s=3.5, rise_time_s=1.0, start_s=2.0, direction_w=(0, 2, 0))
    assert g.direction_w == (0.0, 1.0, 0.0)
    t = np.array([0.0, 2.0, 2.5, 3.0, 10.0])
    np.testing.assert_allclose(g.magnitude_at(t), [0.0, 0.0, 1.75, 3.5, 3.5], atol=1e-12)
    p = OneMinusCosineGust(amplitude_m_s=3.5, rise_time_s=1.0, start_s=2.0, shape=GustShape.PULSE)
    np.testing.assert_allclose(p.magnitude_at(t), [0.0, 0.0, 1.75, 3.5, 0.0], atol=1e-12)
    assert p.breakpoints_s() == (2.0, 3.0, 4.0)
    v = g.velocity_at(t)
    assert v.shape == (5, 3) and np.all(v[:, [0, 2]] == 0.0)


def test_schedule_samples_the_gust_and_keeps_its_kinks():
    g = OneMinusCosineGust(amplitude_m_s=3.5, rise_time_s=0.5, start_s=5.005)
    d = wind_disturbances(g, MeanWind(velocity_w_m_s=(0.0, 1.0, 0.0)), duration_s=10.0)
    t, v = d.table()
    assert 5.005 in t and 5.505 in t  # breakpoints off the 100 Hz grid are kept
    assert np.all(np.diff(t) <= 0.01 + 1e-12)
    # linear interpolation of the 100 Hz samples: error below A (pi h / t_r)^2 / 8 = 2 mm/s
    tt = np.linspace(0.0, 10.0, 10001)
    interp = np.interp(tt, t, v[:, E_WIND])
    np.testing.assert_allclose(interp, g.magnitude_at(tt), atol=2e-3)
    np.testing.assert_allclose(v[:, E_WIND + 1], 1.0)


def test_with_wind_keeps_the_other_columns_exactly():
    fault = Disturbances.motor_fault(motor=2, factor=0.65, at_s=5.0)
    sag = Disturbances.ramp([0.0, 30.0], control_effectiveness=[1.0, 0.74])
    turb = DrydenTurbulence.light().generate(10.0, seed=1)
    for base in (fault, sag):
        d = with_wind(base, turb, duration_s=10.0)
        t, v = d.table()
        bt, bv = base.table()
        for j in (E_LAMBDA, E_ETA, E_ETA + 1):
            # at every time of the new grid, the base column as the engine would interpolate it
            np.testing.assert_allclose(v[:, j], np.interp(t, bt, bv[:, j]), rtol=0, atol=1e-15)
        for j in range(3):
            np.testing.assert_allclose(v[:, E_WIND + j], turb.velocity_at(t)[:, j], atol=1e-15)
        assert set(bt.tolist()) <= set(t.tolist())
    # winds add
    both = wind_disturbances(MeanWind(velocity_w_m_s=(3.0, 0.0, 0.0)), turb, duration_s=10.0)
    np.testing.assert_allclose(
        both.table()[1][:, E_WIND], 3.0 + turb.velocity_w_m_s[:, 0], atol=1e-14
    )


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: MeanWind(velocity_w_m_s=(float("nan"), 0.0, 0.0)), "wind.mean.velocity_w_m_s"),
        (lambda: MeanWind(velocity_w_m_s=(60.0, 0.0, 0.0)), "wind.mean.velocity_w_m_s[0]"),
        (lambda: OneMinusCosineGust(rise_time_s=0.0), "wind.gust.rise_time_s"),
        (lambda: OneMinusCosineGust(amplitude_m_s=-1.0), "wind.gust.amplitude_m_s"),
        (lambda: OneMinusCosineGust(direction_w=(0, 0, 0)), "wind.gust.direction_w"),
        (lambda: OneMinusCosineGust(shape="step"), "wind.gust.shape"),
        (lambda: DrydenTurbulence(sigma_m_s=(1.0, -1.0, 1.0)), "wind.dryden.sigma_m_s"),
        (lambda: DrydenTurbulence(length_scale_m=(0.0, 1.0, 1.0)), "wind.dryden.length_scale_m[0]"),
        (lambda: DrydenTurbulence(airspeed_floor_m_s=0.0), "wind.dryden.airspeed_floor_m_s"),
        (lambda: DrydenTurbulence.light().generate(0.0, seed=0), "wind.duration_s"),
        (lambda: DrydenTurbulence.light().generate(1.0, seed=-1), "seed"),
        (lambda: DrydenTurbulence.light().generate(1.0, seed=0, rate_hz=0.0), "wind.rate_hz"),
        (lambda: wind_disturbances("3 m/s", duration_s=1.0), "wind.components[0]"),
    ],
)
def test_bad_wind_parameters_are_refused_naming_the_field(make, field):
    with pytest.raises(ConfigError) as err:
        make()
    assert any(p.field == field for p in err.value.problems), str(err.value)


def test_unknown_keyword_is_refused():
    with pytest.raises(TypeError):
        DrydenTurbulence(sigma=(1.0, 1.0, 1.0))  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        OneMinusCosineGust(amplitude=3.5)  # type: ignore[call-arg]


def test_wind_series_interpolates_and_holds():
    s = WindSeries(times_s=np.array([0.0, 1.0]), velocity_w_m_s=np.array([[0, 0, 0], [2, 4, 6.0]]))
    np.testing.assert_allclose(s.velocity_at(np.array([0.5, 5.0])), [[1, 2, 3], [2, 4, 6]])
