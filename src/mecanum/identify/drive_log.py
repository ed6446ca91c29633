"""Drive logs: what a vehicle's own sensors recorded while it drove (wheel torques and wheel
speeds, optionally odometry), read from a CSV file or a ROS 2 bag.

CSV: the column names of ``trajectory.csv`` (SI units in the names, :mod:`mecanum.columns`;
the bare names of files written before, ``t``, ``M_1``, ``vx``, are accepted too, but not
both for one quantity), one row per sample, any sample rate (irregular too); other columns
are ignored, so a ``trajectory.csv`` written by ``mecanum simulate`` is itself a log.

================================  =========================================================
column (or bare name)             meaning
================================  =========================================================
t_s (t)                           time [s], strictly increasing
M_1_Nm .. M_4_Nm (M_1 .. M_4)     wheel torques [N m] (wheels 1 FL, 2 FR, 3 RL, 4 RR;
                                  positive rolls the wheel forward)
phi_dot_1_rad_s .. (phi_dot_1 ..) wheel speeds [rad/s] (positive rolls the wheel forward)
vx_m_s, vy_m_s, omega_rad_s       optional: body twist from odometry [m/s, m/s, rad/s]
X_m, Y_m, psi_rad                 optional: pose from odometry [m, m, rad]
================================  =========================================================

Motor currents instead of torques need a motor model (torque constant, gearing, losses),
which the project does not have yet: such a log is refused with a message that says so.

ROS 2 bag (a directory with ``metadata.yaml``; sqlite3 or MCAP storage), read with the
``rosbags`` library (extra ``ros``): ``sensor_msgs/msg/JointState`` on ``joint_topic``
(``effort`` -> M_i [N m], ``velocity`` -> phi_dot_i [rad/s], the four joints named in
``joints`` in wheel order 1..4, each multiplied by its entry of ``signs`` so that positive
rolls forward), time from ``header.stamp`` (the bag's receive time where the stamp is zero);
optionally ``nav_msgs/msg/Odometry`` on ``odom_topic`` (twist in the child frame -> vx, vy,
omega; pose -> X, Y, yaw psi), interpolated onto the joint-state times.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import UserInputError

TORQUE_COLUMNS = C.TORQUES
RATE_COLUMNS = C.WHEEL_RATES
TWIST_COLUMNS = C.TWIST
POSE_COLUMNS = C.POSE
#: Column names that look like motor currents (refused: no motor model yet).
CURRENT_COLUMNS = tuple(f"I_{i}" for i in range(1, 5)) + tuple(f"current_{i}" for i in range(1, 5))
#: Fewest samples we fit (our choice: with 2-3 coefficients and four offsets, fewer
#: samples give no useful interval).
MIN_SAMPLES = 20

#: Default ROS 2 names (our choice: those of common Mecanum drive controllers).
DEFAULT_JOINT_TOPIC = "/joint_states"
DEFAULT_ODOM_TOPIC = "/odom"
DEFAULT_JOINTS = (
    "front_left_wheel_joint",
    "front_right_wheel_joint",
    "rear_left_wheel_joint",
    "rear_right_wheel_joint",
)


@dataclass(frozen=True)
class DriveLog:
    """A drive log, SI units, samples along the first axis.

    Attributes:
        t: sample times (n,) [s], strictly increasing.
        torques: wheel torques (n, 4) [N m].
        wheel_rates: wheel speeds (n, 4) [rad/s].
        twist: odometry body twist (n, 3) (vx, vy [m/s], omega [rad/s]) or None.
        pose: odometry pose (n, 3) (X, Y [m], psi [rad]) or None.
        source: where it came from (file name), for messages.
    """

    t: np.ndarray
    torques: np.ndarray
    wheel_rates: np.ndarray
    twist: np.ndarray | None = None
    pose: np.ndarray | None = None
    source: str = "<log>"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, float)
        n = t.size
        if t.ndim != 1 or n < MIN_SAMPLES:
            raise UserInputError(
                "number of samples", n, f"at least {MIN_SAMPLES}", where=self.source
            )
        bad = np.flatnonzero(~(np.diff(t) > 0))
        if bad.size or not np.all(np.isfinite(t)):
            k = int(bad[0]) + 1 if bad.size else int(np.flatnonzero(~np.isfinite(t))[0])
            raise UserInputError(
                "t",
                float(t[k]),
                "finite, strictly increasing times",
                where=f"{self.source}: sample {k}",
            )
        object.__setattr__(self, "t", t)
        for name in ("torques", "wheel_rates", "twist", "pose"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.asarray(a, float)
            width = 4 if name in ("torques", "wheel_rates") else 3
            if a.shape != (n, width):
                raise UserInputError(
                    name, list(a.shape), f"shape ({n}, {width})", where=self.source
                )
            if not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])
                raise UserInputError(
                    name, a[k].tolist(), "finite numbers", where=f"{self.source}: sample {k}"
                )
            object.__setattr__(self, name, a)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def median_interval_s(self) -> float:
        """Median sample interval [s]."""
        return float(np.median(np.diff(self.t)))


# ---- CSV ---------------------------------------------------------------------------------
def parse_log_csv_text(text: str, file: str = "<csv>") -> DriveLog:
    """A :class:`DriveLog` from CSV text (see the module doc)."""
    try:
        df = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise UserInputError("file", file, f"a CSV table ({str(e).splitlines()[0]})") from None
    df.columns = [str(c).strip() for c in df.columns]
    found = C.resolve_columns(
        df.columns, (C.T, *TORQUE_COLUMNS, *RATE_COLUMNS, *TWIST_COLUMNS, *POSE_COLUMNS), file
    )
    df = df.rename(columns={old: new for new, old in found.items()})
    cols = set(df.columns)
    if not set(TORQUE_COLUMNS) <= cols and cols & set(CURRENT_COLUMNS):
        raise UserInputError(
            "columns",
            ", ".join(sorted(cols & set(CURRENT_COLUMNS))),
            "wheel torques M_1..M_4 [N m]: motor currents need a motor model, which this "
            "version does not have",
            where=file,
        )
    for c in (C.T, *TORQUE_COLUMNS, *RATE_COLUMNS):
        if c not in cols:
            raise UserInputError(
                f"column {c}", "(missing)", "a column of the header (t_s, M_1_Nm..M_4_Nm, "
                "phi_dot_1_rad_s..phi_dot_4_rad_s required; or the bare names t, M_1, "
                "phi_dot_1, ...)", where=file,
            )  # fmt: skip
    for group in (TWIST_COLUMNS, POSE_COLUMNS):
        present = [c for c in group if c in cols]
        if present and len(present) != len(group):
            missing = [c for c in group if c not in cols][0]
            raise UserInputError(
                f"column {missing}", "(missing)", f"all of {', '.join(group)} or none", where=file
            )

    def numbers(c: str) -> np.ndarray:
        raw = df[c].str.strip()
        x = pd.to_numeric(raw, errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            k = int(bad[0])
            raise UserInputError(
                f"column {found.get(c, c)}",
                raw.iloc[k],
                "a finite number",
                where=f"{file}:{k + 2}",
            )
        return x

    def block(names: Sequence[str]) -> np.ndarray | None:
        if not set(names) <= cols:
            return None
        return np.stack([numbers(c) for c in names], axis=1)

    t = numbers(C.T)
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise UserInputError(
            f"column {found.get(C.T, C.T)}",
            df[C.T].iloc[k].strip(),
            "times strictly increasing",
            where=f"{file}:{k + 2}",
        )
    return DriveLog(
        t=t,
        torques=block(TORQUE_COLUMNS),
        wheel_rates=block(RATE_COLUMNS),
        twist=block(TWIST_COLUMNS),
        pose=block(POSE_COLUMNS),
        source=file,
    )


def read_log_csv(path: str | Path) -> DriveLog:
    """Read a CSV drive log (UTF-8, with or without a byte-order mark)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        raise UserInputError(
            "LOG", str(path), "an existing CSV file or ROS 2 bag directory"
        ) from None
    except UnicodeDecodeError:
        raise UserInputError("LOG", str(path), "a UTF-8 CSV file") from None
    except OSError as e:  # unreadable: permissions, a symlink loop, ...
        raise UserInputError("LOG", str(path), f"a readable file ({e.strerror})") from None
    return parse_log_csv_text(text, path.name)


# ---- ROS 2 bags --------------------------------------------------------------------------
def _yaw(qx: float, qy: float, qz: float, qw: float) -> float:
    """Yaw of a unit quaternion (rotation about z first in the ZYX convention) [rad]."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _stamp(msg: object, fallback_ns: int) -> float:
    st = msg.header.stamp  # type: ignore[attr-defined]
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return (ns if ns > 0 else fallback_ns) * 1e-9


def read_ros2_bag(
    path: str | Path,
    joint_topic: str = DEFAULT_JOINT_TOPIC,
    joints: Sequence[str] = DEFAULT_JOINTS,
    odom_topic: str | None = DEFAULT_ODOM_TOPIC,
    signs: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
) -> DriveLog:
    """Read a ROS 2 bag directory (sqlite3 or MCAP) into a :class:`DriveLog` (module doc).

    Args:
        joint_topic: topic of the ``sensor_msgs/msg/JointState`` messages.
        joints: the joint names of wheels 1..4 (FL, FR, RL, RR).
        odom_topic: topic of ``nav_msgs/msg/Odometry`` (used if present; None: ignore).
        signs: +1 or -1 per wheel, multiplying effort and velocity, so that positive rolls
            the wheel forward (right-hand wheels often have mirrored joint axes).
    """
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # pragma: no cover - the extra is missing
        raise UserInputError(
            "LOG", str(path), "a CSV log (reading ROS 2 bags needs `pip install mecanum[ros]`)"
        ) from None
    path = Path(path)
    if len(joints) != 4:
        raise UserInputError("--joints", ",".join(joints), "four joint names (wheels 1..4)")
    sg = np.asarray(signs, float)
    if sg.shape != (4,) or not np.all(np.abs(sg) == 1.0):
        raise UserInputError("--joint-signs", list(signs), "four values, each +1 or -1")
    store = get_typestore(Stores.ROS2_HUMBLE)
    t: list[float] = []
    eff: list[list[float]] = []
    vel: list[list[float]] = []
    odo_t: list[float] = []
    odo: list[list[float]] = []
    try:
        with AnyReader([path], default_typestore=store) as reader:
            topics = {c.topic: c.msgtype for c in reader.connections}
            if joint_topic not in topics:
                raise UserInputError(
                    "--joint-topic",
                    joint_topic,
                    f"a topic of the bag ({', '.join(sorted(topics))})",
                )
            if topics[joint_topic] != "sensor_msgs/msg/JointState":
                raise UserInputError(
                    "--joint-topic",
                    joint_topic,
                    f"a sensor_msgs/msg/JointState topic, not {topics[joint_topic]}",
                )
            use_odom = bool(odom_topic) and odom_topic in topics
            if use_odom and topics[odom_topic] != "nav_msgs/msg/Odometry":
                raise UserInputError(
                    "--odom-topic",
                    odom_topic,
                    f"a nav_msgs/msg/Odometry topic, not {topics[odom_topic]}",
                )
            wanted = [
                c
                for c in reader.connections
                if c.topic == joint_topic or (use_odom and c.topic == odom_topic)
            ]
            for conn, stamp_ns, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == joint_topic:
                    names = list(msg.name)
                    try:
                        idx = [names.index(j) for j in joints]
                    except ValueError:
                        missing = [j for j in joints if j not in names][0]
                        raise UserInputError(
                            "--joints", missing, f"a joint of {joint_topic} ({', '.join(names)})"
                        ) from None
                    e = np.asarray(msg.effort, float)
                    v = np.asarray(msg.velocity, float)
                    if e.size != len(names) or v.size != len(names):
                        raise UserInputError(
                            f"{joint_topic} effort/velocity", f"{e.size}/{v.size} values",
                            f"one per joint ({len(names)}): the log needs efforts and velocities",
                        )  # fmt: skip
                    t.append(_stamp(msg, stamp_ns))
                    eff.append((e[idx] * sg).tolist())
                    vel.append((v[idx] * sg).tolist())
                else:
                    tw = msg.twist.twist
                    ps = msg.pose.pose
                    q = ps.orientation
                    odo_t.append(_stamp(msg, stamp_ns))
                    odo.append([tw.linear.x, tw.linear.y, tw.angular.z, ps.position.x,
                                ps.position.y, _yaw(q.x, q.y, q.z, q.w)])  # fmt: skip
    except AnyReaderError as e:
        raise UserInputError("LOG", str(path), f"a readable ROS 2 bag ({e})") from None
    if not t:
        raise UserInputError(f"{joint_topic} messages", 0, "at least one JointState message")
    tt = np.asarray(t)
    order = np.argsort(tt, kind="stable")
    tt = tt[order]
    keep = np.concatenate([[True], np.diff(tt) > 0])  # a repeated stamp: first message
    sel = order[keep]
    tt = tt[keep]
    torques = np.asarray(eff)[sel]
    rates = np.asarray(vel)[sel]
    twist = pose = None
    if odo:
        ot = np.asarray(odo_t)
        oo = np.asarray(odo)[np.argsort(ot, kind="stable")]
        ot = np.sort(ot)
        inside = (tt >= ot[0]) & (tt <= ot[-1])
        tt, torques, rates = tt[inside], torques[inside], rates[inside]
        cols = [np.interp(tt, ot, oo[:, j]) for j in range(5)]
        psi = np.interp(tt, ot, np.unwrap(oo[:, 5]))
        twist = np.stack(cols[:3], axis=1)
        pose = np.stack([cols[3], cols[4], psi], axis=1)
    return DriveLog(
        t=tt, torques=torques, wheel_rates=rates, twist=twist, pose=pose, source=path.name
    )


def load_drive_log(path: str | Path, **bag_options: object) -> DriveLog:
    """A CSV file or a ROS 2 bag directory (with ``metadata.yaml``) as a :class:`DriveLog`;
    ``bag_options`` go to :func:`read_ros2_bag`."""
    path = Path(path)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise UserInputError(
                "LOG", str(path), "a CSV file or a ROS 2 bag directory (with metadata.yaml)"
            )
        return read_ros2_bag(path, **bag_options)  # type: ignore[arg-type]
    return read_log_csv(path)
