# SPDX-License-Identifier: MIT
"""Read and write qimu traces (docs/trace-format.md), plain CSV or gzip compressed.

    tr = read("tests/data/slow-rotations.csv.gz")
    tr.t, tr.gyr, tr.acc, tr.mag, tr.quat, tr.truth_valid, tr.evaluate, tr.at_rest, tr.meta

Every problem in a file raises TraceError naming the file, the line and the problem; a file is
read whole or not at all.
"""
import gzip
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

VERSION = 1
SUFFIXES = (".csv", ".csv.gz")  # the names of trace files: plain, gzip compressed
MAGIC = "# qimu-trace"
UNITS = "t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth"
COLUMNS = ("t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz",
           "qw", "qx", "qy", "qz", "truth", "eval", "rest")
EARTH_FRAMES = ("ENU", "NED", "NWU")
SOURCES = ("sim", "recorded")
REQUIRED_KEYS = ("earth_frame", "rate_hz", "source")
MAX_LINE = 1024  # characters of a line, its newline not counted
QUAT_NORM_TOL = 1e-5  # |norm - 1| allowed for a truth quaternion [1]

# Decimals written per column group: the same values always give the same bytes.
DECIMALS = {"t": 6, "gyr": 6, "acc": 6, "mag": 4, "quat": 8}

_KEY_RE = re.compile(r"[a-z0-9_]+")
_NUM = r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_ROW_RE = re.compile(",".join([f"({_NUM})?"] * 14 + ["([01])"] * 3))
_NUM_RE = re.compile(_NUM)


class TraceError(ValueError):
    """A trace file (or Trace object) breaks the format: `FILE:LINE: problem`."""

    def __init__(self, path, line, problem):
        self.path, self.line, self.problem = str(path), line, problem
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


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

    def __len__(self):
        return len(self.t)

    @property
    def earth_frame(self):
        return self.meta["earth_frame"]

    @property
    def rate_hz(self):
        return float(self.meta["rate_hz"])

    @property
    def has_mag(self):
        return bool(np.any(~np.isnan(self.mag[:, 0])))

    @property
    def has_truth(self):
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


class _Lines(list):
    """The lines of a file without their newlines. A last line without a newline (a cut-off
    file) is an error when it is reached, so that the earliest problem is the one reported."""

    def __init__(self, path, text):
        super().__init__(text.split("\n"))
        self.path = path
        self.partial = text != "" and not text.endswith("\n")
        if not self.partial:
            self.pop()

    def __getitem__(self, i):
        if self.partial and isinstance(i, int) and i == len(self) - 1:
            if len(super().__getitem__(i)) <= MAX_LINE:
                raise TraceError(self.path, i + 1, "the last line does not end with a newline "
                                 "(truncated file?)")
        line = super().__getitem__(i)
        if isinstance(i, int) and len(line) > MAX_LINE:
            raise TraceError(self.path, i + 1, f"line longer than {MAX_LINE} characters")
        return line

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def _parse_header(path, lines):
    """Returns (meta, index of the first data line)."""
    if not lines:
        raise TraceError(path, 1, "empty file: not a qimu trace")
    first = lines[0]
    if not first.startswith(MAGIC):
        raise TraceError(path, 1, f"not a qimu trace (line 1 must be '{MAGIC} {VERSION}')")
    version = first[len(MAGIC):].strip()
    if version != str(VERSION):
        raise TraceError(path, 1, f"unknown format version '{version}' (this reader knows {VERSION})")
    if len(lines) < 2 or lines[1] != f"# units: {UNITS}":
        raise TraceError(path, 2, f"line 2 must be '# units: {UNITS}'")
    meta = {}
    i = 2
    while i < len(lines) and lines[i].startswith("#"):
        text = lines[i][1:].strip()
        key, sep, value = text.partition(":")
        key, value = key.strip(), value.strip()
        if not sep or not _KEY_RE.fullmatch(key):
            raise TraceError(path, i + 1, "header line is not '# key: value' with key [a-z0-9_]+")
        if key in meta:
            raise TraceError(path, i + 1, f"header key '{key}' given twice")
        _check_header_value(path, i + 1, key, value)
        meta[key] = value
        i += 1
    for key in REQUIRED_KEYS:
        if key not in meta:
            raise TraceError(path, i + 1, f"header lacks the required key '{key}'")
    if i >= len(lines) or lines[i] != ",".join(COLUMNS):
        raise TraceError(path, i + 1, f"expected the column line '{','.join(COLUMNS)}'")
    return meta, i + 1


def _diagnose_row(path, lineno, line):
    """The precise problem of a row that failed the row pattern."""
    fields = line.split(",")
    if len(fields) != len(COLUMNS):
        raise TraceError(path, lineno, f"{len(fields)} fields, expected {len(COLUMNS)}")
    for name, value in zip(COLUMNS, fields):
        if name in ("truth", "eval", "rest"):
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


def read(path):
    """Reads a trace file (plain or gzip CSV). Raises TraceError on any problem, OSError when
    the file cannot be opened."""
    path = Path(path)
    with _opener(path) as f:
        try:
            text = io.TextIOWrapper(f, encoding="utf-8", newline="").read()
        except (OSError, EOFError, UnicodeDecodeError) as e:
            raise TraceError(path, None, f"cannot be decoded: {e}") from None
    lines = _Lines(path, text)
    meta, first = _parse_header(path, lines)
    n = len(lines) - first
    num = np.empty((n, 14))
    flags = np.empty((n, 3), dtype=bool)
    match = _ROW_RE.fullmatch
    nan = math.nan
    for i in range(n):
        if lines.partial and first + i == len(lines) - 1 and i > 0:
            _validate(path, _rows(num[:i], flags[:i], meta), first + 1)  # earlier rows first
        line = lines[first + i]
        m = match(line)
        if m is None:
            if i > 0:  # a problem on an earlier row comes first
                _validate(path, _rows(num[:i], flags[:i], meta), first + 1)
            _diagnose_row(path, first + i + 1, line)
        g = m.groups()
        num[i] = [float(x) if x is not None else nan for x in g[:14]]
        flags[i] = [x == "1" for x in g[14:]]
    tr = _rows(num, flags, meta)
    _validate(path, tr, first + 1)
    return tr


def _rows(num, flags, meta):
    return Trace(t=num[:, 0].copy(), gyr=num[:, 1:4].copy(), acc=num[:, 4:7].copy(),
                 mag=num[:, 7:10].copy(), quat=num[:, 10:14].copy(),
                 truth_valid=flags[:, 0].copy(), evaluate=flags[:, 1].copy(),
                 at_rest=flags[:, 2].copy(), meta=meta)


def _column_text(values, decimals):
    """Fixed-decimal text of a float column, '' for NaN; -0 is written as 0."""
    fmt = f"%.{decimals}f"
    out = np.char.mod(fmt, values).astype(object)
    out[np.isnan(values)] = ""
    zero = "-" + "0." + "0" * decimals
    out[out == zero] = zero[1:]
    return out


def format_text(tr, name="<trace>"):
    """The file content of a trace, as a str (validated first)."""
    for key in REQUIRED_KEYS:
        if key not in tr.meta:
            raise TraceError(name, None, f"meta lacks the required key '{key}'")
    for key, value in tr.meta.items():
        value = str(value)
        if not _KEY_RE.fullmatch(key) or "\n" in value or value != value.strip():
            raise TraceError(name, None, f"meta key '{key}' or its value cannot be written")
        _check_header_value(name, None, key, value)
    tr = Trace(t=np.asarray(tr.t, float), gyr=np.asarray(tr.gyr, float),
               acc=np.asarray(tr.acc, float), mag=np.asarray(tr.mag, float),
               quat=np.asarray(tr.quat, float), truth_valid=np.asarray(tr.truth_valid, bool),
               evaluate=np.asarray(tr.evaluate, bool), at_rest=np.asarray(tr.at_rest, bool),
               meta={k: str(v) for k, v in tr.meta.items()})
    _validate(name, tr, None)
    cols = [_column_text(tr.t, DECIMALS["t"])]
    for name_, width in (("gyr", 3), ("acc", 3), ("mag", 3), ("quat", 4)):
        a = getattr(tr, name_)
        cols += [_column_text(a[:, k], DECIMALS[name_]) for k in range(width)]
    for flag in (tr.truth_valid, tr.evaluate, tr.at_rest):
        cols.append(np.where(flag, "1", "0").astype(object))
    head = [f"{MAGIC} {VERSION}", f"# units: {UNITS}"]
    head += [f"# {k}: {v}" for k, v in tr.meta.items()]
    head.append(",".join(COLUMNS))
    body = [",".join(r) for r in zip(*cols)]
    return "\n".join(head + body) + "\n"


def write(tr, path):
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
