"""`mecanum sweep`: keys, schema, designs, determinism, resume, physics of the cases, Sobol
indices (the cluster runs are in test_sweeps_cluster.py)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mecanum.cli import main
from mecanum.config import Scenario, parse_scenario
from mecanum.dynamics.straight import steady_speed_m_s
from mecanum.errors import UserInputError
from mecanum.simulate import simulate
from mecanum.sweeps import (
    build_plan,
    compute_chunk,
    ishigami,
    ishigami_indices,
    parse_key,
    run_scenario_sweep,
    set_key,
    sobol_indices,
)
from mecanum.sweeps.design import (
    case_values,
    chunk_points,
    chunk_values,
    saltelli_matrices,
    saltelli_points,
)
from mecanum.sweeps.store import chunk_path

# A short straight run (our choice: 12 s at 2 ms, every 5th step kept; the time constant
# of the paper's vehicle on concrete is ~1.9 s, so the run reaches its steady speed).
STRAIGHT = {
    "duration_s": 12.0,
    "dt_s": 0.002,
    "record_every": 5,
    "surface": {"preset": "concrete"},
    "drive": {"torques_Nm": [0.1, 0.1, 0.1, 0.1]},
}


def plan_of(vary, base=STRAIGHT, **sweep):
    return build_plan({**base, "sweep": {**sweep, "vary": vary}})


# ---- keys and schema ---------------------------------------------------------------------
def test_dotted_keys_set_one_value_and_expand_per_wheel_keys():
    k = parse_key("drive.torques_Nm[2]")
    assert k.parts == ("drive", "torques_Nm", 1)
    d = set_key(STRAIGHT, k, 0.3)
    assert d["drive"]["torques_Nm"] == [0.1, 0.3, 0.1, 0.1]
    assert STRAIGHT["drive"]["torques_Nm"] == [0.1] * 4  # the base is not modified
    # a vehicle key left at the preset's value becomes four values, one of them changed
    d = set_key(STRAIGHT, parse_key("vehicle.roller_angle_deg[4]"), 40.0)
    assert d["vehicle"]["roller_angle_deg"] == [45.0, 45.0, 45.0, 40.0]
    assert parse_key("controller.pid.kp").parts == ("controller", "pid", "kp")
    for bad in ("", "vehicle..mass", "drive.torques_Nm[0]", "sweep.seed", "a-b"):
        with pytest.raises(UserInputError):
            parse_key(bad)


def test_schema_errors_name_the_key_and_what_is_allowed():
    with pytest.raises(UserInputError, match="vehicle.masss_kg.*known key.*mass_kg"):
        plan_of({"vehicle.masss_kg": [7.0, 8.0]})
    with pytest.raises(UserInputError, match="grid or list with method = 'grid'"):
        plan_of({"vehicle.mass_kg": {"dist": "uniform", "low": 7, "high": 8}})
    with pytest.raises(UserInputError, match="power of 2"):
        plan_of({"vehicle.mass_kg": "7:8:2"}, method="sobol", samples=100)
    with pytest.raises(UserInputError, match="sweep.samples"):
        plan_of({"vehicle.mass_kg": "7:8:2"}, samples=10)
    with pytest.raises(UserInputError, match="sweep.vary.vehicle.mass_kg.std"):
        plan_of({"vehicle.mass_kg": {"dist": "normal", "mean": 7, "std": -1}}, "random" and {})
    with pytest.raises(UserInputError, match="start:stop:count"):
        plan_of({"vehicle.mass_kg": "7:8"})
    # a value the single-run schema refuses is refused for the sweep too (same schema)
    with pytest.raises(UserInputError, match="surface.preset"):
        plan_of({"surface.preset": ["concrete", "lava"]})
    # TOML's nested form of dotted keys is the same sweep
    a = build_plan({**STRAIGHT, "sweep": {"vary": {"vehicle": {"mass_kg": "7:8:2"}}}})
    b = plan_of({"vehicle.mass_kg": "7:8:2"})
    assert a.digest == b.digest


# ---- designs -----------------------------------------------------------------------------
def test_grid_enumerates_every_combination_once():
    plan = plan_of(
        {
            "vehicle.mass_kg": "6:10:5",
            "surface.preset": ["concrete", "wood"],
            "drive.torques_Nm[1]": [0.1, 0.2, 0.3],
        },
        chunk_size=7,
    )
    assert plan.n_cases == 30 and plan.n_chunks == 5
    vals = [chunk_values(plan, i) for i in range(plan.n_chunks)]
    df = pd.DataFrame({c: np.concatenate([v[c] for v in vals]) for c in vals[0]})
    assert list(df["case"]) == list(range(30))
    assert sorted(set(df["vehicle.mass_kg"])) == [6.0, 7.0, 8.0, 9.0, 10.0]
    assert not df.drop(columns="case").duplicated().any()
    assert (df.groupby("surface.preset").size() == 15).all()


@pytest.mark.parametrize(
    "spec",
    [
        {"dist": "normal", "mean": 8.0, "std": 0.5},
        {"dist": "lognormal", "mean_log": 2.0, "std_log": 0.2},
        {"dist": "truncnormal", "mean": 7.0, "std": 1.0, "low": 6.8},
        {"dist": "uniform", "low": 7.0, "high": 9.0},
    ],
)
def test_random_draws_have_the_distributions_moments(spec):
    n = 20_000
    plan = plan_of({"vehicle.mass_kg": spec}, method="random", samples=n, chunk_size=n)
    x = chunk_values(plan, 0)["vehicle.mass_kg"]
    p = {k: v for k, v in spec.items() if k != "dist"}
    ref = {
        "normal": lambda: stats.norm(p["mean"], p["std"]),
        "lognormal": lambda: stats.lognorm(p["std_log"], scale=math.exp(p["mean_log"])),
        "truncnormal": lambda: stats.truncnorm((p["low"] - 7.0), np.inf, 7.0, 1.0),
        "uniform": lambda: stats.uniform(p["low"], p["high"] - p["low"]),
    }[spec["dist"]]()
    se = ref.std() / math.sqrt(n)
    assert abs(np.mean(x) - ref.mean()) < 4 * se
    assert np.std(x) == pytest.approx(ref.std(), rel=0.03)
    if spec["dist"] == "truncnormal":
        assert x.min() >= 6.8


def test_random_chunks_are_seedsequence_children_and_independent_of_each_other():
    plan = plan_of(
        {"vehicle.mass_kg": {"dist": "uniform", "low": 0.0 + 7, "high": 8}},
        method="random",
        samples=50,
        seed=3,
        chunk_size=20,
    )
    u2 = chunk_points(plan, 2)
    ref = np.random.default_rng(np.random.SeedSequence(3).spawn(3)[2]).random((10, 1))
    assert np.array_equal(u2, ref)


def test_lhs_and_sobol_designs_are_balanced():
    n = 64
    vary = {
        "vehicle.mass_kg": {"dist": "uniform", "low": 7, "high": 9},
        "surface.rolling_F0": {"dist": "uniform", "low": 0.05, "high": 0.1},
    }
    lhs = plan_of(vary, method="lhs", samples=n, chunk_size=10)
    u = np.concatenate([chunk_points(lhs, i) for i in range(lhs.n_chunks)])
    for j in range(2):  # one point in each of the n strata of every axis
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    sob = plan_of(vary, method="sobol", samples=n, chunk_size=50)
    assert sob.n_cases == n * 4
    a, b = saltelli_matrices(2, n, 0)
    for m in (a, b):
        for j in range(2):
            assert sorted(np.floor(m[:, j] * n).astype(int)) == list(range(n))
    pts = np.concatenate([chunk_points(sob, i) for i in range(sob.n_chunks)])
    assert np.allclose(pts[:n], a) and np.allclose(pts[n : 2 * n], b)
    ab1 = pts[2 * n : 3 * n]  # A with column 1 from B
    assert np.allclose(ab1[:, 0], b[:, 0]) and np.allclose(ab1[:, 1], a[:, 1])


def test_sobol_indices_of_the_ishigami_function_match_the_closed_form():
    n, d = 2**13, 3
    a, b = saltelli_matrices(d, n, 5)
    x = -np.pi + 2 * np.pi * saltelli_points(a, b, np.arange(n * (d + 2)))
    got = sobol_indices(ishigami(x), d)
    exact = ishigami_indices()
    assert np.allclose(got["S1"], exact["S1"], atol=0.03)
    assert np.allclose(got["ST"], exact["ST"], atol=0.03)
    assert np.all(got["S1_conf"] > 0) and np.all(got["S1_conf"] < 0.1)
    # an additive function: S1 = ST = the share of each term's variance
    lin = x[:, 0] + 2 * x[:, 1]
    r = sobol_indices(lin, d)
    assert np.allclose(r["S1"], [0.2, 0.8, 0.0], atol=0.02)
    assert np.allclose(r["ST"], [0.2, 0.8, 0.0], atol=0.02)


# ---- the cases: same schema, same physics as a single run ---------------------------------
def test_cases_obey_the_closed_form_steady_speed_and_the_energy_balance():
    plan = plan_of({"vehicle.mass_kg": [6.6, 8.0], "drive.torques_Nm": [[0.12] * 4, [0.15] * 4]})
    # a list value for a list key: each element is one value of the key
    assert plan.n_cases == 4
    df = pd.DataFrame(compute_chunk(plan, 0))
    assert df["drive.torques_Nm"][1] == "[0.15, 0.15, 0.15, 0.15]"  # list values as JSON text
    vals = chunk_values(plan, 0)
    for j, row in enumerate(df.itertuples()):
        sc = plan.scenario_for(case_values(vals, j, plan))
        vstar = steady_speed_m_s(sc.build_vehicle(), sc.build_surface(), sc.drive.torques_Nm[0])
        assert row.steady_speed_m_s == pytest.approx(vstar, rel=2e-3)
        assert row.steady_vx_m_s == pytest.approx(vstar, rel=2e-3)
    # motor work = resistance losses + kinetic energy gained (trapezoid sums, 10 ms samples)
    bal = df["resistance_energy_J"] + df["kinetic_energy_change_J"]
    assert np.allclose(df["motor_energy_J"], bal, rtol=2e-3)
    per_m = df["motor_energy_J"] / df["distance_m"]
    assert np.array_equal(df["energy_per_metre_J_per_m"], per_m)


def test_a_case_is_the_single_run_of_its_scenario():
    plan = plan_of(
        {"vehicle.roller_angle_deg[1]": [40.0, 50.0], "initial.vy_m_s": [0.0, 0.2]},
        base={**STRAIGHT, "drive": {"torques_Nm": [-0.15, 0.15, 0.15, -0.15]}},
    )
    data = compute_chunk(plan, 0)
    k = 3
    sc = parse_scenario(
        {
            **STRAIGHT,
            "drive": {"torques_Nm": [-0.15, 0.15, 0.15, -0.15]},
            "vehicle": {"roller_angle_deg": [50.0, 45.0, 45.0, 45.0]},
            "initial": {"vy_m_s": 0.2},
        },
        Scenario,
    )
    assert data["vehicle.roller_angle_deg[1]"][k] == 50.0 and data["initial.vy_m_s"][k] == 0.2
    traj = simulate(
        sc.build_vehicle(),
        sc.build_surface(),
        sc.build_drive(),
        sc.duration_s,
        sc.dt_s,
        initial=sc.initial_state(),
        record_every=sc.record_every,
    )
    s = traj.summary()
    assert data["final_Y_m"][k] == pytest.approx(s["final_pose"]["Y_m"], rel=1e-12)
    assert data["motor_energy_J"][k] == pytest.approx(s["motor_energy_J"], rel=1e-12)
    assert data["max_adhesion_use"][k] == pytest.approx(s["max_adhesion_use"], rel=1e-12)


def test_torque_below_breakaway_is_stuck():
    plan = plan_of({"drive.torques_Nm": [[0.05] * 4, [0.1] * 4]})  # breakaway 0.075 N m
    d = compute_chunk(plan, 0)
    assert list(d["stuck_at_end"]) == [True, False]
    assert d["distance_m"][0] == 0.0 and d["stuck_fraction"][0] == 1.0
    assert math.isnan(d["energy_per_metre_J_per_m"][0])


# ---- runs: determinism, resume, outputs ---------------------------------------------------
def _lhs_plan(**kw):
    vary = {
        "vehicle.mass_kg": {"dist": "uniform", "low": 6.6, "high": 10.0},
        "surface.rolling_F0": {"dist": "truncnormal", "mean": 0.09, "std": 0.01, "low": 0.0},
        "surface.preset": ["concrete", "wood"],
    }
    return plan_of(vary, method="lhs", samples=24, chunk_size=8, seed=2, **kw)


def test_in_process_runs_are_bitwise_equal_and_chunks_do_not_depend_on_each_other(tmp_path):
    plan = _lhs_plan()
    a = run_scenario_sweep(plan, tmp_path / "a", pilot=False)
    run_scenario_sweep(plan, tmp_path / "b", pilot=False, figures=False)
    assert (tmp_path / "a/results.csv").read_bytes() == (tmp_path / "b/results.csv").read_bytes()
    pd.testing.assert_frame_equal(a.results, pd.read_parquet(tmp_path / "a/results.parquet"))
    alone = compute_chunk(plan, 2)  # chunk 2 computed on its own, in a fresh call
    part = a.results.iloc[16:24].reset_index(drop=True)
    for c, v in alone.items():
        np.testing.assert_array_equal(part[c].to_numpy(), v, err_msg=c)  # NaN == NaN here
    assert a.chunks_computed == 3 and a.chunks_reused == 0
    assert {"results_parquet", "results_csv", "summary", "figure"} <= set(a.files)
    s = a.summary
    assert s["n_cases"] == 24 and "steady_speed_m_s" in s["outputs_that_vary"]
    assert s["varied"]["surface.preset"]["counts"] == {"concrete": 12, "wood": 12}


def test_interrupted_sweep_resumes_to_the_same_bytes(tmp_path):
    plan = _lhs_plan()
    run_scenario_sweep(plan, tmp_path / "ref", pilot=False, figures=False)
    out = tmp_path / "int"
    with pytest.raises(KeyboardInterrupt):
        run_scenario_sweep(plan, out, pilot=False, figures=False, _stop_after=2)
    assert sorted(p.name for p in (out / "chunks").glob("*.npz")) == [
        "chunk_00000.npz",
        "chunk_00001.npz",
    ]
    assert not (out / "results.csv").exists()
    chunk_path(out, 1).write_bytes(b"half a file")  # as a kill -9 mid-write would not leave
    res = run_scenario_sweep(plan, out, pilot=False, figures=False)
    assert res.chunks_reused == 1 and res.chunks_computed == 2
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref/results.csv").read_bytes()
    # another sweep into the same directory is refused unless --restart
    other = _lhs_plan(keep_trajectories=True)
    with pytest.raises(UserInputError, match="--restart"):
        run_scenario_sweep(other, out, pilot=False, figures=False)
    res = run_scenario_sweep(other, out, pilot=False, figures=False, restart=True)
    tr = pd.read_parquet(out / "trajectories.parquet")
    assert set(tr["case"]) == set(range(24))
    assert list(tr.columns) == ["case", "t_s", "X_m", "Y_m", "psi_rad", "vx_m_s", "vy_m_s",
                                "omega_rad_s"]  # fmt: skip
    last = tr[tr["case"] == 5].iloc[-1]
    assert last["X_m"] == res.results.loc[5, "final_X_m"]


def test_sobol_sweep_writes_indices_that_explain_the_variance(tmp_path):
    # steady speed v* = (M/(P R) - F0)/K: with F0 fixed and K varied, K explains all of it
    plan = plan_of(
        {
            "surface.rolling_K_s_per_m": {"dist": "uniform", "low": 0.03, "high": 0.06},
            "initial.X_m": {"dist": "uniform", "low": 0.0, "high": 1.0},
        },
        method="sobol",
        samples=16,
        chunk_size=64,
    )
    res = run_scenario_sweep(plan, tmp_path / "s", pilot=False)
    sens = pd.read_csv(tmp_path / "s/sensitivity.csv")
    row = sens[(sens.output == "steady_speed_m_s") & (sens.parameter == "initial.X_m")].iloc[0]
    assert abs(row.S1) < 1e-9 and abs(row.ST) < 1e-9  # X0 changes no speed
    k = sens[(sens.output == "steady_speed_m_s") & (sens.parameter != "initial.X_m")].iloc[0]
    assert k.ST == pytest.approx(1.0, abs=0.1)
    assert (tmp_path / "s/sensitivity.png").exists()
    assert "sensitivity" in res.summary


def test_tracking_sweep_runs_each_case_as_the_track_command(tmp_path):
    from mecanum.tracking import run_tracking
    from mecanum.tracking.schema import TrackingScenario

    base = {
        "duration_s": 3.0,
        "dt_s": 0.002,
        "reference": {"type": "line", "length_m": 5.0, "settle_arc_length_m": 1.0},
        "initial": {"Y_m": 0.1},
        "controller": {"kind": "pid", "control_period_s": 0.01},
    }
    plan = plan_of({"controller.pid.kp": [0.5, 2.0]}, base=base)
    assert plan.tracking
    res = run_scenario_sweep(plan, tmp_path / "t", pilot=False, figures=False)
    sc = parse_scenario({**base, "controller": {**base["controller"], "pid": {"kp": 2.0}}},
                        TrackingScenario)  # fmt: skip
    m = run_tracking(sc).metrics
    assert res.results.loc[1, "rms_cross_track_m"] == m["rms_cross_track_m"]
    assert res.results.loc[1, "motor_energy_J"] == m["motor_energy_J"]
    assert "one compiled closed loop per case" in res.summary["batching"]


def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(
        "duration_s = 2.0\ndt_s = 0.002\n[drive]\ntorques_Nm = [0.1, 0.1, 0.1, 0.1]\n"
        '[sweep]\n[sweep.vary]\n"vehicle.mass_kg" = "7:8:2"\n'
    )
    out = tmp_path / "out"
    for args in (
        ["--vary", "vehicle.mass_kg=normal(7)"],
        ["--vary", "vehicle.wheel_mass_kg=5:6:2"],
        ["--method", "sobol", "--samples", "12"],
        ["--workers", "0"],
    ):
        assert main(["sweep", str(scen), "--out", str(out), "--quiet", "--no-figures", *args]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
        assert not out.exists()
    assert main(["sweep", str(scen), "--out", str(out), "--quiet", "--no-figures",
                 "--vary", "drive.torques_Nm[3]=0.1,0.2"]) == 0  # fmt: skip
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 4 and list(df.columns[:3]) == ["case", "vehicle.mass_kg",
                                                      "drive.torques_Nm[3]"]  # fmt: skip


def test_example_lateral_sweep_matches_the_closed_form_crab_speed(tmp_path):
    """examples/sweep_lateral.toml: in crab motion each wheel rolls at tan(delta) vy, so the
    power balance 4 M tan(delta) vy / R = 4 (K tan(delta) vy + F0) P R tan(delta) vy / R
    gives vy* = (M / (P R) - F0) / (K tan delta), with P = m g / 4 (docs/design.md 3)."""
    from pathlib import Path

    from mecanum.surface import SURFACE_PRESETS
    from mecanum.vehicle import G_STANDARD

    example = Path(__file__).resolve().parents[1] / "examples" / "sweep_lateral.toml"
    out = tmp_path / "lat"
    assert main(["sweep", str(example), "--out", str(out), "--quiet"]) == 0
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 96 and set(df["surface.preset"]) == {"concrete", "wood"}
    surf = df["surface.preset"].map(SURFACE_PRESETS.__getitem__)
    k = surf.map(lambda s: s.rolling_K_s_per_m)
    f0 = surf.map(lambda s: s.rolling_F0)
    p = df["vehicle.mass_kg"] * G_STANDARD / 4
    tan = np.tan(np.radians(df["vehicle.roller_angle_deg"]))
    vstar = (0.15 / (p * 0.05) - f0) / (k * tan)
    assert np.allclose(df["steady_vy_m_s"], vstar, rtol=1e-6)
    # motor energy per metre: sum M_i phi_dot_i / vy = 4 M tan(delta) / R, whatever m and floor
    assert np.allclose(df["energy_per_metre_J_per_m"], 4 * 0.15 * tan / 0.05, rtol=1e-9)
    assert np.allclose(df["final_X_m"], 0.0, atol=1e-9)  # no drift, no yaw
    assert np.allclose(df["final_psi_rad"], 0.0, atol=1e-9)
    for name in ("outputs_vs_parameters.png", "results.csv", "summary.json", "manifest.json"):
        assert (out / name).exists()


def test_kill_minus_9_mid_sweep_then_resume_gives_the_same_bytes(tmp_path):
    """A real `mecanum sweep` process killed with SIGKILL after its first chunk is on disk;
    the same command run again resumes from the chunks and writes the same table."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from mecanum.sweeps import load_sweep

    scen = tmp_path / "s.toml"
    scen.write_text(
        "duration_s = 8.0\ndt_s = 0.002\nrecord_every = 5\n"
        "[drive]\ntorques_Nm = [0.1, 0.1, 0.1, 0.1]\n"
        '[sweep]\nmethod = "random"\nsamples = 160\nseed = 4\nchunk_size = 8\n'
        '[sweep.vary]\n"vehicle.mass_kg" = { dist = "uniform", low = 6.6, high = 8.0 }\n'
    )
    src = Path(__file__).resolve().parents[1] / "src"
    env = {**os.environ, "PYTHONPATH": f"{src}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mecanum", "sweep", str(scen), "--out", str(out), "--quiet",
           "--no-figures"]  # fmt: skip
    proc = subprocess.Popen([*cmd, "--no-pilot"], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "chunks").glob("chunk_*.npz")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no chunk written in 120 s"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "results.csv").exists()
    written = len(list((out / "chunks").glob("chunk_*.npz")))
    assert 1 <= written < 20
    res = run_scenario_sweep(load_sweep(scen), out, pilot=False, figures=False)
    assert res.chunks_reused >= 1 and res.chunks_reused + res.chunks_computed == 20
    ref = run_scenario_sweep(load_sweep(scen), tmp_path / "ref", pilot=False, figures=False)
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref/results.csv").read_bytes()
    assert ref.chunks_computed == 20


# ---- extra derived outputs, input files ---------------------------------------------------
def test_straight_closed_form_group_is_nan_where_its_closed_form_does_not_apply():
    plan = plan_of(
        {"drive.torques_Nm": [[0.1] * 4, [0.1, 0.12, 0.1, 0.12], [-0.1] * 4]},
        base={**STRAIGHT, "duration_s": 6.0},
        extra_outputs=["straight_closed_form"],
    )
    d = compute_chunk(plan, 0)
    sc = plan.scenario_for({"drive.torques_Nm": [0.1] * 4})
    vstar = steady_speed_m_s(sc.build_vehicle(), sc.build_surface(), 0.1)
    assert d["v_star_closed_m_s"][0] == vstar == d["v_star_closed_m_s"][2]  # |M|: D17
    assert d["wheel_torque_Nm"][2] == -0.1
    assert all(math.isnan(d[c][1]) for c in ("wheel_torque_Nm", "v_star_closed_m_s"))
    # the run (6 s) outlasts tau ln 3 = 4.8 s: 2/3 of v* is reached when the closed form says
    assert d["time_to_two_thirds_v_star_s"][0] == pytest.approx(
        d["time_to_two_thirds_closed_s"][0], rel=2e-3
    )


def test_extra_outputs_and_input_files_are_checked_and_part_of_the_digest(tmp_path):
    with pytest.raises(UserInputError, match="sweep.extra_outputs"):
        plan_of({"vehicle.mass_kg": [7.0]}, extra_outputs=["nope"])
    tracking = {"duration_s": 1.0, "reference": {"type": "line", "length_m": 5.0}}
    with pytest.raises(UserInputError, match="tracking scenario"):
        plan_of({"controller.pid.kp": [1.0]}, base=tracking, extra_outputs=["straight_closed_form"])
    lib = tmp_path / "floors.toml"
    lib.write_text(
        "[surfaces.lab]\nrolling_K_s_per_m = 0.03\nrolling_F0 = 0.09\n"
        "adhesion_longitudinal = 0.5\nadhesion_lateral = 0.4\n"
    )
    base = {**STRAIGHT, "surface": {"preset": "lab", "library": str(lib)}}
    a = plan_of({"vehicle.mass_kg": [7.0, 8.0]}, base=base)
    lib.write_text(lib.read_text().replace("0.03", "0.04"))
    b = plan_of({"vehicle.mass_kg": [7.0, 8.0]}, base=base)
    assert a.digest != b.digest and "surface.library" in b.to_json()["input_files"]
