"""The model registry: every registered model runs through the same simulate(),
simulate_batch(), Trajectory, scenario schema and CLI; validity warnings of no-slip runs."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import mecanum as mc
from mecanum.config import Scenario
from mecanum.dynamics import MODELS, get_model
from mecanum.dynamics.layout import KERNEL_PARAMS, Layout, PackedRow
from mecanum.errors import UserInputError
from mecanum.validity import AdhesionExceededWarning

CONCRETE = mc.surface_preset("concrete")
MARBLE = mc.surface_preset("marble")


def test_registry_names_reach_the_schema_and_errors():
    assert list(MODELS)[:2] == ["exact", "paper"] and "slip" in MODELS
    for name in MODELS:
        assert Scenario(model=name).model == name
    with pytest.raises(UserInputError, match="one of exact, paper"):
        get_model("nope", "--model")


def test_layout_offsets_follow_the_declaration_and_rows_read_by_name():
    lay = Layout("t", [("a", (2, 3), ""), ("b", (), ""), ("c", (4,), "")])
    assert (lay.offset("a"), lay.offset("b"), lay.offset("c"), lay.size) == (0, 6, 7, 11)
    row = PackedRow(lay, lay.pack({"a": np.arange(6.0).reshape(2, 3), "b": 7.0, "c": 1.0}))
    assert row.a.shape == (2, 3) and row.b == 7.0 and np.all(row.c == 1.0)
    with pytest.raises(ValueError, match="missing"):
        lay.pack({"a": 0.0})
    tr = mc.simulate(mc.paper_table_1(), CONCRETE, [0.1] * 4, 0.1)
    assert tr.params.layout is KERNEL_PARAMS
    np.testing.assert_array_equal(tr.params.R, tr.vehicle.radii_m)


@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_runs_single_and_batched(name):
    """Same torques above breakaway on concrete: every model moves forward, and the batch
    (mixed with the exact model) equals the single runs."""
    veh = mc.paper_table_1()
    single = mc.simulate(veh, CONCRETE, [0.1] * 4, 0.5, model=name)
    assert single.vx[-1] > 0.05 and single.states.shape[1] == get_model(name).state_dim
    batch = mc.simulate_batch([veh, veh], CONCRETE, [0.1] * 4, 0.5, model=[name, "exact"])
    np.testing.assert_allclose(batch[0].pose, single.pose, rtol=0, atol=1e-12)
    assert isinstance(batch, mc.BatchTrajectory) and batch.states.shape[:2] == (501, 2)
    df = single.to_dataframe()
    assert {"stuck_1", "stuck_4", "adhesion_use_1"} <= set(df.columns)


@pytest.mark.parametrize("name", ["exact", "paper"])
def test_prepared_rows_are_fresh_copies_of_the_packing(name):
    """prepare() packs a vehicle on a floor once (cached per distinct pair): every call
    gets a writeable row of its own, bitwise the packing (model.pack), and writing into
    one changes no later one; another floor or slope gets its own packing."""
    from mecanum.dynamics import model as M
    from mecanum.dynamics.noslip import loaded

    veh = mc.paper_table_1()
    spec = get_model(name)
    a = spec.prepare(veh, CONCRETE, 1e-3)
    b = spec.prepare(veh, CONCRETE, 1e-3)
    assert a.params.row is not b.params.row and a.params.row.flags.writeable
    np.testing.assert_array_equal(a.params.row, M.pack(a.form, a.vehicle, CONCRETE))
    a.params.row[:] = np.nan
    c = spec.prepare(veh, CONCRETE, 1e-3)
    np.testing.assert_array_equal(c.params.row, b.params.row)
    d = spec.prepare(veh, MARBLE, 1e-3, 0.1)
    slope_veh, _ = loaded(veh, 0.1)
    assert d.vehicle == slope_veh
    np.testing.assert_array_equal(d.params.row, M.pack(d.form, slope_veh, MARBLE))


def test_simulate_keeps_the_integrator_array_and_hands_out_views_of_it():
    """simulate()'s pose and twist are the recorded states as the integrator wrote them
    (views of the one array the derived signals read, no copies); ``states`` is a copy."""
    tr = mc.simulate(mc.paper_table_1(), CONCRETE, [0.09, 0.12, 0.09, 0.12], 0.5)
    full = tr.states
    np.testing.assert_array_equal(tr.pose, full[:, :3])
    np.testing.assert_array_equal(tr.twist, full[:, 3:6])
    assert tr.pose.base is not None and tr.pose.base is tr.twist.base
    assert not np.shares_memory(full, tr.pose)


def test_no_slip_run_past_adhesion_warns_and_says_from_when():
    """1 N m per wheel on marble demands ~10x the grip: the exact model warns (a named
    warning) and its summary says from when it is invalid and that 'slip' is the model;
    the slip model itself is bounded by the adhesion and does not warn."""
    veh = mc.paper_table_1()
    with pytest.warns(AdhesionExceededWarning, match="use --model slip"):
        tr = mc.simulate(veh, MARBLE, [1.0] * 4, 0.5)
    s = tr.summary()
    assert s["adhesion_exceeded_from_s"] == 0.0 and s["valid_model_for_run"] == "slip"
    with warnings.catch_warnings():
        warnings.simplefilter("error", AdhesionExceededWarning)
        sl = mc.simulate(veh, MARBLE, [1.0] * 4, 0.5, model="slip")
    assert sl.summary()["adhesion_exceeded_from_s"] is None
    assert sl.accel[-1, 0] < 1.2 * MARBLE.adhesion_longitudinal * 9.81


def test_cli_model_choice_and_warning_line(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(
        'duration_s = 0.2\n[surface]\npreset = "marble"\n[drive]\ntorques_Nm = [1, 1, 1, 1]\n'
    )
    for model in ("exact", "slip"):
        out = tmp_path / model
        r = subprocess.run(
            [sys.executable, "-m", "mecanum", "simulate", str(scen), "--out", str(out),
             "--model", model],
            capture_output=True, text=True,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        s = json.loads((out / "summary.json").read_text())
        assert s["model"] == model
        assert ("warning: adhesion use exceeds 1" in r.stderr) == (model == "exact")
    r = subprocess.run(
        [sys.executable, "-m", "mecanum", "simulate", str(scen), "--out", str(tmp_path / "x"),
         "--model", "nope"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 2 and "Traceback" not in r.stderr
