"""The project's performance benchmark (issue 6, ``docs/performance.md``).

Measures, in one process on the machine it runs on:

* single flight: a 20 s Circle at 2 rad/s, 1 m radius, full stack (rotors, rate loop,
  attitude, position, L1 for the adaptive controller), 1 kHz physics, no histories; median
  of several kernel runs after a warm-up, baseline and adaptive; their time ratio;
* batch: N flights of a Circle (Omega in 0.5..2.0 rad/s, distinct noise seeds, mocap
  noise, adaptive controller) through :func:`l1track.engine.batch.simulate_batch` on 1 and
  on all threads; flights are short (``batch_duration_s``, stated in the report) so the
  benchmark stays quick, the per-step cost is the same as in long flights;
* peak RSS of the whole process (``getrusage``), taken before RotorPy is imported;
* when RotorPy is importable, its stock SE3 flight on the same circle, in the same process
  (:func:`l1track.experiments.rotorpy_reference.measure_rotorpy_circle`), and the ratio of
  real-time factors;
* ``l1track fly`` as a subprocess with the compile cache warm (whole-process wall time).

Example:
    >>> from l1track.experiments.bench import run_bench
    >>> rep = run_bench(quick=True)  # doctest: +SKIP
    >>> rep.steps_per_second_single > 0  # doctest: +SKIP
    True
"""

from __future__ import annotations

import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any

import numba
import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.engine import kernel as kn
from l1track.engine.batch import BatchSpec, max_threads, simulate_batch
from l1track.engine.options import Noise
from l1track.engine.simulate import PreparedFlight, prepare_flight
from l1track.trajectories.library import Circle

__all__ = ["TARGETS", "BenchReport", "main", "run_bench"]

TARGETS: dict[str, float] = {
    "steps_per_second_single": 1.0e6,
    "adaptive_over_baseline": 1.5,
    "steps_per_second_batch": 4.0e6,
    "batch_scaling": 1.8,
    "peak_rss_mib": 250.0,
    "fly_warm_s": 2.0,
    "rotorpy_ratio": 400.0,
    "controller_update_us": 20.0,
}
"""Issue 6's targets (this 2-core machine); ``*_over_*``, RSS and times are upper bounds."""

_UPPER_BOUNDS = ("adaptive_over_baseline", "peak_rss_mib", "fly_warm_s", "controller_update_us")


@dataclass(frozen=True)
class BenchReport:
    """Benchmark figures with the machine they were measured on.

    Attributes:
        steps_per_second_single: adaptive full-stack single flight, physics steps per second
            (median of ``single_repeats`` kernel runs).
        steps_per_second_single_baseline: the same with the baseline controller.
        rtf_single: real-time factor of the adaptive single flight (sim s per wall s).
        adaptive_over_baseline: adaptive / baseline kernel time per flight.
        steps_per_second_batch: batch on ``threads`` threads, all flights together (median
            of 3 runs, 1 with ``quick``).
        steps_per_second_batch_1thread: the same batch on one thread (median).
        batch_runs_steps_per_second, batch_runs_1thread_steps_per_second: every run.
        batch_scaling: ratio of the two medians.
        batch_size, batch_duration_s: flights in the batch and their simulated time [s].
        batch_completed: flights of the batch that completed.
        threads: threads of the parallel batch.
        peak_rss_mib: whole-process peak resident memory before RotorPy ran [MiB].
        first_call_s: first kernel call in this process (cache load, or compile when cold) [s].
        fly_warm_s: ``l1track fly`` whole-process wall time, compile cache warm [s] (None if
            not measured).
        rotorpy_ratio: our single-flight RTF / RotorPy's RTF on the same circle (None when
            RotorPy is not installed); rotorpy: RotorPy's measurement as a dict.
        controller_update_us: median wall time of one ``Controller.update`` called from
            Python (adaptive, a Circle reference), measurement and command objects included
            [us]; controller_rate_update_us: the same for ``Controller.rate_update``.
        machine: CPU model, cores, Python, numpy, numba, threading layer.
        targets: issue 6's targets; missed: names of the targets this run missed.
    """

    steps_per_second_single: float
    steps_per_second_single_baseline: float
    rtf_single: float
    adaptive_over_baseline: float
    single_repeats: int
    steps_per_second_batch: float
    steps_per_second_batch_1thread: float
    batch_runs_steps_per_second: tuple[float, ...]
    batch_runs_1thread_steps_per_second: tuple[float, ...]
    batch_scaling: float
    batch_size: int
    batch_duration_s: float
    batch_completed: int
    threads: int
    peak_rss_mib: float
    first_call_s: float
    fly_warm_s: float | None
    rotorpy_ratio: float | None
    rotorpy: dict[str, Any] | None
    controller_update_us: float
    controller_rate_update_us: float
    machine: dict[str, Any]
    targets: dict[str, float]
    missed: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the keys of issue 6 at the top level)."""
        d = asdict(self)
        d["missed"] = list(self.missed)
        d["batch_runs_steps_per_second"] = list(self.batch_runs_steps_per_second)
        d["batch_runs_1thread_steps_per_second"] = list(self.batch_runs_1thread_steps_per_second)
        return d

    def to_text(self) -> str:
        """Human-readable summary, one figure a line, with its target."""
        m = self.machine
        lines = [
            f"machine: {m['cpu_model']}, {m['cores']} cores; numba {m['numba_version']}, "
            f"numpy {m['numpy_version']}, threading layer {m['threading_layer']}",
            f"single flight (20 s Circle 2 rad/s, 1 kHz, adaptive full stack): "
            f"{self.steps_per_second_single:,.0f} steps/s (RTF {self.rtf_single:,.0f}; "
            f"target >= 1,000,000)",
            f"  baseline: {self.steps_per_second_single_baseline:,.0f} steps/s; "
            f"adaptive/baseline time {self.adaptive_over_baseline:.2f} (target <= 1.5)",
            f"batch of {self.batch_size:,} flights x {self.batch_duration_s:g} s: "
            f"{self.steps_per_second_batch:,.0f} steps/s on {self.threads} threads, "
            f"{self.steps_per_second_batch_1thread:,.0f} on 1 "
            f"(scaling {self.batch_scaling:.2f}; targets >= 4,000,000 and >= 1.8)",
            f"peak RSS (whole process): {self.peak_rss_mib:.0f} MiB (target <= 250)",
            f"first kernel call in this process: {self.first_call_s:.2f} s",
            f"Controller.update from Python (adaptive): {self.controller_update_us:.1f} us "
            f"median (target <= 20); rate_update {self.controller_rate_update_us:.1f} us",
        ]
        if self.fly_warm_s is not None:
            lines.append(
                f"l1track fly, warm cache, whole process: {self.fly_warm_s:.2f} s (target <= 2)"
            )
        if self.rotorpy_ratio is not None and self.rotorpy is not None:
            lines.append(
                f"RotorPy {self.rotorpy['rotorpy_version']} same circle: RTF "
                f"{self.rotorpy['real_time_factor']:.2f}; ratio {self.rotorpy_ratio:,.0f} "
                "(target >= 400)"
            )
        else:
            lines.append(
                "RotorPy: not measured (--quick, or not installed: pip install 'l1track[rotorpy]')"
            )
        lines.append("missed targets: " + (", ".join(self.missed) if self.missed else "none"))
        return "\n".join(lines)


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _machine() -> dict[str, Any]:
    layer: str
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel region has run yet
        layer = "not initialised"
    return {
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy_version": np.__version__,
        "numba_version": numba.__version__,
        "numba_threads": max_threads(),
        "threading_layer": layer,
    }


def peak_rss_mib() -> float:
    """Whole-process peak resident set size so far [MiB] (Linux: ru_maxrss in KiB)."""
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib / 1024.0 if sys.platform != "darwin" else kib / 2.0**20


def _kernel_time(prep: PreparedFlight) -> float:
    """Wall time of one kernel run of ``prep`` without histories [s]."""
    log = np.zeros((0, kn.L_SIZE))
    summary = np.zeros(kn.M_SIZE)
    t0 = time.perf_counter()
    kn.run_flight(
        prep.P,
        prep.tp,
        prep.table,
        prep.sched_t,
        prep.sched_v,
        prep.x0,
        prep.cs0,
        prep.seed,
        prep.n_steps,
        log,
        1,
        summary,
    )
    return time.perf_counter() - t0


def _fly_warm_s() -> float | None:
    """Whole-process wall time of ``l1track fly`` (second of two runs: the cache is warm)."""
    exe = shutil.which("l1track")
    cmd = [exe] if exe else [sys.executable, "-m", "l1track.cli"]
    cmd += ["fly", "--controller", "adaptive", "--omega", "2", "--json"]
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        times.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            return None
    return times[-1]


def controller_call_us(n: int = 20_000) -> tuple[float, float]:
    """Median wall time [us] of ``Controller.update`` and ``rate_update`` called from Python.

    The adaptive controller on a 1 kg vehicle follows a Circle from a measurement object
    that changes every call (what an external loop does); timed call by call, so the median
    ignores the interpreter's occasional pauses.
    """
    from l1track.control.stepwise import Controller, Measurement
    from l1track.vehicle.params import default_vehicle

    traj = Circle(omega_rad_s=2.0)
    ctrl = Controller(ControllerConfig(kind=ControllerKind.ADAPTIVE), default_vehicle())
    ref0 = traj.sample(0.0)
    meas = Measurement(position_w=ref0.position, velocity_w=ref0.velocity)
    ctrl.reset(meas)
    Ts = ctrl.period_s
    t_upd = np.empty(n)
    t_rate = np.empty(n)
    clock = time.perf_counter
    for k in range(n):
        m = Measurement(position_w=ref0.position, velocity_w=ref0.velocity)
        t0 = clock()
        ctrl.update(k * Ts, m, traj)
        t1 = clock()
        ctrl.rate_update(m.omega_b)
        t2 = clock()
        t_upd[k] = t1 - t0
        t_rate[k] = t2 - t1
    skip = min(100, n // 10)  # the first calls load the compiled code
    return float(np.median(t_upd[skip:]) * 1e6), float(np.median(t_rate[skip:]) * 1e6)


def run_bench(*, quick: bool = False, threads: int | None = None) -> BenchReport:
    """Run the benchmark; ``quick`` shrinks repeats and the batch, skips RotorPy and fly.

    Args:
        quick: 2 repeats, a batch of 200 flights x 1 s, no RotorPy, no fly subprocess.
        threads: threads of the parallel batch (default: all numba threads).

    Returns:
        A :class:`BenchReport`.
    """
    repeats = 2 if quick else 7
    circle = Circle(omega_rad_s=2.0, radius_m=1.0)
    preps = {
        kind: prepare_flight(circle, controller=ControllerConfig(kind=kind), duration_s=20.0)
        for kind in (ControllerKind.BASELINE, ControllerKind.ADAPTIVE)
    }
    first_call = _kernel_time(preps[ControllerKind.BASELINE])
    times: dict[ControllerKind, list[float]] = {k: [] for k in preps}
    for prep in preps.values():
        _kernel_time(prep)  # warm-up
    for _ in range(repeats):  # interleaved, so that a noisy neighbour hits both alike
        for kind, prep in preps.items():
            times[kind].append(_kernel_time(prep))
    n_steps = preps[ControllerKind.ADAPTIVE].n_steps
    physics_hz = ControllerConfig().rates.physics_hz
    t_base = statistics.median(times[ControllerKind.BASELINE])
    t_adapt = statistics.median(times[ControllerKind.ADAPTIVE])
    sps_single = n_steps / t_adapt
    sps_base = n_steps / t_base

    # batch: Omega varies over 10 circles, every flight its own seed, mocap noise, adaptive
    batch_size = 200 if quick else 10_000
    batch_duration = 1.0 if quick else 2.0
    omegas = np.linspace(0.5, 2.0, 10)
    trajs = [Circle(omega_rad_s=float(w), hover_s=0.0, ramp_s=0.5) for w in omegas]
    spec = BatchSpec(
        trajectories=[trajs[i % len(trajs)] for i in range(batch_size)],
        seeds=np.arange(batch_size),
        controllers=ControllerConfig(kind=ControllerKind.ADAPTIVE),
        noise=Noise.mocap(),
        duration_s=batch_duration,
        settle_s=0.0,
    )
    flights = spec.flights()
    n_threads = threads if threads is not None else max_threads()
    simulate_batch(flights[: 2 * n_threads], threads=n_threads)  # warm-up (load/compile)
    runs_par: list[float] = []
    runs_one: list[float] = []
    completed = 0
    for _ in range(1 if quick else 3):  # interleaved, medians: neighbours hit both alike
        par = simulate_batch(flights, threads=n_threads)
        runs_par.append(par.steps_per_second)
        completed = par.n_completed
        del par  # keep one batch's results alive at a time
        runs_one.append(simulate_batch(flights, threads=1).steps_per_second)
    sps_par = statistics.median(runs_par)
    sps_one = statistics.median(runs_one)
    rss = peak_rss_mib()

    upd_us, rate_us = controller_call_us(2_000 if quick else 20_000)
    fly = None if quick else _fly_warm_s()
    rotorpy = None
    ratio = None
    if not quick:
        from l1track.experiments.rotorpy_reference import measure_rotorpy_circle

        meas = measure_rotorpy_circle(omega_rad_s=2.0, radius_m=1.0, duration_s=20.0)
        if meas is not None:
            rotorpy = meas.to_dict()
            ratio = (sps_single / physics_hz) / meas.real_time_factor
    values = {
        "steps_per_second_single": sps_single,
        "adaptive_over_baseline": t_adapt / t_base,
        "steps_per_second_batch": sps_par,
        "batch_scaling": sps_par / sps_one,
        "peak_rss_mib": rss,
        "fly_warm_s": fly,
        "rotorpy_ratio": ratio,
        "controller_update_us": upd_us,
    }
    missed = []
    for name, target in TARGETS.items():
        v = values[name]
        if v is None:
            continue
        if (v > target) if name in _UPPER_BOUNDS else (v < target):
            missed.append(name)
    return BenchReport(
        steps_per_second_single=sps_single,
        steps_per_second_single_baseline=sps_base,
        rtf_single=sps_single / physics_hz,
        adaptive_over_baseline=t_adapt / t_base,
        single_repeats=repeats,
        steps_per_second_batch=sps_par,
        steps_per_second_batch_1thread=sps_one,
        batch_runs_steps_per_second=tuple(runs_par),
        batch_runs_1thread_steps_per_second=tuple(runs_one),
        batch_scaling=sps_par / sps_one,
        batch_size=batch_size,
        batch_duration_s=batch_duration,
        batch_completed=completed,
        threads=n_threads,
        peak_rss_mib=rss,
        first_call_s=first_call,
        fly_warm_s=fly,
        rotorpy_ratio=ratio,
        rotorpy=rotorpy,
        controller_update_us=upd_us,
        controller_rate_update_us=rate_us,
        machine=_machine(),
        targets=dict(TARGETS),
        missed=tuple(missed),
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m l1track.experiments.bench [--json] [--quick]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="l1track bench", description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="small batch, no RotorPy/fly")
    args = parser.parse_args(argv)
    rep = run_bench(quick=args.quick)
    print(json.dumps(rep.to_dict(), indent=2) if args.json else rep.to_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
