"""Vehicle parameters of model (1)-(4): rigid body, aerodynamics, rotors.

All fields are SI (the unit is in each field's comment). Vectors are tuples so that the
dataclasses stay frozen and hashable; variants are made with :func:`dataclasses.replace`.

Example:
    >>> from dataclasses import replace
    >>> from l1track.vehicle.params import default_vehicle
    >>> v = default_vehicle()
    >>> round(v.thrust_to_weight, 2)
    1.8
    >>> heavier = replace(v, mass_kg=1.2)
    >>> heavier.mass_kg
    1.2
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from l1track.validation import Collector, check_in_range, check_positive, check_vector

__all__ = ["GRAVITY_M_S2", "Aerodynamics", "Rotors", "Vehicle", "default_vehicle"]

GRAVITY_M_S2 = 9.81
"""g [m/s^2]: the one gravity constant of the library (the paper's value)."""


@dataclass(frozen=True, kw_only=True)
class Aerodynamics:
    """Aerodynamic terms of (2) and (4).

    Attributes:
        rotor_drag_n_s_per_m: A = diag(a_x, a_y, a_z) in body axes [N s/m], at hover rotor
            speed when ``rotor_drag_scales_with_speed``.
        rotor_drag_scales_with_speed: scale A by (mean rotor speed / hover rotor speed), as
            rotor (blade-flapping and induced) drag physically does and RotorPy models it.
        flex_coupling_n_s: b in B = b S(e3) [N s] (rotor flexibility, force from omega).
        angular_damping_n_m_s: D = diag(d_x, d_y, d_z) [N m s].
        offset_coupling_n_s: c in C = c S(e3) [N s] (torque from airspeed; rotor offset).
        quadratic_drag_n_s2_per_m2: c_q [N s^2/m^2] (parasitic drag, c_q |v_a| v_a).
        hub_drag_n_s2_per_rad_m: per-rotor drag K = diag(k_x, k_y, k_z) [N/((rad/s)(m/s))]
            from each hub's local airspeed, H_i = -w_i K (R^T v_a + omega x r_i) at hub i
            (RotorPy's k_d, k_d, k_z). Its moment r_i x H_i is the angular damping of rotor
            drag. (0, 0, 0): off. Use it instead of ``rotor_drag_n_s_per_m`` (both add).
        translational_lift_n_s2_per_m2: k_h [N s^2/m^2], extra thrust per rotor
            k_h (v_i,x^2 + v_i,y^2) from its hub's horizontal local airspeed (RotorPy's k_h).
        flapping_moment_n_m_s2_per_rad_m: k_flap [N m/((rad/s)(m/s))], blade-flapping moment
            -k_flap w_i v_i x e3 per rotor (RotorPy's k_flap).
        parasitic_drag_body_n_s2_per_m2: c_D = (c_Dx, c_Dy, c_Dz) [N s^2/m^2], parasitic
            drag -|v_b| diag(c_D) v_b in body axes at the CoM (RotorPy's; anisotropic, unlike
            ``quadratic_drag_n_s2_per_m2``). (0, 0, 0): off.

    The last four are RotorPy 3.0's per-hub model (``Multirotor.compute_body_wrench``); all
    default to zero, which leaves the plant exactly as without them.
    """

    # a_xy and c_q: calibrated to Table II's Baseline column (scripts/calibrate.py,
    # docs/reproduction.md); a_z is not observable on the planar trajectories.
    rotor_drag_n_s_per_m: tuple[float, float, float] = (0.001, 0.001, 0.10)
    rotor_drag_scales_with_speed: bool = True
    flex_coupling_n_s: float = 0.0
    angular_damping_n_m_s: tuple[float, float, float] = (2.0e-4, 2.0e-4, 2.0e-4)
    offset_coupling_n_s: float = 0.0
    quadratic_drag_n_s2_per_m2: float = 0.029
    hub_drag_n_s2_per_rad_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    translational_lift_n_s2_per_m2: float = 0.0
    flapping_moment_n_m_s2_per_rad_m: float = 0.0
    parasitic_drag_body_n_s2_per_m2: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def hub_aero_on(self) -> bool:
        """True when any per-hub (RotorPy) term is nonzero."""
        return (
            any(k != 0.0 for k in self.hub_drag_n_s2_per_rad_m)
            or self.translational_lift_n_s2_per_m2 != 0.0
            or self.flapping_moment_n_m_s2_per_rad_m != 0.0
            or any(k != 0.0 for k in self.parasitic_drag_body_n_s2_per_m2)
        )

    def __post_init__(self) -> None:
        c = Collector()
        p = "vehicle.aero."
        for name in ("hub_drag_n_s2_per_rad_m", "parasitic_drag_body_n_s2_per_m2"):
            c.run(check_vector, p + name, getattr(self, name), 3, nonnegative=True)
        c.run(
            check_in_range,
            p + "translational_lift_n_s2_per_m2",
            self.translational_lift_n_s2_per_m2,
            0.0,
            10.0,
        )
        c.run(
            check_in_range,
            p + "flapping_moment_n_m_s2_per_rad_m",
            self.flapping_moment_n_m_s2_per_rad_m,
            -1.0,
            1.0,
        )
        for name in ("rotor_drag_n_s_per_m", "angular_damping_n_m_s"):
            v = c.run(check_vector, p + name, getattr(self, name), 3, nonnegative=True)
            if v is not None:  # a scalar or a list is stored as a tuple of three
                object.__setattr__(self, name, v)
        c.run(check_in_range, p + "flex_coupling_n_s", self.flex_coupling_n_s, -10.0, 10.0)
        c.run(check_in_range, p + "offset_coupling_n_s", self.offset_coupling_n_s, -10.0, 10.0)
        c.run(
            check_positive,
            p + "quadratic_drag_n_s2_per_m2",
            self.quadratic_drag_n_s2_per_m2,
            allow_zero=True,
        )
        if not isinstance(self.rotor_drag_scales_with_speed, bool):
            c.add(
                p + "rotor_drag_scales_with_speed",
                self.rotor_drag_scales_with_speed,
                "must be true or false",
            )
        c.raise_if_any()


@dataclass(frozen=True, kw_only=True)
class Rotors:
    """Four rotors in X configuration (PX4 numbering; see ``docs/conventions.md``).

    Attributes:
        arm_length_m: distance from the centre of mass to each rotor hub [m].
        thrust_coeff_n_per_rad2_s2: k_f, rotor thrust = k_f w^2 [N/(rad/s)^2].
        torque_to_thrust_m: k_m, reaction torque = k_m * thrust [m].
        motor_time_constant_s: first-order motor speed lag [s].
        speed_min_rad_s: idle rotor speed [rad/s].
        speed_max_rad_s: maximum rotor speed [rad/s]; sets the thrust limit.
    """

    arm_length_m: float = 0.17
    thrust_coeff_n_per_rad2_s2: float = 1.0e-5
    torque_to_thrust_m: float = 0.016
    motor_time_constant_s: float = 0.03
    speed_min_rad_s: float = 60.0
    speed_max_rad_s: float = 664.5

    def __post_init__(self) -> None:
        c = Collector()
        p = "vehicle.rotors."
        c.run(check_in_range, p + "arm_length_m", self.arm_length_m, 0.01, 5.0)
        c.run(check_positive, p + "thrust_coeff_n_per_rad2_s2", self.thrust_coeff_n_per_rad2_s2)
        c.run(check_in_range, p + "torque_to_thrust_m", self.torque_to_thrust_m, 0.0, 1.0)
        c.run(check_in_range, p + "motor_time_constant_s", self.motor_time_constant_s, 1e-4, 1.0)
        c.run(check_positive, p + "speed_min_rad_s", self.speed_min_rad_s, allow_zero=True)
        c.run(check_positive, p + "speed_max_rad_s", self.speed_max_rad_s)
        if not c.problems and self.speed_max_rad_s <= self.speed_min_rad_s:
            c.add(
                p + "speed_max_rad_s",
                self.speed_max_rad_s,
                f"must be > speed_min_rad_s = {self.speed_min_rad_s}",
            )
        c.raise_if_any()

    @property
    def thrust_max_n(self) -> float:
        """Maximum thrust of one rotor [N]."""
        return self.thrust_coeff_n_per_rad2_s2 * self.speed_max_rad_s**2

    @property
    def thrust_min_n(self) -> float:
        """Idle thrust of one rotor [N]."""
        return self.thrust_coeff_n_per_rad2_s2 * self.speed_min_rad_s**2


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A multirotor: mass, inertia, rotors, aerodynamics, control effectiveness.

    Attributes:
        name: preset name, for logs.
        mass_kg: m [kg].
        inertia_kg_m2: J, diagonal (J_xx, J_yy, J_zz) [kg m^2].
        control_effectiveness: lambda in (4), multiplies every rotor's thrust and torque [-].
        rotors: the rotor set.
        aero: aerodynamic coefficients.
    """

    name: str = "default"
    mass_kg: float = 1.0
    inertia_kg_m2: tuple[float, float, float] = (0.0085, 0.0085, 0.015)
    control_effectiveness: float = 1.0
    rotors: Rotors = field(default_factory=Rotors)
    aero: Aerodynamics = field(default_factory=Aerodynamics)

    def __post_init__(self) -> None:
        c = Collector()
        c.run(check_in_range, "vehicle.mass_kg", self.mass_kg, 0.0, 1000.0, lo_open=True)
        inertia = c.run(check_vector, "vehicle.inertia_kg_m2", self.inertia_kg_m2, 3, positive=True)
        if inertia is not None:
            object.__setattr__(self, "inertia_kg_m2", inertia)  # a scalar: three equal moments
            jx, jy, jz = inertia
            # triangle inequality of principal moments: a physical, positive-definite body
            if jx + jy < jz or jy + jz < jx or jx + jz < jy:
                c.add(
                    "vehicle.inertia_kg_m2",
                    self.inertia_kg_m2,
                    "principal moments must satisfy the triangle inequality",
                )
        c.run(
            check_in_range,
            "vehicle.control_effectiveness",
            self.control_effectiveness,
            0.0,
            2.0,
            lo_open=True,
        )
        if not isinstance(self.rotors, Rotors):
            c.add("vehicle.rotors", self.rotors, "must be a Rotors instance")
        if not isinstance(self.aero, Aerodynamics):
            c.add("vehicle.aero", self.aero, "must be an Aerodynamics instance")
        if not c.problems and self.thrust_to_weight <= 1.0:
            c.add(
                "vehicle.rotors.speed_max_rad_s",
                self.rotors.speed_max_rad_s,
                f"gives thrust-to-weight {self.thrust_to_weight:.3f}; must exceed 1",
            )
        c.raise_if_any()

    @property
    def weight_n(self) -> float:
        """m g [N]."""
        return self.mass_kg * GRAVITY_M_S2

    @property
    def thrust_to_weight(self) -> float:
        """Maximum collective thrust over weight (lambda included) [-]."""
        return 4.0 * self.rotors.thrust_max_n * self.control_effectiveness / self.weight_n

    @property
    def hover_speed_rad_s(self) -> float:
        """Rotor speed at hover for the nominal (lambda = 1) vehicle [rad/s]."""
        return math.sqrt(self.weight_n / (4.0 * self.rotors.thrust_coeff_n_per_rad2_s2))

    def drag_equivalents(self) -> DragEquivalents:
        """The aerodynamics as the lumped terms of (2), (4) at hover, per-hub terms included.

        The design checks model drag as A (linear, body axes), c_q (quadratic) and D (angular
        damping). RotorPy's per-hub model (``Aerodynamics.hub_drag_n_s2_per_rad_m`` etc.) adds,
        linearised at hover rotor speed w_h: A += 4 k_d w_h (k_z on z), c_q += the horizontal
        parasitic coefficient, and D += 4 k w_h a^2 with a the hub's distance from the axis
        (hub drag from omega x r).
        """
        a = self.aero
        w_h = self.hover_speed_rad_s
        kd = a.hub_drag_n_s2_per_rad_m
        arm = self.rotors.arm_length_m / math.sqrt(2.0)
        lin = tuple(a.rotor_drag_n_s_per_m[i] + 4.0 * kd[i] * w_h for i in range(3))
        quad = a.quadratic_drag_n_s2_per_m2 + max(a.parasitic_drag_body_n_s2_per_m2[:2])
        # roll/pitch: hub drag along z (k_z) times the lever arm; yaw: in-plane drag (k_d)
        damp = (
            a.angular_damping_n_m_s[0] + 4.0 * kd[2] * w_h * arm * arm,
            a.angular_damping_n_m_s[1] + 4.0 * kd[2] * w_h * arm * arm,
            a.angular_damping_n_m_s[2] + 4.0 * kd[0] * w_h * 2.0 * arm * arm,
        )
        return DragEquivalents(
            linear_n_s_per_m=lin,  # type: ignore[arg-type]
            quadratic_n_s2_per_m2=quad,
            angular_damping_n_m_s=damp,
        )


@dataclass(frozen=True)
class DragEquivalents:
    """Lumped drag at hover (:meth:`Vehicle.drag_equivalents`)."""

    linear_n_s_per_m: tuple[float, float, float]  # A, body axes
    quadratic_n_s2_per_m2: float  # c_q
    angular_damping_n_m_s: tuple[float, float, float]  # D


def default_vehicle() -> Vehicle:
    """The simulated stand-in for the paper's ANT-X quadrotor (drag: ``docs/reproduction.md``)."""
    return Vehicle(name="default")
