"""`mecanum study sweep`, the K/F0 preset of the general sweep: same numbers whatever runs
them, resume, and the physics of the straight run against its closed form."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mecanum.cli import main
from mecanum.errors import UserInputError
from mecanum.studies.sweep import SweepSpec, run_sweep
from mecanum.surface import SURFACE_PRESETS
from mecanum.sweeps import compute_chunk
from mecanum.sweeps.design import chunk_rng, chunk_values
from mecanum.sweeps.store import chunk_path
from mecanum.vehicle import paper_table_1

CONCRETE = SURFACE_PRESETS["concrete"]


def _mc(**kw) -> SweepSpec:
    base = dict(
        kind="monte-carlo",
        surfaces=("concrete",),
        n_samples=20,
        K_std_s_per_m=0.002,
        F0_std=0.004,
        seed=7,
        chunk_size=6,
        duration_s=4.0,
        dt_s=2e-3,
    )
    base.update(kw)
    return SweepSpec(**base)


def test_chunk_seeds_are_seedsequence_children():
    children = np.random.SeedSequence(7).spawn(5)
    for i in (0, 3, 4):
        a = chunk_rng(7, i).standard_normal(4)
        b = np.random.default_rng(children[i]).standard_normal(4)
        assert np.array_equal(a, b)
    plan = _mc().plan()
    # the draws have the requested mean / spread (large sample, loose check; the
    # truncation at 0 lies 13 standard errors below the mean and changes neither)
    big = _mc(n_samples=4000, chunk_size=4000).plan()
    k = chunk_values(big, 0)["surface.rolling_K_s_per_m"]
    assert np.mean(k) == pytest.approx(CONCRETE.rolling_K_s_per_m, abs=4 * 0.002 / math.sqrt(4000))
    assert np.std(k) == pytest.approx(0.002, rel=0.1)
    assert plan.n_chunks == 4 and list(plan.chunk_range(3)) == [18, 19]
    assert plan.method == "random" and plan.settings.extra_outputs == ["straight_closed_form"]


def test_in_process_equals_local_cluster_and_scheduler(tmp_path):
    spec = _mc()
    a = run_sweep(spec, tmp_path / "a", figures=False)
    run_sweep(spec, tmp_path / "b", workers=2, figures=False)
    assert (tmp_path / "a" / "results.csv").read_bytes() == (
        tmp_path / "b" / "results.csv"
    ).read_bytes()
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None, silence_logs=40) as cluster:  # fmt: skip
        c = run_sweep(spec, tmp_path / "c", scheduler=cluster.scheduler_address, figures=False)
    pd.testing.assert_frame_equal(a.results, c.results, check_exact=True)
    assert a.chunks_computed == 4 and a.chunks_reused == 0
    # a chunk of the study is the general sweep's chunk of the study's plan
    alone = compute_chunk(spec.plan(), 3)
    for col, v in alone.items():
        np.testing.assert_array_equal(a.results[col].to_numpy()[18:], v, err_msg=col)


def test_interrupted_sweep_resumes_to_the_same_file(tmp_path):
    spec = _mc()
    run_sweep(spec, tmp_path / "ref", figures=False)
    out = tmp_path / "int"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, figures=False, _stop_after=2)
    assert sorted(p.name for p in (out / "chunks").glob("*.npz")) == [
        "chunk_00000.npz",
        "chunk_00001.npz",
    ]
    assert not (out / "results.csv").exists()
    # a half-written (corrupt) chunk is computed again, not trusted
    chunk_path(out, 1).write_bytes(b"garbage")
    res = run_sweep(spec, out, figures=False)
    assert res.chunks_reused == 1 and res.chunks_computed == 3
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref" / "results.csv").read_bytes()


def test_other_sweep_in_directory_refused_unless_restart(tmp_path):
    run_sweep(_mc(n_samples=6), tmp_path / "s", figures=False)
    with pytest.raises(UserInputError):
        run_sweep(_mc(n_samples=6, seed=8), tmp_path / "s", figures=False)
    res = run_sweep(_mc(n_samples=6, seed=8), tmp_path / "s", restart=True, figures=False)
    assert res.chunks_computed == 1


def test_grid_sweep_physics(tmp_path):
    spec = SweepSpec(
        kind="grid",
        surfaces=("concrete", "wood"),
        angles_deg=(40.0, 45.0),
        torques_Nm=(0.05, 0.1),
        chunk_size=3,
        duration_s=12.0,
        dt_s=2e-3,
    )
    res = run_sweep(spec, tmp_path / "g")
    df = res.results
    assert len(df) == 8
    # the old study's case order: angle, then surface, then torque varying fastest
    assert list(df["drive.torques_Nm"][:2]) == ["[0.05, 0.05, 0.05, 0.05]", "[0.1, 0.1, 0.1, 0.1]"]
    assert list(df["surface.preset"][:4]) == ["concrete", "concrete", "wood", "wood"]
    assert list(df["vehicle.roller_angle_deg"]) == [40.0] * 4 + [45.0] * 4
    veh = paper_table_1()
    p, r = veh.wheels[0].load_N, veh.wheels[0].radius_m
    for row in df.itertuples():
        s = SURFACE_PRESETS[row[df.columns.get_loc("surface.preset") + 1]]
        breakaway = s.rolling_F0 * p * r
        if row.wheel_torque_Nm < breakaway:  # held at rest by static resistance
            assert row.stuck_at_end and row.final_speed_m_s == 0.0
            assert row.v_star_closed_m_s == 0.0 and math.isnan(row.time_to_two_thirds_v_star_s)
        else:
            tau = veh.longitudinal_effective_mass_kg / (4 * s.rolling_K_s_per_m * p)
            assert row.v_star_closed_m_s == pytest.approx(
                (row.wheel_torque_Nm / (p * r) - s.rolling_F0) / s.rolling_K_s_per_m
            )
            assert row.time_constant_closed_s == pytest.approx(tau, rel=1e-12)
            assert row.time_to_two_thirds_closed_s == pytest.approx(tau * math.log(3))
            # the run's time to 2/3 of v* against the closed form tau ln 3
            assert row.time_to_two_thirds_v_star_s == pytest.approx(tau * math.log(3), rel=5e-4)
    assert (tmp_path / "g" / "outputs_vs_parameters.png").exists()


def test_cli_sweep_and_resume(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["study", "sweep", "--out", str(out), "--samples", "8", "--chunk-size", "4",
            "--duration", "2", "--dt", "0.002", "-q"]  # fmt: skip
    assert main(args) == 0
    first = (out / "results.csv").read_bytes()
    assert main(args) == 0  # everything reused
    assert (out / "results.csv").read_bytes() == first
    assert main([*args[:-1], "--kind", "nope", "-q"]) == 2
    assert main([*args[:-1], "--seed", "3", "-q"]) == 2  # different sweep, no --restart


def test_killed_subprocess_resumes_to_the_same_file(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "mecanum", "study", "sweep", "--out", str(out),
           "--samples", "40", "--chunk-size", "2", "--duration", "20", "--no-figures",
           "-q"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while proc.poll() is None and len(list((out / "chunks").glob("chunk_*.npz"))) < 2:
            time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    spec = SweepSpec(
        n_samples=40,
        K_std_s_per_m=0.002,
        F0_std=0.005,
        chunk_size=2,
        duration_s=20.0,
        dt_s=1e-3,
    )  # the CLI's defaults
    res = run_sweep(spec, out, figures=False)  # same digest as the CLI's manifest: resumes
    assert res.chunks_reused >= 1 or proc.returncode == 0
    ref = run_sweep(spec, tmp_path / "fresh", figures=False)
    assert (out / "results.csv").read_bytes() == (ref.out_dir / "results.csv").read_bytes()
