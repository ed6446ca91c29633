"""Where the cases lie: the unit points of a sweep's design and the values they map to.

Every case is a point u of the unit cube [0, 1)^d (d varied keys), mapped to values by
each key's entry (:meth:`~.distributions.Entry.ppf`). The points of chunk ``index`` are a
pure function of the plan and the index, so a chunk is the same wherever it is computed:

* ``grid``: the full factorial of the keys' value sets, the last key varying fastest
  (case i is ``numpy.unravel_index(i, shape)``; no random numbers);
* ``random``: independent uniform draws from the chunk's own generator, child ``index`` of
  ``SeedSequence(seed)`` (:func:`chunk_rng`);
* ``lhs``: a scrambled Latin hypercube of all ``samples`` points (``scipy.stats.qmc``,
  seeded by ``seed``), of which the chunk takes its rows;
* ``sobol``: the Saltelli design for variance-based sensitivity: from a scrambled Sobol
  sequence of dimension 2d (seeded by ``seed``), matrices A and B (N x d each) and, for each
  key i, AB_i (A with column i from B). The cases are the blocks [A, B, AB_1, .., AB_d] in
  this order, N (d + 2) in all (:mod:`.sensitivity` reads them back by block).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from scipy.stats import qmc

from .schema import SweepPlan

#: Points are kept inside the open unit interval (the inverse distribution functions of
#: unbounded distributions are infinite at 0 and 1).
_TINY = 2.0**-53


def chunk_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of chunk ``index``: child ``index`` of ``SeedSequence(seed)``
    (``np.random.SeedSequence(seed, spawn_key=(index,))``), never the worker's."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


@functools.lru_cache(maxsize=8)
def _lhs(d: int, n: int, seed: int) -> np.ndarray:
    return qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(n)


@functools.lru_cache(maxsize=8)
def saltelli_matrices(d: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A and B (n, d) of the Saltelli design: the two halves of a scrambled Sobol sequence
    of dimension 2d (n a power of 2)."""
    m = int(round(np.log2(n)))
    ab = qmc.Sobol(2 * d, scramble=True, rng=np.random.default_rng(seed)).random_base2(m)
    return ab[:, :d], ab[:, d:]


def saltelli_points(a: np.ndarray, b: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Rows ``rows`` of the stacked design [A, B, AB_1, .., AB_d] (see module docstring)."""
    n, d = a.shape
    block, j = np.divmod(rows, n)
    out = np.where((block == 0)[:, None], a[j], b[j])
    for i in range(d):
        sel = block == i + 2
        out[sel] = a[j[sel]]
        out[sel, i] = b[j[sel], i]
    return out


def chunk_points(plan: SweepPlan, index: int) -> np.ndarray:
    """The unit points (n, d) of the cases of chunk ``index``."""
    rows = np.array(plan.chunk_range(index), dtype=np.int64)
    s = plan.settings
    d = plan.dim
    if s.method == "grid":
        shape = plan.grid_shape
        idx = np.array(np.unravel_index(rows, shape)).T.reshape(rows.size, d)
        return (idx + 0.5) / np.array(shape, dtype=float)
    if s.method == "random":
        u = chunk_rng(s.seed, index).random((rows.size, d))
    elif s.method == "lhs":
        u = _lhs(d, int(s.samples), s.seed)[rows]
    else:
        a, b = saltelli_matrices(d, int(s.samples), s.seed)
        u = saltelli_points(a, b, rows)
    return np.clip(u, _TINY, 1.0 - _TINY)


def chunk_values(plan: SweepPlan, index: int) -> dict[str, np.ndarray]:
    """The varied values of the cases of chunk ``index``, one array per key (and ``case``)."""
    u = chunk_points(plan, index)
    out: dict[str, np.ndarray] = {"case": np.array(plan.chunk_range(index), dtype=np.int64)}
    for j, (k, e) in enumerate(zip(plan.keys, plan.entries)):
        out[k.column] = e.ppf(u[:, j])
    return out


def case_values(values: dict[str, np.ndarray], j: int, plan: SweepPlan) -> dict[str, Any]:
    """Case ``j`` of :func:`chunk_values` as plain Python values by key text."""
    return {k.text: e.decode(values[k.column][j].item()) for k, e in zip(plan.keys, plan.entries)}
