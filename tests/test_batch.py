"""Batch runner: bit-identical to serial flights, failure isolation, input checks."""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest

from l1track.control import step as st
from l1track.control.config import ControllerConfig, ControllerKind, DragFeedforward
from l1track.dynamics.disturbances import Disturbances
from l1track.engine import kernel as kn
from l1track.engine.batch import BatchSpec, simulate_batch, stack_flights, with_seed
from l1track.engine.options import Noise
from l1track.engine.results import FlightStatus
from l1track.engine.simulate import prepare_flight, simulate
from l1track.trajectories.library import Circle, Eight, Waypoints
from l1track.validation import ConfigError

DURATION_S = 2.0
SHORT = {"hover_s": 0.0, "ramp_s": 0.5}
CONTROLLERS = {
    "baseline": ControllerConfig(),
    "adaptive": ControllerConfig(kind=ControllerKind.ADAPTIVE),
    "compensative": ControllerConfig(
        kind=ControllerKind.COMPENSATIVE,
        feedforward=DragFeedforward(linear_n_s_per_m=0.2, quadratic_n_s2_per_m2=0.02),
    ),
}
# every field of FlightResult.summary() except the wall-clock ones
COMPARED = (
    "status",
    "crash_reason",
    "t_end_s",
    "rmse_m",
    "max_error_m",
    "saturation_fraction",
    "limited_fraction",
    "fallback_events",
    "max_tilt_deg",
    "steps",
    "rmse_window_s",
    "seed",
)


def _flights():
    """Mixed flights: three controllers, analytic and tabulated references, a gust schedule."""
    gust = Disturbances(
        times_s=(0.0, 0.5, 1.0),
        rows=(
            Disturbances._row(),
            Disturbances._row(wind_m_s=(3.0, 0.0, 0.0)),
            Disturbances._row(),
        ),
    )
    wp = Waypoints([0.0, 1.0, 2.0], [[0.0, 0.0, 1.0], [0.3, 0.0, 1.0], [0.3, 0.3, 1.0]])
    trajs = [Circle(omega_rad_s=2.0, **SHORT), Eight(omega_rad_s=1.0, **SHORT), wp]
    out = []
    for i, (name, ctrl) in enumerate(CONTROLLERS.items()):
        for j, traj in enumerate(trajs):
            kwargs = {
                "controller": ctrl,
                "duration_s": DURATION_S,
                "noise": Noise.mocap(),
                "seed": 11 + 7 * i + j,
                "settle_s": 0.5,
                "disturbances": gust if j == 1 else None,
            }
            out.append((f"{name}-{type(traj).__name__}", traj, kwargs))
    return out


def _equal_summaries(a, b):
    sa, sb = a.summary(), b.summary()
    for key in COMPARED:
        assert sa[key] == sb[key], key  # bit for bit: ==, not approx


@pytest.mark.parametrize("threads", [1, 2])
def test_batch_is_bit_identical_to_serial_flights(threads):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip("one core")
    cases = _flights()
    preps = [prepare_flight(traj, **kw) for _, traj, kw in cases]
    batch = simulate_batch(preps, threads=threads, histories=True)
    assert len(batch) == len(cases)
    for (name, traj, kw), res in zip(cases, batch, strict=True):
        ref = simulate(traj, **kw)
        assert ref.status is FlightStatus.COMPLETED, name
        _equal_summaries(ref, res)
        np.testing.assert_array_equal(res.histories.data, ref.histories.data, err_msg=name)


def test_decimated_histories_match_simulate_log_every():
    traj = Circle(omega_rad_s=2.0, **SHORT)
    kw = {"duration_s": DURATION_S, "settle_s": 0.5, "noise": Noise.mocap(), "seed": 3}
    batch = simulate_batch([prepare_flight(traj, **kw)], histories=5)
    ref = simulate(traj, log_every=5, **kw)
    np.testing.assert_array_equal(batch[0].histories.data, ref.histories.data)
    assert len(ref.histories) == 40  # ticks at k = 0, 5, ..., 195 (2000 steps, 200 ticks)


def test_spec_seeds_and_omegas_match_serial_flights():
    ctrl = CONTROLLERS["adaptive"]
    trajs = [Circle(omega_rad_s=w, **SHORT) for w in (1.0, 1.5)]
    spec = BatchSpec(
        trajectories=[trajs[i % 2] for i in range(6)],
        seeds=range(6),
        controllers=ctrl,
        noise=Noise.mocap(),
        duration_s=DURATION_S,
        settle_s=0.5,
    )
    batch = simulate_batch(spec)
    for i, res in enumerate(batch):
        ref = simulate(
            trajs[i % 2],
            controller=ctrl,
            noise=Noise.mocap(),
            duration_s=DURATION_S,
            settle_s=0.5,
            seed=i,
            log=False,
        )
        _equal_summaries(ref, res)
    # distinct seeds really give distinct flights
    assert len(set(batch.rmse_m.tolist())) == 6


def test_diverging_flights_get_their_status_and_leave_the_others_alone():
    traj = Circle(omega_rad_s=2.0, **SHORT)
    kw = {"duration_s": DURATION_S, "settle_s": 0.5, "noise": Noise.mocap()}
    good = [prepare_flight(traj, seed=s, **kw) for s in range(4)]
    # position gains with the wrong sign and 10x the size: the loop diverges (the tilt and
    # thrust limits keep plainly huge gains bounded, so they would not diverge)
    P = good[0].P.copy()
    P[kn.P_C0 + st.C_KP : kn.P_C0 + st.C_KP_END] *= -10.0
    P[kn.P_C0 + st.C_KD : kn.P_C0 + st.C_KD_END] *= -10.0
    unstable = dataclasses.replace(good[0], P=P)
    nan_force = prepare_flight(
        traj, disturbances=Disturbances.constant(force_n=(float("nan"), 0.0, 0.0)), seed=9, **kw
    )
    flights = [good[0], unstable, good[1], nan_force, good[2], good[3]]
    batch = simulate_batch(flights, threads=min(2, numba.config.NUMBA_NUM_THREADS))
    assert batch[1].status is not FlightStatus.COMPLETED
    assert batch[1].steps < good[0].n_steps
    assert batch[3].status is FlightStatus.NON_FINITE
    assert batch.n_completed == 4
    for i, g in ((0, 0), (2, 1), (4, 2), (5, 3)):
        ref = simulate(traj, seed=g, log=False, **kw)
        _equal_summaries(ref, batch[i])


def test_shared_tables_are_stored_once():
    wp = Waypoints([0.0, 1.0, 2.0], [[0.0, 0.0, 1.0], [0.3, 0.0, 1.0], [0.3, 0.3, 1.0]])
    base = prepare_flight(wp, duration_s=DURATION_S, settle_s=0.5)
    st = stack_flights([with_seed(base, s) for s in range(100)])
    assert st.tables.shape[0] == st.sched_t.shape[0] == st.P.shape[0] == 1
    assert np.all(st.table_idx == 0) and np.all(st.param_idx == 0)
    assert st.seeds.tolist() == list(range(100))


def test_bad_batch_inputs_are_refused_with_the_field_name():
    base = prepare_flight(Circle(omega_rad_s=1.0, **SHORT), duration_s=DURATION_S, settle_s=0.5)
    with pytest.raises(ConfigError, match="threads"):
        simulate_batch([base], threads=0)
    with pytest.raises(ConfigError, match="histories"):
        simulate_batch([base], histories=0)
    with pytest.raises(ConfigError, match="flights"):
        simulate_batch([])
    with pytest.raises(ConfigError, match="GiB"):  # 100,000 flights x 201 rows x 74 floats
        simulate_batch([base] * 100_000, histories=True)
    with pytest.raises(ConfigError, match="trajectories"):
        BatchSpec(trajectories=[Circle(omega_rad_s=1.0)] * 2, seeds=[1, 2, 3]).flights()
    with pytest.raises(ConfigError, match="seed"):
        with_seed(base, -1)
    before = numba.get_num_threads()
    simulate_batch([base], threads=1)
    assert numba.get_num_threads() == before
