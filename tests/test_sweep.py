"""Chunked, resumable, Dask-distributed sweeps: same numbers whatever runs them."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mecanum.cli import main
from mecanum.errors import UserInputError
from mecanum.studies.sweep import (
    SweepSpec,
    chunk_cases,
    chunk_path,
    chunk_rng,
    run_sweep,
)
from mecanum.surface import SURFACE_PRESETS
from mecanum.vehicle import paper_table_1

CONCRETE = SURFACE_PRESETS["concrete"]


def _mc(**kw) -> SweepSpec:
    base = dict(
        kind="monte-carlo",
        surfaces=(CONCRETE,),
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
    spec = _mc()
    # the draws have the requested mean / spread (large sample, loose check)
    big = _mc(n_samples=4000, chunk_size=4000)
    k = chunk_cases(big, 0)["rolling_K_s_per_m"]
    assert np.mean(k) == pytest.approx(CONCRETE.rolling_K_s_per_m, abs=4 * 0.002 / math.sqrt(4000))
    assert np.std(k) == pytest.approx(0.002, rel=0.1)
    assert spec.n_chunks == 4 and list(spec.chunk_range(3)) == [18, 19]


def test_in_process_equals_local_cluster_and_scheduler(tmp_path):
    spec = _mc()
    a = run_sweep(spec, tmp_path / "a")
    run_sweep(spec, tmp_path / "b", workers=2)
    assert (tmp_path / "a" / "sweep_results.csv").read_bytes() == (
        tmp_path / "b" / "sweep_results.csv"
    ).read_bytes()
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None, silence_logs=40) as cluster:  # fmt: skip
        c = run_sweep(spec, tmp_path / "c", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(a.results, c.results, check_exact=True)
    assert a.chunks_computed == 4 and a.chunks_reused == 0


def test_interrupted_sweep_resumes_to_the_same_file(tmp_path):
    spec = _mc()
    run_sweep(spec, tmp_path / "ref")
    out = tmp_path / "int"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, _stop_after=2)
    assert sorted(p.name for p in (out / "chunks").glob("*.npz")) == [
        "chunk_00000.npz",
        "chunk_00001.npz",
    ]
    assert not (out / "sweep_results.csv").exists()
    # a half-written (corrupt) chunk is computed again, not trusted
    chunk_path(out, 1).write_bytes(b"garbage")
    res = run_sweep(spec, out)
    assert res.chunks_reused == 1 and res.chunks_computed == 3
    assert (out / "sweep_results.csv").read_bytes() == (
        tmp_path / "ref" / "sweep_results.csv"
    ).read_bytes()


def test_other_sweep_in_directory_refused_unless_restart(tmp_path):
    run_sweep(_mc(n_samples=6), tmp_path / "s")
    with pytest.raises(UserInputError):
        run_sweep(_mc(n_samples=6, seed=8), tmp_path / "s")
    res = run_sweep(_mc(n_samples=6, seed=8), tmp_path / "s", restart=True)
    assert res.chunks_computed == 1


def test_grid_sweep_physics(tmp_path):
    spec = SweepSpec(
        kind="grid",
        surfaces=(CONCRETE, SURFACE_PRESETS["wood"]),
        angles_deg=(40.0, 45.0),
        torques_Nm=(0.05, 0.1),
        chunk_size=3,
        duration_s=12.0,
        dt_s=2e-3,
    )
    res = run_sweep(spec, tmp_path / "g")
    df = res.results
    assert len(df) == 8
    veh = paper_table_1()
    p, r = veh.wheels[0].load_N, veh.wheels[0].radius_m
    for row in df.itertuples():
        s = spec.surfaces[row.surface_index]
        breakaway = s.rolling_F0 * p * r
        if row.torque_Nm < breakaway:  # held at rest by static resistance
            assert not row.moving and row.v_final_m_s == 0.0
        else:
            tau = veh.longitudinal_effective_mass_kg / (4 * s.rolling_K_s_per_m * p)
            assert row.v_star_closed_m_s == pytest.approx(
                (row.torque_Nm / (p * r) - s.rolling_F0) / s.rolling_K_s_per_m
            )
            assert row.time_to_two_thirds_s == pytest.approx(tau * math.log(3), rel=5e-4)


def test_cli_sweep_and_resume(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["study", "sweep", "--out", str(out), "--samples", "8", "--chunk-size", "4",
            "--duration", "2", "--dt", "0.002", "-q"]  # fmt: skip
    assert main(args) == 0
    first = (out / "sweep_results.csv").read_bytes()
    assert main(args) == 0  # everything reused
    assert (out / "sweep_results.csv").read_bytes() == first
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
           "--samples", "40", "--chunk-size", "2", "--duration", "20", "-q"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while proc.poll() is None and len(list((out / "chunks").glob("chunk_*.npz"))) < 2:
            time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    spec = SweepSpec(
        surfaces=(CONCRETE,),
        n_samples=40,
        K_std_s_per_m=0.002,
        F0_std=0.005,
        chunk_size=2,
        duration_s=20.0,
        dt_s=1e-3,
    )  # the CLI's defaults
    res = run_sweep(spec, out)  # same digest as the CLI's manifest: resumes
    assert res.chunks_reused >= 1 or proc.returncode == 0
    ref = run_sweep(spec, tmp_path / "fresh")
    assert (out / "sweep_results.csv").read_bytes() == (
        ref.out_dir / "sweep_results.csv"
    ).read_bytes()
