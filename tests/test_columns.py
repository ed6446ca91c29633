"""One unit convention for every column (mecanum.columns): declared once, used by the
writers, documented in docs/units.md, accepted with the old bare names by the readers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mecanum as mc
from mecanum import columns as C
from mecanum.errors import UserInputError
from mecanum.identify.drive_log import parse_log_csv_text
from mecanum.tablefile import csv_bytes

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def traj():
    veh = mc.paper_table_1(np.array([45.0, 45.0, 40.0, 50.0]))
    tq = [0.12, 0.09, 0.11, 0.10]
    return mc.simulate(veh, "concrete", tq, 3.0, 1e-3, initial=[0, 0, 0, 1.0, 0, 0])


def test_docs_table_is_the_declared_one():
    text = (ROOT / "docs" / "units.md").read_text(encoding="utf-8")
    assert C.markdown_table() in text


def test_every_name_carries_its_unit_suffix():
    for q in C.QUANTITIES:
        for name in q.names():
            assert (
                name.endswith("_" + q.suffix)
                if q.unit
                else name == q.bare(*([int(name.rsplit("_", 1)[1])] if q.per_wheel else []))
            )
    assert C.TRAJECTORY_COLUMNS[:7] == (
        "t_s",
        "X_m",
        "Y_m",
        "psi_rad",
        "vx_m_s",
        "vy_m_s",
        "omega_rad_s",
    )
    assert "M_1_Nm" in C.TRAJECTORY_COLUMNS and "adhesion_use_4" in C.TRAJECTORY_COLUMNS
    assert len(set(C.TRAJECTORY_COLUMNS)) == len(C.TRAJECTORY_COLUMNS)


def test_frame_and_summary_speak_the_same_names(traj):
    df = traj.to_dataframe()
    assert tuple(df.columns) == C.TRAJECTORY_COLUMNS
    s = traj.summary()
    # summary.json's final pose and twist are the last row under the same names
    for k, v in {**s["final_pose"], **s["final_twist"]}.items():
        assert df[k].iloc[-1] == v


def test_csv_reads_back_within_ten_digits(traj, tmp_path):
    """%.11g: every value within 5e-11 relative, flags exact, the same columns."""
    path = traj.to_csv(tmp_path / "t.csv")
    back = pd.read_csv(path)
    df = traj.to_dataframe()
    assert list(back.columns) == list(df.columns)
    for c in df.columns:
        a, b = df[c].to_numpy(), back[c].to_numpy()
        if c in C.FLAG_COLUMNS:
            assert np.array_equal(a, b)
        else:
            np.testing.assert_allclose(b, a, rtol=1e-10, atol=0)


def test_csv_formats_extremes_like_printf():
    cols = {"a_m": np.array([0.0, -0.0, 1e-300, 1.2345678901234e17, np.nan, np.inf]),
            "n": np.array([0, 1, 0, 1, 0, 1])}  # fmt: skip
    text = csv_bytes(cols).decode()
    assert text.splitlines() == ["a_m,n", "0,0", "-0,1", "1e-300,0", "1.2345678901e+17,1",
                                 "nan,0", "inf,1"]  # fmt: skip


def test_parquet_has_the_same_columns(traj, tmp_path):
    back = pd.read_parquet(traj.to_parquet(tmp_path / "t.parquet"))
    pd.testing.assert_frame_equal(back, traj.to_dataframe())


def _log(traj, names) -> str:
    df = pd.DataFrame({new: traj.to_dataframe()[old] for old, new in names.items()})
    return df.to_csv(index=False)


def test_drive_log_reader_takes_suffixed_and_bare_names(traj):
    wanted = [C.T, *C.TORQUES, *C.WHEEL_RATES, *C.TWIST]
    new = parse_log_csv_text(_log(traj, {c: c for c in wanted}), "new.csv")
    old = parse_log_csv_text(_log(traj, {c: C.BARE_NAME[c] for c in wanted}), "old.csv")
    np.testing.assert_array_equal(new.torques, old.torques)
    np.testing.assert_array_equal(new.wheel_rates, old.wheel_rates)
    np.testing.assert_array_equal(new.twist, old.twist)
    np.testing.assert_allclose(new.wheel_rates, traj.wheel_rates, rtol=1e-12)


def test_drive_log_with_one_quantity_under_both_names_is_refused(traj):
    names = {c: c for c in [C.T, *C.TORQUES, *C.WHEEL_RATES]}
    text = _log(traj, names).splitlines()
    text[0] += ",M_2"
    text[1:] = [r + ",0.1" for r in text[1:]]
    with pytest.raises(UserInputError, match="M_2_Nm and M_2"):
        parse_log_csv_text("\n".join(text), "mixed.csv")


def test_compiled_csv_writer_matches_printf():
    """The compiled %.11g writer against Python's printf on 200,000 values over the whole
    double range and on the table of a run: the same text but for values within ~1e-5 of
    a half unit of the 11th digit (one unit apart there), all within 5.1e-11 on reading."""
    from mecanum.tablefile import csv_rows, csv_rows_printf

    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            rng.standard_normal(100_000) * 10.0 ** rng.uniform(-300, 300, 100_000),
            rng.standard_normal(100_000) * 10.0 ** rng.integers(-6, 13, 100_000),
            [1.0, 10.0, 1e10, 1e11, 99999999999.5, 1e-4, 1e-5, 5e-324, 0.1, 2.5, 9.99999999995e-5],
        ]
    )
    cols = {"x": x, "k": np.arange(x.size) - 7}
    ours = csv_rows(cols).decode().splitlines()
    ref = csv_rows_printf(cols).decode().splitlines()
    differ = [i for i, (a, b) in enumerate(zip(ours, ref)) if a != b]
    assert len(ours) == len(ref) == x.size and len(differ) <= 20
    back = np.array([float(r.split(",")[0]) for r in ours])
    np.testing.assert_allclose(back, x, rtol=5.1e-11, atol=0)
    assert [int(r.split(",")[1]) for r in ours[:10]] == list(range(-7, 3))
