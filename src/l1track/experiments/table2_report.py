"""The text outputs of the Table II reproduction: table2.md, table2.csv, table2.json, report.md.

:func:`l1track.experiments.table2.reproduce` flies and aggregates; this module formats what it
measured (a :class:`~l1track.experiments.table2_results.Table2Result`) as Markdown and CSV and
writes the files. It imports the result types from ``table2_results``, never ``table2`` (which
imports this module), so the two do not form an import cycle.
``l1track.plotting.figures.write_reproduction`` adds the figures and calls :func:`write_outputs`
with their file names, so the report shows them.

Example:
    >>> import tempfile
    >>> from pathlib import Path
    >>> from l1track.experiments.table2 import reproduce
    >>> res = reproduce(repeats=1, rows=[("circle", 1.0)], progress=False, extras=False,
    ...                 figures=False)
    >>> table_markdown(res).splitlines()[2].split(" | ")[:2]
    ['| Circle', '1']
    >>> with tempfile.TemporaryDirectory() as out:
    ...     res = write_outputs(res, Path(out))
    ...     sorted(p.name for p in Path(out).iterdir())
    ['report.md', 'table2.csv', 'table2.json', 'table2.md']
"""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from l1track.experiments.table2_results import (
    ADAPTATION_GAIN,
    COLUMNS,
    LABELS,
    PAPER,
    WN_ADAPTATION_GAIN,
    Cell,
    Table2Result,
)

__all__ = ["report_markdown", "table_markdown", "write_csv", "write_outputs"]


def _fmt(cell: Cell | None) -> str:
    if cell is None:
        return "-"
    return "x" if cell.crashed else f"{cell.rmse_m:.3f}"


def _fmt_paper(v: float | None) -> str:
    return "x" if v is None else f"{v:.3f}"


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{v:+.0f} %"


def table_markdown(res: Table2Result) -> str:
    """Table II, simulated next to the paper, with % improvement over Baseline."""
    head = (
        "| trajectory | Ω [rad/s] | Baseline sim | paper | Compensative sim | paper | "
        "Adaptive sim | paper | Adaptive + ω_p sim | Adaptive Γ=20 (w.-n.) sim | "
        "Comp. vs Base sim / paper | Adapt. vs Base sim / paper |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in res.rows:
        p = PAPER[(r.trajectory, r.omega)]
        pb, pc, pa = p["baseline"], p["compensative"], p["adaptive"]

        def ppct(x: float | None, b: float | None = pb) -> str:
            return "-" if x is None or b is None else f"{100 * (1 - x / b):+.0f} %"

        lines.append(
            f"| {r.trajectory.capitalize()} | {r.omega:g} | {_fmt(r.cells['baseline'])} | "
            f"{_fmt_paper(pb)} | {_fmt(r.cells.get('compensative'))} | {_fmt_paper(pc)} | "
            f"{_fmt(r.cells['adaptive'])} | {_fmt_paper(pa)} | "
            f"{_fmt(r.cells.get('adaptive_wp'))} | {_fmt(r.cells.get('adaptive_wn20'))} | "
            f"{_pct(r.improvement_pct('compensative'))} / {ppct(pc)} | "
            f"{_pct(r.improvement_pct('adaptive'))} / {ppct(pa)} |"
        )
    return "\n".join(lines)


def _saturation_markdown(res: Table2Result) -> str:
    lines = [
        "| trajectory | Ω | " + " | ".join(LABELS[c] for c in COLUMNS) + " |",
        "|" + "---|" * (2 + len(COLUMNS)),
    ]
    for r in res.rows:
        vals = " | ".join(
            f"{100 * r.cells[c].saturation_fraction:.0f} %" if c in r.cells else "-"
            for c in COLUMNS
        )
        lines.append(f"| {r.trajectory} | {r.omega:g} | {vals} |")
    return "\n".join(lines)


def write_csv(res: Table2Result, path: Path) -> Path:
    """table2.csv: one line per row, simulated and paper values side by side."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        hdr = ["trajectory", "omega_rad_s"]
        for c in COLUMNS:
            hdr += [f"{c}_rmse_m", f"{c}_crashed", f"{c}_saturation_fraction"]
        hdr += ["paper_baseline_m", "paper_compensative_m", "paper_adaptive_m"]
        w.writerow(hdr)
        for r in res.rows:
            line: list[Any] = [r.trajectory, r.omega]
            for c in COLUMNS:
                cell = r.cells.get(c)
                if cell is None:
                    line += ["", "", ""]
                else:
                    line += [
                        "" if cell.crashed else f"{cell.rmse_m:.5f}",
                        int(cell.crashed),
                        f"{cell.saturation_fraction:.3f}",
                    ]
            p = PAPER[(r.trajectory, r.omega)]
            line += [
                "x" if p[k] is None else p[k] for k in ("baseline", "compensative", "adaptive")
            ]
            w.writerow(line)
    return path


def write_outputs(
    res: Table2Result, out: Path, figure_files: dict[str, str] | None = None
) -> Table2Result:
    """Write table2.md, table2.csv, table2.json and report.md into ``out``.

    ``figure_files`` (name -> PNG file name in ``out``) are shown in the report.
    """
    out.mkdir(parents=True, exist_ok=True)
    res = replace(res, figures=dict(figure_files or {}), out_dir=str(out))
    (out / "table2.md").write_text(table_markdown(res) + "\n")
    write_csv(res, out / "table2.csv")
    (out / "report.md").write_text(report_markdown(res))
    (out / "table2.json").write_text(json.dumps(res.to_dict(), indent=2) + "\n")
    return res


def report_markdown(res: Table2Result) -> str:
    """report.md: the table, the figures and the settings."""
    ident = res.identification
    v = res.vehicle
    sat35 = {k: r.saturation_fraction for k, r in res.flights.get(3.5, {}).items()}
    lines = [
        "# Table II reproduction (simulated)",
        "",
        f"{res.repeats} repeats per cell (motion-capture noise seeds 0..{res.repeats - 1}), "
        "median; x = crash (majority of repeats). RMSE (31) from 2 s after the ramp "
        "(t >= 7 s) to 20 s. Improvement = 1 - RMSE/RMSE_Baseline.",
        "",
        table_markdown(res),
        "",
        "Share of rate-loop steps with a rotor at its limit (median):",
        "",
        _saturation_markdown(res),
        "",
        "## Figures",
        "",
    ]
    captions = {
        "fig1_throttle_circle3.5": "Fig. 1: per-motor throttle at Circle 3.5 rad/s "
        f"(rotor-limit share: {', '.join(f'{k} {100 * s:.0f} %' for k, s in sat35.items())})",
        "fig2_xy_circle3": "Fig. 2: xy path at Circle 3 rad/s",
        "fig3_error_circle3": "Fig. 3: position-error norm at Circle 3 rad/s",
        "speed_envelope": "Speed envelope: Circle RMSE against Omega (x = crash)",
        "thrust_sweep_circle3.5": "Thrust-to-weight sweep at Circle 3.5 rad/s",
    }
    for name, path in res.figures.items():
        lines += [f"![{captions.get(name, name)}]({path})", "", captions.get(name, name), ""]
    lines += [
        "## Settings",
        "",
        f"- Vehicle: {v.name}, m = {v.mass_kg:g} kg, thrust-to-weight "
        f"{v.thrust_to_weight:.2f} (per-rotor speed limit {v.rotors.speed_max_rad_s:.1f} rad/s, "
        f"motor lag {v.rotors.motor_time_constant_s:g} s), rotor drag A = "
        f"{v.aero.rotor_drag_n_s_per_m} N s/m, c_q = {v.aero.quadratic_drag_n_s2_per_m2:g} "
        "N s^2/m^2 (calibrated to the Baseline column, `scripts/calibrate.py`).",
        "- Gains (paper, weight-normalised): K_P = 0.377, K_I = 0.129, K_D = 0.202; "
        "K_R = diag(2.8, 2.8, 17.2), omega_p off (except the '+ ω_p' column); "
        f"L1: ω_f = 10 rad/s, L = 10, Q = I9, Γ_SI = {ADAPTATION_GAIN:g} (the paper's value "
        f"read literally); the earlier default Γ = {WN_ADAPTATION_GAIN:g} weight-normalised "
        "in its own column (docs/decisions.md D3).",
        f"- Compensative: c_l = {ident.linear_n_s_per_m:.4f} N s/m, c_q = "
        f"{ident.quadratic_n_s2_per_m2:.4f} N s^2/m^2, identified by Nelder-Mead on "
        f"{ident.trajectory} {ident.omega_rad_s:g} rad/s in {ident.evaluations} flights "
        f"(cost {ident.cost_m:.4f} m from {ident.initial_cost_m:.4f} m, converged: "
        f"{ident.converged}); cost window {ident.window_s[0]:g}-{ident.window_s[1]:g} s"
        + (
            "; c_q fixed at 0 (only c_l + c_q |v| is observable on one circle)."
            if ident.quadratic_fixed
            else "."
        ),
        "- Noise: motion capture 1 mm position, 2 cm/s velocity (1 sigma), 100 Hz control, "
        "1 kHz physics, 500 Hz rate loop.",
        "- Crash: ground contact, tilt > 80 deg for 0.3 s, or |p - p_d| > 2 m.",
        f"- Wall time: {res.wall_s:.1f} s.",
        "- `l1track check` for each column (delay margin of the attitude-lag loop): "
        + "; ".join(
            f"{LABELS.get(k, k)}: {'PASS' if v['passed'] else 'FAIL ' + ', '.join(v['failed'])}"
            f" ({1000 * v['delay_margin_s']:.0f} ms)"
            for k, v in res.checks.items()
        )
        + ".",
    ]
    if res.gain_scan:
        lines += [
            "",
            "Hover under motion-capture noise against the adaptation gain (limit-cycle onset):",
            "",
            "| Γ | hover RMSE [m] | max tilt [deg] | rotor-limit share |",
            "|---|---|---|---|",
        ]
        for g in res.gain_scan:
            lines.append(
                f"| {g['adaptation_gain']:g} | {g['rmse_m']:.4f} | {g['max_tilt_deg']:.1f} | "
                f"{100 * g['saturation_fraction']:.0f} % |"
            )
    if res.thrust:
        lines += [
            "",
            "Thrust-to-weight sweep, Circle 3.5 rad/s, seeds 0-2, median (RMSE m, x = crash, "
            "rotor-limit share):",
            "",
        ]
        ratios = [t for t, *_ in next(iter(res.thrust.values()))]
        lines.append("| controller | " + " | ".join(f"T/W {t:g}" for t in ratios) + " |")
        lines.append("|" + "---|" * (1 + len(ratios)))
        for k, vals in res.thrust.items():
            cells = ["x" if c else f"{e:.3f} ({100 * s:.0f} %)" for _, e, c, s in vals]
            lines.append(f"| {LABELS[k]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
