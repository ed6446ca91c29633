"""Validity warnings under Python's default warning filters, inside the CLI's warning
printer: each reaches the handler once, and many of them keep memory bounded.

The drive-log fit replays a log some 60 times; each replay of a log that exceeds the
adhesion raised an :class:`AdhesionExceededWarning` with its own text. Inside
``print_warnings`` (the CLI's printer), a warning other than ``NotIdentifiableWarning`` was
recorded and re-issued while still recording, so it was recorded again and the loop over
the records never ended: the process grew to gigabytes. These tests would not end either
(the counting handler stops them) if that came back.
"""

from __future__ import annotations

import tracemalloc
import warnings

import pytest

import mecanum as mc
from mecanum.identify.identifiability import NotIdentifiableWarning, print_warnings
from mecanum.surface import SURFACE_PRESETS
from mecanum.validity import AdhesionExceededWarning, PhysicsValidityWarning, warn_validity


class CountingHandler:
    """A warning display hook that counts what reaches it (standing in for standard error)
    and stops a runaway loop of re-issued warnings with an error."""

    def __init__(self, limit: int) -> None:
        self.by_category: dict[type, int] = {}
        self.limit = limit

    def __call__(self, message, category, filename, lineno, file=None, line=None) -> None:
        self.by_category[category] = self.by_category.get(category, 0) + 1
        if sum(self.by_category.values()) > self.limit:
            raise RuntimeError("runaway: the same warnings reach the handler again and again")


@pytest.fixture
def bounded_reissue(monkeypatch):
    """Stop a loop that re-issues recorded warnings without end (the old printer's bug)
    with an error instead of letting it take the machine's memory."""
    calls = {"n": 0}
    original = warnings.warn_explicit

    def guarded(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 100_000:
            raise RuntimeError("runaway: recorded warnings are re-issued again and again")
        return original(*args, **kwargs)

    monkeypatch.setattr(warnings, "warn_explicit", guarded)


def _summary(k: int) -> dict:
    """A run summary that exceeds adhesion, with a text of its own for each k (as the
    fit's trial replays have: other times, other maximum adhesion use)."""
    return {
        "model": "exact",
        "adhesion_exceeded_from_s": 1e-3 * k,
        "max_adhesion_use": 1.0 + 1e-3 * k,
        "valid_model_for_run": "slip",
        "stalled": False,
    }


def _not_identifiable() -> NotIdentifiableWarning:
    return NotIdentifiableWarning("floor", "drive-log", "rolling_F0", "one speed", "log two")


def _replay(summary: dict) -> None:
    warn_validity(summary)  # stacklevel 3: the warning's location is the caller's loop


def test_many_validity_warnings_with_default_filters_stay_bounded(capsys, bounded_reissue):
    n_distinct, n_repeat = 2000, 2000
    handler = CountingHandler(limit=10 * (n_distinct + n_repeat))
    with warnings.catch_warnings():
        warnings.resetwarnings()  # Python's default action for UserWarning: "default"
        warnings.showwarning = handler
        tracemalloc.start()
        try:
            with print_warnings():
                warnings.warn(_not_identifiable(), stacklevel=1)
                base = tracemalloc.get_traced_memory()[0]
                for k in range(n_distinct):
                    _replay(_summary(k))
                for _ in range(n_repeat):
                    _replay(_summary(0))
                grown = tracemalloc.get_traced_memory()[1] - base
        finally:
            tracemalloc.stop()
    # the default filter shows a text once per location: each distinct text once, and the
    # repeats of one text (another loop, another line) once
    assert handler.by_category == {AdhesionExceededWarning: n_distinct + 1}
    assert capsys.readouterr().err.strip() == f"warning: {_not_identifiable()}"
    # what stays is the filter registry, one key (text, category, line) per distinct
    # text: ~0.4 kB each; 2 MB is 2.5x that for 2000 texts (our bound), where the
    # runaway loop grew without end
    assert grown < 2_000_000, grown


def test_replays_that_exceed_adhesion_warn_once_each_inside_the_printer(bounded_reissue):
    """Real no-slip runs past the adhesion (marble, 0.6..1.0 N m) inside the CLI's printer:
    every run's warning reaches the outer handler once, and the printer returns."""
    marble = SURFACE_PRESETS["marble"]
    veh = mc.paper_table_1()
    torques = [0.6 + 0.02 * k for k in range(20)]
    handler = CountingHandler(limit=200)
    with warnings.catch_warnings():
        warnings.resetwarnings()
        warnings.showwarning = handler
        with print_warnings():
            runs = [mc.simulate(veh, marble, [m] * 4, 0.05) for m in torques]
    assert all(r.summary()["adhesion_exceeded_from_s"] == 0.0 for r in runs)
    assert handler.by_category == {AdhesionExceededWarning: len(torques)}


def test_the_printer_passes_other_warnings_to_a_recording_context(bounded_reissue):
    """Under a recording context (as pytest's): a validity warning is recorded once,
    a NotIdentifiableWarning is printed and not recorded."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with print_warnings():
            _replay(_summary(1))
            warnings.warn(_not_identifiable(), stacklevel=1)
    assert [w.category for w in caught] == [AdhesionExceededWarning]
    assert issubclass(caught[0].category, PhysicsValidityWarning)
    assert "adhesion use exceeds 1 from t = 0.001 s" in str(caught[0].message)


def test_the_printer_keeps_a_filter_that_turns_warnings_into_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error", AdhesionExceededWarning)
        with pytest.raises(AdhesionExceededWarning), print_warnings():
            _replay(_summary(2))
