"""Identification from drive logs: physics round trips (simulate -> synthetic log with
sensor noise and a wheel-speed bias -> identify_log recovers K and F0 within their 95 %
intervals) for a straight run, a curved run and a run in which wheels stick; CSV files and
ROS 2 bags (sqlite3 and MCAP, written here with rosbags) read back and identified."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mecanum import SURFACE_PRESETS, TorqueSchedule, paper_table_1, simulate
from mecanum.cli import main
from mecanum.errors import UserInputError
from mecanum.identify import (
    DriveLog,
    NotIdentifiableWarning,
    identify_log,
    read_log_csv,
    read_ros2_bag,
)
from mecanum.identify.synthetic import LOG_RATE_BIAS_RAD_S, synthetic_log
from mecanum.surface import load_surface_library

VEH = paper_table_1()
FLOOR = SURFACE_PRESETS["concrete"]
TRUE = {"rolling_K_s_per_m": FLOOR.rolling_K_s_per_m, "rolling_F0": FLOOR.rolling_F0}


def _steps(times, torques) -> TorqueSchedule:
    """A schedule of constant stretches: torques[k] from times[k] to times[k + 1]."""
    t, m = [], []
    for k, q in enumerate(torques):
        t += [times[k], times[k + 1]]
        m += [q, q]
    return TorqueSchedule(np.array(t, float), np.array(m, float))


STRAIGHT = _steps([0, 20, 40, 60], [[0.1] * 4, [0.15] * 4, [0.0] * 4])
# left wheels harder, then right wheels harder, then equal: turns both ways
CURVED = _steps([0, 20, 40, 60], [[0.12, 0.08, 0.12, 0.08], [0.06, 0.14, 0.06, 0.14], [0.1] * 4])
# diagonal (wheels 1 and 4 at rest, held by stiction, while 2 and 3 roll), then torques
# below breakaway (F0 P R = 0.075 N m): the vehicle stops and is held, then restarts
STICK = _steps([0, 15, 30, 42, 60], [[0.12] * 4, [0.0, 0.2, 0.2, 0.0], [0.03] * 4, [0.11] * 4])


def _check(estimates, truth=TRUE):
    by = {e.coefficient: e for e in estimates}
    for name, value in truth.items():
        e = by[name]
        assert e.method == "drive-log" and e.has_ci
        assert e.contains(value), (name, e.estimate, e.ci_low, e.ci_high, value)
        assert abs(e.estimate / value - 1) < (0.05 if name.startswith("wheel") else 0.01), name
        assert e.extra["converged"]
    return by


@pytest.mark.parametrize(("schedule", "seed"), [(STRAIGHT, 0), (CURVED, 0)])
def test_round_trip_straight_and_curved(schedule, seed):
    log, truth = synthetic_log(VEH, FLOOR, schedule, 60.0, 100.0, seed=seed)
    if schedule is CURVED:  # it does turn: yaw rates of both signs
        assert truth.omega.max() > 0.3 and truth.omega.min() < -0.3
    by = _check(identify_log(log, VEH, "concrete"))
    fit = by["rolling_F0"].extra["fit"]
    # the common part of the wheel-speed bias is recovered (its lateral pattern shares the
    # fit with the drift that the logged-torque noise causes)
    assert abs(fit.speed_offsets_rad_s.mean() - np.mean(LOG_RATE_BIAS_RAD_S)) < 0.02
    assert fit.residual_rms.max() < 0.3  # rad/s; sensor noise 0.05, drift the rest


def test_round_trip_with_sticking_wheels():
    log, truth = synthetic_log(VEH, FLOOR, STICK, 60.0, 100.0, seed=0)
    diag = (truth.t > 20) & (truth.t < 30)
    assert (
        np.abs(truth.wheel_rates[diag][:, [0, 3]]).max()
        < 0.01 * truth.wheel_rates[diag][:, 1].min()
    )  # wheels 1 and 4 rest while 2 and 3 roll
    assert truth.stuck[(truth.t > 38) & (truth.t < 42)].all()  # held at rest
    # the starts and stops also show the wheels' spin inertia (paper Table 1 + our disc)
    j1 = float(VEH.spin_inertias_kgm2[0])
    _check(
        identify_log(log, VEH, "concrete", fit_spin_inertia=True),
        {**TRUE, "wheel_spin_inertia_kgm2": j1},
    )


def test_log_at_one_speed_is_not_identifiable():
    tr = simulate(VEH, FLOOR, [0.1] * 4, 40.0, 1e-3, record_every=10)
    keep = tr.t >= 25.0  # within 3 % of the steady speed
    rng = np.random.default_rng(1)
    log = DriveLog(
        t=tr.t[keep],
        torques=tr.torques[keep],
        wheel_rates=tr.wheel_rates[keep] + rng.normal(0, 0.05, (keep.sum(), 4)),
    )
    with pytest.warns(NotIdentifiableWarning, match="one speed") as rec:
        identify_log(log, VEH, "concrete")
    assert {w.message.coefficient for w in rec} >= set(TRUE)
    assert all("two or more speeds" in str(w.message) for w in rec)


def test_trajectory_csv_is_a_log_and_the_cli_writes_the_library(tmp_path, capsys):
    tr = simulate(VEH, FLOOR, STRAIGHT, 60.0, 1e-3, record_every=20)
    path = tr.to_csv(tmp_path / "trajectory.csv")
    log = read_log_csv(path)
    assert log.twist is not None and log.pose is not None
    out = tmp_path / "out"
    rc = main(["identify-log", str(path), "--out", str(out), "--surface", "lab", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    table = pd.read_csv(out / "coefficients.csv")
    assert list(table.columns[:9]) == [
        "surface", "method", "direction", "coefficient", "estimate", "std_error",
        "ci_low", "ci_high", "n",
    ]  # fmt: skip
    k = table.set_index("coefficient").loc["rolling_K_s_per_m"]
    assert k["ci_low"] <= FLOOR.rolling_K_s_per_m <= k["ci_high"]
    lib = load_surface_library(out / "surfaces.toml")
    assert abs(lib["lab"].rolling_F0 / FLOOR.rolling_F0 - 1) < 1e-3
    assert "preset 'concrete'" in lib["lab"].provenance["all"]
    fit = pd.read_csv(out / "log_fit.csv")
    assert {"t_s", "phi_dot_1_rad_s", "phi_dot_fit_1_rad_s"} <= set(fit.columns)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("t,I_1,I_2,I_3,I_4,phi_dot_1,phi_dot_2,phi_dot_3,phi_dot_4\n", "motor model"),
        ("t,M_1,M_2,M_3,phi_dot_1,phi_dot_2,phi_dot_3,phi_dot_4\n", "column M_4"),
        ("t,M_1,M_2,M_3,M_4,phi_dot_1,phi_dot_2,phi_dot_3,phi_dot_4,vx\n", "column vy"),
    ],
)
def test_bad_csv_logs_exit_2_with_one_line(tmp_path, capsys, text, fragment):
    path = tmp_path / "log.csv"
    path.write_text(text + "0" + ",0" * (text.count(",")) + "\n")
    out = tmp_path / "out"
    assert main(["identify-log", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err and not out.exists()


def test_csv_time_going_backwards_names_the_line(tmp_path):
    rows = ["t,M_1,M_2,M_3,M_4,phi_dot_1,phi_dot_2,phi_dot_3,phi_dot_4"]
    rows += [
        f"{t},0,0,0,0,0,0,0,0" for t in [0.0, 0.1, 0.2, 0.15] + [0.3 + 0.1 * k for k in range(30)]
    ]
    path = tmp_path / "log.csv"
    path.write_text("\ufeff" + "\n".join(rows) + "\n")  # with a byte-order mark (Excel)
    with pytest.raises(UserInputError, match=r"log.csv:5: column t = '0.15'"):
        read_log_csv(path)


# ---- ROS 2 bags -----------------------------------------------------------------------------
JOINTS = ["fl_wheel", "fr_wheel", "rl_wheel", "rr_wheel"]


def _write_bag(path, log: DriveLog, truth, storage: str, odometry: bool, signs):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]

    def header(t: float):
        ns = int(round((1_700_000_000 + t) * 1e9))
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base_link")

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    sg = np.asarray(signs, float)
    # message order differs from the wheel order and holds one more joint
    order = [2, 0, 3, 1]
    names = [JOINTS[i] for i in order] + ["lift"]
    with Writer(path, version=9, storage_plugin=plugin) as w:
        js = w.add_connection("/wheels/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        od = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=store)
        for k, t in enumerate(log.t):
            stamp = int(round((1_700_000_000 + t) * 1e9))
            msg = T["sensor_msgs/msg/JointState"](
                header=header(t), name=names,
                position=np.zeros(5),
                velocity=np.append((log.wheel_rates[k] * sg)[order], 0.0),
                effort=np.append((log.torques[k] * sg)[order], 3.0),
            )  # fmt: skip
            w.write(js, stamp, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            if odometry and k % 2 == 0:  # odometry at half the rate
                V3, P = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"]
                psi = truth.psi[k]
                q = T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=np.sin(psi / 2), w=np.cos(psi / 2)
                )
                pose = T["geometry_msgs/msg/Pose"](
                    position=P(x=truth.X[k], y=truth.Y[k], z=0.0), orientation=q
                )
                tw = T["geometry_msgs/msg/Twist"](
                    linear=V3(x=truth.vx[k], y=truth.vy[k], z=0.0),
                    angular=V3(x=0.0, y=0.0, z=truth.omega[k]),
                )
                cov = np.zeros(36)
                o = T["nav_msgs/msg/Odometry"](
                    header=header(t), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=cov),
                )  # fmt: skip
                w.write(od, stamp, store.serialize_cdr(o, "nav_msgs/msg/Odometry"))


@pytest.mark.parametrize(("storage", "odometry"), [("sqlite3", False), ("mcap", True)])
def test_ros2_bag_round_trip(tmp_path, storage, odometry):
    pytest.importorskip("rosbags")
    schedule = _steps([0, 10, 20, 30], [[0.1] * 4, [0.15] * 4, [0.0] * 4])
    log, truth = synthetic_log(VEH, FLOOR, schedule, 30.0, 50.0, seed=3, dt_s=1e-3)
    signs = [1, -1, 1, -1]  # right-hand joints mirrored, as on many robots
    bag = tmp_path / "bag"
    _write_bag(bag, log, truth, storage, odometry, signs)
    back = read_ros2_bag(bag, joint_topic="/wheels/joint_states", joints=JOINTS, signs=signs)
    n = back.t.size
    assert n >= log.t.size - 1
    k0 = int(np.argmin(np.abs(log.t - (back.t[0] - back.t[0]))))
    np.testing.assert_allclose(back.wheel_rates, log.wheel_rates[k0 : k0 + n], atol=1e-12)
    np.testing.assert_allclose(back.torques, log.torques[k0 : k0 + n], atol=1e-12)
    assert (back.twist is not None) == odometry
    if odometry:
        np.testing.assert_allclose(back.twist[::2], truth.twist[k0 : k0 + n : 2], atol=1e-9)
    out = tmp_path / "out"
    rc = main([
        "identify-log", str(bag), "--out", str(out), "--surface", "lab", "--quiet",
        "--joint-topic", "/wheels/joint_states", "--joints", ",".join(JOINTS),
        "--joint-signs", "1,-1,1,-1",
    ])  # fmt: skip
    assert rc == 0
    table = pd.read_csv(out / "coefficients.csv").set_index("coefficient")
    for name, value in TRUE.items():
        assert table.loc[name, "ci_low"] <= value <= table.loc[name, "ci_high"], name


def test_bag_with_a_missing_joint_exits_2(tmp_path, capsys):
    pytest.importorskip("rosbags")
    log, truth = synthetic_log(VEH, FLOOR, [0.1] * 4, 1.0, 50.0, seed=0)
    bag = tmp_path / "bag"
    _write_bag(bag, log, truth, "sqlite3", False, [1, 1, 1, 1])
    rc = main(["identify-log", str(bag), "--out", str(tmp_path / "o"),
               "--joint-topic", "/wheels/joint_states"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "front_left_wheel_joint" in err
    rc = main(["identify-log", str(bag), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "/joint_states" in err and "/wheels/joint_states" in err


def test_log_of_a_vehicle_that_never_moved_is_not_identifiable():
    tr = simulate(VEH, FLOOR, [0.05] * 4, 10.0, 1e-3, record_every=10)  # below breakaway
    assert tr.stuck.all()
    rng = np.random.default_rng(0)
    log = DriveLog(t=tr.t, torques=tr.torques,
                   wheel_rates=rng.normal(0, 0.05, tr.wheel_rates.shape))  # fmt: skip
    with pytest.warns(NotIdentifiableWarning, match="never moved"):
        identify_log(log, VEH, "concrete")


def test_cli_prints_the_identifiability_warning_of_a_one_speed_log(tmp_path, capsys):
    tr = simulate(VEH, FLOOR, [0.1] * 4, 40.0, 1e-3, record_every=10)
    keep = tr.t >= 25.0
    rng = np.random.default_rng(2)
    df = pd.DataFrame({"t": tr.t[keep]})
    for i in range(4):
        df[f"M_{i + 1}"] = tr.torques[keep, i]
        df[f"phi_dot_{i + 1}"] = tr.wheel_rates[keep, i] + rng.normal(0, 0.05, keep.sum())
    path = tmp_path / "steady.csv"
    df.to_csv(path, index=False)
    # --force: in the flat valley of such a log the optimiser may also stop unconverged
    # (then, without --force, the library is refused as well)
    rc = main(["identify-log", str(path), "--out", str(tmp_path / "out"), "--quiet", "--force"])
    err = capsys.readouterr().err
    warned = [x for x in err.splitlines() if x.startswith("warning:")]
    assert rc == 0 and len(warned) == 2 and all("one speed" in x for x in warned)
