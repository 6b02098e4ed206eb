"""Named results of an identification from a log: estimates, refusals, fit quality.

Example:
    >>> e = Estimate(name="a_x_per_kg", value=0.36, std=0.002, unit="1/s")
    >>> e.text()
    'a_x_per_kg = 0.36 +- 0.006 1/s (3 sigma)'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Estimate", "Refusal"]


@dataclass(frozen=True, kw_only=True)
class Estimate:
    """One identified parameter with its standard error."""

    name: str
    value: float
    std: float
    unit: str

    def text(self) -> str:
        """``name = value +- 3 std unit (3 sigma)``."""
        return f"{self.name} = {self.value:.4g} +- {3.0 * self.std:.2g} {self.unit} (3 sigma)"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name, "value": self.value, "std": self.std, "unit": self.unit}


@dataclass(frozen=True, kw_only=True)
class Refusal:
    """A parameter the log cannot identify, why, and what the vehicle file uses instead."""

    name: str
    reason: str
    kept: str = ""

    def text(self) -> str:
        """One line."""
        return f"{self.name}: not identified: {self.reason}" + (
            f" (kept {self.kept})" if self.kept else ""
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name, "reason": self.reason, "kept": self.kept}
