"""Numeric tables (name -> 1-D array) to CSV and Parquet, fast and appendable.

CSV numbers are written with ``%.11g`` (eleven significant digits: read back, every value
is within 5e-11 relative of the one computed; ten digits, the ``%.10g`` of the pandas
writer this replaces, allow 5e-10), integer columns as integers. The text is made
by a compiled formatter (:mod:`mecanum.csvformat`) rather than by pandas, which formats
value by value in Python (``bench/bench_cli.py`` measures both).
Neither pandas nor matplotlib is imported here; pyarrow only for Parquet.

:class:`TableWriter` appends chunks of rows to an open CSV and/or Parquet file (one Parquet
row group per chunk), so that a long run is written as it is computed.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: printf format of a float column (see the module docstring).
FLOAT_FORMAT = "%.11g"

Columns = Mapping[str, np.ndarray]

#: Rows formatted at a time (bounds the temporary buffers; our choice).
_BLOCK_ROWS = 8192


def _is_int(a: np.ndarray) -> bool:
    return a.dtype.kind in "biu"


def csv_header(columns: Columns) -> bytes:
    """The header line of a CSV of ``columns``."""
    return (",".join(columns) + "\n").encode()


def csv_rows(columns: Columns) -> bytes:
    """The rows (no header) of ``columns`` as CSV text, one line per row (compiled,
    :mod:`mecanum.csvformat`)."""
    from .csvformat import csv_text

    arrays, n = _check(columns)
    is_int = np.array([_is_int(np.asarray(a)) for a in arrays])
    parts = []
    for a in range(0, n, _BLOCK_ROWS):  # blocks: bounded temporary text buffer
        block = np.column_stack([np.asarray(c[a : a + _BLOCK_ROWS], np.float64) for c in arrays])
        parts.append(csv_text(block, is_int))
    return b"".join(parts)


def csv_rows_printf(columns: Columns) -> bytes:
    """:func:`csv_rows` through Python's printf (``FLOAT_FORMAT``): the reference the
    compiled writer is tested against, and a baseline for bench/bench_cli.py."""
    arrays, n = _check(columns)
    fmt = ",".join("%d" if _is_int(np.asarray(a)) else FLOAT_FORMAT for a in arrays)
    parts = []
    for a in range(0, n, _BLOCK_ROWS):  # blocks: the Python floats of a block only
        # one float matrix, rows as tuples: "%d" of an integral float prints the integer
        block = np.column_stack(
            [np.asarray(c[a : a + _BLOCK_ROWS], dtype=np.float64) for c in arrays]
        ).tolist()
        parts.append(("\n".join([fmt % tuple(r) for r in block]) + "\n").encode())
    return b"".join(parts)


def _check(columns: Columns) -> tuple[list[np.ndarray], int]:
    arrays = [np.asarray(a) for a in columns.values()]
    n = len(arrays[0]) if arrays else 0
    if any(len(a) != n for a in arrays):
        raise ValueError("columns of different lengths")
    return arrays, n


def csv_bytes(columns: Columns) -> bytes:
    """``columns`` as a whole CSV file (header and rows)."""
    return csv_header(columns) + csv_rows(columns)


def _arrow_table(columns: Columns):
    import pyarrow as pa

    return pa.table({k: np.asarray(v) for k, v in columns.items()})


def parquet_bytes(columns: Columns) -> bytes:
    """``columns`` as a Parquet file (pyarrow, one row group)."""
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(_arrow_table(columns), buf)
    return buf.getvalue()


class TableWriter:
    """Append chunks of a table to ``csv_path`` and/or ``parquet_path`` as they come.

    Every chunk must have the same columns (names, order and dtypes). Use as a context
    manager; the files are complete when it closes. They are written in place: give paths
    inside a staging folder (:func:`mecanum.io.staged_output_dir`), which makes them
    visible only when the whole output is complete.
    """

    def __init__(self, csv_path: str | Path | None = None, parquet_path: str | Path | None = None):
        self.csv_path = None if csv_path is None else Path(csv_path)
        self.parquet_path = None if parquet_path is None else Path(parquet_path)
        self.rows = 0
        self._csv: Any = None
        self._pq: Any = None
        self._names: list[str] | None = None

    def __enter__(self) -> TableWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def append(self, columns: Columns) -> None:
        """Write one chunk of rows."""
        names = list(columns)
        if self._names is None:
            self._names = names
            if self.csv_path is not None:
                self._csv = open(self.csv_path, "wb")  # noqa: SIM115 - closed in close()
                self._csv.write(csv_header(columns))
        elif names != self._names:
            raise ValueError("a chunk with other columns than the first")
        if self._csv is not None:
            self._csv.write(csv_rows(columns))
        if self.parquet_path is not None:
            table = _arrow_table(columns)
            if self._pq is None:
                import pyarrow.parquet as pq

                self._pq = pq.ParquetWriter(self.parquet_path, table.schema)
            self._pq.write_table(table)
        self.rows += len(next(iter(columns.values()))) if columns else 0

    def close(self) -> None:
        """Flush to disk (fsync) and close the files."""
        import os

        if self._csv is not None:
            self._csv.flush()
            os.fsync(self._csv.fileno())
            self._csv.close()
            self._csv = None
        if self._pq is not None:
            self._pq.close()
            self._pq = None
