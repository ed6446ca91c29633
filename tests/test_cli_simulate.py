"""`mecanum simulate`: outputs of a good scenario, and every class of bad input rejected
with one line, exit code 2, no traceback and no output written."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import example_scenario_files
from mecanum.cli import main

ROOT = Path(__file__).resolve().parents[1]
GOOD = """
model = "exact"
duration_s = 2.0
dt_s = 0.001
[vehicle]
preset = "paper-table-1"
roller_angle_deg = 45.0
[surface]
preset = "concrete"
[drive]
torques_Nm = [0.1, 0.1, 0.1, 0.1]
"""

REQUIRED_COLUMNS = [
    "t_s",
    "X_m",
    "Y_m",
    "psi_rad",
    "vx_m_s",
    "vy_m_s",
    "omega_rad_s",
    "phi_dot_1_rad_s",
    "phi_dot_2_rad_s",
    "phi_dot_3_rad_s",
    "phi_dot_4_rad_s",
    "M_1_Nm",
    "M_2_Nm",
    "M_3_Nm",
    "M_4_Nm",
]


def _run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_good_scenario_writes_everything(tmp_path: Path, capsys) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text(GOOD)
    out = tmp_path / "out"
    code, _, err = _run(capsys, "simulate", str(sc), "--out", str(out), "--plots")
    assert code == 0, err
    df = pd.read_csv(out / "trajectory.csv")
    assert list(df.columns[: len(REQUIRED_COLUMNS)]) == REQUIRED_COLUMNS
    assert len(df) == 2001
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "steady_speed_m_s",
        "time_to_two_thirds_steady_s",
        "distance_m",
        "final_pose",
        "motor_energy_J",
        "resistance_energy_J",
    ):
        assert key in summary
    for png in ("speeds.png", "path.png", "wheels.png"):
        assert (out / png).stat().st_size > 1000
    # Consistency with physics, not with the code: distance = integral of speed, and the
    # motor work splits into kinetic energy and resistance losses (energy balance).
    dist = np.trapezoid(np.hypot(df.vx_m_s, df.vy_m_s), df.t_s)
    assert summary["distance_m"] == pytest.approx(dist, rel=1e-9)
    assert summary["motor_energy_J"] == pytest.approx(
        summary["kinetic_energy_change_J"] + summary["resistance_energy_J"], rel=1e-5
    )


def test_paper_model_switch(tmp_path: Path, capsys) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text(GOOD.replace("roller_angle_deg = 45.0", "roller_angle_deg = 40.0"))
    code, _, err = _run(
        capsys, "simulate", str(sc), "--out", str(tmp_path / "o"), "--model", "paper"
    )
    assert code == 0, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["model"] == "paper"
    # printed model at 40 deg: vx' = R (4M - 4Mc) / (4 (A + D)) with 4 (A + D) / R^2 =
    # m / (2 sin^2 d) + 4 J1 / R^2 (eq. 28): initial acceleration from rest (docs/design.md 3)
    df = pd.read_csv(tmp_path / "o" / "trajectory.csv")
    m_eff = 6.6 / (2 * math.sin(math.radians(40)) ** 2) + 4 * 5e-4 / 0.05**2
    from mecanum import surface_preset

    f0 = surface_preset("concrete").rolling_F0
    a0 = 4 * (0.1 - f0 * 16.17 * 0.05) / 0.05 / m_eff
    assert df.vx_m_s[1] / 0.001 == pytest.approx(a0, rel=1e-3)


BAD = {
    "unknown top key": (GOOD + "\nspeed = 3\n", "speed"),
    "unknown vehicle key": (
        GOOD.replace('preset = "paper-table-1"', 'preset = "paper-table-1"\nmas_kg = 6'),
        "mas_kg",
    ),
    "negative mass": (
        GOOD.replace("roller_angle_deg = 45.0", "roller_angle_deg = 45.0\nmass_kg = -1.0"),
        "mass_kg",
    ),
    "roller angle 95": (GOOD.replace("45.0", "95.0"), "roller_angle_deg"),
    "three angles": (GOOD.replace("45.0", "[40.0, 45.0, 50.0]"), "roller_angle_deg"),
    "nan torque": (GOOD.replace("[0.1, 0.1, 0.1, 0.1]", "[0.1, nan, 0.1, 0.1]"), "torques_Nm"),
    "three torques": (GOOD.replace("[0.1, 0.1, 0.1, 0.1]", "[0.1, 0.1, 0.1]"), "torques_Nm"),
    "dt not dividing": (GOOD.replace("dt_s = 0.001", "dt_s = 0.0007"), "dt_s"),
    "dt too large": (GOOD.replace("dt_s = 0.001", "dt_s = 0.5"), "dt_s"),
    "unknown surface": (GOOD.replace('preset = "concrete"', 'preset = "ice"'), "ice"),
    "unknown model": (GOOD.replace('model = "exact"', 'model = "magic"'), "model"),
    "bad toml": ("model = = 3", "TOML"),
    "drive both": (GOOD + "\n[[drive.schedule]]\nt_s = 0.0\ntorques_Nm = [0,0,0,0]\n", "drive"),
    "paper model per-wheel angles": (
        GOOD.replace('model = "exact"', 'model = "paper"').replace(
            "45.0", "[40.0, 45.0, 45.0, 40.0]"
        ),
        "roller_angle_deg",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenarios_one_line_exit_2_nothing_written(case: str, tmp_path: Path, capsys) -> None:
    text, must_name = BAD[case]
    sc = tmp_path / "bad.toml"
    sc.write_text(text)
    out = tmp_path / "out"
    code, _, err = _run(capsys, "simulate", str(sc), "--out", str(out))
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error:")
    assert must_name in lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not any("mecanum-stage" in p.name for p in tmp_path.iterdir())


def test_missing_file_and_bad_flags(tmp_path: Path, capsys) -> None:
    code, _, err = _run(
        capsys, "simulate", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")
    )
    assert code == 2 and "nope.toml" in err and len(err.strip().splitlines()) == 1
    sc = tmp_path / "s.toml"
    sc.write_text(GOOD)
    code, _, err = _run(
        capsys, "simulate", str(sc), "--out", str(tmp_path / "o"), "--model", "fast"
    )
    assert code == 2 and "--model" in err
    code, _, err = _run(capsys, "simulate", str(sc))
    assert code == 2 and "--out" in err
    assert not (tmp_path / "o").exists()


def test_failed_run_keeps_previous_output(tmp_path: Path, capsys) -> None:
    """A failing re-run into the same folder leaves the earlier results untouched."""
    sc = tmp_path / "s.toml"
    sc.write_text(GOOD)
    out = tmp_path / "out"
    assert _run(capsys, "simulate", str(sc), "--out", str(out))[0] == 0
    before = (out / "summary.json").read_bytes()
    sc.write_text(GOOD.replace("45.0", "95.0"))
    assert _run(capsys, "simulate", str(sc), "--out", str(out))[0] == 2
    assert (out / "summary.json").read_bytes() == before


def test_console_script_and_help() -> None:
    """The installed command works in a fresh process, and every command has help."""
    for args in (
        ["--help"],
        ["simulate", "--help"],
        ["identify", "--help"],
        ["track", "--help"],
        ["study", "--help"],
        ["reproduce", "--help"],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "mecanum", *args], capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 0, (args, proc.stderr)
        assert "Usage" in proc.stdout
    proc = subprocess.run(
        [sys.executable, "-m", "mecanum", "--version"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and proc.stdout.startswith("mecanum ")


@pytest.mark.parametrize(
    "example",
    [p.name for p in example_scenario_files()],
)
def test_every_example_scenario_runs(example: str, tmp_path: Path, capsys) -> None:
    code, _, err = _run(
        capsys, "simulate", str(ROOT / "examples" / example), "--out", str(tmp_path / "o")
    )
    assert code == 0, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert not s["slip_predicted"]


def test_identified_surfaces_feed_the_simulator(tmp_path: Path, capsys) -> None:
    """identify -> surfaces.toml -> simulate --surfaces (and a scenario naming the library):
    the run uses the identified coefficients, and its steady speed is the closed form
    v* = (M / (P R) - F0) / K of those coefficients (docs/design.md 3)."""
    import tomllib

    lib = tmp_path / "lib"
    code, _, err = _run(
        capsys,
        "identify",
        str(ROOT / "examples/data/synthetic_trials.csv"),
        "--out",
        str(lib),
        "--no-plots",
        "--quiet",
    )
    assert code == 0, err
    table = tomllib.loads((lib / "surfaces.toml").read_text())["surfaces"]["wood"]
    sc = tmp_path / "s.toml"
    sc.write_text(
        GOOD.replace('preset = "concrete"', 'preset = "wood"').replace(
            "duration_s = 2.0", "duration_s = 40.0"
        )
    )
    out = tmp_path / "o"
    code, _, err = _run(
        capsys, "simulate", str(sc), "--out", str(out), "--surfaces", str(lib / "surfaces.toml")
    )
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["surface"]["rolling_K_s_per_m"] == pytest.approx(table["rolling_K_s_per_m"])
    assert s["surface"]["rolling_F0"] == pytest.approx(table["rolling_F0"])
    v_star = (0.1 / (16.17 * 0.05) - table["rolling_F0"]) / table["rolling_K_s_per_m"]
    assert s["steady_speed_m_s"] == pytest.approx(v_star, rel=1e-3)
    # the same library named from the scenario file
    sc.write_text(
        sc.read_text().replace(
            'preset = "wood"', f'preset = "wood"\nlibrary = "{lib / "surfaces.toml"}"'
        )
    )
    code, _, err = _run(capsys, "simulate", str(sc), "--out", str(tmp_path / "o2"))
    assert code == 0, err
    s2 = json.loads((tmp_path / "o2" / "summary.json").read_text())
    assert s2["surface"] == s["surface"]


def test_trajectory_notebook_helpers() -> None:
    """plot() gives labelled figures; repr() summarises without dumping arrays."""
    import mecanum as mc
    from mecanum.errors import UserInputError

    tr = mc.simulate(mc.paper_table_1(), mc.surface_preset("concrete"), [0.1] * 4, 1.0)
    for kind in ("speeds", "path", "wheels"):
        fig = tr.plot(kind).figure  # an Axes, or the Figure of a multi-panel plot
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert all(ax.get_ylabel() for ax in axes) and axes[-1].get_xlabel()
        assert "[" in axes[-1].get_xlabel()  # units in the label
    assert "samples" in repr(tr) and len(repr(tr)) < 300
    with pytest.raises(UserInputError):
        tr.plot("polar")


def test_plots_only_when_asked(tmp_path: Path, capsys) -> None:
    """Without --plots the command writes the table and the summary only (matplotlib is
    the slowest part of a short run); the printed line lists what was written."""
    sc = tmp_path / "s.toml"
    sc.write_text(GOOD)
    out = tmp_path / "out"
    code, stdout, err = _run(capsys, "simulate", str(sc), "--out", str(out))
    assert code == 0, err
    assert not list(out.glob("*.png"))
    assert "summary.json" in stdout and "png" not in stdout
