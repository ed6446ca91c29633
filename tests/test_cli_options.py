"""CLI polish (issue 14 item 7): choices shown as choices, flags without a value
placeholder, ``mecanum`` alone prints help and exits 0, the identify table fits 100
columns, and Dask is an optional extra the main commands do not need."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mecanum.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _help(capsys, *args: str) -> str:
    assert main([*args, "--help"]) == 0
    return capsys.readouterr().out


@pytest.fixture(autouse=True)
def _wide(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # help and tables as on a wide terminal


def test_model_choices_come_from_the_models(capsys):
    from mecanum.commands.options import model_names
    from mecanum.dynamics import MODELS

    assert model_names() == tuple(MODELS)
    shown = "[" + "|".join(MODELS) + "]"
    for cmd in (["simulate"], ["study", "sweep"], ["study", "roller-angle"]):
        assert shown in _help(capsys, *cmd), cmd


def test_other_choices_and_no_bool_placeholder(capsys):
    from mecanum import tracking
    from mecanum.commands import track

    assert tuple(track.CONTROLLERS) == tuple(tracking.CONTROLLERS)
    assert tuple(track.ENGINES) == tuple(tracking.ENGINES)
    text = _help(capsys, "track")
    assert "[fuzzy|pid]" in text and "[compiled|simulate]" in text
    assert "[rk4|reference]" in _help(capsys, "simulate")
    assert "[monte-carlo|grid]" in _help(capsys, "study", "sweep")
    for cmd in ([], ["simulate"], ["identify"], ["track"], ["study", "sweep"], ["reproduce"]):
        assert "<bool>" not in _help(capsys, *cmd), cmd


def test_mecanum_alone_prints_help_and_exits_0(capsys):
    for args in ([], ["study"]):
        assert main(args) == 0
        out = capsys.readouterr().out
        assert "Usage" in out and "Commands" in out


def test_identify_table_fits_100_columns(tmp_path, capsys):
    data = str(ROOT / "examples/data/synthetic_trials.csv")
    assert main(["identify", data, "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [ln for ln in lines if ln.lstrip().startswith(("concrete", "brick", "marble", "wood"))]
    assert len(rows) >= 20
    assert all("coastdown" in r or "tilt" in r or "tensile" in r or "breakaway" in r for r in rows)
    assert all(r.count("[") == r.count("]") for r in rows)  # no row wrapped onto two lines
    assert max(len(ln) for ln in lines) <= 100


def test_dask_is_an_extra():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.startswith("dask") for d in meta["dependencies"])
    assert any(d.startswith("dask[distributed]") for d in meta["optional-dependencies"]["dask"])
    assert any(d.startswith("dask[distributed]") for d in meta["optional-dependencies"]["test"])


_BLOCK_DASK = """
import sys
class _Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("dask", "distributed"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, _Block())
"""


def test_main_commands_without_dask(tmp_path):
    """With dask made unimportable: the reproduce path's modules import and a short
    roller-angle study (the batch reproduce runs) works; --workers and --scheduler say in
    one line which extra to install (exit 2)."""
    (tmp_path / "sitecustomize.py").write_text(_BLOCK_DASK)
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{ROOT / 'src'}")

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, *args], capture_output=True, text=True, env=env, cwd=tmp_path
        )

    script = (
        "import sys\n"
        "import mecanum, mecanum.cli, mecanum.studies.reproduce, mecanum.studies.sweep\n"
        "assert 'distributed' not in sys.modules and 'dask' not in sys.modules\n"
        "from mecanum.cli import main\n"
        "sw = ['study', 'sweep', '--samples', '4', '--chunk-size', '2', '--duration', '1',"
        " '--out', 'sw', '-q']\n"
        "print(main(sw))\n"  # in-process tasks need no Dask
        "print(main(['reproduce', '--out', 'r', '--workers', '2']))\n"
        "print(main(['reproduce', '--out', 'r', '--scheduler', 'tcp://127.0.0.1:8786']))\n"
    )
    proc = run("-c", script)
    assert proc.stdout.split() == ["0", "2", "2"], proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 2, proc.stderr
    for opt, line in zip(("--workers", "--scheduler"), lines):
        assert "mecanum[dask]" in line and opt in line
    assert not (tmp_path / "r").exists()


def test_each_command_module_builds_the_command_it_is_named_after():
    # a run imports only the module its first argument names (mecanum.cli.invoked_modules);
    # this holds only if module identify_log registers command identify-log, and so on
    import typer.main

    from mecanum.cli import COMMANDS, invoked_modules, make_app

    for module in COMMANDS:
        name = module.replace("_", "-")
        assert invoked_modules([name, "--help"]) == (module,)
        group = typer.main.get_command(make_app((module,)))
        assert sorted(group.commands) == [name], module
    assert invoked_modules([]) == COMMANDS
    assert invoked_modules(["--version"]) == COMMANDS
    assert invoked_modules(["no-such-command"]) == COMMANDS


def test_a_command_alone_has_the_same_help_as_in_the_whole_app():
    from mecanum.cli import build_command

    whole = build_command()
    for args in (["simulate"], ["study", "roller-angle"], ["export", "ros2"]):
        alone = build_command(args)
        a, b = alone, whole
        for word in args:
            a, b = a.commands[word], b.commands[word]
        ctx_a = a.make_context(" ".join(["mecanum", *args]), ["--help"], resilient_parsing=True)
        ctx_b = b.make_context(" ".join(["mecanum", *args]), ["--help"], resilient_parsing=True)
        assert a.get_help(ctx_a) == b.get_help(ctx_b)
