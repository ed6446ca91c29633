"""Benchmark: drive trains (issue 12) beside plain torque input, same run length.

One vehicle (the paper's, 45 deg rollers, on concrete), 5 s simulated at dt = 1 ms, from
rest, after warm-up (compilation excluded), best of five, interleaved so that every variant
sees the same machine load:

* ``torque``: plain constant torques, the compiled kernel (``mecanum.simulate``) - the
  baseline;
* ``torque + motor``: the same torques through a motor (the compiled drive-train loop,
  :func:`mecanum.simulate_drive`; the limit clips from ~2 s on);
* ``wheel_velocity``: per-wheel PI loops (control period 1 ms) with the motor, compiled;
* ``twist``: body twist -> inverse kinematics -> PI loops with the motor, compiled;
* ``twist, Python callable``: the same :class:`mecanum.TwistDrive` sampled by
  ``mecanum.simulate`` every step (the path before the compiled loop).

Goal (issues 12, 15): the compiled drive-train modes add at most 20 % to the wall time of
the plain torque run. Both the whole call (trajectory object included; its derived signals
are computed on first use, so not timed) and the process (CPU) time are reported. As the
plain step gets faster the ratio alone hides the drive train's own cost, so every variant is
also timed for one step (``SHORT_S``, interleaved with the rest) and the table splits the
difference to the baseline into a fixed part [us] (set-up and outputs) and a part per step
[ns] ((5 s run - short run) / steps, beside the baseline's own per-step figure).

Prints a table only (nothing is written). Run: ``python bench/bench_drive.py`` (~1 minute
warm, several cold for the first compilation).
"""

from __future__ import annotations

import time

import numpy as np

import mecanum as mc
from mecanum.drive_sim import DriveCommand, simulate_drive

DURATION_S = 5.0
DT_S = 1e-3
REPEATS = 15  # best of (our choice: the machine is shared and noisy)
SHORT_S = 1e-3  # one step: the fixed cost of a call
TORQUES = [0.1, 0.1, 0.1, 0.1]  # N m, the paper's case
TWIST = [0.4, 0.2, 0.3]  # m/s, m/s, rad/s (our choice: within the motor's reach)
WHEEL_SPEEDS = [8.0, 8.0, 8.0, 8.0]  # rad/s
GOAL_OVERHEAD = 0.20


def main() -> None:
    veh = mc.paper_table_1()
    floor = mc.surface_preset("concrete")
    motor = mc.Motor.from_stall(
        stall_torque_Nm=0.1, no_load_speed_rad_s=1000 * 2 * np.pi / 60, voltage_V=12.0,
        current_limit_A=2.0, gear_ratio=10.0, gear_efficiency=0.9,
    )  # fmt: skip
    kw = dict(check_validity=False)
    variants = {
        "torque (baseline)": lambda d=DURATION_S: mc.simulate(veh, floor, TORQUES, d, DT_S, **kw),
        "torque + motor": lambda d=DURATION_S: simulate_drive(
            veh,
            floor,
            DriveCommand.constant("torque", TORQUES, motor=motor),
            d,
            DT_S,
            **kw,
        ),  # fmt: skip
        "wheel_velocity + motor": lambda d=DURATION_S: simulate_drive(
            veh,
            floor,
            DriveCommand.constant("wheel_velocity", WHEEL_SPEEDS, motor=motor),
            d,
            DT_S,
            **kw,
        ),  # fmt: skip
        "twist + motor": lambda d=DURATION_S: simulate_drive(
            veh,
            floor,
            DriveCommand.constant("twist", TWIST, motor=motor),
            d,
            DT_S,
            **kw,
        ),  # fmt: skip
        "twist, Python callable": lambda d=DURATION_S: mc.simulate(
            veh,
            floor,
            mc.TwistDrive(veh, floor, TWIST, DT_S, motor=motor),
            d,
            DT_S,
            **kw,
        ),  # fmt: skip
    }
    t0 = time.perf_counter()
    for fn in variants.values():  # warm-up: compile or load the caches
        fn()
    first = time.perf_counter() - t0
    wall = {k: [] for k in variants}
    cpu = {k: [] for k in variants}
    short = {k: [] for k in variants}
    for _ in range(REPEATS):
        for name, fn in variants.items():
            a, b = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - a)
            cpu[name].append(time.process_time() - b)
            a = time.perf_counter()
            fn(SHORT_S)
            short[name].append(time.perf_counter() - a)
    n_steps = round(DURATION_S / DT_S)

    def per_step(name: str) -> float:  # [s] per step, the fixed cost taken out
        return (min(wall[name]) - min(short[name])) / (n_steps - round(SHORT_S / DT_S))

    base_w = min(wall["torque (baseline)"])
    base_c = min(cpu["torque (baseline)"])
    print(
        f"drive trains, {DURATION_S:g} s simulated at dt = {DT_S * 1e3:g} ms, paper vehicle on "
        f"concrete (warm-up incl. compilation: {first:.1f} s)"
    )
    print(
        f"  {'variant':26s} {'wall [ms]':>10s} {'x base':>7s} {'CPU [ms]':>10s} {'x base':>7s}"
        f" {'fixed [us]':>11s} {'per step [ns]':>14s} {'+ over base':>12s}"
    )
    base_f, base_s = min(short["torque (baseline)"]), per_step("torque (baseline)")
    for name in variants:
        w, c = min(wall[name]), min(cpu[name])
        f, ps = min(short[name]), per_step(name)
        print(
            f"  {name:26s} {1e3 * w:10.2f} {w / base_w:7.2f} {1e3 * c:10.2f} {c / base_c:7.2f}"
            f" {1e6 * f:11.1f} {1e9 * ps:14.1f} {1e9 * (ps - base_s):12.1f}"
        )
    print(f"  (fixed = one {SHORT_S * 1e3:g} ms run; baseline fixed {1e6 * base_f:.1f} us)")
    worst = max(
        min(wall[n]) / base_w for n in ("torque + motor", "wheel_velocity + motor", "twist + motor")
    )
    verdict = "met" if worst <= 1 + GOAL_OVERHEAD else "NOT met"
    print(
        f"  goal: compiled drive modes within +{100 * GOAL_OVERHEAD:.0f} % of the baseline's "
        f"wall time: worst x{worst:.2f}, {verdict}"
    )
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _results import merge_results

    merge_results(
        "drive",
        {
            "duration_s": DURATION_S,
            "wall_ms": {n: 1e3 * min(wall[n]) for n in variants},
            "ratio_to_torque": {n: min(wall[n]) / base_w for n in variants},
            "per_step_ns": {n: 1e9 * per_step(n) for n in variants},
            "fixed_us": {n: 1e6 * min(short[n]) for n in variants},
            "worst_compiled_ratio": worst,
        },
    )


if __name__ == "__main__":
    main()
