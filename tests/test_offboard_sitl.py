"""`l1track offboard` against `l1track sitl` as two processes over loopback UDP (127.0.0.1):
tracking close to `l1track fly`, a telemetry drop-out fails safe within the stated limit,
malformed and out-of-range messages are counted and ignored, both processes stop by themselves.

The sitl vehicle is l1track's own test vehicle, not PX4 (docs/offboard.md)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pymavlink", reason="offboard/sitl need the mavlink extra")

SRC = Path(__file__).resolve().parents[1] / "src"
TIMEOUT_S = 120.0  # both processes have their own bounds (--duration, --wait, --idle-exit)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _fly_pair(sitl_args: list[str], offboard_args: list[str]) -> tuple[dict, dict, int, str]:
    port = _free_port()
    cli = [sys.executable, "-m", "l1track.cli"]
    sitl_cmd = [*cli, "sitl", "--listen", f"udpin:127.0.0.1:{port}", "--duration", "90"]
    sitl = subprocess.Popen(
        [*sitl_cmd, "--json", *sitl_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    try:
        off = subprocess.run(
            [
                *cli,
                "offboard",
                "--connect",
                f"udpout:127.0.0.1:{port}",
                "--set-offboard",
                "--json",
                "--wait",
                "60",
                *offboard_args,
            ],
            capture_output=True,
            text=True,
            env=_env(),
            timeout=TIMEOUT_S,
            check=False,
        )
        s_out, s_err = sitl.communicate(timeout=30.0)  # idle exit 3 s after offboard stops
    finally:
        if sitl.poll() is None:
            sitl.kill()
            sitl.wait()
    assert sitl.returncode == 0, s_err
    assert off.stdout.strip(), off.stderr
    return json.loads(off.stdout), json.loads(s_out), off.returncode, off.stderr + s_err


def test_circle_tracks_like_fly_and_reports_timing():
    from l1track.engine.simulate import simulate
    from l1track.trajectories.library import Circle

    duration = 10.0  # RMSE window [7, 10] s, as `fly --duration 10`
    off, sitl, code, err = _fly_pair([], ["--omega", "1.5", "--duration", str(duration)])
    assert code == 0, err
    fly = simulate(Circle(omega_rad_s=1.5), duration_s=duration)
    ratio = off["rmse_m"] / fly.rmse_m
    print(
        f"\nRMSE offboard {off['rmse_m']:.4f} m, fly {fly.rmse_m:.4f} m, ratio {ratio:.3f}; "
        f"period mean {1e3 * off['period_s']['mean']:.3f} ms, jitter (std) "
        f"{1e3 * off['period_jitter_s']:.3f} ms, max {1e3 * off['period_s']['max']:.1f} ms; "
        f"telemetry age mean {1e3 * off['telemetry_age_s']['mean']:.2f} ms, max "
        f"{1e3 * off['telemetry_age_s']['max']:.2f} ms; sitl max lag "
        f"{1e3 * sitl['max_lag_s']:.2f} ms, clock slips {sitl['clock_slips']}"
    )
    assert off["rmse_window_s"] == list(fly.window_s)
    # the acceptance: within 25 % of fly (delays of a few ms over UDP + telemetry phase)
    assert abs(ratio - 1.0) <= 0.25
    assert off["ticks"] == round(duration / 0.01) + 1
    assert off["messages_rejected"] == {} and sitl["messages_rejected"] == {}
    events = [e["event"] for e in sitl["events"]]
    assert events == ["HOLD", "OFFBOARD", "HOLD"]  # the end of the flight hands back to HOLD
    assert "switched to HOLD" in off["line"]


def test_dropout_fails_safe_and_bad_messages_are_counted_and_ignored(tmp_path):
    off, sitl, code, err = _fly_pair(
        ["--dropout-at", "2.5", "--dropout-s", "0.5", "--inject-bad-at", "1.0"],
        ["--omega", "1.0", "--duration", "10", "--inject-bad-at", "0.5", "--out", str(tmp_path)],
    )
    print(
        f"\ndrop-out: {off['line']}; telemetry age at the failsafe "
        f"{1e3 * off['telemetry_age_s_at_failsafe']:.1f} ms (limit 250 ms); rejected: offboard "
        f"{off['messages_rejected']}, sitl {sitl['messages_rejected']}"
    )
    assert code == 1, err  # a failsafe ends with exit code 1
    assert off["reason"] == "stale_telemetry"
    assert "FAILSAFE" in off["line"] and "telemetry" in off["line"]
    assert "FAILSAFE" in err  # the one line on stderr
    # detected within the stated limit: age beyond 0.25 s, by at most one controller period
    # (10 ms) plus scheduling slack on a shared machine (20 ms)
    assert 0.25 < off["telemetry_age_s_at_failsafe"] <= 0.25 + 0.01 + 0.02
    # malformed and out-of-range: counted, ignored, neither side stopped
    assert sum(off["messages_rejected"].values()) >= 3, off["messages_rejected"]
    assert off["messages_rejected"].get("local_position_ned", 0) >= 2
    assert off["messages_rejected"].get("attitude_quaternion", 0) >= 1
    assert sitl["messages_rejected"].get("set_attitude_target", 0) == 2
    assert sum(sitl["messages_rejected"].values()) >= 3, sitl["messages_rejected"]
    assert sitl["final_mode"] == "HOLD"
    # the log up to the failsafe, in the library's result format, with the flight plots
    from l1track.engine.results import FlightResult

    flight = FlightResult.load(tmp_path / "flight.npz")
    assert flight.status.value == "crashed" and len(flight.histories) == off["ticks"]
    assert flight.histories.position_w.shape == (off["ticks"], 3)
    assert (tmp_path / "offboard.npz").exists() and off["figures"]


def test_bad_flags_are_refused_in_one_line_without_output(tmp_path, capsys):
    from l1track.cli import main

    out = tmp_path / "never"
    for flags, field in [
        (["--hover-throttle", "1.5"], "hover_throttle"),
        (["--stale", "0"], "stale_s"),
        (["--max-tilt", "95"], "max_tilt_rad"),
    ]:
        code = main(["offboard", "--connect", "udpout:127.0.0.1:9", "--out", str(out), *flags])
        err = capsys.readouterr().err.strip()
        assert code == 2 and field in err and len(err.splitlines()) == 1, err
    assert not out.exists()  # no partial output folder on refused input
    assert main(["sitl", "--listen", "udpin:127.0.0.1:9", "--offboard-loss", "0"]) == 2
    assert "offboard_loss_s" in capsys.readouterr().err


def test_no_vehicle_ends_in_bounded_time_with_one_line(capsys):
    from l1track.cli import main

    port = _free_port()  # nobody listens there
    code = main(["offboard", "--connect", f"udpout:127.0.0.1:{port}", "--wait", "1", "--json"])
    out, err = capsys.readouterr()
    assert code == 1
    assert json.loads(out)["reason"] == "no_vehicle"
    assert (
        err.strip()
        == f"offboard: not flown: no vehicle heartbeat on udpout:127.0.0.1:{port} in 1 s"
    )


def test_help_documents_every_flag_with_units():
    r = subprocess.run(
        [sys.executable, "-m", "l1track.cli", "offboard", "--help"],
        capture_output=True,
        text=True,
        env=_env(),
        check=True,
    )
    text = " ".join(r.stdout.split("options:", 1)[1].split())  # the flag list, not usage
    for flag, unit in [
        ("--omega", "[rad/s]"),
        ("--duration", "[s]"),
        ("--hover-throttle", "[0..1]"),
        ("--telemetry-hz", "[Hz]"),
        ("--stale", "[s]"),
        ("--max-error", "[m]"),
        ("--max-tilt", "[deg]"),
        ("--preamble", "[s]"),
        ("--wait", "[s]"),
        ("--inject-bad-at", "[s]"),
        ("--settle", "[s]"),
    ]:
        i = text.index(flag + " ")
        assert unit in text[i : text.find(" --", i + len(flag) + 1)], flag
    for flag in ("--arm", "--set-offboard", "--connect", "--planned-rate", "--json", "--out"):
        assert flag in text


def _start_pair(port: int, sitl_args: list[str], offboard_args: list[str]):
    cli = [sys.executable, "-m", "l1track.cli"]
    sitl_cmd = [*cli, "sitl", "--listen", f"udpin:127.0.0.1:{port}", "--duration", "90"]
    sitl = subprocess.Popen(
        [*sitl_cmd, "--json", *sitl_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    off_cmd = [*cli, "offboard", "--connect", f"udpout:127.0.0.1:{port}", "--set-offboard"]
    off = subprocess.Popen(
        [*off_cmd, "--json", "--wait", "60", *offboard_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    return sitl, off


def _wait_for_line(proc, needle: str, timeout_s: float) -> list[str]:
    """stderr lines of ``proc`` up to the first one containing ``needle`` (bounded)."""
    import selectors
    import time

    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    lines: list[str] = []
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if sel.select(timeout=0.5):
            line = proc.stderr.readline()
            lines.append(line)
            if needle in line:
                return lines
    raise AssertionError(f"no {needle!r} in {timeout_s} s: {lines}")


@pytest.mark.slow
def test_ctrl_c_holds_and_killed_offboard_trips_the_vehicles_offboard_loss():
    import signal
    import time

    # Ctrl-C (SIGINT) on offboard: stop, ask for HOLD, say why, exit 1
    port = _free_port()
    sitl, off = _start_pair(port, [], ["--omega", "1.0", "--duration", "30"])
    try:
        _wait_for_line(sitl, "OFFBOARD", 60.0)
        time.sleep(1.0)
        off.send_signal(signal.SIGINT)
        o_out, o_err = off.communicate(timeout=15.0)
        s_out, _ = sitl.communicate(timeout=30.0)
    finally:
        for p in (sitl, off):
            if p.poll() is None:
                p.kill()
                p.wait()
    res = json.loads(o_out)
    assert off.returncode == 1 and res["reason"] == "interrupted"
    assert "FAILSAFE" in o_err and "interrupted (Ctrl-C)" in o_err
    assert [e["why"] for e in json.loads(s_out)["events"]][-1] == "DO_SET_MODE"  # our HOLD

    # offboard killed outright: the vehicle's own offboard-loss failsafe holds
    port = _free_port()
    sitl, off = _start_pair(port, ["--offboard-loss", "0.5"], ["--duration", "30"])
    try:
        _wait_for_line(sitl, "OFFBOARD", 60.0)
        time.sleep(1.0)
        t_kill = time.monotonic()
        off.kill()
        off.wait()
        lines = _wait_for_line(sitl, "offboard loss", 5.0)
        dt = time.monotonic() - t_kill
        s_out, _ = sitl.communicate(timeout=30.0)
    finally:
        for p in (sitl, off):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert any("HOLD" in line for line in lines)
    assert dt < 0.5 + 0.5  # loss timeout plus the pipe and scheduling on a shared machine
    assert json.loads(s_out)["final_mode"] == "HOLD"


@pytest.mark.slow
def test_position_error_beyond_the_limit_fails_safe():
    # Baseline on Circle 1.5 rad/s tracks to about 0.11 m: a 0.05 m limit must trip
    off, sitl, code, err = _fly_pair(
        [], ["--omega", "1.5", "--duration", "10", "--max-error", "0.05"]
    )
    assert code == 1 and off["reason"] == "position_error", err
    assert "position error" in off["line"] and "limit 0.05 m" in off["line"]
    assert sitl["final_mode"] == "HOLD"


@pytest.mark.slow
def test_odometry_telemetry_tracks_like_fly():
    from l1track.engine.simulate import simulate
    from l1track.trajectories.library import Circle

    off, sitl, code, err = _fly_pair(
        ["--odometry"], ["--odometry", "--omega", "1.5", "--duration", "10"]
    )
    assert code == 0, err
    ratio = off["rmse_m"] / simulate(Circle(omega_rad_s=1.5), duration_s=10.0).rmse_m
    print(f"\nODOMETRY: RMSE ratio to fly {ratio:.3f}")
    assert abs(ratio - 1.0) <= 0.25  # as with LOCAL_POSITION_NED + ATTITUDE_QUATERNION
    assert off["messages_rejected"] == {} and sitl["messages_rejected"] == {}
