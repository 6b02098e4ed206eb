r"""Read a PX4 ULog file into a :class:`~l1track.logs.flightlog.FlightLog` (pyulog, extra ``logs``).

Topics read (instance 0; the first of the alternatives that the log holds):

| FlightLog field | ULog topic (fields) |
|---|---|
| position_w, velocity_w | vehicle_local_position (x y z, vx vy vz), NED |
| quat_wb | vehicle_attitude (q) |
| quat_sp_wb, thrust_sp | vehicle_attitude_setpoint (q_d; -thrust_body[2] or thrust) |
| omega_b | vehicle_angular_velocity (xyz), else vehicle_attitude (roll/pitch/yawspeed) |
| specific_force_b | sensor_combined (accelerometer_m_s2), FRD |
| motor_command | actuator_motors (control 0-3), else actuator_outputs (PWM 1000-2000) |
| position_sp_w | trajectory_setpoint (position), else vehicle_local_position_setpoint |
| hover_thrust | hover_thrust_estimate (hover_thrust) |
| armed, modes | vehicle_status (arming_state == 2, nav_state) |
| landed | vehicle_land_detected (landed) |

A file is refused (:class:`~l1track.validation.ConfigError`, exit 2 in the CLI) when it is not a
ULog, when its last message is cut short (a truncated copy: pyulog itself silently keeps what it
could read), when pyulog reports corruption, or when it holds no data message.

Example:
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "x.ulg"
    >>> _ = path.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8) + b"\x10\x00B")
    >>> try:
    ...     read_ulog(path)
    ... except Exception as err:
    ...     print(str(err).split(" = ")[1])
    'truncated at byte 19 (a message needs 19 bytes from 16)': must be a complete ULog file
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np

from l1track.logs.flightlog import FlightLog, LogFormat, ModeChange, Series, TopicInfo
from l1track.logs.frames import quat_ned_frd_to_enu_flu, vec_frd_to_flu, vec_ned_to_enu
from l1track.validation import ConfigError, FieldProblem

__all__ = ["NAV_STATES", "check_ulog_framing", "read_ulog"]

ULOG_MAGIC = b"ULog\x01\x12\x35"

# PX4 vehicle_status.nav_state (msg/VehicleStatus.msg)
NAV_STATES = {
    0: "manual",
    1: "altitude",
    2: "position",
    3: "mission",
    4: "hold",
    5: "return",
    8: "land_engine_fail",
    10: "acro",
    12: "descend",
    13: "termination",
    14: "offboard",
    15: "stabilized",
    17: "takeoff",
    18: "land",
    19: "follow_target",
    20: "precision_land",
    21: "orbit",
    22: "vtol_takeoff",
}


def check_ulog_framing(path: str | Path) -> None:
    """Refuse a file that is not a ULog or whose last message runs past the end of the file.

    Walks the message headers (uint16 size, uint8 type) from the 16-byte file header, jumping
    to the appended-data offsets of the flag-bits message as pyulog does.

    Raises:
        ConfigError: naming the file and what is wrong.
    """
    p = Path(path)
    data = p.read_bytes()
    if len(data) < 16 or data[:7] != ULOG_MAGIC:
        raise ConfigError(FieldProblem(str(p), "not a ULog", "must be a PX4 ULog file (.ulg)"))
    pos, size = 16, len(data)
    offsets: list[int] = []
    if size >= 19 and data[18:19] == b"B":
        msg_size = struct.unpack_from("<H", data, 16)[0]
        if msg_size >= 40 and 19 + msg_size <= size and data[19 + 8] & 1:
            offsets = [o for o in struct.unpack_from("<3Q", data, 19 + 16) if o > 0]
    while pos < size:
        nxt = [o for o in offsets if o > pos]
        if pos + 3 > size:
            end = pos + 3
        else:
            msg_size = struct.unpack_from("<H", data, pos)[0]
            end = pos + 3 + msg_size
        if nxt and end > nxt[0]:
            pos = nxt[0]
            continue
        if end > size:
            raise ConfigError(
                FieldProblem(
                    str(p),
                    f"truncated at byte {size} (a message needs {end - pos} bytes from {pos})",
                    "must be a complete ULog file",
                )
            )
        pos = end


def _dataset(ulog: Any, name: str) -> Any:
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return d
    return None


def _cols(d: Any, names: list[str]) -> np.ndarray | None:
    if d is None or any(n not in d.data for n in names):
        return None
    return np.stack([np.asarray(d.data[n], dtype=np.float64) for n in names], axis=-1)


def _series(t: np.ndarray, values: np.ndarray) -> Series:
    order = np.argsort(t, kind="stable")
    return Series(t_s=t[order], values=values[order])


def read_ulog(path: str | Path) -> FlightLog:
    """Read a ULog file into a FlightLog (library frames, SI, seconds since the log start).

    Args:
        path: a ``.ulg`` file.

    Returns:
        The FlightLog; quantities the log does not hold are None.

    Raises:
        ConfigError: not a ULog, truncated, corrupt, or no data; also when pyulog is missing.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(FieldProblem(str(p), "missing", "file not found"))
    check_ulog_framing(p)
    try:
        from pyulog import ULog
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise ConfigError(
            FieldProblem(str(p), "ULog", "needs pyulog: pip install 'l1track[logs]'")
        ) from None
    try:
        ulog = ULog(str(p))
    except Exception as err:  # pyulog raises several types for a bad file
        raise ConfigError(
            FieldProblem(str(p), type(err).__name__, f"unreadable ULog: {err}")
        ) from None
    if ulog.file_corruption:
        raise ConfigError(FieldProblem(str(p), "corrupt", "pyulog detected file corruption"))
    if not ulog.data_list:
        raise ConfigError(FieldProblem(str(p), "no data", "the ULog holds no data message"))
    t_start = float(ulog.start_timestamp)

    def times(d: Any) -> np.ndarray:
        return (np.asarray(d.data["timestamp"], dtype=np.float64) - t_start) * 1e-6

    topics = []
    for d in sorted(ulog.data_list, key=lambda d: (d.name, d.multi_id)):
        t = times(d)
        s = Series(t_s=np.sort(t), values=np.zeros(t.size))
        topics.append(
            TopicInfo(name=d.name, instance=int(d.multi_id), samples=t.size, rate_hz=s.rate_hz)
        )
    fields: dict[str, Series] = {}
    lp = _dataset(ulog, "vehicle_local_position")
    if (xyz := _cols(lp, ["x", "y", "z"])) is not None:
        fields["position_w"] = _series(times(lp), vec_ned_to_enu(xyz))
    if (vxyz := _cols(lp, ["vx", "vy", "vz"])) is not None:
        fields["velocity_w"] = _series(times(lp), vec_ned_to_enu(vxyz))
    att = _dataset(ulog, "vehicle_attitude")
    if (q := _cols(att, [f"q[{i}]" for i in range(4)])) is not None:
        fields["quat_wb"] = _series(times(att), quat_ned_frd_to_enu_flu(q))
    sp = _dataset(ulog, "vehicle_attitude_setpoint")
    if (qd := _cols(sp, [f"q_d[{i}]" for i in range(4)])) is not None:
        ok = np.all(np.isfinite(qd), axis=1) & (np.linalg.norm(qd, axis=1) > 0.5)
        fields["quat_sp_wb"] = _series(times(sp)[ok], quat_ned_frd_to_enu_flu(qd[ok]))
    if (thr := _cols(sp, ["thrust_body[2]"])) is not None:
        fields["thrust_sp"] = _series(times(sp), -thr[:, 0])
    elif (thr := _cols(sp, ["thrust"])) is not None:
        fields["thrust_sp"] = _series(times(sp), thr[:, 0])
    av = _dataset(ulog, "vehicle_angular_velocity")
    if (w := _cols(av, [f"xyz[{i}]" for i in range(3)])) is not None:
        fields["omega_b"] = _series(times(av), vec_frd_to_flu(w))
    elif (w := _cols(att, ["rollspeed", "pitchspeed", "yawspeed"])) is not None:
        fields["omega_b"] = _series(times(att), vec_frd_to_flu(w))
    sc = _dataset(ulog, "sensor_combined")
    if (acc := _cols(sc, [f"accelerometer_m_s2[{i}]" for i in range(3)])) is not None:
        fields["specific_force_b"] = _series(times(sc), vec_frd_to_flu(acc))
    am = _dataset(ulog, "actuator_motors")
    ao = _dataset(ulog, "actuator_outputs")
    if (u := _cols(am, [f"control[{i}]" for i in range(4)])) is not None:
        fields["motor_command"] = _series(times(am), np.nan_to_num(u, nan=0.0))
    elif (u := _cols(ao, [f"output[{i}]" for i in range(4)])) is not None and np.nanmax(u) > 100:
        fields["motor_command"] = _series(times(ao), np.clip((u - 1000.0) / 1000.0, 0.0, 1.0))
    ts = _dataset(ulog, "trajectory_setpoint")
    pos_sp = _cols(ts, [f"position[{i}]" for i in range(3)])
    if pos_sp is None:
        ts = _dataset(ulog, "vehicle_local_position_setpoint")
        pos_sp = _cols(ts, ["x", "y", "z"])
    if pos_sp is not None:
        fields["position_sp_w"] = _series(times(ts), vec_ned_to_enu(pos_sp))
    ht = _dataset(ulog, "hover_thrust_estimate")
    if (h := _cols(ht, ["hover_thrust"])) is not None:
        fields["hover_thrust"] = _series(times(ht), h[:, 0])
    st = _dataset(ulog, "vehicle_status")
    modes: list[ModeChange] = []
    if (a := _cols(st, ["arming_state"])) is not None:
        fields["armed"] = _series(times(st), (a[:, 0] == 2).astype(float))
    if (nav := _cols(st, ["nav_state"])) is not None:
        last = None
        for t_i, n_i in zip(times(st), nav[:, 0].astype(int), strict=True):
            if n_i != last:
                modes.append(ModeChange(t_s=float(t_i), mode=NAV_STATES.get(n_i, f"nav_{n_i}")))
                last = n_i
    ld = _dataset(ulog, "vehicle_land_detected")
    if (lnd := _cols(ld, ["landed"])) is not None:
        fields["landed"] = _series(times(ld), lnd[:, 0])
    params = {k: float(v) for k, v in ulog.initial_parameters.items() if isinstance(v, int | float)}
    return FlightLog(
        source=p.name,
        format=LogFormat.ULOG,
        duration_s=(float(ulog.last_timestamp) - t_start) * 1e-6,
        topics=tuple(topics),
        modes=tuple(modes),
        parameters=params,
        **fields,
    )
