"""Uncertainty of an identified coefficient: trial spread plus instrument resolution.

How the two parts are combined (GUM, JCGM 100:2008, sections 4.2, 4.3.7 and G.4):

* Statistical part (Type A): the standard error of the estimator from the spread of the
  trials, with nu_A degrees of freedom (n - 1 for a mean, n - p for a fit of p parameters).
* Resolution part (Type B): every reading is quantised by its instrument's resolution r
  (degree ruler 0.5 deg, dynamometer 0.1 N, tape 1 mm, stopwatch 1 ms: paper sections
  2.1.2, 2.2.2, 2.3.2), a uniform error of variance r^2 / 12. *Conservative choice (ours):*
  the quantisation error of one column is taken as common to every trial (fully
  correlated), so it does not average down with n; it is propagated to the estimate through
  the sensitivity of the estimator to a common shift of that column, and the columns are
  combined in quadrature (different instruments or readings: independent). The random part
  of the rounding is already in the trial spread, so this counts it twice; the price is a
  slightly wide interval when the spread is much larger than the resolution, the gain a
  non-zero interval when all readings coincide.
* Combined standard uncertainty u_c = sqrt(u_A^2 + u_B^2), effective degrees of freedom by
  Welch-Satterthwaite, nu_eff = u_c^4 / (u_A^4 / nu_A) (the Type-B part is a known
  distribution: infinite degrees of freedom), and the 95 % interval
  estimate +- t_{0.975, nu_eff} u_c.
* With too few trials for a spread (n = 1 for a mean, n = p for a fit), there is no Type-A
  part: the estimate is reported with a NaN standard error and interval and a note. (Our
  choice: the resolution alone would understate the uncertainty of a single trial.)
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

# scipy.special, not scipy.stats: the two quantiles below are all we need, and importing
# scipy.stats costs every command that identifies anything ~0.5 s (measured)
from scipy.special import ndtri, stdtrit

#: Coverage of every interval we report (the brief: 95 %).
LEVEL = 0.95


def quantisation_sd(resolution: float | np.ndarray) -> float | np.ndarray:
    """Standard deviation of a uniform quantisation error of width ``resolution``:
    r / sqrt(12) (GUM 4.3.7)."""
    return np.asarray(resolution, dtype=float) / math.sqrt(12.0)


def welch_satterthwaite(u_a: float, nu_a: float, u_b: float) -> tuple[float, float]:
    """Combined standard uncertainty and effective dof (GUM G.4, Type B with infinite dof).

    Returns (u_c, nu_eff); nu_eff is infinite when u_a = 0 and NaN when nu_a is not > 0.
    """
    u_c = math.hypot(u_a, u_b)
    if not nu_a > 0 or not math.isfinite(u_a):
        return (math.nan, math.nan)
    if u_a == 0.0:
        return (u_c, math.inf)
    return (u_c, (u_c**4) / (u_a**4 / nu_a))


def t_interval(estimate: float, u_c: float, nu: float, level: float = LEVEL) -> tuple[float, float]:
    """(low, high) = estimate -+ t_{(1+level)/2, nu} u_c; NaN if u_c or nu is NaN."""
    if not (math.isfinite(u_c) and nu > 0):
        return (math.nan, math.nan)
    p = 0.5 + level / 2
    q = float(ndtri(p)) if math.isinf(nu) else float(stdtrit(nu, p))
    return (estimate - q * u_c, estimate + q * u_c)


def shift_sensitivity(
    estimator: Callable[[dict[str, np.ndarray]], np.ndarray],
    inputs: dict[str, np.ndarray],
    column: str,
    step: float,
) -> np.ndarray:
    """d(estimates)/d(common shift of ``column``) by a central difference of ``step``.

    ``estimator`` maps the input columns to a vector of estimates; the same shift is added
    to every trial's value of ``column`` (the fully correlated quantisation error above).
    """
    up = dict(inputs)
    dn = dict(inputs)
    up[column] = inputs[column] + step
    dn[column] = inputs[column] - step
    return (np.asarray(estimator(up)) - np.asarray(estimator(dn))) / (2.0 * step)


def resolution_uncertainty(
    estimator: Callable[[dict[str, np.ndarray]], np.ndarray],
    inputs: dict[str, np.ndarray],
    resolutions: dict[str, float],
    steps: dict[str, float] | None = None,
) -> np.ndarray:
    """Type-B standard uncertainty of each estimate from the columns' resolutions.

    u_B = sqrt(sum_c (d est / d shift_c)^2 r_c^2 / 12) over the columns c with r_c > 0.
    """
    total = None
    for col, r in resolutions.items():
        if not r > 0:
            continue
        h = (steps or {}).get(col, r * 1e-3)
        s = shift_sensitivity(estimator, inputs, col, h)
        term = (s * quantisation_sd(r)) ** 2
        total = term if total is None else total + term
    if total is None:
        return np.zeros_like(np.asarray(estimator(inputs), dtype=float))
    return np.sqrt(total)
