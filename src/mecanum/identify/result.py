"""The one result type of every identification method (scikit-learn style: same verbs,
same output)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The coefficients a method can estimate (names as in :class:`mecanum.surface.Surface`).
COEFFICIENTS = ("adhesion", "rolling_F0", "rolling_K_s_per_m")


@dataclass(frozen=True, eq=False)
class Estimate:
    """One identified coefficient with its uncertainty.

    Attributes:
        surface: floor name.
        method: ``tilt``, ``tensile``, ``breakaway``, ``coastdown-energy`` (eq. 36 with
            cos alpha, erratum 5), ``coastdown-energy-printed-sin`` (eq. 36 as printed) or
            ``coastdown-model`` (fit of the project's dynamics to distances and times).
        direction: ``longitudinal``/``lateral`` for adhesion, ``""`` otherwise.
        coefficient: ``adhesion`` [-], ``rolling_F0`` [-] or ``rolling_K_s_per_m`` [s/m].
        estimate: the value.
        std_error: combined standard uncertainty u_c (NaN without a trial spread).
        ci_low, ci_high: 95 % interval (NaN without a trial spread).
        n: number of trials used (every trial of the group: none is dropped).
        dof: effective degrees of freedom of the interval (Welch-Satterthwaite).
        std_error_stat: Type-A part (trial spread).
        std_error_resolution: Type-B part (instrument resolution).
        trial_values: per-trial values of the coefficient where a method has them (tilt
            tan(alpha_j), tensile F_j / G_j, breakaway F_j / G_j), else empty.
        residuals: per-trial residuals: trial value - estimate for the means; fit residuals
            in the fit's own units otherwise (energy method: height per unit weight [m];
            model fit: flat distance [m] then total time [s], 2n values).
        trials: trial numbers, in the order of ``trial_values``/the residuals.
        note: flags (e.g. "n=1: no CI", "printed sin(alpha) form").
        extra: method-specific diagnostics (fit predictions, bias ...).
    """

    surface: str
    method: str
    direction: str
    coefficient: str
    estimate: float
    std_error: float
    ci_low: float
    ci_high: float
    n: int
    dof: float
    std_error_stat: float
    std_error_resolution: float
    trial_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    trials: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def has_ci(self) -> bool:
        """True if the interval exists (enough trials for a spread)."""
        return math.isfinite(self.ci_low) and math.isfinite(self.ci_high)

    def contains(self, value: float) -> bool:
        """True if ``value`` lies in the 95 % interval."""
        return self.has_ci and self.ci_low <= value <= self.ci_high

    def row(self) -> dict[str, Any]:
        """The row of ``coefficients.csv``."""
        return {
            "surface": self.surface,
            "method": self.method,
            "direction": self.direction,
            "coefficient": self.coefficient,
            "estimate": self.estimate,
            "std_error": self.std_error,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "n": self.n,
            "dof": self.dof,
            "std_error_stat": self.std_error_stat,
            "std_error_resolution": self.std_error_resolution,
            "note": self.note,
        }

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from ..display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from ..display import text

        return text(self)
