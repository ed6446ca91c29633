"""A sweep's directory on disk: the manifest and one atomic file per finished chunk.

::

    DIR/manifest.json            what the sweep is (its plan and digest), chunk count, columns
    DIR/chunks/chunk_00012.npz   one file per finished chunk (written atomically), tagged
                                 with the sweep's digest

A directory holding another sweep (another digest, or chunks without a manifest) is
refused unless ``restart``, which discards the old results first, then its chunks, then
writes the new manifest (so an interrupted restart never leaves old results beside the new
manifest). A chunk file that cannot be read, is another sweep's (its digest differs), lacks
a column or has the wrong number of rows counts as not done and is computed again. Written
only by the calling process (workers of a remote scheduler need not share its file system).
"""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserInputError
from ..io import atomic_write_bytes, atomic_write_json

__all__ = ["chunk_path", "check_sweep_dir", "open_sweep_dir", "read_chunk", "write_chunk"]


#: Files a finished sweep writes beside its manifest and chunks (:mod:`.output`).
FINISHED_FILES = (
    "results.parquet",
    "results.csv",
    "summary.json",
    "sensitivity.csv",
    "sensitivity.png",
    "outputs_vs_parameters.png",
    "trajectories.parquet",
)


def chunk_path(out_dir: Path, index: int) -> Path:
    """``DIR/chunks/chunk_00012.npz``."""
    return Path(out_dir) / "chunks" / f"chunk_{index:05d}.npz"


def check_sweep_dir(out: Path, digest: str, restart: bool = False) -> bool:
    """Whether ``out`` may take the sweep ``digest`` (read only; raises
    :class:`UserInputError` if not): new, empty, or a sweep's directory (another sweep's
    only with ``restart``). Returns True if it holds this very sweep (resume)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserInputError("--out", str(out), "a directory (this is a file)")
    path = out / "manifest.json"
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            old = {}
        same = isinstance(old, dict) and old.get("digest") == digest
        if not same and not restart:
            raise UserInputError(
                "--out",
                str(out),
                "an empty directory or one holding the same sweep (or pass --restart)",
            )
        return same
    if out.exists() and any(out.iterdir()) and not restart:
        raise UserInputError("--out", str(out), "an empty or new directory, or a sweep's")
    return False


def open_sweep_dir(out: Path, manifest: dict[str, Any], restart: bool = False) -> Path:
    """Prepare ``out`` for the sweep described by ``manifest`` (which must hold a
    ``digest``; checks of :func:`check_sweep_dir`); a directory of another sweep is emptied
    of its results and chunks first; writes the manifest. Returns the manifest's path."""
    out = Path(out)
    same = check_sweep_dir(out, manifest["digest"], restart)
    path = out / "manifest.json"
    if not same:
        for p in FINISHED_FILES:  # the old sweep's results first: never beside the new
            (out / p).unlink(missing_ok=True)
        for p in sorted((out / "chunks").glob("chunk_*.npz")):
            p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, manifest)
    return path


def write_chunk(path: Path, data: dict[str, np.ndarray], digest: str) -> None:
    """Write one chunk (arrays by name; no pickled objects) tagged with the sweep's
    ``digest``, atomically."""
    buf = io.BytesIO()
    np.savez(buf, _digest=np.array(digest), **{k: np.asarray(v) for k, v in data.items()})
    atomic_write_bytes(path, buf.getvalue())


def read_chunk(
    path: Path, columns: Sequence[str], n_rows: int, digest: str, extra: Sequence[str] = ()
) -> dict[str, np.ndarray] | None:
    """A finished chunk of the sweep ``digest``, or None if missing, unreadable (truncated,
    empty, not a zip), another sweep's, or not of this sweep's shape."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["_digest"]) != digest:
                return None
            data = {c: z[c] for c in (*columns, *extra)}
    except Exception:  # noqa: BLE001 - any unreadable chunk (BadZipFile, EOF, ...) is redone
        return None
    if any(data[c].shape != (n_rows,) for c in columns):
        return None
    return data
