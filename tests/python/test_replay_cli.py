# SPDX-License-Identifier: MIT
"""qimu-replay as a user meets it: --version and --help, one-line errors for bad input (a
directory, a missing file, a CR LF or binary trace), write errors that fail the run, a stream
target that must be a device, and the MAG_USED flag of the streamed orientation."""
import gzip
import os
import re
import subprocess
from pathlib import Path

import pytest

from qimu import wire

REPO = Path(__file__).resolve().parents[2]
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
pytestmark = pytest.mark.skipif(not REPLAY.exists(), reason="qimu-replay not built (run make)")
VERSION = re.search(r'#define QIMU_VERSION_STRING "([^"]+)"',
                    (REPO / "lib/include/qimu/version.h").read_text()).group(1)
DISTURBED = REPO / "tests" / "data" / "magnetic-disturbance.csv.gz"

HEADER = ("# qimu-trace 1\n"
          "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth\n"
          "# earth_frame: ENU\n"
          "# rate_hz: 100\n"
          "# source: sim\n"
          "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n")


def small_trace(path, rows=50, mag=True):
    lines = [f"{k / 100:.2f},0,0,0,0,0,9.81,{'20,0,-40' if mag else ',,'},,,,,0,0,0\n"
             for k in range(rows)]
    path.write_text(HEADER + "".join(lines))
    return path


def replay(*args, **kw):
    if "stdout" not in kw:
        kw.setdefault("capture_output", True)
    return subprocess.run([str(REPLAY), *map(str, args)], timeout=60, **kw)


def one_error(r):
    err = r.stderr.decode() if isinstance(r.stderr, bytes) else r.stderr
    lines = err.splitlines()
    assert r.returncode == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("qimu-replay: error: "), lines[0]
    return lines[0][len("qimu-replay: error: "):]


def test_version():
    r = replay("--version", text=True)
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout == f"qimu-replay {VERSION}\n"


def test_help_has_examples_and_fits_80_columns():
    r = replay("--help", text=True)
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.startswith("usage: qimu-replay ")
    assert "examples:" in r.stdout and "--version" in r.stdout
    assert max(len(line) for line in r.stdout.splitlines()) <= 80


@pytest.mark.parametrize("args,message", [
    ([], "no trace given (see --help)"),
    (["--bogus"], "unknown option '--bogus' (see --help)"),
    (["--rate"], "option '--rate' needs a value"),
    (["no-such-trace.csv"], "cannot open trace 'no-such-trace.csv': No such file or directory"),
    (["no-such-trace.csv.gz"],
     "cannot open trace 'no-such-trace.csv.gz': No such file or directory"),
], ids=["none", "unknown", "no-value", "missing", "missing-gz"])
def test_bad_arguments_are_one_line_errors(tmp_path, args, message):
    r = replay(*args, text=True, cwd=tmp_path)
    assert one_error(r) == message
    assert r.stdout == ""


def test_a_directory_is_named_as_one(tmp_path):
    (tmp_path / "adir").mkdir()
    assert one_error(replay("adir", text=True, cwd=tmp_path)) == \
        "'adir' is a directory, not a trace"


def test_a_crlf_trace_is_named(tmp_path):
    good = small_trace(tmp_path / "good.csv")
    dos = tmp_path / "dos.csv"
    dos.write_bytes(good.read_bytes().replace(b"\n", b"\r\n"))
    assert one_error(replay(dos, text=True)) == (
        f"{dos}:1: the line ends with CR LF; traces have \\n line ends (convert with dos2unix)")


def test_a_gz_trace_names_its_own_fault_not_gzip(tmp_path):
    """The reader stops at a bad header line of a .gz trace: its message is the one given,
    although gzip is cut off there (a corrupt .gz is still named as such)."""
    text = small_trace(tmp_path / "t.csv", rows=20000).read_text()
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(gzip.compress(text.replace("# rate_hz: 100", "# rate_hz: fast").encode()))
    assert "rate_hz" in one_error(replay(bad, text=True))
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(gzip.compress(text.encode())[:-400])
    assert "gzip -dc failed" in one_error(replay(cut, text=True))


def test_a_long_header_value_is_read(tmp_path):
    """A free-text value of 400 characters (a scenario's description) is kept."""
    text = small_trace(tmp_path / "t.csv").read_text()
    long = tmp_path / "long.csv"
    described = "# source: sim\n# description: " + "x" * 400 + "\n"
    long.write_text(text.replace("# source: sim\n", described))
    r = replay(long, text=True)
    assert r.returncode == 0, r.stderr


def test_a_nul_byte_is_named_with_its_line(tmp_path):
    data = small_trace(tmp_path / "t.csv").read_bytes().split(b"\n")
    data[8] = data[8][:3] + b"\0" + data[8][3:]
    bad = tmp_path / "nul.csv"
    bad.write_bytes(b"\n".join(data))
    r = replay(bad, "-o", tmp_path / "est.csv")
    assert one_error(r) == f"{bad}:9: the line contains a NUL byte (a binary file?)"


def test_stdout_on_a_full_disk_is_an_error(tmp_path):
    trace = small_trace(tmp_path / "t.csv")
    with open("/dev/full", "wb") as full:
        r = replay(trace, stdout=full, stderr=subprocess.PIPE, text=True)
    assert one_error(r) == "cannot write to stdout: No space left on device"


def test_output_file_on_a_full_disk_is_an_error(tmp_path):
    r = replay(small_trace(tmp_path / "t.csv"), "-o", "/dev/full", text=True)
    assert one_error(r) == "cannot write to /dev/full: No space left on device"


@pytest.mark.parametrize("arg", ["--help", "--version"])
def test_help_and_version_on_a_full_disk_are_errors(arg):
    with open("/dev/full", "wb") as full:
        r = replay(arg, stdout=full, stderr=subprocess.PIPE, text=True)
    assert one_error(r) == "cannot write to stdout: No space left on device"


def test_dash_output_is_stdout(tmp_path):
    r = replay(small_trace(tmp_path / "t.csv"), "-o", "-", text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("t,qw,qx,qy,qz,") and len(r.stdout.splitlines()) == 51
    assert not (tmp_path / "-").exists()


def test_a_missing_stream_device_is_not_created(tmp_path):
    port = f"/dev/qimu-test-no-such-port-{os.getpid()}"
    r = replay(small_trace(tmp_path / "t.csv"), "--stream", port, "--pace", "0", text=True)
    exists = os.path.lexists(port)
    if exists:
        os.unlink(port)
    assert not exists, f"qimu-replay created {port}"
    assert one_error(r) == f"no such device {port} (a serial device, pty:LINK or -)"


@pytest.mark.parametrize("name", ["ttyUSB7", "out.qwire"])
def test_a_stream_is_never_written_into_a_new_file(tmp_path, name):
    r = replay(small_trace(tmp_path / "t.csv"), "--stream", name, "--pace", "0", text=True,
               cwd=tmp_path)
    assert not (tmp_path / name).exists()
    assert one_error(r) == f"no such device {name} (a serial device, pty:LINK or -)"


def test_a_stream_is_never_written_over_a_regular_file(tmp_path):
    keep = tmp_path / "notes.txt"
    keep.write_text("keep me\n")
    r = replay(small_trace(tmp_path / "t.csv"), "--stream", keep, "--pace", "0", text=True)
    assert keep.read_text() == "keep me\n"
    assert one_error(r) == (f"{keep} is a regular file, not a serial device (a serial device, "
                            "pty:LINK or -)")


def test_stream_and_csv_cannot_share_stdout(tmp_path):
    r = replay(small_trace(tmp_path / "t.csv"), "--stream", "-", "-o", "-", text=True,
               cwd=tmp_path)
    assert one_error(r) == "--stream - and the CSV both want stdout: give -o FILE for the CSV"


# --- MAG_USED on the stream -----------------------------------------------------------------

def stream_frames(trace, *args):
    r = replay(trace, "--stream", "-", "--pace", "0", *args)
    assert r.returncode == 0, r.stderr
    dec = wire.Decoder()
    frames = dec.feed(r.stdout)
    assert dec.counters.crc_errors == 0 and dec.counters.lost == 0
    info = [wire.parse(f) for f in frames if f.type == wire.TYPE_DEVICE_INFO]
    raw = [wire.parse(f) for f in frames if f.type == wire.TYPE_RAW]
    orient = [wire.parse(f) for f in frames if f.type == wire.TYPE_ORIENTATION]
    assert len(info) == 1 and len(raw) == len(orient) > 0
    return info[0], raw, orient


def expected_mag_used(raw, orient):
    """MAG_USED as documented (stream_frames.h, docs/wire-protocol.md): decided by each update
    with a magnetometer sample (raw MAG_VALID), set unless that sample was rejected
    (MAG_REJECTED) or invalid; kept by the updates without one."""
    used, out = False, []
    for r, o in zip(raw, orient):
        if r.flags & wire.RFLAG_MAG_VALID:
            used = not o.flags & (wire.OFLAG_MAG_REJECTED | wire.OFLAG_INPUT_INVALID)
        out.append(used)
    return out


@pytest.mark.parametrize("filt,core", [("f32", wire.CORE_F32), ("q30", wire.CORE_Q30)])
def test_9d_stream_flags_mag_used(filt, core):
    """magnetic-disturbance: a magnetometer slower than the gyro and disturbed phases, so the
    flag is set, cleared by rejections, and held between magnetometer samples."""
    info, raw, orient = stream_frames(DISTURBED, "--filter", filt)
    assert info.core == core
    got = [bool(o.flags & wire.OFLAG_MAG_USED) for o in orient]
    assert got == expected_mag_used(raw, orient)
    with_mag = sum(bool(r.flags & wire.RFLAG_MAG_VALID) for r in raw)
    rejected = sum(bool(o.flags & wire.OFLAG_MAG_REJECTED) for o in orient)
    assert with_mag < len(raw) / 2           # held between samples: the case that matters
    assert sum(got) > with_mag               # ... and it is held
    assert rejected > 0                      # ... and cleared while the field is disturbed
    assert not any(g and o.flags & wire.OFLAG_MAG_REJECTED for g, o in zip(got, orient))
    assert wire.flag_names(orient[-1].flags) != "-" or not got[-1]


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_6d_stream_never_flags_mag_used(filt):
    _, raw, orient = stream_frames(DISTURBED, "--filter", filt, "--mode", "6d")
    assert not any(r.flags & wire.RFLAG_MAG_VALID for r in raw)
    assert not any(o.flags & wire.OFLAG_MAG_USED for o in orient)


def test_a_trace_without_magnetometer_never_flags_mag_used(tmp_path):
    _, _, orient = stream_frames(small_trace(tmp_path / "t.csv", mag=False))
    assert not any(o.flags & wire.OFLAG_MAG_USED for o in orient)
    _, _, orient = stream_frames(small_trace(tmp_path / "m.csv", mag=True))
    assert all(o.flags & wire.OFLAG_MAG_USED for o in orient)


# --- compressed traces: gzip by its magic bytes, as the Python reader ------------------------

def test_gzip_is_recognised_by_content_not_name(tmp_path):
    text = small_trace(tmp_path / "t.csv").read_bytes()
    want = replay(tmp_path / "t.csv", text=True).stdout
    plain_named_gz = tmp_path / "plain.csv.gz"
    plain_named_gz.write_bytes(text)
    gz_named_csv = tmp_path / "packed.csv"
    gz_named_csv.write_bytes(gzip.compress(text))
    for path in (plain_named_gz, gz_named_csv):
        r = replay(path, text=True)
        assert r.returncode == 0 and r.stderr == "", r.stderr
        assert r.stdout == want


def test_a_cut_off_gzip_is_one_error_line(tmp_path):
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(DISTURBED.read_bytes()[:5000])
    r = replay(cut, "-o", tmp_path / "est.csv", text=True)
    assert one_error(r) == f"cannot read trace '{cut}': gzip -dc failed (a corrupt or cut-off .gz?)"
