"""The blocked batch kernel (large batches) against single runs of the scalar kernel.

It integrates the same equations with the heading's cos/sin carried as state, so agreement
is to rounding, not bitwise; vehicles near rest or turning fast take the scalar path and
must come out identical in behaviour (held at rest, stuck flags)."""

from __future__ import annotations

import numpy as np

from mecanum import SURFACE_PRESETS, TorqueSchedule, paper_table_1, simulate, simulate_batch
from mecanum.dynamics.integrate import BLOCKED_MIN_BATCH


def _cases(n: int, rng: np.random.Generator):
    vehicles, surfaces, models, init, torques = [], [], [], [], []
    names = list(SURFACE_PRESETS)
    for k in range(n):
        kind = k % 5
        a = rng.uniform(30.0, 60.0)
        vehicles.append(paper_table_1(a))
        surfaces.append(SURFACE_PRESETS[names[k % len(names)]])
        models.append("paper" if k % 7 == 3 else "exact")
        s0 = np.zeros(6)
        if kind == 0:  # moving, unequal torques
            s0[3:] = rng.uniform(-0.5, 0.5, 3)
            m = rng.uniform(0.05, 0.2, 4)
        elif kind == 1:  # from rest, above breakaway
            m = rng.uniform(0.09, 0.2, 4)
        elif kind == 2:  # from rest, below breakaway: stays stuck
            m = np.full(4, 0.03)
        elif kind == 3:  # coasting to a stop
            s0[3] = rng.uniform(0.05, 0.3)
            m = np.zeros(4)
        else:  # fast spin: beyond the vector path's small-angle range
            s0[5] = 400.0
            m = np.array([-0.2, 0.2, -0.2, 0.2])
        init.append(s0)
        torques.append(m)
    return vehicles, surfaces, models, np.array(init), np.array(torques)


def test_blocked_kernel_matches_single_runs():
    rng = np.random.default_rng(11)
    n = BLOCKED_MIN_BATCH + 37  # a partial last block too
    vehicles, surfaces, models, init, torques = _cases(n, rng)
    raw = simulate_batch(
        vehicles,
        surfaces,
        torques,
        2.0,
        1e-3,
        model=models,
        initial=init,
        record_every=10,
        postprocess=False,
    )
    states = raw.states
    batch = simulate_batch(
        vehicles, surfaces, torques, 2.0, 1e-3, model=models, initial=init, record_every=10
    )
    for k in range(0, n, 7):
        single = simulate(
            vehicles[k],
            surfaces[k],
            torques[k],
            2.0,
            1e-3,
            model=models[k],
            initial=init[k],
            record_every=10,
        )
        scale = np.max(np.abs(single.pose), axis=0) + 1.0
        np.testing.assert_allclose(
            states[:, k, :3] / scale, single.pose / scale, rtol=0, atol=1e-11
        )
        np.testing.assert_allclose(states[:, k, 3:], single.twist, rtol=0, atol=1e-11)
        np.testing.assert_array_equal(batch[k].stuck, single.stuck)
    stuck_cases = [k for k in range(n) if k % 5 == 2]
    assert all(np.all(batch[k].pose == batch[k].pose[0]) for k in stuck_cases)


def test_blocked_kernel_with_a_shared_schedule():
    """Time-varying torques (a shared schedule with a step) through the blocked path."""
    rng = np.random.default_rng(3)
    n = BLOCKED_MIN_BATCH
    vehicles = [paper_table_1(a) for a in rng.uniform(30, 60, n)]
    sched = TorqueSchedule(
        np.array([0.0, 0.5, 0.5, 1.5]),
        np.array([[0.1] * 4, [0.1, 0.15, 0.1, 0.15], [0.2] * 4, [0.1] * 4]),
    )
    states = simulate_batch(vehicles, SURFACE_PRESETS["concrete"], sched, 2.0, 1e-3).states
    for k in (0, n // 2, n - 1):
        single = simulate(vehicles[k], SURFACE_PRESETS["concrete"], sched, 2.0, 1e-3)
        np.testing.assert_allclose(states[:, k, 3:], single.twist, rtol=0, atol=1e-11)
        np.testing.assert_allclose(states[:, k, :3], single.pose, rtol=0, atol=1e-10)


def test_blocked_kernel_with_per_vehicle_schedules_and_changing_modes():
    """Per-vehicle time-varying torques that make wheels stop and break loose during the
    run, mixed within every block: the blocked kernel reorders a block's vehicles as their
    modes change (rolling ones first) and must still take each vehicle's own schedule and
    record it in its own row."""
    rng = np.random.default_rng(5)
    n = BLOCKED_MIN_BATCH + 21
    vehicles = [paper_table_1(a) for a in rng.uniform(30, 60, n)]
    t = np.array([0.0, 0.4, 0.4, 0.9, 0.9, 1.5])
    m = np.empty((n, t.size, 4))
    for k in range(n):
        low = rng.uniform(0.0, 0.04, 4)  # below breakaway: stuck, or coasting to a stop
        high = rng.uniform(0.09, 0.2, 4)  # above: breaks loose
        first, second = (low, high) if k % 3 else (high, low)
        m[k] = [first, first, second, second, low, low]
    sched = TorqueSchedule(t, m)
    batch = simulate_batch(vehicles, SURFACE_PRESETS["concrete"], sched, 1.5, 1e-3)
    assert any(batch[k].stuck.any() and not batch[k].stuck.all() for k in range(n))
    for k in range(0, n, 5):
        one = TorqueSchedule(t, m[k])
        single = simulate(vehicles[k], SURFACE_PRESETS["concrete"], one, 1.5, 1e-3)
        np.testing.assert_allclose(batch.states[:, k, 3:], single.twist, rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch.states[:, k, :3], single.pose, rtol=0, atol=1e-10)
        np.testing.assert_array_equal(batch[k].stuck, single.stuck)
