"""Replay a log's reference in simulation: Baseline and Adaptive beside the logged tracking error.

The reference is a quintic spline (:class:`~l1track.trajectories.library.Waypoints`) through the
log's position setpoints (ULog ``trajectory_setpoint``), or, when the log has none (the ETH CSV),
through the flown path itself, decimated to ``waypoint_rate_hz`` over the longest airborne run
of the segment. It is shifted in time to start after ``lead_s`` of hover, and up when needed so
that it stays at least 1 m above the simulated ground plane (the simulation has no ground
effect, so the shift changes nothing else). The logged tracking error is the RMS of
``|p - p_sp|`` over the same run (None when the log holds no setpoint); the simulated ones are
the RMSE (31) of each controller over the replayed part.

Example:
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.logs.simlog import log_from_simulation
    >>> from l1track.trajectories.library import Eight
    >>> log = log_from_simulation(simulate(Eight(omega_rad_s=1.5), duration_s=12.0))
    >>> from l1track.vehicle.params import default_vehicle
    >>> r = replay_log(log, default_vehicle())
    >>> r.reference_from, r.status["adaptive"], r.rmse_m["adaptive"] < r.rmse_m["baseline"]
    ('setpoints', 'completed', True)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind
from l1track.engine.simulate import simulate
from l1track.logs.flightlog import FlightLog
from l1track.logs.phases import flight_phases
from l1track.trajectories.library import Waypoints
from l1track.validation import ConfigError, FieldProblem
from l1track.vehicle.params import Vehicle

__all__ = ["ReplayResult", "replay_log"]

MIN_HEIGHT_M = 1.0


@dataclass(frozen=True, kw_only=True)
class ReplayResult:
    """Logged and simulated tracking on the log's own reference.

    Attributes:
        source: log name; reference_from: ``"setpoints"`` or ``"flown path"``.
        log_window_s: the replayed run in log time [s, s].
        waypoints: number of spline waypoints; z_offset_m: upward shift applied [m].
        logged_rmse_m: RMS |p - p_sp| in the log [m], or None (no setpoints).
        rmse_m: controller name -> simulated RMSE [m]; status: controller -> flight status.
        max_speed_m_s: largest reference speed [m/s].
    """

    source: str
    reference_from: str
    log_window_s: tuple[float, float]
    waypoints: int
    z_offset_m: float
    logged_rmse_m: float | None
    rmse_m: dict[str, float]
    status: dict[str, str]
    max_speed_m_s: float

    def lines(self) -> list[str]:
        """Human-readable summary."""
        a, b = self.log_window_s
        logged = (
            f"{self.logged_rmse_m:.3f} m"
            if self.logged_rmse_m is not None
            else "not logged (no setpoints)"
        )
        out = [
            f"replay of {self.source} {a:.1f}-{b:.1f} s through {self.waypoints} waypoints of the "
            f"{self.reference_from} (up to {self.max_speed_m_s:.1f} m/s, shifted up "
            f"{self.z_offset_m:.2f} m)",
            f"  logged tracking error (RMS |p - p_sp|): {logged}",
        ]
        for name, r in self.rmse_m.items():
            out.append(f"  simulated {name}: RMSE {r:.3f} m ({self.status[name]})")
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = dict(self.__dict__)
        d["log_window_s"] = list(self.log_window_s)
        return d


def replay_log(
    log: FlightLog,
    vehicle: Vehicle,
    *,
    segment: tuple[float, float] | None = None,
    controller: ControllerConfig | None = None,
    waypoint_rate_hz: float = 2.0,
    lead_s: float = 1.0,
    seed: int = 0,
) -> ReplayResult:
    """Fly the log's reference with Baseline and Adaptive on ``vehicle``.

    Raises:
        ConfigError: no position or setpoint, or no airborne run of at least 2 s.
    """
    ctrl = controller if controller is not None else ControllerConfig()
    src = log.position_sp_w if log.position_sp_w is not None else log.position_w
    if src is None:
        raise ConfigError(FieldProblem(log.source, "no position", "replay needs positions"))
    reference_from = "setpoints" if log.position_sp_w is not None else "flown path"
    runs = list(flight_phases(log).airborne)
    if segment is not None:
        runs = [(max(a, segment[0]), min(b, segment[1])) for a, b in runs]
    runs = [(a, b) for a, b in runs if b - a >= 2.0]
    if not runs:
        raise ConfigError(
            FieldProblem(log.source, "no airborne run >= 2 s", "replay needs a flight")
        )
    t0, t1 = max(runs, key=lambda r: r[1] - r[0])
    ok = np.all(np.isfinite(src.values), axis=1) & (src.t_s >= t0) & (src.t_s <= t1)
    if ok.sum() < 2:
        raise ConfigError(FieldProblem(log.source, "no finite setpoints", "replay needs two"))
    ts, ps = src.t_s[ok], src.values[ok]
    t_wp = np.arange(ts[0], ts[-1], 1.0 / waypoint_rate_hz)
    t_wp = np.append(t_wp, ts[-1]) if ts[-1] - t_wp[-1] > 0.25 / waypoint_rate_hz else t_wp
    p_wp = np.stack([np.interp(t_wp, ts, ps[:, j]) for j in range(3)], axis=1)
    dz = max(0.0, MIN_HEIGHT_M - float(p_wp[:, 2].min()))
    p_wp[:, 2] += dz
    traj = Waypoints(t_wp - t_wp[0] + lead_s, p_wp)
    span = float(t_wp[-1] - t_wp[0])
    times = np.linspace(lead_s, lead_s + span, 200)
    vmax = float(np.max(np.linalg.norm(np.reshape(traj.sample(times).velocity, (-1, 3)), axis=1)))
    logged = None
    if log.position_sp_w is not None and log.position_w is not None:
        pos = log.position_w.window(t0, t1)
        sp = log.position_sp_w.at(pos.t_s)
        good = np.all(np.isfinite(sp), axis=1)
        if good.any():
            err = np.linalg.norm(pos.values[good] - sp[good], axis=1)
            logged = float(np.sqrt(np.mean(err**2)))
    rmse: dict[str, float] = {}
    status: dict[str, str] = {}
    for kind in (ControllerKind.BASELINE, ControllerKind.ADAPTIVE):
        res = simulate(
            traj,
            vehicle=vehicle,
            controller=replace(ctrl, kind=kind),
            duration_s=lead_s + span + 1.0,
            seed=seed,
            log=False,
            rmse_window_s=(lead_s, lead_s + span),
        )
        rmse[kind.value] = float(res.rmse_m)
        status[kind.value] = res.status.value + (
            f" ({res.crash_reason.value} at {res.t_end_s:.1f} s)" if res.crashed else ""
        )
    return ReplayResult(
        source=log.source,
        reference_from=reference_from,
        log_window_s=(float(ts[0]), float(ts[-1])),
        waypoints=int(t_wp.size),
        z_offset_m=dz,
        logged_rmse_m=logged,
        rmse_m=rmse,
        status=status,
        max_speed_m_s=vmax,
    )
