"""Shared test fixtures: the paper's vehicle, surfaces, and the example scenarios.

Kept small and generic on purpose; test modules build anything specific themselves.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from mecanum.surface import SURFACE_PRESETS, Surface
from mecanum.vehicle import Vehicle, paper_table_1

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"


def frictionless_surface() -> Surface:
    """A floor with no rolling resistance (K = F0 = 0) and ample adhesion (our test value)."""
    return Surface(
        name="frictionless",
        rolling_K_s_per_m=0.0,
        rolling_F0=0.0,
        adhesion_longitudinal=1.0,
        adhesion_lateral=1.0,
    )


def example_scenario_files() -> list[Path]:
    """Example scenarios that the core :class:`mecanum.config.Scenario` schema describes
    (open-loop torque runs, no drive train); files with extra tables (e.g. tracking
    references) are for other schemas and left to their own tests."""
    from mecanum.config import Scenario

    allowed = set(Scenario.model_fields)
    out = []
    for path in sorted(EXAMPLES.glob("*.toml")):
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        # drive trains ([motor], a velocity [drive] mode) are closed loops: test_drive_modes
        drive_train = "motor" in data or data.get("drive", {}).get("mode", "torque") != "torque"
        if set(data) <= allowed and not drive_train:
            out.append(path)
    return out


@pytest.fixture
def paper_vehicle() -> Vehicle:
    """The paper's AGV (Table 1) with 45 deg rollers."""
    return paper_table_1()


@pytest.fixture
def concrete() -> Surface:
    """The concrete preset (calibrated to the paper's section 3 statements)."""
    return SURFACE_PRESETS["concrete"]


@pytest.fixture
def frictionless() -> Surface:
    """See :func:`frictionless_surface`."""
    return frictionless_surface()
