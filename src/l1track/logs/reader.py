"""Open any supported flight log: PX4 ULog (by its magic bytes) or the ETH-style CSV.

Example:
    >>> from l1track.logs.reader import load_log
    >>> try:
    ...     load_log("missing.ulg")
    ... except Exception as err:
    ...     print(err)
    missing.ulg = 'missing': file not found
"""

from __future__ import annotations

from pathlib import Path

from l1track.logs.flightlog import FlightLog
from l1track.validation import ConfigError, FieldProblem

__all__ = ["load_log"]


def load_log(path: str | Path) -> FlightLog:
    """Read ``path`` as a ULog (starts with the ULog magic) or else as an ETH-style CSV.

    Raises:
        ConfigError: missing, unreadable, truncated or of neither format.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(FieldProblem(str(p), "missing", "file not found"))
    with open(p, "rb") as fh:
        head = fh.read(16)
    if head.startswith(b"ULog") or p.suffix.lower() == ".ulg":
        from l1track.logs.ulog import read_ulog

        return read_ulog(p)
    if p.suffix.lower() == ".csv":
        from l1track.logs.ethcsv import read_eth_csv

        return read_eth_csv(p)
    raise ConfigError(
        FieldProblem(str(p), p.suffix or "no suffix", "must be a PX4 ULog (.ulg) or a .csv log")
    )
