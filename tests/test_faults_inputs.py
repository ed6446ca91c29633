"""Hostile and odd inputs (issue 8: D8-D15, D17-D19, D21, D24, D25): every one ends in one
line naming what the user typed, exit code 2, no traceback, nothing written."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import mecanum as mc
from mecanum.cli import main
from mecanum.errors import UserInputError, show_value
from mecanum.limits import first_nonfinite_time, memory_limit_bytes, require_finite_run

ROOT = Path(__file__).resolve().parents[1]
TRIALS = ROOT / "examples/data/synthetic_trials.csv"
GOOD = """duration_s = 0.2
dt_s = 0.001
[drive]
torques_Nm = [0.1, 0.1, 0.1, 0.1]
"""


def _fails(capsys, args: list[str], *must_name: str, code: int = 2) -> str:
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == code, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("error:")
    for s in must_name:
        assert s in lines[0], lines[0]
    return lines[0]


def _sim(tmp_path: Path, text: str | bytes, *extra: str) -> list[str]:
    sc = tmp_path / "s.toml"
    sc.write_bytes(text if isinstance(text, bytes) else text.encode())
    return ["simulate", str(sc), "--out", str(tmp_path / "out"), *extra]


# ---- D9, D19: unreadable or oddly encoded files --------------------------------------------
def _unreadable(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "folder").mkdir()
    (tmp_path / "plain").write_text("x")
    (tmp_path / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe\x00")
    (tmp_path / "latin1.toml").write_bytes('title = "b\xe9ton"\n'.encode("latin-1"))
    loop = tmp_path / "loop"
    with pytest.MonkeyPatch.context():
        os.symlink(loop, loop)
    return {
        "missing": tmp_path / "nope.toml",
        "a folder": tmp_path / "folder",
        "under a file": tmp_path / "plain" / "x.toml",
        "binary": tmp_path / "binary.toml",
        "latin-1": tmp_path / "latin1.toml",
        "symlink loop": loop,
        "device": Path("/dev/zero"),
    }


@pytest.mark.parametrize(
    "kind", ["missing", "a folder", "under a file", "binary", "latin-1", "symlink loop", "device"]
)
def test_unreadable_inputs_of_every_command(tmp_path, capsys, kind):
    bad = _unreadable(tmp_path)[kind]
    sc = tmp_path / "good.toml"
    sc.write_text(GOOD)
    out = str(tmp_path / "out")
    _fails(capsys, ["simulate", str(bad), "--out", out], "SCENARIO")
    _fails(capsys, ["simulate", str(sc), "--out", out, "--surfaces", str(bad)], "--surfaces")
    _fails(capsys, ["identify", str(bad), "--out", out], "DATA")
    _fails(capsys, ["track", str(bad), "--out", out], "SCENARIO")
    wp = tmp_path / "track.toml"
    wp.write_text(f'duration_s = 1.0\n[reference]\ntype = "waypoints"\nfile = "{bad}"\n')
    _fails(capsys, ["track", str(wp), "--out", out], "reference.file")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("encoding", ["utf-16", "utf-8-sig", "utf-16-be"])
def test_bom_and_utf16_files_are_read(tmp_path, encoding):
    """D9/D19: PowerShell 5's UTF-16 and Excel's "CSV UTF-8" (a BOM) are decoded, for the
    scenario, the trials and the waypoints."""
    from mecanum.config import load_scenario
    from mecanum.control.trajectories import read_waypoints_csv
    from mecanum.identify import load_trials

    def encoded(text: str) -> bytes:
        raw = text.encode(encoding)
        return b"\xfe\xff" + raw if encoding == "utf-16-be" else raw  # BE: BOM by hand

    sc = tmp_path / "s.toml"
    sc.write_bytes(encoded('title = "béton"\n' + GOOD))
    assert load_scenario(sc).title == "béton"
    trials = tmp_path / "t.csv"
    trials.write_bytes(encoded(TRIALS.read_text(encoding="utf-8")))
    assert load_trials(trials).shape[0] == load_trials(TRIALS).shape[0]
    wp = tmp_path / "wp.csv"
    wp.write_bytes(encoded("x_m,y_m\n0,0\n1,0\n2,1\n"))
    assert read_waypoints_csv(wp).shape == (3, 2)


# ---- D14: strict numbers ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("mass_kg = true", "vehicle.mass_kg"),
        ('mass_kg = "6.6"', "vehicle.mass_kg"),
        ("wheel_load_N = true", "vehicle.wheel_load_N"),
        ("roller_angle_deg = true", "vehicle.roller_angle_deg"),
    ],
)
def test_booleans_and_quoted_numbers_are_not_numbers(tmp_path, capsys, line, key):
    text = GOOD + f"[vehicle]\n{line}\n"
    _fails(capsys, _sim(tmp_path, text), key)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "text",
    [
        GOOD.replace("[0.1, 0.1, 0.1, 0.1]", "[true, 0.1, 0.1, 0.1]"),
        GOOD.replace("duration_s = 0.2", "duration_s = true"),
        GOOD.replace("duration_s = 0.2", 'duration_s = "0.2"'),
        GOOD + "record_every = 2.0\n",
        GOOD + "[surface]\nrolling_F0 = true\n",
        GOOD + "[initial]\nvx_m_s = false\n",
    ],
)
def test_no_lax_coercion_anywhere(tmp_path, capsys, text):
    _fails(capsys, _sim(tmp_path, text))


# ---- D15: bounded initial state, divergence is an error ---------------------------------------
@pytest.mark.parametrize(
    ("line", "key"),
    [("omega_rad_s = 1e6", "omega_rad_s"), ("vx_m_s = 1e300", "vx_m_s"), ("X_m = 1e12", "X_m")],
)
def test_initial_state_is_bounded(tmp_path, capsys, line, key):
    _fails(capsys, _sim(tmp_path, GOOD + f"[initial]\n{line}\n"), f"initial.{key}")


def test_nonfinite_run_is_an_error_naming_the_first_time():
    t = np.arange(5) * 0.1
    s = np.zeros((5, 6))
    assert first_nonfinite_time(t, s) is None
    s[3, 4] = math.inf
    s[4, :] = math.nan
    assert first_nonfinite_time(t, s) == pytest.approx(0.3)
    with pytest.raises(UserInputError, match=r"t = 0\.3 s"):
        require_finite_run(t, s, "s.toml")


# ---- D8: size guard --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "change",
    [
        ("duration_s = 0.2", "duration_s = 1e6"),
        ("dt_s = 0.001", "dt_s = 1e-300"),
    ],
)
def test_oversized_run_refused_with_the_estimate(tmp_path, capsys, change):
    line = _fails(capsys, _sim(tmp_path, GOOD.replace(*change)), "memory", "MECANUM_MEMORY_LIMIT")
    assert "need about" in line


def test_memory_limit_can_be_raised(tmp_path, capsys, monkeypatch):
    text = GOOD.replace("duration_s = 0.2", "duration_s = 2.0")
    monkeypatch.setenv("MECANUM_MEMORY_LIMIT", "1M")
    assert memory_limit_bytes() == 2**20
    _fails(capsys, _sim(tmp_path, text), "1 MiB")
    monkeypatch.setenv("MECANUM_MEMORY_LIMIT", "1G")
    assert main(_sim(tmp_path, text)) == 0
    monkeypatch.setenv("MECANUM_MEMORY_LIMIT", "lots")
    _fails(capsys, _sim(tmp_path, text), "MECANUM_MEMORY_LIMIT")


@pytest.mark.parametrize(
    "reference",
    [
        'type = "line"\nlength_m = 1e9',
        'type = "sinusoid"\nwavelength_m = 1e-4',
        'type = "circle"\nradius_m = 1e12',
    ],
)
def test_oversized_path_refused(tmp_path, capsys, reference):
    sc = tmp_path / "t.toml"
    sc.write_text(f"duration_s = 1.0\n[reference]\n{reference}\n")
    _fails(capsys, ["track", str(sc), "--out", str(tmp_path / "o")], "path samples")


def test_oversized_sweep_refused_before_writing(tmp_path, capsys):
    out = tmp_path / "sw"
    _fails(capsys, ["study", "sweep", "--out", str(out), "--samples", "1000000000000"], "--samples")
    assert not out.exists()


# ---- D10-D13: studies and tracking on odd but valid values -----------------------------------
def _lib(tmp_path: Path, k: float, f0: float) -> Path:
    p = tmp_path / "lib.toml"
    p.write_text(
        f"[surfaces.odd]\nrolling_K_s_per_m = {k}\nrolling_F0 = {f0}\n"
        "adhesion_longitudinal = 0.4\nadhesion_lateral = 0.4\n"
    )
    return p


@pytest.mark.parametrize("dt", ["0", "nan", "-1", "inf", "0.5"])
def test_errata_bad_dt(tmp_path, capsys, dt):
    _fails(capsys, ["study", "errata", "--dt", dt, "--out", str(tmp_path / "e")], "--dt")
    assert not (tmp_path / "e").exists()


@pytest.mark.parametrize(("k", "f0", "key"), [(0.0, 0.05, "rolling_K"), (0.03, 1.0, "rolling_F0")])
def test_errata_refuses_floors_it_cannot_use(tmp_path, capsys, k, f0, key):
    lib = _lib(tmp_path, k, f0)
    args = ["study", "errata", "--surfaces", str(lib), "--surface", "odd", "--out"]
    _fails(capsys, [*args, str(tmp_path / "e")], key, "odd")


def test_roller_angle_study_runs_on_a_floor_without_K(tmp_path, capsys):
    """D11: K = 0 is valid: the study runs; v* and tau are infinite, the run accelerates."""
    import pandas as pd

    lib = _lib(tmp_path, 0.0, 0.05)
    out = tmp_path / "ra"
    args = ["study", "roller-angle", "--angles", "45", "--surfaces", str(lib), "--surface",
            "odd", "--duration", "2", "--out", str(out), "-q"]  # fmt: skip
    assert main(args) == 0, capsys.readouterr().err
    df = pd.read_csv(out / "roller_angle_summary.csv")
    assert np.isinf(df.tau_closed_s).all() and (df.v_final_m_s > 0).all()


def test_roller_angle_study_tiny_angle(tmp_path, capsys):
    """D12: 1e-300 deg overflows the printed model: refused with the allowed range."""
    _fails(
        capsys,
        ["study", "roller-angle", "--angles", "1e-300", "--out", str(tmp_path / "r")],
        "--angles",
        "0.5",
    )


def test_track_tiny_circle_runs(tmp_path, capsys):
    """D13: a 1 um circle used to overflow the kernel's search window (numba error)."""
    sc = tmp_path / "c.toml"
    sc.write_text('duration_s = 0.5\n[reference]\ntype = "circle"\nradius_m = 1e-6\n')
    rc = main(["track", str(sc), "--out", str(tmp_path / "o"), "--no-compare"])
    err = capsys.readouterr().err
    assert rc in (0, 2) and "Traceback" not in err


def test_sweep_negative_torques_closed_form(tmp_path):
    """D17: a negative torque drives backwards at the same speed: v* and t_2/3 are those of
    the positive torque (speeds are magnitudes), X_final is negative."""
    import pandas as pd

    out = tmp_path / "g"
    args = ["study", "sweep", "--kind", "grid", "--torques=-0.1,0.1", "--duration", "10",
            "--dt", "0.002", "--out", str(out), "--no-figures", "-q"]  # fmt: skip
    assert main(args) == 0
    df = pd.read_csv(out / "results.csv")
    neg, pos = df[df.wheel_torque_Nm < 0].iloc[0], df[df.wheel_torque_Nm > 0].iloc[0]
    assert (
        neg.v_star_closed_m_s == pytest.approx(pos.v_star_closed_m_s) and pos.v_star_closed_m_s > 1
    )
    assert neg.time_to_two_thirds_v_star_s == pytest.approx(pos.time_to_two_thirds_v_star_s)
    assert neg.final_X_m == pytest.approx(-pos.final_X_m)


# ---- D18, D24, D25: messages and the Python API ------------------------------------------------
def test_messages_name_what_the_user_typed(tmp_path, capsys):
    _fails(capsys, ["identify", str(TRIALS), "--out", str(tmp_path / "o"), "--vehicle", "x"],
           "--vehicle")  # fmt: skip
    text = GOOD + '[surface]\nlibrary = "missing.toml"\n'
    _fails(capsys, _sim(tmp_path, text), "[surface] library", "missing.toml")
    line = _fails(capsys, _sim(tmp_path, GOOD + "[[drive.schedule]]\nt_s = 0.0\n"
                               "torques_Nm = [0, 0, 0, 0]\n"))  # fmt: skip
    assert "{" not in line and "drive" in line
    line = _fails(capsys, ["study", "sweep", "--duration", "1", "--dt", "0.3", "--out",
                           str(tmp_path / "s")], "--dt")  # fmt: skip
    assert "dt_s" not in line and "record_every" not in line
    assert show_value(np.float64(40.0)) == "40.0"


def test_huge_title_is_refused(tmp_path, capsys):
    """D24: a 1 MB title used to crash matplotlib; the message is cut to one short line."""
    line = _fails(capsys, _sim(tmp_path, GOOD + f'title = "{"x" * 1_000_000}"\n'), "title")
    assert len(line) < 400


def test_python_api_errors():
    """D25: the project's error, not a numpy broadcast error or a 1 s run."""
    with pytest.raises(UserInputError, match="roller_angle_deg"):
        mc.paper_table_1(roller_angle_deg=[40.0, 45.0])
    with pytest.raises(UserInputError, match="duration_s"):
        mc.simulate(mc.paper_table_1(), mc.surface_preset("concrete"), [0.1] * 4, duration_s=True)


def test_a_surface_given_numpy_numbers_holds_floats_and_simulates():
    """Coefficients from numpy (a scalar, a 0-d array) are stored as floats: the surface
    stays hashable (the set-up caches per vehicle-floor pair) and simulates as the same
    floor given floats; an array of several values is refused with one line."""
    s = mc.Surface("np", np.array(0.0263), np.float64(0.042), np.float32(0.5), 0.4)
    assert all(
        type(v) is float
        for v in (s.rolling_K_s_per_m, s.rolling_F0, s.adhesion_longitudinal, s.adhesion_lateral)
    )
    same = mc.Surface("np", 0.0263, 0.042, float(np.float32(0.5)), 0.4)
    a = mc.simulate(mc.paper_table_1(), s, [0.1] * 4, 0.2)
    b = mc.simulate(mc.paper_table_1(), same, [0.1] * 4, 0.2)
    np.testing.assert_array_equal(a.states, b.states)
    with pytest.raises(UserInputError, match="rolling_F0"):
        mc.Surface("bad", 0.02, np.array([0.04, 0.05]), 0.5, 0.4)
