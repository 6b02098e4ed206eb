"""Behaviours that a plausible one-line bug would break and that no other test pinned.

Found by the mutation run (``scripts/mutate.py``, docs/testing.md): each test below names the
behaviour it pins and the mutation it kills. The checks are made on the logged histories of
real closed-loop flights (noise off, so the measured state is the true state), against the
equations the kernel implements, recomputed here in numpy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from l1track.control.attitude import planned_attitude, planned_rate
from l1track.control.config import AttitudeGains, ControllerConfig, ControllerKind
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.options import CrashCriteria
from l1track.engine.results import CrashReason
from l1track.engine.simulate import simulate
from l1track.math.so3 import attitude_error_vector
from l1track.trajectories.library import Circle, Hover
from l1track.vehicle.params import default_vehicle


def test_planned_rate_feedforward_is_the_derivative_of_the_pid_force():
    """With ``attitude.use_planned_rate``, the omega_p fed forward in (13) is the planned rate of
    f_d with f_d' = m j_d - K_I e_p - K_P e_v (the derivative of (19): the integrator's rate is
    e_p, the position error's is e_v).

    omega_p is recovered from the log by inverting (13): omega_c = -1/2 e_R + R_e^T omega_p with
    R_e = R_p^T R orthogonal, so omega_p = R_e (omega_c + 1/2 e_R). Kills the swap of K_I and
    K_P in ``fdot`` (a 0.25 m g |e_p - e_v| change of f_d', about 1e-2 rad/s of omega_p here,
    against an agreement of ~1e-12 rad/s: both sides are the same float64 operations on logged
    numbers).
    """
    ctrl = ControllerConfig(
        kind=ControllerKind.BASELINE, attitude=AttitudeGains(use_planned_rate=True)
    )
    veh = default_vehicle()
    traj = Circle(omega_rad_s=2.0)
    res = simulate(traj, vehicle=veh, controller=ctrl, duration_s=8.0)
    assert res.status.value == "completed"
    h = res.histories
    t = h.t_s
    ref = traj.sample(t)
    m = veh.mass_kg  # the controller's model mass (model_mass_kg unset)
    K_P, K_I, _ = (np.asarray(k) for k in ctrl.baseline.si(m))
    K_R = np.asarray(ctrl.attitude.K_R)
    e_p = h.position_w - h.position_ref_w
    e_v = h.velocity_w - h.velocity_ref_w
    fdot = m * ref.jerk - K_I * e_p - K_P * e_v
    R = h.R_wb
    checked = 0
    worst = 0.0
    spread = 0.0  # how far the swapped formula's omega_p lies from the right one
    for k in range(len(t)):
        fd = h.force_des_w[k]
        if np.hypot(fd[0], fd[1]) > 0.99 * math.tan(ctrl.limits.tilt_max_rad) * fd[2]:
            continue  # tilt-limited tick: f_d was scaled, outside the formula
        bd1 = np.array([math.cos(ref.heading[k]), math.sin(ref.heading[k]), 0.0])
        R_p = planned_attitude(fd, bd1)
        R_e = R_p.T @ R[k]
        wp_logged = R_e @ (h.omega_cmd_b[k] + 0.5 * attitude_error_vector(R_e, K_R))
        wp = planned_rate(fd, fdot[k], bd1)
        wp_swapped = planned_rate(fd, m * ref.jerk[k] - K_P * e_p[k] - K_I * e_v[k], bd1)
        worst = max(worst, float(np.abs(wp_logged - wp).max()))
        spread = max(spread, float(np.abs(wp_swapped - wp).max()))
        checked += 1
    assert checked > 0.9 * len(t)
    # the swap must be visible in this flight for the test to mean anything
    assert spread > 1e-3
    # recomputation in float64: 1e-9 rad/s leaves room for R from the logged quaternion
    assert worst < 1e-9


def _tumble(tilt_time_s: float):
    """Hover, then rotor 1 fails completely at t = 1 s: the vehicle tips over. Ground contact
    and position-error crashes are moved out of the way so the tilt criterion decides."""
    crash = CrashCriteria(tilt_time_s=tilt_time_s, ground_z_m=-1000.0, position_error_max_m=1000.0)
    return simulate(
        Hover(),
        duration_s=6.0,
        crash=crash,
        disturbances=Disturbances.motor_fault(motor=1, factor=0.0, at_s=1.0),
        settle_s=0.5,
    )


@pytest.mark.parametrize("tilt_time_s", [0.1, 0.2, 0.3])
def test_loss_of_control_is_declared_tilt_time_after_onset(tilt_time_s):
    """Loss of control is declared when the tilt has stayed beyond ``crash.tilt_max_rad`` for
    ``crash.tilt_time_s``: the crash time is onset + tilt_time_s to within one controller tick
    (the criterion is checked at controller ticks, docs/conventions.md). Kills advancing the
    tilt timer by the physics step dt instead of the controller period dt * n_ctrl (0.3 s then
    reads as 3 s: no crash, or a crash 10x late).
    """
    res = _tumble(tilt_time_s)
    assert res.crash_reason is CrashReason.LOSS_OF_CONTROL
    h = res.histories
    beyond = h.tilt_rad > CrashCriteria().tilt_max_rad
    assert beyond[-1]  # the crash tick is logged, tilt beyond the limit
    # onset: first tick of the run of beyond-limit ticks that ends at the crash
    k = len(beyond) - 1
    while k > 0 and beyond[k - 1]:
        k -= 1
    onset = h.t_s[k]
    tick = 1.0 / ControllerConfig().rates.control_hz
    late = res.t_end_s - (onset + tilt_time_s)
    assert -tick - 1e-9 <= late <= tick + 1e-9, (onset, res.t_end_s)


def test_integrator_integrates_unless_held_by_saturation():
    """The PID integrator (18) with conditional anti-windup: x_i' = e_p, except that an axis is
    held while the rotors are saturated (or the command limited) and integrating would grow
    |x_i|. Pinned on the log without any golden number:

    - before the disturbance (no saturation): x_i[k] - x_i[k-1] = Ts e_p[k] on every axis;
    - during saturation, on an axis where x_i[k-1] e_p[k] > 0: x_i[k] = x_i[k-1] exactly.

    A Circle (errors of a few cm) and from t = 2 s a downward force larger than the spare
    thrust (40 N on the ~1 kg vehicle), which keeps the rotors saturated while it sinks.
    Kills inverting the anti-windup condition (then the integrator never integrates in normal
    flight, or grows while saturated).
    """
    ctrl = ControllerConfig()
    dist = Disturbances(
        times_s=(0.0, 1.999, 2.0),
        rows=(
            Disturbances._row(),
            Disturbances._row(),
            Disturbances._row(force_n=(0.0, 0.0, -40.0)),
        ),
    )
    crash = CrashCriteria(ground_z_m=-1000.0, position_error_max_m=1000.0)
    traj = Circle(omega_rad_s=1.0, hover_s=0.5, ramp_s=0.5)  # tracking errors of ~5 cm
    res = simulate(traj, duration_s=3.0, disturbances=dist, crash=crash, settle_s=0.0)
    h = res.histories
    Ts = 1.0 / ctrl.rates.control_hz
    xi = h.integrator_m_s
    e_p = h.position_w - h.position_ref_w
    sat = h.saturated > 0.5
    t = h.t_s
    free = (~sat[1:]) & (t[1:] < 1.9)
    assert np.abs(e_p[1:][free]).max() > 0.01  # a real error is being integrated
    d_xi = xi[1:] - xi[:-1]
    assert free.sum() > 150
    # 1e-12 m s: one rounding of xi + Ts e_p at |xi| < 0.1 m s
    np.testing.assert_allclose(d_xi[free], Ts * e_p[1:][free], rtol=0, atol=1e-12)
    held = sat[1:, None] & (xi[:-1] * e_p[1:] > 0.0)
    assert held.sum() > 20  # the saturated phase does reach the anti-windup branch
    assert np.all(d_xi[held] == 0.0)


@settings(max_examples=300)
@given(
    st.floats(-5.0, 45.0),
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
    st.floats(-0.1, 0.1),
)
def test_mixer_reports_saturation_exactly_when_a_rotor_is_beyond_a_limit(T, tx, ty, tz):
    """The mixer's flag (fed to the anti-windup and the saturation statistics) is True exactly
    when the unconstrained allocation M^-1 [T, tau] puts a rotor beyond its upper *or lower*
    limit. Kills a flag that checks the upper limit only (low-thrust saturation, e.g. in a
    fast descent, would then integrate through)."""
    from l1track.dynamics.mixer import mix
    from l1track.vehicle.geometry import allocation_matrix

    veh = default_vehicle()
    minv = np.linalg.inv(allocation_matrix(veh))
    t_min, t_max = veh.rotors.thrust_min_n, veh.rotors.thrust_max_n
    wrench = np.array([T, tx, ty, tz])
    unc = minv @ wrench
    margin = 1e-9 * (1.0 + np.abs(unc).max())  # rounding of the compiled sum
    if np.any(np.abs(unc - t_min) < margin) or np.any(np.abs(unc - t_max) < margin):
        return  # on a limit to rounding: either answer is right
    out = np.empty(4)
    sat = mix(T, wrench[1:], minv, t_min, t_max, out)
    assert sat == bool(np.any(unc < t_min) or np.any(unc > t_max))


def test_positive_vectors_refuse_zero():
    """Vectors that must be > 0 (inertia, Gamma) refuse a zero component, naming the field;
    non-negative ones (gains) accept it. Kills a positivity check written as >= 0."""
    from l1track.control.config import BaselineGains, L1Params
    from l1track.validation import ConfigError, check_vector

    with pytest.raises(ConfigError, match="must be 3 finite numbers > 0"):
        check_vector("x", [1.0, 0.0, 1.0], 3, positive=True)
    with pytest.raises(ConfigError, match=r"l1\.adaptation_gain"):
        L1Params(adaptation_gain=(20.0, 20.0, 20.0, 20.0, 0.0))
    with pytest.raises(ConfigError, match=r"vehicle\.inertia_kg_m2"):
        default_vehicle().__class__(inertia_kg_m2=(0.01, 0.01, 0.0))
    assert BaselineGains(K_I=0.0).K_I == (0.0, 0.0, 0.0)
