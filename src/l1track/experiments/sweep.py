"""Parameter sweeps: a TOML spec expanded into flights, run in chunks, resumable, on Dask or here.

A spec (:mod:`l1track.experiments.sweep_spec`: a base configuration, a ``[grid]`` and
``[[cases]]``, expanded into flights) is cut into chunks of ``chunk_size``; each chunk is one
:func:`~l1track.engine.batch.simulate_batch` call (compiled, parallel threads), in this
process or as a task on a Dask cluster. The driver writes one file per finished chunk
(temporary file, then rename), so a killed sweep loses only its running chunks and
``resume=True`` runs only the missing ones. The final table lists flights in spec order with
numbers written exactly (``repr`` of each float), so an interrupted and resumed sweep gives
the same ``results.csv`` and ``summary.json`` bytes as an uninterrupted one. A chunk that
raises is recorded (status ``error`` and the reason for each of its flights); a flight that
crashes or goes non-finite is just its status. Layout and semantics: ``docs/sweeps.md``.

Example:
    >>> import tempfile
    >>> from l1track.io.config import config_from_dict
    >>> from l1track.experiments.sweep import run_sweep
    >>> from l1track.experiments.sweep_spec import sweep_from_dict
    >>> spec = sweep_from_dict(
    ...     {
    ...         "sweep": {"chunk_size": 2},
    ...         "base": {"flight": {"duration_s": 3.0}, "trajectory": {"type": "hover"}},
    ...         "grid": {"controller": {"kind": ["baseline", "adaptive"]}},
    ...     },
    ...     build_config=config_from_dict,
    ... )
    >>> len(spec.flights), spec.param_keys
    (2, ('controller.kind',))
    >>> with tempfile.TemporaryDirectory() as out:
    ...     res = run_sweep(spec, out)
    >>> res.counts, res.n_chunks
    ({'completed': 2}, 1)
"""

from __future__ import annotations

import csv
import enum
import hashlib
import io
import json
import math
import os
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from l1track import __version__
from l1track.engine.batch import max_threads, simulate_batch, with_seed
from l1track.engine.simulate import PreparedFlight
from l1track.experiments.sweep_spec import (  # the spec's names, re-exported for old imports
    SweepChunk,
    SweepFlight,
    SweepSpec,
    load_sweep,
    sweep_from_dict,
)
from l1track.validation import ConfigError, FieldProblem

__all__ = [
    "FORMAT",
    "ChunkStatus",
    "SweepChunk",
    "SweepFlight",
    "SweepResult",
    "SweepSpec",
    "SweepStatus",
    "load_sweep",
    "run_chunk",
    "run_sweep",
    "sweep_from_dict",
]

FORMAT = "l1track-sweep/2"
"""Format tag of the manifest and chunk files (2: chunk files carry ``rows_sha256``)."""
MANIFEST_FORMATS = ("l1track-sweep/1", FORMAT)
"""Manifest formats a resume accepts (the manifest's layout did not change in 2)."""

METRICS = (
    "t_end_s",
    "rmse_m",
    "max_error_m",
    "saturation_fraction",
    "limited_fraction",
    "fallback_events",
    "max_tilt_deg",
    "steps",
)


ROW_KEYS = ("index", "chunk", "status", "crash_reason", "error", *METRICS)
"""Keys every row of a chunk file holds (plus the swept parameters)."""


def rows_digest(rows: Sequence[dict[str, Any]]) -> str:
    """SHA-256 of the canonical JSON of a chunk's rows (the chunk file's ``rows_sha256``)."""
    text = json.dumps(list(rows), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class SweepStatus(enum.Enum):
    """Outcome of one flight of a sweep (the flight statuses, plus ``error``)."""

    COMPLETED = "completed"
    CRASHED = "crashed"
    NON_FINITE = "non_finite"
    ERROR = "error"  # its chunk raised; the reason is in the row's ``error``


class ChunkStatus(enum.Enum):
    """Outcome of one chunk."""

    DONE = "done"
    FAILED = "failed"


# ----------------------------------------------------------------------------- chunks
def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run_chunk(chunk: SweepChunk) -> list[dict[str, Any]]:
    """Fly one chunk with :func:`simulate_batch`; one row per flight (runs on a worker).

    Flights sharing their inputs (differing only in the seed) are packed once.
    """
    prepared: dict[tuple[int, ...], PreparedFlight] = {}
    batch: list[PreparedFlight] = []
    for f in chunk.flights:
        key = tuple(map(id, (f.trajectory, f.vehicle, f.controller, f.noise, f.crash)))
        key += (hash((f.duration_s, f.settle_s)),)
        base = prepared.get(key)
        if base is None:
            base = prepared[key] = f.prepare()
        batch.append(base if base.seed == f.seed else with_seed(base, f.seed))
    limit = max_threads()
    threads = None if chunk.threads is None else max(1, min(chunk.threads, limit))
    res = simulate_batch(batch, threads=threads)
    rows = []
    for r in res:
        rows.append(
            {
                "status": r.status.value,
                "crash_reason": r.crash_reason.value,
                "error": "",
                "t_end_s": r.t_end_s,
                "rmse_m": _number(r.rmse_m),
                "max_error_m": _number(r.max_error_m),
                "saturation_fraction": r.saturation_fraction,
                "limited_fraction": r.limited_fraction,
                "fallback_events": r.fallback_events,
                "max_tilt_deg": _number(float(np.degrees(r.max_tilt_rad))),
                "steps": r.steps,
            }
        )
    return rows


def _rows(chunk: SweepChunk, metrics: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [
        {"index": f.index, "chunk": chunk.index, **f.params, **m}
        for f, m in zip(chunk.flights, metrics, strict=True)
    ]


def _error_rows(chunk: SweepChunk, reason: str) -> list[dict[str, Any]]:
    m = {"status": SweepStatus.ERROR.value, "crash_reason": "none", "error": reason}
    return _rows(chunk, [{**m, **dict.fromkeys(METRICS)} for _ in chunk.flights])


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _code_version() -> dict[str, Any]:
    import numba

    git = None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        git = out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"l1track": __version__, "git": git, "numba": numba.__version__, "numpy": np.__version__}


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes:
        out: the output folder; rows: one dict per flight, in spec order (results.csv).
        counts: flights by status; failed_chunks: (chunk, reason) of chunks that raised.
        n_chunks: chunks in the sweep; chunks_run: run by this call (the rest were on disk).
        flights_run: flights in the chunks run by this call; wall_s: this call's wall time
            [s]; warnings: e.g. a resume under another code version; chunks_rejected:
            chunk files on disk that failed verification (checksum, shape) and were rerun.
    """

    out: Path
    spec_hash: str
    rows: tuple[dict[str, Any], ...] = field(repr=False)
    counts: dict[str, int]
    failed_chunks: tuple[tuple[int, str], ...]
    n_chunks: int
    chunks_run: int
    flights_run: int
    wall_s: float
    warnings: tuple[str, ...] = ()
    chunks_rejected: int = 0

    @property
    def flights_per_second(self) -> float:
        """Flights of this call per wall second."""
        return self.flights_run / self.wall_s if self.wall_s > 0 else float("nan")

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (the deterministic ``summary.json`` plus this call's timing)."""
        return {
            **_summary(self.spec_hash, self.rows, self.counts, self.failed_chunks, self.n_chunks),
            "out": str(self.out),
            "chunks_run": self.chunks_run,
            "chunks_rejected": self.chunks_rejected,
            "flights_run": self.flights_run,
            "wall_s": self.wall_s,
            "flights_per_second": self.flights_per_second,
        }

    def format(self) -> str:
        """One line per fact, for the terminal."""
        counts = ", ".join(f"{n} {s}" for s, n in self.counts.items())
        lines = [
            f"{len(self.rows)} flights in {self.n_chunks} chunks: {counts}",
            f"ran {self.chunks_run} chunks ({self.flights_run} flights) in {self.wall_s:.1f} s"
            + (f", {self.flights_per_second:.1f} flights/s" if self.flights_run else "")
            + (
                f" ({self.chunks_rejected} of them rerun: their files failed verification)"
                if self.chunks_rejected
                else ""
            ),
        ]
        lines += [f"chunk {i} failed: {why}" for i, why in self.failed_chunks]
        lines.append(f"wrote {self.out}/results.csv and summary.json")
        return "\n".join(lines)


def _summary(
    spec_hash: str,
    rows: Sequence[dict[str, Any]],
    counts: dict[str, int],
    failed: Sequence[tuple[int, str]],
    n_chunks: int,
) -> dict[str, Any]:
    reasons: dict[str, int] = {}
    for r in rows:
        if r["status"] in (SweepStatus.CRASHED.value, SweepStatus.NON_FINITE.value):
            reasons[r["crash_reason"]] = reasons.get(r["crash_reason"], 0) + 1
    return {
        "format": FORMAT,
        "spec_hash": spec_hash,
        "n_flights": len(rows),
        "n_chunks": n_chunks,
        "counts": counts,
        "crash_reasons": dict(sorted(reasons.items())),
        "failed_chunks": [{"chunk": i, "error": why} for i, why in failed],
    }


def _csv_text(rows: Sequence[dict[str, Any]], param_keys: Sequence[str]) -> str:
    cols = ["index", "chunk", *param_keys, "status", "crash_reason", "error", *METRICS]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c)
            if v is None:
                cells.append("")
            elif isinstance(v, float):
                cells.append(repr(v))
            elif isinstance(v, list | dict):
                cells.append(json.dumps(v))
            else:
                cells.append(str(v))
        w.writerow(cells)
    return buf.getvalue()


# ------------------------------------------------------------------------------- run
def _read_chunk(
    path: Path, spec_hash: str, chunk: SweepChunk, param_keys: Sequence[str]
) -> tuple[dict[str, Any] | None, str]:
    """A chunk file's content if it verifies, else None and why ('' when there is no file).

    Verified: it parses, has this format, spec hash and chunk index, holds exactly that
    chunk's flights, every row has every column, and ``rows_sha256`` matches the rows.

    Raises:
        ConfigError: the chunk's path is a folder (it cannot be rewritten; nothing is removed).
    """
    if path.is_dir():
        raise ConfigError(
            FieldProblem(str(path), "a folder", "must be a chunk file; remove it to resume")
        )
    if not path.exists():
        return None, ""
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None, "unreadable"
    if not isinstance(d, dict):
        return None, "not a chunk record"
    rows = d.get("rows")
    need = (*ROW_KEYS, *param_keys)
    if d.get("format") != FORMAT:
        return None, f"format {d.get('format')!r}"
    if d.get("spec_hash") != spec_hash or d.get("chunk") != chunk.index:
        return None, "another sweep or chunk"
    if d.get("status") not in [s.value for s in ChunkStatus]:
        return None, "bad status"
    if not isinstance(rows, list) or not all(
        isinstance(r, dict) and all(k in r for k in need) for r in rows
    ):
        return None, "rows of the wrong shape"
    if [r["index"] for r in rows] != [f.index for f in chunk.flights]:
        return None, "other flights"
    if d.get("rows_sha256") != rows_digest(rows):
        return None, "checksum mismatch"
    return d, ""


def _manifest_problems(m: Any, spec: SweepSpec) -> list[tuple[str, Any, str]]:
    """(field, value, allowed) for every field of a manifest of the wrong shape."""
    if not isinstance(m, dict):
        return [("", type(m).__name__, "must be a JSON object")]
    bad: list[tuple[str, Any, str]] = []
    if m.get("format") not in MANIFEST_FORMATS:
        bad.append(("format", m.get("format"), f"must be one of {list(MANIFEST_FORMATS)}"))
    if not isinstance(m.get("spec_hash"), str):
        bad.append(("spec_hash", m.get("spec_hash"), "must be a SHA-256 string"))
    cs = m.get("chunk_size")
    if isinstance(cs, bool) or not isinstance(cs, int) or cs < 1:
        bad.append(("chunk_size", cs, "must be an integer >= 1"))
    elif m.get("spec_hash") == spec.spec_hash:
        n = len(spec.flights)
        if m.get("n_flights") != n:
            bad.append(("n_flights", m.get("n_flights"), f"must be {n} (this spec)"))
        if m.get("n_chunks") != -(-n // cs):
            bad.append(("n_chunks", m.get("n_chunks"), f"must be {-(-n // cs)} for {n} / {cs}"))
    return bad


def _prepare_out(
    spec: SweepSpec, out: Path, resume: bool, requested: int | None
) -> tuple[Path, list[str], int]:
    """Create or check the output folder; the chunk folder, any warnings, the chunk size."""
    manifest = out / "manifest.json"
    code = _code_version()
    warnings: list[str] = []
    chunks_dir = out / "chunks"
    for p in (out, chunks_dir):
        if p.exists() and not p.is_dir():
            raise ConfigError(FieldProblem(str(p), "a file", "must be a folder"))
    for p in (manifest, out / "results.csv", out / "summary.json"):
        if p.is_dir():
            raise ConfigError(FieldProblem(str(p), "a folder", "must be a file; remove it"))
    if manifest.exists():
        if not resume:
            raise ConfigError(
                FieldProblem(
                    "--out", str(out), "already holds a sweep; pass --resume or use another folder"
                )
            )
        try:
            m = json.loads(manifest.read_text())
            bad = _manifest_problems(m, spec)
        except (OSError, ValueError):
            m, bad = {}, [("", "unreadable", "must be a JSON sweep manifest")]
        if bad:
            fix = (
                "(delete it and --resume again to rebuild it from this spec, keeping "
                "every chunk file that verifies)"
            )
            raise ConfigError(
                [
                    FieldProblem(f"{manifest}" + (f": {f}" if f else ""), v, f"{a} {fix}")
                    for f, v, a in bad
                ]
            )
        if m.get("spec_hash") != spec.spec_hash:
            raise ConfigError(
                FieldProblem(
                    "--resume",
                    str(out),
                    f"folder holds sweep {str(m.get('spec_hash'))[:12]}, this spec is "
                    f"{spec.spec_hash[:12]}: a different spec; use another folder",
                )
            )
        chunk_size = m.get("chunk_size") if requested is None else requested
        if m.get("chunk_size") != chunk_size:
            raise ConfigError(
                FieldProblem(
                    "--chunk-size",
                    chunk_size,
                    f"the sweep in {out} was cut into chunks of {m.get('chunk_size')}",
                )
            )
        if m.get("code") != code:
            warnings.append(
                f"resuming a sweep started with code {m.get('code')}; now {code}: "
                "results may not match an uninterrupted run"
            )
        for stale in chunks_dir.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        return chunks_dir, warnings, int(chunk_size)
    chunk_size = spec.chunk_size if requested is None else requested
    try:
        chunks_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(
            FieldProblem("--out", str(out), f"cannot create folder ({err.strerror})")
        ) from None
    meta = {
        "format": FORMAT,
        "spec_hash": spec.spec_hash,
        "source": spec.source,
        "spec": spec.data,
        "chunk_size": chunk_size,
        "n_flights": len(spec.flights),
        "n_chunks": -(-len(spec.flights) // chunk_size),
        "param_keys": list(spec.param_keys),
        "code": code,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    _write_atomic(manifest, json.dumps(meta, indent=2) + "\n")
    return chunks_dir, warnings, chunk_size


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    resume: bool = False,
    scheduler: str | None = None,
    local_workers: int | None = None,
    client: Any = None,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    runner: Callable[[SweepChunk], list[dict[str, Any]]] = run_chunk,
) -> SweepResult:
    """Run a sweep's missing chunks, then write ``results.csv`` and ``summary.json``.

    Args:
        spec: from :func:`load_sweep` or :func:`sweep_from_dict`.
        out: output folder (created); it must not hold a sweep unless ``resume``.
        resume: continue the sweep in ``out`` (same spec and chunk size, else ConfigError);
            chunks with an intact file are kept, missing or failed ones run.
        scheduler: a Dask scheduler address; ``local_workers``: a Dask LocalCluster with this
            many worker processes; ``client``: an existing ``dask.distributed.Client``.
            None of them: chunks run one after another in this process, all cores each.
        chunk_size: flights per chunk (default: the spec's, or on resume the folder's).
        progress: called with (chunks done, chunks total) after each chunk.
        runner: what flies a chunk (default :func:`run_chunk`; must be picklable for Dask).

    Returns:
        A :class:`SweepResult`. A chunk that raises is recorded, not raised.
    """
    n = chunk_size
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ConfigError(FieldProblem("chunk_size", chunk_size, "must be an integer >= 1"))
    if sum(x is not None for x in (scheduler, local_workers, client)) > 1:
        raise ConfigError(
            FieldProblem("scheduler", scheduler, "give one of scheduler, local_workers, client")
        )
    if local_workers is not None and (
        isinstance(local_workers, bool) or not isinstance(local_workers, int) or local_workers < 1
    ):
        raise ConfigError(FieldProblem("local_workers", local_workers, "must be an integer >= 1"))
    out = Path(out)
    dask = None
    if scheduler is not None or local_workers is not None or client is not None:
        dask = _connect(scheduler, local_workers, client)  # before any file is written
    try:
        return _run(spec, out, resume, n, dask, progress, runner)
    finally:
        if dask is not None:
            for obj in dask.owned:
                obj.close()


def _run(
    spec: SweepSpec,
    out: Path,
    resume: bool,
    n: int | None,
    dask: _Dask | None,
    progress: Callable[[int, int], None] | None,
    runner: Callable[[SweepChunk], list[dict[str, Any]]],
) -> SweepResult:
    chunks_dir, warnings, size = _prepare_out(spec, out, resume, n)
    chunks = spec.chunks(size)
    records: dict[int, dict[str, Any]] = {}
    unverified: dict[str, int] = {}
    for ch in chunks:
        path = chunks_dir / f"chunk-{ch.index:06d}.json"
        d, why = _read_chunk(path, spec.spec_hash, ch, spec.param_keys)
        if d is not None and d["status"] == ChunkStatus.DONE.value:
            records[ch.index] = d
        elif why:
            unverified[why] = unverified.get(why, 0) + 1
    rejected = sum(unverified.values())
    if rejected:
        whys = ", ".join(f"{n} {w}" for w, n in sorted(unverified.items()))
        warnings.append(f"{rejected} chunk file(s) failed verification ({whys}); rerunning them")
    todo = [ch for ch in chunks if ch.index not in records]

    def finish(ch: SweepChunk, metrics: list[dict[str, Any]] | None, err: str, wall: float):
        rows = None
        if metrics is not None:
            try:
                rows = _rows(ch, metrics)
            except (TypeError, ValueError) as exc:  # a runner returning the wrong rows
                err = f"{type(exc).__name__}: {exc}"
        ok = rows is not None
        if rows is None:
            rows = _error_rows(ch, err)
        rec = {
            "format": FORMAT,
            "spec_hash": spec.spec_hash,
            "chunk": ch.index,
            "status": (ChunkStatus.DONE if ok else ChunkStatus.FAILED).value,
            "error": err,
            "wall_s": wall,
            "rows_sha256": rows_digest(rows),
            "rows": rows,
        }
        _write_atomic(chunks_dir / f"chunk-{ch.index:06d}.json", json.dumps(rec) + "\n")
        records[ch.index] = rec
        if progress is not None:
            progress(len(records), len(chunks))

    if progress is not None:
        progress(len(records), len(chunks))
    t0 = time.perf_counter()
    if todo and dask is None:
        for ch in todo:
            t1 = time.perf_counter()
            try:
                metrics, err = runner(ch), ""
            except Exception as exc:  # failure isolation: recorded, the others go on
                metrics, err = None, f"{type(exc).__name__}: {exc}"
            finish(ch, metrics, err, time.perf_counter() - t1)
    elif todo:
        assert dask is not None  # internal invariant: the branch above takes dask None
        _run_dask(todo, finish, runner, dask, spec.spec_hash)
    wall = time.perf_counter() - t0

    rows = [r for ch in chunks for r in records[ch.index]["rows"]]
    counts: dict[str, int] = {}
    for s in SweepStatus:
        k = sum(r["status"] == s.value for r in rows)
        if k:
            counts[s.value] = k
    failed = tuple(
        (ch.index, str(records[ch.index]["error"]))
        for ch in chunks
        if records[ch.index]["status"] == ChunkStatus.FAILED.value
    )
    _write_atomic(out / "results.csv", _csv_text(rows, spec.param_keys))
    summ = _summary(spec.spec_hash, rows, counts, failed, len(chunks))
    _write_atomic(out / "summary.json", json.dumps(summ, indent=2) + "\n")
    return SweepResult(
        out=out,
        spec_hash=spec.spec_hash,
        rows=tuple(rows),
        counts=counts,
        failed_chunks=failed,
        n_chunks=len(chunks),
        chunks_run=len(todo),
        flights_run=sum(len(ch.flights) for ch in todo),
        wall_s=wall,
        warnings=tuple(warnings),
        chunks_rejected=rejected,
    )


@dataclass
class _Dask:
    client: Any
    owned: list[Any]  # what run_sweep started and closes
    threads: int | None  # numba threads per chunk (None: the worker's default)


def _connect(scheduler: str | None, local_workers: int | None, client: Any) -> _Dask:
    """A Dask client: the caller's, one connected to ``scheduler``, or a new LocalCluster."""
    if client is not None:
        return _Dask(client, [], None)
    flag = "--scheduler" if scheduler is not None else "--local-workers"
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            FieldProblem(flag, scheduler or local_workers, "needs pip install 'l1track[dask]'")
        ) from None
    if scheduler is not None:
        try:
            return _Dask(Client(scheduler, timeout=10), [], None)
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError(FieldProblem(flag, scheduler, f"cannot connect ({err})")) from None
    assert local_workers is not None  # internal invariant: checked by run_sweep
    threads = max(1, (os.cpu_count() or 1) // local_workers)
    cluster = LocalCluster(
        n_workers=local_workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = Client(cluster)
    return _Dask(c, [c, cluster], threads)


def _run_dask(
    todo: list[SweepChunk],
    finish: Callable[..., None],
    runner: Callable[[SweepChunk], list[dict[str, Any]]],
    dask: _Dask,
    spec_hash: str,
) -> None:
    """Submit every chunk to the cluster; write each as it completes (in any order)."""
    from dask.distributed import as_completed

    pending = {}
    for ch in todo:
        task = SweepChunk(ch.index, ch.flights, dask.threads)
        fut = dask.client.submit(
            runner, task, key=f"l1track-sweep-{spec_hash[:12]}-{ch.index}", pure=False
        )
        pending[fut.key] = (fut, ch, time.perf_counter())
    for fut in as_completed([f for f, _, _ in pending.values()]):
        _, ch, t1 = pending.pop(fut.key)
        try:
            metrics, err = fut.result(), ""
        except Exception as exc:  # a worker error or a lost worker: recorded
            metrics, err = None, f"{type(exc).__name__}: {exc}"
        finish(ch, metrics, err, time.perf_counter() - t1)
        fut.release()
