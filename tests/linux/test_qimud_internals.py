# SPDX-License-Identifier: MIT
"""Filter internals frames in qimud's stream (docs/wire-protocol.md, 0x05), for the float and
the fixed-point filter: one with the first orientation frame and then every ceil(rate / 25 Hz)-th
(every 5th at 104 Hz), with the orientation frame's timestamp; the heading innovation held
between the emulated LIS3MDL's readings, none in 6D."""
import math

import pytest

from qimu import wire
from test_qimud_emu import decode, lis3mdl_source, run_qimud

N = 250  # 2.4 s at 104 Hz
EVERY = math.ceil(104 / 25)


def stream(daemon, tmp_path, *args):
    source, _ = lis3mdl_source(tmp_path, N)
    run_qimud(daemon, tmp_path, "--sensor", "lsm6dsox+lis3mdl", "--rate", "104", *args,
              samples=N, QIMU_I2CEMU_PART="lsm6dsox+lis3mdl", QIMU_I2CEMU_TRACE=str(source))
    frames, counters = decode(tmp_path / "out.qwire")
    assert counters.crc_errors == 0 and counters.lost == 0 and counters.unknown_type == 0
    out, k = [], -1  # (orientation index, internals) in stream order
    for i, f in enumerate(frames):
        if f.type == wire.TYPE_ORIENTATION:
            k += 1
        elif f.type == wire.TYPE_INTERNALS:
            prev = frames[i - 1]
            assert prev.type == wire.TYPE_ORIENTATION and prev.timestamp_us == f.timestamp_us
            out.append((k, wire.parse(f)))
    assert k + 1 == N
    return out


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_9d_internals_every_nth_orientation_frame(daemon, tmp_path, filt):
    got = stream(daemon, tmp_path, "--filter", filt)
    assert [k for k, _ in got] == list(range(0, N, EVERY))
    # the start-up gain 5 / startup_s for the first second, then 1 / tau_accel_s
    assert got[0][1].tilt_gain_per_s == pytest.approx(5.0, rel=1e-4)
    assert got[-1][1].tilt_gain_per_s == pytest.approx(1 / 3, rel=1e-4)
    assert got[-1][1].heading_gain_per_s == pytest.approx(1 / 9, rel=1e-3)
    # once the heading is referenced, every frame has the heading innovation of the last
    # reading (held between readings), small for the undisturbed field of the emulated part
    later = [m for k, m in got if k > 110]
    assert later and all(m.heading_valid for m in later)
    assert all(abs(m.heading_innovation_cdeg) < 500 for m in later), [
        m.heading_innovation_cdeg for m in later]
    assert all(0 <= m.tilt_innovation_cdeg <= 9000 for _, m in got)
    h, _ = later[-1].mag_ref_ut
    assert h > 1.0


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_6d_internals_have_no_heading(daemon, tmp_path, filt):
    got = stream(daemon, tmp_path, "--filter", filt, "--mode", "6d")
    assert len(got) == len(range(0, N, EVERY))
    assert not any(m.heading_valid or m.heading_innovation_cdeg for _, m in got)
    assert all(m.mag_ref_h_nt == 0 and m.mag_ref_z_nt == 0 for _, m in got)
