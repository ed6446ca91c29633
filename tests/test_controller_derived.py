"""Controller settings derived from the vehicle and floor; stall and saturation reports."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from mecanum.cli import main
from mecanum.control import trajectories as T
from mecanum.control.derived import (
    derive_controller,
    open_loop_speed,
    path_scale_m,
    slopes_at_origin,
    vehicle_scales,
)
from mecanum.simulate import simulate
from mecanum.surface import surface_preset
from mecanum.tracking import TrackingController, TrackingWarning, track
from mecanum.vehicle import G_STANDARD, PAPER_TABLE_1, paper_table_1, vehicle_from_table

CONCRETE = surface_preset("concrete")
FIG13 = T.sinusoid(0.5, 5.0, 40.0)


def robot_22kg():
    """A 22 kg robot built from the PAPER_TABLE_1 keys (the case of the issue: breakaway
    F0 P R = 0.38 N m on concrete, far above the paper's 0.1 N m base torque)."""
    p = {k: v for k, (v, _) in PAPER_TABLE_1.items()}
    p.update(
        mass_kg=22.0,
        wheel_mass_kg=1.0,
        body_length_m=0.9,
        body_width_m=0.7,
        wheel_load_N=22.0 * G_STANDARD / 4,
        wheel_radius_m=0.076,
        wheel_width_m=0.05,
        half_wheelbase_m=0.35,
        half_track_m=0.30,
        wheel_spin_inertia_kgm2=0.5 * 1.0 * 0.076**2,
    )
    return vehicle_from_table(p, {}, name="robot-22kg")


def controller_from(d, kind="fuzzy"):
    return TrackingController(
        kind=kind,
        design=d.design(),
        pid=d.pid,
        base_torques_Nm=d.base_torques_Nm,
        torque_limits_Nm=d.torque_limits_Nm,
        k_heading_Nm_per_rad=d.k_heading_Nm_per_rad,
        k_yaw_rate_Nm_s_per_rad=d.k_yaw_rate_Nm_s_per_rad,
    )


def test_paper_vehicle_gives_the_paper_numbers():
    """Paper section 3 / Fig. 13: base 0.1 N m; our earlier (cited) choices for the rest."""
    d = derive_controller(paper_table_1(), CONCRETE, FIG13)
    rel = 5e-3
    assert d.base_torques_Nm == pytest.approx((0.1,) * 4, rel=rel)
    assert d.torque_limits_Nm == pytest.approx((-0.25, 0.25), rel=rel)
    assert d.output_universe_Nm == pytest.approx((-0.15, 0.15), rel=rel)
    assert d.error_universe_m == pytest.approx((-0.01, 0.01), rel=rel)
    assert d.d_error_universe_m_s == pytest.approx((-0.05, 0.05), rel=0.01)
    assert d.k_heading_Nm_per_rad == pytest.approx(0.75, rel=0.02)
    assert d.k_yaw_rate_Nm_s_per_rad == pytest.approx(0.2, rel=0.02)
    g = d.pid
    assert (g.kp, g.kd, g.ki) == pytest.approx((14.6, 0.615, 50.0), rel=0.01)
    assert not d.notes


def test_scales_match_closed_forms():
    """45 deg rollers: m_x = m_y = m + 4 J1 / R^2, I_z = I_C + 4 J1 (l + rho)^2 / R^2, crab
    lever 4 / R, yaw lever 4 (l + rho) / R (docs/design.md 2-3); T0 = F0 P R, Tadh = theta
    P R (paper eqs. 34, 29)."""
    for v in (paper_table_1(), robot_22kg()):
        w = v.wheels[0]
        r, j1, p = w.radius_m, w.spin_inertia_kgm2, w.load_N
        arm = abs(w.x_m) + abs(w.y_m)
        s = vehicle_scales(v, CONCRETE)
        assert s.mass_forward_kg == pytest.approx(v.mass_kg + 4 * j1 / r**2)
        assert s.mass_lateral_kg == pytest.approx(v.mass_kg + 4 * j1 / r**2)
        assert s.yaw_inertia_kgm2 == pytest.approx(v.yaw_inertia_kgm2 + 4 * j1 * arm**2 / r**2)
        assert s.crab_lever_per_m == pytest.approx(4 / r)
        assert s.yaw_lever_per_m == pytest.approx(4 * arm / r)
        assert s.breakaway_torque_Nm[0] == pytest.approx(CONCRETE.rolling_F0 * p * r)
        assert s.adhesion_torque_Nm[0] == pytest.approx(CONCRETE.adhesion_longitudinal * p * r)
    assert vehicle_scales(robot_22kg(), CONCRETE).breakaway_torque_Nm[0] == pytest.approx(
        0.38, abs=0.005
    )


def test_open_loop_speed_is_the_simulated_steady_speed():
    """Independent check: simulate() from rest under the derived base torque for 12 time
    constants reaches the speed eq. 34 gives (the cruise speed 1.17 m/s, by construction)."""
    v = robot_22kg()
    d = derive_controller(v, CONCRETE, FIG13)
    v_ol = open_loop_speed(v, CONCRETE, d.base_torques_Nm)
    assert v_ol == pytest.approx(1.17, rel=1e-6)
    tau = d.scales.time_constant_s
    dur = round(12 * tau)
    traj = simulate(v, CONCRETE, list(d.base_torques_Nm), dur, 5e-3, record_every=100)
    assert traj.speed[-1] == pytest.approx(v_ol, rel=2e-3)


def test_lateral_loop_is_invariant_under_scaling():
    """Everything scales with P R, so the small-signal lateral loop has the same natural
    frequency and the fuzzy slopes are those the universes predict."""
    a = derive_controller(paper_table_1(), CONCRETE, FIG13)
    b = derive_controller(robot_22kg(), CONCRETE, FIG13)
    assert b.lateral_omega_rad_s == pytest.approx(a.lateral_omega_rad_s, rel=0.05)
    kp, kd = slopes_at_origin(b.design().system())
    assert kp == pytest.approx(b.pid.kp, rel=1e-6)
    zeta = kd * b.scales.crab_lever_per_m / (2 * b.scales.mass_lateral_kg * b.lateral_omega_rad_s)
    assert zeta == pytest.approx(0.64, rel=1e-3)


def test_path_scale():
    assert path_scale_m(T.sinusoid(0.2, 5.0, 10.0)) == pytest.approx(0.2)
    assert path_scale_m(T.sinusoid(2.0, 5.0, 10.0)) == pytest.approx(0.5)
    assert path_scale_m(T.line(10.0)) == pytest.approx(0.5)
    assert path_scale_m(T.circle(0.3)) == pytest.approx(0.3)


def test_low_adhesion_floor_still_moves():
    """Wood: theta N R is not much above F0 P R; the base torque is raised above breakaway
    (with a note) and stays below the limit, which stays below adhesion."""
    wood = surface_preset("wood")
    d = derive_controller(paper_table_1(), wood, FIG13)
    assert d.base_torques_Nm[0] > d.scales.breakaway_torque_Nm[0]
    assert d.base_torques_Nm[0] < d.torque_limits_Nm[1] < d.scales.adhesion_torque_Nm[0]
    assert d.notes


@pytest.fixture(scope="module")
def robot_runs():
    v = robot_22kg()
    d = derive_controller(v, CONCRETE, FIG13)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        paper = track(v, CONCRETE, FIG13, TrackingController(), 12.0)
    good = {k: track(v, CONCRETE, FIG13, controller_from(d, k), 12.0) for k in ("fuzzy", "pid")}
    return paper, caught, good


def test_paper_base_torque_stalls_the_22kg_robot_and_says_so(robot_runs):
    paper, caught, _ = robot_runs
    m = paper.metrics
    assert m["distance_along_path_m"] < 0.01
    assert paper.stalled and not paper.valid
    assert math.isnan(m["rms_cross_track_m"]) and math.isnan(m["rms_cross_track_after_settle_m"])
    assert "breakaway" in m["invalid_reason"] and "0.38" in m["invalid_reason"]
    assert any(issubclass(w.category, TrackingWarning) for w in caught)


def test_derived_controllers_move_and_track_the_22kg_robot(robot_runs):
    _, _, good = robot_runs
    for kind, r in good.items():
        m = r.metrics
        assert r.valid and not r.stalled, kind
        assert m["distance_along_path_m"] > 0.5 * m["expected_progress_m"] > 3.0
        # the Fig. 13 bound (2 % of the amplitude, RMS after the first wavelength)
        assert m["rms_cross_track_after_settle_m"] < 0.01, kind
        assert m["saturated_fraction"] < 0.2, kind


def test_cli_reports_a_stall_in_the_line_and_summary(tmp_path, capsys):
    sc = tmp_path / "heavy.toml"
    sc.write_text(
        "duration_s = 3.0\n[vehicle]\nmass_kg = 22.0\nwheel_mass_kg = 1.0\nbody_length_m = 0.9\n"
        "body_width_m = 0.7\nwheel_radius_m = 0.076\nwheel_width_m = 0.05\n"
        "half_wheelbase_m = 0.35\nhalf_track_m = 0.3\nwheel_spin_inertia_kgm2 = 0.002888\n"
        "wheel_load_N = 53.936575\n"
        '[surface]\npreset = "concrete"\n[reference]\ntype = "sinusoid"\n'
        "[controller]\nbase_torque_Nm = 0.1\n"
    )
    out = tmp_path / "out"
    assert main(["track", str(sc), "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "INVALID" in cap.out and "stalled" in cap.out
    assert "warning: fuzzy: the vehicle stalled" in cap.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fuzzy"]["valid"] is False and summary["fuzzy"]["stalled"] is True
    assert summary["fuzzy"]["rms_cross_track_m"] is None
    assert summary["pid"]["valid"] is False
    # the same file with the base torque derived from the vehicle moves and is valid
    sc.write_text(sc.read_text().replace("base_torque_Nm = 0.1\n", ""))
    assert main(["track", str(sc), "--out", str(tmp_path / "ok")]) == 0
    s2 = json.loads((tmp_path / "ok" / "summary.json").read_text())
    assert s2["fuzzy"]["valid"] is True and s2["fuzzy"]["distance_along_path_m"] > 0.5
    assert set(s2["fuzzy"]["input_saturation"]) == {"error", "d_error"}
    assert np.isfinite(s2["fuzzy"]["rms_cross_track_m"])


def test_example_robot_scenario_derives_a_moving_controller():
    from pathlib import Path

    from mecanum.tracking import load_tracking_scenario

    ex = Path(__file__).resolve().parents[1] / "examples" / "tune_robot_22kg.toml"
    sc = load_tracking_scenario(ex)
    ctrl = sc.build_controller()
    brk = vehicle_scales(sc.build_vehicle(), sc.build_surface()).breakaway_torque_Nm
    assert brk[0] == pytest.approx(0.38, abs=0.005)
    assert min(ctrl.base_torques_Nm) > 1.3 * brk[0]
    ref = derive_controller(robot_22kg(), CONCRETE, FIG13)
    assert ctrl.base_torques_Nm == pytest.approx(ref.base_torques_Nm)
    assert ctrl.pid.kp == pytest.approx(ref.pid.kp)


def test_laps_of_a_closed_path_are_progress_not_a_stall():
    path = T.circle(1.0)
    res = track(paper_table_1(), CONCRETE, path, TrackingController(), 12.0)
    assert res.metrics["distance_along_path_m"] > 1.2 * path.length_m  # more than a lap
    assert res.valid and not res.stalled
