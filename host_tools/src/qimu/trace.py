# SPDX-License-Identifier: MIT
"""Read and write qimu traces (docs/trace-format.md), plain CSV or gzip compressed.

    tr = read("tests/data/slow-rotations.csv.gz")
    tr.t, tr.gyr, tr.acc, tr.mag, tr.quat, tr.truth_valid, tr.evaluate, tr.at_rest, tr.meta
    tr.estimate            # version 2: an estimator's output beside the truth, or None

Every problem in a file raises TraceError naming the file, the line and the problem; a file is
read whole or not at all. The reader streams: it keeps the rows read so far and one line, each
line read with a bounded length, so a huge or endless input fails early and small.
"""
import gzip
import math
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, NoReturn, Optional, cast

import numpy as np

from qimu.hints import PathLike

if TYPE_CHECKING:
    from qimu.imu_data import Recording

VERSION = 2  # the newest version; a file is written in the oldest version that holds it
VERSIONS = (1, 2)  # the versions this reader knows
SUFFIXES = (".csv", ".csv.gz")  # the names of trace files: plain, gzip compressed
MAGIC = "# qimu-trace"
UNITS = "t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth"
COLUMNS = ("t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz",
           "qw", "qx", "qy", "qz", "truth", "eval", "rest")
EARTH_FRAMES = ("ENU", "NED", "NWU")
SOURCES = ("sim", "recorded")
REQUIRED_KEYS = ("earth_frame", "rate_hz", "source")
# Version 2: the estimate columns after the v1 columns, all of them or none.
ESTIMATE_COLUMNS = ("est_qw", "est_qx", "est_qy", "est_qz", "est_flags",
                    "est_bias_x", "est_bias_y", "est_bias_z")
# Header keys of the estimate: estimate_earth_frame is required with the estimate columns.
ESTIMATE_KEYS = ("estimator", "estimate_earth_frame", "estimate_mode")
ESTIMATE_NORM_TOL = 1e-3  # |norm - 1| allowed for an estimate quaternion (float arithmetic)
MAX_LINE = 1024  # characters of a line, its newline not counted
QUAT_NORM_TOL = 1e-5  # |norm - 1| allowed for a truth quaternion [1]

# Decimals written per column group: the same values always give the same bytes.
DECIMALS = {"t": 6, "gyr": 6, "acc": 6, "mag": 4, "quat": 8}

_KEY_RE = re.compile(r"[a-z0-9_]+")
_NUM = r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_ROW_RE = re.compile(",".join([f"({_NUM})?"] * 14 + ["([01])"] * 3))
_EST_ROW_RE = re.compile(",".join([f"({_NUM})?"] * 14 + ["([01])"] * 3 + [f"({_NUM})?"] * 4
                                  + ["([0-9]+)?"] + [f"({_NUM})?"] * 3))
_NUM_RE = re.compile(_NUM)


class TraceError(ValueError):
    """A trace file (or Trace object) breaks the format: `FILE:LINE: problem`."""

    def __init__(self, path, line, problem):
        self.path, self.line, self.problem = str(path), line, problem
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


@dataclass
class Estimate:
    """The estimate columns of a version 2 trace: what an estimator gave for each row."""

    quat: np.ndarray        # (n, 4) w x y z, sensor -> meta["estimate_earth_frame"]
    flags: np.ndarray       # (n,) int64, the estimator's flags (qimu: QIMU_CF_FLAG_*); -1: none
    bias_rad_s: np.ndarray  # (n, 3) gyro bias estimate [rad/s], sensor frame; NaN rows: none


@dataclass
class Trace:
    """One recording. Arrays have n rows; NaN marks an absent magnetometer sample or truth."""

    t: np.ndarray                 # (n,) time [s], strictly increasing
    gyr: np.ndarray               # (n, 3) angular rate [rad/s], sensor frame
    acc: np.ndarray               # (n, 3) specific force [m/s^2], sensor frame
    mag: np.ndarray               # (n, 3) magnetic field [uT], sensor frame; NaN rows: no sample
    quat: np.ndarray              # (n, 4) truth w x y z, sensor -> earth; NaN rows: no truth
    truth_valid: np.ndarray       # (n,) bool
    evaluate: np.ndarray          # (n,) bool
    at_rest: np.ndarray           # (n,) bool
    meta: dict = field(default_factory=dict)  # header keys -> str values
    estimate: Optional[Estimate] = None  # version 2 estimate columns, when the file has them

    def __len__(self):
        return len(self.t)

    @property
    def earth_frame(self) -> str:
        return self.meta["earth_frame"]

    @property
    def rate_hz(self) -> float:
        return float(self.meta["rate_hz"])

    @property
    def has_mag(self) -> bool:
        return bool(np.any(~np.isnan(self.mag[:, 0])))

    @property
    def has_truth(self) -> bool:
        return bool(np.any(self.truth_valid))


def _opener(path):
    """Binary read handle; gzip is recognised by its magic bytes, not by the name."""
    raw = open(path, "rb")
    head = raw.peek(2)[:2] if hasattr(raw, "peek") else b""
    if head == b"\x1f\x8b":
        return gzip.GzipFile(fileobj=raw, mode="rb")
    return raw


def _check_header_value(path, line, key, value):
    if key == "earth_frame" and value not in EARTH_FRAMES:
        raise TraceError(path, line, f"earth_frame '{value}' is not one of {', '.join(EARTH_FRAMES)}")
    if key == "source" and value not in SOURCES:
        raise TraceError(path, line, f"source '{value}' is not one of {', '.join(SOURCES)}")
    if key == "rate_hz" or key.endswith("_hz") or key.endswith("_range_rad_s") \
            or key.endswith("_range_m_s2") or key.endswith("_range_ut"):
        if not _NUM_RE.fullmatch(value) or not float(value) > 0 or not math.isfinite(float(value)):
            raise TraceError(path, line, f"{key} '{value}' is not a positive number")


READ_LIMIT = 4 * MAX_LINE + 2  # bytes read for one line at most: UTF-8 takes up to 4 a character


class _LineReader:
    """The lines of a binary file, one at a time and without their newlines. Each is read with
    a bounded readline, so its length is checked while it is read: a file without newlines (or
    a gzip bomb, or /dev/zero) costs no more memory than one line.

    A line longer than MAX_LINE characters is an error at once. A last line without a newline
    (a cut-off file) is returned with `partial` set: the caller reports it after the problems
    of earlier rows, so that the earliest problem is the one reported."""

    def __init__(self, path, f):
        self.path = path
        self.f = f
        self.lineno = 0  # the number of the line last returned
        self.partial = False

    def next(self) -> Optional[str]:
        """The next line, or None at the end of the file."""
        if self.partial:
            return None
        try:
            data = self.f.readline(READ_LIMIT)
        except (OSError, EOFError, zlib.error) as e:
            raise TraceError(self.path, None, f"cannot be decoded: {e}") from None
        if not data:
            return None
        self.lineno += 1
        if data.endswith(b"\n"):
            data = data[:-1]
        elif len(data) == READ_LIMIT:
            if self.lineno == 1 and not data.startswith(MAGIC.encode()):
                raise TraceError(self.path, 1, _NOT_A_TRACE)
            raise TraceError(self.path, self.lineno, f"line longer than {MAX_LINE} characters")
        else:
            self.partial = True
        try:
            line = data.decode("utf-8")
        except UnicodeDecodeError as e:
            if self.lineno == 1:
                raise TraceError(self.path, 1, _NOT_A_TRACE) from None
            raise TraceError(self.path, self.lineno, f"cannot be decoded: byte "
                             f"0x{data[e.start]:02x} at column {e.start + 1} is not UTF-8 "
                             "text") from None
        if len(line) > MAX_LINE and not self.partial:
            raise TraceError(self.path, self.lineno, f"line longer than {MAX_LINE} characters")
        return line

    def header_line(self) -> Optional[str]:
        """The next line of the header (None at the end); a cut-off line is an error here."""
        line = self.next()
        if line is not None and self.partial:
            self.last_line_error(line)
        return line

    def last_line_error(self, line: str) -> NoReturn:
        """Raises the error of the partial last line."""
        if len(line) > MAX_LINE:
            raise TraceError(self.path, self.lineno, f"line longer than {MAX_LINE} characters")
        _check_text(self.path, self.lineno, line)
        raise TraceError(self.path, self.lineno, "the last line does not end with a newline "
                         "(truncated file?)")


_NOT_A_TRACE = f"not a qimu trace (line 1 must be '{MAGIC} N', N one of 1, 2)"


def _check_text(path, lineno, line):
    """Characters no line of a trace has: a NUL byte, a carriage return (a CR LF line end)."""
    if "\x00" in line:
        raise TraceError(path, lineno, f"NUL byte at column {line.index(chr(0)) + 1}: "
                         "the file is not text from here (damaged or cut off?)")
    if "\r" in line:
        where = "ends with CR LF" if line.endswith("\r") else \
            f"has a carriage return (CR) at column {line.index(chr(13)) + 1}"
        raise TraceError(path, lineno, f"the line {where}: trace lines end with LF only "
                         "(convert the file, e.g. with dos2unix)")


def _parse_header(path, lines):
    """Reads the header from a _LineReader; returns (meta, line number of the first row,
    whether the rows have the estimate columns)."""
    first = lines.header_line()
    if first is None:
        raise TraceError(path, 1, "empty file: not a qimu trace")
    if not first.startswith(MAGIC):
        raise TraceError(path, 1, _NOT_A_TRACE)
    _check_text(path, 1, first)
    version = first[len(MAGIC):].strip()
    if version not in [str(v) for v in VERSIONS]:
        raise TraceError(path, 1, f"unknown format version '{version}' (this reader knows "
                         f"{', '.join(map(str, VERSIONS))})")
    line = lines.header_line()
    if line is not None:
        _check_text(path, 2, line)
    if line != f"# units: {UNITS}":
        raise TraceError(path, 2, f"line 2 must be '# units: {UNITS}'")
    meta = {}
    line = lines.header_line()
    while line is not None and line.startswith("#"):
        n = lines.lineno
        _check_text(path, n, line)
        text = line[1:].strip()
        key, sep, value = text.partition(":")
        key, value = key.strip(), value.strip()
        if not sep or not _KEY_RE.fullmatch(key):
            raise TraceError(path, n, "header line is not '# key: value' with key [a-z0-9_]+")
        if key in meta:
            raise TraceError(path, n, f"header key '{key}' given twice")
        _check_header_value(path, n, key, value)
        meta[key] = value
        line = lines.header_line()
    at = lines.lineno + 1 if line is None else lines.lineno
    for key in REQUIRED_KEYS:
        if key not in meta:
            raise TraceError(path, at, f"header lacks the required key '{key}'")
    if line is not None:
        _check_text(path, at, line)
    with_estimate = version != "1" and line == ",".join(COLUMNS + ESTIMATE_COLUMNS)
    if line != ",".join(COLUMNS) and not with_estimate:
        also = f" (version 2: or with ',{','.join(ESTIMATE_COLUMNS)}')" if version != "1" else ""
        raise TraceError(path, at, f"expected the column line '{','.join(COLUMNS)}'{also}")
    if with_estimate:
        _check_estimate_keys(path, at, meta)
    return meta, at + 1, with_estimate


def _check_estimate_keys(path, line, meta):
    frame = meta.get("estimate_earth_frame")
    if frame is None:
        raise TraceError(path, line, "the estimate columns need the header key "
                         "'estimate_earth_frame'")
    if frame not in EARTH_FRAMES:
        raise TraceError(path, line, f"estimate_earth_frame '{frame}' is not one of "
                         f"{', '.join(EARTH_FRAMES)}")
    if meta.get("estimate_mode", "6d") not in ("6d", "9d"):
        raise TraceError(path, line, f"estimate_mode '{meta['estimate_mode']}' is not 6d or 9d")


def _diagnose_row(path: PathLike, lineno: int, line: str,
                  columns: "tuple[str, ...]" = COLUMNS) -> NoReturn:
    """The precise problem of a row that failed the row pattern."""
    _check_text(path, lineno, line)
    fields = line.split(",")
    if len(fields) != len(columns):
        raise TraceError(path, lineno, f"{len(fields)} fields, expected {len(columns)}")
    for name, value in zip(columns, fields):
        if name == "est_flags":
            if value and not value.isdigit():
                raise TraceError(path, lineno, f"est_flags is '{value}', not a non-negative "
                                 "integer")
        elif name in ("truth", "eval", "rest"):
            if value not in ("0", "1"):
                raise TraceError(path, lineno, f"flag {name} is '{value}', expected 0 or 1")
        elif value and not _NUM_RE.fullmatch(value):
            low = value.strip().lower().lstrip("+-")
            if low in ("nan", "inf", "infinity"):
                raise TraceError(path, lineno, f"{name} is '{value}': NaN/Inf not allowed "
                                 "(leave the field empty for no value)")
            raise TraceError(path, lineno, f"{name} is '{value}', not a number")
    raise TraceError(path, lineno, "malformed row")  # unreachable: the pattern and this agree


def _validate(path, tr, first_line):
    """Checks the rules of the format on arrays. The error reported is the one on the earliest
    row (rules in the order of docs/trace-format.md within a row), as a reader going row by row
    would find it. Row i is line first_line + i; for a Trace in memory (first_line None) the
    message says 'row i'."""
    n = len(tr.t)
    if n == 0:
        raise TraceError(path, first_line, "no data rows")
    shapes = {"t": (n,), "gyr": (n, 3), "acc": (n, 3), "mag": (n, 3), "quat": (n, 4),
              "truth_valid": (n,), "evaluate": (n,), "at_rest": (n,)}
    for name, shape in shapes.items():
        if np.shape(getattr(tr, name)) != shape:
            raise TraceError(path, None, f"{name} has shape {np.shape(getattr(tr, name))}, "
                             f"expected {shape}")
    rules = []  # (bad rows, message for row i)
    for name in ("t", "gyr", "acc"):
        bad = ~np.all(np.isfinite(getattr(tr, name).reshape(n, -1)), axis=1)
        rules.append((bad, lambda i, name=name: f"{name} is missing or not finite"))
    back = np.concatenate([[False], ~(np.diff(tr.t) > 0)])
    back &= np.isfinite(tr.t) & np.isfinite(np.concatenate([[0.0], tr.t[:-1]]))
    rules.append((back, lambda i: "time goes backwards or stands still: "
                  f"t = {tr.t[i]!r} after {tr.t[i - 1]!r}"))
    for name, width in (("mag", 3), ("quat", 4)):
        a = getattr(tr, name)
        nan = np.isnan(a)
        partial = np.any(nan, axis=1) & ~np.all(nan, axis=1)
        rules.append((partial, lambda i, name=name, width=width:
                      f"{name} is partly empty: give all {width} values or none"))
        rules.append((np.any(np.isinf(a), axis=1), lambda i, name=name: f"{name} is not finite"))
    has_q = np.all(np.isfinite(tr.quat), axis=1)
    norm = np.sqrt(np.sum(np.where(has_q[:, None], tr.quat, 0.0) ** 2, axis=1))
    rules.append((has_q & (np.abs(norm - 1.0) > QUAT_NORM_TOL), lambda i:
                  f"truth quaternion norm differs from 1 by more than {QUAT_NORM_TOL}"))
    rules.append((tr.truth_valid & ~has_q, lambda i: "truth = 1 but the quaternion is empty"))
    rules.append((tr.evaluate & ~tr.truth_valid, lambda i: "eval = 1 needs truth = 1"))
    if tr.estimate is not None:
        rules += _estimate_rules(path, tr.estimate, n)
    first = None
    for bad, message in rules:
        if np.any(bad):
            i = int(np.argmax(bad))
            if first is None or i < first[0]:
                first = (i, message)
    if first is not None:
        i, message = first
        if first_line is None:
            raise TraceError(path, None, f"row {i}: {message(i)}")
        raise TraceError(path, first_line + i, message(i))


def _estimate_rules(path, est, n):
    """The rules of the estimate columns, as (bad rows, message) like _validate's."""
    for name, shape in (("quat", (n, 4)), ("flags", (n,)), ("bias_rad_s", (n, 3))):
        if np.shape(getattr(est, name)) != shape:
            raise TraceError(path, None, f"estimate.{name} has shape "
                             f"{np.shape(getattr(est, name))}, expected {shape}")
    q = np.asarray(est.quat, dtype=float)
    finite = np.all(np.isfinite(q), axis=1)
    norm = np.sqrt(np.sum(np.where(finite[:, None], q, 0.0) ** 2, axis=1))
    b = np.asarray(est.bias_rad_s, dtype=float)
    nan_b = np.isnan(b)
    return [
        (~finite, lambda i: "the estimate quaternion is missing or not finite"),
        (finite & (np.abs(norm - 1.0) > ESTIMATE_NORM_TOL), lambda i:
         f"estimate quaternion norm differs from 1 by more than {ESTIMATE_NORM_TOL}"),
        (np.asarray(est.flags) < -1, lambda i: "est_flags is negative"),
        (np.any(nan_b, axis=1) & ~np.all(nan_b, axis=1), lambda i:
         "est_bias is partly empty: give all 3 values or none"),
        (np.any(np.isinf(b), axis=1), lambda i: "est_bias is not finite"),
    ]


CHUNK_ROWS = 4096  # rows parsed into one block of the arrays


def read(path: PathLike) -> Trace:
    """Reads a trace file (plain or gzip CSV). Raises TraceError on any problem, OSError when
    the file cannot be opened. Reads as it goes: memory is the arrays of the rows read so far
    and one line."""
    path = Path(path)
    with _opener(path) as f:
        lines = _LineReader(path, f)
        meta, first, with_est = _parse_header(path, lines)
        width = 14 + (len(ESTIMATE_COLUMNS) if with_est else 0)  # numbers per row
        columns = COLUMNS + ESTIMATE_COLUMNS if with_est else COLUMNS
        blocks: "list[tuple[np.ndarray, np.ndarray]]" = []  # (num, flags) of full blocks
        num = np.empty((CHUNK_ROWS, width))
        flags = np.empty((CHUNK_ROWS, 3), dtype=bool)
        k = 0  # rows in the current block

        def so_far() -> Trace:
            return _rows(np.concatenate([b[0] for b in blocks] + [num[:k]]),
                         np.concatenate([b[1] for b in blocks] + [flags[:k]]), meta)

        def all_rows() -> Trace:
            all_num = np.concatenate([b[0] for b in blocks] + [num[:k]])
            all_flags = np.concatenate([b[1] for b in blocks] + [flags[:k]])
            blocks.clear()  # the blocks go before the columns are copied out of all_num
            return _rows(all_num, all_flags, meta)

        match = (_EST_ROW_RE if with_est else _ROW_RE).fullmatch
        nan = math.nan
        while True:
            line = lines.next()
            if line is None:
                break
            m = None if lines.partial else match(line)
            if m is None:
                if blocks or k:  # a problem on an earlier row comes first
                    _validate(path, so_far(), first)
                if lines.partial:
                    lines.last_line_error(line)
                _diagnose_row(path, lines.lineno, line, columns)
            g = m.groups()
            num[k] = [float(x) if x is not None else nan for x in g[:14] + g[17:]]
            flags[k] = [x == "1" for x in g[14:17]]
            k += 1
            if k == CHUNK_ROWS:
                blocks.append((num, flags))
                num = np.empty((CHUNK_ROWS, width))
                flags = np.empty((CHUNK_ROWS, 3), dtype=bool)
                k = 0
        tr = all_rows()
    _validate(path, tr, first)
    return tr


def _rows(num, flags, meta):
    est = None
    if num.shape[1] > 14:
        fl = num[:, 18]
        est = Estimate(quat=num[:, 14:18].copy(),
                       flags=np.where(np.isnan(fl), -1, np.nan_to_num(fl)).astype(np.int64),
                       bias_rad_s=num[:, 19:22].copy())
    return Trace(t=num[:, 0].copy(), gyr=num[:, 1:4].copy(), acc=num[:, 4:7].copy(),
                 mag=num[:, 7:10].copy(), quat=num[:, 10:14].copy(),
                 truth_valid=flags[:, 0].copy(), evaluate=flags[:, 1].copy(),
                 at_rest=flags[:, 2].copy(), meta=meta, estimate=est)


def _column_text(values, decimals):
    """Fixed-decimal text of a float column, '' for NaN; -0 is written as 0."""
    fmt = f"%.{decimals}f"
    out = np.char.mod(fmt, values).astype(object)
    out[np.isnan(values)] = ""
    zero = "-" + "0." + "0" * decimals
    out[out == zero] = zero[1:]
    return out


def _significant_text(values):
    """Text of a float column with 9 significant digits (%.9g: a float32 value written and read
    back is the same float), '' for NaN; -0 is written as 0."""
    out = np.char.mod("%.9g", values).astype(object)
    out[np.isnan(values)] = ""
    out[out == "-0"] = "0"
    return out


def format_text(tr: Trace, name: str = "<trace>") -> str:
    """The file content of a trace, as a str (validated first)."""
    for key in REQUIRED_KEYS:
        if key not in tr.meta:
            raise TraceError(name, None, f"meta lacks the required key '{key}'")
    if tr.estimate is not None:
        _check_estimate_keys(name, None, {k: str(v) for k, v in tr.meta.items()})
    for key, value in tr.meta.items():
        value = str(value)
        if not _KEY_RE.fullmatch(key) or "\n" in value or value != value.strip():
            raise TraceError(name, None, f"meta key '{key}' or its value cannot be written")
        _check_header_value(name, None, key, value)
    tr = Trace(t=np.asarray(tr.t, float), gyr=np.asarray(tr.gyr, float),
               acc=np.asarray(tr.acc, float), mag=np.asarray(tr.mag, float),
               quat=np.asarray(tr.quat, float), truth_valid=np.asarray(tr.truth_valid, bool),
               evaluate=np.asarray(tr.evaluate, bool), at_rest=np.asarray(tr.at_rest, bool),
               meta={k: str(v) for k, v in tr.meta.items()}, estimate=tr.estimate)
    _validate(name, tr, None)
    cols = [_column_text(tr.t, DECIMALS["t"])]
    for name_, width in (("gyr", 3), ("acc", 3), ("mag", 3), ("quat", 4)):
        a = getattr(tr, name_)
        cols += [_column_text(a[:, k], DECIMALS[name_]) for k in range(width)]
    for flag in (tr.truth_valid, tr.evaluate, tr.at_rest):
        cols.append(np.where(flag, "1", "0").astype(object))
    columns: "tuple[str, ...]" = COLUMNS
    if tr.estimate is not None:
        est = tr.estimate
        q = np.asarray(est.quat, dtype=float)
        b = np.asarray(est.bias_rad_s, dtype=float)
        fl = np.asarray(est.flags, dtype=np.int64)
        cols += [_significant_text(q[:, k]) for k in range(4)]
        cols.append(np.where(fl < 0, "", fl.astype(str)).astype(object))
        cols += [_significant_text(b[:, k]) for k in range(3)]
        columns = COLUMNS + ESTIMATE_COLUMNS
    version = 2 if tr.estimate is not None else 1
    head = [f"{MAGIC} {version}", f"# units: {UNITS}"]
    head += [f"# {k}: {v}" for k, v in tr.meta.items()]
    head.append(",".join(columns))
    body = [",".join(r) for r in zip(*cols)]
    return "\n".join(head + body) + "\n"


def write(tr: Trace, path: PathLike) -> None:
    """Validates and writes a trace; a name ending in .gz is gzip compressed (deterministic:
    mtime 0, no file name stored)."""
    path = Path(path)
    data = format_text(tr, str(path)).encode("utf-8")
    if path.suffix == ".gz":
        with open(path, "wb") as raw, \
                gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=9, mtime=0) as f:
            f.write(data)
    else:
        path.write_bytes(data)


# ---------------------------------------------------------------------------------------------
# A Recording (qimu.imu_data) as a trace: the one writer of the format is format_text / write.
# ---------------------------------------------------------------------------------------------
def from_recording(rec: "Recording", meta: Optional[Mapping[str, str]] = None) -> Trace:
    """The Trace of a Recording (truth in ENU): header keys earth_frame ENU, the rate and
    source recorded, then those of meta."""
    n = len(rec)
    nan3 = np.full((n, 3), np.nan)
    quat = rec.quat if rec.quat is not None else np.full((n, 4), np.nan)
    valid = rec.truth_valid
    evaluate = rec.eval_mask
    at_rest = rec.at_rest if rec.at_rest is not None else np.zeros(n, dtype=bool)
    m = {"earth_frame": "ENU", "rate_hz": repr(float(cast(float, rec.rate_hz))),
         "source": "recorded"}
    m.update(meta or {})
    return Trace(
        t=rec.t, gyr=rec.gyr, acc=rec.acc, mag=rec.mag if rec.mag is not None else nan3,
        quat=np.where(valid[:, None], quat, np.nan), truth_valid=valid, evaluate=evaluate,
        at_rest=at_rest, meta=m,
    )


def write_recording(rec: "Recording", path: PathLike,
                    meta: Optional[Mapping[str, str]] = None) -> None:
    """Writes a Recording as a trace file (from_recording, then write)."""
    write(from_recording(rec, meta), path)
