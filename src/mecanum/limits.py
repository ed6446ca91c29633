"""What a run may ask for, and what it must produce.

* **Memory.** A run's memory is estimated from its size before anything is allocated; above
  the limit it is refused with the estimate in the message. The limit is 2 GiB unless the
  environment variable ``MECANUM_MEMORY_LIMIT`` says otherwise (bytes, or a number with a
  unit: ``512M``, ``8G``, ``1.5T``; ``0`` or ``none`` switches the check off). Our choice:
  2 GiB holds the largest shipped study four times over (the full ``mecanum reproduce``
  peaks at 0.47 GB resident, measured) and is below what a laptop can spare.
* **Streaming.** A single scenario run (``mecanum simulate``, :func:`mecanum.simulate_to_file`)
  whose recorded samples would not fit is not refused: it is integrated in chunks and each
  chunk appended to the output files (:mod:`mecanum.streaming`), so its memory stays below the
  limit whatever its length. It is refused only when the files would be too large:
  above :data:`MAX_STREAMED_ROWS` recorded samples, or more than the free disk space.
* **Finite results.** A run whose state stops being finite (a diverging integration) is an
  error naming the first time at which it happened, not a file of NaN.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from .errors import UserInputError

#: Default memory limit [bytes] (our choice, see the module docstring).
DEFAULT_MEMORY_LIMIT = 2 * 1024**3

#: Environment variable that sets the memory limit.
MEMORY_LIMIT_ENV = "MECANUM_MEMORY_LIMIT"

#: Bytes per recorded sample of one vehicle through a command: the state and input arrays,
#: the derived signals (accelerations, resistance, contact forces, adhesion use), the
#: DataFrame and the CSV text of about 40 columns. Measured: 200 s at 1 ms (200,001 rows)
#: through ``mecanum simulate`` peaks 0.39 GB above the interpreter (1,900 bytes per row);
#: we keep a margin of 30 %.
BYTES_PER_RECORDED_ROW = 2500


#: Bytes per recorded sample of one vehicle held by the Python API's :func:`mecanum.simulate`
#: before any derived signal is asked for: time, the state (6 or more values), the four
#: torques (8 bytes each) and a stuck flag; the derived signals, when asked for, add about
#: 200 more. Our estimate (counted, not measured): 8 (1 + n_state + 4) + 1.
def trajectory_bytes_per_row(n_state: int = 6) -> int:
    """Bytes one recorded sample of one vehicle takes in a :class:`~mecanum.Trajectory`."""
    return 8 * (1 + n_state + 4) + 1


def batch_bytes_per_row(n_state: int = 6, closed_loop: bool = False) -> int:
    """Bytes one recorded sample of one vehicle takes in a batch run: the state (8 bytes a
    value), its stuck flag and, in closed loop, the four recorded torques."""
    return 8 * n_state + 1 + (32 if closed_loop else 0)


#: Most recorded samples a streamed run may write (our choice: about 50 GB of CSV and half
#: an hour of writing on a laptop; beyond it ``record_every`` is the better answer).
MAX_STREAMED_ROWS = 100_000_000

#: Bytes per recorded sample in ``trajectory.csv`` (45 columns of ``%.10g``); measured on
#: examples/longitudinal.toml: 25,001 rows, 12.6 MB (505 bytes a row); we keep 10 % margin.
CSV_BYTES_PER_ROW = 560

#: Bytes per recorded sample of one vehicle in a batch study (state, inputs, speeds; our
#: estimate, four times the 48-byte state).
BYTES_PER_BATCH_ROW = 200

#: Bytes per sample of a reference-path table (its projection table, derivatives and
#: temporaries; our estimate).
BYTES_PER_PATH_SAMPLE = 200

#: Bytes per case of a sweep's result table (13 columns, DataFrame and CSV text; our
#: estimate).
BYTES_PER_SWEEP_CASE = 600

_UNITS = {"": 1, "k": 1024, "m": 1024**2, "g": 1024**3, "t": 1024**4}


def memory_limit_bytes() -> float:
    """The memory limit [bytes] (``inf`` when switched off); see the module docstring."""
    raw = os.environ.get(MEMORY_LIMIT_ENV, "").strip()
    if not raw:
        return float(DEFAULT_MEMORY_LIMIT)
    if raw.lower() in ("0", "none", "off", "inf"):
        return math.inf
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][0-9]+)?)\s*([kKmMgGtT]?)(?:i?[bB])?", raw)
    if m is None:
        raise UserInputError(
            MEMORY_LIMIT_ENV, raw, "a size such as 2G, 512M or 4000000000 (bytes), or none"
        )
    return float(m[1]) * _UNITS[m[2].lower()]


def format_bytes(n: float) -> str:
    """``n`` bytes as a short human-readable size (binary units)."""
    if not math.isfinite(n):
        return "unbounded"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def check_memory(estimate_bytes: float, field: str, value: object, what: str, hint: str) -> None:
    """Raise :class:`UserInputError` naming ``field = value`` if ``estimate_bytes`` is above
    the limit. ``what`` says what is large (e.g. "25,000,001 recorded samples"); ``hint``
    how to make it smaller."""
    limit = memory_limit_bytes()
    if estimate_bytes <= limit:
        return
    raise UserInputError(
        field,
        value,
        f"a run within the memory limit: {what} need about {format_bytes(estimate_bytes)}, "
        f"the limit is {format_bytes(limit)} ({hint}, or raise the limit with "
        f"{MEMORY_LIMIT_ENV}=8G)",
    )


def recorded_rows(duration_s: float, dt_s: float, record_every: int = 1) -> float:
    """Number of recorded samples of a run (as a float: it may be astronomically large)."""
    return duration_s / dt_s / max(1, record_every) + 1.0


def needs_streaming(duration_s: float, dt_s: float, record_every: int = 1) -> bool:
    """Whether a single run's recorded samples (through a command) exceed the memory limit,
    so that it must be streamed to disk."""
    rows = recorded_rows(duration_s, dt_s, record_every)
    return rows * BYTES_PER_RECORDED_ROW > memory_limit_bytes()


def stream_chunk_rows(per_row: float = BYTES_PER_RECORDED_ROW) -> int:
    """Recorded samples per chunk of a streamed run: a quarter of the memory limit (the
    chunk, its derived signals and its text), at most 50,000 (our choice: larger chunks
    write no faster)."""
    limit = memory_limit_bytes()
    rows = 50_000 if not math.isfinite(limit) else int(limit / 4 / per_row)
    return min(rows, 50_000)


#: Fewest samples per chunk worth streaming (our choice: below it, a limit under about
#: 10 MB, the per-chunk overhead dominates and the limit is better raised).
MIN_CHUNK_ROWS = 1000


def check_run_memory(
    duration_s: float,
    dt_s: float,
    record_every: int = 1,
    vehicles: int = 1,
    field: str = "duration_s",
    per_row: float = BYTES_PER_RECORDED_ROW,
    hint: str = "shorten the run, lengthen dt_s or keep every k-th step with record_every = k",
    streamable: bool = False,
) -> None:
    """Refuse a run whose recorded samples would not fit (see :func:`check_memory`).

    ``streamable``: the run can be streamed to disk (one vehicle, open loop); it is refused
    only if even streaming cannot hold it (more than :data:`MAX_STREAMED_ROWS` samples, or
    a memory limit too small for a chunk of :data:`MIN_CHUNK_ROWS`)."""
    rows = recorded_rows(duration_s, dt_s, record_every) * vehicles
    if (
        streamable
        and vehicles == 1
        and rows <= MAX_STREAMED_ROWS
        and stream_chunk_rows(per_row) >= MIN_CHUNK_ROWS
    ):
        return
    if streamable and rows > MAX_STREAMED_ROWS:
        hint += (
            f"; streamed to disk it would write about {format_bytes(rows * CSV_BYTES_PER_ROW)}"
            f" of CSV, above the cap of {MAX_STREAMED_ROWS:,} samples"
        )
    check_memory(
        rows * per_row,
        field,
        duration_s,
        f"{rows:,.0f} recorded samples (duration {duration_s:g} s / dt {dt_s:g} s"
        + (f" / record_every {record_every}" if record_every > 1 else "")
        + (f" x {vehicles} vehicles" if vehicles > 1 else "")
        + ")",
        hint,
    )


def check_disk_space(
    rows: float, folder: str | os.PathLike[str], field: str, value: object
) -> None:
    """Refuse a streamed run whose CSV (about :data:`CSV_BYTES_PER_ROW` a sample) would not
    fit in the free space of the file system of ``folder`` (its nearest existing ancestor)."""
    import shutil
    from pathlib import Path

    p = Path(folder).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    free = shutil.disk_usage(p).free
    need = rows * CSV_BYTES_PER_ROW
    if need > free:
        raise UserInputError(
            field,
            value,
            f"a run whose output fits on the disk: {rows:,.0f} recorded samples need about "
            f"{format_bytes(need)} of CSV, {format_bytes(free)} are free (shorten the run or "
            "keep every k-th step with record_every = k)",
        )


def check_api_memory(estimate_bytes: float, rows: float, field: str, value: object) -> None:
    """The Python API's guard: refuse a run held in memory above the limit, naming the
    estimate, :func:`mecanum.simulate_to_file` and the way to raise the limit."""
    check_memory(
        estimate_bytes,
        field,
        value,
        f"{rows:,.0f} recorded samples",
        "keep every k-th step with record_every = k, stream a single run to disk with "
        "mecanum.simulate_to_file",
    )


def first_nonfinite_time(t: np.ndarray, states: np.ndarray) -> float | None:
    """The first time ``t[i]`` at which a row of ``states`` (samples first) is not finite,
    or None if every value is finite."""
    s = np.asarray(states)
    ok = np.isfinite(s.reshape(s.shape[0], -1)).all(axis=1)
    if ok.all():
        return None
    return float(np.asarray(t)[int(np.argmin(ok))])


def require_finite_run(t: np.ndarray, states: np.ndarray, where: str) -> None:
    """Raise :class:`UserInputError` if the run diverged (a state became NaN or infinite)."""
    t_bad = first_nonfinite_time(t, states)
    if t_bad is None:
        return
    raise UserInputError(
        "the run",
        f"not finite from t = {t_bad:g} s",
        "a state that stays finite (the integration diverged: lower the initial speeds or dt_s)",
        where=where,
    )
