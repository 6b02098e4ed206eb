"""Figures of ``l1track robustness``: one PNG per scenario that carries figure data.

Example:
    >>> import numpy as np
    >>> from l1track.experiments.robustness import Figure
    >>> from l1track.plotting.robustness import scenario_figure
    >>> from l1track.plotting.figures import close
    >>> fig = scenario_figure(Figure(title="t", xlabel="x", ylabel="y",
    ...                              series={"a": (np.arange(3.0), np.ones(3))}))
    >>> len(fig.axes)
    1
    >>> close(fig)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from l1track.experiments.robustness import Figure, RobustnessRun
from l1track.plotting.figures import COLORS, _plt, close

__all__ = ["scenario_figure", "write_figures"]


def scenario_figure(data: Figure) -> Any:
    """A matplotlib Figure of one scenario's figure data (lines or grouped bars)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 3.6), constrained_layout=True)
    names = list(data.series)
    for i, name in enumerate(names):
        x, y = data.series[name]
        y = np.where(np.isfinite(y), y, np.nan)  # a crashed flight's inf is drawn as a gap
        color = COLORS.get(name.split(" ")[0])
        if data.bars:
            width = 0.8 / max(len(names), 1)
            pos = np.arange(len(x)) + (i - (len(names) - 1) / 2) * width
            ax.bar(pos, y, width=width, label=name, color=color)
            ax.set_xticks(np.arange(len(x)), [f"{v:g}" for v in x])
        else:
            ax.plot(x, y, label=name, color=color, lw=1.0)
    if data.hline is not None:
        ax.axhline(data.hline, color="k", ls="--", lw=0.8, label="gate")
    if data.log_y:
        ax.set_yscale("log")
    ax.set_title(data.title, fontsize=10)
    ax.set_xlabel(data.xlabel)
    ax.set_ylabel(data.ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def write_figures(run: RobustnessRun, folder: str | Path) -> dict[int, str]:
    """Write ``scenario-NN.png`` for every scenario with figure data.

    Returns:
        scenario number -> file name (relative to ``folder``).
    """
    out = Path(folder)
    names: dict[int, str] = {}
    for r in run.results:
        if r.figure is None:
            continue
        name = f"scenario-{int(r.scenario):02d}.png"
        fig = scenario_figure(r.figure)
        fig.savefig(out / name, dpi=110)
        close(fig)
        names[int(r.scenario)] = name
    return names
