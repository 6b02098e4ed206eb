"""TOML configuration files -> validated parameter dataclasses.

Every unknown or misspelled key, wrong type and out-of-range value in a file is reported in
one :class:`~l1track.validation.ConfigError`, each problem naming its dotted key, the value
and what is allowed.

Example:
    >>> from l1track.io.config import config_from_dict
    >>> cfg = config_from_dict({"vehicle": {"mass_kg": 1.2}, "controller": {"kind": "adaptive"}})
    >>> cfg.vehicle.mass_kg, cfg.controller.kind.value
    (1.2, 'adaptive')
    >>> try:
    ...     config_from_dict({"vehicle": {"mas_kg": 1.0}})
    ... except Exception as err:
    ...     print(str(err)[:60])
    vehicle.mas_kg = 1.0: unknown key; allowed: name, mass_kg, i
"""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from l1track.control.config import ControllerConfig
from l1track.engine.options import CrashCriteria, Noise
from l1track.validation import (
    Collector,
    ConfigError,
    FieldProblem,
    check_in_range,
    read_table_file,
)
from l1track.vehicle.params import Vehicle

__all__ = ["FlightSettings", "RunConfig", "build", "config_from_dict", "load_config"]


@dataclass(frozen=True, kw_only=True)
class FlightSettings:
    """Flight length, RMSE settle time and noise seed."""

    duration_s: float = 20.0
    settle_s: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "flight.duration_s", self.duration_s, 0.0, 1.0e5, lo_open=True)
        c.run(check_in_range, "flight.settle_s", self.settle_s, 0.0, 1.0e5)
        if not 0 <= self.seed < 2**32:
            c.add("flight.seed", self.seed, "must be an integer in [0, 2^32)")
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """A whole configuration file."""

    vehicle: Vehicle = field(default_factory=Vehicle)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    noise: Noise = field(default_factory=Noise)
    crash: CrashCriteria = field(default_factory=CrashCriteria)
    flight: FlightSettings = field(default_factory=FlightSettings)


def _convert(tp: Any, value: Any, key: str, c: Collector) -> Any:
    """Convert a TOML value to the annotated field type, recording problems."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, dict):
            c.add(key, value, "must be a table")
            return None
        return build(tp, value, key, c)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            c.add(key, value, f"must be one of {[m.value for m in tp]}")
            return None
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if isinstance(value, list) and len(args) > 1:
            # e.g. ``float | tuple[float, ...]``: an array goes to the tuple member
            args = [a for a in args if typing.get_origin(a) is tuple] or args
        return _convert(args[0], value, key, c) if args else value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            if isinstance(value, int | float) and not isinstance(value, bool):
                return value  # a scalar broadcast by the dataclass's own check
            c.add(key, value, "must be a number or an array of numbers")
            return None
        return tuple(value)
    if tp is bool:
        if not isinstance(value, bool):
            c.add(key, value, "must be true or false")
            return None
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            c.add(key, value, "must be an integer")
            return None
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            c.add(key, value, "must be a number")
            return None
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            c.add(key, value, "must be a string")
            return None
        return value
    return value


def build(cls: type, data: dict[str, Any], prefix: str, c: Collector) -> Any:
    """Build dataclass ``cls`` from ``data``; problems go to ``c`` (None if any)."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")}
    kwargs: dict[str, Any] = {}
    before = len(c.problems)
    for key, value in data.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in fields:
            c.add(full, value, "unknown key; allowed: " + ", ".join(fields))
            continue
        conv = _convert(hints[key], value, full, c)
        if conv is not None:
            kwargs[key] = conv
    failed = len(c.problems) > before
    try:
        # built even when a nested table failed (it then takes its default), so that the
        # problems of this level are reported in the same error
        obj = cls(**kwargs)
    except ConfigError as err:
        last = prefix.rsplit(".", 1)[-1] + "."
        for p in err.problems:
            name = p.field
            if prefix and not name.startswith(prefix + "."):
                name = prefix + "." + (name[len(last) :] if name.startswith(last) else name)
            c.problems.append(FieldProblem(name, p.value, p.allowed))
        return None
    return None if failed else obj


def config_from_dict(data: dict[str, Any], *, source: str = "") -> RunConfig:
    """Validate a parsed configuration; raise one ConfigError listing every problem."""
    c = Collector()
    cfg = build(RunConfig, data, "", c)
    if c.problems:
        if source:
            c.problems = [
                FieldProblem(f"{source}: {p.field}", p.value, p.allowed) for p in c.problems
            ]
        c.raise_if_any()
    assert cfg is not None  # internal invariant: no problems means built
    return typing.cast(RunConfig, cfg)


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a TOML configuration file."""
    data = read_table_file(path, field="--config")
    return config_from_dict(data, source=str(Path(path)))
