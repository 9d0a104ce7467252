# SPDX-License-Identifier: MIT
"""MAG_USED in qimud's orientation frames (stream_frames.h, docs/wire-protocol.md), for the
float and the fixed-point filter: the emulated LSM6DSOX + LIS3MDL gives a magnetometer reading
on about 4 of 5 samples; the flag is set from the first applied reading on and held between
readings, and never set in 6D."""
import pytest

from qimu import wire
from test_qimud_emu import decode, lis3mdl_source, run_qimud

N = 250  # 2.4 s at 104 Hz


def stream(daemon, tmp_path, *args):
    source, _ = lis3mdl_source(tmp_path, N)
    run_qimud(daemon, tmp_path, "--sensor", "lsm6dsox+lis3mdl", "--rate", "104", *args,
              samples=N, QIMU_I2CEMU_PART="lsm6dsox+lis3mdl", QIMU_I2CEMU_TRACE=str(source))
    frames, counters = decode(tmp_path / "out.qwire")
    assert counters.crc_errors == 0 and counters.lost == 0
    raw = [wire.parse(f) for f in frames if f.type == wire.TYPE_RAW]
    orient = [wire.parse(f) for f in frames if f.type == wire.TYPE_ORIENTATION]
    assert len(raw) == len(orient) == N
    return raw, orient


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_9d_orientation_flags_mag_used(daemon, tmp_path, filt):
    raw, orient = stream(daemon, tmp_path, "--filter", filt)
    used, want = False, []
    for r, o in zip(raw, orient):
        if r.flags & wire.RFLAG_MAG_VALID:
            used = not o.flags & (wire.OFLAG_MAG_REJECTED | wire.OFLAG_INPUT_INVALID)
        want.append(used)
    got = [bool(o.flags & wire.OFLAG_MAG_USED) for o in orient]
    readings = sum(bool(r.flags & wire.RFLAG_MAG_VALID) for r in raw)
    assert 0 < readings < N
    assert got == want
    assert sum(got) > readings  # held on the samples between two readings


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_6d_orientation_never_flags_mag_used(daemon, tmp_path, filt):
    raw, orient = stream(daemon, tmp_path, "--filter", filt, "--mode", "6d")
    assert any(r.flags & wire.RFLAG_MAG_VALID for r in raw)  # the part still sends its field
    assert not any(o.flags & wire.OFLAG_MAG_USED for o in orient)
