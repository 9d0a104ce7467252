# SPDX-License-Identifier: MIT
"""qimud's command line: --help, --version, and a one-line error with a non-zero exit for every
bad argument, for both builds (libgpiod of the system and libgpiod 2.x)."""
import subprocess

import pytest

from qimud_util import QIMUD, QIMUD_GPIOD2, need

BAD_ARGS = [
    (["--rate", "0"], "--rate must be between 1 and 8000 Hz, got '0'"),
    (["--rate", "fast"], "bad number for --rate"),
    (["--address", "0x99"], "--address must be a number from 3 to 119, got '0x99'"),
    (["--sensor", "bmi270"], "unknown sensor 'bmi270'"),
    (["--gpio-chip", "gpiochip0"], "--gpio-chip and --gpio-line go together"),
    (["--gpio-line", "-3"], "--gpio-line must be a number from 0 to 65535, got '-3'"),
    (["--mode", "7d"], "--mode must be 6d or 9d, got '7d'"),
    (["--filter", "f64"], "--filter must be f32 or q30, got 'f64'"),
    (["--frame", "xyz"], "--frame must be enu, ned or nwu, got 'xyz'"),
    (["--set", "tau_bogus_s=3"], "unknown config field in --set 'tau_bogus_s=3'"),
    (["--set", "tau_accel_s=-1"], "the filter configuration is out of range"),
    (["--status-interval", "0"], "--status-interval must be between 0.01 and 3600 s"),
    (["--bogus"], "unknown option '--bogus' (see --help)"),
    (["--bus"], "option '--bus' needs a value"),
    (["extra"], "unexpected argument 'extra'"),
    (["--bus", "/nonexistent/i2c-9"], "cannot open /nonexistent/i2c-9: No such file or directory"),
    (["--bus", "/dev/null"], "/dev/null is not an i2c-dev adapter"),
]


@pytest.mark.parametrize("args,message", BAD_ARGS, ids=[" ".join(a) for a, _ in BAD_ARGS])
def test_bad_argument_is_one_line_error(daemon, args, message):
    r = subprocess.run([daemon, *args], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("qimud: error: ") and message in lines[0], lines[0]


def test_help_lists_every_option_group(daemon):
    r = subprocess.run([daemon, "--help"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 0 and r.stderr == ""
    for word in ["usage: qimud [options]", "sensor:", "data ready:", "filter:", "output:",
                 "--gpio-chip CHIP", "--set NAME=VALUE", "--raw-trace FILE", "mpu6050",
                 "(default: 921600)"]:
        assert word in r.stdout
    assert max(len(line) for line in r.stdout.splitlines()) <= 80


def test_the_two_builds_name_their_libgpiod():
    versions = [subprocess.run([need(d), "--version"], capture_output=True, text=True,
                               check=True).stdout for d in (QIMUD, QIMUD_GPIOD2)]
    assert "libgpiod 1." in versions[0] or "libgpiod 2." in versions[0]
    assert "libgpiod 2." in versions[1]
