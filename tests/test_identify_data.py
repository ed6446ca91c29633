"""Loading and validating identification trials: every bad-data class has its message."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from mecanum.errors import UserInputError
from mecanum.identify import identify, load_trials, parse_csv_text, parse_toml_text

HEADER = "surface,method,direction,trial,angle_deg,force_N,load_N"


def _csv(*rows: str, header: str = HEADER) -> str:
    return "\n".join([header, *rows]) + "\n"


def _msg(text: str, file: str = "data.csv") -> str:
    with pytest.raises(UserInputError) as ei:
        parse_csv_text(text, file)
    return str(ei.value)


def test_good_csv_and_toml_agree(tmp_path):
    csv_text = _csv(
        "wood,tilt,longitudinal,1,8.0,,",
        "wood,tilt,longitudinal,2,8.5,,",
        "wood,tensile,lateral,1,,2.9,16.17",
    )
    toml_text = """
[resolution]
angle_deg = 0.5
[[trial]]
surface = "wood"
method = "tilt"
direction = "longitudinal"
trial = 1
angle_deg = 8.0
[[trial]]
surface = "wood"
method = "tilt"
direction = "longitudinal"
trial = 2
angle_deg = 8.5
[[trial]]
surface = "wood"
method = "tensile"
direction = "lateral"
trial = 1
force_N = 2.9
load_N = 16.17
"""
    (tmp_path / "t.csv").write_text(csv_text)
    (tmp_path / "t.toml").write_text(toml_text)
    a = load_trials(tmp_path / "t.csv")
    b = load_trials(tmp_path / "t.toml")
    cols = ["surface", "method", "direction", "trial", "angle_deg", "force_N", "load_N"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert list(a["source_line"]) == [2, 3, 4]
    assert a["angle_resolution_deg"].iloc[0] == 0.5  # paper 2.1.2
    assert a["force_resolution_N"].iloc[0] == 0.1  # paper 2.2.2


def test_comments_and_blank_lines_are_not_rows_and_line_numbers_follow_the_file():
    text = "# provenance line\n" + HEADER + "\n\nwood,tilt,longitudinal,1,abc,,\n"
    msg = _msg(text)
    assert msg.startswith("data.csv:4: column angle_deg = 'abc' is not allowed")


@pytest.mark.parametrize(
    "row, expected",
    [
        # non-numeric
        (
            "wood,tensile,longitudinal,1,,abc,16.17",
            "data.csv:2: column force_N = 'abc' is not allowed; expected a number > 0",
        ),
        # NaN
        ("wood,tensile,longitudinal,1,,nan,16.17", "data.csv:2: column force_N = 'nan'"),
        # negative and zero where impossible
        ("wood,tensile,longitudinal,1,,-2,16.17", "column force_N = '-2' is not allowed"),
        ("wood,tensile,longitudinal,1,,2.0,0", "column load_N = '0' is not allowed"),
        # angle >= 90 deg
        ("wood,tilt,longitudinal,1,90,,", "column angle_deg = '90' is not allowed; expected a"),
        ("wood,tilt,longitudinal,1,0,,", "column angle_deg = '0' is not allowed"),
        # unknown method / direction
        ("wood,slide,longitudinal,1,10,,", "column method = 'slide' is not allowed; expected"),
        ("wood,tilt,sideways,1,10,,", "column direction = 'sideways' is not allowed"),
        ("wood,tilt,,1,10,,", "column direction = '' is not allowed"),
        ("wood,breakaway,lateral,1,,5,64.68", "expected empty (no direction applies"),
        # a required value missing, a value the method does not use
        ("wood,tensile,longitudinal,1,,2.0,", "column load_N = '' is not allowed"),
        (
            "wood,tilt,longitudinal,1,10,2.0,",
            "column force_N = '2.0' is not allowed; expected empty",
        ),
        # bad trial number, bad surface name, wrong field count
        ("wood,tilt,longitudinal,0,10,,", "column trial = '0' is not allowed"),
        ("wood floor,tilt,longitudinal,1,10,,", "column surface = 'wood floor'"),
        ("wood,tilt,longitudinal,1,10,", "number of fields = 6 is not allowed; expected 7"),
    ],
)
def test_bad_values_name_file_line_column(row, expected):
    msg = _msg(_csv(row))
    assert expected in msg
    assert msg.startswith("data.csv:2: ")


def test_missing_required_column():
    msg = _msg(
        _csv("wood,tensile,longitudinal,1,2.0", header="surface,method,direction,trial,force_N")
    )
    assert msg == (
        "data.csv:2: column load_N = '' is not allowed; expected a number > 0 "
        "(required for tensile)"
    )
    msg = _msg("method,direction\ntilt,lateral\n")
    assert "column surface = '(missing)'" in msg and msg.startswith("data.csv:1: ")


def test_unknown_column_and_duplicate_trial():
    assert "column force_n = 'force_n' is not allowed" in _msg(
        "surface,method,direction,force_n\nwood,tilt,lateral,1\n"
    )
    msg = _msg(_csv("wood,tilt,lateral,1,10,,", "wood,tilt,lateral,1,11,,"))
    assert msg.startswith("data.csv:3: column trial = 1 is not allowed")


def test_coastdown_geometry_checks():
    h = "surface,method,height_m,slope_angle_deg,slope_distance_m,flat_distance_m,time_s"
    good = "wood,coastdown,0.1736,10,1.0,0.7,2.8"
    parse_csv_text(_csv(good, header=h), "c.csv")
    msg = _msg(_csv("wood,coastdown,1.2,10,1.0,0.7,2.8", header=h), "c.csv")
    assert "column height_m = '1.2' is not allowed; expected less than slope_distance_m" in msg
    msg = _msg(_csv("wood,coastdown,0.1736,20,1.0,0.7,2.8", header=h), "c.csv")
    assert "column slope_angle_deg = '20' is not allowed; expected within 3 deg" in msg
    msg = _msg(_csv("wood,coastdown,0.1736,10,1.0,0.7,", header=h), "c.csv")
    assert "column time_s = '' is not allowed" in msg


def test_toml_errors_name_the_trial():
    text = '[[trial]]\nsurface = "wood"\nmethod = "tilt"\ndirection = "lateral"\nangle_deg = "x"\n'
    with pytest.raises(UserInputError) as ei:
        parse_toml_text(text, "d.toml")
    assert str(ei.value).startswith("d.toml: trial[0]: column angle_deg = 'x' is not allowed")
    with pytest.raises(UserInputError, match="resolution.angle"):
        parse_toml_text('[resolution]\nangle = 1\n[[trial]]\nsurface="w"\n', "d.toml")


def test_resolution_override_column_is_used():
    text = _csv(
        "wood,tilt,lateral,1,10,,,2",
        "wood,tilt,lateral,2,10,,,2",
        header=HEADER + ",angle_resolution_deg",
    )
    df = parse_csv_text(text)
    (e,) = identify(df)
    # all readings equal: no spread; the whole uncertainty is the (2 deg) resolution
    assert e.std_error_stat == 0.0
    expected = (1 / math.cos(math.radians(10)) ** 2) * math.radians(2.0) / math.sqrt(12)
    assert e.std_error == pytest.approx(expected, rel=1e-6)


def test_fewer_than_two_trials_is_an_error_only_when_a_ci_is_required():
    df = parse_csv_text(_csv("wood,tensile,longitudinal,1,,2.28,16.17"), "t3.csv")
    (e,) = identify(df)
    assert e.n == 1 and not e.has_ci and e.note.startswith("n=1")
    assert e.estimate == pytest.approx(2.28 / 16.17)
    with pytest.raises(UserInputError) as ei:
        identify(df, require_ci=True)
    assert str(ei.value) == (
        "t3.csv:2: number of wood/tensile/longitudinal trials = 1 is not allowed; expected at "
        "least 2 for a 95 % CI (required by --require-ci)"
    )


def test_missing_file_and_bad_suffix(tmp_path):
    with pytest.raises(UserInputError, match="an existing"):
        load_trials(tmp_path / "nope.csv")
    (tmp_path / "x.txt").write_text("a")
    with pytest.raises(UserInputError, match=r"\.csv or \.toml"):
        load_trials(tmp_path / "x.txt")


def test_a_single_coastdown_trial_cannot_give_two_coefficients():
    h = "surface,method,height_m,slope_angle_deg,slope_distance_m,flat_distance_m,time_s"
    df = parse_csv_text(_csv("wood,coastdown,0.1736,10,1.0,0.7,2.8", header=h), "c.csv")
    with pytest.raises(UserInputError) as ei:
        identify(df)
    assert str(ei.value) == (
        "c.csv:2: coastdown trials = 1 is not allowed; expected at least 2 for surface wood "
        "(two unknowns, F0 and K)"
    )
