"""Robust CMA-ES tuning (`mecanum tune`, mecanum.tune), controller TOML files, disturbances."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import mecanum
from mecanum.cli import main
from mecanum.control import trajectories as T
from mecanum.control.paper_controller import OUTPUT_TERMS, PaperControllerDesign, even_terms
from mecanum.surface import surface_preset
from mecanum.tracking import (
    TorqueDisturbance,
    TrackingController,
    load_tracking_scenario,
    run_tracking,
    track,
)
from mecanum.tracking.robust_tuning import (
    FUZZY_START,
    fuzzy_from_params,
    peak_terms,
    perturbed_plants,
)
from mecanum.tracking.tuning import linear_gains
from mecanum.vehicle import paper_table_1

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SINE = EXAMPLES / "track_sinusoid.toml"
VEH = paper_table_1()
CONCRETE = surface_preset("concrete")


def test_start_parameters_give_the_paper_design():
    """x = start: the peak-parametrised terms are the evenly spaced ones (same surface)."""
    start = TrackingController()
    ctrl = fuzzy_from_params(start, FUZZY_START)
    u = (-0.15, 0.15)
    for name, spec in even_terms(OUTPUT_TERMS, u).items():
        np.testing.assert_allclose(ctrl.design.output_terms[name][1:], spec[1:], atol=1e-15)
    grid = np.array([[e, d] for e in np.linspace(-0.012, 0.012, 13) for d in (-0.06, 0, 0.03)])
    a = ctrl.fuzzy_system().evaluate_batch(grid)
    b = PaperControllerDesign().system().evaluate_batch(grid)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_peak_terms_are_a_partition_of_unity():
    terms = peak_terms(OUTPUT_TERMS, [-1, -0.7, -0.1, 0, 0.1, 0.7, 1])
    sysm = PaperControllerDesign(output_terms=terms, output_universe_Nm=(-1, 1)).system()
    var = sysm.outputs[0]
    x = np.linspace(-1, 1, 401)
    total = sum(np.asarray(mf(x)) for _, mf in var.terms)
    np.testing.assert_allclose(total, 1.0, atol=1e-12)


def test_disturbance_gives_the_pd_steady_error_and_the_pid_removes_it():
    """A constant sideways push d per wheel on the crab pattern must be balanced by the
    controller's output: the fuzzy (PD-type) controller settles where its surface gives
    d_FL(e, 0) = d (near d / k_p, k_p its slope at the origin; the centroid surface is
    slightly flatter away from it), the PID's integral brings e to 0. Both engines agree."""
    path = T.line(40.0)
    d = 0.01
    dist = TorqueDisturbance((-d, d, d, -d), 2.0)
    fz = TrackingController(disturbance=dist)
    kp, _ = linear_gains(fz.fuzzy_system())
    res = track(VEH, CONCRETE, path, fz, 8.0)
    e_ss = res.cross_track[-1]
    assert res.cross_track[-1000] == pytest.approx(e_ss, rel=1e-3)  # settled
    u = fz.fuzzy_system().evaluate(error=e_ss, d_error=0.0)
    assert u["d_FL"] == pytest.approx(d, rel=0.01) and u["d_FR"] == pytest.approx(-d, rel=0.01)
    assert d / kp < e_ss < 1.3 * d / kp
    pid = track(VEH, CONCRETE, path, fz.with_kind("pid"), 8.0)
    assert abs(pid.cross_track[-1]) < 0.05 * d / kp
    sim = track(VEH, CONCRETE, path, fz, 3.0, engine="simulate")
    np.testing.assert_allclose(
        sim.trajectory.pose, track(VEH, CONCRETE, path, fz, 3.0).trajectory.pose, atol=1e-10
    )


def test_fuzzy_pd_plus_i_removes_the_steady_error_of_a_constant_push():
    """Fuzzy PD + I (k_i > 0): at an equilibrium of the integrator its input e is zero, so
    a constant sideways push leaves no steady cross-track error, while k_i = 0 (the paper's
    PD-type law) settles where d_FL(e, 0) = d. The integral then carries the whole push:
    k_i I = d, below the anti-windup clamp. Both engines agree."""
    path = T.line(40.0)
    d = 0.01
    dist = TorqueDisturbance((-d, d, d, -d), 2.0)
    pd = TrackingController(disturbance=dist)
    kp, _ = linear_gains(pd.fuzzy_system())
    e_pd = track(VEH, CONCRETE, path, pd, 8.0).cross_track[-1]
    assert e_pd > d / kp  # nonzero: the PD-type balance of the test above
    pdi = replace(pd, integral_gain_Nm_per_m_s=50.0)
    res = track(VEH, CONCRETE, path, pdi, 8.0)
    assert np.max(np.abs(res.cross_track[res.trajectory.t < 2.0])) < 1e-12  # no push, no error
    assert abs(res.cross_track[-1]) < 1e-6 * e_pd
    # the engines: same arithmetic, and the integral state reaches d / k_i
    from mecanum.tracking.drive import TrackingDrive

    drive = TrackingDrive(pdi, path)
    sim = mecanum.simulate(VEH, CONCRETE, drive, 8.0, 1e-3, control_period_s=0.01)
    np.testing.assert_allclose(sim.pose, res.trajectory.pose, rtol=0, atol=1e-10)
    assert pdi.integral_gain_Nm_per_m_s * drive.cstate[1] == pytest.approx(d, rel=1e-6)
    # a clamp below the push: the integral saturates and the PD part carries the rest
    half = replace(pdi, integral_limit_Nm=0.5 * d)
    e_half = track(VEH, CONCRETE, path, half, 8.0).cross_track[-1]
    u = half.fuzzy_system().evaluate(error=e_half, d_error=0.0)
    assert u["d_FL"] == pytest.approx(0.5 * d, rel=0.01)


def test_fuzzy_integral_anti_windup_holds_at_the_limits_and_clamps():
    """One control update 0.3 m left of a line (e = 0.3 m): with the saturated fuzzy output
    doubled, FL and RR are clipped at the upper torque limit and the integral would push
    them further, so it is held (conditional integration); with the fuzzy part off nothing
    is clipped and I = e T = 3e-3 m s would give k_i I = 0.15 N m, so it is clamped to
    integral_limit_Nm / k_i."""
    from mecanum.tracking.drive import TrackingDrive

    path = T.line(10.0)
    state = np.array([1.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    pdi = TrackingController(integral_gain_Nm_per_m_s=50.0)
    held = TrackingDrive(replace(pdi, output_scale=2.0), path)
    m = held(0.0, state)
    assert m[0] == m[3] == 0.25  # FL, RR clipped at the upper limit
    assert held.cstate[1] == 0.0
    free = TrackingDrive(replace(pdi, output_scale=0.0), path)
    np.testing.assert_allclose(free(0.0, state), 0.1, atol=1e-12)
    assert free.cstate[1] == pytest.approx(pdi.integral_limit_Nm / 50.0, rel=1e-12)
    m = free(0.01, state)  # the clamped integral acts: k_i I = integral_limit_Nm
    lim = pdi.integral_limit_Nm
    np.testing.assert_allclose(m, 0.1 + lim * np.array([1, -1, -1, 1]), atol=1e-12)


def test_plants_are_reproducible_and_drivable():
    ctrl = TrackingController()
    a = perturbed_plants(VEH, CONCRETE, ctrl, 5, seed=3)
    b = perturbed_plants(VEH, CONCRETE, ctrl, 5, seed=3)
    assert [p.label for p in a] == [p.label for p in b]
    assert a[0].vehicle is VEH and a[0].surface is CONCRETE
    for p in a[1:]:
        brk = p.surface.rolling_F0 * p.vehicle.loads_N * p.vehicle.radii_m
        assert np.all(brk < 0.85 * 0.1)
        assert p.surface.name in ("concrete", "brick")  # wood, marble: adhesion < 0.25 N m


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    sc = load_tracking_scenario(SINE)
    out = tmp_path_factory.mktemp("tune") / "fuzzy"
    r = mecanum.tune(sc, "fuzzy", budget=6, seed=1, n_plants=2, out=out)
    return sc, r, out


def test_tune_is_deterministic_and_never_worse_than_its_start(tiny):
    sc, r, _ = tiny
    assert r.evaluations == 6 and len(r.history) == 6
    assert r.score <= r.start_score
    assert [h["best"] for h in r.history] == sorted((h["best"] for h in r.history), reverse=True)
    again = mecanum.tune(sc, "fuzzy", budget=6, seed=1, n_plants=2)
    assert again.params == r.params and again.score == r.score


def test_tuned_controller_file_is_read_by_track(tiny, tmp_path, capsys):
    sc, r, out = tiny
    summary = json.loads((out / "tuning.json").read_text())
    assert summary["best_score"] == pytest.approx(r.score)
    assert set(summary["per_scenario_rms_m"]) == {"sinusoid", "offset", "disturbance"}
    assert (out / "convergence.png").stat().st_size > 1000
    # the file reproduces the tuned controller
    tuned = sc.with_controller_file(out / "controller.toml").build_controller()
    assert tuned.output_scale == pytest.approx(r.controller.output_scale)
    assert tuned.design.error_universe_m == pytest.approx(r.controller.design.error_universe_m)
    ki = r.controller.integral_gain_Nm_per_m_s
    assert ki > 0 and tuned.integral_gain_Nm_per_m_s == ki  # fuzzy PD + I is tuned too
    assert tuned.integral_limit_Nm == r.controller.integral_limit_Nm
    res = run_tracking(sc.with_controller_file(out / "controller.toml"))
    nominal = next(iter(r.scores["sinusoid"].values()))  # sampled every 10 ms in tuning
    assert res.metrics["rms_cross_track_after_settle_m"] == pytest.approx(nominal, rel=0.05)
    # and through the CLI
    dest = tmp_path / "track"
    assert main(["track", str(SINE), "--out", str(dest), "--controller-file",
                 str(out / "controller.toml")]) == 0  # fmt: skip
    m = json.loads((dest / "metrics.json").read_text())
    assert m["rms_cross_track_after_settle_m"] == pytest.approx(
        res.metrics["rms_cross_track_after_settle_m"], rel=1e-9
    )


def test_pid_tuning_cli(tmp_path, capsys):
    out = tmp_path / "pid"
    args = ["tune", str(SINE), "--controller", "pid", "--out", str(out)]
    assert main([*args, "--budget", "4", "--plants", "1"]) == 0
    assert "tuned pid in 4 evaluations" in capsys.readouterr().out
    text = (out / "controller.toml").read_text()
    assert 'kind = "pid"' in text and "[controller.pid]" in text


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--controller", "lqr"], "--controller"),
        (["--budget", "1"], "--budget"),
        (["--plants", "0"], "--plants"),
    ],
)
def test_tune_cli_user_errors(tmp_path, capsys, extra, needle):
    out = tmp_path / "o"
    assert main(["tune", str(SINE), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


def test_bad_controller_file_is_one_line(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[controller]\nkind = 'fuzzy'\nerror_universe_m = [0.1, -0.1]\n")
    out = tmp_path / "o"
    assert main(["track", str(SINE), "--out", str(out), "--controller-file", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "c.toml" in err[0] and "error_universe_m" in err[0]
    f.write_text("[vehicle]\nmass_kg = 3.0\n")
    assert main(["track", str(SINE), "--out", str(out), "--controller-file", str(f)]) == 2
    assert "[controller]" in capsys.readouterr().err
    assert not out.exists()


def test_keys_left_out_of_a_controller_file_stay_the_scenario_s(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[controller]\nkind = 'pid'\n[controller.pid]\nkp = 3.0\n")
    sc = load_tracking_scenario(SINE).with_controller_file(f)
    ctrl = sc.build_controller()
    assert ctrl.kind == "pid" and ctrl.pid.kp == 3.0
    base = load_tracking_scenario(SINE).build_controller()
    assert ctrl.design.error_universe_m == base.design.error_universe_m
    assert replace(ctrl.pid, kp=base.pid.kp) == base.pid


def test_shipped_tuned_controllers_beat_the_paper_controller_everywhere():
    """The report's comparison (mecanum.studies.tuning_study) with the shipped files: both
    tuned controllers are better than the paper's fuzzy controller in every case, and the
    files say how they were made."""
    import tomllib

    from mecanum.studies.reproduce import data_file
    from mecanum.studies.tuning_study import (
        SHIPPED,
        SHIPPED_BUDGET,
        SHIPPED_SEED,
        tuning_comparison,
    )

    for name in SHIPPED.values():
        info = tomllib.loads(data_file(name).read_text())["tuning"]
        assert info["seed"] == SHIPPED_SEED and info["evaluations"] == SHIPPED_BUDGET
    comp = tuning_comparison()
    t = comp.table.set_index(["case", "controller"])
    assert len(t) == 9 and t["valid"].all()
    for case in ("sinusoid", "offset", "disturbance"):
        paper = t.loc[(case, "paper fuzzy"), "rms_mm"]
        assert t.loc[(case, "tuned fuzzy"), "rms_mm"] < paper
        assert t.loc[(case, "tuned PID"), "rms_mm"] < paper
