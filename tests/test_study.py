"""Roller-angle study and errata: numbers against closed forms written out here."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from mecanum.cli import main
from mecanum.commands.options import parse_angle_set_deg, parse_angles_deg
from mecanum.errors import UserInputError
from mecanum.studies.errata import coastdown_trial, errata_report, fit_eq36, run_errata
from mecanum.studies.roller_angle import run_roller_angle_study
from mecanum.surface import SURFACE_PRESETS
from mecanum.vehicle import G_STANDARD, paper_table_1

VEH = paper_table_1()
M = 0.1  # paper section 3
P = VEH.wheels[0].load_N
R = VEH.wheels[0].radius_m
J1 = VEH.wheels[0].spin_inertia_kgm2
MASS = VEH.mass_kg
RHO, L_ = abs(VEH.wheels[0].x_m), abs(VEH.wheels[0].y_m)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "ra"
    res = run_roller_angle_study(
        [40.0, 45.0, 55.0, (40.0, 45.0, 45.0, 40.0)],
        ["concrete", "wood"],
        out,
        duration_s=10.0,
        dt_s=2e-3,
        figures=False,
    )
    return res


def _rows(df, **kw):
    sel = df
    for k, v in kw.items():
        sel = sel[sel[k] == v]
    return sel


@pytest.mark.parametrize("surface", ["concrete", "wood"])
def test_steady_speed_and_time_to_two_thirds_match_closed_forms(study, surface):
    s = SURFACE_PRESETS[surface]
    k, f0 = s.rolling_K_s_per_m, s.rolling_F0
    v_star = (M / (P * R) - f0) / k
    tau_exact = (MASS + 4 * J1 / R**2) / (4 * k * P)
    df = study.tables["summary"]
    for angle in (40.0, 45.0, 55.0):
        d = math.radians(angle)
        tau_paper = (MASS / (2 * math.sin(d) ** 2) + 4 * J1 / R**2) / (4 * k * P)
        for model, tau in (("exact", tau_exact), ("paper", tau_paper)):
            row = _rows(df, case=f"{angle:g}", surface=surface, model=model).iloc[0]
            assert row.v_star_m_s == pytest.approx(v_star, rel=1e-8)
            assert row.t_two_thirds_s == pytest.approx(tau * math.log(3.0), rel=2e-4)
            assert row.vy_max_abs_m_s < 1e-12 and row.omega_max_abs_rad_s < 1e-12


def test_paper_reported_steady_speed_on_concrete(study):
    # paper section 3: 1.17 m/s steady, 2/3 of it 0.78 m/s (the concrete preset is calibrated
    # on that statement)
    row = _rows(study.tables["summary"], case="45", surface="concrete", model="exact").iloc[0]
    assert row.v_star_m_s == pytest.approx(1.17, abs=1e-9)
    assert 2.0 / 3.0 * row.v_star_m_s == pytest.approx(0.78, abs=1e-9)


def test_exact_t23_independent_of_angle_printed_falls_with_angle(study):
    df = _rows(study.tables["summary"], surface="concrete")
    ex = _rows(df, model="exact")
    ex = ex[~ex.case.str.contains(",")]
    assert np.ptp(ex.t_two_thirds_s) < 1e-6
    pa = _rows(df, model="paper").set_index("case").t_two_thirds_s
    assert pa["40"] > pa["45"] > pa["55"]  # the paper's Fig. 7 trend


def test_per_wheel_set_runs_exact_only(study):
    df = study.tables["summary"]
    sel = df[df.case == "40,45,45,40"]
    assert set(sel.model) == {"exact"}
    assert len(sel) == 2  # two surfaces


def test_lateral_and_yaw_authority_closed_forms(study):
    lat = study.tables["lateral_yaw"]
    for angle in (40.0, 55.0):
        d = math.radians(angle)
        t = math.tan(d)
        big_l = L_ + RHO * t
        row = _rows(lat, case=f"{angle:g}", surface="concrete", model="exact", pattern="lateral")
        ay = 4 * t * M / R / (MASS + 4 * J1 * t**2 / R**2)
        assert row.ay_drive_m_s2.iloc[0] == pytest.approx(ay, rel=1e-10)
        # from rest every wheel first meets its full breakaway F0 P R
        f0 = SURFACE_PRESETS["concrete"].rolling_F0
        ay0 = 4 * t * (M - f0 * P * R) / R / (MASS + 4 * J1 * t**2 / R**2)
        assert row.ay_start_m_s2.iloc[0] == pytest.approx(ay0, rel=1e-8)
        row = _rows(lat, case=f"{angle:g}", surface="concrete", model="exact", pattern="yaw")
        alpha = 4 * big_l * M / R / (VEH.yaw_inertia_kgm2 + 4 * J1 * big_l**2 / R**2)
        assert row.alpha_drive_rad_s2.iloc[0] == pytest.approx(alpha, rel=1e-10)
        # printed eq. 28: the lateral pattern gives no vy; its yaw pattern gives vy ~ cot d
        row = _rows(lat, case=f"{angle:g}", surface="concrete", model="paper", pattern="lateral")
        assert abs(row.ay_drive_m_s2.iloc[0]) < 1e-12
        a_plus_d = MASS * R**2 / (8 * math.sin(d) ** 2) + J1
        row = _rows(lat, case=f"{angle:g}", surface="concrete", model="paper", pattern="yaw")
        assert row.ay_drive_m_s2.iloc[0] == pytest.approx(R / t * M / a_plus_d, rel=1e-10)


def test_efficiency_energy_per_metre(study):
    eff = study.tables["efficiency"]
    v = 0.5
    for surface in ("concrete", "wood"):
        s = SURFACE_PRESETS[surface]
        for angle in (40.0, 45.0, 55.0):
            t = math.tan(math.radians(angle))
            sel = _rows(eff, case=f"{angle:g}", surface=surface, model="exact")
            fwd = sel[sel.direction == "forward"].iloc[0]
            assert fwd.energy_per_metre_J_m == pytest.approx(
                4 * P * (s.rolling_K_s_per_m * v + s.rolling_F0), rel=1e-9
            )
            lat = sel[sel.direction == "lateral"].iloc[0]
            assert lat.energy_per_metre_J_m == pytest.approx(
                4 * P * (s.rolling_K_s_per_m * v * t + s.rolling_F0) * t, rel=1e-9
            )
            # steady state: all motor power goes into rolling resistance (exact model)
            for row in sel.itertuples():
                assert row.motor_power_W == pytest.approx(row.resistance_power_W, rel=1e-9)
                assert row.held_speed_m_s == pytest.approx(v, rel=1e-6)


def test_outputs_written(study):
    out = study.out_dir
    for name in (
        "roller_angle_summary.csv",
        "efficiency.csv",
        "traction.csv",
        "lateral_yaw.csv",
        "speed_vs_time.csv",
        "study.json",
    ):
        assert (out / name).is_file(), name
    meta = json.loads((out / "study.json").read_text())
    assert meta["key_numbers"]["paper_reported"]["steady_speed_m_s"] == 1.17
    tr = pd.read_csv(out / "traction.csv", dtype={"case": str})
    # at the start the four wheels of the straight run demand the same force
    sel = tr[(tr.case == "45") & (tr.surface == "concrete") & (tr.model == "exact")]
    assert np.ptp(np.abs(sel.F_long_start_N)) < 1e-9
    assert np.all(sel.limit_long_N > 0)


def test_dask_run_equals_in_process(tmp_path):
    kw = dict(duration_s=2.0, dt_s=2e-3, figures=False)
    a = run_roller_angle_study([40.0, 50.0], ["concrete"], tmp_path / "a", **kw)
    b = run_roller_angle_study([40.0, 50.0], ["concrete"], tmp_path / "b", workers=2, **kw)
    pd.testing.assert_frame_equal(a.tables["summary"], b.tables["summary"], rtol=0, atol=1e-12)
    pd.testing.assert_frame_equal(
        a.tables["efficiency"], b.tables["efficiency"], rtol=0, atol=1e-12
    )


# ---- user input --------------------------------------------------------------------------
def test_parse_angles():
    assert parse_angles_deg("30:60:5") == (30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
    assert parse_angles_deg("40,45,50") == (40.0, 45.0, 50.0)
    assert parse_angles_deg("45") == (45.0,)
    assert parse_angle_set_deg("40,45,45,40") == (40.0, 45.0, 45.0, 40.0)
    for bad in ("60:30:5", "95", "abc", "30:60:0", "0", "30:60", "", "40,40"):
        with pytest.raises(UserInputError):
            parse_angles_deg(bad)
    with pytest.raises(UserInputError):
        parse_angle_set_deg("40,45")


@pytest.mark.parametrize("bad", ["60:30:5", "95", "abc"])
def test_cli_bad_angles(tmp_path, capsys, bad):
    out = tmp_path / "out"
    rc = main(["study", "roller-angle", "--angles", bad, "--out", str(out), "-q"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and "--angles" in err
    assert not out.exists()


def test_cli_bad_workers_and_surface(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["study", "roller-angle", "--workers", "0", "--out", str(out)]) == 2
    assert main(["study", "roller-angle", "--surface", "ice", "--out", str(out)]) == 2
    assert main(["study", "sweep", "--workers", "0", "--out", str(out)]) == 2
    assert not out.exists()


def test_cli_roller_angle_small(tmp_path):
    out = tmp_path / "cli"
    rc = main(
        ["study", "roller-angle", "--angles", "45", "--duration", "1", "--dt", "0.002",
         "--out", str(out), "-q"]
    )  # fmt: skip
    assert rc == 0
    for name in (
        "roller_angle_summary.csv",
        "fig5_vx_vy.png",
        "fig6_speed_40_45.png",
        "fig7_time_to_two_thirds.png",
        "efficiency.png",
        "efficiency_heatmap.png",
        "lateral_yaw.png",
        "traction.png",
    ):
        assert (out / name).is_file(), name


# ---- errata ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def errata():
    return {r.number: r for r in errata_report(angles_deg=(40.0, 45.0), dt_s=2e-3)}


def test_erratum_1_effective_mass(errata):
    df = errata[1].table.set_index("roller_angle_deg")
    # docs/design.md 3 erratum 1: 8.79 kg instead of 7.40 kg at 40 deg
    assert df.loc[40.0, "m_eff_printed_kg"] == pytest.approx(8.79, abs=0.005)
    assert df.loc[40.0, "m_eff_exact_kg"] == pytest.approx(7.40, abs=1e-9)
    # eq. 22 for equal wheel accelerations: A + 2B + D = m R^2/4 + J1, delta-free
    assert df.loc[40.0, "A_plus_2B_plus_D_over_R2_x4_kg"] == pytest.approx(MASS + 4 * J1 / R**2)


def test_erratum_2_lever_equal_at_45(errata):
    df = errata[2].table.set_index("roller_angle_deg")
    assert df.loc[45.0, "ratio_printed_to_exact"] == pytest.approx(1.0)
    d = math.radians(40.0)
    assert df.loc[40.0, "yaw_lever_L_exact_m"] == pytest.approx(L_ + RHO * math.tan(d))


def test_erratum_3_4_6_7(errata):
    assert errata[3].numbers["vy_after_5s_printed_m_s"] == 0.0
    assert errata[3].numbers["vy_after_5s_exact_m_s"] > 0.5
    t4 = errata[4].table.set_index("model")
    # the exact model closes its energy balance; Coriolis does no work
    assert (
        abs(t4.loc["exact", "energy_balance_residual_J"]) < 1e-3 * t4.loc["exact", "motor_energy_J"]
    )
    assert abs(t4.loc["exact without Coriolis", "max_abs_vy_m_s"]) < 1e-12
    assert abs(t4.loc["printed eq. 28", "energy_balance_residual_J"]) > 1.0
    assert errata[6].numbers["restored_over_exact_45"] == pytest.approx(1.0, rel=1e-12)
    t7 = errata[7].table
    pat = t7[(t7.model == "printed, pattern reading") & (t7.roller_angle_deg == 45.0)].iloc[0]
    lit = t7[(t7.model == "printed, literal -4Mc") & (t7.roller_angle_deg == 45.0)].iloc[0]
    assert abs(pat.vy_final_m_s) < 1e-12 and abs(lit.vy_final_m_s) > 1.0


def test_coastdown_trial_against_numerical_integration():
    from scipy.integrate import solve_ivp

    s = SURFACE_PRESETS["concrete"]
    a, h = math.radians(12.0), 0.1
    tr = coastdown_trial(VEH, s, a, h)
    me, m, g = MASS + 4 * J1 / R**2, MASS, G_STANDARD
    k, f0 = s.rolling_K_s_per_m, s.rolling_F0
    sd = h / math.sin(a)

    def slope(t, y):
        return [y[1], m * g * (math.sin(a) - (k * y[1] + f0) * math.cos(a)) / me]

    foot = lambda t, y: y[0] - sd  # noqa: E731
    foot.terminal = True
    s1 = solve_ivp(slope, (0, 100), [0, 0], events=foot, rtol=1e-11, atol=1e-12)
    v0 = s1.y[1, -1]
    rest = lambda t, y: y[1]  # noqa: E731
    rest.terminal = True
    s2 = solve_ivp(
        lambda t, y: [y[1], -m * g * (k * y[1] + f0) / me],
        (0, 100), [0, v0], events=rest, rtol=1e-11, atol=1e-12,
    )  # fmt: skip
    assert tr["S_n_m"] == pytest.approx(s2.y[0, -1], rel=1e-7)
    assert tr["time_s"] == pytest.approx(s1.t[-1] + s2.t[-1], rel=1e-7)
    # energy: m g H = rolling work; the mean-speed reading of eq. 36 approximates it
    assert tr["S_d_m"] == pytest.approx(sd)


def test_erratum_5_sin_reading_biased_and_cos_exact():
    s = SURFACE_PRESETS["concrete"]
    k, f0 = s.rolling_K_s_per_m, s.rolling_F0
    a = math.radians(10.0)
    sd = np.array([0.3, 0.6, 0.9])
    sn = np.array([0.5, 1.1, 1.6])
    v = np.array([0.3, 0.4, 0.5])
    h = (f0 + k * v) * (math.cos(a) * sd + sn)  # corrected eq. 36
    assert fit_eq36(h, sd, sn, v, math.cos(a)) == pytest.approx((f0, k), rel=1e-9)
    f_s, k_s = fit_eq36(h, sd, sn, v, math.sin(a))
    assert f_s > f0 and k_s > k  # sin under-weights the slope distance: both too large


def test_run_errata_writes(tmp_path):
    out = run_errata(tmp_path / "e", angles_deg=(45.0,), dt_s=2e-3)
    for n in range(1, 8):
        assert (tmp_path / "e" / f"erratum{n}.csv").is_file()
    md = (tmp_path / "e" / "errata.md").read_text()
    assert md.count("### Erratum") == 7
    assert all(p.is_file() for p in out.files.values())


def test_errata_with_the_slip_model_beside():
    """--model slip adds the wheel-slip model to the simulated errata: under equal torques
    it runs straight (no vy, no yaw: symmetry) at the exact model's speed, its turning run
    closes the energy balance with its slip and roller losses, and its lateral run is
    slower than the exact one's (the rollers spin and lose energy)."""
    res = {
        r.number: r for r in errata_report(angles_deg=(45.0,), dt_s=2e-3, extra_models=("slip",))
    }
    e7 = res[7].table
    sl, ex = e7[e7.model == "slip"].iloc[0], e7[e7.model == "exact"].iloc[0]
    assert abs(sl.vy_final_m_s) < 1e-12 and abs(sl.omega_final_rad_s) < 1e-12
    assert sl.vx_final_m_s == pytest.approx(ex.vx_final_m_s, rel=1e-3)
    e4 = res[4].table.set_index("model").loc["slip"]
    assert abs(e4.energy_balance_residual_J) < 1e-4 * e4.motor_energy_J
    n3 = res[3].numbers
    assert 0.0 < n3["vy_after_5s_slip_m_s"] < n3["vy_after_5s_exact_m_s"]
    assert "slip: vy" in [line.get_label() for line in res[3].figures["erratum3_lateral.png"].lines]
