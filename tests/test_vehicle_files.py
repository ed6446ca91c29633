"""A vehicle from its dimensions, in Python and in TOML (one function behind both), vehicle
files accepted by every command that takes a vehicle, and the keys a table inherits."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import mecanum as mc
from mecanum.config import build_vehicle, load_vehicle_file, parse_scenario
from mecanum.dynamics.exact import mass_matrix
from mecanum.errors import UserInputError
from mecanum.vehicle import computed_values, inherited_keys

AGV = dict(
    mass_kg=22.0,
    wheel_radius_m=0.076,
    half_wheelbase_m=0.25,
    half_track_m=0.22,
    body_length_m=0.6,
    body_width_m=0.45,
    wheel_mass_kg=0.6,
    wheel_width_m=0.05,
)
AGV_TOML = "\n".join(f"{k} = {v}" for k, v in AGV.items())


def test_inertias_from_the_dimensions_are_the_rigid_body_sums() -> None:
    """I_C by paper eq. 14 from the parallel-axis theorem on a box and four discs, and
    J1 = m_w R^2 / 2; written out here independently of the library's helper."""
    v = mc.make_vehicle(**AGV)
    body = 22.0 - 4 * 0.6
    j0 = body * (0.6**2 + 0.45**2) / 12
    j2 = 0.6 * (3 * 0.076**2 + 0.05**2) / 12
    assert v.yaw_inertia_kgm2 == pytest.approx(j0 + 4 * (j2 + 0.6 * (0.25**2 + 0.22**2)))
    np.testing.assert_allclose(v.spin_inertias_kgm2, 0.5 * 0.6 * 0.076**2)
    np.testing.assert_allclose(v.roller_angles_deg, 45.0)
    np.testing.assert_allclose(v.loads_N, 22.0 * 9.80665 / 4)
    assert computed_values(v) == ["wheel_load_N", "wheel_spin_inertia_kgm2", "yaw_inertia_kgm2"]
    assert v.provenance["mass_kg"] == "given"


def test_degrees_and_radians_give_the_same_vehicle_and_not_both() -> None:
    a = mc.make_vehicle(**AGV, roller_angle_deg=[40.0, 45.0, 45.0, 40.0])
    b = mc.make_vehicle(**AGV, roller_angle_rad=np.radians([40.0, 45.0, 45.0, 40.0]))
    assert a == b
    with pytest.raises(UserInputError, match="not together"):
        mc.make_vehicle(**AGV, roller_angle_deg=45.0, roller_angle_rad=math.pi / 4)


def test_given_inertias_are_kept_and_missing_dimensions_are_named() -> None:
    v = mc.make_vehicle(
        mass_kg=6.6, wheel_radius_m=0.05, half_wheelbase_m=0.3, half_track_m=0.28,
        yaw_inertia_kgm2=0.7, wheel_spin_inertia_kgm2=5e-4,
    )  # fmt: skip
    assert v.yaw_inertia_kgm2 == 0.7 and computed_values(v) == ["wheel_load_N"]
    with pytest.raises(UserInputError, match="body_width_m, wheel_width_m to compute it"):
        mc.make_vehicle(
            mass_kg=6.6, wheel_radius_m=0.05, half_wheelbase_m=0.3, half_track_m=0.28,
            body_length_m=0.8, wheel_mass_kg=0.4,
        )  # fmt: skip


def test_python_and_toml_build_the_same_vehicle(tmp_path: Path) -> None:
    f = tmp_path / "agv.toml"
    f.write_text(f'name = "agv-22"\n[vehicle]\n{AGV_TOML}\n')
    from_file = load_vehicle_file(f)
    assert from_file.name == "agv-22" and inherited_keys(from_file) == []
    assert from_file == mc.make_vehicle(**AGV, name="agv-22")
    # the generalised inertia (what the dynamics see) is the same matrix
    np.testing.assert_array_equal(mass_matrix(from_file), mass_matrix(mc.make_vehicle(**AGV)))


def test_the_paper_preset_is_unchanged() -> None:
    v = mc.paper_table_1()
    assert v.yaw_inertia_kgm2 == pytest.approx(0.68732)
    np.testing.assert_allclose(v.loads_N, 16.17)
    np.testing.assert_allclose(v.spin_inertias_kgm2, 5e-4)


def test_a_table_without_preset_lists_what_it_inherited() -> None:
    sc = parse_scenario({"duration_s": 1.0, "vehicle": {"mass_kg": 22.0}})
    v = sc.build_vehicle()
    inherited = inherited_keys(v)
    assert "mass_kg" not in inherited and "wheel_load_N" not in inherited  # given / computed
    assert {"wheel_radius_m", "half_track_m", "body_length_m"} <= set(inherited)
    assert "yaw_inertia_kgm2" not in inherited  # computed from the (inherited) dimensions
    # with a named preset nothing is "inherited" (the preset was asked for)
    named = parse_scenario(
        {"duration_s": 1.0, "vehicle": {"preset": "paper-table-1", "mass_kg": 22.0}}
    ).build_vehicle()
    assert inherited_keys(named) == [] and named.yaw_inertia_kgm2 == v.yaw_inertia_kgm2
    # a full table inherits nothing
    full = parse_scenario({"duration_s": 1.0, "vehicle": AGV}).build_vehicle()
    assert inherited_keys(full) == []


def test_a_scenario_names_a_vehicle_file_relative_to_itself(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "agv.toml").write_text(f'name = "agv"\n[vehicle]\n{AGV_TOML}\n')
    sc_file = tmp_path / "run.toml"
    sc_file.write_text(
        'duration_s = 1.0\n[vehicle]\nfile = "robots/agv.toml"\nroller_angle_deg = 40.0\n'
    )
    v = mc.config.load_scenario(sc_file).build_vehicle()
    np.testing.assert_allclose(v.roller_angles_deg, 40.0)
    assert v.mass_kg == 22.0 and inherited_keys(v) == []
    assert v.provenance["mass_kg"] == "vehicle file robots/agv.toml"
    assert v.provenance["roller_angle_deg"] == "scenario file"


@pytest.mark.parametrize(
    "text, match",
    [
        ('[vehicle]\nmass_kg = "heavy"\n', "vehicle.mass_kg"),
        ("[vehicle]\nwheels = 4\n", "vehicle.wheels"),
        ("colour = 1\n[vehicle]\nmass_kg = 9.0\n", "colour"),
        ("name = 'x'\n", r"\[vehicle\]"),
        ('[vehicle]\npreset = "paper-table-1"\nfile = "a.toml"\n', "preset or file"),
    ],
)
def test_bad_vehicle_files_are_one_line_errors(tmp_path: Path, text, match) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(UserInputError, match=match) as e:
        load_vehicle_file(f)
    assert "\n" not in str(e.value)


def _vehicle_file(tmp_path: Path) -> Path:
    f = tmp_path / "agv.toml"
    f.write_text(f'name = "agv-22"\n[vehicle]\n{AGV_TOML}\n')
    return f


def test_simulate_takes_a_vehicle_file(tmp_path: Path) -> None:
    from mecanum.commands.simulate import run_simulate

    sc = tmp_path / "run.toml"
    sc.write_text("duration_s = 1.0\n[drive]\ntorques_Nm = [0.5, 0.5, 0.5, 0.5]\n")
    s = run_simulate(sc, tmp_path / "o", quiet=True, vehicle_spec=str(_vehicle_file(tmp_path)))
    assert s["vehicle"]["mass_kg"] == 22.0 and s["vehicle_inherited_keys"] == []
    saved = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert saved["vehicle"]["name"] == "agv-22"
    # a scenario without [vehicle] is the paper's vehicle: nothing counts as inherited
    assert run_simulate(sc, tmp_path / "o2", quiet=True)["vehicle_inherited_keys"] == []
    # a [vehicle] table without a preset inherits the keys it does not give, and says so
    sc.write_text(sc.read_text() + "[vehicle]\nmass_kg = 9.0\n")
    s3 = run_simulate(sc, tmp_path / "o3", quiet=True)
    assert "wheel_radius_m" in s3["vehicle_inherited_keys"]
    assert "mass_kg" not in s3["vehicle_inherited_keys"]


def test_the_vehicle_option_accepts_files_and_presets_everywhere(tmp_path: Path) -> None:
    from mecanum.commands.options import resolve_vehicle, vehicle_table

    f = _vehicle_file(tmp_path)
    assert resolve_vehicle(str(f)).name == "agv-22"
    assert resolve_vehicle("paper-table-1") == mc.paper_table_1()
    assert build_vehicle(vehicle_table(str(f))).mass_kg == 22.0
    for bad, match in (("no-such-robot", "vehicle file .* or a preset"), ("gone.toml", "existing")):
        with pytest.raises(UserInputError, match=match):
            resolve_vehicle(bad)


def test_export_and_identify_log_take_a_vehicle_file(tmp_path: Path) -> None:
    from mecanum.commands.export import export_mjcf, export_ros2

    f = _vehicle_file(tmp_path)
    xml = export_mjcf(str(f), tmp_path / "agv.xml").read_text()
    assert "0.076" in xml  # the file's wheel radius
    yaml = export_ros2(str(f), tmp_path / "ros", "mecanum_drive_controller").read_text()
    assert "0.076" in yaml


def test_cli_vehicle_options_reach_every_command(tmp_path: Path) -> None:
    """Every command that takes a vehicle offers --vehicle PRESET|FILE.toml (or a VEHICLE
    argument for export)."""
    from typer.testing import CliRunner

    from mecanum.cli import app

    runner = CliRunner()
    for args in (
        ["simulate"],
        ["identify"],
        ["identify-log"],
        ["track"],
        ["size"],
        ["study", "roller-angle"],
        ["study", "errata"],
        ["validate", "mujoco"],
    ):
        res = runner.invoke(app, [*args, "--help"], env={"COLUMNS": "200"})
        assert res.exit_code == 0, args
        assert "--vehicle" in res.output and "FILE.toml" in res.output, args
