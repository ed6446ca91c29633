"""Exact per-wheel stick-slip (set-valued Coulomb law) against an independent event-driven
solution.

The reference here does not call the kernel: its accelerations come from a Newton-Euler
system of the body, the wheels' spins and the rollers' constraints (massless rollers free
about their axes), with the holding moment of each stuck wheel as one more unknown and its
zero spin acceleration as one more equation (least squares: minimum norm where the holding
moments are not unique). It integrates each mode with scipy's DOP853 and terminal events:
a rolling wheel reaching zero speed (it sticks if its holding moment is within its breakaway
F0 P R, otherwise it passes through zero) and a stuck wheel's holding moment reaching the
bound (it is released in the direction of that moment).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mecanum as mc
from mecanum.surface import SURFACE_PRESETS, Surface
from mecanum.validity import StalledVehicleWarning
from mecanum.vehicle import Vehicle, paper_table_1

CONCRETE = SURFACE_PRESETS["concrete"]


# ---- the independent reference -----------------------------------------------------------
def _wheel_rows(veh: Vehicle):
    """Per wheel: roller axis gamma (body frame), position, radius, J1, load."""
    return [
        (w.roller_axis, w.x_m, w.y_m, w.radius_m, w.spin_inertia_kgm2, w.load_N) for w in veh.wheels
    ]


def rolling_speeds(veh: Vehicle, nu: np.ndarray) -> np.ndarray:
    """R phi_dot of each wheel from the no-slip constraint gamma . (hub - (v, 0)) = 0."""
    vx, vy, om = nu
    out = []
    for g, x, y, *_ in _wheel_rows(veh):
        out.append((vx - om * y) + g[1] / g[0] * (vy + om * x))
    return np.array(out)


def accelerations(veh: Vehicle, surf: Surface, nu, torques, stuck, signs):
    """(a (3,), holding moments (4,), NaN for rolling wheels) in a mode.

    Unknowns: a (3), phi_ddot (4), lambda (4), h_i for each stuck wheel. Equations: body
    Newton-Euler in the rotating frame (3), wheel spin J1 phi_ddot = M - M_res - R lambda
    gamma_x (4), differentiated roller constraints (4), phi_ddot_i = 0 for stuck wheels."""
    vx, vy, om = nu
    rows = _wheel_rows(veh)
    st = [i for i in range(4) if stuck[i]]
    n = 11 + len(st)
    a = np.zeros((n, n))
    r = np.zeros(n)
    m = veh.mass_kg
    a[0, 0] = m
    a[1, 1] = m
    a[2, 2] = veh.yaw_inertia_kgm2
    r[0] = m * om * vy
    r[1] = -m * om * vx
    v = rolling_speeds(veh, nu)
    for i, (g, x, y, rad, j1, load) in enumerate(rows):
        a[0, 7 + i] = -g[0]
        a[1, 7 + i] = -g[1]
        a[2, 7 + i] = -(x * g[1] - y * g[0])
        a[3 + i, 3 + i] = j1
        a[3 + i, 7 + i] = rad * g[0]
        r[3 + i] = torques[i]
        if stuck[i]:
            col = 11 + st.index(i)
            a[3 + i, col] = 1.0  # + h_i on the left: J1 phidd + R lam gx + h = M
            a[col, 3 + i] = 1.0  # phidd_i = 0
        else:
            r[3 + i] -= load * rad * (surf.rolling_K_s_per_m * v[i] + surf.rolling_F0 * signs[i])
        a[7 + i, 0] = g[0]
        a[7 + i, 1] = g[1]
        a[7 + i, 2] = -g[0] * y + g[1] * x
        a[7 + i, 3 + i] = -g[0] * rad
    sol = np.linalg.lstsq(a, r, rcond=1e-12)[0]
    h = np.full(4, np.nan)
    for k, i in enumerate(st):
        h[i] = sol[11 + k]
    return sol[:3], h


def event_driven(veh, surf, torques, nu0, t_end, t_eval):
    """Independent reference: pose and twist at t_eval, and each wheel's stick times."""
    b = surf.rolling_F0 * veh.loads_N * veh.radii_m
    y = np.r_[0.0, 0.0, 0.0, nu0]
    v = rolling_speeds(veh, y[3:])
    stuck = np.abs(v) < 1e-12
    signs = np.sign(v)
    # a start at rest: release, worst first, the wheels their breakaway cannot hold
    while np.any(stuck):
        h = accelerations(veh, surf, y[3:], torques, stuck, signs)[1]
        ratio = np.where(stuck, np.abs(h) / b, -1.0)
        i = int(np.argmax(ratio))
        if ratio[i] <= 1.0:
            break
        stuck[i] = False
        signs[i] = np.sign(h[i])
    t = 0.0
    out = np.empty((t_eval.size, 6))
    stick_times: list[list[float]] = [[] for _ in range(4)]
    release_times: list[list[float]] = [[] for _ in range(4)]

    def rhs(tt, yy):
        a, _ = accelerations(veh, surf, yy[3:], torques, stuck, signs)
        c, s = np.cos(yy[2]), np.sin(yy[2])
        return np.r_[yy[3] * c - yy[4] * s, yy[3] * s + yy[4] * c, yy[5], a]

    while t < t_end:
        mode_stuck, mode_signs = stuck.copy(), signs.copy()
        events = []
        for i in range(4):
            if stuck[i]:

                def release(tt, yy, i=i, st=mode_stuck, sg=mode_signs):
                    return b[i] - abs(accelerations(veh, surf, yy[3:], torques, st, sg)[1][i])

                events.append(release)
            else:

                def zero(tt, yy, i=i, sg=mode_signs):
                    return sg[i] * rolling_speeds(veh, yy[3:])[i]

                events.append(zero)
            events[-1].terminal = True
            events[-1].direction = -1
        sol = solve_ivp(
            rhs,
            (t, t_end),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
            dense_output=True,
            events=events,
        )
        sel = (t_eval >= t) & (t_eval <= sol.t[-1])
        out[sel] = sol.sol(t_eval[sel]).T
        y = sol.y[:, -1].copy()
        t = float(sol.t[-1])
        if sol.status != 1:
            break
        i = next(k for k in range(4) if sol.t_events[k].size)
        if stuck[i]:  # released in the direction of its holding moment
            h = accelerations(veh, surf, y[3:], torques, stuck, signs)[1][i]
            stuck[i] = False
            signs[i] = np.sign(h)
            release_times[i].append(t)
        else:  # reached zero speed: stick if the holding moment is within breakaway
            trial = stuck.copy()
            trial[i] = True
            h = accelerations(veh, surf, y[3:], torques, trial, signs)[1]
            if np.all(np.abs(h[trial]) <= b[trial]):
                stuck = trial
                stick_times[i].append(t)
            else:
                signs[i] = -signs[i]
    return out, stick_times, release_times


# ---- the tests -------------------------------------------------------------------------------
ISSUE_ANGLES_DEG = np.array([45.0, 45.0, 40.0, 50.0])
ISSUE_TORQUES = np.array([0.12, 0.09, 0.11, 0.10])


@pytest.fixture(scope="module")
def issue_case():
    """The issue's case: per-wheel angles [45, 45, 40, 50] deg, torques
    [0.12, 0.09, 0.11, 0.10] N m, vx0 = 1 m/s, preset vehicle on concrete, 10 s."""
    veh = paper_table_1(ISSUE_ANGLES_DEG)
    nu0 = np.array([1.0, 0.0, 0.0])
    t_eval = np.linspace(0.0, 10.0, 101)
    ref, sticks, releases = event_driven(veh, CONCRETE, ISSUE_TORQUES, nu0, 10.0, t_eval)
    rk4 = mc.simulate(veh, CONCRETE, ISSUE_TORQUES, 10.0, 1e-3, initial=[0, 0, 0, *nu0])
    lib_ref = mc.simulate(
        veh,
        CONCRETE,
        ISSUE_TORQUES,
        10.0,
        1e-3,
        initial=[0, 0, 0, *nu0],
        method="reference",
        record_every=100,
    )
    return veh, ref, sticks, releases, rk4, lib_ref


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def test_issue_case_wheel_4_sticks_at_2_34_s(issue_case):
    veh, ref, sticks, releases, rk4, _ = issue_case
    assert sticks[3] and sticks[3][0] == pytest.approx(2.34, abs=0.005)
    assert not any(sticks[:3]) and not any(releases)
    ev = rk4.summary()["wheel_stick_slip"]
    assert ev["wheel_4"]["stick_times_s"][0] == pytest.approx(sticks[3][0], abs=1e-5)
    assert ev["wheel_4"]["stuck_at_end"] and not ev["wheel_1"]["stick_times_s"]
    # stuck flags and holding moments recorded per sample
    i = int(np.searchsorted(rk4.t, sticks[3][0]))
    assert not rk4.stuck_wheels[i - 2, 3] and np.all(rk4.stuck_wheels[i + 1 :, 3])
    assert not np.any(rk4.stuck_wheels[:, :3]) and not np.any(rk4.stuck)
    hold = rk4.holding_moment[i + 1 :, 3]
    assert np.all(np.abs(hold) <= rk4.breakaway_moment[3] * (1 + 1e-12))
    np.testing.assert_allclose(rk4.wheel_rates[i + 1 :, 3], 0.0, atol=0.0)
    df = rk4.to_dataframe()
    assert df["stuck_4"].iloc[-1] == 1 and df["stuck_1"].sum() == 0


def test_issue_case_pose_at_exact_coulomb_limit(issue_case):
    """Fixed step at 1 ms within 1e-6 relative of the independent event-driven solution,
    the library's adaptive reference within 1e-9."""
    _, ref, _, _, rk4, lib_ref = issue_case
    assert _rel(rk4.pose[::100], ref[:, :3]) < 1e-6
    assert _rel(lib_ref.pose, ref[:, :3]) < 1e-9
    assert _rel(lib_ref.twist, ref[:, 3:]) < 1e-9


def test_issue_case_energy_balance(issue_case):
    """Motor work = rolling-resistance work + kinetic-energy change, to 1e-6 relative (a
    stuck wheel neither takes motor work nor dissipates)."""
    *_, rk4, _ = issue_case
    s = rk4.summary()
    gap = s["motor_energy_J"] - s["resistance_energy_J"] - s["kinetic_energy_change_J"]
    assert abs(gap) <= 1e-6 * s["motor_energy_J"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_curved_runs_with_sticking_wheels(seed):
    """Random per-wheel angles and torques on a random preset floor, from a random twist:
    wherever the independent reference has a wheel stick, RK4 at 1 ms stays within 1e-6."""
    rng = np.random.default_rng(seed)
    for _ in range(20):  # draw until a run has a sticking wheel
        angles = rng.uniform(30.0, 60.0, 4)
        surf = SURFACE_PRESETS[rng.choice(list(SURFACE_PRESETS))]
        veh = paper_table_1(angles)
        b = surf.rolling_F0 * veh.loads_N * veh.radii_m
        torques = b * rng.uniform(0.8, 1.4, 4)
        nu0 = np.array([rng.uniform(0.3, 1.0), rng.uniform(-0.1, 0.1), rng.uniform(-0.3, 0.3)])
        t_eval = np.linspace(0.0, 6.0, 61)
        ref, sticks, _ = event_driven(veh, surf, torques, nu0, 6.0, t_eval)
        if any(sticks):
            break
    else:
        pytest.skip("no sticking wheel drawn")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rk4 = mc.simulate(veh, surf, torques, 6.0, 1e-3, initial=[0, 0, 0, *nu0])
    assert _rel(rk4.pose[::100], ref[:, :3]) < 1e-6
    s = rk4.summary()
    for i in range(4):
        got = s["wheel_stick_slip"][f"wheel_{i + 1}"]["stick_times_s"]
        assert len(got) == len(sticks[i])
        np.testing.assert_allclose(got, sticks[i], atol=1e-4)


def test_redundant_constraints_two_wheels_of_one_side_at_zero_deg():
    """Wheels 1 and 3 (left side) at 0 deg have the same constraint vx - omega l = 0: held
    together they share the holding moment (minimum norm: equal halves for equal loads);
    the vehicle pivots about its left side and matches the independent reference."""
    veh = paper_table_1(np.array([0.0, 45.0, 0.0, 45.0]))
    b = CONCRETE.rolling_F0 * veh.loads_N * veh.radii_m
    torques = np.array([0.3, 1.6, 0.3, 1.6]) * b
    nu0 = np.zeros(3)
    t_eval = np.linspace(0.0, 2.0, 21)
    ref, sticks, _ = event_driven(veh, CONCRETE, torques, nu0, 2.0, t_eval)
    rk4 = mc.simulate(veh, CONCRETE, torques, 2.0, 1e-3)
    assert np.all(rk4.stuck_wheels[1:, [0, 2]]) and not np.any(rk4.stuck_wheels[1:, [1, 3]])
    hold = rk4.holding_moment[1:]
    np.testing.assert_allclose(hold[:, 0], hold[:, 2], rtol=1e-9)
    assert np.all(np.abs(hold[:, [0, 2]]) <= b[[0, 2]])
    assert rk4.speed[-1] > 0.01
    assert _rel(rk4.pose[::100], ref[:, :3]) < 1e-6


def test_all_wheels_stuck_is_the_vehicle_at_rest():
    """The special case "all four wheels stuck": below breakaway the vehicle stays exactly
    at rest, every wheel flagged, and the run is flagged as stalled (warning + summary)."""
    veh = paper_table_1()
    b = CONCRETE.rolling_F0 * veh.loads_N * veh.radii_m
    with pytest.warns(StalledVehicleWarning, match="cannot break the vehicle loose"):
        tr = mc.simulate(veh, CONCRETE, 0.9 * b * np.array([1, -1, 1, 1]), 1.0, 1e-3)
    assert np.all(tr.stuck) and np.all(tr.stuck_wheels)
    np.testing.assert_array_equal(tr.pose, 0.0)
    s = tr.summary()
    assert s["stalled"] and s["stalled_from_s"] == 0.0


def test_event_steps_leave_their_mode_and_do_not_chatter():
    """An event located to rounding must end in a mode the event test accepts. Within
    ~1e-16 s of a holding-margin crossing, the mode solve and the event test can disagree
    by a rounding error; a step ending there would find the same event again at once and
    run into the MAX_EVENTS guard (then accepted with the wheel held a whole step too
    long). Stepping vehicles whose wheels stop, stick and break loose (per-vehicle torque
    steps across the breakaway moments) from states perturbed by a few ulps, as the blocked
    kernel's vector path perturbs them, no step may need more than a few events (200
    vehicles: without the move past the event, the worst step here took all 16)."""
    from mecanum.dynamics import kernel as K
    from mecanum.simulate import prepare

    rng = np.random.default_rng(5)
    knots = np.array([0.0, 0.4, 0.4, 0.9, 0.9, 1.5])
    dt = 1e-3
    worst = 0
    n_events = 0
    for k in range(200):
        veh = paper_table_1(rng.uniform(30.0, 60.0))
        low = rng.uniform(0.0, 0.04, 4)  # below breakaway: stuck, or coasting to a stop
        high = rng.uniform(0.09, 0.2, 4)  # above: breaks loose
        first, second = (low, high) if k % 3 else (high, low)
        torques = np.array([first, first, second, second, low, low])
        params = prepare(veh, CONCRETE, "exact", dt)[1]
        s = np.zeros(6)
        out = np.empty(6)
        for step in range(1500):
            s = s * (1.0 + rng.normal(0.0, 4e-16, 6))  # a few ulps, as the vector path
            n_ev, _ = K.rk4_step_events(s, step * dt, dt, knots, torques, 0, params, out)
            worst = max(worst, n_ev)
            n_events += n_ev
            s = out.copy()
    assert n_events > 200  # the schedules do make wheels stop and break loose
    assert worst <= 3
