"""The compiled loop and the same code run as plain Python (NUMBA_DISABLE_JIT=1) agree.

With the JIT off, numba functions run as Python on numpy scalars: the same operations in the
same order, so the flights agree to rounding. Transcendentals (sin, cos, tan, arccos) may
come from different libm builds, 1 ulp apart; over 1.5 s of closed loop that stays far
below the stated tolerance (rtol 1e-9, atol 1e-12 on every logged history). Noise is off:
numba's and numpy's generators give different streams for the same seed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np

from l1track.control.config import ControllerConfig, ControllerKind, DragFeedforward
from l1track.engine.simulate import simulate
from l1track.trajectories.library import Circle

RTOL = 1e-9
ATOL = 1e-12

SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from l1track.control.config import ControllerConfig, ControllerKind, DragFeedforward
    from l1track.engine.simulate import simulate
    from l1track.trajectories.library import Circle
    import numba
    assert numba.config.DISABLE_JIT
    out = {}
    ctrls = {
        "adaptive": ControllerConfig(kind=ControllerKind.ADAPTIVE),
        "compensative": ControllerConfig(
            kind=ControllerKind.COMPENSATIVE,
            feedforward=DragFeedforward(linear_n_s_per_m=0.2, quadratic_n_s2_per_m2=0.02),
        ),
    }
    for name, ctrl in ctrls.items():
        res = simulate(Circle(omega_rad_s=2.0, hover_s=0.0, ramp_s=0.5), controller=ctrl,
                       duration_s=1.5, settle_s=0.5)
        np.save(sys.argv[1] + "/" + name + ".npy", res.histories.data)
        out[name] = {"status": res.status.value, "rmse_m": res.rmse_m, "steps": res.steps}
    print(json.dumps(out))
    """
)

CONTROLLERS = {
    "adaptive": ControllerConfig(kind=ControllerKind.ADAPTIVE),
    "compensative": ControllerConfig(
        kind=ControllerKind.COMPENSATIVE,
        feedforward=DragFeedforward(linear_n_s_per_m=0.2, quadratic_n_s2_per_m2=0.02),
    ),
}


def test_compiled_and_pure_python_flights_agree(tmp_path):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, ctrl in CONTROLLERS.items():
        res = simulate(
            Circle(omega_rad_s=2.0, hover_s=0.0, ramp_s=0.5),
            controller=ctrl,
            duration_s=1.5,
            settle_s=0.5,
        )
        assert plain[name]["status"] == res.status.value == "completed"
        assert plain[name]["steps"] == res.steps
        np.testing.assert_allclose(plain[name]["rmse_m"], res.rmse_m, rtol=RTOL)
        hist = np.load(tmp_path / f"{name}.npy")
        assert hist.shape == res.histories.data.shape
        np.testing.assert_allclose(hist, res.histories.data, rtol=RTOL, atol=ATOL, err_msg=name)


def test_decoupled_l1_products_give_the_bits_of_the_full_products():
    # the engine takes the within-axis products when the axes decouple (checked per flight);
    # skipped terms are exact zeros, so both ways must agree to the bit on finite states
    import dataclasses

    from l1track.control import step as st
    from l1track.control.l1 import L1_WORK_SIZE, axes_decoupled, l1_substeps
    from l1track.engine import kernel as kn
    from l1track.engine.simulate import prepare_flight

    prep = prepare_flight(
        Circle(omega_rad_s=2.0, hover_s=0.0, ramp_s=0.5),
        controller=ControllerConfig(kind=ControllerKind.ADAPTIVE),
        duration_s=1.5,
        settle_s=0.5,
    )
    P = prep.P
    cp = P[kn.P_C0 : kn.P_F0]
    mats = dict(zip(("Phi", "G_Be", "G_Bref", "G_L", "BeT_P"), st.l1_matrices(cp), strict=True))
    assert axes_decoupled(mats["Phi"], mats["G_Be"], mats["BeT_P"])
    rng = np.random.default_rng(5)
    for _ in range(20):
        xe = rng.normal(size=9)
        r = rng.normal(size=9)
        start = (xe + 0.1 * rng.normal(size=9), rng.uniform(-1, 1, 5), rng.normal(size=3))
        states = []
        for decoupled in (True, False):
            xhat, theta, u_ad = (a.copy() for a in start)
            e, sig = np.empty(9), np.empty(3)
            l1_substeps(
                xe, r, xhat, theta, u_ad, mats["Phi"], mats["G_Be"], mats["G_Bref"],
                mats["G_L"], mats["BeT_P"], cp[st.C_GAMMA : st.C_GAMMA_END], cp[st.C_AF],
                cp[st.C_TH_LO : st.C_TH_LO_END], cp[st.C_TH_HI : st.C_TH_HI_END], cp[st.C_EPS],
                1e-3, e, sig, 10, np.empty(L1_WORK_SIZE), decoupled, np.zeros(3),
                np.zeros(1), np.zeros(3),
            )  # fmt: skip
            states.append((xhat, theta, u_ad, e, sig))
        for a, b in zip(states[0], states[1], strict=True):
            np.testing.assert_array_equal(a, b)
    # the engine's full-product path (a coupling entry far below rounding) flies the same
    Pc = P.copy()
    Pc[kn.P_C0 + st.C_PHI + 1] = 1e-200
    assert not axes_decoupled(
        Pc[kn.P_C0 + st.C_PHI : kn.P_C0 + st.C_PHI_END].reshape(9, 9), mats["G_Be"], mats["BeT_P"]
    )
    runs = []
    for p in (prep, dataclasses.replace(prep, P=Pc)):
        log = np.zeros((p.n_ctrl, kn.L_SIZE))
        s = np.zeros(kn.M_SIZE)
        kn.run_flight(
            p.P, p.tp, p.table, p.sched_t, p.sched_v, p.x0, p.cs0, 0, p.n_steps, log, 1, s
        )
        runs.append(log)
    # rtol 1e-12: the 1e-200 entry itself changes sums only below 1e-190
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-12, atol=1e-15)
