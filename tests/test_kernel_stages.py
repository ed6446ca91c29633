"""The two codings of the fixed-mode RK4 step give bitwise the same state.

The common step inlines the four stages written out (``kernel._sub_mode_unrolled``, fast);
the event steps call them as a loop over the stages (``kernel._sub_mode``, a third of the
IR to compile). Both must do the same operations in the same order: every stuck set, both
Coulomb signs, constant torques and a schedule with knots (whose stage torques differ),
small and large heading increments (the Taylor rotation and the library sin/cos), any
step length inside the step."""

from __future__ import annotations

import numba as nb
import numpy as np

from mecanum.dynamics import kernel as K
from mecanum.dynamics.pointers import data_pointer
from mecanum.simulate import prepare
from mecanum.surface import surface_preset
from mecanum.vehicle import paper_table_1


@nb.njit(cache=False)
def _both_codings(row, states, ts, taus, masks, signs, knot_t, knot_m, unrolled, loop):
    p = data_pointer(row)
    sched = K.schedule(knot_t, knot_m)
    k = np.int64(0)
    for j in range(states.shape[0]):
        x, y, ps, vx, vy, om = states[j]
        s0, s1, s2, s3 = signs[j]
        a = K._sub_mode_inline(
            p, x, y, ps, vx, vy, om, ts[j], taus[j], sched, k, masks[j], s0, s1, s2, s3
        )
        b = K._sub_mode(p, x, y, ps, vx, vy, om, ts[j], taus[j], sched, k, masks[j], s0, s1, s2, s3)
        for i in range(6):
            unrolled[j, i] = a[i]
            loop[j, i] = b[i]


def test_the_stage_loop_is_bitwise_the_unrolled_stages():
    rng = np.random.default_rng(2024)
    n = 4000
    states = rng.normal(0.0, 1.0, (n, 6))
    states[::3, 5] *= 400.0  # yaw rates whose increments leave the Taylor rotation's range
    masks = rng.integers(0, 16, n).astype(np.int64)
    signs = rng.choice([-1.0, 1.0], (n, 4))
    ts = rng.uniform(0.0, 2.0, n)
    taus = 1e-3 * rng.uniform(1e-6, 1.0, n)
    schedules = (
        (np.zeros(1), np.full((1, 1, 4), 0.1)),  # constant torques
        (
            np.array([0.0, 0.5, 0.5, 1.2, 2.0]),  # a schedule with a step
            rng.normal(0.0, 0.2, (1, 5, 4)),
        ),
    )
    for model in ("exact", "paper"):
        row = np.ascontiguousarray(
            prepare(paper_table_1(), surface_preset("concrete"), model, 1e-3)[1]
        )
        for knot_t, knot_m in schedules:
            unrolled = np.empty((n, 6))
            loop = np.empty((n, 6))
            _both_codings(row, states, ts, taus, masks, signs, knot_t, knot_m, unrolled, loop)
            assert np.isfinite(unrolled).all()
            np.testing.assert_array_equal(loop, unrolled)
