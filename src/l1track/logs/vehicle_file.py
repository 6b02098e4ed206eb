"""An identified vehicle as a TOML file that ``fly --config``, ``tune`` and ``check`` read.

The file holds one ``[vehicle]`` table (with ``[vehicle.rotors]`` and ``[vehicle.aero]``) in the
format of ``io/config.py``; comment lines above it say where each number came from.

Example:
    >>> import tomllib
    >>> from l1track.vehicle.params import default_vehicle
    >>> text = vehicle_toml(default_vehicle(), comments=["made by hand"])
    >>> tomllib.loads(text)["vehicle"]["mass_kg"]
    1.0
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from l1track.vehicle.params import Vehicle

__all__ = ["vehicle_toml"]


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        f = float(v)
        if not math.isfinite(f):
            raise ValueError(f"vehicle value {v!r} is not finite")
        return repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _table(obj: Any, name: str, out: list[str]) -> None:
    out.append(f"[{name}]")
    nested = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            nested.append((f.name, v))
        else:
            out.append(f"{f.name} = {_value(v)}")
    for sub, v in nested:
        out.append("")
        _table(v, f"{name}.{sub}", out)


def vehicle_toml(vehicle: Vehicle, *, comments: list[str] | None = None) -> str:
    """TOML text of ``vehicle`` (every field), ``comments`` as ``#`` lines on top."""
    lines = [f"# {c}" if c else "#" for c in (comments or [])]
    if lines:
        lines.append("")
    _table(vehicle, "vehicle", lines)
    return "\n".join(lines) + "\n"
