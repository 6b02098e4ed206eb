"""Robustness scenarios 16-21: determinism, bad input, interrupted sweeps, failure isolation."""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from l1track.analysis.design_checks import require_flyable
from l1track.control.config import (
    BaselineGains,
    ControllerConfig,
    ControllerKind,
    L1Params,
    Rates,
)
from l1track.dynamics.disturbances import Disturbances
from l1track.dynamics.wind import (
    DrydenTurbulence,
    with_wind,
)
from l1track.engine import kernel as kn
from l1track.engine.batch import simulate_batch
from l1track.engine.options import Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import FlightSpec, simulate
from l1track.experiments.robustness_core import (
    HOVER,
    Context,
    G,
    Outcome,
)
from l1track.trajectories.library import (
    Circle,
    Reference,
    SampledTrajectory,
    Waypoints,
    check_assumption2,
)
from l1track.validation import ConfigError
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = ["scenario_16", "scenario_17", "scenario_18", "scenario_19", "scenario_20", "scenario_21"]


# --- 16 determinism ----------------------------------------------------------------------------

_CHILD = """
import hashlib
from l1track.experiments.robustness_inputs import _determinism_flight
print(hashlib.sha256(_determinism_flight({seed}).histories.data.tobytes()).hexdigest())
"""


def _determinism_spec(seed: int, turbulence: bool = True) -> FlightSpec:
    T = 6.0
    d = Disturbances.motor_fault(motor=2, factor=0.8, at_s=3.0)
    if turbulence:
        d = with_wind(d, DrydenTurbulence.light().generate(T, seed=seed), duration_s=T)
    return FlightSpec(
        HOVER,
        controller=ControllerConfig(kind=ControllerKind.ADAPTIVE),
        duration_s=T,
        noise=Noise.mocap(),
        disturbances=d,
        seed=seed,
    )


def _determinism_flight(seed: int) -> FlightResult:
    s = _determinism_spec(seed)
    return simulate(
        s.trajectory,
        **{k: getattr(s, k) for k in ("controller", "duration_s", "noise", "disturbances", "seed")},
    )


def _digest(r: FlightResult) -> str:
    return hashlib.sha256(r.histories.data.tobytes()).hexdigest()


def scenario_16(quick: bool, ctx: Context) -> Outcome:
    seed = 21
    a, b = _digest(_determinism_flight(seed)), _digest(_determinism_flight(seed))
    batch = simulate_batch(
        [_determinism_spec(s).prepare() for s in (3, seed, 5, 6)], histories=True
    )
    c = _digest(batch[1])
    mismatches = int(a != b) + int(a != c)
    checks: dict[str, str] = {
        "twice": "equal" if a == b else "differ",
        "batch": "equal" if a == c else "differ",
    }
    if not quick:
        out = subprocess.run(
            [sys.executable, "-c", _CHILD.format(seed=seed)],
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        same = out.stdout.strip() == a
        mismatches += int(not same)
        checks["other_process"] = "equal" if same else f"differ ({out.stderr.strip()[-200:]})"
    else:
        checks["other_process"] = "not run in --quick"
    # adding turbulence leaves the measurement-noise stream unchanged
    plain = simulate_batch([_determinism_spec(seed, turbulence=False).prepare()], histories=True)[0]
    h1, h2 = plain.histories, batch[1].histories
    n1 = h1.position_meas_w - h1.position_w
    n2 = h2.position_meas_w - h2.position_w
    # the noise is added to a different true position: equal to rounding of the sum
    same_noise = bool(np.allclose(n1, n2, rtol=0.0, atol=1e-12))
    mismatches += int(not same_noise)
    checks["noise_unchanged_by_turbulence"] = "equal" if same_noise else "differ"
    return Outcome(
        value=float(mismatches),
        details={"determinism_mismatches": mismatches, "comparisons": checks},
        checks={"different_seeds_differ": _digest(batch[0]) != c},
        seeds=(3, seed, 5, 6),
    )


# --- 17 bad configuration ----------------------------------------------------------------------


def _refused(fn: Callable[[], Any], needle: str) -> tuple[bool, str]:
    try:
        fn()
    except ConfigError as err:
        return needle in str(err), str(err).splitlines()[0][:160]
    except Exception as err:
        return False, f"{type(err).__name__}: {err}"[:160]
    return False, "accepted"


def scenario_17(quick: bool, ctx: Context) -> Outcome:
    build = ctx.build_config
    veh = default_vehicle()
    many = {
        "vehicle": {"mass_kg": -1.0, "inertia_kg_m2": [0.01, 0.01, math.nan]},
        "controller": {"kind": "fuzzy"},
        "flight": {"duratoin_s": 5},
    }

    def listing() -> None:
        if build is None:
            raise RuntimeError("no build_config in the Context")
        try:
            build(many)
        except ConfigError as err:
            n = len(err.problems)
            if n < 4:
                raise RuntimeError(f"only {n} problems listed") from None
            raise

    def hurwitz() -> None:
        require_flyable(veh, ControllerConfig(baseline=BaselineGains(K_P=(-1.0, -1.0, -1.0))))

    cases = {
        "unknown_key_and_all_fields_listed": (listing, "duratoin_s"),
        "nan": (lambda: Vehicle(inertia_kg_m2=(0.01, 0.01, math.nan)), "inertia_kg_m2"),
        "mass_le_0": (lambda: Vehicle(mass_kg=0.0), "mass_kg"),
        "non_spd_inertia": (lambda: Vehicle(inertia_kg_m2=(0.001, 0.001, 0.01)), "inertia"),
        "dt_le_0": (lambda: Rates(physics_hz=0.0), "physics_hz"),
        "non_hurwitz": (hurwitz, "K_P"),
        "cutoff_beyond_nyquist": (
            lambda: ControllerConfig(l1=L1Params(filter_cutoff_rad_s=400.0)),
            "filter_cutoff_rad_s",
        ),
    }
    info = {}
    n = 0
    for name, (fn, needle) in cases.items():
        ok, msg = _refused(fn, needle)
        n += int(ok)
        info[name] = {"refused": ok, "message": msg}
    return Outcome(value=float(n), details={"bad_configs_refused": n, "cases": info})


# --- 18 bad command line -----------------------------------------------------------------------


def scenario_18(quick: bool, ctx: Context) -> Outcome:
    main = ctx.cli_main
    info = {}
    n = 0
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "bad.toml").write_text("[vehicle\nmass_kg = 1")
        (d / "type.toml").write_text('[vehicle]\nmass_kg = "heavy"\n')
        cases = {
            "missing_config": (
                ["fly", "--config", str(d / "nope.toml"), "--out", str(d / "o1")],
                "nope.toml",
                d / "o1",
            ),
            "malformed_config": (
                ["fly", "--config", str(d / "bad.toml"), "--out", str(d / "o2")],
                "bad.toml",
                d / "o2",
            ),
            "wrong_type": (
                ["fly", "--config", str(d / "type.toml"), "--out", str(d / "o3")],
                "mass_kg",
                d / "o3",
            ),
            "unknown_flag": (["fly", "--bogus"], "unrecognized", None),
            "malformed_number": (["fly", "--omega", "fast"], "invalid float", None),
            "bad_value": (
                ["fly", "--duration", "-3", "--out", str(d / "o4")],
                "duration_s",
                d / "o4",
            ),
            "unwritable_out": (["fly", "--out", "/proc/forbidden"], "--out", None),
        }
        for name, (argv, needle, out_dir) in cases.items():
            if main is None:
                info[name] = {"ok": False, "stderr": "no cli_main in the Context"}
                continue
            err, out = io.StringIO(), io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                try:
                    code: int | str = main(argv)
                except SystemExit as e:
                    code = e.code if isinstance(e.code, int) else str(e.code)
                except Exception as e:
                    code = f"{type(e).__name__}: {e}"
            text = err.getvalue()
            ok = (
                code == 2
                and needle in text
                and text.count("\n") == 1
                and "Traceback" not in text
                and out.getvalue() == ""
                and (out_dir is None or not out_dir.exists())
            )
            n += int(ok)
            info[name] = {"ok": ok, "exit": code, "stderr": text.strip()[:200]}
    return Outcome(value=float(n), details={"bad_command_lines_refused": n, "cases": info})


# --- 19 bad trajectory -------------------------------------------------------------------------


class _FreeFall:
    steady_start_s = 0.0

    def sample(self, t: float | np.ndarray) -> Reference:
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        z = np.zeros((ts.size, 3))
        acc = z.copy()
        acc[:, 2] = -G
        return Reference(
            t=ts,
            position=z + np.array([0.0, 0.0, 1.0]),
            velocity=z,
            acceleration=acc,
            jerk=z,
            snap=z,
            heading=np.zeros(ts.size),
        )


def scenario_19(quick: bool, ctx: Context) -> Outcome:
    z3 = np.zeros((3, 3))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "w.csv"
        p.write_text("time,x,y,z\n0,0,0,1\n2,1,0,1\nbad,1,2\n")
        cases = {
            "non_finite_time": (
                lambda: Waypoints(np.array([0, math.nan, 2]), z3),
                "waypoints[1].time",
            ),
            "non_increasing_time": (
                lambda: Waypoints(np.array([0.0, 1, 1]), z3),
                "waypoints[2].time",
            ),
            "non_finite_position": (
                lambda: Waypoints(
                    np.array([0.0, 1, 2]), np.array([[0, 0, 1], [0, math.nan, 1], [0, 0, 1]])
                ),
                "waypoints[1].y",
            ),
            "bad_csv_row": (lambda: Waypoints.from_csv(p), "w.csv:4"),
            "infeasible_acceleration": (
                lambda: check_assumption2(SampledTrajectory(_FreeFall()), 5.0),
                "trajectory.acceleration",
            ),
        }
        info = {}
        n = 0
        for name, (fn, needle) in cases.items():
            ok, msg = _refused(fn, needle)
            n += int(ok)
            info[name] = {"refused": ok, "message": msg}
    return Outcome(value=float(n), details={"bad_trajectories_refused": n, "cases": info})


# --- 20 interrupted sweep ----------------------------------------------------------------------


def _sweep_data() -> dict[str, Any]:
    return {
        "sweep": {"name": "robustness", "chunk_size": 3},
        "base": {
            "flight": {"duration_s": 2.0, "settle_s": 0.5},
            "trajectory": {"type": "circle", "hover_s": 0.5, "ramp_s": 0.5},
        },
        "grid": {
            "controller": {"kind": ["baseline", "adaptive"]},
            "trajectory": {"omega_rad_s": [1.0, 12.0]},
            "flight": {"seed": [0, 1, 2]},
        },
    }


def scenario_20(quick: bool, ctx: Context) -> Outcome:
    from l1track.experiments.sweep import run_chunk, run_sweep
    from l1track.experiments.sweep_spec import SweepChunk, sweep_from_dict

    if ctx.build_config is None:
        return Outcome(value=math.nan, details={"error": "no build_config in the Context"})
    spec = sweep_from_dict(_sweep_data(), build_config=ctx.build_config)
    fails: dict[str, bool] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ref, out = Path(tmp) / "ref", Path(tmp) / "run"
        run_sweep(spec, ref)

        def interrupted(chunk: SweepChunk) -> list[dict[str, Any]]:
            if chunk.index == 2:
                raise KeyboardInterrupt
            return run_chunk(chunk)

        try:
            run_sweep(spec, out, runner=interrupted)
            fails["interrupt_propagated"] = True
        except KeyboardInterrupt:
            fails["interrupt_propagated"] = False
        (out / "chunks" / ".chunk-000002.json.999.tmp").write_text('{"rows": [')
        damaged = out / "chunks" / "chunk-000001.json"
        damaged.write_text(damaged.read_text()[:100])
        ran: list[int] = []

        def counting(chunk: SweepChunk) -> list[dict[str, Any]]:
            ran.append(chunk.index)
            return run_chunk(chunk)

        res = run_sweep(spec, out, resume=True, runner=counting)
        fails["ran_only_missing_or_damaged"] = ran != [1, 2, 3]
        fails["chunk_counts"] = (res.chunks_run, res.n_chunks) != (3, 4)
        same = all(
            (out / f).read_bytes() == (ref / f).read_bytes()
            for f in ("results.csv", "summary.json")
        )
        fails["table_equals_uninterrupted"] = not same
        fails["temporary_files_left"] = bool(list((out / "chunks").glob(".*.tmp")))
    n = sum(fails.values())
    return Outcome(
        value=float(n),
        details={
            "resume_mismatches": n,
            "failed_checks": [k for k, v in fails.items() if v],
            "chunks_rerun": ran,
        },
    )


# --- 21 failure isolation ----------------------------------------------------------------------


def scenario_21(quick: bool, ctx: Context) -> Outcome:
    from l1track.control import step as cst

    traj = Circle(omega_rad_s=2.0, hover_s=0.5, ramp_s=0.5)
    kw: dict[str, Any] = {"duration_s": 3.0, "settle_s": 0.5, "noise": Noise.mocap()}
    good = [FlightSpec(traj, seed=s, **kw).prepare() for s in range(3)]
    P = good[0].P.copy()
    P[kn.P_C0 + cst.C_KP : kn.P_C0 + cst.C_KP_END] *= -10.0
    P[kn.P_C0 + cst.C_KD : kn.P_C0 + cst.C_KD_END] *= -10.0
    unstable = replace(good[0], P=P)
    nan_force = FlightSpec(
        traj, disturbances=Disturbances.constant(force_n=(math.nan, 0.0, 0.0)), seed=9, **kw
    ).prepare()
    batch = simulate_batch([good[0], unstable, good[1], nan_force, good[2]])
    fails: dict[str, bool] = {
        "diverging_flight_flagged": batch[1].status is FlightStatus.COMPLETED,
        "nan_flight_flagged": batch[3].status is not FlightStatus.NON_FINITE,
    }
    for i, g in ((0, 0), (2, 1), (4, 2)):
        alone = simulate_batch([good[g]])[0]
        fails[f"flight_{i}_unchanged"] = not (
            batch[i].status is FlightStatus.COMPLETED and batch[i].rmse_m == alone.rmse_m
        )
    details: dict[str, Any] = {
        "statuses": [r.status.value for r in batch],
        "reasons": [r.crash_reason.value for r in batch],
    }
    if ctx.build_config is not None:
        from l1track.experiments.sweep import run_chunk, run_sweep
        from l1track.experiments.sweep_spec import SweepChunk, sweep_from_dict

        spec = sweep_from_dict(_sweep_data(), build_config=ctx.build_config)

        def failing(chunk: SweepChunk) -> list[dict[str, Any]]:
            if chunk.index == 1:
                raise RuntimeError("worker lost")
            return run_chunk(chunk)

        with tempfile.TemporaryDirectory() as tmp:
            res = run_sweep(spec, Path(tmp), runner=failing)
        fails["raising_chunk_isolated"] = res.counts.get("error") != 3 or res.failed_chunks != (
            (1, "RuntimeError: worker lost"),
        )
        details["sweep_counts"] = res.counts
    else:
        fails["raising_chunk_isolated"] = True
    details["timeout"] = (
        "no wall-clock time-out exists: every flight ends by its simulated duration; a "
        "diverging flight ends by its crash criteria (the diverging case above)"
    )
    n = sum(fails.values())
    details["isolation_failures"] = n
    details["failed_checks"] = [k for k, v in fails.items() if v]
    return Outcome(value=float(n), details=details)
