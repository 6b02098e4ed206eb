"""Every sample log loads; a truncated or non-ULog file is refused with exit 2 and one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from l1track.cli import main
from l1track.validation import ConfigError

pytest.importorskip("pyulog", reason="ULog reading needs the logs extra (pyulog)")

from l1track.logs.reader import load_log

DATA = Path(__file__).parent / "data"
ULOGS = sorted((DATA / "px4-ulog").glob("*.ulg"))
CSV = DATA / "eth-data-driven-dynamics" / "quadrotor_model_50hz.csv"


def test_the_five_sample_logs_are_there():
    assert len(ULOGS) == 5


@pytest.mark.parametrize("path", ULOGS, ids=lambda p: p.name)
def test_every_sample_ulog_loads_and_inspects(path, capsys):
    log = load_log(path)
    assert log.duration_s > 5.0  # the shortest sample is 9.8 s
    assert log.quat_wb is not None and log.velocity_w is not None
    q = log.quat_wb.values
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    assert main(["log", "inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{path.name} (ulog): ")
    assert "identification:" in out


def test_inspect_reports_phases_of_the_sitl_takeoff(capsys):
    assert main(["log", "inspect", str(DATA / "px4-ulog" / "sample_px4_events.ulg")]) == 0
    out = capsys.readouterr().out
    assert "armed: 14.9-30.1 s" in out
    # the land detector clears at 16.7 s while the motors spool up; it rises at 19.3 s
    assert "airborne: 19.3-25.6 s" in out
    assert "takeoff from 14.9 s" in out
    assert "attitude  no  setpoint RMS" in out


def test_inspect_csv(capsys):
    assert main(["log", "inspect", str(CSV), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "eth_csv" and abs(d["duration_s"] - 55.6) < 0.1
    assert d["supports"]["drag"]["supported"] and not d["supports"]["attitude"]["supported"]


@pytest.mark.parametrize("cut", [100, 300_000])
def test_truncated_ulog_exits_2_with_one_line(tmp_path, capsys, cut):
    src = (DATA / "px4-ulog" / "sample_px4_events.ulg").read_bytes()
    bad = tmp_path / "cut.ulg"
    bad.write_bytes(src[:cut])
    with pytest.raises(ConfigError, match="truncated"):
        load_log(bad)
    assert main(["log", "inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "truncated" in err and "cut.ulg" in err


def test_non_ulog_exits_2(tmp_path, capsys):
    bad = tmp_path / "x.ulg"
    bad.write_text("not a log\n")
    assert main(["log", "inspect", str(bad)]) == 2
    assert "not a ULog" in capsys.readouterr().err
    assert main(["log", "inspect", str(tmp_path / "missing.ulg")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_csv_missing_columns_refused(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("timestamp,u0\n1,2\n")
    with pytest.raises(ConfigError, match="missing columns"):
        load_log(bad)


def test_inspect_a_folder_one_line_per_log_and_exit_2_if_one_is_bad(tmp_path, capsys):
    assert main(["log", "inspect", str(DATA / "px4-ulog")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 5 and lines[-1].startswith("sample_px4_events.ulg: 31.1 s, airborne")
    (tmp_path / "cut.ulg").write_bytes(
        (DATA / "px4-ulog" / "sample_px4_events.ulg").read_bytes()[:5000]
    )
    (tmp_path / "good.csv").write_bytes(CSV.read_bytes())
    assert main(["log", "inspect", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert out.startswith("good.csv: 55.6 s") and "cut.ulg" in err and err.count("\n") == 1
