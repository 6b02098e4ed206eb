"""Robustness scenarios 1-10: flights in the compiled engine (docs/robustness.md)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from l1track.control.resolve import resolve_controller
from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.wind import (
    DrydenTurbulence,
    GustShape,
    MeanWind,
    OneMinusCosineGust,
    turbulence_statistics,
    with_wind,
)
from l1track.engine.batch import simulate_batch
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import FlightSpec
from l1track.experiments.delay_margin import DelayPath, delay_margin
from l1track.experiments.robustness_core import (
    HOVER,
    Context,
    Figure,
    Outcome,
    controllers,
    fly_reduced,
    paired_seeds,
    thin_curve,
)
from l1track.trajectories.library import (
    Eight,
)
from l1track.vehicle.params import default_vehicle

__all__ = [
    "scenario_1",
    "scenario_2",
    "scenario_3",
    "scenario_4",
    "scenario_5",
    "scenario_6",
    "scenario_7",
    "scenario_8",
    "scenario_9",
    "scenario_10",
]


# --- 1 nominal ---------------------------------------------------------------------------------


def scenario_1(quick: bool, ctx: Context) -> Outcome:
    seeds = paired_seeds(quick, 10, 2)
    T = 10.0 if quick else 60.0
    eight = Eight(omega_rad_s=1.5)
    specs, keys = [], []
    for name, c in controllers().items():
        for traj_name, traj in (("hover", HOVER), ("eight", eight)):
            for s in seeds:
                specs.append(
                    FlightSpec(traj, controller=c, duration_s=T, noise=Noise.mocap(), seed=s)
                )
                keys.append((name, traj_name, s))

    def red(r: FlightResult) -> tuple[str, float, float, bool, Any]:
        h = r.histories
        fin = bool(np.isfinite(h.data).all())
        curve = thin_curve(h.t_s, h.error_norm_m) if r.seed == seeds[0] else None
        return r.status.value, r.max_error_m, r.rmse_m, fin, curve

    res = fly_reduced(specs, red)
    worst: dict[str, float] = {}
    rmse_eight: dict[str, float] = {}
    series = {}
    ok_status = ok_finite = True
    for (name, tn, _s), (status, mx, rm, fin, curve) in zip(keys, res, strict=True):
        ok_status &= status == "completed"
        ok_finite &= fin
        if tn == "hover":
            worst[name] = max(worst.get(name, 0.0), mx)
            if curve is not None:
                series[name] = curve
        else:
            rmse_eight[name] = max(rmse_eight.get(name, 0.0), rm)
    value = max(worst.values())
    return Outcome(
        value=value,
        details={
            "hover_max_error_m": value,
            "hover_max_error_by_controller_m": worst,
            "eight_worst_rmse_m": rmse_eight,
            "duration_s": T,
        },
        checks={"all_completed": ok_status, "all_outputs_finite": ok_finite},
        seeds=tuple(seeds),
        figure=Figure(
            title="#1 hover error, mocap noise (seed 0)",
            xlabel="t [s]",
            ylabel="|p - p_d| [m]",
            series=series,
            hline=0.02,
        ),
    )


# --- 2 constant wind ---------------------------------------------------------------------------


def scenario_2(quick: bool, ctx: Context) -> Outcome:
    T = 40.0  # the adaptive wind estimate needs ~30 s to settle to 10 um (quick too)
    winds = (0.0, 3.0, 6.0)
    specs, keys = [], []
    for name, c in controllers().items():
        for w in winds:
            d = with_wind(Disturbances(), MeanWind(velocity_w_m_s=(w, 0.0, 0.0)), duration_s=T)
            specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=d))
            keys.append((name, w))

    def red(r: FlightResult) -> tuple[float, float, str]:
        h = r.histories
        late = h.t_s >= T - 5.0
        return float(np.mean(h.error_norm_m[late])), r.saturation_fraction, r.status.value

    res = fly_reduced(specs, red)
    steady: dict[str, dict[str, float]] = {}
    sat: dict[str, dict[str, float]] = {}
    ok = True
    for (name, w), (e, sf, status) in zip(keys, res, strict=True):
        steady.setdefault(name, {})[f"{w:g}"] = e
        sat.setdefault(name, {})[f"{w:g}"] = sf
        ok &= status == "completed"
    value = steady["adaptive"]["6"]
    x = np.array(winds)
    return Outcome(
        value=value,
        details={
            "adaptive_steady_error_6ms_m": value,
            "steady_error_m": steady,
            "saturation_fraction": sat,
            "duration_s": T,
        },
        checks={
            "all_completed": ok,
        },
        figure=Figure(
            title="#2 steady hover error in constant wind (mean of the last 5 s)",
            xlabel="wind [m/s]",
            ylabel="mean |p - p_d| [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in steady.items()},
            bars=True,
        ),
    )


# --- 3 Dryden ----------------------------------------------------------------------------------


def scenario_3(quick: bool, ctx: Context) -> Outcome:
    seeds = paired_seeds(quick)
    T = 20.0 if quick else 60.0
    turb = DrydenTurbulence.light()
    winds = {s: with_wind(Disturbances(), turb.generate(T, seed=s), duration_s=T) for s in seeds}
    specs, keys = [], []
    for name, c in controllers().items():
        for s in seeds:
            specs.append(
                FlightSpec(HOVER, controller=c, duration_s=T, disturbances=winds[s], seed=s)
            )
            keys.append((name, s))
    res = fly_reduced(specs, lambda r: (r.status.value, r.rmse_m, r.max_error_m), histories=False)
    rmse: dict[str, list[float]] = {}
    worst: dict[str, float] = {}
    ok = True
    for (name, _s), (status, rm, mx) in zip(keys, res, strict=True):
        ok &= status == "completed"
        rmse.setdefault(name, []).append(rm)
        worst[name] = max(worst.get(name, 0.0), mx)
    med = {n: float(np.median(v)) for n, v in rmse.items()}
    ratio = med["adaptive"] / med["baseline"]
    # the generator against its specification: 600 s at V = 10 m/s (~390 u-time-scales; at
    # hover, 600 s holds too few time scales for a per-seed 10 % test, tests/test_wind.py)
    gen = DrydenTurbulence.light(airspeed_m_s=10.0)
    sig_err = 0.0
    for s in seeds:
        stats = turbulence_statistics(gen, gen.generate_axes(600.0, seed=s), 100.0)
        sig_err = max(
            sig_err,
            *(
                abs(a - b) / b
                for a, b in zip(stats.sigma_m_s, stats.sigma_expected_m_s, strict=True)
            ),
        )
    return Outcome(
        value=ratio,
        details={
            "adaptive_over_baseline_median_rmse": ratio,
            "median_rmse_m": med,
            "worst_max_error_m": worst,
            "adaptive_worst_max_error_m": worst["adaptive"],
            "generator_sigma_rel_error": sig_err,
            "duration_s": T,
        },
        checks={
            "no_divergence": ok,
            "wind_acted": min(rmse["baseline"]) > 0.01,
        },
        seeds=tuple(seeds),
        figure=Figure(
            title=f"#3 light Dryden turbulence, {len(seeds)} seeds x {T:g} s",
            xlabel="seed",
            ylabel="RMSE [m]",
            series={n: (np.array(seeds, dtype=float), np.array(v)) for n, v in rmse.items()},
            bars=True,
        ),
    )


# --- 4 gust ------------------------------------------------------------------------------------


def scenario_4(quick: bool, ctx: Context) -> Outcome:
    T, t0 = 20.0, 5.0
    rises = (0.5, 1.0, 2.0)
    specs, keys = [], []
    for name, c in controllers().items():
        for rise in rises:
            gust = OneMinusCosineGust(
                amplitude_m_s=3.5, rise_time_s=rise, start_s=t0, shape=GustShape.STEP
            )
            d = with_wind(Disturbances(), gust, duration_s=T)
            specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=d))
            keys.append((name, rise))

    def red(r: FlightResult) -> tuple[float, float, Any]:
        h = r.histories
        e = h.error_norm_m
        after = h.t_s >= t0
        above = np.nonzero(after & (e > 0.01))[0]
        rec = float(h.t_s[above[-1]] - t0) if above.size else 0.0
        return float(e[after].max()), rec, thin_curve(h.t_s, e)

    res = fly_reduced(specs, red)
    peak: dict[str, dict[str, float]] = {}
    recovery: dict[str, dict[str, float]] = {}
    series = {}
    for (name, rise), (p, rec, curve) in zip(keys, res, strict=True):
        peak.setdefault(name, {})[f"{rise:g}"] = p
        recovery.setdefault(name, {})[f"{rise:g}"] = rec
        if rise == 1.0:
            series[name] = curve
    ratio = max(peak["adaptive"][k] / peak["baseline"][k] for k in peak["adaptive"])
    return Outcome(
        value=ratio,
        details={
            "adaptive_over_baseline_peak": ratio,
            "adaptive_peak_m": max(peak["adaptive"].values()),
            "peak_m": peak,
            "recovery_to_1cm_s": recovery,
        },
        checks={"gust_acted": min(peak["baseline"].values()) > 0.05},
        figure=Figure(
            title="#4 3.5 m/s step gust, rise 1 s, at 5 s",
            xlabel="t [s]",
            ylabel="|p - p_d| [m]",
            series=series,
        ),
    )


# --- 5 motor loss of effectiveness -------------------------------------------------------------


def scenario_5(quick: bool, ctx: Context) -> Outcome:
    seeds = paired_seeds(quick, 20, 2)
    factors = (0.9, 0.75, 0.65, 0.5)
    specs, keys = [], []
    for name, c in controllers().items():
        for f in factors:
            d = Disturbances.motor_fault(motor=1, factor=f, at_s=5.0)
            for s in seeds:
                specs.append(
                    FlightSpec(
                        HOVER,
                        controller=c,
                        duration_s=35.0,
                        noise=Noise.mocap(),
                        disturbances=d,
                        seed=s,
                        rmse_window_s=(5.0, 35.0),
                    )
                )
                keys.append((name, f, s))
    res = fly_reduced(
        specs,
        lambda r: (r.status.value, r.max_error_m, r.saturation_fraction),
        histories=False,
    )
    worst: dict[str, dict[str, float]] = {}
    sat: dict[str, dict[str, float]] = {}
    status: dict[str, dict[str, str]] = {}
    for (name, f, _s), (st_, mx, sf) in zip(keys, res, strict=True):
        k = f"{f:g}"
        worst.setdefault(name, {})
        worst[name][k] = max(worst[name].get(k, 0.0), mx if st_ == "completed" else math.inf)
        sat.setdefault(name, {})
        sat[name][k] = max(sat[name].get(k, 0.0), sf)
        status.setdefault(name, {})
        if st_ != "completed":
            status[name][k] = st_
    value = worst["adaptive"]["0.65"]
    sat_begins = {
        n: next((f"{f:g}" for f in factors if v[f"{f:g}"] > 0.0), "none") for n, v in sat.items()
    }
    x = np.array(factors)
    return Outcome(
        value=value,
        details={
            "adaptive_max_error_at_0p65_m": value,
            "saturation_at_0p65": sat["adaptive"]["0.65"],
            "max_error_m": worst,
            "saturation_fraction": sat,
            "saturation_begins_at_factor": sat_begins,
            "not_completed": status,
        },
        checks={
            "all_completed_at_0p65": all("0.65" not in v for v in status.values()),
            "fault_acted": worst["baseline"]["0.65"] > 0.02,
        },
        seeds=tuple(seeds),
        figure=Figure(
            title="#5 motor 1 at factor from 5 s: largest error in [5, 35] s (no bar: crashed)",
            xlabel="motor effectiveness [-]",
            ylabel="max |p - p_d| [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in worst.items()},
            bars=True,
            hline=0.20,
        ),
    )


# --- 6 total rotor loss ------------------------------------------------------------------------


def scenario_6(quick: bool, ctx: Context) -> Outcome:
    d = Disturbances.motor_fault(motor=1, factor=0.0, at_s=5.0)
    specs = [
        FlightSpec(HOVER, controller=c, duration_s=15.0, disturbances=d)
        for c in controllers().values()
    ]
    specs.append(FlightSpec(HOVER, duration_s=15.0))
    try:
        res = list(simulate_batch([s.prepare() for s in specs], histories=True))
        raised = ""
    except Exception as err:
        res, raised = [], f"{type(err).__name__}: {err}"
    flagged = 0
    info = {}
    series = {}
    for name, r in zip(controllers(), res[:3], strict=False):
        h = r.histories
        kept = len(h) > 0 and abs(h.t_s[-1] - r.t_end_s) < 0.02 and bool(np.isfinite(h.data).all())
        good = r.status is not FlightStatus.COMPLETED and r.t_end_s >= 5.0 and kept
        flagged += int(good)
        info[name] = {
            "status": r.status.value,
            "reason": r.crash_reason.value,
            "t_end_s": r.t_end_s,
            "samples_kept": len(h),
        }
        series[name] = thin_curve(h.t_s, h.position_w[:, 2])
    healthy = bool(res) and res[3].status is FlightStatus.COMPLETED
    return Outcome(
        value=float(flagged),
        details={"faults_flagged": flagged, "flights": info, "raised": raised},
        checks={"no_exception": not raised, "healthy_flight_completed": healthy},
        figure=Figure(
            title="#6 rotor 1 lost at 5 s: altitude until the loss-of-control status",
            xlabel="t [s]",
            ylabel="z [m]",
            series=series,
        ),
    )


# --- 7 battery sag -----------------------------------------------------------------------------


def scenario_7(quick: bool, ctx: Context) -> Outcome:
    T = 120.0
    sag = Disturbances.ramp([0.0, T], control_effectiveness=[1.0, 0.74])
    step = Disturbances.ramp([0.0, 9.999, 10.0], control_effectiveness=[1.0, 1.0, 0.8])
    specs, keys = [], []
    for name, c in controllers().items():
        specs.append(FlightSpec(HOVER, controller=c, duration_s=T, disturbances=sag))
        keys.append((name, "ramp"))
        specs.append(FlightSpec(HOVER, controller=c, duration_s=30.0, disturbances=step))
        keys.append((name, "step"))

    def red(r: FlightResult) -> tuple[float, float, Any, str]:
        h = r.histories
        dz = np.abs(h.position_w[:, 2] - 1.0)
        gap = float("nan")
        if r.config["controller"]["kind"] == "adaptive" and h.t_s[-1] > 100.0:
            lam = np.interp(h.t_s, [0.0, T], [1.0, 0.74])
            late = h.t_s >= 5.0
            gap = float(np.abs(h.theta_hat[late, 2] - ((lam - 1.0) * h.thrust_cmd_n)[late]).max())
        return float(dz.max()), gap, thin_curve(h.t_s, h.position_w[:, 2] - 1.0), r.status.value

    res = fly_reduced(specs, red)
    dz: dict[str, dict[str, float]] = {}
    series = {}
    gap = float("nan")
    ok = True
    for (name, kind), (m, g, curve, status) in zip(keys, res, strict=True):
        dz.setdefault(name, {})[kind] = m
        ok &= status == "completed"
        if kind == "ramp":
            series[name] = curve
            if name == "adaptive":
                gap = g
    return Outcome(
        value=dz["adaptive"]["ramp"],
        details={
            "adaptive_max_altitude_error_m": dz["adaptive"]["ramp"],
            "adaptive_c0z_gap_n": gap,
            "max_altitude_error_m": dz,
        },
        checks={"all_completed": ok},
        figure=Figure(
            title="#7 battery sag: lambda 1.0 -> 0.74 over 120 s",
            xlabel="t [s]",
            ylabel="z - z_d [m]",
            series=series,
        ),
    )


# --- 8 mass step -------------------------------------------------------------------------------


def scenario_8(quick: bool, ctx: Context) -> Outcome:
    veh = default_vehicle()
    at = 10.0
    d = Disturbances.mass_step(added_kg=0.3 * veh.mass_kg, at_s=at)
    ctrls = controllers()
    specs = [
        FlightSpec(HOVER, controller=c, duration_s=30.0, disturbances=d) for c in ctrls.values()
    ]
    bounds = {n: resolve_controller(c, veh) for n, c in ctrls.items()}

    def red(r: FlightResult) -> tuple[float, float, np.ndarray, Any]:
        h = r.histories
        e = h.position_w[:, 2] - h.position_ref_w[:, 2]
        after = h.t_s >= at
        drop = float(-e[after].min())
        out = np.nonzero(after & (np.abs(e) > 0.02))[0]
        rec = float(h.t_s[out[-1]] - at) if out.size else 0.0
        return drop, rec, h.theta_hat.copy(), thin_curve(h.t_s, e)

    res = fly_reduced(specs, red)
    drop, rec, series = {}, {}, {}
    outside = 0.0
    for (name, rc), (dr, rv, th, curve) in zip(bounds.items(), res, strict=True):
        drop[name], rec[name], series[name] = dr, rv, curve
        if name == "adaptive":
            lo, hi = rc.theta_lower, rc.theta_upper
            outside = float(max(np.max(lo - 1e-9 - th), np.max(th - hi - 1e-9), 0.0))
    return Outcome(
        value=drop["adaptive"],
        details={
            "adaptive_drop_m": drop["adaptive"],
            "adaptive_over_baseline_drop": drop["adaptive"] / drop["baseline"],
            "theta_outside_bounds": outside,
            "drop_m": drop,
            "recovery_to_2cm_s": rec,
        },
        checks={
            "step_acted": drop["baseline"] > 0.01,
            "adaptive_recovers_faster": rec["adaptive"] <= rec["baseline"],
        },
        figure=Figure(
            title="#8 +30 % mass at 10 s", xlabel="t [s]", ylabel="z - z_d [m]", series=series
        ),
    )


# --- 9 delay -----------------------------------------------------------------------------------


def scenario_9(quick: bool, ctx: Context) -> Outcome:
    tol, scan, dur = (0.01, 0.02, 12.0) if quick else (0.002, 0.01, 20.0)
    margins: dict[str, dict[str, float]] = {}
    flights = 0
    for name, c in controllers().items():
        for path in DelayPath:
            m = delay_margin(
                c.kind, controller=c, path=path, tolerance_s=tol, scan_step_s=scan, duration_s=dur
            )
            margins.setdefault(name, {})[path.value] = m.margin_s
            flights += m.flights
    value = min(min(v.values()) for v in margins.values())
    names = list(margins)
    return Outcome(
        value=value,
        details={
            "smallest_delay_margin_s": value,
            "margin_s": margins,
            "bracket_s": tol,
            "flights": flights,
        },
        figure=Figure(
            title="#9 delay margins (pushed hover, bisection)",
            xlabel="controller (0 baseline, 1 compensative, 2 adaptive)",
            ylabel="delay margin [s]",
            series={
                p.value: (
                    np.arange(len(names), dtype=float),
                    np.array([margins[n][p.value] for n in names]),
                )
                for p in DelayPath
            },
            bars=True,
            hline=0.02,
        ),
    )


# --- 10 sensor noise ---------------------------------------------------------------------------


def scenario_10(quick: bool, ctx: Context) -> Outcome:
    seeds = paired_seeds(quick, 10, 2)
    T = 10.0 if quick else 30.0
    sigmas = (0.0005, 0.002, 0.005)
    specs, keys = [], []
    for name, c in controllers().items():
        for sg in sigmas:
            for s in seeds:
                nz = Noise(position_std_m=sg, velocity_std_m_s=2.0 * sg)
                specs.append(FlightSpec(HOVER, controller=c, duration_s=T, noise=nz, seed=s))
                keys.append((name, sg, s))

    def red(r: FlightResult) -> tuple[float, float]:
        h = r.histories
        late = h.t_s >= 2.0
        dw = np.diff(h.rotor_speed_cmd_rad_s[late], axis=0)
        return r.rmse_m, float(np.sqrt(np.mean(dw * dw)))

    res = fly_reduced(specs, red)
    rm: dict[str, dict[float, list[float]]] = {}
    ch: dict[str, dict[float, list[float]]] = {}
    for (name, sg, _s), (r_, c_) in zip(keys, res, strict=True):
        rm.setdefault(name, {}).setdefault(sg, []).append(r_)
        ch.setdefault(name, {}).setdefault(sg, []).append(c_)
    med = {n: {f"{sg * 1e3:g}mm": float(np.median(v[sg])) for sg in sigmas} for n, v in rm.items()}
    ratio = max(float(np.median(v[sg])) / sg for v in rm.values() for sg in sigmas)
    chatter = {
        n: {f"{sg * 1e3:g}mm": float(np.median(v[sg])) for sg in sigmas} for n, v in ch.items()
    }
    worst_chatter = max(v["5mm"] for v in chatter.values())
    monotone = all(
        np.all(np.diff([float(np.median(v[sg])) for sg in sigmas]) > 0) for v in rm.values()
    )
    x = np.array(sigmas) * 1e3
    return Outcome(
        value=ratio,
        details={
            "worst_rmse_over_sigma": ratio,
            "worst_chatter_rad_s": worst_chatter,
            "median_rmse_m": med,
            "median_chatter_rad_s": chatter,
            "velocity_noise": "2 x sigma [m/s per m]",
        },
        checks={"rmse_grows_with_sigma": monotone},
        seeds=tuple(seeds),
        figure=Figure(
            title="#10 hover RMSE vs motion-capture noise (median over seeds)",
            xlabel="position noise sigma [mm]",
            ylabel="RMSE [m]",
            series={n: (x, np.array(list(v.values()))) for n, v in med.items()},
        ),
    )
