# SPDX-License-Identifier: MIT
"""The trace format: round trips, gzip, and one clear error per kind of bad file."""
import gzip
from pathlib import Path

import numpy as np
import pytest

from qimu import trace
from qimu.trace import Trace, TraceError

HEADER = (
    "# qimu-trace 1\n"
    "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth\n"
    "# earth_frame: ENU\n"
    "# rate_hz: 100\n"
    "# source: sim\n"
    "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n"
)
ROW0 = "0.000000,0.1,0.2,0.3,0.0,0.0,9.8,20.0,0.0,-40.0,1.0,0.0,0.0,0.0,1,1,1"
ROW1 = "0.010000,0.1,0.2,0.3,0.0,0.0,9.8,,,,0.0,1.0,0.0,0.0,1,0,0"
ROW2 = "0.020000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0"
FIRST_DATA_LINE = 7  # HEADER has 6 lines


def sample_trace(n=50, seed=3):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    mag = rng.normal(size=(n, 3)) * 30
    mag[1::2] = np.nan
    q[-5:] = np.nan
    truth = ~np.isnan(q[:, 0])
    return Trace(t=np.arange(n) * 0.01, gyr=rng.normal(size=(n, 3)), acc=rng.normal(size=(n, 3)),
                 mag=mag, quat=q, truth_valid=truth, evaluate=truth & (np.arange(n) > 3),
                 at_rest=np.arange(n) < 10,
                 meta={"earth_frame": "NED", "rate_hz": "100", "source": "sim", "seed": "3"})


def write_text(tmp_path, text, name="t.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_a_good_file(tmp_path):
    tr = trace.read(write_text(tmp_path, HEADER + ROW0 + "\n" + ROW1 + "\n" + ROW2 + "\n"))
    assert len(tr) == 3
    np.testing.assert_array_equal(tr.t, [0.0, 0.01, 0.02])
    np.testing.assert_array_equal(tr.gyr[1], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(tr.mag[0], [20.0, 0.0, -40.0])
    assert np.all(np.isnan(tr.mag[1:]))
    assert np.all(np.isnan(tr.quat[2]))
    assert tr.truth_valid.tolist() == [True, True, False]
    assert tr.evaluate.tolist() == [True, False, False]
    assert tr.at_rest.tolist() == [True, False, False]
    assert tr.meta == {"earth_frame": "ENU", "rate_hz": "100", "source": "sim"}
    assert tr.earth_frame == "ENU" and tr.rate_hz == 100.0 and tr.has_mag and tr.has_truth


@pytest.mark.parametrize("name", ["x.csv", "x.csv.gz"])
def test_round_trip_plain_and_gzip(tmp_path, name):
    tr = sample_trace()
    p = tmp_path / name
    trace.write(tr, p)
    if name.endswith(".gz"):
        assert p.read_bytes()[:2] == b"\x1f\x8b"
    back = trace.read(p)
    for col, dec in (("t", 6), ("gyr", 6), ("acc", 6), ("mag", 4), ("quat", 8)):
        np.testing.assert_allclose(getattr(back, col), getattr(tr, col), rtol=0,
                                   atol=0.5 * 10.0 ** -dec + 1e-15, equal_nan=True)
    for col in ("truth_valid", "evaluate", "at_rest"):
        np.testing.assert_array_equal(getattr(back, col), getattr(tr, col))
    assert back.meta == tr.meta


def test_gzip_is_detected_by_content_not_name(tmp_path):
    p = tmp_path / "compressed.csv"
    p.write_bytes(gzip.compress((HEADER + ROW0 + "\n").encode()))
    assert len(trace.read(p)) == 1


def test_gzip_output_is_deterministic(tmp_path):
    a, b = tmp_path / "a.csv.gz", tmp_path / "b.csv.gz"
    trace.write(sample_trace(), a)
    trace.write(sample_trace(), b)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes()[4:8] == b"\0\0\0\0"  # gzip mtime field


def test_writing_rereading_and_writing_again_gives_the_same_bytes(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    trace.write(sample_trace(), a)
    trace.write(trace.read(a), b)
    assert a.read_bytes() == b.read_bytes()


def test_negative_zero_is_written_as_zero():
    tr = sample_trace(n=3)
    tr.gyr[0] = [-0.0, -1e-9, 1e-9]
    line = trace.format_text(tr).splitlines()[-3]
    assert line.split(",")[1:4] == ["0.000000"] * 3


BAD_ROWS = [
    ("0.030000,0.1,0.2", "3 fields, expected 17"),
    (ROW2 + ",1", "18 fields, expected 17"),
    ("0.030000,nan,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "gx is 'nan': NaN/Inf not allowed"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,inf,,,,,,,,0,0,0", "az is 'inf': NaN/Inf not allowed"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,2,0", "flag eval is '2', expected 0 or 1"),
    ("0.030000,0.1,abc,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "gy is 'abc', not a number"),
    ("0.030000,0.1,1_0,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "gy is '1_0', not a number"),
    ("0.030000,0.1, 0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "gy is ' 0.2', not a number"),
    ("0.030000,,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "gyr is missing or not finite"),
    (",0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "t is missing or not finite"),
    ("0.015000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "time goes backwards"),
    ("0.020000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0", "time goes backwards or stands still"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,1.0,,,,,,,0,0,0", "mag is partly empty"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,,,,1.0,0,0,,0,0,0", "quat is partly empty"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,,,,1.0,0.1,0,0,1,0,0", "norm differs from 1"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,1,0,0", "truth = 1 but the quaternion is empty"),
    ("0.030000,0.1,0.2,0.3,0.0,0.0,9.8,,,,1,0,0,0,0,1,0", "eval = 1 needs truth = 1"),
]


@pytest.mark.parametrize("row,problem", BAD_ROWS)
def test_bad_row_names_its_line_and_problem(tmp_path, row, problem):
    p = write_text(tmp_path, HEADER + ROW0 + "\n" + ROW1 + "\n" + ROW2 + "\n" + row + "\n")
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == FIRST_DATA_LINE + 3
    assert problem in e.value.problem
    assert str(e.value).startswith(f"{p}:{FIRST_DATA_LINE + 3}: ")
    assert "\n" not in str(e.value)


BAD_HEADERS = [
    ("", 1, "empty file"),
    ("t,gx\n", 1, "not a qimu trace"),
    ("# qimu-trace 3\n", 1, "unknown format version '3'"),
    (HEADER.replace("rad/s", "deg/s"), 2, "line 2 must be"),
    (HEADER.replace("ENU", "XYZ"), 3, "earth_frame 'XYZ' is not one of"),
    (HEADER.replace("rate_hz: 100", "rate_hz: fast"), 4, "rate_hz 'fast' is not a positive"),
    (HEADER.replace("rate_hz: 100", "rate_hz: 0"), 4, "rate_hz '0' is not a positive"),
    (HEADER.replace("# source: sim\n", ""), 5, "lacks the required key 'source'"),
    (HEADER.replace("# source: sim\n", "# source: sim\n# source: sim\n"), 6, "given twice"),
    (HEADER.replace("# source: sim\n", "# source: sim\n# Bad Key: 1\n"), 6, "header line is not"),
    (HEADER.replace(",rest", ",at_rest"), 6, "expected the column line"),
]


@pytest.mark.parametrize("text,line,problem", BAD_HEADERS)
def test_bad_header_names_its_line_and_problem(tmp_path, text, line, problem):
    p = write_text(tmp_path, text + (ROW0 + "\n" if text.endswith("rest\n") else ""))
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert (e.value.line, problem in e.value.problem) == (line, True), str(e.value)


def test_header_without_rows_is_an_error(tmp_path):
    with pytest.raises(TraceError, match="no data rows"):
        trace.read(write_text(tmp_path, HEADER))


def test_truncated_file_is_an_error_not_a_shorter_trace(tmp_path):
    text = HEADER + ROW0 + "\n" + ROW1 + "\n"
    with pytest.raises(TraceError, match=r":8: the last line does not end"):
        trace.read(write_text(tmp_path, text[:-7]))
    gz = tmp_path / "cut.csv.gz"
    gz.write_bytes(gzip.compress(text.encode())[:-12])
    with pytest.raises(TraceError, match="cannot be decoded"):
        trace.read(gz)


def test_writer_refuses_an_invalid_trace(tmp_path):
    tr = sample_trace()
    tr.t[7] = tr.t[6]
    with pytest.raises(TraceError, match="row 7: time goes backwards or stands still"):
        trace.write(tr, tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()
    tr = sample_trace()
    del tr.meta["earth_frame"]
    with pytest.raises(TraceError, match="required key 'earth_frame'"):
        trace.write(tr, tmp_path / "x.csv")
    tr = sample_trace()
    tr.gyr = tr.gyr[:-1]
    with pytest.raises(TraceError, match="gyr has shape"):
        trace.write(tr, tmp_path / "x.csv")


def test_the_earliest_bad_line_is_reported_whatever_the_rule(tmp_path):
    syntax = "0.040000,0.1,abc,0.3,0.0,0.0,9.8,,,,,,,,0,0,0"
    partial_mag = "0.030000,0.1,0.2,0.3,0.0,0.0,9.8,1.0,,,,,,,0,0,0"
    backwards = "0.001000,0.1,0.2,0.3,0.0,0.0,9.8,,,,,,,,0,0,0"
    eval_no_truth = ROW2.replace(",0,0,0", ",0,1,0")
    for rows, line in (([ROW0, ROW1, partial_mag, syntax], 9),
                       ([ROW0, ROW1, ROW2, syntax, partial_mag], 10),
                       ([ROW0, ROW1, eval_no_truth, backwards], 9),
                       ([ROW1, backwards, eval_no_truth], 8)):
        p = write_text(tmp_path, HEADER + "\n".join(rows) + "\n")
        with pytest.raises(TraceError) as e:
            trace.read(p)
        assert e.value.line == line, str(e.value)


def bad_trace_cases():
    """tests/data/bad-traces/expected.txt: FILE LINE PROBLEM, shared with the C reader's test."""
    folder = Path(__file__).resolve().parents[1] / "data" / "bad-traces"
    for line in (folder / "expected.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, lineno, problem = line.split(" ", 2)
            yield folder / name, int(lineno), problem


@pytest.mark.parametrize("path,line,problem", list(bad_trace_cases()), ids=lambda v: str(v)[-24:])
def test_shared_bad_files(path, line, problem):
    with pytest.raises(TraceError) as e:
        trace.read(path)
    assert e.value.line == line and problem in e.value.problem, str(e.value)


def test_every_bad_file_is_listed():
    listed = {p.name for p, _, _ in bad_trace_cases()}
    folder = Path(__file__).resolve().parents[1] / "data" / "bad-traces"
    assert listed == {p.name for p in folder.glob("*.csv")}
