"""No traceback from any input: every file the CLI reads and every refused command.

Property tests (hypothesis) generate values of wrong types in configuration files, gains and
feed-forward files, waypoint CSVs and arbitrary bytes; each must either load or be refused with
the project's ConfigError (exit code 2 and one line naming the file, field and value on the
CLI), never another exception, and a refused command must leave no --out folder behind. The
examples of issue 13 are tests of their own below.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import typing
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from l1track.cli import main
from l1track.control.config import (
    AttitudeGains,
    BaselineGains,
    DragFeedforward,
    GainUnits,
    L1Params,
    Limits,
    RateLoopGains,
    Rates,
)
from l1track.io.config import RunConfig, load_config
from l1track.io.inputs import (
    check_out_dir,
    feedforward_from_table,
    gains_from_table,
)
from l1track.trajectories.library import Waypoints
from l1track.validation import ConfigError, read_table_file

FUZZ = settings(
    max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture], deadline=None
)


def _cli(argv: list[str]) -> tuple[int, str, str]:
    """Run the CLI in process; (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _refused_in_one_line(rc: int, err: str) -> None:
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.count("\n") == 1, err


# ------------------------------------------------------------------ TOML generation
def _toml_value(v: typing.Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{"
            + ", ".join(
                f"{json.dumps(k, ensure_ascii=False)} = {_toml_value(x)}" for k, x in v.items()
            )
            + "}"
        )
    raise TypeError(type(v))


SCALARS = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6), st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)


def _leaf_fields(cls: type, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    out: list[str] = []
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("_"):
            continue
        tp = hints[f.name]
        name = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(tp) and isinstance(tp, type):
            out += _leaf_fields(tp, name)
        else:
            out.append(name)
    return out


CONFIG_FIELDS = _leaf_fields(RunConfig)


def _toml_file(path: Path, key: str, value: typing.Any) -> None:
    *table, leaf = key.split(".")
    head = f"[{'.'.join(table)}]\n" if table else ""
    path.write_text(f"{head}{json.dumps(leaf)} = {_toml_value(value)}\n", encoding="utf-8")


def test_config_fields_are_found():
    # the generator below walks every field of a configuration file
    assert "controller.baseline.K_P" in CONFIG_FIELDS
    assert "controller.l1.adaptation_gain" in CONFIG_FIELDS
    assert len(CONFIG_FIELDS) > 40


@FUZZ
@given(key=st.sampled_from(CONFIG_FIELDS), value=VALUES)
def test_config_file_with_any_value_loads_or_is_refused_by_name(tmp_path, key, value):
    """Any value of any type in any field of a config file: a RunConfig or a ConfigError that
    names the field; `l1track check` on it exits 0/1, or 2 with one line."""
    path = tmp_path / "c.toml"
    _toml_file(path, key, value)
    try:
        load_config(path)
    except ConfigError as err:
        # the field is named, or the generated text was not TOML (then the file is named)
        assert key.split(".")[-1] in str(err) or f"{path} = 'malformed'" in str(err)
    rc, _, err = _cli(["check", "--config", str(path)])
    if rc == 2:
        _refused_in_one_line(rc, err)
    else:
        assert rc in (0, 1) and "Traceback" not in err


@pytest.mark.parametrize("key", ["K_P", "K_I", "K_D"])
def test_scalar_gain_is_broadcast_from_toml_and_the_api(tmp_path, key):
    """A scalar where three gains are expected is the same gain on the three axes, like K_R,
    the inertia and Gamma (it used to raise TypeError in fly and check)."""
    assert getattr(BaselineGains(**{key: 0.5}), key) == (0.5, 0.5, 0.5)
    default = getattr(BaselineGains(), key)[0]  # the default gain, written as a scalar
    path = tmp_path / "c.toml"
    path.write_text(f"[controller.baseline]\n{key} = {default!r}\n")
    assert getattr(load_config(path).controller.baseline, key) == (default,) * 3
    rc, out, err = _cli(["check", "--config", str(path)])
    assert rc == 0 and "overall: PASS" in out, err
    assert AttitudeGains(K_R=2.0).K_R == (2.0, 2.0, 2.0)
    assert RateLoopGains(kp=3.0).kp == (3.0, 3.0, 3.0)


def test_gamma_list_from_toml(tmp_path):
    """The documented 'Gamma: scalar or 5 values' works from TOML (a list used to fail)."""
    path = tmp_path / "c.toml"
    path.write_text(
        '[controller]\nkind = "adaptive"\n[controller.l1]\nadaptation_gain = [20, 20, 20, 10, 5]\n'
    )
    l1 = load_config(path).controller.l1
    assert l1.gamma == (20.0, 20.0, 20.0, 10.0, 5.0)
    assert isinstance(l1.adaptation_gain, tuple)
    path.write_text("[controller.l1]\nadaptation_gain = [20, 20]\n")
    with pytest.raises(ConfigError, match=r"adaptation_gain .*5 finite numbers"):
        load_config(path)


LEAVES = [BaselineGains, AttitudeGains, RateLoopGains, L1Params, DragFeedforward, Limits, Rates]


@FUZZ
@given(data=st.data())
def test_parameter_dataclasses_refuse_any_bad_value_with_config_error(data):
    """The API: any value of any type in any field gives the object or ConfigError."""
    cls = data.draw(st.sampled_from(LEAVES))
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    name = data.draw(st.sampled_from(names))
    value = data.draw(VALUES)
    if isinstance(value, list):
        value = data.draw(st.sampled_from([value, tuple(value)]))
    try:
        obj = cls(**{name: value})
    except ConfigError as err:
        assert name in str(err)
    else:
        hash(obj)  # a stored list would make it unhashable: vectors are stored as tuples


# ------------------------------------------------------------ gains and feed-forward
GOOD_GAINS = {"K_P": [0.4, 0.4, 0.5], "K_I": 0.1, "K_D": 0.2, "units": "weight_normalised"}


@FUZZ
@given(data=st.data())
def test_gains_table_with_any_content_loads_or_is_refused(data):
    """A --gains table with a generated value in any key (or as the whole table)."""
    table: typing.Any = dict(GOOD_GAINS)
    where = data.draw(st.sampled_from(["K_P", "K_I", "K_D", "units", "extra", "gains", "all"]))
    value = data.draw(VALUES)
    if where == "all":
        table = value
    elif where == "gains":
        table = {"gains": value}
    else:
        table[where] = value
    try:
        g = gains_from_table(table, source="g.toml")
    except ConfigError as err:
        assert "g.toml" in str(err)
    else:
        assert all(len(getattr(g, k)) == 3 for k in ("K_P", "K_I", "K_D"))


def test_gains_without_units_are_refused_not_reread():
    """A --gains file without `units` is refused (it used to be read as SI, 9.81 m times the
    weight-normalised default reading), with both readings named."""
    table = {k: v for k, v in GOOD_GAINS.items() if k != "units"}
    with pytest.raises(ConfigError, match=r"units = None: missing; must be one of \['weight_"):
        gains_from_table(table)
    g = gains_from_table({**table, "units": "si"})
    assert g.units is GainUnits.SI and g.K_I == (0.1,) * 3


@FUZZ
@given(data=st.data())
def test_feedforward_table_with_any_content_loads_or_is_refused(data):
    table: typing.Any = {"linear_n_s_per_m": 0.1, "quadratic_n_s2_per_m2": 0.01}
    where = data.draw(
        st.sampled_from(["linear_n_s_per_m", "quadratic_n_s2_per_m2", "feedforward", "all"])
    )
    value = data.draw(VALUES)
    if where == "all":
        table = value
    elif where == "feedforward":
        table = {"feedforward": value}
    else:
        table[where] = value
    try:
        feedforward_from_table(table, source="ff.json")
    except ConfigError as err:
        assert "ff.json" in str(err)


@FUZZ
@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)))
def test_any_file_content_is_a_table_or_a_config_error(tmp_path, content):
    for name in ("f.toml", "f.json"):
        p = tmp_path / name
        p.write_bytes(content)
        try:
            assert isinstance(read_table_file(p, field="--gains"), dict)
        except ConfigError:
            pass


@settings(max_examples=25, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.sampled_from(['"x"', "null", "5", "[1, 2]", '{"gains": null}', '{"K_P": {}}']))
def test_cli_fly_bad_gains_file_is_one_line_and_leaves_no_folder(tmp_path, content):
    """`fly --gains FILE --out DIR` with a string, null, number, array or table where the gains
    belong: exit 2, one line naming the file, and no DIR."""
    gains = tmp_path / "g.json"
    gains.write_text(content)
    out = tmp_path / "never"
    rc, _, err = _cli(["fly", "--gains", str(gains), "--out", str(out)])
    _refused_in_one_line(rc, err)
    assert str(gains) in err
    assert not out.exists()


# ------------------------------------------------------------------------ waypoints
ROWS = st.lists(
    st.lists(st.one_of(st.floats(allow_nan=True), st.text(max_size=4)), min_size=0, max_size=5),
    max_size=6,
)


@FUZZ
@given(rows=ROWS, binary=st.binary(max_size=40))
def test_waypoint_csv_with_any_content_loads_or_is_refused(tmp_path, rows, binary):
    p = tmp_path / "w.csv"
    p.write_text("\n".join(",".join(str(x) for x in r) for r in rows))
    for _ in range(2):
        try:
            Waypoints.from_csv(p)
        except ConfigError:
            pass
        p.write_bytes(binary)


@pytest.mark.parametrize("kind", ["missing", "folder", "binary"])
def test_cli_waypoints_missing_folder_binary(tmp_path, kind):
    p = tmp_path / "w.csv"
    if kind == "folder":
        p.mkdir()
    elif kind == "binary":
        p.write_bytes(bytes(range(256)))
    out = tmp_path / "out"
    rc, _, err = _cli(
        ["fly", "--trajectory", "waypoints", "--waypoints", str(p), "--out", str(out)]
    )
    _refused_in_one_line(rc, err)
    assert str(p) in err and not out.exists()


# ------------------------------------------------------- the examples of issue 13
@pytest.mark.parametrize(
    "args",
    [
        ["fly", "--duration", "1e-9"],
        ["fly", "--trajectory", "hover", "--duration", "0.001"],
        ["fly", "--duration", "-1"],
        ["fly", "--duration", "nan"],
        ["reproduce", "--repeats", "1000000000"],
        ["tune", "--config", "missing.toml"],
        ["identify", "--config", "missing.toml"],
    ],
)
def test_refused_commands_leave_no_out_folder(tmp_path, args):
    """Tiny or invalid durations and enormous requests: exit 2, one line, no --out folder."""
    out = tmp_path / "out"
    rc, _, err = _cli([*args, "--out", str(out if args[0] != "identify" else out / "f.json")])
    _refused_in_one_line(rc, err)
    assert not out.exists()


def test_enormous_reproduce_states_size_and_limit_and_the_flag(tmp_path):
    rc, _, err = _cli(["reproduce", "--repeats", "1000000000", "--out", str(tmp_path / "r")])
    _refused_in_one_line(rc, err)
    assert "4e+10 flights exceed the limit of 100000" in err and "--max-flights" in err
    rc, _, err = _cli(
        ["reproduce", "--repeats", "100", "--max-flights", "10", "--out", str(tmp_path / "r")]
    )
    _refused_in_one_line(rc, err)
    assert "limit of 10 " in err
    rc, _, err = _cli(["reproduce", "--max-flights", "0"])
    _refused_in_one_line(rc, err)


def test_out_that_is_a_file_or_unwritable_is_refused_before_anything(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="is a file"):
        check_out_dir(f)
    with pytest.raises(ConfigError, match="cannot be created"):
        check_out_dir(f / "sub" / "dir")
    assert check_out_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()
    rc, _, err = _cli(["fly", "--trajectory", "hover", "--duration", "3", "--out", str(f)])
    _refused_in_one_line(rc, err)


def test_bad_sweep_spec_leaves_no_folder(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[grid]\n"vehicle.mass_kg" = [-2.0]\n')
    out = tmp_path / "out"
    rc, _, err = _cli(["sweep", str(spec), "--out", str(out)])
    _refused_in_one_line(rc, err)
    assert "grid.vehicle.mass_kg" in err and not out.exists()
    rc, _, err = _cli(["sweep", str(spec), "--out", str(out), "--local-workers", "0"])
    _refused_in_one_line(rc, err)
    assert not out.exists()


def test_folder_or_deeply_nested_file_is_refused_by_name(tmp_path):
    """A folder where a file belongs, and JSON nested beyond Python's stack (a RecursionError
    before): named refusals."""
    with pytest.raises(ConfigError, match="is a folder; must be a file"):
        read_table_file(tmp_path, field="--gains")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ConfigError, match=r"deep\.json = 'unreadable'"):
        read_table_file(deep, field="--gains")
    rc, _, err = _cli(["fly", "--gains", str(deep), "--out", str(tmp_path / "o")])
    _refused_in_one_line(rc, err)
    assert not (tmp_path / "o").exists()


def test_identify_out_is_checked_before_identifying(tmp_path):
    """`identify --out` naming a folder is refused before the (minutes long) identification."""
    rc, _, err = _cli(["identify", "--out", str(tmp_path)])
    _refused_in_one_line(rc, err)
    assert "is a folder" in err
