"""Coast-down: the 1-D model is the project's dynamics; the fits recover known K, F0;
erratum 5 (eq. 36's sin alpha) quantified."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from mecanum import paper_table_1, simulate
from mecanum.identify import coastdown as cd
from mecanum.identify import coastdown_energy, coastdown_model, identify, validate_trials
from mecanum.identify.methods import _coast_inputs, _energy_solve, energy_method_bias
from mecanum.identify.synthetic import coastdown_truth_simulate, synthetic_trials
from mecanum.surface import SURFACE_PRESETS, Surface

VEH = paper_table_1()
LINE = cd.StraightLine.from_vehicle(VEH)
CONCRETE = SURFACE_PRESETS["concrete"]


@pytest.mark.parametrize(
    "K, F0, alpha_deg, sd",
    [(0.0263, 0.0929, 10.0, 0.7), (0.05, 0.03, 6.0, 1.2), (0.0, 0.08, 12.0, 0.5),
     (1e-7, 0.08, 12.0, 0.5), (0.2, 1e-3, 3.0, 0.3)],
)  # fmt: skip
def test_closed_form_equals_solve_ivp(K, F0, alpha_deg, sd):
    a = math.radians(alpha_deg)
    p = cd.predict(LINE, K, F0, np.array([math.sin(a)]), np.array([sd]))
    t1, v1, sn, t = cd.simulate_trial(LINE, K, F0, a, sd)
    assert p.slope_time_s[0] == pytest.approx(t1, rel=1e-9)
    assert p.foot_speed_m_s[0] == pytest.approx(v1, rel=1e-9)
    assert p.flat_distance_m[0] == pytest.approx(sn, rel=1e-8)
    assert p.total_time_s[0] == pytest.approx(t, rel=1e-9)


def test_slope_too_shallow_to_start_gives_nan():
    # tan(alpha) < F0 sum P / (m g): the braked-free vehicle stays put (eq. 34 at v = 0)
    p = cd.predict(LINE, 0.02, 0.2, np.array([math.sin(math.radians(5))]), np.array([1.0]))
    assert np.isnan(p.total_time_s[0])


@pytest.mark.parametrize("roller_deg", [45.0, 30.0])
def test_one_d_model_is_the_simulators_dynamics_on_slope_and_flat(roller_deg):
    """mecanum.simulate (exact model, RK4 1 ms) against the straight-line reduction."""
    # front/rear loads may differ; left and right must match for straight motion
    veh = VEH.with_roller_angles(math.radians(roller_deg)).with_loads([15.0, 15.0, 17.3, 17.3])
    line = cd.StraightLine.from_vehicle(veh)
    K, F0 = CONCRETE.rolling_K_s_per_m, CONCRETE.rolling_F0
    a = math.radians(10.0)
    # slope, moving from the start (no stiction band): v(t) = A/B + (v0 - A/B) exp(-B t)
    v0 = 0.2
    tr = simulate(veh, CONCRETE, np.zeros(4), 2.0, 1e-3, slope_angle_rad=a,
                  initial=[0, 0, 0, v0, 0, 0])  # fmt: skip
    A, B = cd.phase_constants(line, K, F0, np.array([math.sin(a)]))
    A, B = float(A[0]), float(B[0])
    v_exact = A / B + (v0 - A / B) * np.exp(-B * tr.t)
    x_exact = A / B * tr.t + (v0 - A / B) * (-np.expm1(-B * tr.t)) / B
    np.testing.assert_allclose(tr.vx, v_exact, rtol=0, atol=1e-10)
    np.testing.assert_allclose(tr.X, x_exact, rtol=0, atol=1e-10)
    # flat, from an initial speed until the simulator holds it at rest
    v1 = 1.0
    tr = simulate(veh, CONCRETE, np.zeros(4), 3.0, 1e-3, initial=[0, 0, 0, v1, 0, 0])
    t2, sn = cd.flat_coast(line, K, F0, np.array([v1]))
    j = int(np.argmax(tr.stuck))
    assert tr.stuck[j] and not tr.stuck[j - 1]
    # stop within one step plus the stiction band's crossing time (band / deceleration)
    band = tr.stiction_band_m_s / (line.normal_load_N / line.effective_mass_kg * F0)
    assert abs(tr.t[j] - t2[0]) <= 1e-3 + band
    assert tr.X[j] == pytest.approx(sn[0], abs=1e-6)
    moving = tr.t < t2[0] - 0.01
    c = line.normal_load_N / line.effective_mass_kg
    v_exact = (v1 + F0 / K) * np.exp(-c * K * tr.t[moving]) - F0 / K
    np.testing.assert_allclose(tr.vx[moving], v_exact, rtol=0, atol=1e-10)


def test_whole_trial_from_rest_matches_the_simulator():
    a, sd = math.radians(10.0), 0.7
    t1, v1, sn, t = coastdown_truth_simulate(VEH, CONCRETE, a, sd)
    p = cd.predict(LINE, CONCRETE.rolling_K_s_per_m, CONCRETE.rolling_F0,
                   np.array([math.sin(a)]), np.array([sd]))  # fmt: skip
    # the speed reached at the foot depends on distance, not on the start-up band: tight
    assert v1 == pytest.approx(p.foot_speed_m_s[0], rel=1e-6)
    assert sn == pytest.approx(p.flat_distance_m[0], abs=2e-6)
    # times: the simulator's stiction band (< 1 mm/s) shifts start and stop by < 1 ms each
    assert abs(t1 - p.slope_time_s[0]) < 1.5e-3
    assert abs(t - p.total_time_s[0]) < 3e-3


def _clean_trials(surface: Surface, alphas_deg, sds):
    s = np.sin(np.radians(alphas_deg))
    p = cd.predict(LINE, surface.rolling_K_s_per_m, surface.rolling_F0, s, np.asarray(sds))
    return {
        "height_m": np.asarray(sds) * s,
        "slope_angle_deg": np.asarray(alphas_deg, float),
        "slope_distance_m": np.asarray(sds, float),
        "flat_distance_m": p.flat_distance_m,
        "time_s": p.total_time_s,
    }


def test_energy_balance_with_cos_is_exact_with_exact_path_integrals_and_sin_is_not():
    """Erratum 5: with the true work integrals int (K v + F0) P cos(alpha) ds the energy
    balance closes with cos(alpha); the printed sin(alpha) does not recover K, F0."""
    K, F0 = 0.03, 0.085
    rows = []
    for alpha_deg, sd in [(8, 0.5), (10, 0.8), (12, 1.0), (9, 0.3)]:
        a = math.radians(alpha_deg)
        A, B = (float(x[0]) for x in cd.phase_constants(LINE, K, F0, np.array([math.sin(a)])))
        t1, v1, sn, t = cd.simulate_trial(LINE, K, F0, a, sd)
        c = LINE.normal_load_N / LINE.effective_mass_kg

        # int v ds = int v^2 dt, with the closed-form speeds of the two phases
        def v_slope(u, A=A, B=B):
            return (A * u * cd._chi(B * u)) ** 2

        def v_flat(u, v1=v1, c=c):
            return ((v1 + F0 / K) * math.exp(-c * K * u) - F0 / K) ** 2

        i_slope = quad(v_slope, 0, t1, epsabs=1e-14)[0]
        i_flat = quad(v_flat, 0, t - t1, epsabs=1e-14)[0]
        rows.append((a, sd, sn, i_slope, i_flat))
    y = np.array([LINE.weight_per_load * sd * math.sin(a) for a, sd, *_ in rows])
    for trig, ok in ((math.cos, True), (math.sin, False)):
        x = np.array([[trig(a) * sd + sn, trig(a) * i1 + i2] for a, sd, sn, i1, i2 in rows])
        f0_hat, k_hat = np.linalg.lstsq(x, y, rcond=None)[0]
        if ok:
            assert f0_hat == pytest.approx(F0, rel=1e-7)
            assert k_hat == pytest.approx(K, rel=1e-6)
        else:
            assert abs(f0_hat / F0 - 1) > 0.2


def test_printed_sin_form_bias_on_cos_made_data():
    """Erratum 5 quantified on noise-free trials of the synthetic design (board 10 deg,
    releases 0.4/0.7/1.0 m): the cos form is off only by the mean-speed approximation
    (F0 within 0.5 %, K +30..34 %), the printed sin form by F0 +43..69 %, K +2.6..4.4x."""
    for name, srf in SURFACE_PRESETS.items():
        inp = _clean_trials(srf, [10.0] * 3, [0.4, 0.7, 1.0])
        f0_c, k_c = _energy_solve(inp, LINE, False)
        f0_s, k_s = _energy_solve(inp, LINE, True)
        f0, k = srf.rolling_F0, srf.rolling_K_s_per_m
        assert abs(f0_c / f0 - 1) < 0.005, name
        assert 0.28 < k_c / k - 1 < 0.36, name
        assert 0.40 < f0_s / f0 - 1 < 0.70, name
        assert 2.5 < k_s / k - 1 < 4.5, name
        # energy_method_bias reproduces these numbers
        b = energy_method_bias(LINE, k, f0, inp, printed_form=True)
        assert b == pytest.approx((f0_s - f0, k_s - k), rel=1e-9)


def test_round_trip_simulated_trials_recover_K_and_F0():
    """Trials made by mecanum.simulate (seeded noise, rounded to the instruments) ->
    model-based fit within its CI; energy method within its CI of truth + its bias."""
    df, truth = synthetic_trials(seed=7, surfaces=["concrete", "wood"], engine="simulate",
                                 methods=["coastdown"])  # fmt: skip
    est = identify(df)
    tv = {(r.surface, r.coefficient): r.true_value for r in truth.itertuples()}
    for e in est:
        true = tv[(e.surface, e.coefficient)]
        if e.method == "coastdown-model":
            assert e.contains(true), (e.surface, e.coefficient, e.estimate, e.ci_low, e.ci_high)
            assert e.n == 15 and e.residuals.size == 30
        elif e.method == "coastdown-energy":
            b = e.extra["expected_bias"]
            assert e.ci_low <= true + b <= e.ci_high, (e.surface, e.coefficient)
            if e.coefficient == "rolling_K_s_per_m":
                assert b / true > 0.2  # the mean-speed approximation overestimates K


def test_model_fit_interval_coverage():
    """95 % intervals of the model-based fit over 100 seeded datasets (15 trials each; 100
    copies of the concrete preset under different names, one seeded stream)."""
    copies = {f"c{i}": CONCRETE for i in range(100)}
    df, truth = synthetic_trials(seed=12, presets=copies, methods=["coastdown"])
    df = validate_trials(df)
    tv = {(r.surface, r.coefficient): r.true_value for r in truth.itertuples()}
    hits = []
    for name in copies:
        for e in coastdown_model(df[df["surface"] == name], VEH):
            hits.append(e.contains(tv[(name, e.coefficient)]))
    rate = float(np.mean(hits))
    assert len(hits) == 200
    assert 0.90 <= rate <= 0.99, rate


def test_energy_method_needs_three_trials_for_a_ci():
    df, _ = synthetic_trials(seed=1, surfaces=["wood"], methods=["coastdown"])
    df = validate_trials(df.iloc[:2])
    for e in coastdown_energy(df, VEH):
        assert not e.has_ci and e.note.startswith("n=2")
    inputs, _ = _coast_inputs(df)
    assert inputs["time_s"].size == 2
