"""From a flight log to a vehicle: thrust, drag and attitude identified, the rest kept.

``identify_log`` runs ``forces.fit_forces`` and ``attitude.fit_attitude`` on one segment and
builds a :class:`~l1track.vehicle.params.Vehicle` from a base vehicle (``--config``'s, else the
default): the mass is the user's (a specific-force log cannot observe it), the rotor thrust
range and drag come from the fits, everything refused keeps the base value. When an attitude
axis is identified, the identified vehicle's simulated attitude loop (``tune``'s fit) is put
beside the logged one, so that a mismatch (a simulated loop faster or slower than the real one)
is visible before tuning.

Rotor speed is not in a PX4 log or the ETH CSV, so the speed range cannot be identified: the
identified vehicle keeps the base ``speed_max_rad_s`` and ``speed_min_rad_s`` and sets
``k_f = T(u = 1) / speed_max^2`` so that its thrust range is the identified one.

Example (the default vehicle flown in simulation, identified back; it has c_q = 0.029):
    >>> from l1track.engine.simulate import simulate
    >>> from l1track.logs.simlog import log_from_simulation
    >>> from l1track.trajectories.library import Eight
    >>> log = log_from_simulation(simulate(Eight(omega_rad_s=1.5), duration_s=12.0))
    >>> res = identify_log(log, mass_kg=1.0, compare_simulated_attitude=False)
    >>> round(res.vehicle.aero.quadratic_drag_n_s2_per_m2, 3)
    0.029
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from l1track.logs.attitude import AttitudeAxisFit, fit_attitude
from l1track.logs.estimate import Refusal
from l1track.logs.flightlog import FlightLog
from l1track.logs.forces import ForceFits, fit_forces
from l1track.logs.vehicle_file import vehicle_toml
from l1track.vehicle.params import Vehicle, default_vehicle

__all__ = ["LogIdentification", "identify_log"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LogIdentification:
    """Everything ``identify --log`` found.

    Attributes:
        source: the log file name.
        segment_s: the segment used [s, s].
        mass_kg: the mass written [kg]; mass_source: where it came from.
        forces: thrust and drag fits; attitude: roll and pitch fits.
        refusals: every parameter not identified, with the reason.
        vehicle: the identified vehicle.
        px4_hover_thrust: PX4's hover_thrust_estimate over the segment (None if not logged).
        simulated_attitude: ``tune``'s first-order fit of the identified vehicle's simulated
            attitude loop (tau, delay, gain), when an axis was identified from the log.
    """

    source: str
    segment_s: tuple[float, float]
    mass_kg: float
    mass_source: str
    forces: ForceFits
    attitude: tuple[AttitudeAxisFit, ...]
    refusals: tuple[Refusal, ...]
    vehicle: Vehicle
    simulated_attitude: dict[str, float] | None
    px4_hover_thrust: float | None = None

    def lines(self) -> list[str]:
        """Human-readable summary, one finding a line."""
        f = self.forces
        out = [
            f"{self.source}: segment {self.segment_s[0]:.1f}-{self.segment_s[1]:.1f} s, "
            f"mass {self.mass_kg:g} kg ({self.mass_source})"
        ]
        if f.thrust is not None:
            th = f.thrust
            out.append(
                f"thrust per rotor T(u)/m = {th.k2.value:.4g} u^2 + {th.k1.value:.4g} u m/s^2: "
                f"hover command {th.hover_command:.3f}, thrust-to-weight {th.thrust_to_weight:.2f}"
                + (
                    f" (extrapolated from u <= {th.max_command:.2f})"
                    if th.max_command < 0.99
                    else ""
                )
                + (
                    f", PX4 hover thrust estimate {th.px4_hover_thrust:.3f}"
                    if th.px4_hover_thrust is not None
                    else ""
                )
            )
            if th.a_z_per_kg is not None:
                out.append(f"  {th.a_z_per_kg.text()}")
            if th.motor_time_constant_s is not None:
                out.append(f"  motor lag {1000 * th.motor_time_constant_s:.0f} ms")
            out.append(f"  vertical specific force: {th.quality.statement('m/s^2')}")
        elif self.px4_hover_thrust is not None:
            out.append(
                f"thrust: PX4's own hover thrust estimate is {self.px4_hover_thrust:.3f} "
                "(normalised collective thrust; not a thrust curve)"
            )
        if f.thrust is None and f.drag is None and not any(a.identified for a in self.attitude):
            out.append("nothing identified: the vehicle written is the base vehicle")
        if f.drag is not None:
            d = f.drag
            out.append(
                f"drag: {d.a_x_per_kg.text()}, {d.a_y_per_kg.text()}, {d.c_q_per_kg.text()} "
                f"(speeds up to {d.max_speed_m_s:.1f} m/s)"
            )
            out.append(f"  horizontal specific force: {d.quality.statement('m/s^2')} (zero drag)")
        for a in self.attitude:
            if a.identified and a.fit is not None and a.quality is not None:
                out.append(
                    f"attitude {a.axis}: tau = {a.fit.time_constant_s:.3f} s, delay "
                    f"{a.fit.delay_s:.3f} s, gain {a.fit.gain:.3f} (tau + delay "
                    f"{a.effective_lag_s:.3f} s); {a.quality.statement('rad')}"
                )
                if a.note:
                    out.append(f"  {a.note}")
        if self.simulated_attitude is not None:
            s = self.simulated_attitude
            out.append(
                f"simulated attitude loop of this vehicle (tune's fit): tau = "
                f"{s['time_constant_s']:.3f} s, delay {s['delay_s']:.3f} s, gain {s['gain']:.3f} "
                f"(tau + delay {s['time_constant_s'] + s['delay_s']:.3f} s)"
            )
        out += [r.text() for r in self.refusals]
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        from l1track.plain import to_plain

        return {
            "source": self.source,
            "segment_s": list(self.segment_s),
            "mass_kg": self.mass_kg,
            "mass_source": self.mass_source,
            "thrust": None if self.forces.thrust is None else self.forces.thrust.to_dict(),
            "drag": None if self.forces.drag is None else self.forces.drag.to_dict(),
            "attitude": [a.to_dict() for a in self.attitude],
            "simulated_attitude": self.simulated_attitude,
            "refusals": [r.to_dict() for r in self.refusals],
            "px4_hover_thrust": self.px4_hover_thrust,
            "vehicle": to_plain(self.vehicle),
        }

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write the vehicle TOML at ``path`` and the report as ``<stem>.identification.json``."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        comments = [
            f"Vehicle identified from {self.source} by `l1track identify --log`",
            "(numbers and refusals: the .identification.json beside this file)",
            "",
            *self.lines(),
        ]
        p.write_text(vehicle_toml(self.vehicle, comments=comments))
        report = p.with_name(p.stem + ".identification.json")
        report.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return p, report


def identify_log(
    log: FlightLog,
    *,
    segment: tuple[float, float] | None = None,
    mass_kg: float | None = None,
    base: Vehicle | None = None,
    compare_simulated_attitude: bool = True,
) -> LogIdentification:
    """Identify thrust, drag and attitude from ``log`` and build the vehicle.

    Args:
        log: the flight log.
        segment: (T0, T1) log time [s] (default the whole log); airborne samples only.
        mass_kg: the vehicle's mass [kg] (default the base vehicle's).
        base: the vehicle whose unidentified parameters are kept (default vehicle).
        compare_simulated_attitude: fly ``tune``'s identification on the result when an
            attitude axis was identified.

    Returns:
        A :class:`LogIdentification`.

    Raises:
        ConfigError: the log lacks what thrust and drag need, or the result is not a valid
            vehicle (for example thrust-to-weight <= 1).
    """
    base = base if base is not None else default_vehicle()
    mass = float(mass_kg) if mass_kg is not None else base.mass_kg
    mass_source = "given" if mass_kg is not None else f"base vehicle '{base.name}'"
    forces = fit_forces(log, segment)
    attitude = tuple(fit_attitude(log, segment))
    refusals = list(forces.refusals)
    refusals.append(
        Refusal(
            name="mass_kg",
            reason="specific force is mass-normalised; the log cannot observe the mass",
            kept=f"{mass:g} kg ({mass_source})",
        )
    )
    refusals.append(
        Refusal(
            name="inertia_kg_m2",
            reason="needs rotor thrusts in newtons per motor and angular acceleration; "
            "not identified from a log here",
            kept=f"{base.inertia_kg_m2}",
        )
    )
    for a in attitude:
        if a.refusal is not None and a.refusal not in refusals:
            refusals.append(a.refusal)
    rotors, aero = base.rotors, base.aero
    if forces.thrust is not None:
        th = forces.thrust
        t_max = mass * (th.k2.value + th.k1.value)  # per rotor at u = 1 [N]
        rotors = replace(rotors, thrust_coeff_n_per_rad2_s2=t_max / rotors.speed_max_rad_s**2)
        if th.motor_time_constant_s is not None:
            rotors = replace(rotors, motor_time_constant_s=th.motor_time_constant_s)
        refusals.append(
            Refusal(
                name="rotor speed range",
                reason="rotor speed is not logged",
                kept=f"speed_max {rotors.speed_max_rad_s:g} rad/s, k_f set so that "
                f"4 T(1) = {4 * t_max:.2f} N",
            )
        )
        a_z = aero.rotor_drag_n_s_per_m[2]
        if th.a_z_per_kg is not None:
            a_z = mass * th.a_z_per_kg.value
        aero = replace(aero, rotor_drag_n_s_per_m=(*aero.rotor_drag_n_s_per_m[:2], a_z))
    if forces.drag is not None:
        d = forces.drag
        aero = replace(
            aero,
            rotor_drag_n_s_per_m=(
                mass * d.a_x_per_kg.value,
                mass * d.a_y_per_kg.value,
                aero.rotor_drag_n_s_per_m[2],
            ),
            rotor_drag_scales_with_speed=True,
            quadratic_drag_n_s2_per_m2=mass * d.c_q_per_kg.value,
        )
    vehicle = Vehicle(
        name=f"log:{Path(log.source).stem}",
        mass_kg=mass,
        inertia_kg_m2=base.inertia_kg_m2,
        control_effectiveness=base.control_effectiveness,
        rotors=rotors,
        aero=aero,
    )
    simulated = None
    if compare_simulated_attitude and any(a.identified for a in attitude):
        from l1track.experiments.tuning import identify_attitude_model

        fit = identify_attitude_model(vehicle)
        simulated = {
            "time_constant_s": float(fit.time_constant_s or 0.0),
            "delay_s": float(fit.delay_s),
            "gain": float(fit.gain),
        }
    return LogIdentification(
        source=log.source,
        segment_s=forces.grid.segment_s,
        mass_kg=mass,
        mass_source=mass_source,
        forces=forces,
        attitude=attitude,
        refusals=tuple(refusals),
        vehicle=vehicle,
        simulated_attitude=simulated,
        px4_hover_thrust=_px4_hover(log, forces.grid.segment_s),
    )


def _px4_hover(log: FlightLog, segment_s: tuple[float, float]) -> float | None:
    """Mean of PX4's hover_thrust_estimate over the segment (valid samples), or None."""
    import numpy as np

    if log.hover_thrust is None:
        return None
    h = log.hover_thrust.window(*segment_s).values
    h = h[np.isfinite(h)]
    return float(np.mean(h)) if h.size else None
