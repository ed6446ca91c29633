"""The first use of the compiled kernels in a fresh environment says so, once, on stderr;
a later process finds numba's cache and neither compiles nor prints the notice."""

from __future__ import annotations

import os
import subprocess
import sys

NOTICE = "compiling the dynamics kernels"
#: simulate() checks adhesion by default: its first call compiles that check too (~20 s)
VALIDITY_NOTICE = "compiling the adhesion validity check"

_RUN = (
    "import mecanum as mc; "
    "mc.simulate('paper-table-1', 'concrete', [0.1, 0.12, 0.1, 0.12], 0.01, 1e-3)"
)


def _run(cache_dir) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run(
        [sys.executable, "-c", _RUN], env=env, capture_output=True, text=True, check=True
    )
    return out.stderr


def test_notice_once_in_a_cold_environment_and_never_after(tmp_path):
    first = _run(tmp_path)
    second = _run(tmp_path)
    assert first.count(NOTICE) == 1, first
    assert first.count(VALIDITY_NOTICE) == 1, first
    assert first.index(NOTICE) < first.index(VALIDITY_NOTICE)  # in the order they compile
    assert NOTICE not in second and VALIDITY_NOTICE not in second, second
