"""Flat float64 vectors declared once as named fields with widths.

The compiled kernels read parameters, states and logs from flat vectors. Each vector is
declared here once as a :class:`Layout` of ``(name, width)`` fields; offsets, pack/unpack, log
column names and :meth:`Layout.describe` are generated from it, so no offset is numbered by
hand and no width is written twice. Kernel modules bind the offsets they read to module-level
integers (``C_KP, C_KP_END = CONTROLLER.span("K_P")``), which numba compiles as constants.

Example:
    >>> import numpy as np
    >>> lay = Layout("demo", [("mass_kg", 1), ("inertia_kg_m2", 3)])
    >>> lay.size, lay.span("inertia_kg_m2")
    (4, (1, 4))
    >>> v = lay.pack({"mass_kg": 2.0, "inertia_kg_m2": [1.0, 2.0, 3.0]})
    >>> print(lay.describe(v))
    demo[0] mass_kg = 2
    demo[1:4] inertia_kg_m2 = [1, 2, 3]
    >>> lay.column_names()[:2]
    ['mass_kg', 'inertia_kg_m2[0]']
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Field", "Layout"]


@dataclass(frozen=True)
class Field:
    """One named field: ``vector[start : start + width]``."""

    name: str
    start: int
    width: int

    @property
    def stop(self) -> int:
        """One past the last index of the field."""
        return self.start + self.width


class Layout:
    """A flat vector as consecutive named fields (no gaps, no overlaps by construction).

    Args:
        name: what the vector is (used in :meth:`describe` and errors).
        fields: ``(name, width)`` pairs in storage order; widths >= 1, names unique.
    """

    def __init__(self, name: str, fields: Sequence[tuple[str, int]]) -> None:
        self.name = name
        out: dict[str, Field] = {}
        start = 0
        for fname, width in fields:
            if fname in out:
                raise ValueError(f"layout {name}: field {fname!r} declared twice")
            if not isinstance(width, int) or width < 1:
                raise ValueError(f"layout {name}: field {fname!r} width {width!r} must be >= 1")
            out[fname] = Field(fname, start, width)
            start += width
        self._fields = out
        self.size = start

    @property
    def fields(self) -> tuple[Field, ...]:
        """The fields in storage order."""
        return tuple(self._fields.values())

    def field(self, name: str) -> Field:
        """The field called ``name`` (KeyError naming the layout if there is none)."""
        try:
            return self._fields[name]
        except KeyError:
            raise KeyError(f"layout {self.name} has no field {name!r}") from None

    def at(self, name: str) -> int:
        """First index of field ``name``."""
        return self.field(name).start

    def span(self, name: str) -> tuple[int, int]:
        """(start, stop) of field ``name``: ``vector[start:stop]`` is the field."""
        f = self.field(name)
        return f.start, f.stop

    def width(self, name: str) -> int:
        """Number of entries of field ``name``."""
        return self.field(name).width

    def pack(self, values: Mapping[str, ArrayLike]) -> np.ndarray:
        """A new vector with the given fields filled (others 0); sizes are checked."""
        vec = np.zeros(self.size)
        for name, value in values.items():
            f = self.field(name)
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size != f.width:
                raise ValueError(
                    f"layout {self.name}: field {name!r} takes {f.width} values, got {arr.size}"
                )
            vec[f.start : f.stop] = arr
        return vec

    def unpack(self, vec: np.ndarray) -> dict[str, float | np.ndarray]:
        """Field name -> value (a float for width 1, a copy of the slice otherwise)."""
        vec = np.asarray(vec)
        if vec.shape[-1] != self.size:
            raise ValueError(f"layout {self.name}: vector of {vec.shape[-1]}, not {self.size}")
        out: dict[str, float | np.ndarray] = {}
        for f in self.fields:
            part = vec[..., f.start : f.stop]
            out[f.name] = float(part[0]) if (f.width == 1 and vec.ndim == 1) else part.copy()
        return out

    def column_names(self) -> list[str]:
        """One name per entry: ``name`` for width 1, ``name[i]`` otherwise."""
        names: list[str] = []
        for f in self.fields:
            if f.width == 1:
                names.append(f.name)
            else:
                names.extend(f"{f.name}[{i}]" for i in range(f.width))
        return names

    def describe(self, vec: np.ndarray) -> str:
        """One line per field with its index range and value, for debugging."""
        vec = np.asarray(vec, dtype=float)
        if vec.shape != (self.size,):
            raise ValueError(f"layout {self.name}: vector of shape {vec.shape}, not {self.size}")
        lines = []
        for f in self.fields:
            part = vec[f.start : f.stop]
            if f.width == 1:
                lines.append(f"{self.name}[{f.start}] {f.name} = {part[0]:.6g}")
            else:
                vals = ", ".join(f"{x:.6g}" for x in part)
                lines.append(f"{self.name}[{f.start}:{f.stop}] {f.name} = [{vals}]")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {len(self._fields)} fields, size {self.size})"
