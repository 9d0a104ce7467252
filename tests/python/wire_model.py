# SPDX-License-Identifier: MIT
"""What tests/tools/wire_emit.c sends, regenerated in Python, and helpers for the stream tests."""
import math
import os
import re
import subprocess
import time
from pathlib import Path

import pytest

from qimu import wire

REPO = Path(__file__).resolve().parents[2]
EMIT = REPO / "build" / "host" / "qimu-wire-emit"
DECODE = REPO / "build" / "host" / "qimu-wire-decode"


def wait_for(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = predicate()
        if got:
            return got
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


def has_open(pid, slave):
    """True when process pid has the pty slave open (Linux /proc)."""
    fd_dir = Path(f"/proc/{pid}/fd")
    try:
        return any(os.readlink(fd) == slave for fd in fd_dir.iterdir())
    except (FileNotFoundError, ProcessLookupError):
        return False


def need(program):
    if not program.exists():
        pytest.skip(f"{program.name} is not built: run `make wire-tools`")
    return str(program)


class XorShift32:
    """Marsaglia's xorshift32 (13, 17, 5), as in wire_emit.c."""

    def __init__(self, seed):
        self.s = seed

    def __call__(self):
        s = self.s
        s ^= (s << 13) & 0xFFFFFFFF
        s ^= s >> 17
        s ^= (s << 5) & 0xFFFFFFFF
        self.s = s
        return s


def _i32(u):
    return u - (1 << 32) if u >= 1 << 31 else u


def _i16(u):
    v = u >> 16
    return v - 65536 if v >= 32768 else v


def mix_type(k):
    if k == 0:
        return wire.TYPE_DEVICE_INFO
    if k % 100 == 50:
        return wire.TYPE_STATUS
    return wire.TYPE_RAW if k % 10 == 3 else wire.TYPE_ORIENTATION


def library_version():
    """qimu_version() as lib/include/qimu/version.h defines it."""
    text = (REPO / "lib" / "include" / "qimu" / "version.h").read_text()
    parts = [int(re.search(rf"#define QIMU_VERSION_{p}\s+(\d+)", text).group(1))
             for p in ("MAJOR", "MINOR", "PATCH")]
    return parts[0] << 16 | parts[1] << 8 | parts[2]


def spin_at(t):
    """The --spin orientation at t [s] (wire_emit.c), as floats w x y z, and its flags."""
    yaw = math.fmod(t * math.pi / 2 + math.pi, 2 * math.pi) - math.pi
    pitch = 0.3 * math.sin(2 * math.pi * 0.2 * t)
    roll = 0.5 * math.sin(2 * math.pi * 0.13 * t)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    q = (cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
         cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr)
    return q, wire.OFLAG_INITIALISING if t < 1.0 else wire.OFLAG_MAG_USED


RAW_SCALES = (0.00106526, 0.00059855, 0.15)


def expected_messages(count, seed=1, mix=False, raw=False, spin=False, dt_us=1000):
    """(type, timestamp_us, body) of every frame the emitter sends with these options. With
    --spin the orientation bodies depend on libm: compare those with spin() (body None here)."""
    rng = XorShift32(seed)
    for k in range(count):
        types = [wire.TYPE_RAW] if raw else []
        types.append(mix_type(k) if mix else wire.TYPE_ORIENTATION)
        for t in types:
            if t == wire.TYPE_DEVICE_INFO:
                m = wire.DeviceInfo(library_version(), 1000000, 0, wire.CORE_NONE, "emulated")
            elif t == wire.TYPE_STATUS:
                m = wire.Status(1000000, (-k, 0, k), k // 7, k // 11)
            elif t == wire.TYPE_RAW:
                v = [_i16(rng()) for _ in range(9)]
                m = wire.Raw(tuple(v[0::3]), tuple(v[1::3]), tuple(v[2::3]), *RAW_SCALES,
                             wire.RFLAG_MAG_VALID)
                m = wire.Raw.unpack(m.pack())  # floats as the float32 the C side sends
            elif spin:
                yield t, k * dt_us, None
                continue
            else:
                q = tuple(_i32(rng()) for _ in range(4))
                m = wire.Orientation(q, rng() & 0x7F)
            yield t, k * dt_us, m.pack()


def emit(*args, **kwargs):
    """Run qimu-wire-emit; returns the CompletedProcess (stdout as bytes)."""
    return subprocess.run([need(EMIT), *map(str, args)], capture_output=True, check=True,
                          **kwargs)


def c_decode(data):
    """Run the C decoder over data: (frames as (seq, type, t_us, body), counters dict)."""
    out = subprocess.run([need(DECODE)], input=data, capture_output=True, check=True).stdout
    frames, counters = [], {}
    for line in out.decode().splitlines():
        kind, *rest = line.split()
        if kind == "frame":
            seq, type_, t = map(int, rest[:3])
            frames.append((seq, type_, t, bytes.fromhex(rest[3] if len(rest) > 3 else "")))
        else:
            counters = {k: int(v) for k, v in (item.split("=") for item in rest)}
    return frames, counters
