"""Tilt, tensile and breakaway methods: closed forms, intervals, coverage, outputs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mecanum.identify import (
    breakaway,
    identify,
    parse_csv_text,
    tensile,
    tilt,
    validate_trials,
    write_outputs,
)
from mecanum.identify.synthetic import synthetic_trials
from mecanum.identify.uncertainty import welch_satterthwaite
from mecanum.surface import SURFACE_PRESETS, load_surface_library


def _table(method, direction, **cols):
    n = len(next(iter(cols.values())))
    d = {"surface": ["wood"] * n, "method": [method] * n, "direction": [direction] * n}
    d.update(cols)
    return validate_trials(pd.DataFrame(d))


def test_tilt_is_tan_of_the_angle_and_the_interval_is_student_t_without_resolution():
    ang = [8.0, 8.5, 7.5, 9.0, 8.0]
    (e,) = tilt(_table("tilt", "longitudinal", angle_deg=ang, angle_resolution_deg=[0.0] * 5))
    th = np.tan(np.radians(ang))
    assert e.estimate == pytest.approx(th.mean(), rel=1e-12)
    np.testing.assert_allclose(e.trial_values, th)
    lo, hi = stats.t.interval(0.95, 4, loc=th.mean(), scale=stats.sem(th))
    assert (e.ci_low, e.ci_high) == pytest.approx((lo, hi), rel=1e-10)
    np.testing.assert_allclose(e.residuals, th - th.mean())


def test_tensile_combines_spread_and_dynamometer_resolution():
    f = np.array([5.4, 5.5, 5.3, 5.6, 5.4])
    g = 16.17
    (e,) = tensile(_table("tensile", "lateral", force_N=f, load_N=[g] * 5))
    th = f / g
    u_a = th.std(ddof=1) / math.sqrt(5)
    u_b = 0.1 / math.sqrt(12) / g  # paper 2.2.2: 0.1 N division, common to all pulls
    assert e.std_error_stat == pytest.approx(u_a, rel=1e-12)
    assert e.std_error_resolution == pytest.approx(u_b, rel=1e-6)
    u_c = math.hypot(u_a, u_b)
    nu = u_c**4 / (u_a**4 / 4)  # Welch-Satterthwaite, Type B with infinite dof
    assert e.std_error == pytest.approx(u_c, rel=1e-6)
    assert e.dof == pytest.approx(nu, rel=1e-6)
    q = stats.t.ppf(0.975, nu)
    assert e.ci_high - e.estimate == pytest.approx(q * u_c, rel=1e-6)


def test_paper_table3_concrete_is_about_0_4_with_one_wheel_load():
    # paper section 2.2.4: "an average adhesive coefficient of 0.4" on concrete
    text = (
        "surface,method,direction,force_N,load_N\n"
        "concrete,tensile,longitudinal,5.42,16.17\nconcrete,tensile,lateral,6.2,16.17\n"
    )
    est = identify(parse_csv_text(text))
    mean = np.mean([e.estimate for e in est])
    assert mean == pytest.approx(0.36, abs=0.01)  # (0.335 + 0.383) / 2
    assert all(not e.has_ci for e in est)


def test_breakaway_is_force_over_load():
    (e,) = breakaway(_table("breakaway", "", force_N=[5.2, 5.0, 5.4], load_N=[64.68] * 3))
    assert e.estimate == pytest.approx(np.mean([5.2, 5.0, 5.4]) / 64.68)
    assert e.coefficient == "rolling_F0"


def test_welch_satterthwaite_limits():
    assert welch_satterthwaite(0.0, 4, 1.0) == (1.0, math.inf)
    u, nu = welch_satterthwaite(1.0, 4, 0.0)
    assert (u, nu) == (1.0, 4.0)


def test_interval_coverage_tilt_tensile_breakaway():
    """95 % intervals over 200 seeded synthetic datasets (5 trials, instrument rounding):
    200 copies of the concrete preset under different names, one seeded stream."""
    copies = {f"c{i}": SURFACE_PRESETS["concrete"] for i in range(200)}
    df, truth = synthetic_trials(seed=11, presets=copies,
                                 methods=["tilt", "tensile", "breakaway"])  # fmt: skip
    tv = {(r.surface, r.direction, r.coefficient): r.true_value for r in truth.itertuples()}
    hits: dict[str, list[bool]] = {"tilt": [], "tensile": [], "breakaway": []}
    for e in identify(df):
        hits[e.method].append(e.contains(tv[(e.surface, e.direction, e.coefficient)]))
    assert [len(h) for h in hits.values()] == [400, 400, 200]
    for method, h in hits.items():
        assert 0.90 <= np.mean(h) <= 0.99, (method, np.mean(h))


def test_outputs_round_trip_through_the_surface_library(tmp_path):
    df, truth = synthetic_trials(seed=3, surfaces=["wood"], methods=["tilt", "tensile"])
    df = pd.concat(
        [df, pd.DataFrame({"surface": ["newfloor"], "method": ["tilt"],
                           "direction": ["lateral"], "trial": [1], "angle_deg": [12.0]})]
    )  # fmt: skip
    est = identify(validate_trials(df))
    paths = write_outputs(est, tmp_path / "out", trials=None, plots=False)
    lib = load_surface_library(paths["surfaces"])
    # newfloor lacks rolling coefficients and has no preset: left out (noted)
    assert set(lib) == {"wood"}
    assert "newfloor left out" in paths["surfaces"].read_text()
    ten = {e.direction: e.estimate for e in est if e.method == "tensile"}
    assert lib["wood"].adhesion_longitudinal == pytest.approx(ten["longitudinal"], rel=1e-12)
    assert lib["wood"].adhesion_lateral == pytest.approx(ten["lateral"], rel=1e-12)
    assert lib["wood"].rolling_F0 == 0.07  # not measured: preset value
    assert "not measured: preset 'wood'" in lib["wood"].provenance["all"]
    table = pd.read_csv(paths["coefficients"])
    assert list(table.columns[:9]) == [
        "surface", "method", "direction", "coefficient", "estimate",
        "std_error", "ci_low", "ci_high", "n",
    ]  # fmt: skip
    assert len(table) == len(est)
