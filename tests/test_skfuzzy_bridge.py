"""The paper controller against scikit-fuzzy computing the same system (via the bridge)."""

from __future__ import annotations

import numpy as np
import pytest

from mecanum.control.paper_controller import paper_fuzzy_system
from mecanum.control.skfuzzy_bridge import skfuzzy_evaluate, to_skfuzzy

pytest.importorskip("skfuzzy")


@pytest.mark.filterwarnings("ignore")
def test_paper_controller_agrees_with_scikit_fuzzy():
    """Same sampled centroid -> same numbers (to rounding); exact centroid -> within the
    sampling error of scikit-fuzzy's 301-point output grid (step^2 scale)."""
    system = paper_fuzzy_system()
    points = 301
    sim = to_skfuzzy(system, 201, points)
    sampled = system.with_defuzz("centroid_sampled", resolution=points)
    e, d = system.inputs
    rng = np.random.default_rng(7)
    X = np.column_stack(
        [rng.uniform(1.2 * e.lo, 1.2 * e.hi, 40), rng.uniform(1.2 * d.lo, 1.2 * d.hi, 40)]
    )
    X = np.vstack([X, [[e.lo, d.lo], [e.hi, d.hi], [0.0, 0.0], [e.hi, d.lo]]])
    width = np.ptp(system.outputs[0].universe)
    step = width / (points - 1)
    for x in X:
        ref = skfuzzy_evaluate(sim, system, x)
        np.testing.assert_allclose(sampled.evaluate_batch(x[None])[0], ref, atol=1e-12)
        np.testing.assert_allclose(system.evaluate_batch(x[None])[0], ref, atol=5 * step**2 / width)
