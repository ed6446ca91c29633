"""Shared by the bench scripts: merge one section into bench/results.json atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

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
    fd, tmp = tempfile.mkstemp(dir=RESULTS.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, RESULTS)
    return RESULTS
