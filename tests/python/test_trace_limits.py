# SPDX-License-Identifier: MIT
"""The trace reader on inputs that are huge, endless or not quite text: a clear error, early,
in bounded memory (checked in a child process with a capped address space)."""
import gzip
import os
import subprocess
import sys
import zlib

import numpy as np
import pytest

from qimu import trace
from qimu.trace import TraceError

# The child reads one file with its address space capped at what it had plus AS_HEADROOM, and
# reports the error and how much its peak resident memory grew while reading.
CHILD = r"""
import resource, sys
from qimu import trace
def vm_kb():
    for line in open("/proc/self/status"):
        if line.startswith("VmSize:"):
            return int(line.split()[1])
limit = (vm_kb() + int(sys.argv[2])) * 1024
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    trace.read(sys.argv[1])
    print("read without an error")
except trace.TraceError as e:
    print(e)
except MemoryError:
    print("MemoryError")
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before)
"""
AS_HEADROOM_KB = 256 * 1024  # the old reader needed 4.2 GB for a 2 GB file
RSS_GROWTH_MAX_KB = 32 * 1024


def read_in_child(path):
    r = subprocess.run([sys.executable, "-c", CHILD, str(path), str(AS_HEADROOM_KB)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    message, growth_kb = r.stdout.strip().rsplit("\n", 1)
    return message, int(growth_kb)


def header_text():
    n = 3
    tr = trace.Trace(t=np.arange(n) * 0.01, gyr=np.zeros((n, 3)), acc=np.tile([0, 0, 9.8], (n, 1)),
                     mag=np.full((n, 3), np.nan), quat=np.tile([1.0, 0, 0, 0], (n, 1)),
                     truth_valid=np.ones(n, bool), evaluate=np.ones(n, bool),
                     at_rest=np.zeros(n, bool),
                     meta={"earth_frame": "ENU", "rate_hz": "100", "source": "sim"})
    text = trace.format_text(tr)
    head, rows = text.split(",".join(trace.COLUMNS) + "\n")
    return head + ",".join(trace.COLUMNS) + "\n", rows.splitlines()


def test_gzip_bomb_with_one_endless_line(tmp_path):
    """A valid header, then 256 MB of digits without a newline in 260 kB of gzip."""
    head, _ = header_text()
    path = tmp_path / "bomb.csv.gz"
    comp = zlib.compressobj(9, zlib.DEFLATED, 31)  # 31: gzip container
    block = b"1" * (1 << 20)
    with open(path, "wb") as f:
        f.write(comp.compress(head.encode()))
        for _ in range(256):
            f.write(comp.compress(block))
        f.write(comp.flush())
    assert path.stat().st_size < 1 << 20
    message, growth = read_in_child(path)
    line = head.count("\n") + 1
    assert message == f"{path}:{line}: line longer than {trace.MAX_LINE} characters"
    assert growth < RSS_GROWTH_MAX_KB


def test_sparse_file_of_zeros_after_the_header(tmp_path):
    """2 GB: the header, then a hole (zeros) to the end."""
    head, rows = header_text()
    path = tmp_path / "sparse.csv"
    with open(path, "wb") as f:
        f.write((head + rows[0] + "\n").encode())
        f.truncate(2 << 30)
    message, growth = read_in_child(path)
    assert message == f"{path}:{head.count(chr(10)) + 2}: line longer than {trace.MAX_LINE} " \
                      "characters"
    assert growth < RSS_GROWTH_MAX_KB


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_dev_zero_is_not_a_trace():
    message, growth = read_in_child("/dev/zero")
    assert message.startswith("/dev/zero:1: not a qimu trace")
    assert growth < RSS_GROWTH_MAX_KB


def test_a_long_line_that_ends_is_still_too_long(tmp_path):
    head, rows = header_text()
    long_row = rows[1].replace("0.010000,", "0.01" + "0" * 1100 + ",", 1)
    p = tmp_path / "long.csv"
    p.write_text(head + rows[0] + "\n" + long_row + "\n")
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert (e.value.line, e.value.problem) == (head.count("\n") + 2,
                                               f"line longer than {trace.MAX_LINE} characters")


def test_many_rows_are_read_across_blocks(tmp_path):
    n = trace.CHUNK_ROWS * 2 + 17
    tr = trace.Trace(t=np.arange(n) * 0.01, gyr=np.random.default_rng(1).normal(size=(n, 3)),
                     acc=np.tile([0, 0, 9.8], (n, 1)), mag=np.full((n, 3), np.nan),
                     quat=np.full((n, 4), np.nan), truth_valid=np.zeros(n, bool),
                     evaluate=np.zeros(n, bool), at_rest=np.arange(n) % 3 == 0,
                     meta={"earth_frame": "ENU", "rate_hz": "100", "source": "recorded"})
    trace.write(tr, tmp_path / "many.csv.gz")
    back = trace.read(tmp_path / "many.csv.gz")
    assert len(back) == n
    assert np.allclose(back.gyr, tr.gyr, atol=1e-6) and (back.at_rest == tr.at_rest).all()
    # A bad row in the last block comes after a problem in the first block.
    lines = trace.format_text(tr).splitlines()
    first_row = lines.index(",".join(trace.COLUMNS)) + 1
    lines[first_row + 5] = lines[first_row + 5].replace(",,,,,,,", ",1,,,,,,", 1)
    lines[-3] = "x"
    (tmp_path / "bad.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(TraceError, match="mag is partly empty") as e:
        trace.read(tmp_path / "bad.csv")
    assert e.value.line == first_row + 6


def test_crlf_line_ends_are_named(tmp_path):
    head, rows = header_text()
    p = tmp_path / "crlf.csv"
    p.write_bytes((head + "\n".join(rows) + "\n").replace("\n", "\r\n").encode())
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == 1 and "ends with CR LF" in e.value.problem
    assert "LF only" in e.value.problem
    p.write_text(head + rows[0] + "\r\n" + rows[1] + "\n")
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == head.count("\n") + 1 and "ends with CR LF" in e.value.problem


def test_nul_bytes_are_named_with_their_line(tmp_path):
    head, rows = header_text()
    row_line = head.count("\n") + 1
    p = tmp_path / "nul.csv"
    p.write_bytes((head + rows[0] + "\n").encode() + b"\0" * 100)  # a tail that was never written
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == row_line + 1 and e.value.problem.startswith("NUL byte at column 1")
    p.write_bytes((head + rows[0] + "\n" + rows[1][:8] + "\0" + rows[1][8:] + "\n").encode())
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == row_line + 1 and e.value.problem.startswith("NUL byte at column 9")
    p.write_bytes((head + rows[0] + "\n").replace("# source", "# sou\0rce").encode())
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert "NUL byte at column 6" in e.value.problem


def test_bytes_that_are_not_utf8_are_named(tmp_path):
    head, rows = header_text()
    p = tmp_path / "latin1.csv"
    p.write_bytes((head + rows[0] + "\n").encode() + b"0.01,\xff\n")
    with pytest.raises(TraceError) as e:
        trace.read(p)
    assert e.value.line == head.count("\n") + 2
    assert "byte 0xff at column 6 is not UTF-8" in e.value.problem
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    with pytest.raises(TraceError, match=":1: not a qimu trace"):
        trace.read(p)
    gz = tmp_path / "x.csv.gz"
    gz.write_bytes(gzip.compress(b"# qimu-trace 1\n")[:-6] + b"\xff" * 6)
    with pytest.raises(TraceError, match="cannot be decoded"):
        trace.read(gz)
