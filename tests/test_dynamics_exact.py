"""The exact planar model (docs/design.md section 3) against independent physics.

* an independent Newton-Euler derivation (rigid body + wheel spin + constraint forces along
  the roller axes, solved as one augmented linear system) compared with the compiled
  right-hand side ``mecanum.dynamics.kernel.deriv`` at random states, torques, layouts;
* the closed forms of docs/design.md 3 for straight motion under equal torques: steady speed
  v* = (M / (P R) - F0) / K and time constant tau = (m + 4 J1 / R^2) / (4 K P), independent
  of the roller angle (30..60 deg, and per-wheel angles);
* energy: with no resistance the torques' work equals the change of kinetic energy
  (the Coriolis term does no work);
* symmetry: mirrored torques give mirrored paths; the lateral, rotation and diagonal
  patterns of docs/design.md 2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson

from conftest import frictionless_surface
from mecanum.drive import TorqueSchedule
from mecanum.dynamics import kernel as K
from mecanum.simulate import prepare, simulate
from mecanum.surface import SURFACE_PRESETS, Surface
from mecanum.vehicle import G_STANDARD, HANDEDNESS, Vehicle, Wheel, paper_table_1

CONCRETE = SURFACE_PRESETS["concrete"]


# ---- independent Newton-Euler reference ----------------------------------------------------
def newton_euler_accel(
    veh: Vehicle,
    state: np.ndarray,
    torques: np.ndarray,
    surface: Surface,
    external_force: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Body accelerations (vx_dot, vy_dot, omega_dot) and the four roller-axis forces.

    Unknowns a = (ax, ay, alpha), phi_ddot (4), lambda (4): the floor pushes wheel i with
    lambda_i gamma_i, gamma_i = (cos d_i, s_i sin d_i) (a massless roller, free about its
    axis, transmits no in-plane force across it). Equations, in the body frame B:

    * Newton (body + wheels, mass m), rotating frame: m (a - omega (vy, -vx)) = sum f_i + F;
    * Euler about C: I_C alpha = sum (x_i f_iy - y_i f_ix) + Mz;
    * wheel spin about the axle: J1_i phi_ddot_i = M_i - M_res_i - R_i f_ix (the floor force
      acts R_i below the axle);
    * no slip along the roller axis, differentiated (gamma_i, x_i, y_i fixed in B):
      gamma_i . ((ax - alpha y_i, ay + alpha x_i) - (R_i phi_ddot_i, 0)) = 0.

    The rolling resistance M_res_i = P_i R_i (K v_i + F0 sign v_i) uses the wheel's rolling
    speed v_i = R_i phi_dot_i from the same constraint (v_i must be outside the stiction band).
    """
    vx, vy, om = state[3:]
    m = veh.mass_kg
    a_mat = np.zeros((11, 11))
    rhs = np.zeros(11)
    f_ext = np.zeros(3) if external_force is None else external_force
    # rows 0..2: Newton-Euler of the body (unknown order: ax, ay, alpha, phidd 1..4, lam 1..4)
    a_mat[0, 0] = m
    a_mat[1, 1] = m
    a_mat[2, 2] = veh.yaw_inertia_kgm2
    rhs[0] = m * om * vy + f_ext[0]
    rhs[1] = -m * om * vx + f_ext[1]
    rhs[2] = f_ext[2]
    for i, w in enumerate(veh.wheels):
        g = w.roller_axis
        a_mat[0, 7 + i] = -g[0]
        a_mat[1, 7 + i] = -g[1]
        a_mat[2, 7 + i] = -(w.x_m * g[1] - w.y_m * g[0])
        # wheel spin
        hub = np.array([vx - om * w.y_m, vy + om * w.x_m])
        v_roll = hub[0] + g[1] * hub[1] / g[0]  # from gamma . (hub - (v_roll, 0)) = 0
        m_res = (
            w.load_N
            * w.radius_m
            * (surface.rolling_K_s_per_m * v_roll + surface.rolling_F0 * np.sign(v_roll))
        )
        a_mat[3 + i, 3 + i] = w.spin_inertia_kgm2
        a_mat[3 + i, 7 + i] = w.radius_m * g[0]
        rhs[3 + i] = torques[i] - m_res
        # differentiated constraint
        a_mat[7 + i, 0] = g[0]
        a_mat[7 + i, 1] = g[1]
        a_mat[7 + i, 2] = -g[0] * w.y_m + g[1] * w.x_m
        a_mat[7 + i, 3 + i] = -g[0] * w.radius_m
    sol = np.linalg.solve(a_mat, rhs)
    return sol[:3], sol[7:]


def _kernel_accel(veh, surface, state, torques, slope=0.0):
    _, p, _ = prepare(veh, surface, "exact", 1e-3, slope)
    ds = np.empty(6)
    K.deriv(np.asarray(state, float), np.asarray(torques, float), p, ds)
    return ds, 1e-6  # our margin: states this close to a wheel at rest are skipped


def _random_vehicle(rng: np.random.Generator, irregular: bool) -> Vehicle:
    """Random parameters; ``irregular`` moves each wheel off the rectangle (any layout)."""
    rho, l_ = rng.uniform(0.1, 0.6, 2)
    corners = [(rho, l_), (rho, -l_), (-rho, l_), (-rho, -l_)]
    wheels = []
    for i, (x, y) in enumerate(corners):
        if irregular:
            x += rng.uniform(-0.08, 0.08)
            y += rng.uniform(-0.08, 0.08)
        wheels.append(
            Wheel(
                x_m=float(x),
                y_m=float(y),
                radius_m=float(rng.uniform(0.03, 0.15) if irregular else 0.06),
                spin_inertia_kgm2=float(rng.uniform(1e-4, 5e-3)),
                roller_angle_rad=math.radians(rng.uniform(20.0, 70.0)),
                handedness=HANDEDNESS[i],
                load_N=float(rng.uniform(10.0, 40.0)),
            )
        )
    return Vehicle(
        wheels=tuple(wheels),  # type: ignore[arg-type]
        mass_kg=float(rng.uniform(3.0, 30.0)),
        yaw_inertia_kgm2=float(rng.uniform(0.2, 3.0)),
    )


@pytest.mark.parametrize("irregular", [False, True])
def test_kernel_matches_newton_euler_without_resistance(irregular):
    """deriv == independent Newton-Euler solution at random states and torques (K = F0 = 0)."""
    rng = np.random.default_rng(7 if irregular else 3)
    surf = frictionless_surface()
    for _ in range(60):
        veh = _random_vehicle(rng, irregular)
        state = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-3, 3, 1), rng.normal(0, 1, 3)])
        torques = rng.normal(0.0, 0.5, 4)
        ref, _ = newton_euler_accel(veh, state, torques, surf)
        ds, _ = _kernel_accel(veh, surf, state, torques)
        scale = np.abs(ref).max() + 1e-3
        np.testing.assert_allclose(ds[3:], ref, rtol=0, atol=1e-10 * scale)
        # kinematics of the pose (paper eq. 10)
        c, s = math.cos(state[2]), math.sin(state[2])
        np.testing.assert_allclose(
            ds[:3],
            [state[3] * c - state[4] * s, state[3] * s + state[4] * c, state[5]],
            atol=1e-14,
        )


def test_kernel_matches_newton_euler_with_rolling_resistance_and_slope():
    """Same, with K v + F0 resistance (wheel speeds outside the stiction band) and gravity on
    a slope falling along +x (force m g sin a, loads P cos a)."""
    rng = np.random.default_rng(11)
    surf = Surface("test", 0.05, 0.08, 0.5, 0.5)
    n_checked = 0
    while n_checked < 40:
        veh = _random_vehicle(rng, irregular=True)
        state = np.concatenate([[0, 0, 0.3], rng.normal(0, 1.0, 3)])
        torques = rng.normal(0.0, 0.5, 4)
        slope = float(rng.uniform(0.0, 0.2))
        ds, eps = _kernel_accel(veh, surf, state, torques, slope)
        rates = np.array(
            [
                (state[3] - state[5] * w.y_m)
                + w.roller_axis[1] / w.roller_axis[0] * (state[4] + state[5] * w.x_m)
                for w in veh.wheels
            ]
        )
        if np.min(np.abs(rates)) < 10 * eps:
            continue
        loaded = veh.with_loads(veh.loads_N * math.cos(slope))
        f_ext = np.array([veh.mass_kg * G_STANDARD * math.sin(slope), 0.0, 0.0])
        ref, _ = newton_euler_accel(loaded, state, torques, surf, f_ext)
        np.testing.assert_allclose(ds[3:], ref, rtol=0, atol=1e-10 * (np.abs(ref).max() + 1e-3))
        n_checked += 1


def test_contact_forces_match_newton_euler_constraint_forces():
    """The Trajectory's floor force per wheel (along / across its rolling direction) equals
    lambda_i gamma_i of the independent Newton-Euler solution, along a turning run."""
    veh = paper_table_1(np.array([40.0, 40.0, 50.0, 50.0]))
    surf = frictionless_surface()
    torques = np.array([0.2, -0.1, 0.3, 0.15])
    tr = simulate(veh, surf, torques, 2.0, 1e-3, initial=[0, 0, 0, 0.3, 0.1, 0.5])
    for n in (0, 500, 1999):
        state = np.concatenate([tr.pose[n], tr.twist[n]])
        _, lam = newton_euler_accel(veh, state, torques, surf)
        expected = np.array([lam_i * w.roller_axis for lam_i, w in zip(lam, veh.wheels)])
        np.testing.assert_allclose(tr.contact_force[n], expected, rtol=1e-9, atol=1e-12)


#: A schedule whose wheels stick, break loose, reverse and stick again (our choice).
_STICK_SLIP = TorqueSchedule(
    np.array([0.0, 0.5, 1.0, 1.5, 2.0]),
    np.array(
        [[0.09] * 4, [0.0] * 4, [0.09, -0.09, 0.09, -0.09], [0.0] * 4, [0.02, 0.09, 0.02, 0.09]]
    ),
)


@pytest.mark.parametrize("model", ["exact", "paper"])
@pytest.mark.parametrize(
    "drive",
    [
        [0.09, 0.12, 0.09, 0.12],  # within the adhesion, wheels breaking loose from rest
        TorqueSchedule(np.array([0.0, 1.0]), np.array([[0.05] * 4, [1.0] * 4])),  # exceeds
        [-0.02, 0.02, 0.02, -0.02],  # below breakaway: held at rest (stalled)
        [0.0, 0.0, 0.0, 0.0],  # at rest, no torque: every use is 0
        _STICK_SLIP,
    ],
)
def test_validity_check_without_derived_arrays_matches_them(drive, model):
    """simulate()'s validity check (max adhesion use and its first excess, by the
    screened pass that keeps no arrays) gives the numbers of the derived signals' arrays,
    bitwise, and leaves those arrays to be made when first read."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = simulate(paper_table_1(), SURFACE_PRESETS["concrete"], drive, 3.0, 1e-3, model=model)
    assert "_derived" not in tr.__dict__  # the check made no derived arrays
    top, first = tr._adhesion_extent
    use = tr.adhesion_use
    over = np.any(use > 1.0, axis=1)
    assert top == np.max(use)
    assert first == (int(np.argmax(over)) if np.any(over) else None)
    v = tr.validity()
    assert v["max_adhesion_use"] == np.max(use)
    assert v["adhesion_exceeded_from_s"] == (None if first is None else tr.t[first])


@pytest.mark.parametrize("seed", range(6))
def test_adhesion_extent_matches_the_arrays_on_arbitrary_samples(seed):
    """The screened extent pass (contact._extent_pass: a bound first, the law's divisions
    only where it cannot decide) against the derived arrays, bitwise, on samples that are
    no trajectory: random twists (some wheels at rest, some samples held), torques and
    adhesion, so that the maximum and the first excess fall anywhere; also with a NaN."""
    from mecanum.dynamics import contact, get_model

    rng = np.random.default_rng(seed)
    n = 3000
    veh = paper_table_1(roller_angle_deg=rng.uniform(20.0, 60.0, 4))
    surf = Surface("s", 0.2, 0.05, rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.6))
    _, row, veh = prepare(veh, surf, "exact", 1e-3)
    params = get_model("exact").wrap(row)
    states = np.zeros((n, 6))
    states[:, 3:] = rng.normal(0.0, 0.3, (n, 3)) * rng.integers(0, 2, (n, 1))  # half at rest
    torques = rng.normal(0.0, 0.01, (n, 4)) * np.exp(rng.normal(0.0, 1.0, (n, 1)))
    held = rng.random(n) < 0.05
    for case in ("plain", "small", "nan"):
        if case == "small":  # the resistance's share dominates (seed 0: no use above 1)
            torques *= 0.01
        if case == "nan":
            states[n // 2, 4] = np.nan
        use = contact.derived_signals(states, torques, held, params, veh, surf)["adhesion_use"]
        over = np.any(use > 1.0, axis=1)
        top, first = contact.adhesion_extent(states, torques, held, params, veh, surf)
        assert np.array_equal(top, np.max(use), equal_nan=True)
        assert first == (int(np.argmax(over)) if np.any(over) else None)


def _stuck_set_samples(rng, jr: np.ndarray, n_blocks: int, block: int) -> np.ndarray:
    """Twists (n_blocks * block, 3) in blocks of one random set of wheels at rest each (the
    twist orthogonal to their rows of JR: every wheel rolls, one, two or three at rest),
    with a few samples of a block off its set."""
    out = np.empty((n_blocks * block, 3))
    for b in range(n_blocks):
        size = rng.integers(0, 4)
        rest = rng.choice(4, size, replace=False)
        nu = rng.normal(0.0, 0.3, (block, 3))
        if size:
            q, _ = np.linalg.qr(jr[rest].T)  # an orthonormal basis of the rows at rest
            nu -= (nu @ q) @ q.T
        off = rng.random(block) < 0.1
        off[0] = False  # the block's first sample sets the mode of its lane loop
        nu[off] = rng.normal(0.0, 0.3, (int(off.sum()), 3))
        out[b * block : (b + 1) * block] = nu
    return out


@pytest.mark.parametrize("model", ["exact", "paper"])
@pytest.mark.parametrize("seed", range(4))
def test_vectorised_screen_gives_the_scalar_bounds_bitwise(model, seed):
    """The extent's first pass vectorised over the samples of a block (contact._lanes, in
    the mode of the block's first sample) gives every sample it decides the scalar pass's
    four screening bounds, bitwise (it leaves out the holding moments' zero terms), and
    hands the others to the scalar pass: blocks of random stuck sets (none, one, two or
    three wheels at rest, holding or breaking loose, some samples off the block's set, some
    held, a NaN), so that every compiled lane loop and the fallback are exercised."""
    from mecanum.dynamics import contact, get_model
    from mecanum.dynamics.layout import KERNEL_PARAMS

    rng = np.random.default_rng(seed)
    block = contact.SCREEN_BLOCK
    angles = rng.uniform(20.0, 60.0, 4 if model == "exact" else 1)  # the printed model: one
    veh = paper_table_1(roller_angle_deg=np.broadcast_to(angles, 4).copy())
    surf = Surface("s", 0.2, 0.05, rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.6))
    _, row, veh = prepare(veh, surf, model, 1e-3)
    params = get_model(model).wrap(row)
    jr = KERNEL_PARAMS.get(row, "JR").reshape(4, 3)
    n = 60 * block + 17  # a last, partial block
    states = np.zeros((n, 6))
    states[: n - 17, 3:] = _stuck_set_samples(rng, jr, 60, block)
    # torques mostly within the breakaway moments (the stuck sets hold), some above
    torques = rng.normal(0.0, 0.02, (n, 4)) * np.exp(rng.normal(0.0, 1.0, (n, 1)))
    held = rng.random(n) < 0.02
    states[n // 3, 5] = np.nan
    args = contact._pass_inputs(states, torques, held, params, veh, surf)
    vector, scalar = np.empty((n, 4)), np.empty((n, 4))
    decided = contact.screen_bounds(*args, True, vector)
    assert contact.screen_bounds(*args, False, scalar) == 0
    assert np.array_equal(vector.view(np.int64), scalar.view(np.int64))  # bitwise, NaN too
    assert decided > n // 5  # the lane loops decided a good share of the samples
    use = contact.derived_signals(states, torques, held, params, veh, surf)["adhesion_use"]
    over = np.any(use > 1.0, axis=1)
    top, first = contact.adhesion_extent(states, torques, held, params, veh, surf)
    assert np.array_equal(top, np.max(use), equal_nan=True)
    assert first == (int(np.argmax(over)) if np.any(over) else None)


# ---- closed forms of straight motion (docs/design.md 3) ---------------------------------------
def _straight_closed_form(veh: Vehicle, surf: Surface, torque: float, t: np.ndarray):
    """v(t) = v* (1 - exp(-t / tau)), v* = (M/(P R) - F0)/K, tau = (m + 4 J1/R^2)/(4 K P)."""
    p = float(veh.loads_N[0])
    r = float(veh.radii_m[0])
    j1 = float(veh.spin_inertias_kgm2[0])
    k, f0 = surf.rolling_K_s_per_m, surf.rolling_F0
    v_star = (torque / (p * r) - f0) / k
    tau = (veh.mass_kg + 4.0 * j1 / r**2) / (4.0 * k * p)
    return v_star * (1.0 - np.exp(-t / tau)), v_star, tau


@pytest.mark.parametrize(
    "angles_deg",
    [30.0, 37.5, 45.0, 52.5, 60.0, (30.0, 30.0, 55.0, 55.0), (60.0, 60.0, 35.0, 35.0)],
)
def test_straight_run_closed_form_independent_of_roller_angle(angles_deg):
    """Equal torques from rest: vx(t) = v* (1 - exp(-t/tau)) for every roller angle (also
    front/rear pairs with different angles, which keep the left-right symmetry), vy = omega
    = 0. With the concrete preset and 0.1 N m: v* = 1.17 m/s (paper section 3)."""
    veh = paper_table_1(roller_angle_deg=np.broadcast_to(angles_deg, (4,)))
    tr = simulate(veh, CONCRETE, [0.1] * 4, 25.0, 1e-3, record_every=10)
    ref, v_star, tau = _straight_closed_form(veh, CONCRETE, 0.1, tr.t)
    assert v_star == pytest.approx(1.17, rel=1e-9)
    np.testing.assert_allclose(tr.vx, ref, rtol=0, atol=1e-9 * v_star)
    np.testing.assert_allclose(tr.vy, 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.omega, 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.Y, 0.0, atol=1e-12)
    # distance: integral of v = v* (t - tau (1 - exp(-t/tau)))
    x_ref = v_star * (tr.t - tau * (1.0 - np.exp(-tr.t / tau)))
    np.testing.assert_allclose(tr.X, x_ref, rtol=0, atol=1e-8 * x_ref[-1])


def test_time_constant_from_a_fit():
    """A least-squares fit of v* (1 - exp(-t/tau)) to the simulated speed recovers the closed
    forms (fit by scipy.optimize.curve_fit, independent of the model's matrices)."""
    from scipy.optimize import curve_fit

    veh = paper_table_1(40.0)
    tr = simulate(veh, CONCRETE, [0.12] * 4, 30.0, 1e-3, record_every=20)
    _, v_star, tau = _straight_closed_form(veh, CONCRETE, 0.12, tr.t)
    (v_fit, tau_fit), _ = curve_fit(
        lambda t, a, b: a * (1 - np.exp(-t / b)), tr.t, tr.vx, p0=(1, 1)
    )
    assert v_fit == pytest.approx(v_star, rel=1e-8)
    assert tau_fit == pytest.approx(tau, rel=1e-7)
    assert tau == pytest.approx(7.4 / (4 * CONCRETE.rolling_K_s_per_m * 16.17), rel=1e-12)


# ---- energy --------------------------------------------------------------------------
def test_work_of_torques_equals_kinetic_energy_change():
    """K = F0 = 0: int sum_i M_i phi_dot_i dt = KE(T) - KE(0), KE = 1/2 m |v|^2 +
    1/2 I_C omega^2 + sum 1/2 J1 phi_dot_i^2 (body + wheels), for unequal, time-varying
    torques with rotation. The Coriolis term of the body-frame equations does no work."""
    veh = paper_table_1(50.0)
    times = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    torques = np.array(
        [
            [0.10, -0.05, 0.20, 0.02],
            [0.30, 0.10, -0.10, 0.15],
            [-0.20, 0.25, 0.05, -0.10],
            [0.05, -0.15, 0.30, 0.10],
            [0.00, 0.10, -0.05, 0.20],
        ]
    )
    tr = simulate(
        veh,
        frictionless_surface(),
        TorqueSchedule(times, torques),
        4.0,
        1e-3,
        method="reference",
        initial=[0, 0, 0, 0.2, -0.1, 0.8],
    )
    # kinetic energy from its definition (not from the model's mass matrix)
    v2 = tr.vx**2 + tr.vy**2
    ke = 0.5 * veh.mass_kg * v2 + 0.5 * veh.yaw_inertia_kgm2 * tr.omega**2
    ke = ke + 0.5 * np.sum(veh.spin_inertias_kgm2 * tr.wheel_rates**2, axis=1)
    np.testing.assert_allclose(tr.kinetic_energy, ke, rtol=1e-12)
    # work: Simpson per segment between torque knots (the power is smooth inside each)
    power = tr.motor_power
    work = 0.0
    for a, b in zip(times[:-1], times[1:]):
        sel = (tr.t >= a - 1e-12) & (tr.t <= b + 1e-12)
        work += simpson(power[sel], x=tr.t[sel])
    d_ke = ke[-1] - ke[0]
    assert abs(d_ke) > 0.05  # a real manoeuvre
    assert work == pytest.approx(d_ke, rel=1e-9, abs=1e-11)
    assert np.ptp(tr.psi) > 1.0  # it turned


def test_energy_balance_with_rolling_resistance():
    """Concrete: work of the torques minus the energy lost to rolling resistance equals the
    change of kinetic energy, int sum_i (M_i - M_res_i) phi_dot_i dt = dKE (the roller-axis
    constraint forces do no work: the contact point does not slip along them). Turning run
    with a wheel passing through zero rolling speed (the curved example's torques)."""
    veh = paper_table_1(45.0)
    times = np.array([0.0, 4.0, 5.0, 8.0])
    torques = np.array(
        [
            [0.095, 0.105, 0.095, 0.105],
            [0.095, 0.105, 0.095, 0.105],
            [0.09, 0.115, 0.09, 0.115],
            [0.11, 0.11, 0.11, 0.11],
        ]
    )
    tr = simulate(
        veh,
        CONCRETE,
        TorqueSchedule(times, torques),
        10.0,
        1e-3,
        method="reference",
        initial=[0, 0, 0, 0.3, 0, 0],
    )
    assert not np.any(tr.stuck)
    net = tr.motor_power - tr.resistance_power
    work = 0.0
    for a, b in zip([0.0, 4.0, 5.0, 8.0], [4.0, 5.0, 8.0, 10.0]):
        sel = (tr.t >= a - 1e-12) & (tr.t <= b + 1e-12)
        work += simpson(net[sel], x=tr.t[sel])
    ke = tr.kinetic_energy
    assert tr.cumulative(tr.resistance_power)[-1] > 1.0  # resistance matters here
    assert work == pytest.approx(ke[-1] - ke[0], rel=1e-6, abs=1e-8)


# ---- symmetry and the torque patterns of docs/design.md 2 -----------------------------------
def _mirror_torques(m: np.ndarray) -> np.ndarray:
    """Left-right mirror: wheels 1 <-> 2 and 3 <-> 4."""
    return m[..., [1, 0, 3, 2]]


def test_mirrored_torques_give_mirrored_path():
    """Mirror symmetry of the standard layout about the x axis: torques mirrored between the
    left and right wheels give (X, Y, psi) -> (X, -Y, -psi) (and vy, omega -> -vy, -omega)."""
    veh = paper_table_1(45.0)
    times = np.array([0.0, 2.0, 4.0, 6.0])
    m = np.array(
        [[0.11, 0.16, 0.12, 0.18], [0.2, 0.12, 0.19, 0.1], [0.15, 0.15, 0.2, 0.1], [0.1] * 4]
    )
    a = simulate(veh, CONCRETE, TorqueSchedule(times, m), 6.0, 1e-3, initial=[0, 0, 0, 0.5, 0, 0])
    b = simulate(
        veh,
        CONCRETE,
        TorqueSchedule(times, _mirror_torques(m)),
        6.0,
        1e-3,
        initial=[0, 0, 0, 0.5, 0, 0],
    )
    assert np.ptp(a.psi) > 0.05 and np.ptp(a.Y) > 0.05
    np.testing.assert_allclose(b.X, a.X, atol=1e-10)
    np.testing.assert_allclose(b.Y, -a.Y, atol=1e-10)
    np.testing.assert_allclose(b.psi, -a.psi, atol=1e-10)
    np.testing.assert_allclose(b.vy, -a.vy, atol=1e-10)
    np.testing.assert_allclose(b.omega, -a.omega, atol=1e-10)


def test_initial_heading_rotates_the_path():
    """Isotropy of the floor: starting at heading psi0 (and position P0) instead of 0 gives the
    same body-frame motion and the world path rotated by psi0 about the start (eq. 10)."""
    veh = paper_table_1(np.array([40.0, 40.0, 50.0, 50.0]))
    m = [0.09, 0.14, 0.1, 0.13]
    a = simulate(veh, CONCRETE, m, 5.0, 1e-3, initial=[0, 0, 0, 0.2, 0.1, 0.3])
    psi0, x0, y0 = 0.7, 1.5, -2.0
    b = simulate(veh, CONCRETE, m, 5.0, 1e-3, initial=[x0, y0, psi0, 0.2, 0.1, 0.3])
    np.testing.assert_allclose(b.twist, a.twist, atol=1e-12)
    c, s_ = math.cos(psi0), math.sin(psi0)
    np.testing.assert_allclose(b.X, x0 + c * a.X - s_ * a.Y, atol=1e-10)
    np.testing.assert_allclose(b.Y, y0 + s_ * a.X + c * a.Y, atol=1e-10)
    np.testing.assert_allclose(b.psi, a.psi + psi0, atol=1e-12)


@pytest.mark.parametrize("delta_deg", [30.0, 45.0, 60.0])
def test_lateral_pattern_moves_sideways(delta_deg):
    """(-M, +M, +M, -M): J^T M = (0, 4 t M / R, 0), so the vehicle moves along +y only, with
    no yaw and no vx; from rest, frictionless, vy(t) = 4 t M t_time / (R m_y) with
    m_y = m + 4 J1 t^2 / R^2 (t = tan d), exactly linear in time."""
    veh = paper_table_1(delta_deg)
    m = 0.15
    tr = simulate(veh, frictionless_surface(), [-m, m, m, -m], 2.0, 1e-3)
    tan = math.tan(math.radians(delta_deg))
    r, j1 = 0.05, float(veh.spin_inertias_kgm2[0])
    m_y = veh.mass_kg + 4 * j1 * tan**2 / r**2
    np.testing.assert_allclose(tr.vy, 4 * tan * m / (r * m_y) * tr.t, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(tr.vx, 0.0, atol=1e-13)
    np.testing.assert_allclose(tr.omega, 0.0, atol=1e-13)
    np.testing.assert_allclose(tr.X, 0.0, atol=1e-13)
    # on concrete too: sideways only
    tc = simulate(veh, CONCRETE, [-m, m, m, -m], 5.0, 1e-3)
    assert tc.Y[-1] > 0.1
    np.testing.assert_allclose(tc.X, 0.0, atol=1e-12)
    np.testing.assert_allclose(tc.psi, 0.0, atol=1e-12)


def test_rotation_pattern_turns_on_the_spot(paper_vehicle):
    """(-M, M, -M, M): J^T M = (0, 0, 4 L M / R), L = l + rho tan d: pure yaw, the centre does
    not move; frictionless from rest, omega = 4 L M t / (R I_eff), I_eff = I_C + 4 J1 L^2/R^2."""
    m = 0.12
    tr = simulate(paper_vehicle, frictionless_surface(), [-m, m, -m, m], 2.0, 1e-3)
    lever = 0.28 + 0.30 * 1.0
    i_eff = paper_vehicle.yaw_inertia_kgm2 + 4 * float(paper_vehicle.spin_inertias_kgm2[0]) * (
        lever**2 / 0.05**2
    )
    np.testing.assert_allclose(tr.omega, 4 * lever * m / (0.05 * i_eff) * tr.t, rtol=1e-12)
    np.testing.assert_allclose(tr.pose[:, :2], 0.0, atol=1e-13)
    np.testing.assert_allclose(tr.twist[:, :2], 0.0, atol=1e-13)
    tc = simulate(paper_vehicle, CONCRETE, [-m, m, -m, m], 5.0, 1e-3)
    assert tc.psi[-1] > 0.1
    np.testing.assert_allclose(tc.pose[:, :2], 0.0, atol=1e-12)


def test_diagonal_pattern_at_45_deg(paper_vehicle, concrete):
    """(0, M, M, 0) at 45 deg: J^T M = (2M/R)(1, 1, 0) and, at 45 deg, equal inertia along x
    and y, so the centre moves along the 45 deg diagonal; wheels 1 and 4 do not roll
    (R phi_dot_1 = vx - vy - L omega = 0)."""
    for surf in (frictionless_surface(), concrete):
        tr = simulate(paper_vehicle, surf, [0.0, 0.15, 0.15, 0.0], 5.0, 1e-3)
        assert tr.X[-1] > 0.1
        np.testing.assert_allclose(tr.vx, tr.vy, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(tr.X, tr.Y, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(tr.omega, 0.0, atol=1e-12)
        np.testing.assert_allclose(tr.wheel_rates[:, [0, 3]], 0.0, atol=1e-10)


def _random_vehicles(rng: np.random.Generator, n: int) -> list:
    """n vehicles with distinct masses, inertias, layouts and per-wheel roller angles."""
    import mecanum as mc

    return [
        mc.make_vehicle(
            mass_kg=rng.uniform(4, 30),
            wheel_radius_m=rng.uniform(0.03, 0.1),
            half_wheelbase_m=rng.uniform(0.1, 0.5),
            half_track_m=rng.uniform(0.1, 0.4),
            yaw_inertia_kgm2=rng.uniform(0.2, 3.0),
            wheel_spin_inertia_kgm2=rng.uniform(1e-4, 3e-3, 4),
            roller_angle_rad=np.radians(rng.uniform(20, 70, 4)),
        )
        for _ in range(n)
    ]


def test_batched_preparation_gives_bitwise_the_rows_of_one_by_one():
    """The vectorised set-up of simulate_batch (exact.form_many, Model.prepare_batch) packs
    exactly the rows that preparing each vehicle alone packs: distinct masses, inertias,
    per-wheel roller angles and layouts."""
    import mecanum as mc
    from mecanum.dynamics import get_model
    from mecanum.dynamics.exact import form, form_many

    rng = np.random.default_rng(7)
    vehicles = _random_vehicles(rng, 37)
    floors = [mc.surface_preset(rng.choice(["concrete", "wood", "marble"])) for _ in vehicles]
    stacked = form_many(vehicles)
    for k, v in enumerate(vehicles):
        one = form(v)
        for name in ("B", "B_res", "Jw", "c_x", "c_y", "a_ext", "mass_matrix"):
            np.testing.assert_array_equal(getattr(stacked, name)[k], getattr(one, name))
    spec = get_model("exact")
    rows, _ = spec.prepare_batch(vehicles, floors, 1e-3)
    for k, (v, f) in enumerate(zip(vehicles, floors)):
        np.testing.assert_array_equal(rows[k], spec.prepare(v, f, 1e-3).params.row)


def test_stick_slip_tables_match_numpy_pseudo_inverses():
    """The stuck sets' tables (closed-form inverses where G_SS is well conditioned, SVD
    elsewhere) against numpy's pinv and matrix_rank of each G_SS, for generic vehicles and
    for the singular cases: omni wheels (0 deg, rank-2 J), one side at 0 deg, the printed
    model's rank-2 torque map."""
    from mecanum.dynamics.layout import KERNEL_PARAMS
    from mecanum.dynamics.model import mode_tables

    rng = np.random.default_rng(5)
    vehicles = _random_vehicles(rng, 6)
    vehicles += [paper_table_1(0.0), paper_table_1(np.array([0.0, 45.0, 0.0, 45.0]))]
    rows = [prepare(v, CONCRETE, "exact", 1e-3)[1] for v in vehicles]
    rows.append(prepare(paper_table_1(), CONCRETE, "paper", 1e-3)[1])
    gs = np.stack([KERNEL_PARAMS.get(r, "G") for r in rows])
    xs, ns, full = mode_tables(gs)
    for k, g in enumerate(gs):
        for mask in range(1, 16):
            idx = [i for i in range(4) if mask >> i & 1]
            g_ss = g[np.ix_(idx, idx)]
            scale = np.abs(g_ss).max()
            rank = np.linalg.matrix_rank(g_ss, tol=1e-10 * np.linalg.norm(g_ss, 2))
            assert full[k, mask] == (rank == len(idx))
            want = np.linalg.pinv(g_ss, rcond=1e-10)
            np.testing.assert_allclose(
                xs[k, mask][np.ix_(idx, idx)], want, rtol=1e-9, atol=1e-9 / scale
            )
            n = ns[k, mask][idx]
            if rank == len(idx) - 1:  # a line: unit null vector of G_SS
                assert abs(np.linalg.norm(n) - 1.0) < 1e-12
                np.testing.assert_allclose(g_ss @ n, 0.0, atol=1e-9 * scale)
            else:
                assert np.all(n == 0.0)
