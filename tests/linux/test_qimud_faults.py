# SPDX-License-Identifier: MIT
"""qimud when its outputs fail or stall: a write error is a one-line error and a non-zero exit,
a reader that never reads cannot keep SIGTERM/SIGINT from stopping the daemon, and a device
name that does not exist is never created as a file. Both builds, on the emulated sensor."""
import fcntl
import os
import re
import signal
import subprocess
import time

import pytest

from qimud_util import REPO, need

EMU = REPO / "build" / "host" / "lib" / "libqimu_i2cemu.so"
TRACE = REPO / "tests" / "data" / "rotations-rests.csv.gz"
BUS = "7"
VERSION = re.search(r'#define QIMU_VERSION_STRING "([^"]+)"',
                    (REPO / "lib/include/qimu/version.h").read_text()).group(1)


def emu_env(tmp_path):
    return dict(os.environ, LD_PRELOAD=need(EMU), QIMU_I2CEMU_BUS=BUS,
                QIMU_I2CEMU_TIME="lockstep", QIMU_I2CEMU_TRACE=str(TRACE),
                QIMU_I2CEMU_COUNTERS=str(tmp_path / "emu-counters.txt"))


def one_error_line(r):
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("qimud: error: "), lines[0]
    return lines[0]


def test_stdout_on_a_full_disk_is_an_error(daemon, tmp_path):
    with open("/dev/full", "wb") as full:
        r = subprocess.run([daemon, "--bus", BUS, "--samples", "200", "-q"],
                           env=emu_env(tmp_path), stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=30)
    assert r.returncode == 1
    assert one_error_line(r) == "qimud: error: cannot write to stdout: No space left on device"


def test_output_device_on_a_full_disk_is_an_error(daemon, tmp_path):
    r = subprocess.run([daemon, "--bus", BUS, "--samples", "200", "-q", "-o", "/dev/full"],
                       env=emu_env(tmp_path), capture_output=True, text=True, timeout=30)
    assert r.returncode == 1
    assert "cannot write to /dev/full: No space left on device" in one_error_line(r)


def test_raw_trace_on_a_full_disk_is_an_error(daemon, tmp_path):
    r = subprocess.run([daemon, "--bus", BUS, "--samples", "200", "-q", "-o", os.devnull,
                        "--raw-trace", "/dev/full"],
                       env=emu_env(tmp_path), capture_output=True, text=True, timeout=30)
    assert r.returncode == 1
    assert "cannot write the raw trace /dev/full: No space left on device" in one_error_line(r)


def test_a_missing_device_is_not_created(daemon, tmp_path):
    port = f"/dev/qimu-test-no-such-port-{os.getpid()}"
    r = subprocess.run([daemon, "--bus", BUS, "--samples", "10", "-q", "-o", port],
                       env=emu_env(tmp_path), capture_output=True, text=True, timeout=30)
    exists = os.path.lexists(port)
    if exists:
        os.unlink(port)
    assert not exists, f"qimud created {port}"
    assert r.returncode == 2
    assert f"no such device {port}" in one_error_line(r)


def test_a_file_outside_dev_is_still_written(daemon, tmp_path):
    out = tmp_path / "out.qwire"
    r = subprocess.run([daemon, "--bus", BUS, "--samples", "10", "-q", "-o", str(out)],
                       env=emu_env(tmp_path), capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10 * 32


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_stops_a_daemon_blocked_on_a_pipe_nobody_reads(daemon, tmp_path, sig):
    """1 kHz into a one-page pipe that is never read: full after a few dozen samples, so the
    daemon sits in write() when the signal comes."""
    rd, wr = os.pipe()
    try:
        fcntl.fcntl(wr, fcntl.F_SETPIPE_SZ, 4096)
        p = subprocess.Popen([daemon, "--bus", BUS, "--rate", "1000", "-q", "-o", "-"],
                             env=emu_env(tmp_path), stdout=wr, stderr=subprocess.PIPE, text=True)
        os.close(wr)
        wr = -1
        time.sleep(1.0)
        assert p.poll() is None, p.stderr.read()
        p.send_signal(sig)
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            pytest.fail("qimud ignored the signal while its output was full")
        err = p.stderr.read()
        name = "SIGTERM" if sig == signal.SIGTERM else "SIGINT"
        assert p.returncode == 0, err
        assert f"stopped by {name} after" in err
    finally:
        os.close(rd)
        if wr >= 0:
            os.close(wr)


def test_version_and_help(daemon):
    r = subprocess.run([daemon, "--version"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.startswith(f"qimud {VERSION} (libgpiod ")
    r = subprocess.run([daemon, "--help"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 0 and "examples:" in r.stdout and "-o pty:" in r.stdout


@pytest.mark.parametrize("arg", ["--version", "--help"])
def test_version_and_help_on_a_full_disk_are_errors(daemon, arg):
    with open("/dev/full", "wb") as full:
        r = subprocess.run([daemon, arg], stdout=full, stderr=subprocess.PIPE, text=True,
                           timeout=10)
    assert r.returncode != 0
    assert one_error_line(r) == "qimud: error: cannot write to stdout: No space left on device"


def test_a_missing_adapter_says_how_to_choose_one(daemon):
    r = subprocess.run([daemon, "--bus", "/dev/qimu-test-no-such-i2c"], capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2
    assert one_error_line(r) == (
        "qimud: error: cannot open /dev/qimu-test-no-such-i2c: No such file or directory "
        "(choose the adapter with --bus; the i2c-dev module makes /dev/i2c-N)")
