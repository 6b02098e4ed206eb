"""Nelder-Mead identification of the Compensative feed-forward (experiments/identify.py)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from l1track.experiments.identify import identify_drag
from l1track.vehicle.params import default_vehicle


def _vehicle_with_linear_drag(a_xy: float):
    v = default_vehicle()
    aero = replace(
        v.aero,
        rotor_drag_n_s_per_m=(a_xy, a_xy, 0.1),
        rotor_drag_scales_with_speed=False,
        quadratic_drag_n_s2_per_m2=0.0,
    )
    return replace(v, aero=aero)


def test_recovers_added_linear_drag():
    """Adding a known linear drag Δa to the plant moves the identified c_l + c_q|v| by Δa.

    The identification also absorbs the attitude-lag force (docs/paper-notes.md §1b), which is the
    same for both vehicles, so the *difference* of the identified observable sums is the drag that
    was added. Tolerance 15 %: the feed-forward acts through the closed loop and the cost is
    one noisy flight per evaluation.
    """
    kw = {"duration_s": 12.0, "max_evaluations": 60, "quadratic_bound": 0.0}
    lo = identify_drag(vehicle=_vehicle_with_linear_drag(0.05), **kw)
    hi = identify_drag(vehicle=_vehicle_with_linear_drag(0.45), **kw)
    delta = hi.observable_sum_n_s_per_m - lo.observable_sum_n_s_per_m
    assert delta == pytest.approx(0.40, rel=0.15)
    assert hi.cost_m < 0.5 * hi.initial_cost_m


def test_deterministic_for_a_seed(tmp_path):
    kw = {"duration_s": 8.0, "max_evaluations": 20}
    a = identify_drag(seed=3, **kw).to_dict()
    b = identify_drag(seed=3, **kw).to_dict()
    a.pop("wall_s")
    b.pop("wall_s")
    assert a == b
    c = identify_drag(seed=4, **kw).to_dict()
    assert c["cost_m"] != a["cost_m"]


def test_result_files(tmp_path):
    res = identify_drag(duration_s=8.0, max_evaluations=10)
    j = json.loads(res.save(tmp_path / "ff.json").read_text())
    assert j["evaluations"] == res.evaluations and isinstance(j["converged"], bool)
    import tomllib

    t = tomllib.loads(res.save(tmp_path / "ff.toml").read_text())
    assert t["feedforward"]["linear_n_s_per_m"] == res.linear_n_s_per_m
    assert t["identification"]["trajectory"] == "circle"


def test_bad_trajectory():
    with pytest.raises(ValueError, match="trajectory"):
        identify_drag(trajectory="square")
