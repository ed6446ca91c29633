"""`mecanum export mjcf` and `mecanum validate mujoco`: files that MuJoCo compiles, the
validation's outputs (on a tiny model and short runs), and bad input rejected with one
line, exit code 2 and nothing written."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from mecanum.cli import main
from mecanum.vehicle import paper_table_1

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra mecanum[mujoco]")


def test_export_per_wheel_angles(tmp_path):
    out = tmp_path / "agv.xml"
    rc = main(
        ["export", "mjcf", "paper-table-1", "-o", str(out), "--roller-angle-deg", "40,45,45,50"]
    )
    assert rc == 0
    assert "roller angles 40 45 45 50 deg" in out.read_text()
    mujoco.MjModel.from_xml_path(str(out))


def test_export_writes_a_model_mujoco_compiles(tmp_path):
    out = tmp_path / "agv.xml"
    rc = main(["export", "mjcf", "paper-table-1", "--out", str(out), "--roller-angle-deg", "30"])
    assert rc == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nu == 4 and m.nbody == 1 + 1 + 4 + 4 * 9
    # a free joint, four suspensions, four hubs and 36 rollers
    assert m.njnt == 1 + 4 + 4 + 36
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    veh = paper_table_1(30.0)
    assert full[0, 0] == pytest.approx(veh.mass_kg, rel=1e-9)
    assert full[5, 5] == pytest.approx(veh.yaw_inertia_kgm2, rel=1e-9)


@pytest.mark.parametrize(
    "args",
    [
        ["export", "mjcf", "no-such-vehicle"],
        ["export", "mjcf", "paper-table-1", "--roller-angle-deg", "95"],
        ["export", "mjcf", "paper-table-1", "--roller-angle-deg", "30,40"],
        ["export", "mjcf", "paper-table-1", "--roller-angle-deg", "30,40,45,99"],
        ["export", "mjcf", "paper-table-1", "--surface", "ice"],
        ["export", "mjcf", "paper-table-1", "--rollers", "2"],
        ["export", "mjcf", "paper-table-1", "--contact", "rubber"],
    ],
)
def test_export_bad_input(tmp_path, capsys, args):
    out = tmp_path / "agv.xml"
    rc = main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "args",
    [
        ["--angles", "30,abc"],
        ["--angles", "95"],
        ["--angles", "45,88"],
        ["--surface", "ice"],
        ["--contact", "stiff,rubber"],
        ["--workers", "0"],
    ],
)
def test_validate_bad_input(tmp_path, capsys, args):
    out = tmp_path / "val"
    rc = main(["validate", "mujoco", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_validation_outputs_on_a_small_model(tmp_path):
    """The study's files and schema, on a small roller model (5 spheres per roller) and
    1 s runs: a smoke test of the pipeline, not of its numbers."""
    from mecanum.surface import surface_preset
    from mecanum.validate.mjcf import RollerDesign
    from mecanum.validate.run import run_validation

    doc = run_validation(
        tmp_path / "val",
        paper_table_1(),
        surface_preset("concrete"),
        angles_deg=(45.0,),
        contacts=("stiff",),
        quick=True,
        workers=1,
        design=RollerDesign(spheres_per_roller=5),
        run_length={"factor": 0.0, "lo": 1.0, "hi": 1.0},
    )
    out = tmp_path / "val"
    for name in ("validation.json", "validation.csv", "speeds.png", "ratios.png", "model.xml"):
        assert (out / name).is_file(), name
    data = json.loads((out / "validation.json").read_text())
    assert data["mujoco_version"] == mujoco.__version__
    assert data["contact"][0]["name"] == "stiff"
    assert {m["label"] for m in data["manoeuvres"]} == {
        "forward@45",
        "lateral@45",
        "rotation@45",
        "curved@45-45-40-50",
    }
    for m in data["manoeuvres"]:
        for key in ("name", "roller_angle_deg", "held_out", "mujoco", "exact", "slip"):
            assert key in m
        assert m["held_out"] == (m["name"] == "curved")
        for model in ("mujoco", "exact"):
            series = pd.read_csv(out / m[model]["series"])
            assert list(series.columns[:4]) == ["t_s", "vx_m_s", "vy_m_s", "omega_rad_s"]
            assert series["t_s"].iloc[-1] == pytest.approx(1.0)
    assert "max_rel_error_held_out" in data
    assert data["speed_ratio_reduced_vs_mujoco"] > 1.0
    assert doc["fit"] == ["forward@45", "lateral@45", "rotation@45"]
    table = pd.read_csv(out / "validation.csv")
    assert len(table) == 4
