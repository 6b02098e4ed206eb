"""The paper's figures from flight results: each function returns a matplotlib Figure.

Uses the Agg backend; pyplot is imported inside the functions (no work at import time).

Example:
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.plotting.figures import close, error_norm_figure
    >>> from l1track.trajectories.library import Circle
    >>> fig = error_norm_figure({"baseline": simulate(Circle(omega_rad_s=1.0), duration_s=8.0)})
    >>> len(fig.axes)
    1
    >>> close(fig)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from l1track.engine.results import FlightResult

__all__ = [
    "close",
    "error_norm_figure",
    "reproduction_figures",
    "speed_envelope_figure",
    "throttle_figure",
    "thrust_sweep_figure",
    "write_reproduction",
    "xy_path_figure",
]

COLORS = {
    "baseline": "tab:blue",
    "compensative": "tab:orange",
    "adaptive": "tab:green",
    "adaptive_wp": "tab:olive",
    "adaptive_wn20": "tab:purple",
}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def close(fig: Any) -> None:
    """Release a figure made here."""
    _plt().close(fig)


def _label(labels: Mapping[str, str] | None, key: str) -> str:
    return labels.get(key, key) if labels else key


def throttle_figure(
    flights: Mapping[str, FlightResult],
    labels: Mapping[str, str] | None = None,
    *,
    omega_rad_s: float = 3.5,
) -> Any:
    """Fig. 1: per-motor throttle [%] against time, one panel per controller, limits drawn."""
    plt = _plt()
    n = len(flights)
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.3 * n + 0.6), sharex=True, squeeze=False)
    for ax, (key, res) in zip(axes[:, 0], flights.items(), strict=True):
        h = res.histories
        thr = h.throttle_pct
        for j in range(thr.shape[1]):
            ax.plot(h.t_s, thr[:, j], lw=0.7, label=f"motor {j + 1}")
        ax.axhline(100.0, color="k", ls="--", lw=0.8)
        ax.axhline(0.0, color="k", ls=":", lw=0.8)
        status = "crashed" if res.crashed else "completed"
        ax.set_title(
            f"{_label(labels, key)}: {status}, rotor at a limit "
            f"{100 * res.saturation_fraction:.0f} % of rate-loop steps",
            fontsize=9,
        )
        ax.set_ylabel("throttle [%]")
        ax.set_ylim(-5, 110)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="lower right", ncol=4, fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 1: per-motor throttle, Circle {omega_rad_s:g} rad/s (100 % = max speed)")
    fig.tight_layout()
    return fig


def xy_path_figure(
    flights: Mapping[str, FlightResult],
    labels: Mapping[str, str] | None = None,
    *,
    omega_rad_s: float = 3.0,
    t_from_s: float | None = None,
) -> Any:
    """Fig. 2: xy path of each controller and the reference (from the RMSE window start)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ref_done = False
    for key, res in flights.items():
        h = res.histories
        t0 = res.window_s[0] if t_from_s is None else t_from_s
        sel = h.t_s >= t0
        if not ref_done:
            pr = h.position_ref_w[sel]
            ax.plot(pr[:, 0], pr[:, 1], "k--", lw=1.5, label="reference")
            ref_done = True
        p = h.position_w[sel]
        ax.plot(
            p[:, 0],
            p[:, 1],
            lw=1.0,
            color=COLORS.get(key),
            label=f"{_label(labels, key)} (RMSE {res.rmse_m:.3f} m)",
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"Fig. 2: xy path, Circle {omega_rad_s:g} rad/s")
    fig.tight_layout()
    return fig


def error_norm_figure(
    flights: Mapping[str, FlightResult],
    labels: Mapping[str, str] | None = None,
    *,
    omega_rad_s: float | None = None,
) -> Any:
    """Fig. 3: |p - p_d| [m] against time for each controller; RMSE window shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.0, 3.8))
    window = None
    for key, res in flights.items():
        h = res.histories
        ax.plot(h.t_s, h.error_norm_m, lw=0.9, color=COLORS.get(key), label=_label(labels, key))
        window = res.window_s
    if window is not None:
        ax.axvspan(window[0], window[1], color="0.9", zorder=0, label="RMSE window")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error |p - p_d| [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    title = "Fig. 3: position-error norm"
    if omega_rad_s is not None:
        title += f", Circle {omega_rad_s:g} rad/s"
    ax.set_title(title)
    fig.tight_layout()
    return fig


def _curve_figure(
    data: Mapping[str, Sequence[tuple[float, float, bool, float]]],
    labels: Mapping[str, str] | None,
    *,
    xlabel: str,
    title: str,
) -> Any:
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(8.0, 6.0), sharex=True, gridspec_kw={"height_ratios": [2, 1]}
    )
    top = 0.0
    for key, vals in data.items():
        x = np.array([v[0] for v in vals])
        e = np.array([v[1] for v in vals])
        crashed = np.array([v[2] for v in vals])
        sat = np.array([v[3] for v in vals])
        color = COLORS.get(key)
        ok = ~crashed & np.isfinite(e)
        ax.plot(x[ok], e[ok], "o-", ms=3.5, lw=1.2, color=color, label=_label(labels, key))
        if crashed.any():
            # y is placed by the caller (bottom of the log axis); one row per controller
            ax.plot(
                x[crashed],
                np.full(crashed.sum(), float(len(ax.lines))),
                "x",
                ms=8,
                mew=2,
                color=color,
            )
        ax2.plot(x[~crashed], 100 * sat[~crashed], "o-", ms=3, lw=1.0, color=color)
        if ok.any():
            top = max(top, float(np.nanmax(e[ok])))
    ax.set_ylabel("RMSE (31) [m]")
    ax.set_yscale("log")
    if top > 0:
        ax.set_ylim(top=2.0 * top)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title + "  (x on the axis = crash)")
    ax2.set_ylabel("rotor at limit [%]\n(completed flights)")
    ax2.set_xlabel(xlabel)
    ax2.set_ylim(-3, 103)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def speed_envelope_figure(
    envelope: Mapping[str, Sequence[tuple[float, float, bool, float]]],
    labels: Mapping[str, str] | None = None,
) -> Any:
    """RMSE against Circle Omega for each controller, crashes marked; saturation below."""
    fig = _curve_figure(
        envelope, labels, xlabel="Circle Ω [rad/s] (radius 1 m)", title="Speed envelope"
    )
    ax = fig.axes[0]
    xmin = min(v[0][0] for v in envelope.values())
    ax.set_ylim(bottom=1e-3)
    for a in fig.axes:
        a.set_xlim(left=xmin - 0.1)
    _place_crash_marks(ax, 1.2e-3)
    return fig


def _place_crash_marks(ax: Any, y0: float) -> None:
    """Put each controller's crash marks on its own row just above the log axis bottom."""
    k = 0
    for line in ax.lines:
        if line.get_marker() == "x":
            y = y0 * 1.35**k
            line.set_ydata(np.full_like(np.asarray(line.get_ydata(), dtype=float), y))
            k += 1


def thrust_sweep_figure(
    sweep: Mapping[str, Sequence[tuple[float, float, bool, float]]],
    labels: Mapping[str, str] | None = None,
    *,
    omega_rad_s: float = 3.5,
) -> Any:
    """RMSE and saturation at one Circle against the thrust-to-weight ratio."""
    fig = _curve_figure(
        sweep,
        labels,
        xlabel="thrust-to-weight ratio [-]",
        title=f"Thrust-to-weight sweep, Circle {omega_rad_s:g} rad/s",
    )
    ax = fig.axes[0]
    ax.set_ylim(bottom=1e-2)
    _place_crash_marks(ax, 1.2e-2)
    return fig


def reproduction_figures(res: Any) -> dict[str, Any]:
    """Figs. 1-3, the speed envelope and the T/W sweep of a Table2Result, by file stem."""
    from l1track.experiments.table2_results import LABELS

    figs: dict[str, Any] = {}
    if 3.5 in res.flights:
        figs["fig1_throttle_circle3.5"] = throttle_figure(res.flights[3.5], LABELS, omega_rad_s=3.5)
    if 3.0 in res.flights:
        figs["fig2_xy_circle3"] = xy_path_figure(res.flights[3.0], LABELS, omega_rad_s=3.0)
        figs["fig3_error_circle3"] = error_norm_figure(res.flights[3.0], LABELS, omega_rad_s=3.0)
    if res.envelope:
        figs["speed_envelope"] = speed_envelope_figure(res.envelope, LABELS)
    if res.thrust:
        figs["thrust_sweep_circle3.5"] = thrust_sweep_figure(res.thrust, LABELS, omega_rad_s=3.5)
    return figs


def write_reproduction(res: Any, out_dir: Any) -> Any:
    """Save the figures of a Table2Result as PNG and write table, CSV, JSON and report.

    Returns the result with ``figures`` (name -> file) and ``out_dir`` set.
    """
    from pathlib import Path

    from l1track.experiments.table2_report import write_outputs

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, fig in reproduction_figures(res).items():
        fig.savefig(out / f"{name}.png", dpi=110)
        files[name] = f"{name}.png"
        close(fig)
    return write_outputs(res, out, files)
