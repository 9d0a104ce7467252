#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The MPU6050 example sketch, built for the Uno, run in simavr against an emulated MPU-6050
(simavr_mpu6050.c) fed a slice of a recorded trace, compared with the host build.

The trace rows become the part's register counts at the sketch's full scales (+-2000 deg/s at
16.4 LSB per deg/s, +-4 g at 8192 LSB per g, RM-MPU-6000A-00 4.17 and 4.19), rounded and
saturated. The host reference is qimu-replay (cf_f32, 6D, fixed 100 Hz as the sketch runs it) on
a trace of exactly the floats the sketch computes (count times its float scale, each step
rounded to float as avr-gcc does: float is IEEE single there). Checks:
  wire build (-DQIMU_STREAM_WIRE=true): device info, then per sample a raw frame holding the
    counts the part served, bit for bit, and an orientation frame within F32_TOL_RAD of
    qimu-replay's (avr_check.py says why floats differ at all), its flags the host's; a status
    frame per 100 samples; the part configured as the sketch says (the register writes);
  text build: every tenth sample's yaw, pitch and roll line within EULER_TOL_DEG of the host's
    (printed with one decimal).
Standard library only (with host_tools/src on PYTHONPATH for qimu.wire).

usage: sketch_check.py --harness SIMAVR_MPU6050 --replay QIMU_REPLAY --wire-elf ELF
                       --text-elf ELF --trace TRACE.csv.gz --start ROW --samples N --tmp DIR
"""
import argparse
import gzip
import math
import os
import struct
import subprocess
import sys

from qimu import wire

F32_TOL_RAD = 1e-6
EULER_TOL_DEG = 0.1  # 0.05 of printing, the rest for float differences near gimbal lock
EXPECTED_WRITES = [(0x6B, 0x01), (0x1A, 0x03), (0x19, 0x09), (0x1B, 0x18), (0x1C, 0x08),
                   (0x38, 0x01)]
# cf flags -> the wire flags the sketch sends (init, accel rejected, rest, gyro saturated).
CF_TO_WIRE = ((0x0001, 1 << 0), (0x0004, 1 << 1), (0x0002, 1 << 4), (0x0020, 1 << 6))


class CheckError(Exception):
    pass


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


# The sketch's constants, evaluated as its float expressions are.
GYRO_RAD_S_PER_LSB = f32(f32(f32(3.14159265) / f32(180.0)) / f32(16.4))
ACCEL_M_S2_PER_LSB = f32(f32(9.80665) / f32(8192.0))
GYRO_RANGE_RAD_S = f32(f32(f32(2000.0) * f32(3.14159265)) / f32(180.0))


def counts(v, per_lsb):
    return max(-32768, min(32767, math.floor(v / per_lsb + 0.5)))


def read_rows(path, start, n):
    rows = []
    with gzip.open(path, "rt") as fh:
        data = (line for line in fh if not line.startswith("#") and not line.startswith("t,"))
        for i, line in enumerate(data):
            if i >= start + n:
                break
            if i >= start:
                f = line.split(",")
                rows.append(([float(v) for v in f[1:4]], [float(v) for v in f[4:7]]))
    if len(rows) != n:
        raise CheckError(f"{path}: fewer than {start + n} rows")
    return rows


def run(cmd):
    p = subprocess.run(cmd, capture_output=True)
    if p.returncode != 0:
        raise CheckError(f"{os.path.basename(cmd[0])} failed: {p.stderr.decode().strip()[-300:]}")
    return p.stdout


def host_reference(replay, samples, tmp):
    """qimu-replay's orientation frames (q30 words, wire flags) on the sketch's floats."""
    path = os.path.join(tmp, "sketch-input.csv")
    with open(path, "w") as fh:
        fh.write("# qimu-trace 1\n# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz "
                 "sensor->earth\n# earth_frame: ENU\n# rate_hz: 100\n# source: recorded\n"
                 f"# gyr_range_rad_s: {GYRO_RANGE_RAD_S!r}\n"
                 "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n")
        for i, (g, a) in enumerate(samples):
            gv = [repr(f32(float(c) * GYRO_RAD_S_PER_LSB)) for c in g]
            av = [repr(f32(float(c) * ACCEL_M_S2_PER_LSB)) for c in a]
            fh.write(f"{i / 100:.6f},{','.join(gv)},{','.join(av)},,,,1,0,0,0,0,0,0\n")
    out = run([replay, path, "--mode", "6d", "--rate", "100", "--stream", "-", "--pace", "0",
               "-o", os.path.join(tmp, "sketch-host.csv")])
    oris = [m for m in decode(out, "qimu-replay")[0] if isinstance(m, wire.Orientation)]
    return oris


def decode(data, who):
    frames, c = wire.decode_all(data)
    if c.lost or c.rejected or c.unknown_type:
        raise CheckError(f"{who}: lost {c.lost}, rejected {c.rejected}, unknown {c.unknown_type}")
    return [wire.parse(f) for f in frames], frames


def angle(a, b):
    dot = abs(sum(x * y for x, y in zip(a, b)))
    return 2.0 * math.acos(min(1.0, dot / math.sqrt(sum(x * x for x in a) * sum(x * x for x in b))))


def simulate(harness, elf, image, out):
    text = run([harness, elf, image, out]).decode()
    writes = [tuple(int(v, 16) for v in line.split()[1:3]) for line in text.splitlines()
              if line.startswith("w ")]
    if writes != EXPECTED_WRITES:
        raise CheckError(f"{elf}: register writes {writes}, not {EXPECTED_WRITES}")
    with open(out, "rb") as fh:
        return fh.read(), text.splitlines()[-1]


def check_wire(msgs, samples, host):
    n = len(samples)
    info = msgs[0] if msgs else None
    if not isinstance(info, wire.DeviceInfo) or info.core != 1 or info.sample_rate_mhz != 100000 \
            or info.sensor != "mpu6050":
        raise CheckError(f"the sketch's stream does not start with its device info: {info}")
    raws = [m for m in msgs if isinstance(m, wire.Raw)]
    oris = [m for m in msgs if isinstance(m, wire.Orientation)]
    stats = [m for m in msgs if isinstance(m, wire.Status)]
    if len(raws) != n or len(oris) != n or len(host) != n or len(stats) != n // 100:
        raise CheckError(f"{len(raws)} raw, {len(oris)} orientation, {len(stats)} status frames "
                         f"(host {len(host)}) for {n} samples")
    mask = sum(bit for _, bit in CF_TO_WIRE)
    worst = 0.0
    for i, ((g, a), r, o, h) in enumerate(zip(samples, raws, oris, host)):
        if list(r.gyro) != g or list(r.accel) != a:
            raise CheckError(f"sample {i}: raw frame {r.gyro} {r.accel}, the part served {g} {a}")
        d = angle(o.q, h.q)
        worst = max(worst, d)
        if d > F32_TOL_RAD or o.flags != h.flags & mask:
            raise CheckError(f"sample {i}: orientation {o.q} flags {o.flags:#x}, host {h.q} "
                             f"{h.flags & mask:#x} ({d:.2e} rad)")
    return worst


def check_text(text, host):
    lines = [ln for ln in text.decode("ascii", "replace").splitlines() if ln.startswith("yaw ")]
    if len(lines) != len(host) // 10:
        raise CheckError(f"the text build printed {len(lines)} lines for {len(host)} samples")
    worst = 0.0
    for k, line in enumerate(lines):
        f = line.split()
        got = [float(f[1]), float(f[3]), float(f[5])]
        want = wire.euler_zyx_deg(host[10 * k + 9].q)
        d = max(abs((g - w + 180.0) % 360.0 - 180.0) for g, w in zip(got, want))
        worst = max(worst, d)
        if d > EULER_TOL_DEG:
            raise CheckError(f"line {k}: '{line}', host yaw pitch roll {want}")
    return worst, len(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for name in ("--harness", "--replay", "--wire-elf", "--text-elf", "--trace", "--tmp"):
        ap.add_argument(name, required=True)
    ap.add_argument("--start", type=int, required=True)
    ap.add_argument("--samples", type=int, required=True)
    a = ap.parse_args()
    try:
        rows = read_rows(a.trace, a.start, a.samples)
        samples = [([counts(v, GYRO_RAD_S_PER_LSB) for v in g],
                    [counts(v, ACCEL_M_S2_PER_LSB) for v in acc]) for g, acc in rows]
        image = os.path.join(a.tmp, "mpu6050-samples.bin")
        with open(image, "wb") as fh:
            for g, acc in samples:  # ACCEL_XOUT_H .. GYRO_ZOUT_L, big-endian, temperature 0
                fh.write(struct.pack(">7h", *acc, 0, *g))
        host = host_reference(a.replay, samples, a.tmp)
        data, summary = simulate(a.harness, a.wire_elf, image, os.path.join(a.tmp, "wire.bin"))
        worst = check_wire(decode(data, "the sketch")[0], samples, host)
        print(f"MPU6050 sketch (wire frames): {summary[2:]}; {a.samples} raw frames equal to the "
              f"part's counts, orientations within {worst:.1e} rad of qimu-replay "
              f"(tolerance {F32_TOL_RAD:g})")
        text, summary = simulate(a.harness, a.text_elf, image, os.path.join(a.tmp, "text.txt"))
        worst, n = check_text(text, host)
        print(f"MPU6050 sketch (text): {summary[2:]}; {n} yaw/pitch/roll lines within "
              f"{worst:.2f} deg of qimu-replay (tolerance {EULER_TOL_DEG:g})")
    except (CheckError, OSError) as e:
        print(f"sketch_check.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
