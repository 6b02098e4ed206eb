"""Figures of the H-infinity tuning: |S| and |Q| of a result against their bounds.

The numbers come from :meth:`l1track.analysis.hinf_result.TuningResult.loop_magnitudes`; this
module only draws them (the analysis layer does not import matplotlib).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from l1track.analysis.hinf_result import TuningResult
from l1track.analysis.hinf_types import GainReading

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["bode_figure"]


def bode_figure(
    result: TuningResult,
    *,
    w_min_rad_s: float = 1e-3,
    w_max_rad_s: float = 1e3,
    n_points: int = 800,
) -> Figure:
    """|S| and |Q| of a result against their bounds 1/|W_S| and 1/|W_Q| (log-log).

    Args:
        result: a tuning or evaluation result.
        w_min_rad_s, w_max_rad_s: frequency range [rad/s].
        n_points: number of frequencies.

    Returns:
        A matplotlib Figure with two axes (S on the left, Q on the right). It is created with
        ``matplotlib.figure.Figure`` (no pyplot state; saving uses the Agg renderer).

    Example:
        >>> from l1track.analysis.hinf_tuning import PUBLISHED_GAINS, evaluate_gains
        >>> from l1track.analysis.lowfit import first_order_lag
        >>> r = evaluate_gains(PUBLISHED_GAINS, mass_kg=1.0, attitude_model=first_order_lag(0.1),
        ...                    cross_check=False)
        >>> len(bode_figure(r, n_points=50).axes)
        2
    """
    from matplotlib.figure import Figure

    m = result.loop_magnitudes(np.geomspace(w_min_rad_s, w_max_rad_s, n_points))
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    units_q = "N/m" if result.reading is GainReading.SI else "(m g)/m"
    panels = (
        ("S: p_d -> e_p", m.sensitivity, m.sensitivity_bound, result.gamma_S, "|S| [-]"),
        ("Q: p_d -> u", m.control, m.control_bound, result.gamma_Q, f"|Q| [{units_q}]"),
    )
    for ax, (title, loop, bound, gamma, ylabel) in zip(fig.subplots(1, 2), panels, strict=True):
        ax.loglog(m.frequency_rad_s, loop, label="closed loop")
        ax.loglog(m.frequency_rad_s, bound, "k--", label="1/|W| (bound)")
        ax.set_title(f"{title}   gamma = {gamma:.3g}")
        ax.set_xlabel("frequency [rad/s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right")
    return fig
