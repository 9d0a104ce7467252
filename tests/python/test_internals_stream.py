# SPDX-License-Identifier: MIT
"""The filter internals frames end to end: `qimu-replay --stream` of a committed trace into a
FIFO, the Python decoder, the values against the orientation frames of the same update and the
documented schedule, and `qimu plot` drawing the internals panels of the capture."""
import math
import os
import struct
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from qimu import wire

REPO = Path(__file__).resolve().parents[2]
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
pytestmark = pytest.mark.skipif(not REPLAY.exists(), reason="qimu-replay not built (run make)")
VEHICLE = REPO / "tests" / "data" / "vehicle.csv.gz"  # 100 Hz, 9D: accelerating and braking
RATE_HZ = 100
EVERY = math.ceil(RATE_HZ / 25)  # docs/wire-protocol.md: at most 25 Hz
DT_MS = 1000 // RATE_HZ
# The rejection starts when the low-passed horizontal force leans atan(sin 10 deg) = 9.85 deg
# and holds (hysteresis) down to half that force, atan(sin(10 deg) / 2) = 4.96 deg; 0.01 deg is
# the wire's resolution, 0.05 deg what the fixed-point threshold (sin in Q2.14) may differ.
REJECT_HOLD_DEG = math.degrees(math.atan(math.sin(math.radians(10)) / 2)) - 0.06


def stream_to_fifo(tmp_path, *args):
    """qimu-replay --stream FIFO ARGS: every byte written to the FIFO (read as it comes)."""
    fifo = tmp_path / "stream.fifo"
    os.mkfifo(fifo)
    p = subprocess.Popen([str(REPLAY), str(VEHICLE), "--stream", str(fifo), "--pace", "0",
                          *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    got = bytearray()

    def read():
        with open(fifo, "rb") as f:
            while chunk := f.read(1 << 16):
                got.extend(chunk)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    _, err = p.communicate(timeout=120)
    reader.join(timeout=30)
    assert p.returncode == 0, err.decode()
    assert not reader.is_alive()
    return bytes(got)


@pytest.fixture(scope="module", params=["f32", "q30"])
def streamed(request, tmp_path_factory):
    data = stream_to_fifo(tmp_path_factory.mktemp(request.param), "--filter", request.param)
    dec = wire.Decoder()
    frames = dec.feed(data)
    assert dec.counters.rejected == 0 and dec.counters.lost == 0
    assert dec.counters.unknown_type == 0 and dec.pending == 0
    return request.param, data, frames


def pairs(frames):
    """(orientation, internals or None) per update: an internals frame follows the orientation
    frame of its update, with the same timestamp."""
    out = []
    for i, f in enumerate(frames):
        if f.type == wire.TYPE_INTERNALS:
            prev = frames[i - 1]
            assert prev.type == wire.TYPE_ORIENTATION and prev.timestamp_us == f.timestamp_us
            out[-1] = (out[-1][0], wire.parse(f))
        elif f.type == wire.TYPE_ORIENTATION:
            out.append((wire.parse(f), None))
    return out


def test_internals_come_with_every_nth_orientation_frame(streamed):
    _, _, frames = streamed
    p = pairs(frames)
    with_internals = [k for k, (_, m) in enumerate(p) if m is not None]
    assert len(p) == 17979  # the trace's rows
    assert with_internals == list(range(0, len(p), EVERY))


def test_internals_values_are_plausible(streamed):
    filt, _, frames = streamed
    got = [(o, m) for o, m in pairs(frames) if m is not None]
    running = [(o, m) for o, m in got if not o.flags & wire.OFLAG_INITIALISING]
    # Gains: the start-up gain 5 / startup_s = 5 1/s, then 1 / tau_accel_s = 1/3 and
    # 1 / tau_mag_s = 1/9 (the defaults), to the fixed-point rounding.
    o0, m0 = got[0]
    assert o0.flags & wire.OFLAG_INITIALISING
    assert m0.tilt_gain_per_s == pytest.approx(5.0, rel=1e-4)
    assert m0.heading_gain_per_s == pytest.approx(5.0, rel=1e-4)
    # (the trace's magnetometer is slower than the gyro: its interval is kept to 0.4 %)
    assert all(m.tilt_gain_per_s == pytest.approx(1 / 3, rel=1e-4) for _, m in running)
    assert all(m.heading_gain_per_s == pytest.approx(1 / 9, rel=0.004) for _, m in running)
    # The car accelerates and brakes: the tilt correction is paused for seconds, the timer
    # counts while the flag is set, and the tilt innovation is then beyond the hold threshold.
    rejected = [m for o, m in running if o.flags & wire.OFLAG_ACCEL_REJECTED]
    assert len(rejected) > 20, filt
    assert max(m.accel_reject_ms for m in rejected) > 1000
    for m in rejected:
        assert m.accel_reject_ms >= DT_MS
        assert m.tilt_innovation_cdeg / 100 >= REJECT_HOLD_DEG, (filt, m)
    # ... and while the correction runs: beyond the 5 s recovery (it runs again, the timer goes
    # on), zero, or what is left of a budget spent before (it counts down at the rate it was
    # spent: tests/c/test_cf_internals.c follows it sample by sample; these frames come with
    # every EVERY-th update only).
    spent = False
    for o, m in running:
        rej = bool(o.flags & wire.OFLAG_ACCEL_REJECTED)
        spent |= rej
        if not rej:
            assert m.accel_reject_ms == 0 or m.accel_reject_ms > 5000 or spent, (filt, m)
    # Rejection timers in steps of whole samples.
    for _, m in got:
        assert m.accel_reject_ms % DT_MS in (0, 1, DT_MS - 1)  # rounding of n * 0.01 s
    assert all(0 <= m.tilt_innovation_cdeg <= 9000 for _, m in got)
    # The magnetometer (slower than the gyro: the last sample is held): a heading innovation on
    # every frame once running, in range; the reference is learned (the simulated field).
    valid = [m for _, m in running if m.heading_valid]
    assert len(valid) == len(running)
    assert all(-18000 <= m.heading_innovation_cdeg <= 18000 for m in valid)
    assert all(m.heading_innovation_cdeg == 0 for _, m in got if not m.heading_valid)
    h, z = valid[-1].mag_ref_ut
    assert 10 < h < 60 and -80 < z < -10, (h, z)
    # Rest: REST only once the rest timer reached rest_time_s (1.5 s).
    for o, m in got:
        if o.flags & wire.OFLAG_REST:
            assert m.rest_ms >= 1490, (filt, m)
    # The rest detector's low-pass reads rates of a car: well below 1 rad/s.
    assert max(max(abs(v) for v in m.rest_gyro_lp_rad_s) for _, m in got) < 1.0


def test_f32_and_q30_internals_agree(tmp_path):
    """The same trace through both cores: the frames of the same update within the stated
    tolerances (tilt 0.05 deg, heading 0.1 deg, timers 10 ms: one sample) on 99 % of them."""
    out = {}
    for filt in ("f32", "q30"):
        (tmp_path / filt).mkdir()
        frames = wire.Decoder().feed(stream_to_fifo(tmp_path / filt, "--filter", filt))
        out[filt] = [m for _, m in pairs(frames) if m is not None]
    f, q = out["f32"], out["q30"]
    assert len(f) == len(q) > 4000
    close = sum(abs(a.tilt_innovation_cdeg - b.tilt_innovation_cdeg) <= 5
                and (not a.heading_valid
                     or abs(a.heading_innovation_cdeg - b.heading_innovation_cdeg) <= 10)
                and abs(a.accel_reject_ms - b.accel_reject_ms) <= DT_MS
                and abs(a.rest_ms - b.rest_ms) <= DT_MS
                and a.heading_valid == b.heading_valid
                for a, b in zip(f, q))
    assert close >= 0.99 * len(f), (close, len(f))


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_plot_draws_the_internals_panels(streamed, tmp_path):
    filt, data, frames = streamed
    capture = tmp_path / f"vehicle-{filt}.qwire"
    capture.write_bytes(data)
    png = tmp_path / "vehicle.png"
    r = subprocess.run([sys.executable, "-m", "qimu", "plot", str(capture), "-o", str(png),
                        "--dpi", "50"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    n = sum(f.type == wire.TYPE_INTERNALS for f in frames)
    assert f"{n} filter internals" in r.stdout
    assert png_size(png) == (500, 650)  # 10 x 13 inches: the three panels more
    # A capture without internals frames keeps the 10 x 8 inch figure.
    plain = tmp_path / "plain.qwire"
    plain.write_bytes(b"".join(wire.encode_frame(f.type, k, f.timestamp_us, f.body)
                               for k, f in enumerate(x for x in frames
                                                     if x.type != wire.TYPE_INTERNALS)))
    r = subprocess.run([sys.executable, "-m", "qimu", "plot", str(plain), "-o",
                        str(tmp_path / "plain.png"), "--dpi", "50"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "filter internals" not in r.stdout
    assert png_size(tmp_path / "plain.png") == (500, 400)
