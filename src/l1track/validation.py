"""Validation helpers shared by every parameter dataclass.

A bad value is refused with :class:`ConfigError`, whose message names the field, the value
and what is allowed. Several problems are collected and reported together.

Example:
    >>> from l1track.validation import ConfigError, check_positive
    >>> try:
    ...     check_positive("vehicle.mass_kg", -1.0)
    ... except ConfigError as err:
    ...     print(err)
    vehicle.mass_kg = -1.0: must be a finite number > 0
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "ConfigError",
    "FieldProblem",
    "check_finite",
    "check_in_range",
    "check_positive",
    "check_vector",
    "read_table_file",
]


class FieldProblem(ValueError):
    """One bad field: its dotted name, its value and what is allowed."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class ConfigError(ValueError):
    """A configuration was refused; ``problems`` lists every bad field."""

    def __init__(self, problems: Sequence[FieldProblem] | FieldProblem | str) -> None:
        if isinstance(problems, str):
            problems = [FieldProblem("config", None, problems)]
        elif isinstance(problems, FieldProblem):
            problems = [problems]
        self.problems: tuple[FieldProblem, ...] = tuple(problems)
        super().__init__("; ".join(str(p) for p in self.problems))

    def __str__(self) -> str:
        return "; ".join(str(p) for p in self.problems)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_finite(field: str, value: Any) -> float:
    """Return ``value`` as float or raise naming the field."""
    if not _is_number(value) or not math.isfinite(float(value)):
        raise ConfigError(FieldProblem(field, value, "must be a finite number"))
    return float(value)


def check_positive(field: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (or >= 0 with ``allow_zero``)."""
    ok = _is_number(value) and math.isfinite(float(value))
    if ok:
        ok = float(value) >= 0.0 if allow_zero else float(value) > 0.0
    if not ok:
        rel = ">= 0" if allow_zero else "> 0"
        raise ConfigError(FieldProblem(field, value, f"must be a finite number {rel}"))
    return float(value)


def check_in_range(
    field: str, value: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> float:
    """Return ``value`` if it lies in the interval; the message states the interval."""
    ok = _is_number(value) and math.isfinite(float(value))
    if ok:
        v = float(value)
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise ConfigError(FieldProblem(field, value, f"must be in {left}{lo:g}, {hi:g}{right}"))
    return float(value)


def check_vector(
    field: str,
    value: Any,
    length: int,
    *,
    positive: bool = False,
    nonnegative: bool = False,
) -> tuple[float, ...]:
    """Return a tuple of ``length`` finite floats (a scalar is broadcast)."""
    if _is_number(value):
        value = [value] * length
    if not isinstance(value, Iterable) or isinstance(value, str | bytes):
        raise ConfigError(FieldProblem(field, value, f"must be {length} finite numbers"))
    items = list(value)
    if len(items) != length or not all(_is_number(v) and math.isfinite(float(v)) for v in items):
        raise ConfigError(FieldProblem(field, value, f"must be {length} finite numbers"))
    out = tuple(float(v) for v in items)
    if positive and not all(v > 0.0 for v in out):
        raise ConfigError(FieldProblem(field, value, f"must be {length} finite numbers > 0"))
    if nonnegative and not all(v >= 0.0 for v in out):
        raise ConfigError(FieldProblem(field, value, f"must be {length} finite numbers >= 0"))
    return out


class Collector:
    """Collects :class:`FieldProblem` from several checks and raises them together."""

    def __init__(self) -> None:
        self.problems: list[FieldProblem] = []

    def run(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        """Call a check; record its problems instead of raising."""
        try:
            return fn(*args, **kwargs)
        except ConfigError as err:
            self.problems.extend(err.problems)
            return None

    def add(self, field: str, value: Any, allowed: str) -> None:
        """Record a problem found by custom logic."""
        self.problems.append(FieldProblem(field, value, allowed))

    def raise_if_any(self) -> None:
        """Raise one :class:`ConfigError` listing everything recorded."""
        if self.problems:
            raise ConfigError(self.problems)


def read_table_file(
    path: str | Path, *, field: str, value: Any = None, missing: str = "file not found"
) -> dict[str, Any]:
    """Parse a TOML (or ``.json``) file into a dict; refuse a missing or malformed one.

    Args:
        path: the file.
        field, value: what a missing-file error names (``value`` defaults to the path).
        missing: what a missing-file error says is allowed.

    Raises:
        ConfigError: naming ``field`` (missing), or the file (malformed, binary).
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(FieldProblem(field, str(p), "is a folder; must be a file"))
    if not p.is_file():
        raise ConfigError(FieldProblem(field, str(p) if value is None else value, missing))
    try:
        text = p.read_text()
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except UnicodeDecodeError:
        raise ConfigError(FieldProblem(str(p), "binary file", "must be UTF-8 TOML")) from None
    except ValueError as err:  # tomllib.TOMLDecodeError and json.JSONDecodeError
        raise ConfigError(FieldProblem(str(p), "malformed", str(err))) from None
    except (OSError, RecursionError) as err:  # unreadable, or JSON nested beyond the stack
        raise ConfigError(FieldProblem(str(p), "unreadable", str(err)[:200])) from None
    if not isinstance(data, dict):
        raise ConfigError(FieldProblem(str(p), type(data).__name__, "must hold a table"))
    return data
