"""The user API is reachable from the top level (``import mecanum as mc``), the heavy parts
imported only on first use."""

from __future__ import annotations

import subprocess
import sys

import pytest

import mecanum as mc


def test_every_public_name_resolves() -> None:
    for name in mc.__all__:
        assert getattr(mc, name) is not None, name
    assert "track" in dir(mc) and "read_fis" in dir(mc)


def test_import_does_not_load_the_tracking_or_identification_engines() -> None:
    code = (
        "import sys, mecanum; "
        "print(any(m.startswith(('mecanum.tracking', 'mecanum.identify')) for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_batch_results_as_tables() -> None:
    v = mc.paper_table_1()
    floor = mc.surface_preset("concrete")
    batch = mc.simulate_batch([v, v], floor, [[0.1] * 4, [0.12] * 4], 2.0, 1e-3)
    df = batch.to_dataframe()
    assert set(df["vehicle"]) == {0, 1} and len(df) == 2 * batch.t.size
    s = batch.summary()
    assert len(s) == 2 and s["distance_m"].iloc[1] > s["distance_m"].iloc[0]


def test_a_scenario_with_a_sweep_table_runs_as_a_single_scenario(tmp_path) -> None:
    from mecanum.config import load_scenario

    f = tmp_path / "s.toml"
    f.write_text(
        'duration_s = 1.0\n[sweep]\nsamples = 4\n[sweep.vary]\n"vehicle.mass_kg" = [6, 7]\n'
    )
    assert load_scenario(f).duration_s == 1.0


def test_presets_by_name() -> None:
    a = mc.simulate("paper-table-1", "concrete", [0.1] * 4, 1.0)
    b = mc.simulate(mc.paper_table_1(), mc.surface_preset("concrete"), [0.1] * 4, 1.0)
    assert (a.pose == b.pose).all()
    batch = mc.simulate_batch(["paper-table-1"] * 2, ["marble", "wood"], [0.1] * 4, 1.0)
    assert len(batch) == 2


def test_trajectory_plot_draws_on_the_callers_axes_and_figure():
    """Trajectory.plot takes ax= (speeds, path) or fig= (wheels) and returns what it drew on,
    without touching the backend (the README's notebook promise)."""
    import matplotlib
    from matplotlib.figure import Figure

    import mecanum as mc

    backend = matplotlib.get_backend()
    traj = mc.simulate("paper-table-1", "concrete", [0.1] * 4, 0.2, 1e-3)
    fig = Figure()
    ax = fig.add_subplot()
    assert traj.plot("path", ax=ax) is ax
    assert traj.plot("speeds", ax=ax) is ax
    other = Figure()
    assert traj.plot("wheels", fig=other) is other
    with pytest.raises(mc.UserInputError):
        traj.plot("wheels", ax=ax)
    with pytest.raises(mc.UserInputError):
        traj.plot("bogus")
    assert matplotlib.get_backend() == backend
