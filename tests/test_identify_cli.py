"""`mecanum identify` on the command line: outputs, printed form, exit code 2 on bad data."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import typer
from typer.testing import CliRunner

from mecanum.commands.identify import register
from mecanum.errors import UserInputError
from mecanum.surface import load_surface_library

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"


def _app() -> typer.Typer:
    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:  # keep "identify" as a subcommand
        pass

    return app


def test_cli_writes_all_outputs_and_says_when_the_printed_form_is_used(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(
        _app(),
        ["identify", str(DATA / "synthetic_trials.csv"), "--out", str(out), "--printed-sin"],
    )
    assert res.exit_code == 0, res.output
    for name in (
        "coefficients.csv",
        "surfaces.toml",
        "coastdown_comparison.csv",
        "adhesion_trials.png",
        "coastdown_fit.png",
    ):
        assert (out / name).is_file(), name
    table = pd.read_csv(out / "coefficients.csv")
    assert "coastdown-energy-printed-sin" in set(table["method"])
    printed = table[table["method"] == "coastdown-energy-printed-sin"]
    assert printed["note"].str.contains("as printed").all()
    assert "printed" in res.output
    lib = load_surface_library(out / "surfaces.toml")
    assert set(lib) == {"concrete", "brick", "marble", "wood"}


def test_cli_paper_table3_without_ci(tmp_path):
    out = tmp_path / "t3"
    res = CliRunner().invoke(
        _app(), ["identify", str(DATA / "paper_table3.csv"), "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "coefficients.csv")
    assert len(table) == 6 and table["ci_low"].isna().all() and (table["n"] == 1).all()
    res = CliRunner().invoke(
        _app(),
        ["identify", str(DATA / "paper_table3.csv"), "--out", str(tmp_path / "x"), "--require-ci"],
    )
    assert isinstance(res.exception, UserInputError)
    assert not (tmp_path / "x").exists()


def _bad(tmp_path: Path) -> Path:
    bad = tmp_path / "data.csv"
    bad.write_text(
        "surface,method,direction,trial,force_N,load_N\n"
        "wood,tensile,longitudinal,1,2.3,16.17\n"
        "wood,tensile,longitudinal,2,abc,16.17\n"
    )
    return bad


MESSAGE = "data.csv:3: column force_N = 'abc' is not allowed; expected a number > 0"


def test_command_raises_the_user_error_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(_app(), ["identify", str(_bad(tmp_path)), "--out", str(out)])
    assert isinstance(res.exception, UserInputError)
    assert str(res.exception) == MESSAGE
    assert not out.exists()


def test_mecanum_main_exit_2_one_line_and_no_output(tmp_path, capsys):
    from mecanum.cli import main

    out = tmp_path / "out"
    assert main(["identify", str(_bad(tmp_path)), "--out", str(out)]) == 2
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines() == [f"error: {MESSAGE}"]
    assert not out.exists()
    assert not list(tmp_path.glob(".out.*"))  # no staging directory left behind
    assert main(["identify", str(DATA / "paper_table3.csv"), "--out", str(out),
                 "--require-ci", "--quiet"]) == 2  # fmt: skip
    assert "required by --require-ci" in capsys.readouterr().err
    assert not out.exists()
