"""Sweep folder faults (issue 8: D5-D7, D22, D26 for chunks): nothing is written before every
check has passed, chunks of another sweep or truncated chunks are never trusted, and a
restart never leaves old results beside a new manifest."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from mecanum import io as mio
from mecanum.cli import main
from mecanum.errors import OutputError
from mecanum.studies import sweep as study
from mecanum.sweeps import store

ARGS = ["--samples", "6", "--chunk-size", "3", "--duration", "1", "--dt", "0.002",
        "--no-figures", "-q"]  # fmt: skip


class sw:  # noqa: N801 - the study preset's API, run without figures (faults, not plots)
    SweepSpec = study.SweepSpec
    chunk_path = staticmethod(store.chunk_path)

    @staticmethod
    def run_sweep(spec, out, **kw):
        return study.run_sweep(spec, out, figures=False, **kw)


def _spec(**kw) -> study.SweepSpec:
    base = dict(
        n_samples=6,
        K_std_s_per_m=0.002,
        F0_std=0.005,
        chunk_size=3,
        duration_s=1.0,
        dt_s=2e-3,
    )
    base.update(kw)
    return sw.SweepSpec(**base)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize(
    "bad",
    [
        ["--seed", "-1"],
        ["--scheduler", "tcp://127.0.0.1:9"],
        ["--scheduler", "nonsense"],
        ["--workers", "0"],
        ["--samples", "1000000000000"],
        ["--kind", "random"],
        ["--model", "fast"],
        ["--dt", "nan"],
    ],
)
def test_bad_options_write_nothing(tmp_path, capsys, bad):
    """D7/D22: every check runs before the manifest (or anything else) is written."""
    out = tmp_path / "sw"
    assert main(["study", "sweep", "--out", str(out), *ARGS, *bad]) == 2
    assert _one_line(capsys).startswith("error:")
    assert not out.exists()


def test_restart_without_manifest_discards_foreign_chunks(tmp_path):
    """D5: chunks of another sweep (its manifest lost) are never reused: --restart discards
    them, and even without that a chunk carries its sweep's digest."""
    out = tmp_path / "sw"
    other = sw.run_sweep(_spec(seed=1), out)
    (out / "manifest.json").unlink()
    ref = sw.run_sweep(_spec(seed=2), tmp_path / "ref")
    res = sw.run_sweep(_spec(seed=2), out, restart=True)
    assert res.chunks_reused == 0
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref/results.csv").read_bytes()
    assert not other.results.equals(ref.results)
    # a foreign chunk copied in by hand is recomputed (digest mismatch)
    sw.run_sweep(_spec(seed=1), tmp_path / "s1")
    for p in (tmp_path / "s1/chunks").glob("*.npz"):
        os.replace(p, out / "chunks" / p.name)
    res = sw.run_sweep(_spec(seed=2), out)
    assert res.chunks_reused == 0 and res.chunks_computed == 2
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref/results.csv").read_bytes()


def test_killed_restart_leaves_no_old_results_beside_new_manifest(tmp_path):
    """D5: a --restart interrupted after its first chunk: the old results are gone already,
    the manifest is the new sweep's; rerunning completes the new sweep."""
    out = tmp_path / "sw"
    sw.run_sweep(_spec(seed=1), out)
    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(_spec(seed=2), out, restart=True, _stop_after=1)
    assert not (out / "results.csv").exists() and not (out / "summary.json").exists()
    assert json.loads((out / "manifest.json").read_text())["digest"] == _spec(seed=2).plan().digest
    res = sw.run_sweep(_spec(seed=2), out)
    assert res.chunks_reused == 1


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_truncated_or_corrupt_chunk_is_recomputed(tmp_path, damage):
    """D6: a truncated chunk (BadZipFile) is computed again, not a traceback."""
    out = tmp_path / "sw"
    ref = sw.run_sweep(_spec(), out)
    p = sw.chunk_path(out, 1)
    raw = p.read_bytes()
    p.write_bytes(
        {"truncate": raw[: len(raw) // 2], "empty": b"", "garbage": b"PK\x03\x04" * 9}[damage]
    )
    res = sw.run_sweep(_spec(), out)
    assert res.chunks_reused == 1 and res.chunks_computed == 1
    assert res.results.equals(ref.results)


def test_disk_full_while_writing_a_chunk_is_one_line_then_resumes(tmp_path, monkeypatch, capsys):
    """D26: ENOSPC on a chunk: one line (exit 1), the chunks written so far kept, and the
    rerun resumes from them."""
    out = tmp_path / "sw"
    real = mio.atomic_write_bytes
    calls = []

    def full_on_second(path, data):
        calls.append(path)
        if Path(path).name == "chunk_00001.npz":
            raise OutputError(str(path), OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
        return real(path, data)

    monkeypatch.setattr(store, "atomic_write_bytes", full_on_second)
    assert main(["study", "sweep", "--out", str(out), *ARGS]) == 1
    assert os.strerror(errno.ENOSPC) in _one_line(capsys)
    monkeypatch.undo()
    assert [p.name for p in (out / "chunks").glob("*.npz")] == ["chunk_00000.npz"]
    assert main(["study", "sweep", "--out", str(out), *ARGS[:-1]]) == 0
    assert "1 reused" in capsys.readouterr().out


def test_sweep_refuses_a_foreign_folder(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("x")
    assert main(["study", "sweep", "--out", str(out), *ARGS]) == 2
    assert "--out" in _one_line(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    "bad", [["--workers", "0"], ["--scheduler", "tcp://127.0.0.1:9"], ["--out", ""]]
)
def test_reproduce_checks_options_before_any_work(tmp_path, capsys, bad):
    """D22: reported at once (no progress line, no computation), nothing written."""
    args = ["reproduce", "--out", str(tmp_path / "r"), *bad]
    assert main(args) == 2
    assert _one_line(capsys).startswith("error:")
    assert not (tmp_path / "r").exists()


def test_roller_angle_size_guard_names_the_options(tmp_path, capsys):
    args = [
        "study",
        "roller-angle",
        "--duration",
        "1e7",
        "--dt",
        "0.01",
        "--out",
        str(tmp_path / "r"),
    ]
    assert main(args) == 2
    line = _one_line(capsys)
    assert "--duration" in line and "--dt" in line and "MECANUM_MEMORY_LIMIT" in line
