"""The samples an identification uses: one segment of airborne time, on one uniform grid.

``--segment T0:T1`` selects log time [s]; inside it only airborne samples count (phases.py).
Every quantity is brought to a uniform grid at the rate of the slowest input: faster signals
(the accelerometer) are averaged over each grid interval (a box filter, which also removes
their noise), slower ones interpolated. The airborne time is cut into 10 equal blocks; blocks
3, 6 and 9 (30 %) are held out, each contiguous, so that a manoeuvre flown only late in the
log (the ETH flight's sideways legs after 39 s) is in both the training and the held-out data.

Example:
    >>> parse_segment("2.5:10")
    (2.5, 10.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from l1track.logs.flightlog import FlightLog, Series
from l1track.logs.phases import flight_phases
from l1track.validation import ConfigError, FieldProblem

__all__ = ["Grid", "box_mean", "parse_segment", "uniform_grid"]

FloatArray = NDArray[np.float64]
HELD_OUT_BLOCKS = (10, (2, 5, 8))  # blocks of the airborne time; 0-based indices held out


def parse_segment(text: str) -> tuple[float, float]:
    """``"T0:T1"`` [s] -> (T0, T1); either side may be empty (start / end of the log)."""
    parts = text.split(":")
    if len(parts) != 2:
        raise ConfigError(FieldProblem("--segment", text, "must be T0:T1 in seconds"))
    try:
        t0 = float(parts[0]) if parts[0].strip() else -math.inf
        t1 = float(parts[1]) if parts[1].strip() else math.inf
    except ValueError:
        raise ConfigError(FieldProblem("--segment", text, "must be T0:T1 in seconds")) from None
    if not t1 > t0:
        raise ConfigError(FieldProblem("--segment", text, "needs T1 > T0"))
    return t0, t1


def box_mean(series: Series, grid_t: FloatArray) -> FloatArray:
    """Mean of the samples within half a grid step of each grid time (interpolated if none)."""
    t, v = series.t_s, series.values
    dt = float(grid_t[1] - grid_t[0]) if grid_t.size > 1 else 1.0
    lo = np.searchsorted(t, grid_t - 0.5 * dt, side="left")
    hi = np.searchsorted(t, grid_t + 0.5 * dt, side="right")
    v2 = v.reshape(v.shape[0], -1)
    csum = np.vstack([np.zeros((1, v2.shape[1])), np.cumsum(v2, axis=0)])
    cnt = (hi - lo)[:, None]
    mean = (csum[hi] - csum[lo]) / np.maximum(cnt, 1)
    interp = series.at(grid_t).reshape(grid_t.size, -1)
    out = np.where(cnt > 0, mean, interp)
    return out.reshape((grid_t.size, *v.shape[1:]))


@dataclass(frozen=True, kw_only=True, eq=False)
class Grid:
    """A uniform time grid over the airborne part of a segment.

    Attributes:
        t_s: grid times [s], shape (N,), uniform over the segment.
        rate_hz: grid rate [Hz].
        segment_s: the segment used [s, s] (clipped to the log).
        airborne: rows that count, shape (N,).
        train: airborne rows before the held-out split, shape (N,).
        test: airborne rows held out, shape (N,).
        held_out_s: the held-out blocks [s, s].
    """

    t_s: FloatArray
    rate_hz: float
    segment_s: tuple[float, float]
    airborne: NDArray[np.bool_]
    train: NDArray[np.bool_]
    test: NDArray[np.bool_]
    held_out_s: tuple[tuple[float, float], ...]


def uniform_grid(
    log: FlightLog,
    inputs: list[Series],
    segment: tuple[float, float] | None = None,
    *,
    max_rate_hz: float = 100.0,
    field: str = "log",
) -> Grid:
    """A grid at the slowest input's rate (at most ``max_rate_hz``), airborne rows marked.

    Raises:
        ConfigError: fewer than 20 airborne samples in the segment.
    """
    rate = min([s.rate_hz for s in inputs] + [max_rate_hz])
    t_lo = max(float(s.t_s[0]) for s in inputs)
    t_hi = min(float(s.t_s[-1]) for s in inputs)
    if segment is not None:
        t_lo, t_hi = max(t_lo, segment[0]), min(t_hi, segment[1])
    if not (rate > 0.0 and t_hi > t_lo):
        raise ConfigError(FieldProblem(field, f"{t_lo:.2f}:{t_hi:.2f} s", "no common samples"))
    t = np.arange(t_lo, t_hi + 0.5 / rate, 1.0 / rate)
    t = t[t <= t_hi]
    keep = np.zeros(t.size, dtype=bool)
    for a, b in flight_phases(log).airborne:
        keep |= (t >= a) & (t <= b)
    n_air = int(keep.sum())
    if n_air < 20:
        raise ConfigError(
            FieldProblem(
                field,
                f"{n_air} airborne samples in {t_lo:.1f}:{t_hi:.1f} s",
                "needs >= 20 (choose another --segment)",
            )
        )
    ta = t[keep]
    edges = np.linspace(ta[0], ta[-1] + 1e-9, HELD_OUT_BLOCKS[0] + 1)
    spans = tuple((float(edges[b]), float(edges[b + 1])) for b in HELD_OUT_BLOCKS[1])
    test = np.zeros(t.size, dtype=bool)
    for a, b in spans:
        test |= (t >= a) & (t < b)
    test &= keep
    return Grid(
        t_s=t,
        rate_hz=rate,
        segment_s=(t_lo, t_hi),
        airborne=keep,
        train=keep & ~test,
        test=test,
        held_out_s=spans,
    )
