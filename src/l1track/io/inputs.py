"""Input files and output paths of the command line, checked before anything runs.

Every reader here refuses a bad file with :class:`~l1track.validation.ConfigError` naming the
file, the field, the value and what is allowed (never a ``TypeError`` from deep inside), and the
output checks look at a path without creating it, so a refused command leaves nothing behind.

Example:
    >>> import json, pathlib, tempfile
    >>> from l1track.io.inputs import gains_from_table
    >>> gains_from_table({"K_P": 0.5, "K_I": [0.1, 0.1, 0.2], "K_D": 0.2, "units": "si"}).K_P
    (0.5, 0.5, 0.5)
    >>> try:
    ...     gains_from_table({"K_P": "abc", "K_I": 0.1, "K_D": 0.2, "units": "si"}, source="g.toml")
    ... except Exception as err:
    ...     print(err)
    g.toml: K_P = 'abc': must be a number or 3 finite numbers >= 0
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

from l1track.control.config import BaselineGains, DragFeedforward, GainUnits
from l1track.validation import ConfigError, FieldProblem, read_table_file

__all__ = [
    "DEFAULT_MAX_FLIGHTS",
    "check_flight_budget",
    "check_out_dir",
    "check_out_file",
    "feedforward_from_table",
    "gains_from_table",
    "load_feedforward_file",
    "load_gains_file",
]

DEFAULT_MAX_FLIGHTS = 100_000
"""Largest number of flights a command starts without ``--max-flights``: about 6 min of 20 s
flights at the 282 flights/s measured on 2 cores in ``docs/sweeps.md``, and a spec expansion
that fits in memory (a few hundred bytes per flight)."""

_GAIN_KEYS = ("K_P", "K_I", "K_D")
_GAIN_EXTRA = ("gamma_S", "gamma_Q", "stable", "reading", "mass_kg")  # written by `tune`


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


def gains_from_table(data: Any, *, source: str = "--gains") -> BaselineGains:
    """Baseline PID gains from a parsed ``--gains`` table (``K_P``, ``K_I``, ``K_D``, ``units``).

    Each gain is a number (the same on the three axes) or three numbers. ``units`` is required:
    ``weight_normalised`` or ``si`` (``docs/decisions.md`` D1); a file without it is refused,
    since reading weight-normalised gains as SI (or the reverse) changes them by m g.
    A ``[gains]`` table inside the file is read if present.

    Raises:
        ConfigError: naming ``source``, the key, the value and what is allowed.
    """
    if isinstance(data, dict) and "gains" in data:
        data = data["gains"]
    if not isinstance(data, dict):
        raise ConfigError(FieldProblem(f"{source}: gains", data, "must be a table"))
    problems: list[FieldProblem] = []
    allowed = [*_GAIN_KEYS, "units"]
    extra = sorted(set(data) - set(allowed) - set(_GAIN_EXTRA))
    if extra:
        problems.append(FieldProblem(source, extra, f"unknown keys; allowed: {allowed}"))
    kw: dict[str, Any] = {}
    for k in _GAIN_KEYS:
        if k not in data:
            problems.append(FieldProblem(f"{source}: {k}", None, "missing"))
            continue
        v = data[k]
        ok = _is_number(v) or (
            isinstance(v, list | tuple) and len(v) == 3 and all(_is_number(x) for x in v)
        )
        if ok and all(float(x) >= 0.0 for x in (v if isinstance(v, list | tuple) else [v])):
            kw[k] = tuple(float(x) for x in v) if isinstance(v, list | tuple) else float(v)
        else:
            problems.append(
                FieldProblem(f"{source}: {k}", v, "must be a number or 3 finite numbers >= 0")
            )
    units = data.get("units")
    names = [u.value for u in GainUnits]
    if "units" not in data:
        problems.append(
            FieldProblem(
                f"{source}: units",
                None,
                f"missing; must be one of {names} (how the gains are read, docs/decisions.md D1)",
            )
        )
    elif not isinstance(units, str) or units not in names:
        problems.append(FieldProblem(f"{source}: units", units, f"must be one of {names}"))
    else:
        kw["units"] = GainUnits(units)
    if problems:
        raise ConfigError(problems)
    return BaselineGains(**kw)


def load_gains_file(path: str) -> BaselineGains:
    """Read a ``--gains`` TOML/JSON file (see :func:`gains_from_table`)."""
    data = read_table_file(
        path, field="--gains", value=path, missing="file not found (or use 'tuned')"
    )
    return gains_from_table(data, source=f"--gains {path}")


def feedforward_from_table(data: Any, *, source: str = "--feedforward") -> DragFeedforward:
    """The Compensative feed-forward from a parsed file (a ``[feedforward]`` table or the top
    level, as ``l1track identify`` writes it): ``linear_n_s_per_m`` and optionally
    ``quadratic_n_s2_per_m2`` (0), numbers in [-10, 10].

    Raises:
        ConfigError: naming ``source``, the key, the value and what is allowed.
    """
    if isinstance(data, dict) and "feedforward" in data:
        data = data["feedforward"]
    if not isinstance(data, dict):
        raise ConfigError(FieldProblem(f"{source}: feedforward", data, "must be a table"))
    if "linear_n_s_per_m" not in data:
        raise ConfigError(
            FieldProblem(f"{source}: linear_n_s_per_m", None, "missing (a number in [-10, 10])")
        )
    kw = {"linear_n_s_per_m": data["linear_n_s_per_m"]}
    kw["quadratic_n_s2_per_m2"] = data.get("quadratic_n_s2_per_m2", 0.0)
    try:
        return DragFeedforward(**kw)
    except ConfigError as err:
        raise ConfigError(
            [
                FieldProblem(f"{source}: {p.field.split('.')[-1]}", p.value, p.allowed)
                for p in err.problems
            ]
        ) from None


def load_feedforward_file(path: str) -> DragFeedforward:
    """Read a ``--feedforward`` TOML/JSON file (see :func:`feedforward_from_table`)."""
    data = read_table_file(
        path, field="--feedforward", value=path, missing="file not found (or 'identified')"
    )
    return feedforward_from_table(data, source=f"--feedforward {path}")


def check_out_dir(path: str | Path, *, flag: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; create nothing.

    Raises:
        ConfigError: it is a file, or its nearest existing parent is not a writable folder.
    """
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise ConfigError(FieldProblem(flag, str(p), "is a file; must be a folder"))
        if not _can_write_in(p):
            raise ConfigError(FieldProblem(flag, str(p), "folder is not writable"))
        return p
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not _can_write_in(parent):
        raise ConfigError(
            FieldProblem(flag, str(p), f"cannot be created ({parent} is not a writable folder)")
        )
    return p


def _can_write_in(folder: Path) -> bool:
    """A file can be created in ``folder`` (tried: permission bits do not tell for root, or
    for read-only and virtual file systems); the probe file is removed at once."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def check_out_file(path: str | Path, *, flag: str = "--out") -> Path:
    """Check that file ``path`` can be written (not a folder; its folder creatable)."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(FieldProblem(flag, str(p), "is a folder; must be a file name"))
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(FieldProblem(flag, str(p), "file is not writable"))
    check_out_dir(p.parent if str(p.parent) else ".", flag=flag)
    return p


def check_flight_budget(n_flights: int, limit: int | None, *, what: str) -> None:
    """Refuse a job of more than ``limit`` flights (default :data:`DEFAULT_MAX_FLIGHTS`).

    Raises:
        ConfigError: naming ``what``, the number of flights and the limit; the message says
            how to go past it (``--max-flights N``).
    """
    lim = DEFAULT_MAX_FLIGHTS if limit is None else limit
    if n_flights > lim:
        raise ConfigError(
            FieldProblem(
                what,
                n_flights,
                f"{n_flights:.3g} flights exceed the limit of {lim} "
                "(pass --max-flights N to allow more)",
            )
        )
