r"""Read the CSV exported by ETH's data-driven-dynamics pipeline into a FlightLog.

Columns (that project's ``resources/quadrotor_model.csv``): ``timestamp`` [us], ``u0``-``u3``
motor PWM [1000-2000 us] in PX4 order, ``vx vy vz`` [m/s] NED, ``q0``-``q3`` attitude scalar-first
(FRD -> NED), ``ang_vel_x/y/z`` [rad/s] FRD, ``acc_b_x/y/z`` specific force [m/s^2] FRD and
optionally ``landed``. Other columns are ignored. The CSV holds no position: ``position_w`` is
the integral of the velocity from 0 (a path for replay, not a measured position).

Example (ten rows of a level hover):
    >>> import tempfile, pathlib
    >>> head = ",".join(REQUIRED_COLUMNS)
    >>> row = "{t},1500,1500,1500,1500,0,0,0,1,0,0,0,0,0,0,0,0,-9.81"
    >>> text = head + "\n" + "\n".join(row.format(t=10000 * i) for i in range(10))
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "hover.csv"
    >>> _ = path.write_text(text)
    >>> log = read_eth_csv(path)
    >>> float(log.specific_force_b.values[0, 2]), log.motor_command.values[0].tolist()
    (9.81, [0.5, 0.5, 0.5, 0.5])
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from l1track.logs.flightlog import FlightLog, LogFormat, Series, TopicInfo
from l1track.logs.frames import quat_ned_frd_to_enu_flu, vec_frd_to_flu, vec_ned_to_enu
from l1track.validation import ConfigError, FieldProblem

__all__ = ["REQUIRED_COLUMNS", "read_eth_csv"]

REQUIRED_COLUMNS = (
    "timestamp",
    "u0",
    "u1",
    "u2",
    "u3",
    "vx",
    "vy",
    "vz",
    "q0",
    "q1",
    "q2",
    "q3",
    "ang_vel_x",
    "ang_vel_y",
    "ang_vel_z",
    "acc_b_x",
    "acc_b_y",
    "acc_b_z",
)


def read_eth_csv(path: str | Path) -> FlightLog:
    """Read an ETH data-driven-dynamics CSV (library frames, SI, t = 0 at the first row).

    Args:
        path: the CSV file.

    Returns:
        The FlightLog (velocity, attitude, rates, specific force, motor commands, landed).

    Raises:
        ConfigError: missing columns, non-numeric values, fewer than 10 rows, or time not
            increasing.
    """
    p = Path(path)
    try:
        with open(p, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(FieldProblem(str(p), type(err).__name__, "unreadable CSV")) from None
    if not rows:
        raise ConfigError(FieldProblem(str(p), "empty", "must be a CSV with a header row"))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise ConfigError(
            FieldProblem(str(p), f"missing columns {missing}", f"needs {list(REQUIRED_COLUMNS)}")
        )
    wanted = [*REQUIRED_COLUMNS, *(["landed"] if "landed" in header else [])]
    idx = [header.index(c) for c in wanted]
    try:
        data = np.array([[float(r[i]) for i in idx] for r in rows[1:] if r], dtype=np.float64)
    except (ValueError, IndexError):
        raise ConfigError(
            FieldProblem(str(p), "non-numeric row", "every row needs numbers in those columns")
        ) from None
    if data.shape[0] < 10 or not np.all(np.isfinite(data)):
        raise ConfigError(
            FieldProblem(str(p), f"{data.shape[0]} rows", "needs >= 10 rows of finite numbers")
        )
    col = {c: data[:, i] for i, c in enumerate(wanted)}
    t = (col["timestamp"] - col["timestamp"][0]) * 1e-6
    if np.any(np.diff(t) <= 0.0):
        raise ConfigError(FieldProblem(f"{p}: timestamp", "not increasing", "must increase"))

    def stack(*names: str) -> np.ndarray:
        return np.stack([col[n] for n in names], axis=-1)

    vel = vec_ned_to_enu(stack("vx", "vy", "vz"))
    dt = np.diff(t)
    pos = np.zeros_like(vel)
    pos[1:] = np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt[:, None], axis=0)
    pwm = stack("u0", "u1", "u2", "u3")
    fields: dict[str, Any] = {
        "velocity_w": Series(t_s=t, values=vel),
        "position_w": Series(t_s=t, values=pos),
        "quat_wb": Series(t_s=t, values=quat_ned_frd_to_enu_flu(stack("q0", "q1", "q2", "q3"))),
        "omega_b": Series(t_s=t, values=vec_frd_to_flu(stack(*(f"ang_vel_{a}" for a in "xyz")))),
        "specific_force_b": Series(
            t_s=t, values=vec_frd_to_flu(stack(*(f"acc_b_{a}" for a in "xyz")))
        ),
        "motor_command": Series(t_s=t, values=np.clip((pwm - 1000.0) / 1000.0, 0.0, 1.0)),
    }
    if "landed" in col:
        fields["landed"] = Series(t_s=t, values=col["landed"])
    rate = float((t.size - 1) / (t[-1] - t[0]))
    topics = tuple(
        TopicInfo(name=name, instance=0, samples=int(t.size), rate_hz=rate)
        for name in ("u0-u3", "vx vy vz", "q0-q3", "ang_vel_*", "acc_b_*", "landed")
        if name != "landed" or "landed" in col
    )
    return FlightLog(
        source=p.name,
        format=LogFormat.ETH_CSV,
        duration_s=float(t[-1]),
        topics=topics,
        **fields,
    )
