"""Identifiability and physical plausibility of identified coefficients.

Two questions are asked of every estimate before it may enter a surface library:

* **Is it identifiable from the data given?** Design rules say when an experiment cannot
  separate two coefficients however good the readings are (coast-down trials from a single
  release height feed the energy method one value of F0 + K v_bar; a drive log at one speed
  fixes F0 + K v there, not F0 and K), and a practical rule says when the data did not
  resolve it (the 95 % interval is wider than the estimate on both sides, or the estimate
  sits on a bound of its fit). Either raises a :class:`NotIdentifiableWarning` (a Python
  warning; the CLI prints it as a ``warning:`` line) that says what data would fix it.
* **Is it physical?** K < 0 would feed energy into the vehicle, F0 > 1 is a pull above the
  weight on the wheels, a non-converged fit is no result at all. Such estimates are listed
  by :func:`physical_problem`; :func:`mecanum.identify.surface_library` refuses them unless
  forced.
"""

from __future__ import annotations

import contextlib
import math
import sys
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np
import pandas as pd

from .result import Estimate

#: Release heights closer than this (relative) count as one height (our choice: the
#: paper's three heights differ by 40 % or more; a placement scatter of a few mm on a
#: 7 cm height is 5 %).
SAME_HEIGHT_REL = 0.1

#: A log whose rolling speeds vary less than this (coefficient of variation over the
#: moving samples) holds one speed (our choice: at 10 % the K v term changes by less than
#: the usual scatter of F0).
ONE_SPEED_CV = 0.1

#: What each coefficient may be, as (test, text). Our choices: K >= 0 and F0 >= 0 because a
#: negative resistance would drive the vehicle; F0 <= 1 because a breakaway pull above the
#: weight on the wheels means a mis-read force or load (rolling coefficients of wheels are
#: of order 0.01-0.1); adhesion > 0; a spin inertia > 0.
LIMITS: dict[str, tuple[object, str]] = {
    "rolling_K_s_per_m": (lambda x: x >= 0.0, "K >= 0 s/m (a negative K drives the vehicle)"),
    "rolling_F0": (
        lambda x: 0.0 <= x <= 1.0,
        "0 <= F0 <= 1 (F0 > 1 is a pull above the weight on the wheels)",
    ),
    "adhesion": (lambda x: x > 0.0, "adhesion > 0"),
    "wheel_spin_inertia_kgm2": (lambda x: x > 0.0, "a spin inertia > 0 kg m^2"),
}


class NotIdentifiableWarning(UserWarning):
    """A coefficient the data given do not determine.

    Attributes: surface, method, coefficient, reason (what is wrong), fix (what data would
    determine it).
    """

    def __init__(self, surface: str, method: str, coefficient: str, reason: str, fix: str):
        self.surface = surface
        self.method = method
        self.coefficient = coefficient
        self.reason = reason
        self.fix = fix
        super().__init__(
            f"{surface} {coefficient} ({method}) is not identifiable from these data: "
            f"{reason}; {fix}"
        )


def physical_problem(e: Estimate) -> str | None:
    """What a physical value of ``e`` must satisfy, or None if it does (see :data:`LIMITS`).

    A fit that did not converge (``extra["converged"] is False``) is never physical.
    """
    if e.extra.get("converged") is False:
        return f"a converged fit (the optimiser stopped: {e.extra.get('message', '?')})"
    if not math.isfinite(e.estimate):
        return "a finite number"
    test, text = LIMITS.get(e.coefficient, (lambda x: True, ""))
    if not test(e.estimate):  # type: ignore[operator]
        return text
    return None


def max_f0(vehicle, sin_alpha: np.ndarray) -> float:
    """Largest F0 with which every coast-down trial still starts to roll (tan(alpha) m g /
    sum P, :func:`.coastdown.max_F0`)."""
    from .coastdown import StraightLine, max_F0

    return max_F0(StraightLine.from_vehicle(vehicle), sin_alpha)


def distinct_levels(values: np.ndarray, rel: float = SAME_HEIGHT_REL) -> int:
    """Number of clusters of ``values`` whose neighbours differ by more than ``rel``
    (relative to the larger of the two)."""
    v = np.sort(np.asarray(values, float)[np.isfinite(values)])
    if v.size == 0:
        return 0
    gaps = np.diff(v) > rel * np.maximum(np.abs(v[1:]), 1e-300)
    return int(1 + np.count_nonzero(gaps))


def _unresolved(e: Estimate) -> str | None:
    """The practical rule: the interval is wider than the estimate on both sides, or the
    estimate sits on the bound of its fit."""
    if not e.has_ci:
        return None
    half = 0.5 * (e.ci_high - e.ci_low)
    at_bound = e.extra.get("at_bound", False)
    if at_bound:
        return (
            f"the fit put it on its bound ({e.estimate:.3g}) with a 95 % interval "
            f"[{e.ci_low:.3g}, {e.ci_high:.3g}]"
        )
    if half > abs(e.estimate):
        return (
            f"its 95 % interval [{e.ci_low:.3g}, {e.ci_high:.3g}] is wider than the estimate "
            f"{e.estimate:.3g} on both sides"
        )
    return None


COAST_FIX = (
    "add coast-down trials from at least two other release heights (the paper used three), "
    "or measure F0 by breakaway pulls"
)


def coastdown_findings(estimates: Sequence[Estimate], trials: pd.DataFrame) -> list[tuple]:
    """(estimate, reason, fix) for the coast-down estimates of one surface's trials."""
    out = []
    heights = trials["height_m"].to_numpy(float)
    one_height = distinct_levels(heights) < 2
    for e in estimates:
        if not e.method.startswith("coastdown"):
            continue
        if one_height and e.method.startswith("coastdown-energy"):
            reason = (
                f"all {len(heights)} trials start from one release height "
                f"(H = {np.median(heights):.3g} m), so eq. 36 sees one value of F0 + K v_bar"
            )
            out.append((e, reason, COAST_FIX))
            continue
        why = _unresolved(e)
        if why is not None:
            if one_height:
                why += f" (all trials from one release height, H = {np.median(heights):.3g} m)"
            out.append((e, why, COAST_FIX))
    return out


def mean_findings(estimates: Sequence[Estimate]) -> list[tuple]:
    """(estimate, reason, fix) for the trial means (tilt, tensile, breakaway)."""
    out = []
    for e in estimates:
        why = _unresolved(e)
        if why is not None:
            out.append((e, why, "repeat the trial: more trials narrow the interval as 1/sqrt(n)"))
    return out


def emit(estimates: Sequence[Estimate], findings: Sequence[tuple]) -> list[Estimate]:
    """Issue each finding as a :class:`NotIdentifiableWarning` and return ``estimates``
    with the findings recorded (in ``note`` and ``extra["not_identifiable"]``)."""
    flagged: dict[int, list[tuple[str, str]]] = {}
    for e, reason, fix in findings:
        warnings.warn(
            NotIdentifiableWarning(e.surface, e.method, e.coefficient, reason, fix), stacklevel=3
        )
        flagged.setdefault(id(e), []).append((reason, fix))
    out = []
    for e in estimates:
        if id(e) not in flagged:
            out.append(e)
            continue
        text = "; ".join(f"not identifiable: {r}" for r, _ in flagged[id(e)])
        extra = {**e.extra, "not_identifiable": "; ".join(f"{r}; {f}" for r, f in flagged[id(e)])}
        out.append(replace(e, note=f"{e.note}; {text}" if e.note else text, extra=extra))
    return out


@contextlib.contextmanager
def print_warnings() -> Iterator[None]:
    """Print every :class:`NotIdentifiableWarning` raised inside as one ``warning:`` line on
    standard error (for the command-line tools), instead of Python's warning format.

    Every other warning passes, once, to the handler that was active before (filters and
    the once-per-location registry apply as usual). It is handed on from the display hook,
    not recorded and re-issued: re-issuing a recorded warning inside the recording context
    records it again, and the loop over the records never ended (the drive-log fit's many
    validity warnings grew the process to gigabytes)."""
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, NotIdentifiableWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", NotIdentifiableWarning)
        warnings.showwarning = show
        yield
