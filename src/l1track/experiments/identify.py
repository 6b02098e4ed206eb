"""Identification of the Compensative feed-forward coefficients (the paper's Nelder-Mead).

Each cost evaluation is one full flight of the Compensative controller on the identification
trajectory (Circle 1 rad/s by default) with feed-forward f_ff = (c_l + c_q |v_d|) v_d, cost =
the RMSE (31) of that flight; scipy's ``minimize(method="Nelder-Mead")`` does the search.

Non-separability (docs/paper-notes.md §9): on a constant-speed circle only s = c_l + c_q |v_d|
at that one speed is observable. Measured here: along the line s = const the Circle-1 cost
changes by less than 1 % for c_q in [-0.15, 0.15] N s^2/m^2, even with the ramp in the cost
window (the ramp sweeps |v_d| from 0 to Omega r but is short), while the transfer to faster
circles changes completely. A 2-D search would return wherever Nelder-Mead stops on that flat
valley, so this module's decision is: **c_q is fixed at 0 and Nelder-Mead identifies
c_l (= s)**, a well-posed 1-D problem with a reproducible answer. ``quadratic_bound > 0``
searches (s, c_q) jointly (c_q box-bounded), for the comparison in ``docs/reproduction.md``;
``include_ramp`` adds the ramp to the cost window.

Example:
    >>> from l1track.experiments.identify import identify_drag
    >>> res = identify_drag(max_evaluations=6, duration_s=8.0)
    >>> res.evaluations <= 8 and res.quadratic_n_s2_per_m2 == 0.0
    True
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind, DragFeedforward
from l1track.engine.options import Noise
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Circle, Eight
from l1track.vehicle.params import Vehicle

__all__ = ["IdentificationResult", "compensative_config", "identify_drag"]


@dataclass(frozen=True)
class IdentificationResult:
    """Outcome of :func:`identify_drag`.

    Attributes:
        linear_n_s_per_m: c_l [N s/m]. quadratic_n_s2_per_m2: c_q [N s^2/m^2].
        observable_sum_n_s_per_m: c_l + c_q |v_d| at the identification speed [N s/m].
        cost_m: final cost, the RMSE (31) over the identification window [m].
        initial_cost_m: cost with no feed-forward (the Baseline flight) [m].
        evaluations: flights flown; iterations: Nelder-Mead iterations.
        converged: scipy's success flag (xatol/fatol met before the evaluation budget).
        trajectory, omega_rad_s, seed, window_s: what was flown.
        wall_s: wall time [s].
        quadratic_fixed: True when c_q was held at 0 (the default; see the module docs).
    """

    linear_n_s_per_m: float
    quadratic_n_s2_per_m2: float
    observable_sum_n_s_per_m: float
    cost_m: float
    initial_cost_m: float
    evaluations: int
    iterations: int
    converged: bool
    trajectory: str
    omega_rad_s: float
    seed: int
    window_s: tuple[float, float]
    wall_s: float
    quadratic_fixed: bool = True

    @property
    def feedforward(self) -> DragFeedforward:
        """The identified coefficients as the controller's feed-forward block."""
        return DragFeedforward(
            linear_n_s_per_m=self.linear_n_s_per_m,
            quadratic_n_s2_per_m2=self.quadratic_n_s2_per_m2,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "linear_n_s_per_m": self.linear_n_s_per_m,
            "quadratic_n_s2_per_m2": self.quadratic_n_s2_per_m2,
            "observable_sum_n_s_per_m": self.observable_sum_n_s_per_m,
            "cost_m": self.cost_m,
            "initial_cost_m": self.initial_cost_m,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "converged": self.converged,
            "trajectory": self.trajectory,
            "omega_rad_s": self.omega_rad_s,
            "seed": self.seed,
            "window_s": list(self.window_s),
            "wall_s": self.wall_s,
            "quadratic_fixed": self.quadratic_fixed,
        }

    def save(self, path: str | Path) -> Path:
        """Write ``path`` as JSON (``.json``) or as a TOML ``[feedforward]`` table (``.toml``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".toml":
            d = self.to_dict()
            lines = [
                "# Compensative feed-forward identified by `l1track identify` (Nelder-Mead)",
                "[feedforward]",
                f"linear_n_s_per_m = {self.linear_n_s_per_m!r}",
                f"quadratic_n_s2_per_m2 = {self.quadratic_n_s2_per_m2!r}",
                "",
                "[identification]",
            ]
            for k, v in d.items():
                if k in ("linear_n_s_per_m", "quadratic_n_s2_per_m2"):
                    continue
                if isinstance(v, bool):
                    lines.append(f"{k} = {'true' if v else 'false'}")
                elif isinstance(v, str):
                    lines.append(f'{k} = "{v}"')
                else:
                    lines.append(f"{k} = {json.dumps(v)}")
            path.write_text("\n".join(lines) + "\n")
        else:
            path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path


def compensative_config(
    feedforward: DragFeedforward, base: ControllerConfig | None = None
) -> ControllerConfig:
    """The Compensative controller: ``base`` (default gains) with the given feed-forward."""
    from dataclasses import replace

    base = base if base is not None else ControllerConfig()
    return replace(base, kind=ControllerKind.COMPENSATIVE, feedforward=feedforward)


def identify_drag(
    *,
    trajectory: str = "circle",
    omega_rad_s: float = 1.0,
    vehicle: Vehicle | None = None,
    controller: ControllerConfig | None = None,
    seed: int = 0,
    noise: Noise | None = None,
    duration_s: float = 20.0,
    include_ramp: bool = False,
    quadratic_bound: float = 0.0,
    start: tuple[float, float] = (0.0, 0.0),
    max_evaluations: int = 120,
    xatol: float = 1.0e-3,
    fatol: float = 1.0e-5,
) -> IdentificationResult:
    """Identify (c_l, c_q) of the Compensative feed-forward by Nelder-Mead over full flights.

    Args:
        trajectory: ``"circle"`` or ``"eight"``; omega_rad_s: its Omega [rad/s].
        vehicle: the plant (default vehicle); controller: base gains (default).
        seed: motion-capture noise seed of every evaluation flight (deterministic).
        noise: measurement noise (default :meth:`Noise.mocap`).
        duration_s: flight length [s].
        include_ramp: cost window from the end of the hover (True) or from the steady
            start + 2 s as in Table II (False).
        quadratic_bound: |c_q| bound [N s^2/m^2]; 0 (default) fixes c_q = 0 and searches
            c_l alone; > 0 searches (s, c_q) with c_q clipped to the bound.
        start: initial (s, c_q) [N s/m, N s^2/m^2], s = c_l + c_q Omega r.
        max_evaluations: flight budget; xatol, fatol: Nelder-Mead tolerances.

    Returns:
        An :class:`IdentificationResult`.
    """
    from scipy.optimize import minimize

    if trajectory not in ("circle", "eight"):
        raise ValueError(f"trajectory must be 'circle' or 'eight', got {trajectory!r}")
    traj = (
        Circle(omega_rad_s=omega_rad_s)
        if trajectory == "circle"
        else Eight(omega_rad_s=omega_rad_s)
    )
    noise = noise if noise is not None else Noise.mocap()
    speed = omega_rad_s * traj.radius_m
    if include_ramp:
        window = (traj.hover_s, duration_s)
    else:
        window = (traj.steady_start_s + 2.0, duration_s)
    n_eval = 0

    joint = quadratic_bound > 0.0

    def coeffs(z: np.ndarray) -> tuple[float, float]:
        cq = float(np.clip(z[1], -quadratic_bound, quadratic_bound)) if joint else 0.0
        cl = float(np.clip(z[0] - cq * speed, -10.0, 10.0))
        return cl, cq

    def flight_cost(cl: float, cq: float) -> float:
        ff = DragFeedforward(linear_n_s_per_m=cl, quadratic_n_s2_per_m2=cq)
        r = simulate(
            traj,
            vehicle=vehicle,
            controller=compensative_config(ff, controller),
            duration_s=duration_s,
            noise=noise,
            seed=seed,
            log=False,
            rmse_window_s=window,
        )
        return 10.0 if r.crashed or not np.isfinite(r.rmse_m) else r.rmse_m

    def cost(z: np.ndarray) -> float:
        nonlocal n_eval
        n_eval += 1
        return flight_cost(*coeffs(z))

    t0 = time.perf_counter()
    initial = flight_cost(0.0, 0.0)
    x0 = np.asarray(start, dtype=float)
    if joint:
        simplex = x0 + np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.05]])
    else:
        x0 = x0[:1]
        simplex = x0 + np.array([[0.0], [0.1]])
    res = minimize(
        cost,
        x0,
        method="Nelder-Mead",
        options={
            "maxfev": max_evaluations,
            "xatol": xatol,
            "fatol": fatol,
            "initial_simplex": simplex,
        },
    )
    cl, cq = coeffs(res.x)
    return IdentificationResult(
        linear_n_s_per_m=cl,
        quadratic_n_s2_per_m2=cq,
        observable_sum_n_s_per_m=cl + cq * speed,
        cost_m=float(res.fun),
        initial_cost_m=initial,
        evaluations=n_eval + 1,
        iterations=int(res.nit),
        converged=bool(res.success),
        trajectory=trajectory,
        omega_rad_s=float(omega_rad_s),
        seed=int(seed),
        window_s=window,
        wall_s=time.perf_counter() - t0,
        quadratic_fixed=not joint,
    )
