"""Sweep specs: a TOML spec (or its parsed dict) validated and expanded into flights.

A spec is a base configuration (the tables of an ``l1track`` config file plus a
``trajectory`` table) and overrides: a ``[grid]`` of dotted keys with lists of values (their
Cartesian product, last key fastest) and optional ``[[cases]]`` (each case is combined with
every grid point). :func:`sweep_from_dict` checks every flight of the expansion before any
flies and raises one ConfigError listing every problem, each named by where it came from in
the spec (``base``, ``grid`` or ``cases[i]``). The result, a :class:`SweepSpec`, is cut into
chunks (:class:`SweepChunk`) that :func:`l1track.experiments.sweep.run_sweep` flies. Layout and
semantics: ``docs/sweeps.md``.

The base configuration is validated by the caller's ``build_config`` (normally
:func:`l1track.io.config.config_from_dict`; ``io`` sits above ``experiments`` in the layering,
so it is passed in rather than imported).

Example:
    >>> from l1track.io.config import config_from_dict
    >>> spec = sweep_from_dict(
    ...     {
    ...         "base": {"flight": {"duration_s": 3.0}, "trajectory": {"type": "hover"}},
    ...         "grid": {
    ...             "controller": {"kind": ["baseline", "adaptive"]},
    ...             "flight": {"seed": [0, 1]},
    ...         },
    ...     },
    ...     build_config=config_from_dict,
    ... )
    >>> len(spec.flights), spec.param_keys, [len(c.flights) for c in spec.chunks(3)]
    (4, ('controller.kind', 'flight.seed'), [3, 1])
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from l1track.engine.simulate import FlightSpec, prepare_flight
from l1track.trajectories.library import Circle, Eight, Hover, Trajectory
from l1track.validation import ConfigError, FieldProblem, read_table_file

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "ConfigBuilder",
    "SweepChunk",
    "SweepFlight",
    "SweepSpec",
    "load_sweep",
    "sweep_from_dict",
]

DEFAULT_CHUNK_SIZE = 64
DEFAULT_MAX_FLIGHTS = 100_000
"""Largest expansion :func:`sweep_from_dict` builds unless told otherwise (``max_flights``)."""
SECTIONS = ("vehicle", "controller", "noise", "crash", "flight", "trajectory")
TRAJECTORIES: dict[str, type] = {"circle": Circle, "eight": Eight, "hover": Hover}

ConfigBuilder = Callable[[dict[str, Any]], Any]
"""Plain configuration tables -> an object with vehicle, controller, noise, crash, flight."""


@dataclass(frozen=True, kw_only=True)
class SweepFlight(FlightSpec):
    """One flight of a sweep: its place, its overrides (``params``) and the validated inputs."""

    index: int
    params: dict[str, Any]


@dataclass(frozen=True)
class SweepChunk:
    """Flights ``[start, start + len(flights))`` of a sweep, flown as one batch."""

    index: int
    flights: tuple[SweepFlight, ...]
    threads: int | None = None


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """An expanded sweep.

    Attributes:
        data: the spec as parsed (plain data; hashed, written to the manifest).
        flights: every flight, in spec order (cases, then grid, last grid key fastest).
        param_keys: the dotted keys the sweep varies (the table's parameter columns).
        chunk_size: flights per chunk.
        source: the file it came from ('' if built from a dict).
    """

    data: dict[str, Any] = field(repr=False)
    flights: tuple[SweepFlight, ...] = field(repr=False)
    param_keys: tuple[str, ...]
    chunk_size: int
    source: str = ""

    @property
    def spec_hash(self) -> str:
        """SHA-256 of the canonical JSON of the spec, without its chunk size."""
        d = copy.deepcopy(self.data)
        d.get("sweep", {}).pop("chunk_size", None)
        text = json.dumps(d, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def chunks(self, chunk_size: int | None = None) -> list[SweepChunk]:
        """The flights cut into chunks of ``chunk_size`` (default: the spec's)."""
        n = self.chunk_size if chunk_size is None else chunk_size
        return [
            SweepChunk(i, self.flights[s : s + n])
            for i, s in enumerate(range(0, len(self.flights), n))
        ]


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _set(data: dict[str, Any], key: str, value: Any) -> None:
    *head, last = key.split(".")
    for part in head:
        nxt = data.get(part)
        if not isinstance(nxt, dict):
            nxt = data[part] = {}
        data = nxt
    data[last] = value


def _get(data: dict[str, Any], key: str) -> Any:
    for part in key.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def _trajectory(table: Any) -> Trajectory:
    if not isinstance(table, dict):
        raise ConfigError(FieldProblem("trajectory", table, "must be a table"))
    kw = dict(table)
    kind = kw.pop("type", "circle")
    cls = TRAJECTORIES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ConfigError(
            FieldProblem("trajectory.type", kind, f"must be one of {[*TRAJECTORIES]}")
        )
    allowed = [f.name for f in dataclasses.fields(cls) if f.init]
    for k, v in kw.items():
        if k not in allowed:
            raise ConfigError(
                FieldProblem(f"trajectory.{k}", v, "unknown key; allowed: " + ", ".join(allowed))
            )
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in kw.items()}
    if cls is not Hover and "omega_rad_s" not in kw:
        kw["omega_rad_s"] = 1.0
    obj: Trajectory = cls(**kw)
    return obj


def _origin(field_name: str, origins: dict[str, str]) -> str:
    """Where a problem's dotted field came from in the spec: grid, cases[i] or base."""
    if field_name in ("duration_s", "settle_s", "seed"):  # prepare_flight's names
        field_name = f"flight.{field_name}"
    for key, where in origins.items():
        if field_name == key or field_name.startswith(key + "."):
            return f"{where}.{field_name}"
    return f"base.{field_name}"


def sweep_from_dict(
    data: dict[str, Any],
    *,
    build_config: ConfigBuilder,
    source: str = "",
    max_flights: int | None = None,
) -> SweepSpec:
    """Validate and expand a parsed sweep spec; one ConfigError lists every problem.

    Args:
        data: the spec tables: ``sweep`` (``chunk_size``, ``name``), ``base``, ``grid``,
            ``cases``.
        build_config: validates one flight's configuration tables (vehicle, controller,
            noise, crash, flight), e.g. :func:`l1track.io.config.config_from_dict`.
        source: file name to put in front of every problem.
        max_flights: refuse, before expanding, a spec of more flights than this (default
            :data:`DEFAULT_MAX_FLIGHTS`); the count is (cases) x (product of grid lengths).
    """
    problems: dict[str, FieldProblem] = {}

    def bad(name: str, value: Any, allowed: str) -> None:
        name = f"{source}: {name}" if source else name
        problems.setdefault(f"{name}={value!r}", FieldProblem(name, value, allowed))

    for k, v in data.items():
        if k not in ("sweep", "base", "grid", "cases"):
            bad(k, v, "unknown key; allowed: sweep, base, grid, cases")
    head = data.get("sweep", {})
    chunk_size = DEFAULT_CHUNK_SIZE
    if not isinstance(head, dict):
        bad("sweep", head, "must be a table")
        head = {}
    for k, v in head.items():
        if k == "chunk_size":
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                bad("sweep.chunk_size", v, "must be an integer >= 1")
            else:
                chunk_size = v
        elif k == "name":
            if not isinstance(v, str):
                bad("sweep.name", v, "must be a string")
        else:
            bad(f"sweep.{k}", v, "unknown key; allowed: chunk_size, name")
    base = data.get("base", {})
    if not isinstance(base, dict):
        bad("base", base, "must be a table")
        base = {}
    grid_t = data.get("grid", {})
    if not isinstance(grid_t, dict):
        bad("grid", grid_t, "must be a table")
        grid_t = {}
    grid = _flatten(grid_t)
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            bad(f"grid.{k}", v, "must be a non-empty array of values")
    cases_t = data.get("cases", [{}])
    if not isinstance(cases_t, list) or not all(isinstance(c, dict) for c in cases_t):
        bad("cases", cases_t, "must be an array of tables ([[cases]])")
        cases_t = [{}]
    cases = [_flatten(c) for c in cases_t] or [{}]
    where = [(f"base.{k}", k, v) for k, v in base.items()]
    where += [(f"grid.{k}", k, v) for k, v in grid.items()]
    where += [(f"cases[{i}].{k}", k, v) for i, c in enumerate(cases) for k, v in c.items()]
    for name, key, value in where:
        if key.split(".")[0] not in SECTIONS:
            bad(name, value, "unknown section; allowed: " + ", ".join(SECTIONS))
    if problems:
        raise ConfigError(list(problems.values()))
    n_flights = len(cases) * math.prod(len(v) for v in grid.values())
    limit = DEFAULT_MAX_FLIGHTS if max_flights is None else max_flights
    if n_flights > limit:
        shape = " x ".join([str(len(cases)), *(str(len(v)) for v in grid.values())])
        raise ConfigError(
            FieldProblem(
                f"{source}: grid" if source else "grid",
                n_flights,
                f"{shape} = {n_flights:.3g} flights exceed the limit of {limit} "
                "(pass --max-flights N, or max_flights=, to allow more)",
            )
        )

    keys: list[str] = []
    for c in cases:
        keys += [k for k in c if k not in keys]
    keys += [k for k in grid if k not in keys]
    flights: list[SweepFlight] = []
    shared: dict[str, tuple[Any, ...]] = {}
    axes = [[(k, v) for v in vals] for k, vals in grid.items()]
    for ci, case in enumerate(cases):
        for point in itertools.product(*axes):
            over = {**case, **dict(point)}
            origins = {k: (f"cases[{ci}]" if k in case else "grid") for k in over}
            for k in over:
                if k in grid:
                    origins[k] = "grid"
            merged = copy.deepcopy(base)
            for k, v in over.items():
                _set(merged, k, v)
            traj_table = merged.pop("trajectory", {})
            try:
                cfg = build_config(merged)
                group = json.dumps(
                    {k: v for k, v in over.items() if k != "flight.seed"},
                    sort_keys=True,
                    default=str,
                )
                objs = shared.get(group)
                if objs is None:
                    traj = _trajectory(traj_table)
                    objs = (traj, cfg.vehicle, cfg.controller, cfg.noise, cfg.crash)
                    prepare_flight(  # refuse a bad combination before any chunk flies
                        traj,
                        vehicle=cfg.vehicle,
                        controller=cfg.controller,
                        duration_s=cfg.flight.duration_s,
                        noise=cfg.noise,
                        crash=cfg.crash,
                        settle_s=cfg.flight.settle_s,
                    )
                    shared[group] = objs
            except ConfigError as err:
                for p in err.problems:
                    bad(_origin(p.field, origins), p.value, p.allowed)
                continue
            flights.append(
                SweepFlight(
                    index=len(flights),
                    params={k: _get({**merged, "trajectory": traj_table}, k) for k in keys},
                    trajectory=objs[0],
                    vehicle=objs[1],
                    controller=objs[2],
                    noise=objs[3],
                    crash=objs[4],
                    duration_s=float(cfg.flight.duration_s),
                    settle_s=float(cfg.flight.settle_s),
                    seed=int(cfg.flight.seed),
                )
            )
    if problems:
        raise ConfigError(list(problems.values()))
    return SweepSpec(
        data=copy.deepcopy(data),
        flights=tuple(flights),
        param_keys=tuple(keys),
        chunk_size=chunk_size,
        source=source,
    )


def load_sweep(
    path: str | Path, *, build_config: ConfigBuilder, max_flights: int | None = None
) -> SweepSpec:
    """Read, validate and expand a TOML sweep spec (see :func:`sweep_from_dict`)."""
    p = Path(path)
    data = read_table_file(p, field=str(p), value="SPEC.toml")
    return sweep_from_dict(data, build_config=build_config, source=str(p), max_flights=max_flights)
