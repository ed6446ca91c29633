"""Where wheel slip matters: the model slip against exact in the studies and the report,
held to physics (closed forms, the adhesion bound, the reduction to exact, energy balance)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mecanum.cli import main
from mecanum.dynamics.slip import pack_slip, slip_outputs
from mecanum.studies.efficiency import (
    efficiency_cases,
    slip_efficiency_cases,
    slip_state_at_speed,
    slip_steady_state,
)
from mecanum.studies.roller_angle import run_roller_angle_study
from mecanum.studies.slip_study import (
    adhesion_bound_m_s2,
    onset_table,
    onset_torque_Nm,
    sliding_limit_m_s2,
    traction_limited_acceleration,
)
from mecanum.surface import surface_preset
from mecanum.vehicle import G_STANDARD, paper_table_1

VEH = paper_table_1()
TORQUES = (0.1, 0.12, 0.2, 0.3, 0.5, 1.0)


@pytest.fixture(scope="module")
def acc() -> pd.DataFrame:
    floors = [surface_preset("marble"), surface_preset("concrete")]
    return traction_limited_acceleration(VEH, floors, TORQUES)


def test_slip_acceleration_never_exceeds_theta_g(acc: pd.DataFrame) -> None:
    """Every floor force stays inside its adhesion ellipse, whose x extent is theta_x N:
    the body cannot accelerate faster than theta_x g (the preset's loads are its weight)."""
    for surf in ("marble", "concrete"):
        theta = surface_preset(surf).adhesion_longitudinal
        assert adhesion_bound_m_s2(VEH, surface_preset(surf)) == pytest.approx(
            theta * G_STANDARD, rel=1e-3
        )
    sl = acc[acc.model == "slip"]
    assert np.all(sl.accel_m_s2 <= sl.adhesion_bound_m_s2 * (1.0 + 1e-3))
    # saturation: at the largest torques the wheels spin and the acceleration stops growing,
    # at or above the sliding limit of lossless rollers (the roller drag only adds traction)
    for _surf, g in sl.groupby("surface"):
        top = g.sort_values("torque_Nm").tail(2)
        assert top.accel_m_s2.iloc[1] == pytest.approx(top.accel_m_s2.iloc[0], rel=1e-3)
        assert top.accel_m_s2.iloc[1] >= 0.999 * top.sliding_limit_m_s2.iloc[1]
        assert top.wheel_rim_over_body_speed.iloc[1] > 2.0  # spinning wheels


def test_exact_acceleration_is_the_closed_form_and_linear(acc: pd.DataFrame) -> None:
    """The exact model from rest: vx(T) = v* (1 - exp(-T/tau)), linear in the torque."""
    ex = acc[acc.model == "exact"]
    assert np.allclose(ex.accel_m_s2, ex.accel_exact_closed_m_s2, rtol=1e-9, atol=1e-12)
    for _, g in ex.groupby("surface"):
        g = g.sort_values("torque_Nm")
        slope = np.diff(g.accel_m_s2) / np.diff(g.torque_Nm)
        assert np.allclose(slope, slope[0], rtol=1e-9)


def test_slip_equals_exact_where_the_grip_suffices(acc: pd.DataFrame) -> None:
    both = acc.pivot_table(index=["surface", "torque_Nm"], columns="model", values="accel_m_s2")
    use = acc[acc.model == "exact"].set_index(["surface", "torque_Nm"]).max_adhesion_use
    grip = use[use < 0.9].index
    assert len(grip) >= 3
    rel = (both.loc[grip, "slip"] / both.loc[grip, "exact"] - 1.0).abs()
    assert rel.max() < 1e-3


def test_onset_of_adhesion_use_above_one(acc: pd.DataFrame) -> None:
    """The exact run reports adhesion use > 1 exactly above the closed-form onset torque
    M = F0 P R + R m_eff cos(d) F_max / m (its demand is largest at the start)."""
    ex = acc[acc.model == "exact"]
    for surf, g in ex.groupby("surface"):
        onset = onset_torque_Nm(VEH, surface_preset(surf))
        flagged = np.isfinite(g.adhesion_exceeded_from_s.astype(float))
        clear = (g.torque_Nm - onset).abs() > 0.01 * onset
        assert np.array_equal(flagged[clear], (g.torque_Nm > onset)[clear]), surf
        # the adhesion use at the start is the acceleration over the sliding limit
        a_slide = sliding_limit_m_s2(VEH, surface_preset(surf))
        p, r, k = float(VEH.loads_N[0]), float(VEH.radii_m[0]), surface_preset(surf)
        a0 = 4 * (g.torque_Nm - k.rolling_F0 * p * r) / (r * VEH.longitudinal_effective_mass_kg)
        assert np.allclose(g.max_adhesion_use, a0 / a_slide, rtol=1e-6)
    tab = onset_table(acc).set_index("floor")
    assert tab.loc["marble", "onset torque, closed form [N m]"] < 0.2  # marble slips first
    assert tab.loc["marble", "first flagged torque (exact) [N m]"] == 0.2


def test_slip_steady_state_balances_power_and_matches_exact_forward() -> None:
    surf = surface_preset("concrete")
    veh = VEH.with_roller_angles(math.radians(30.0))
    ex = efficiency_cases([("30", veh)], [surf], ["exact"], directions=("forward", "lateral"))
    sl = slip_efficiency_cases([("30", veh)], [surf], settle_s=2.0)
    assert sl.steady_converged.all()
    e_ex = ex.set_index("direction").energy_per_metre_J_m
    e_sl = sl.set_index("direction").energy_per_metre_J_m
    # forward: the rollers do not spin, so the roller losses cost nothing (creep only)
    assert e_sl["forward"] == pytest.approx(e_ex["forward"], rel=1e-3)
    # lateral: the rollers spin and lose energy, so slip costs more than exact
    assert e_sl["lateral"] > 1.05 * e_ex["lateral"]
    # power balance at the steady state: motor = rolling + contact slip + roller losses
    row = sl.set_index("direction").loc["lateral"]
    assert row.motor_power_W == pytest.approx(
        row.resistance_power_W + row.slip_power_W + row.roller_power_W, rel=1e-8
    )
    # the same-speed solve: the speed is held, and the steady state is an equilibrium
    m = np.array([row[f"M_{i}_Nm"] for i in range(1, 5)])
    c, state = slip_state_at_speed(veh, surf, m / row.torque_scale, (0.0, 0.5, 0.0))
    assert c == pytest.approx(row.torque_scale, rel=1e-9)
    assert math.hypot(state[3], state[4]) == pytest.approx(0.5, rel=1e-9)
    again = slip_steady_state(veh, surf, m, state)
    assert np.allclose(again, state, atol=1e-9)
    out = slip_outputs(state[None], m[None], pack_slip(veh, surf, 1e-3))
    assert np.all(out["adhesion_use"] <= 1.0 + 1e-12)


def test_roller_angle_study_with_slip(tmp_path) -> None:
    surf = surface_preset("concrete")
    res = run_roller_angle_study(
        [45.0], [surf], tmp_path / "ra", models=("exact", "slip"), duration_s=8.0, dt_s=2e-3,
        figures=False,
    )  # fmt: skip
    s = res.tables["summary"].set_index("model")
    # the straight run's closed forms hold for slip too when the grip suffices
    assert s.loc["slip", "v_star_m_s"] == pytest.approx(s.loc["slip", "v_star_closed_m_s"], 1e-3)
    assert s.loc["slip", "t_two_thirds_s"] == pytest.approx(
        s.loc["slip", "t_two_thirds_closed_s"], rel=1e-3
    )
    assert not s.loc["slip", "slip_predicted"]
    assert "slip" not in set(res.tables["lateral_yaw"].model)  # no authority from rest
    eff = res.tables["efficiency"]
    assert set(eff[eff.model == "slip"].direction) == {"forward", "lateral"}


def test_cli_study_and_errata_with_model_slip(tmp_path, capsys) -> None:
    out = tmp_path / "ra"
    rc = main(
        ["study", "roller-angle", "--angles", "45", "--duration", "1", "--dt", "0.002",
         "--model", "exact", "--model", "slip", "--out", str(out), "-q"]
    )  # fmt: skip
    assert rc == 0
    df = pd.read_csv(out / "roller_angle_summary.csv")
    assert set(df.model) == {"exact", "slip"}
    assert (out / "efficiency.png").is_file()
    rc = main(["study", "errata", "--model", "sideways", "--out", str(tmp_path / "e"), "-q"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "sideways" in err and "Traceback" not in err
    assert not (tmp_path / "e").exists()


def test_report_sections_fit_the_page_and_say_what_was_skipped(tmp_path, monkeypatch) -> None:
    """The wheel-slip section (small sizes) and the validation lines in a report opened in
    headless Chromium: no element wider than the page, captions that are sentences."""
    import importlib.util

    from mecanum.report import Report
    from mecanum.studies.reproduce import (
        FULL,
        QUICK,
        ReproduceResult,
        _validation_step,
        where_slip_matters,
    )
    from test_reproduce import _render

    rep = Report("Where wheel slip matters (test)")
    floors = [surface_preset("marble"), surface_preset("concrete")]
    key = where_slip_matters(rep, tmp_path / "slip", VEH, (30.0, 45.0), floors, (0.1, 0.2, 0.5))
    assert key["max_slip_accel_over_theta_g"] <= 1.0 + 1e-3
    _validation_step(rep, tmp_path, VEH, QUICK, ReproduceResult(tmp_path))
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a)
    )
    result = ReproduceResult(tmp_path)
    _validation_step(rep, tmp_path, VEH, FULL, result)
    assert result.key_numbers["validation"] == {"skipped": "mujoco not installed"}
    page = tmp_path / "report.html"
    page.write_text(rep.to_html(), encoding="utf-8")
    text = page.read_text(encoding="utf-8")
    assert "Skipped in quick mode" in text
    assert 'pip install "mecanum[mujoco]"' in text or "mecanum[mujoco]" in text
    for width in (1400, 700):
        res = _render(page, tmp_path, width)
        assert res["images"] == 2 and res["broken"] == []
        assert res["wide"] == [], f"wider than the {width} px page: {res['wide'][:10]}"
        assert {"slip-onset", "slip-lateral"} <= set(res["tables"])
        for _file, caption in res["captions"]:
            assert len(caption.split()) >= 12, caption
