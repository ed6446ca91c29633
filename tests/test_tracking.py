"""Closed-loop tracking: reference geometry, loop equivalence, accuracy bounds, CLI errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from mecanum import paper_table_1, simulate, surface_preset
from mecanum.cli import main
from mecanum.control import trajectories as T
from mecanum.errors import UserInputError
from mecanum.tracking import (
    PIDGains,
    TrackingController,
    load_tracking_scenario,
    run_tracking,
    track,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
VEH = paper_table_1()
CONCRETE = surface_preset("concrete")


# ---- reference geometry ---------------------------------------------------------------
def test_circle_projection_matches_the_closed_form():
    c = T.circle(2.0)  # centre (0, 2), starts at the origin heading +X, counter-clockwise
    th = np.linspace(-math.pi / 2, 3 * math.pi, 500)  # more than one lap
    r = 2.0 + 0.3 * np.sin(5 * th)
    p = c.project(r * np.cos(th), 2.0 + r * np.sin(th))
    np.testing.assert_allclose(p["e"], 2.0 - r, atol=5e-6)  # inside = left of a CCW circle
    np.testing.assert_allclose(p["s"], 2.0 * (th + math.pi / 2), atol=1e-3)  # laps unwrapped
    np.testing.assert_allclose(p["kappa"], 0.5, atol=1e-9)
    np.testing.assert_allclose(np.cos(p["psi_ref"] - (th + math.pi / 2)), 1.0, atol=1e-6)


def test_sinusoid_projection_matches_scipy_nearest_point():
    s = T.sinusoid(0.5, 5.0, 20.0)
    rng = np.random.default_rng(1)
    a, k = 0.5, 2 * math.pi / 5.0
    for _ in range(20):
        px, py = rng.uniform(1.0, 19.0), rng.uniform(-0.8, 0.8)
        res = minimize_scalar(
            lambda u, px=px, py=py: (u - px) ** 2 + (a * math.sin(k * u) - py) ** 2,
            bounds=(px - 0.9, px + 0.9),
            method="bounded",
            options={"xatol": 1e-10},
        )
        u = res.x
        dist = math.sqrt(res.fun)
        left = py > a * math.sin(k * u) if abs(a * k * math.cos(k * u)) < 10 else None
        e = s.project(np.array([px]), np.array([py]))["e"][0]
        assert abs(abs(e) - dist) < 1e-5
        assert (e > 0) == left


def test_figure_eight_is_followed_branch_by_branch():
    f8 = T.figure_eight(3.0, 1.5)
    # walk along the path itself, 1.5 laps (through the crossing three times)
    idx = np.arange(0, f8.table.shape[0] - 1, 7)
    x = np.concatenate([f8.x[idx], f8.x[idx]])
    y = np.concatenate([f8.y[idx], f8.y[idx]])
    p = f8.project(x, y)
    assert np.max(np.abs(p["e"])) < 1e-9
    assert np.all(np.diff(p["s"]) > 0)  # never jumps to the other branch
    assert p["s"][-1] == pytest.approx(2 * f8.length_m - 7 * f8.length_m / f8.table.shape[0], 0.01)


def test_waypoints_csv_and_errors(tmp_path):
    pts = T.read_waypoints_csv(EXAMPLES / "data" / "waypoints.csv")
    w = T.waypoints(pts)
    # the spline passes through every waypoint
    for x, y in pts:  # one global search each
        assert abs(w.project(np.array([x]), np.array([y]))["e"][0]) < 1e-5
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n1,1\n")
    with pytest.raises(UserInputError, match="header"):
        T.read_waypoints_csv(bad)
    with pytest.raises(UserInputError):
        T.waypoints(np.array([[0.0, 0.0], [0.0, 0.0]]))


# ---- closed loop ----------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["fuzzy", "pid", "fuzzy PD+I"])
def test_compiled_loop_equals_the_simulate_callable_path(kind):
    path = T.sinusoid(0.5, 5.0, 20.0)
    ctrl = TrackingController(kind=kind.split()[0])
    if kind == "fuzzy PD+I":
        ctrl = replace(ctrl, integral_gain_Nm_per_m_s=50.0)
    init = (0.0, 0.05, 0.1, 0.2, 0.0, 0.0)  # off the path, moving
    a = track(VEH, CONCRETE, path, ctrl, 3.0, 1e-3, initial=init, engine="compiled")
    b = track(VEH, CONCRETE, path, ctrl, 3.0, 1e-3, initial=init, engine="simulate")
    np.testing.assert_allclose(a.trajectory.pose, b.trajectory.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.trajectory.twist, b.trajectory.twist, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.trajectory.torques, b.trajectory.torques, rtol=0, atol=1e-12)
    assert a.metrics["rms_cross_track_m"] == pytest.approx(b.metrics["rms_cross_track_m"], 1e-9)


def test_on_a_straight_line_the_loop_leaves_the_open_loop_motion_alone():
    """Starting on a line along X, the errors stay zero and the run equals the open-loop
    simulation with 0.1 N m per wheel (independent of the controller code)."""
    path = T.line(30.0)
    res = track(VEH, CONCRETE, path, TrackingController(), 5.0, 1e-3)
    ref = simulate(VEH, CONCRETE, [0.1] * 4, 5.0, 1e-3)
    assert np.max(np.abs(res.cross_track)) < 1e-12
    np.testing.assert_allclose(res.trajectory.pose, ref.pose, atol=1e-12)
    np.testing.assert_allclose(res.arc_length, ref.X, atol=1e-12)


@pytest.fixture(scope="module")
def paper_case():
    sc = load_tracking_scenario(EXAMPLES / "track_sinusoid.toml")
    return {k: run_tracking(sc, k) for k in ("fuzzy", "pid")}


def test_paper_fig13_case_rms_after_first_wavelength_within_2_percent(paper_case):
    m = paper_case["fuzzy"].metrics
    assert m["reference"] == "sinusoid" and m["duration_s"] == pytest.approx(20.0)
    assert m["rms_cross_track_after_first_wavelength_m"] <= 0.01  # 2 % of A = 0.5 m
    assert m["max_cross_track_after_first_wavelength_m"] <= 0.02  # documented bound
    assert m["distance_along_path_m"] > 3 * 5.46  # it did cover several wavelengths
    assert not m["slip_predicted"]


def test_pid_baseline_tracks_the_paper_case(paper_case):
    m = paper_case["pid"].metrics
    assert m["rms_cross_track_after_first_wavelength_m"] <= 0.01
    assert m["controller"] == "pid"


def test_rms_metric_equals_an_independent_recomputation(paper_case):
    r = paper_case["fuzzy"]
    a = 0.5
    k = 2 * math.pi / 5.0
    tr_ = r.trajectory
    # independent nearest-point distance for a subsample, by scipy
    idx = np.arange(0, tr_.t.size, 250)
    d = []
    for i in idx:
        px, py = tr_.X[i], tr_.Y[i]
        res = minimize_scalar(
            lambda u, px=px, py=py: (u - px) ** 2 + (a * math.sin(k * u) - py) ** 2,
            bounds=(px - 0.3, px + 0.3),
            method="bounded",
            options={"xatol": 1e-10},
        )
        d.append(math.sqrt(res.fun))
    np.testing.assert_allclose(np.abs(r.cross_track[idx]), d, atol=2e-5)


# documented bounds of the other example paths (docs/controller.md), fuzzy controller
BOUNDS = {
    "track_line.toml": 0.001,
    "track_circle.toml": 0.01,
    "track_figure_eight.toml": 0.02,
    "track_waypoints.toml": 0.005,
}


@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_other_paths_within_documented_bounds(name):
    sc = load_tracking_scenario(EXAMPLES / name)
    sc = sc.model_copy(update={"duration_s": 12.0})
    res = run_tracking(sc, "fuzzy")
    assert res.metrics["rms_cross_track_after_settle_m"] <= BOUNDS[name]
    assert res.metrics["distance_along_path_m"] > 8.0


def test_offset_start_converges_to_the_line():
    sc = load_tracking_scenario(EXAMPLES / "track_line.toml")
    for kind in ("fuzzy", "pid"):
        res = run_tracking(sc, kind)
        assert res.cross_track[0] == pytest.approx(0.3, abs=1e-9)  # starts 0.3 m to the left
        assert res.metrics["max_cross_track_after_settle_m"] < 0.002


def test_pid_gains_validation():
    with pytest.raises(UserInputError):
        PIDGains(kp=-1.0)
    with pytest.raises(UserInputError):
        TrackingController(kind="lqr")
    with pytest.raises(UserInputError):
        replace(TrackingController(), torque_limits_Nm=(0.2, -0.2))


# ---- CLI ------------------------------------------------------------------------------
def _scenario(tmp_path: Path, extra: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text('duration_s = 3.0\n[reference]\ntype = "sinusoid"\n' + extra)
    return p


def test_cli_writes_every_output(tmp_path):
    sc = _scenario(tmp_path, "amplitude_m = 0.3\n")
    out = tmp_path / "out"
    assert main(["track", str(sc), "--out", str(out)]) == 0
    for f in (
        "trajectory.csv",
        "metrics.json",
        "comparison.csv",
        "path.png",
        "errors.png",
        "memberships.png",
        "control_surface.png",
    ):
        assert (out / f).is_file(), f
    m = json.loads((out / "metrics.json").read_text())
    for k in ("rms_cross_track_m", "max_cross_track_m", "rms_cross_track_after_first_wavelength_m"):
        assert k in m
    assert set(m["comparison"]) == {"fuzzy", "pid"}
    import pandas as pd

    df = pd.read_csv(out / "trajectory.csv")
    assert {"cross_track_m", "X_ref_m", "Y_ref_m", "M_1_Nm"} <= set(df.columns)


@pytest.mark.parametrize(
    "extra, needle",
    [
        ("colour = 1\n", "colour"),  # unknown key in [reference]
        ("radius_m = 2.0\n", "radius_m"),  # a key of another path type
        ('[controller]\nrules = ["IF error IS HUGE THEN d_FL IS PL"]\n', "HUGE"),
        ('[controller]\nrules = ["IF error IS LTN THEN d_FL IS VERYBIG"]\n', "VERYBIG"),
        ("[controller]\ngain = 3\n", "gain"),
        ('[controller]\n[controller.error_terms]\nXX = ["triangular", 0, 1, 2]\n', "XX"),
        ("[drive]\ntorques_Nm = [0.1, 0.1, 0.1, 0.1]\n", "drive"),
    ],
)
def test_cli_user_errors_exit_2_and_write_nothing(tmp_path, capsys, extra, needle):
    sc = _scenario(tmp_path, extra)
    out = tmp_path / "out"
    assert main(["track", str(sc), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and needle in err and "\n" not in err
    assert not out.exists()


def test_cli_bad_controller_flag(tmp_path, capsys):
    sc = _scenario(tmp_path, "")
    out = tmp_path / "out"
    assert main(["track", str(sc), "--out", str(out), "--controller", "lqr"]) == 2
    assert "lqr" in capsys.readouterr().err
    assert not out.exists()


# ---- the scenario's [controller] table really drives the controller --------------------
def _line_scenario(tmp_path: Path, controller: str) -> Path:
    p = tmp_path / "line.toml"
    p.write_text(
        'duration_s = 3.0\n[reference]\ntype = "line"\n[initial]\nY_m = 0.1\n'
        "[controller]\n" + controller
    )
    return p


def test_rules_and_scales_from_the_scenario_take_effect(tmp_path):
    base = run_tracking(load_tracking_scenario(_line_scenario(tmp_path, "")), "fuzzy")
    assert abs(base.cross_track[-1]) < 0.005  # the default controller pulls it onto the line
    zero_rules = (
        "rules = ["
        + ", ".join(
            f'"IF error IS {t} THEN d_FL IS Z AND d_FR IS Z AND d_RL IS Z AND d_RR IS Z"'
            for t in ("LPN", "LPI", "KL", "LTI", "LTN")
        )
        + "]\n"
    )
    for text in (zero_rules, "output_scale = 0.0\n"):
        res = run_tracking(load_tracking_scenario(_line_scenario(tmp_path, text)), "fuzzy")
        # no correction: the torques stay at the base (the heading term has nothing to do)
        np.testing.assert_allclose(res.trajectory.torques, 0.1, atol=1e-12)
        np.testing.assert_allclose(res.cross_track, 0.1, atol=1e-9)
    # fuzzy PD + I with the fuzzy part off: the first update sees I = 0 (base torques), the
    # second I = e T = 0.1 m x 0.01 s, so FL, RR get + k_i e T and FR, RL - k_i e T
    ki = 20.0
    text = f"output_scale = 0.0\nintegral_gain_Nm_per_m_s = {ki}\n"
    res = run_tracking(load_tracking_scenario(_line_scenario(tmp_path, text)), "fuzzy")
    t, m = res.trajectory.t, res.trajectory.torques
    np.testing.assert_allclose(m[(t > 0) & (t < 0.0105)], 0.1, atol=1e-12)
    push = ki * 0.1 * 0.01 * np.array([1.0, -1.0, -1.0, 1.0])
    second = m[(t > 0.0105) & (t < 0.0205)]
    assert second.shape == (10, 4)
    np.testing.assert_allclose(second, np.broadcast_to(0.1 + push, (10, 4)), atol=1e-12)


def test_initial_state_absolute_or_relative(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(
        'duration_s = 1.0\ninitial_at_path_start = false\n[reference]\ntype = "sinusoid"\n'
        "[initial]\nX_m = 1.0\nY_m = 2.0\n"
    )
    sc = load_tracking_scenario(p)
    path = sc.build_reference()
    np.testing.assert_allclose(sc.tracking_initial_state(path)[:3], [1.0, 2.0, 0.0])
    p.write_text('duration_s = 1.0\n[reference]\ntype = "sinusoid"\n[initial]\nY_m = 0.2\n')
    sc = load_tracking_scenario(p)
    s0 = sc.tracking_initial_state(sc.build_reference())
    assert s0[1] == pytest.approx(0.2) and s0[2] == pytest.approx(math.atan(0.5 * 2 * math.pi / 5))


def test_pid_tuner_improves_on_its_grid_start():
    from mecanum.tracking import CompiledRun, tune_pid

    run = CompiledRun(VEH, CONCRETE, T.sinusoid(0.5, 5.0, 20.0), TrackingController(), 8.0)
    gains, log = tune_pid(run, kp_max=10.0, n_nelder_mead=10)
    assert 0 <= gains.kp <= 10.0 and gains.kd >= 0 and gains.ki >= 0
    best = min(x["rms_m"] for x in log)
    assert best <= min(x["rms_m"] for x in log[:80])  # Nelder-Mead never loses the grid best
    assert best < log[0]["rms_m"]  # better than the softest grid corner


# ---- the registries: reference paths and controllers -----------------------------------
@pytest.mark.parametrize("kind", ["sinusoid", "line", "circle", "figure_eight"])
def test_toml_reference_defaults_are_the_builders_defaults(tmp_path, kind):
    p = tmp_path / "d.toml"
    p.write_text(f'duration_s = 1.0\n[reference]\ntype = "{kind}"\n')
    from_toml = load_tracking_scenario(p).build_reference()
    from_python = T.REFERENCE_PATHS[kind]()
    assert from_toml.params == from_python.params
    assert from_toml.settle_arc_length_m == from_python.settle_arc_length_m
    np.testing.assert_array_equal(from_toml.table, from_python.table)


def test_a_registered_path_type_is_reachable_from_toml(tmp_path, monkeypatch):
    def offset_line(
        offset_m: float = 0.25, length_m: float = 10.0, heading_rad: float = 0.0
    ) -> T.ReferencePath:
        return T.line(length_m=length_m, y0_m=offset_m, heading_rad=heading_rad)

    monkeypatch.setitem(T.REFERENCE_PATHS._entries, "offset_line", offset_line)
    p = tmp_path / "o.toml"
    p.write_text('duration_s = 1.0\n[reference]\ntype = "offset_line"\nheading_deg = 90.0\n')
    path = load_tracking_scenario(p).build_reference()
    x0, y0, psi0 = path.start_pose()
    assert (x0, y0) == (0.0, 0.25) and psi0 == pytest.approx(math.pi / 2)  # default offset
    assert path.length_m == pytest.approx(10.0)  # the builder's default, not the line's
    p.write_text('duration_s = 1.0\n[reference]\ntype = "offset_line"\nradius_m = 1.0\n')
    with pytest.raises(UserInputError, match="offset_m"):  # the allowed keys are listed
        load_tracking_scenario(p)


def test_unknown_reference_type_and_controller_kind_are_user_errors(tmp_path, capsys):
    for text, needle in (
        ('[reference]\ntype = "spiral"\n', "spiral"),
        ('[controller]\nkind = "lqr"\n', "lqr"),
    ):
        p = tmp_path / "u.toml"
        p.write_text("duration_s = 1.0\n" + text)
        out = tmp_path / "out"
        assert main(["track", str(p), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and "\n" not in err and not out.exists()
