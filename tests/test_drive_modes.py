"""Velocity-commanded drives: PI wheel loops reach their command with no steady error (the
integrator), a twist command is followed at any roller angle, the speed limit scales all
wheels together (the commanded direction is kept), and bad gains or motors are refused."""

from __future__ import annotations

import numpy as np
import pytest

import mecanum as mc
from mecanum.drive_modes import (
    SpeedLoopGains,
    TwistDrive,
    WheelVelocityDrive,
    effective_wheel_inertia,
    speed_loop_gains,
    sustainable_wheel_speed,
)
from mecanum.errors import UserInputError
from mecanum.motor import Motor

CONCRETE = mc.surface_preset("concrete")
MIXED = mc.paper_table_1([45.0, 45.0, 40.0, 50.0])


def test_wheel_speed_loop_reaches_its_command() -> None:
    v = mc.paper_table_1()
    drive = WheelVelocityDrive(v, CONCRETE, [20.0] * 4, 1e-3)
    run = mc.simulate(v, CONCRETE, drive, 3.0, 1e-3)
    np.testing.assert_allclose(run.twist[-1], [20.0 * 0.05, 0.0, 0.0], atol=1e-6)


@pytest.mark.parametrize("twist", [[0.3, 0.2, 0.1], [0.0, 0.4, 0.0], [0.0, 0.0, 0.5]])
def test_twist_command_is_followed_at_mixed_roller_angles(twist) -> None:
    drive = TwistDrive(MIXED, CONCRETE, twist, 1e-3)
    run = mc.simulate(MIXED, CONCRETE, drive, 3.0, 1e-3)
    np.testing.assert_allclose(run.twist[-1], twist, atol=1e-6)


def test_speed_limit_scales_all_wheels_and_keeps_the_direction() -> None:
    motor = Motor.from_stall(stall_torque_Nm=0.5, no_load_speed_rad_s=30.0, voltage_V=12.0)
    drive = TwistDrive(MIXED, CONCRETE, [2.0, 1.0, 0.0], 1e-3, motor=motor)
    run = mc.simulate(MIXED, CONCRETE, drive, 8.0, 1e-3)
    vx, vy, om = run.twist[-1]
    assert vy / vx == pytest.approx(0.5, rel=1e-6) and abs(om) < 1e-9
    limit = sustainable_wheel_speed(motor, MIXED, CONCRETE)
    assert np.max(np.abs(run.wheel_rates[-1])) == pytest.approx(limit, rel=1e-6)
    assert drive.log.scale[-1] < 1.0
    # the motor clips while accelerating, not at the steady state
    sat = drive.log.saturation_times()
    assert any(sat) and all(not s or s[-1] < 4.0 for s in sat)


def test_a_motor_that_cannot_break_loose_is_refused() -> None:
    weak = Motor.from_stall(stall_torque_Nm=0.02, no_load_speed_rad_s=300.0, voltage_V=12.0)
    with pytest.raises(UserInputError, match="cannot move the vehicle"):
        TwistDrive(MIXED, CONCRETE, [1.0, 0.0, 0.0], 1e-3, motor=weak)


def test_unstable_gains_are_refused() -> None:
    j = effective_wheel_inertia(MIXED)
    with pytest.raises(UserInputError, match="stable at a control period"):
        WheelVelocityDrive(
            MIXED, CONCRETE, [10.0] * 4, 1e-2, gains=SpeedLoopGains(3.0 * j / 1e-2, 0.0)
        )


def test_derived_gains_scale_with_the_vehicle() -> None:
    small = speed_loop_gains(mc.paper_table_1(), 1e-3)
    heavy = mc.make_vehicle(
        mass_kg=22.0,
        wheel_radius_m=0.05,
        half_wheelbase_m=0.3,
        half_track_m=0.28,
        yaw_inertia_kgm2=2.3,
        wheel_spin_inertia_kgm2=5e-4,
        roller_angle_rad=np.pi / 4,
    )
    big = speed_loop_gains(heavy, 1e-3)
    assert big.kp_Nm_s_per_rad > 2.5 * small.kp_Nm_s_per_rad


# ---- the compiled drive-train loop (mecanum.dynamics.drive_loop) ---------------------------
from mecanum.drive_sim import DriveCommand, simulate_drive  # noqa: E402
from mecanum.dynamics.exact import mass_matrix  # noqa: E402

#: A floor without rolling resistance (the unloaded motor: only the vehicle's inertia).
FRICTIONLESS = mc.Surface(
    name="no resistance",
    rolling_K_s_per_m=0.0,
    rolling_F0=0.0,
    adhesion_longitudinal=10.0,
    adhesion_lateral=10.0,
    provenance={"all": "test: an ideal floor"},
)
GEAR_MOTOR = Motor.from_stall(
    stall_torque_Nm=0.35,
    no_load_speed_rad_s=4000 * 2 * np.pi / 60,
    voltage_V=12.0,
    current_limit_A=1.0,
    gear_ratio=10.0,
    gear_efficiency=0.85,
)


@pytest.mark.parametrize(
    "kind, model", [("wheel_velocity", "exact"), ("twist", "exact"), ("twist", "paper")]
)
def test_compiled_loop_equals_the_python_drive(kind, model) -> None:
    """The same drive, sampled by simulate() as a Python callable and run compiled, with
    the motor limit binding: equal to round-off (states, torques, clips, twist scale)."""
    motor = Motor.from_stall(stall_torque_Nm=0.5, no_load_speed_rad_s=30.0, voltage_V=12.0)
    veh = MIXED if model == "exact" else mc.paper_table_1()  # the printed model: equal angles

    def make():
        if kind == "twist":
            return TwistDrive(veh, CONCRETE, [2.0, 1.0, 0.3], 1e-3, motor=motor)
        return WheelVelocityDrive(veh, CONCRETE, [25.0, 10.0, -5.0, 40.0], 1e-3, motor=motor)

    python_drive = make()
    kw = dict(model=model, check_validity=False)
    slow = mc.simulate(veh, CONCRETE, python_drive, 2.0, 1e-3, **kw)
    fast = simulate_drive(veh, CONCRETE, DriveCommand.from_drive(make()), 2.0, 1e-3, **kw)
    np.testing.assert_allclose(fast.states, slow.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.torques, slow.torques, rtol=0, atol=1e-12)
    rec = fast.meta["drive"]
    log_sat = np.array(python_drive.log.saturated)
    assert log_sat.any()  # the case exercises the motor limit
    np.testing.assert_array_equal(rec.saturated[1:], log_sat)
    np.testing.assert_allclose(rec.scale[1:], python_drive.log.scale, rtol=0, atol=1e-15)


def test_unloaded_motor_reaches_its_no_load_speed_as_the_closed_form() -> None:
    """Forward motion on a floor without resistance, a torque command above the motor's
    limit: J dw/dt = a - b w with J = m_eff R^2 / 4 per wheel, b = G^2 eta k_t k_e / R_a,
    so w = w0 (1 - exp(-t / tau)); the held torque makes the run first order in dt."""
    v = mc.paper_table_1()
    motor = Motor.from_stall(
        stall_torque_Nm=0.05, no_load_speed_rad_s=200.0, voltage_V=12.0, gear_ratio=10.0,
        gear_efficiency=0.8,
    )  # fmt: skip
    r = 0.05
    j = v.longitudinal_effective_mass_kg * r**2 / 4
    b = 10.0**2 * 0.8 * motor.torque_constant_Nm_per_A * motor.back_emf_V_s_per_rad
    tau = j / (b / motor.resistance_ohm)
    w0 = motor.no_load_wheel_speed_rad_s
    cmd = DriveCommand.constant("torque", [5.0] * 4, motor=motor)
    errors = []
    for dt in (2e-3, 1e-3):
        run = simulate_drive(v, FRICTIONLESS, cmd, round(10 * tau, 2), dt, check_validity=False)
        w = run.wheel_rates[:, 0]
        exact = w0 * (1.0 - np.exp(-run.t / tau))
        errors.append(np.max(np.abs(w - exact)) / w0)
        assert w[-1] == pytest.approx(exact[-1], rel=1e-4)
        assert np.all(run.meta["drive"].saturated[1:])
    assert errors[1] < 2e-3 and errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


def test_stall_limited_start_follows_the_current_limit() -> None:
    """Until the back-EMF takes over (w_c = (U - R i_max) / (k_e G)), the driver holds the
    current at its limit: a constant wheel torque G eta k_t i_max, so v = 4 T t / (R m_eff)."""
    v = mc.paper_table_1()
    m = GEAR_MOTOR
    run = simulate_drive(
        v, FRICTIONLESS, DriveCommand.constant("torque", [5.0] * 4, motor=m), 2.0, 1e-3,
        check_validity=False,
    )  # fmt: skip
    rec = run.meta["drive"]
    torque = m.gear_ratio * m.gear_efficiency * m.torque_constant_Nm_per_A * m.current_limit_A
    w_c = (m.supply_voltage_V - m.resistance_ohm * m.current_limit_A) / (
        m.back_emf_V_s_per_rad * m.gear_ratio
    )
    limited = run.wheel_rates[:, 0] < w_c * (1 - 1e-3)
    assert limited[:100].all() and not limited[-1]
    np.testing.assert_allclose(rec.current_A[limited], m.current_limit_A, rtol=1e-12)
    vx = 4 * torque * run.t / (0.05 * v.longitudinal_effective_mass_kg)
    np.testing.assert_allclose(run.vx[limited], vx[limited], rtol=1e-9, atol=1e-12)
    assert np.all(rec.current_A[-1] < m.current_limit_A)


def test_compiled_twist_keeps_the_direction_when_scaled() -> None:
    cmd = DriveCommand.constant("twist", [2.0, 1.0, 0.0], motor=GEAR_MOTOR)
    run = simulate_drive(MIXED, CONCRETE, cmd, 6.0, 1e-3, check_validity=False)
    vx, vy, om = run.twist[-1]
    assert vy / vx == pytest.approx(0.5, rel=1e-6) and abs(om) < 1e-9
    rec = run.meta["drive"]
    assert rec.summary()["twist_scaled"] and "scaled" in rec.notes[0]


def test_energy_balance_of_the_drive_train() -> None:
    """Electrical energy = mechanical work + copper loss + gear loss (k_e = k_t), and the
    mechanical work = kinetic energy gained + rolling-resistance dissipation (the model)."""
    cmd = DriveCommand.constant("twist", [0.4, 0.2, 0.3], motor=GEAR_MOTOR)
    run = simulate_drive(MIXED, CONCRETE, cmd, 3.0, 1e-4, check_validity=False)
    rec = run.meta["drive"]
    parts = rec.mechanical_work_J + rec.copper_loss_J + rec.gear_loss_J
    assert rec.electrical_energy_J == pytest.approx(parts, rel=1e-6)
    assert rec.copper_loss_J > 0 and rec.gear_loss_J > 0
    nu = run.twist
    m = mass_matrix(MIXED)
    ke = 0.5 * np.einsum("ni,ij,nj->n", nu, m, nu)
    p_res = np.sum(run.resistance * run.wheel_rates, axis=1)
    dissipated = np.sum(0.5 * (p_res[1:] + p_res[:-1]) * np.diff(run.t))
    assert rec.mechanical_work_J == pytest.approx(ke[-1] - ke[0] + dissipated, rel=1e-7)


@pytest.mark.parametrize("model", ["exact", "slip"])
def test_sparse_records_are_the_dense_records_decimated(model) -> None:
    """The loop accounts the energies itself when it records every k-th step, the run
    derives them from the samples when it records every step: the same numbers."""
    cmd = DriveCommand.constant("twist", [0.4, 0.2, 0.3], motor=GEAR_MOTOR)
    kw = dict(model=model, check_validity=False)
    dense = simulate_drive(MIXED, CONCRETE, cmd, 1.0, 1e-3, **kw)
    sparse = simulate_drive(MIXED, CONCRETE, cmd, 1.0, 1e-3, record_every=4, **kw)
    a, b = dense.meta["drive"], sparse.meta["drive"]
    np.testing.assert_array_equal(sparse.states, dense.states[::4])
    np.testing.assert_array_equal(b.energies_J, a.energies_J)
    for name in ("command", "rates", "saturated", "current_A", "electrical_energy", "scale"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name)[::4], err_msg=name)


def test_torque_mode_with_a_motor_that_never_binds_is_the_plain_run() -> None:
    big = Motor.from_stall(stall_torque_Nm=5.0, no_load_speed_rad_s=500.0, voltage_V=24.0)
    m = [0.1, 0.12, 0.08, 0.1]
    plain = mc.simulate(MIXED, CONCRETE, m, 3.0, 1e-3, check_validity=False)
    run = simulate_drive(
        MIXED, CONCRETE, DriveCommand.constant("torque", m, motor=big), 3.0, 1e-3,
        check_validity=False,
    )  # fmt: skip
    np.testing.assert_allclose(run.states, plain.states, rtol=0, atol=1e-13)
    assert not run.meta["drive"].saturated.any()


def test_wheel_loops_reach_their_command_in_the_slip_model() -> None:
    v = mc.paper_table_1()
    cmd = DriveCommand.constant("wheel_velocity", [10.0] * 4, motor=GEAR_MOTOR)
    run = simulate_drive(v, CONCRETE, cmd, 3.0, 1e-3, model="slip", check_validity=False)
    np.testing.assert_allclose(run.wheel_rates[-1], 10.0, atol=1e-6)
    assert run.vx[-1] == pytest.approx(0.5, rel=1e-2)  # little slip at constant speed


def test_a_current_limit_below_the_breakaway_current_is_refused() -> None:
    weak = Motor.from_stall(
        stall_torque_Nm=0.35, no_load_speed_rad_s=400.0, voltage_V=12.0, current_limit_A=0.05,
        gear_ratio=10.0,
    )  # fmt: skip
    cmd = DriveCommand.constant("wheel_velocity", [5.0] * 4, motor=weak)
    with pytest.raises(UserInputError, match="current_limit_A.*breakaway current"):
        simulate_drive(MIXED, CONCRETE, cmd, 1.0, 1e-3)


def test_unstable_gains_are_refused_by_the_compiled_loop() -> None:
    j = effective_wheel_inertia(MIXED)
    cmd = DriveCommand.constant(
        "wheel_velocity", [5.0] * 4, gains=SpeedLoopGains(3.0 * j / 1e-2, 0.0),
        control_period_s=1e-2,
    )  # fmt: skip
    with pytest.raises(UserInputError, match="stable at a control period"):
        simulate_drive(MIXED, CONCRETE, cmd, 1.0, 1e-3)


def test_a_repeated_drive_train_set_up_is_the_same_run_and_refused_every_time() -> None:
    """The control row is cached per configuration: a second run is bitwise the first, the
    cached row cannot be changed, and a refusal is raised again (not cached)."""
    from mecanum.drive_sim import _control_row

    motor = Motor.from_stall(stall_torque_Nm=0.1, no_load_speed_rad_s=100.0, voltage_V=12.0,
                             current_limit_A=2.0, gear_ratio=10.0)  # fmt: skip
    cmd = DriveCommand.constant("twist", [0.4, 0.2, 0.3], motor=motor)
    a, b = (simulate_drive(MIXED, CONCRETE, cmd, 0.2, 1e-3) for _ in range(2))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.torques, b.torques)
    key = ("twist", 1, 1e-3, MIXED, CONCRETE, motor, None, None, True)
    with pytest.raises(ValueError):
        _control_row(*key)[0] = 1.0
    weak = Motor.from_stall(stall_torque_Nm=0.35, no_load_speed_rad_s=400.0, voltage_V=12.0,
                            current_limit_A=0.05, gear_ratio=10.0)  # fmt: skip
    for _ in range(2):
        with pytest.raises(UserInputError, match="breakaway current"):
            simulate_drive(MIXED, CONCRETE, DriveCommand.constant("torque", [0.1] * 4,
                                                                  motor=weak), 0.1)  # fmt: skip


def test_the_compiled_clip_is_the_motor_law_in_both_quadrants() -> None:
    """The loop's clip (limit constants multiplied out) gives bitwise Motor.saturate, and
    both the law as written, k_t (+-U - k_e G w) / R within +-k_t i_max, through G eta
    (driving) or G / eta (braking), to rounding."""
    from mecanum.dynamics import drive_loop as DL

    m = Motor.from_stall(stall_torque_Nm=0.35, no_load_speed_rad_s=400.0, voltage_V=12.0,
                         current_limit_A=1.5, gear_ratio=10.0, gear_efficiency=0.8)  # fmt: skip
    row = DL.control_row(DL.MODE_TORQUE, 1, motor=m)
    w = np.linspace(-60.0, 60.0, 41)
    lo, hi = m.torque_limits(w)
    kt, ke, r, g, eta = 12.0 / 400.0, 12.0 / 400.0, 12.0 * 12.0 / 400.0 / 0.35, 10.0, 0.8
    tm_hi = np.minimum(kt * 1.5, kt * (12.0 - ke * g * w) / r)
    tm_lo = np.maximum(-kt * 1.5, kt * (-12.0 - ke * g * w) / r)
    for tm, got in ((tm_lo, lo), (tm_hi, hi)):
        law = np.where(tm * w < 0.0, g * tm / eta, g * eta * tm)
        np.testing.assert_allclose(got, law, rtol=1e-14, atol=1e-15)
    for torque in (-3.0, -0.5, 0.0, 0.4, 3.0):
        want, flag = m.saturate(np.full(w.size, torque), w)
        got = [DL.clip_torque(torque, wi, row) for wi in w]
        np.testing.assert_array_equal([x[0] for x in got], want)
        np.testing.assert_array_equal([x[1] for x in got], flag)


# ---- scenario files: [drive] mode and [motor] ----------------------------------------------
EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    "name", ["drive_wheel_velocity.toml", "drive_twist.toml", "drive_torque_motor.toml"]
)
def test_drive_examples_run_and_log_the_drive_train(name, tmp_path) -> None:
    import json

    import pandas as pd

    from mecanum.commands.simulate import run_simulate

    summary = run_simulate(EXAMPLES / name, tmp_path / "out", quiet=True)
    drive = summary["drive"]
    csv = pd.read_csv(tmp_path / "out" / "drive.csv")
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["drive"] == drive
    assert drive["electrical_energy_J"] == pytest.approx(
        drive["mechanical_work_J"] + drive["copper_loss_J"] + drive["gear_loss_J"], rel=1e-9
    )
    if name == "drive_wheel_velocity.toml":  # reaches the command; clipped while starting
        assert max(abs(x) for x in drive["final_wheel_speed_error_rad_s"]) < 1e-6
        assert drive["saturation"]["wheel_1"]["intervals_s"][0][0] == 0.0
        assert drive["peak_current_A"] == pytest.approx(1.0)
        assert 0.99 < csv["state_of_charge"].iloc[-1] < 1.0
    elif name == "drive_twist.toml":  # the 1.5 m/s knot is beyond the wheel limit: flagged
        assert drive["twist_scaled"] and drive["notes"]
        # it ends commanded to rest: the PI loop's residual torques holding the vehicle are
        # not a stall (the warning said so before)
        assert summary["stalled"] is False and summary["stalled_from_s"] is None
    else:  # the motor's no-load speed holds the torque drive back
        assert all(drive["saturation"][f"wheel_{i}"]["saturated"] for i in range(1, 5))
        assert summary["final_speed_m_s"] < GEAR_MOTOR.no_load_wheel_speed_rad_s * 0.05


@pytest.mark.parametrize(
    "drive, match",
    [
        ({"mode": "wheel_velocity", "torques_Nm": [0.1] * 4}, "belongs to another mode"),
        ({"mode": "twist"}, "exactly one of vx_m_s"),
        ({"mode": "wheel_velocity", "wheel_speeds_rad_s": [1.0] * 3}, "four numbers"),
        ({"torques_Nm": [0.1] * 4, "kp_Nm_s_per_rad": 1.0}, "velocity modes"),
        ({"mode": "fast", "torques_Nm": [0.1] * 4}, "drive.mode"),
        (
            {"mode": "twist", "schedule": [{"t_s": 0.0, "wheel_speeds_rad_s": [1.0] * 4}]},
            "belongs to another mode|schedule knot 0",
        ),
    ],
)
def test_bad_drive_tables_are_one_line_errors(drive, match) -> None:
    from mecanum.config import parse_scenario

    with pytest.raises(UserInputError, match=match) as e:
        parse_scenario({"duration_s": 1.0, "drive": drive})
    assert "\n" not in str(e.value)


def test_a_motor_table_is_refused_where_it_is_not_used() -> None:
    from mecanum.config import parse_scenario
    from mecanum.tracking.schema import TrackingScenario

    motor = {"stall_torque_Nm": 0.3, "no_load_speed_rpm": 3000.0, "voltage_V": 12.0}
    assert parse_scenario({"duration_s": 1.0, "motor": motor}).build_motor() is not None
    with pytest.raises(UserInputError, match="motor"):
        parse_scenario(
            {"duration_s": 1.0, "motor": motor, "reference": {"type": "line"}}, TrackingScenario
        )


def test_unstable_scenario_gains_are_a_one_line_cli_error(tmp_path) -> None:
    from mecanum.commands.simulate import run_simulate

    f = tmp_path / "bad.toml"
    f.write_text(
        'duration_s = 1.0\n[drive]\nmode = "wheel_velocity"\n'
        "wheel_speeds_rad_s = [5.0, 5.0, 5.0, 5.0]\ncontrol_period_s = 0.01\n"
        "kp_Nm_s_per_rad = 50.0\nki_Nm_per_rad = 0.0\n"
    )
    with pytest.raises(UserInputError, match="stable at a control period"):
        run_simulate(f, tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()


def test_a_sweep_refuses_a_drive_train_it_would_not_run(tmp_path) -> None:
    from mecanum.sweeps.schema import check_scenario

    motor = {"stall_torque_Nm": 0.3, "no_load_speed_rpm": 3000.0, "voltage_V": 12.0}
    from mecanum.config import parse_scenario

    sc = parse_scenario({"duration_s": 1.0, "motor": motor})
    with pytest.raises(UserInputError, match="no drive train"):
        check_scenario(sc, "sweep.toml")


def test_drive_loop_passes_no_literal_to_the_model_steps():
    """A literal vehicle row (0) would compile a second specialisation of the whole model
    step beside the one the plain runs use (seconds of cold start per model)."""
    from numba.core import types

    from mecanum.dynamics import kernel as K
    from mecanum.dynamics import slip_kernel as SK

    veh = mc.paper_table_1()
    for model in ("exact", "slip"):
        cmd = DriveCommand.constant("wheel_velocity", [5.0] * 4, motor=GEAR_MOTOR)
        simulate_drive(veh, CONCRETE, cmd, 0.01, 1e-3, model=model, check_validity=False)
    for fn in (K.rk4_step_events, SK.slip_step):
        # compiled in this process, or loaded: then the signatures of its cache index
        sigs = list(fn.signatures) + [key[0] for key in fn._cache._cache_file._load_index()]
        assert sigs, fn
        for sig in sigs:
            assert not any(isinstance(a, types.Literal) for a in sig), (fn, sig)
