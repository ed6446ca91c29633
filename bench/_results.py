"""Shared by the bench scripts: merge one section into bench/results.json atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mecanum.io import atomic_write_json

RESULTS = Path(__file__).resolve().with_name("results.json")


def merge_results(key: str, section: dict[str, Any]) -> Path:
    """Replace ``key`` in bench/results.json with ``section`` (other keys kept)."""
    data: dict[str, Any] = {}
    if RESULTS.exists():
        try:
            data = json.loads(RESULTS.read_text())
        except json.JSONDecodeError:
            data = {}
    data[key] = section
    return atomic_write_json(RESULTS, data)
