"""Sweep specs with generated content: a SweepSpec or a ConfigError naming where, never another
exception (issue 13: every file the tool reads)."""

from __future__ import annotations

import typing

from hypothesis import given, settings
from hypothesis import strategies as st

from l1track.experiments.sweep_spec import sweep_from_dict
from l1track.io.config import config_from_dict
from l1track.validation import ConfigError

SCALARS = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**40), max_value=2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=6,
)
KEYS = st.sampled_from(
    [
        "controller.kind",
        "controller.baseline.K_P",
        "controller.l1.adaptation_gain",
        "vehicle.mass_kg",
        "flight.seed",
        "flight.duration_s",
        "trajectory.type",
        "trajectory.omega_rad_s",
        "trajectory.radius_m",
        "noise.position_std_m",
        "crash.tilt_time_s",
        "nonsense.key",
        "trajectory",
        "vehicle",
    ]
)


def _nest(key: str, value: typing.Any) -> dict[str, typing.Any]:
    out: dict[str, typing.Any] = {}
    cur = out
    *head, last = key.split(".")
    for part in head:
        cur = cur.setdefault(part, {})
    cur[last] = value
    return out


SHORT = {"flight": {"duration_s": 2.5, "settle_s": 0.5}, "trajectory": {"type": "hover"}}


@settings(max_examples=80)
@given(
    where=st.sampled_from(["base", "grid", "cases", "sweep", "top"]),
    key=KEYS,
    value=VALUES,
)
def test_sweep_spec_with_any_value_expands_or_is_refused(where, key, value):
    data: dict[str, typing.Any] = {"base": {**SHORT}}
    if where == "base":
        data["base"] = {**SHORT, **_nest(key, value)}
    elif where == "grid":
        data["grid"] = _nest(key, value)
    elif where == "cases":
        data["cases"] = value if isinstance(value, list) else [_nest(key, value)]
    elif where == "sweep":
        data["sweep"] = value if not isinstance(value, dict) else {"chunk_size": value}
    else:
        data[key] = value
    try:
        spec = sweep_from_dict(data, build_config=config_from_dict, source="s.toml")
    except ConfigError as err:
        assert "s.toml" in str(err)
    else:
        assert len(spec.flights) >= 1
