"""Mutation check: does the test suite catch plausible one-line bugs?

Each mutation in :data:`MUTATIONS` is (name, file under ``src/``, an exact source substring,
its replacement). For each, the script copies ``src/`` to a temporary folder (without numba
caches or bytecode), applies the one replacement there, and runs pytest from the repository
with ``PYTHONPATH`` pointing at the copy and ``NUMBA_CACHE_DIR`` in the temporary folder: the
working tree is never modified. A mutation is *killed* when pytest fails (or times out: a hang
is a caught bug too), *survived* when it passes. A substring that is not found exactly once is
reported as ``target not found`` (or ``ambiguous``) and skipped, so the list can be refreshed
after the code it points at changes. Before the mutations, the unmodified copy must pass.

Usage (from the repository root; documented in docs/testing.md, not run in CI)::

    python scripts/mutate.py                     # every mutation, the default suite
    python scripts/mutate.py --only K1 K2        # some mutations
    python scripts/mutate.py --tests tests/test_sweep.py   # another test selection
    python scripts/mutate.py --list              # print the mutations and exit
    python scripts/mutate.py --json out.json     # also write the results as JSON

Exit code 0 when the run completed (whatever the kill rate), 2 on bad arguments or when the
unmodified copy fails its tests.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The default selection: the default suite (tests/, slow tests deselected by the pytest
# settings) plus the doctests of the mutated copy ("{src}" is replaced by the copy's src/).
# About 35 s on 2 cores with warm numba caches; each mutant compiles its kernels afresh.
DEFAULT_TESTS = ("tests", "{src}/l1track")


@dataclass(frozen=True)
class Mutation:
    """One plausible one-line bug: replace ``find`` (exactly once) by ``replace`` in ``path``."""

    name: str
    path: str  # relative to src/
    find: str
    replace: str
    why: str


K = "l1track/engine/kernel.py"
C = "l1track/control/step.py"  # the controller step left the kernel (issue 9)
MUTATIONS: tuple[Mutation, ...] = (
    Mutation(
        "K1",
        C,
        "fdot[i] = m * ref[REF_JERK + i] - cp[C_KI + i] * ep[i] - cp[C_KP + i] * ev[i]",
        "fdot[i] = m * ref[REF_JERK + i] - cp[C_KP + i] * ep[i] - cp[C_KI + i] * ev[i]",
        "K_I and K_P swapped in the omega_p feed-forward f_d'",
    ),
    Mutation(
        "K2",
        K,
        "tilt_timer += dt * n_ctrl",
        "tilt_timer += dt",
        "tilt-crash timer advanced by the physics step, not the controller period",
    ),
    Mutation(
        "K3",
        C,
        "if not (hold and cs[S_XI + i] * ep[i] > 0.0):",
        "if not (hold and cs[S_XI + i] * ep[i] < 0.0):",
        "anti-windup condition inverted (holds when integrating would shrink |x_i|)",
    ),
    Mutation(
        "K4",
        C,
        "- cp[C_KP + i] * ep[i] - cp[C_KD + i] * ev[i]",
        "- cp[C_KP + i] * ep[i] + cp[C_KD + i] * ev[i]",
        "sign of the PID derivative term",
    ),
    Mutation("K5", C, "fd[2] += m * g", "fd[2] += g", "gravity compensation without the mass"),
    Mutation(
        "K6",
        K,
        "if t >= t0 and t <= t1:",
        "if t <= t1:",
        "RMSE window start ignored",
    ),
    Mutation(
        "K7",
        C,
        "u[i] += (cp[C_FF_CL] + cp[C_FF_CQ] * nvd) * ref[REF_VEL + i]",
        "u[i] -= (cp[C_FF_CL] + cp[C_FF_CQ] * nvd) * ref[REF_VEL + i]",
        "Compensative drag feed-forward with the wrong sign",
    ),
    Mutation(
        "K8",
        C,
        "cs[S_XI + i] = min(max(cs[S_XI + i] + Ts * ep[i], -xmax), xmax)",
        "cs[S_XI + i] = cs[S_XI + i] + Ts * ep[i]",
        "integrator clamp dropped",
    ),
    Mutation(
        "K9",
        C,
        "hmax = np.tan(cp[C_TILT_MAX]) * fd[2]",
        "hmax = np.sin(cp[C_TILT_MAX]) * fd[2]",
        "tilt limit with sin instead of tan",
    ),
    Mutation(
        "K10",
        K,
        "meas[Y_VEL + i] = xm[X_VEL + i] + sig_v * noise[3 + i]",
        "meas[Y_VEL + i] = xm[X_VEL + i] + sig_v * noise[i]",
        "velocity noise reuses the position noise draws",
    ),
    Mutation(
        "L1",
        "l1track/control/l1.py",
        "u_ad[i] = a_f * u_ad[i] - (1.0 - a_f) * sigma_out[i]",
        "u_ad[i] = a_f * u_ad[i] + (1.0 - a_f) * sigma_out[i]",
        "L1 filter (29) adds the estimate instead of cancelling it",
    ),
    Mutation(
        "L2",
        "l1track/control/l1.py",
        "e_out[i] = xe[i] - xhat[i]",
        "e_out[i] = xhat[i] - xe[i]",
        "prediction error sign in the adaptation law (28)",
    ),
    Mutation(
        "L3",
        "l1track/control/l1.py",
        "theta[i] = min(max(theta[i] + Ts * gamma[i] * y[i], lo[i]), hi[i])",
        "theta[i] = theta[i] + Ts * gamma[i] * y[i]",
        "hard clamp after the projection step dropped",
    ),
    Mutation(
        "D1",
        "l1track/control/l1_design.py",
        "[np.diag(k_p) / mass, np.diag(k_d) / mass, eye],",
        "[np.diag(k_d) / mass, np.diag(k_p) / mass, eye],",
        "K_P and K_D swapped in B_ref of the reference model",
    ),
    Mutation(
        "D2",
        "l1track/control/l1_design.py",
        "B_e = np.vstack([zero, zero, eye / mass])",
        "B_e = np.vstack([zero, zero, eye * mass])",
        "B_e scaled by m instead of 1/m",
    ),
    Mutation(
        "P1",
        "l1track/dynamics/plant.py",
        "f -= cq * nva * va0",
        "f += cq * nva * va0",
        "quadratic drag pushes along the airspeed (x axis)",
    ),
    Mutation(
        "P2",
        "l1track/dynamics/plant.py",
        "va1 = x[X_VEL + 1] - env[E_WIND + 1]",
        "va1 = x[X_VEL + 1] + env[E_WIND + 1]",
        "wind sign on the y axis",
    ),
    Mutation(
        "M1",
        "l1track/dynamics/mixer.py",
        "if unc > t_max or unc < t_min:",
        "if unc > t_max:",
        "mixer saturation flag misses the lower rotor limit",
    ),
    Mutation(
        "M2",
        "l1track/dynamics/mixer.py",
        "ywi = minv[i, 3] * tau[2]",
        "ywi = minv[i, 2] * tau[2]",
        "yaw headroom computed from the pitch column",
    ),
    Mutation(
        "R1",
        "l1track/control/rate_loop.py",
        "- kd[i] * (omega[i] - omega_prev[i]) / dt",
        "+ kd[i] * (omega[i] - omega_prev[i]) / dt",
        "rate-loop D term with the wrong sign",
    ),
    Mutation(
        "A1",
        "l1track/control/attitude.py",
        "+ R_e[1, i] * omega_p[1]",
        "+ R_e[i, 1] * omega_p[1]",
        "R_e instead of R_e^T on one omega_p term of (13)",
    ),
    Mutation(
        "T1",
        "l1track/trajectories/kernels.py",
        "f3 = -k * k * k * np.cos(x)",
        "f3 = k * k * k * np.cos(x)",
        "sign of the third derivative (jerk) of the sinusoid",
    ),
    Mutation(
        "S1",
        "l1track/experiments/sweep.py",
        'if d is not None and d["status"] == ChunkStatus.DONE.value:',
        "if d is not None:",
        "resume keeps failed chunks instead of rerunning them",
    ),
    Mutation(
        "S2",
        "l1track/experiments/sweep.py",
        'if d.get("rows_sha256") != rows_digest(rows):',
        "if False:",
        "resume does not verify the chunk checksum",
    ),
    Mutation(
        "V1",
        "l1track/validation.py",
        "ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)",
        "ok = (v > lo if lo_open else v >= lo) or (v < hi if hi_open else v <= hi)",
        "range check accepts a value beyond one end",
    ),
    Mutation(
        "V2",
        "l1track/validation.py",
        "if positive and not all(v > 0.0 for v in out):",
        "if positive and not all(v >= 0.0 for v in out):",
        "a vector that must be > 0 accepts zeros",
    ),
)


def _copy_src(dest: Path) -> Path:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    shutil.copytree(ROOT / "src", dest / "src", ignore=ignore)
    return dest / "src"


def _run_tests(src: Path, cache: Path, tests: list[str], timeout_s: float) -> tuple[str, float]:
    tests = [t.replace("{src}", str(src)) for t in tests]
    env = os.environ.copy()
    env["PYTHONPATH"] = str(src)
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    # -x: stop at the first failure (a killed mutant needs one); -p no:cacheprovider: leave
    # no .pytest_cache; --rootdir/-c: the repository's pytest settings; the default testpaths
    # (which include src/ doctests of the *worktree*) are replaced by the explicit selection.
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-x",
        "-p",
        "no:cacheprovider",
        "--rootdir",
        str(ROOT),
        "-c",
        str(ROOT / "pyproject.toml"),
        "--no-header",
        *tests,
    ]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0
    wall = time.perf_counter() - t0
    if proc.returncode == 0:
        return "passed", wall
    if proc.returncode == 1:
        return "failed", wall
    return f"error (pytest exit {proc.returncode})", wall


def _imports_copy(src: Path) -> bool:
    """The copied tree is the one imported under PYTHONPATH (not an installed l1track)."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run(
        [sys.executable, "-c", "import l1track; print(l1track.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    return out.stdout.strip().startswith(str(src))


def main(argv: list[str] | None = None) -> int:
    """Run the mutation check and print one line per mutation and the kill rate."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    ap.add_argument("--tests", nargs="+", metavar="PATH", help="pytest selection")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per pytest run (900)")
    ap.add_argument("--list", action="store_true", help="print the mutations and exit")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmodified run")
    args = ap.parse_args(argv)
    chosen = list(MUTATIONS)
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in MUTATIONS})
        if unknown:
            print(f"mutate.py: unknown mutations {unknown}", file=sys.stderr)
            return 2
        chosen = [m for m in MUTATIONS if m.name in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.name:4s} {m.path}: {m.why}")
        return 0
    tests = args.tests or list(DEFAULT_TESTS)
    results = []
    with tempfile.TemporaryDirectory(prefix="l1track-mutate-") as tmp:
        base = Path(tmp)
        if not args.no_baseline:
            src = _copy_src(base / "baseline")
            if not _imports_copy(src):
                print("mutate.py: the copy is not what Python imports", file=sys.stderr)
                return 2
            outcome, wall = _run_tests(src, base / "baseline" / "numba", tests, args.timeout)
            print(f"baseline (unmodified copy): {outcome} in {wall:.0f} s", flush=True)
            if outcome != "passed":
                print("mutate.py: the unmodified tree must pass first", file=sys.stderr)
                return 2
            shutil.rmtree(base / "baseline")
        for m in chosen:
            work = base / m.name
            src = _copy_src(work)
            target = src / m.path
            text = target.read_text() if target.is_file() else ""
            n = text.count(m.find)
            if n != 1:
                status = "target not found" if n == 0 else f"ambiguous ({n} matches)"
                print(f"{m.name:4s} {status:16s} {m.path}: {m.find!r}", flush=True)
                results.append({"name": m.name, "status": status, "wall_s": 0.0})
                shutil.rmtree(work)
                continue
            target.write_text(text.replace(m.find, m.replace))
            outcome, wall = _run_tests(src, work / "numba", tests, args.timeout)
            status = "survived" if outcome == "passed" else "killed"
            detail = "" if outcome in ("passed", "failed") else f" ({outcome})"
            print(f"{m.name:4s} {status:16s} {wall:5.0f} s  {m.why}{detail}", flush=True)
            results.append(
                {"name": m.name, "status": status, "outcome": outcome, "wall_s": round(wall, 1)}
            )
            shutil.rmtree(work)
    applied = [r for r in results if r["status"] in ("killed", "survived")]
    killed = sum(r["status"] == "killed" for r in applied)
    rate = killed / len(applied) if applied else float("nan")
    print(f"killed {killed} of {len(applied)} applied mutations ({100 * rate:.0f} %)")
    skipped = len(results) - len(applied)
    if skipped:
        print(f"{skipped} mutation(s) not applied (target not found): refresh MUTATIONS")
    if args.json:
        Path(args.json).write_text(
            json.dumps({"tests": tests, "results": results, "kill_rate": rate}, indent=2) + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
