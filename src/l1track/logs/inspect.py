"""What a log holds, as a named summary and as text (``l1track log inspect``).

Example:
    >>> import numpy as np
    >>> from l1track.logs.flightlog import FlightLog, LogFormat, Series
    >>> t = np.linspace(0.0, 2.0, 21)
    >>> log = FlightLog(source="demo.csv", format=LogFormat.ETH_CSV, duration_s=2.0,
    ...                 velocity_w=Series(t_s=t, values=np.zeros((21, 3))))
    >>> print(inspect_log(log).format().splitlines()[0])
    demo.csv (eth_csv): 2.0 s
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from l1track.logs.flightlog import FlightLog
from l1track.logs.phases import FlightPhases, Support, flight_phases, supported

__all__ = ["LogSummary", "inspect_log"]


@dataclass(frozen=True, kw_only=True)
class LogSummary:
    """Duration, topics, phases and supported identifications of one log."""

    log: FlightLog
    phases: FlightPhases
    support: tuple[Support, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "source": self.log.source,
            "format": self.log.format.value,
            "duration_s": self.log.duration_s,
            "topics": [
                {"name": t.name, "instance": t.instance, "samples": t.samples, "rate_hz": t.rate_hz}
                for t in self.log.topics
            ],
            "quantities": self.log.present(),
            "armed": [list(a) for a in self.phases.armed],
            "airborne": [list(a) for a in self.phases.airborne],
            "airborne_s": self.phases.airborne_s,
            "modes": [{"t_s": t, "mode": m} for t, m in self.phases.modes],
            "supports": {
                s.capability.value: {"supported": s.supported, "reason": s.reason}
                for s in self.support
            },
        }

    def format(self, *, all_topics: bool = False) -> str:
        """Human-readable summary; ``all_topics`` lists every topic (else the first 25)."""
        lg, ph = self.log, self.phases
        lines = [f"{lg.source} ({lg.format.value}): {lg.duration_s:.1f} s"]
        topics = lg.topics if all_topics else lg.topics[:25]
        lines.append(f"topics ({len(lg.topics)}):")
        for t in topics:
            label = t.name + (f"[{t.instance}]" if t.instance else "")
            lines.append(f"  {label:<36} {t.samples:7d} samples {t.rate_hz:8.1f} Hz")
        if len(topics) < len(lg.topics):
            lines.append(f"  ... {len(lg.topics) - len(topics)} more (--all-topics)")
        lines.append("quantities: " + ", ".join(lg.present()))
        span = lambda ivs: ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in ivs) or "none"  # noqa: E731
        lines.append(f"armed: {span(ph.armed)}")
        lines.append(f"airborne: {span(ph.airborne)} ({ph.airborne_s:.1f} s)")
        if ph.modes:
            lines.append("modes: " + ", ".join(f"{m} from {t:.1f} s" for t, m in ph.modes))
        lines.append("identification:")
        for s in self.support:
            word = "yes" if s.supported else "no "
            lines.append(f"  {s.capability.value:<9} {word} {s.reason}")
        return "\n".join(lines)


def inspect_log(log: FlightLog) -> LogSummary:
    """Summarise ``log`` (phases and supported identifications)."""
    phases = flight_phases(log)
    return LogSummary(log=log, phases=phases, support=tuple(supported(log, phases)))
