"""``simulate_batch``: many flights in parallel threads through the one compiled loop.

Each flight is exactly what :func:`l1track.engine.simulate.simulate` would fly with the same
inputs and seed: :func:`l1track.engine.kernel.run_batch` calls the same
:func:`~l1track.engine.kernel.run_flight` for each flight inside a numba ``prange``, and
every flight reseeds numba's per-thread generator, so the per-flight summaries are
bit-identical to N separate ``simulate`` calls (``tests/test_batch.py`` checks it). A flight
that diverges ends with its own status (crashed or non-finite); the others are unaffected.

Memory: parameter sets, initial states, trajectory tables and disturbance schedules are
stored once per distinct input object and indexed, so 10,000 flights that differ only in
their seed hold one parameter vector and one table (16 bytes per flight for seed and step
count, plus the summaries). Histories are off by default; with
``histories=k`` each flight keeps every k-th controller tick (rows x 74 floats per flight).

Example:
    >>> from l1track.engine.batch import BatchSpec, simulate_batch
    >>> from l1track.trajectories.library import Hover
    >>> res = simulate_batch(BatchSpec(trajectories=Hover(), seeds=[0, 1], duration_s=3.0))
    >>> len(res), res.n_completed
    (2, 2)
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np

from l1track.control.config import ControllerConfig
from l1track.dynamics.disturbances import Disturbances
from l1track.engine import kernel as kn
from l1track.engine.options import CrashCriteria, Links, Noise
from l1track.engine.results import FlightResult, FlightStatus
from l1track.engine.simulate import PreparedFlight, prepare_flight, result_from_summary
from l1track.trajectories.library import Trajectory
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = [
    "MAX_HISTORY_BYTES",
    "BatchResult",
    "BatchSpec",
    "StackedFlights",
    "max_threads",
    "simulate_batch",
    "stack_flights",
]


@dataclass(frozen=True, kw_only=True)
class BatchSpec:
    """N flights described by broadcasting: one value, or one per flight, per field.

    ``seeds`` fixes N. ``trajectories``, ``vehicles`` and ``controllers`` are one object or a
    sequence of N; the other options are shared. Flights that share the same (trajectory,
    vehicle, controller) objects are packed once and differ only in their seed, so a spec of
    10 trajectories x 1,000 seeds packs 10 flights.

    Attributes:
        trajectories: one trajectory or N of them.
        seeds: N noise seeds, each in [0, 2^32).
        vehicles: None (default vehicle), one Vehicle or N.
        controllers: None (default controller), one ControllerConfig or N.
        duration_s: simulated time per flight [s].
        noise, disturbances, crash, links: shared options (see
            :class:`~l1track.engine.simulate.FlightSpec`).
        settle_s: RMSE window start after the steady start [s].
    """

    trajectories: Trajectory | Sequence[Trajectory]
    seeds: Sequence[int] | np.ndarray
    vehicles: Vehicle | Sequence[Vehicle] | None = None
    controllers: ControllerConfig | Sequence[ControllerConfig] | None = None
    duration_s: float = 20.0
    noise: Noise | None = None
    disturbances: Disturbances | None = None
    crash: CrashCriteria | None = None
    links: Links | None = None
    settle_s: float = 2.0

    def flights(self) -> list[PreparedFlight]:
        """The N prepared flights (packing each distinct combination once)."""
        seeds = [int(s) for s in np.asarray(self.seeds).ravel()]
        n = len(seeds)
        if n == 0:
            raise ConfigError(FieldProblem("seeds", list(self.seeds), "must not be empty"))
        trajs = _broadcast("trajectories", self.trajectories, n)
        vehs = _broadcast("vehicles", self.vehicles, n)
        ctrls = _broadcast("controllers", self.controllers, n)
        cache: dict[tuple[int, int, int], PreparedFlight] = {}
        out = []
        for i in range(n):
            key = (id(trajs[i]), id(vehs[i]), id(ctrls[i]))
            base = cache.get(key)
            if base is None:
                base = prepare_flight(
                    trajs[i],
                    vehicle=vehs[i],
                    controller=ctrls[i],
                    duration_s=self.duration_s,
                    noise=self.noise,
                    disturbances=self.disturbances,
                    crash=self.crash,
                    links=self.links,
                    seed=seeds[i],
                    settle_s=self.settle_s,
                )
                cache[key] = base
            out.append(base if base.seed == seeds[i] else with_seed(base, seeds[i]))
        return out


def _broadcast(name: str, value: object, n: int) -> list:
    if value is None or not isinstance(value, Sequence):
        return [value] * n
    if len(value) == 1:
        return [value[0]] * n
    if len(value) != n:
        raise ConfigError(
            FieldProblem(name, f"{len(value)} items", f"must be one item or {n} (one per seed)")
        )
    return list(value)


def with_seed(flight: PreparedFlight, seed: int) -> PreparedFlight:
    """The same prepared flight with another noise seed (arrays are shared, not copied)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32:
        raise ConfigError(FieldProblem("seed", seed, "must be an integer in [0, 2^32)"))
    return dataclasses.replace(flight, seed=int(seed))


@dataclass(frozen=True)
class StackedFlights:
    """The kernel inputs of N flights (see :func:`l1track.engine.kernel.run_batch`).

    Parameter sets, tables and schedules are stored once per distinct input object and
    indexed by ``param_idx``, ``table_idx`` and ``sched_idx``; seeds and step counts are per
    flight.
    """

    P: np.ndarray
    tp: np.ndarray
    x0: np.ndarray
    cs0: np.ndarray
    param_idx: np.ndarray
    tables: np.ndarray
    table_idx: np.ndarray
    sched_t: np.ndarray
    sched_v: np.ndarray
    sched_idx: np.ndarray
    seeds: np.ndarray
    n_steps: np.ndarray

    @property
    def nbytes(self) -> int:
        """Total size of the stacked arrays [bytes]."""
        return sum(getattr(self, f.name).nbytes for f in dataclasses.fields(self))


def _unique(keys: Sequence[object]) -> tuple[list[int], np.ndarray]:
    """Positions of the first item of each distinct key (by identity), and each item's index."""
    index: dict[tuple[int, ...], int] = {}
    first: list[int] = []
    idx = np.empty(len(keys), dtype=np.int64)
    for i, k in enumerate(keys):
        key = tuple(id(a) for a in k) if isinstance(k, tuple) else (id(k),)
        j = index.get(key)
        if j is None:
            j = len(first)
            index[key] = j
            first.append(i)
        idx[i] = j
    return first, idx


def _pad_rows(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` with its last row repeated up to ``rows`` rows (zeros if it has none)."""
    if a.shape[0] == rows:
        return a
    out = np.zeros((rows, *a.shape[1:]))
    out[: a.shape[0]] = a
    if a.shape[0] > 0:
        out[a.shape[0] :] = a[-1]
    return out


def stack_flights(flights: Sequence[PreparedFlight]) -> StackedFlights:
    """Stack prepared flights into the batch kernel's arrays.

    Inputs shared by identity (as :func:`with_seed` and :class:`BatchSpec` share them) are
    stored once. Tables and schedules are padded to the longest one by repeating the last
    row (the kernel holds both beyond their ends, so padding changes nothing).
    """
    psets, param_idx = _unique([(f.P, f.tp, f.x0, f.cs0) for f in flights])
    tsets, table_idx = _unique([f.table for f in flights])
    ssets, sched_idx = _unique([(f.sched_t, f.sched_v) for f in flights])
    rows = max(flights[i].table.shape[0] for i in tsets)
    k = max(flights[i].sched_t.shape[0] for i in ssets)
    return StackedFlights(
        P=np.stack([flights[i].P for i in psets]),
        tp=np.stack([flights[i].tp for i in psets]),
        x0=np.stack([flights[i].x0 for i in psets]),
        cs0=np.stack([flights[i].cs0 for i in psets]),
        param_idx=param_idx,
        tables=np.stack([_pad_rows(flights[i].table, rows) for i in tsets]),
        table_idx=table_idx,
        sched_t=np.stack([_pad_rows(flights[i].sched_t, k) for i in ssets]),
        sched_v=np.stack([_pad_rows(flights[i].sched_v, k) for i in ssets]),
        sched_idx=sched_idx,
        seeds=np.array([f.seed for f in flights], dtype=np.int64),
        n_steps=np.array([f.n_steps for f in flights], dtype=np.int64),
    )


@dataclass(frozen=True)
class BatchResult:
    """Outcome of a batch: one :class:`FlightResult` per flight, in input order.

    Attributes:
        results: per-flight results; ``wall_s`` of each is the batch wall time divided by N
            (the kernel does not time flights individually); histories are empty unless
            requested.
        summaries: the kernel's raw summary rows (N, kernel.M_SIZE).
        wall_s: wall time of the parallel kernel call [s].
        threads: numba threads used.
    """

    results: tuple[FlightResult, ...] = field(repr=False)
    summaries: np.ndarray = field(repr=False)
    wall_s: float
    threads: int

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, i: int) -> FlightResult:
        return self.results[i]

    def __iter__(self) -> Iterator[FlightResult]:
        return iter(self.results)

    @property
    def steps(self) -> int:
        """Physics steps simulated, all flights."""
        return int(self.summaries[:, kn.M_STEPS].sum())

    @property
    def steps_per_second(self) -> float:
        """Physics steps per wall second, all flights and threads together."""
        return self.steps / self.wall_s if self.wall_s > 0 else float("nan")

    @property
    def status(self) -> tuple[FlightStatus, ...]:
        """Each flight's status."""
        return tuple(r.status for r in self.results)

    @property
    def n_completed(self) -> int:
        """Flights that completed."""
        return sum(r.status is FlightStatus.COMPLETED for r in self.results)

    @property
    def rmse_m(self) -> np.ndarray:
        """Each flight's RMSE (31) [m] (NaN where the window was not reached)."""
        return np.array([r.rmse_m for r in self.results])

    @property
    def saturation_fraction(self) -> np.ndarray:
        """Each flight's fraction of rate-loop updates with a rotor limit active."""
        return np.array([r.saturation_fraction for r in self.results])


MAX_HISTORY_BYTES = 2**31
"""Largest history buffer :func:`simulate_batch` allocates (2 GiB); beyond it, ConfigError."""


def max_threads() -> int:
    """Threads numba can use in this process (``NUMBA_NUM_THREADS``, default: all cores)."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


def simulate_batch(
    flights: Sequence[PreparedFlight] | BatchSpec,
    *,
    threads: int | None = None,
    histories: bool | int = False,
) -> BatchResult:
    """Fly N flights in parallel threads; results as N separate ``simulate`` calls would give.

    Args:
        flights: prepared flights (:func:`l1track.engine.simulate.prepare_flight`,
            :func:`with_seed`) or a :class:`BatchSpec`.
        threads: numba threads (default: numba's default, all cores); restored afterwards.
        histories: False: none; True: every controller tick; k >= 1: every k-th tick.

    Returns:
        A :class:`BatchResult`. Bad inputs raise ConfigError; diverging flights do not raise.
    """
    if isinstance(flights, BatchSpec):
        flights = flights.flights()
    flights = list(flights)
    if not flights:
        raise ConfigError(FieldProblem("flights", "[]", "must contain at least one flight"))
    for i, f in enumerate(flights):
        if not isinstance(f, PreparedFlight):
            raise ConfigError(
                FieldProblem(f"flights[{i}]", type(f).__name__, "must be a PreparedFlight")
            )
    if histories is False:
        log_every = 1
        rows = 0
    else:
        log_every = 1 if histories is True else histories
        if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 1:
            raise ConfigError(
                FieldProblem("histories", histories, "must be False, True or an integer >= 1")
            )
        rows = max((f.n_ctrl + log_every - 1) // log_every for f in flights)
        need = len(flights) * rows * kn.L_SIZE * 8
        if need > MAX_HISTORY_BYTES:
            raise ConfigError(
                FieldProblem(
                    "histories",
                    histories,
                    f"would need {need / 2**30:.1f} GiB for {len(flights)} flights (limit "
                    f"{MAX_HISTORY_BYTES / 2**30:.0f} GiB): keep every k-th tick "
                    "(histories=k) or fly fewer flights per batch",
                )
            )
    limit = max_threads()
    n_threads = limit if threads is None else threads
    if (
        isinstance(n_threads, bool)
        or not isinstance(n_threads, int)
        or not (1 <= n_threads <= limit)
    ):
        raise ConfigError(FieldProblem("threads", threads, f"must be an integer in [1, {limit}]"))
    st = stack_flights(flights)
    n = len(flights)
    logs = np.zeros((n, rows, kn.L_SIZE))
    summaries = np.zeros((n, kn.M_SIZE))
    previous = numba.get_num_threads()
    numba.set_num_threads(n_threads)
    try:
        t0 = time.perf_counter()
        kn.run_batch(
            st.P,
            st.tp,
            st.x0,
            st.cs0,
            st.param_idx,
            st.tables,
            st.table_idx,
            st.sched_t,
            st.sched_v,
            st.sched_idx,
            st.seeds,
            st.n_steps,
            logs,
            log_every,
            summaries,
        )
        wall = time.perf_counter() - t0
    finally:
        numba.set_num_threads(previous)
    per_flight = wall / n
    results = tuple(
        result_from_summary(f, summaries[i], logs[i], per_flight) for i, f in enumerate(flights)
    )
    return BatchResult(results=results, summaries=summaries, wall_s=wall, threads=n_threads)
