"""Long runs streamed to disk (mecanum.streaming): the same files and summary as the run
held in memory, memory bounded whatever the duration, the CLI streams past the limit, and
the Python API refuses runs above it."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pandas as pd
import pytest

import mecanum as mc
from mecanum import columns as C
from mecanum.cli import main
from mecanum.errors import UserInputError

ANGLES = np.array([45.0, 45.0, 40.0, 50.0])
TORQUES = [0.12, 0.09, 0.11, 0.10]  # wheel 4 sticks at 2.34 s (tests/test_stick_slip.py)
INITIAL = [0, 0, 0, 1.0, 0, 0]


def _both(tmp_path, model, duration=6.0, chunk_rows=777, **kw):
    veh = mc.paper_table_1(ANGLES)
    mem = mc.simulate(veh, "concrete", TORQUES, duration, 1e-3, model=model, initial=INITIAL,
                      check_validity=False, **kw)  # fmt: skip
    mem.to_csv(tmp_path / "mem.csv")
    run = mc.simulate_to_file(
        veh, "concrete", TORQUES, duration, 1e-3, csv=tmp_path / "s.csv",
        parquet=tmp_path / "s.parquet", model=model, initial=INITIAL,
        chunk_rows=chunk_rows, check_validity=False, **kw,
    )  # fmt: skip
    return mem, run


def test_exact_model_with_a_sticking_wheel_streams_bit_for_bit(tmp_path):
    """The no-slip kernel's state is the 6-vector alone: chunks of 777 samples resumed
    from it give the same bytes, the same Parquet table and the same summary (every
    number, the stick time interpolated across a chunk boundary included)."""
    mem, run = _both(tmp_path, "exact")
    assert run.chunks == math.ceil(6000 / 777) and run.rows == mem.t.size
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "mem.csv").read_bytes()
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "s.parquet"), mem.to_dataframe())
    s = mem.summary()
    assert s["wheel_stick_slip"]["wheel_4"]["stick_times_s"]  # the case does stick
    assert run.summary == s
    assert list(run.summary) == list(s)
    np.testing.assert_array_equal(run.final_state, mem.states[-1])


def test_record_every_and_chunk_of_one_sample_stream_the_same(tmp_path):
    mem, run = _both(tmp_path, "exact", duration=1.0, chunk_rows=2, record_every=10)
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "mem.csv").read_bytes()
    assert run.summary == mem.summary()


def test_slip_model_streams_to_the_integrators_accuracy(tmp_path):
    """The slip kernel keeps a step history (BDF2, contact modes) inside one call: resumed
    at a chunk boundary it restarts with a backward-Euler step, so a streamed run agrees
    with the unchunked one to the integrator's own accuracy (first order in dt at each of
    the few boundaries), not bit for bit."""
    mem, run = _both(tmp_path, "slip", duration=3.0, chunk_rows=1000)
    a = pd.read_csv(tmp_path / "mem.csv")
    b = pd.read_csv(tmp_path / "s.csv")
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for c in (*C.POSE, *C.TWIST, *C.WHEEL_RATES):
        scale = np.max(np.abs(a[c])) + 1e-9
        assert np.max(np.abs(a[c] - b[c])) <= 1e-5 * scale, c
    s = mem.summary()
    for k in ("distance_m", "motor_energy_J", "steady_speed_m_s", "final_speed_m_s"):
        assert run.summary[k] == pytest.approx(s[k], rel=1e-5), k


def _peak_streamed(tmp_path, duration):
    tracemalloc.start()
    mc.simulate_to_file("paper-table-1", "concrete", [0.1] * 4, duration, 1e-3,
                        csv=tmp_path / f"{duration}.csv", chunk_rows=2000,
                        check_validity=False)  # fmt: skip
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_streamed_memory_does_not_grow_with_duration(tmp_path):
    """Peak traced memory of a streamed run of 8 s and of 32 s (4x the samples, 2,000 a
    chunk): the same to 25 %, while the samples alone of the long run would take more."""
    _peak_streamed(tmp_path, 1.0)  # warm: compiled functions loaded
    short, long = _peak_streamed(tmp_path, 8.0), _peak_streamed(tmp_path, 32.0)
    assert long <= 1.25 * short
    assert long < 32_001 * len(C.TRAJECTORY_COLUMNS) * 8


SCENARIO = """
duration_s = 6.0
dt_s = 0.001
[vehicle]
roller_angle_deg = [45.0, 45.0, 40.0, 50.0]
[surface]
preset = "concrete"
[drive]
torques_Nm = [0.12, 0.09, 0.11, 0.10]
[initial]
vx_m_s = 1.0
"""


def test_cli_streams_past_the_memory_limit_with_the_same_files(tmp_path, capsys, monkeypatch):
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    assert main(["simulate", str(sc), "--out", str(tmp_path / "a"), "--parquet"]) == 0
    assert "streaming" not in capsys.readouterr().err
    monkeypatch.setenv("MECANUM_MEMORY_LIMIT", "12M")  # 6,001 x 2,500 B > 12 MiB: 5 chunks of 1,258
    assert main(["simulate", str(sc), "--out", str(tmp_path / "b"), "--parquet"]) == 0
    assert "streaming to disk" in capsys.readouterr().err
    for f in ("trajectory.csv", "trajectory.parquet"):
        assert (tmp_path / "a" / f).read_bytes() != b""
    assert (tmp_path / "a/trajectory.csv").read_bytes() == (
        tmp_path / "b/trajectory.csv"
    ).read_bytes()
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "a/trajectory.parquet"),
        pd.read_parquet(tmp_path / "b/trajectory.parquet"),
    )
    import json

    sa = json.loads((tmp_path / "a/summary.json").read_text())
    sb = json.loads((tmp_path / "b/summary.json").read_text())
    assert sa == sb


def test_python_api_refuses_above_the_limit(monkeypatch):
    monkeypatch.setenv("MECANUM_MEMORY_LIMIT", "1M")
    with pytest.raises(UserInputError, match="MECANUM_MEMORY_LIMIT.*|simulate_to_file") as e:
        mc.simulate("paper-table-1", "concrete", [0.1] * 4, 100.0, 1e-3)
    assert "need about" in str(e.value) and "simulate_to_file" in str(e.value)
    with pytest.raises(UserInputError, match="need about"):
        mc.simulate_batch(["paper-table-1"] * 100, "concrete", [0.1] * 4, 10.0, 1e-3)
    with pytest.raises(UserInputError, match="need about"):
        mc.simulate("paper-table-1", "concrete", [0.1] * 4, 1e6, 1e-300)


def test_streamed_file_is_whole_or_absent(tmp_path):
    """A run that fails part-way (a controller cannot be streamed; here a bad drive) leaves
    no file and no partial file behind."""
    with pytest.raises(UserInputError):
        mc.simulate_to_file("paper-table-1", "concrete", lambda t, s: [0.1] * 4, 1.0,
                            csv=tmp_path / "x.csv")  # fmt: skip
    assert list(tmp_path.iterdir()) == []
