#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Write the bench input sequence as a C source: a seeded, physically consistent IMU trace.

The sequence is generated here once and compiled into both the host and the target builds, so
both run on exactly the same float bits (the literals are hex floats). Motion: a smooth random
body rate (a sum of seeded sinusoids, up to about 1.5 rad/s per axis), integrated exactly into
the orientation; the accelerometer reads gravity plus a small linear acceleration and noise in
the sensor frame, the magnetometer reads a 50 uT field with 60 deg dip plus noise, the gyro adds
a constant bias and noise. Each sample also carries its true orientation (at the sample's time,
sensor to earth) in Q2.30, the quaternion a wire frame sends. Earth frame ENU (conventions.h). Standard library only.
"""
import argparse
import json
import math
import struct

RATE_HZ = 100
G = 9.80665
DEG = math.pi / 180.0


class XorShift:
    """xorshift64*: the same numbers on every platform and Python version."""

    def __init__(self, seed):
        self.s = (seed * 0x9E3779B97F4A7C15 + 1) & 0xFFFFFFFFFFFFFFFF

    def uniform(self):
        s = self.s
        s ^= s >> 12
        s ^= (s << 25) & 0xFFFFFFFFFFFFFFFF
        s ^= s >> 27
        self.s = s
        return ((s * 0x2545F4914F6CDD1D) & 0xFFFFFFFFFFFFFFFF) / 2.0**64

    def normal(self):
        # Irwin-Hall with 12 terms: mean 0, variance 1, close enough for sensor noise.
        return sum(self.uniform() for _ in range(12)) - 6.0


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def rotate_inverse(q, v):
    """Earth vector v into the sensor frame: q* v q for q mapping sensor to earth."""
    w, x, y, z = q
    p = qmul(qmul((w, -x, -y, -z), (0.0, *v)), q)
    return p[1:]


def advance(q, w, dt):
    """q after one step at the body rate w: the exact exponential map (conventions.h),
    normalized."""
    norm = math.sqrt(sum(c * c for c in w))
    half = 0.5 * norm * dt
    s = math.sin(half) / norm if norm > 0 else 0.5 * dt
    q = qmul(q, (math.cos(half), w[0] * s, w[1] * s, w[2] * s))
    qn = math.sqrt(sum(c * c for c in q))
    return tuple(c / qn for c in q)


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def c_float(x):
    v = f32(x)
    return "0.0f" if v == 0.0 else float.hex(v) + "f"


def c_fixed(x, frac):
    """The float32 value of x in Q(32-frac).frac, rounded to nearest (ties to even)."""
    v = round(f32(x) * 2.0**frac)
    if not -2**31 <= v < 2**31:
        raise ValueError(f"{x} does not fit Q{32 - frac}.{frac}")
    return f"{v}" if v != -2**31 else "INT32_MIN"


def generate(n, seed):
    rng = XorShift(seed)
    waves = [[(0.05 + 0.6 * rng.uniform(), 2 * math.pi * rng.uniform(), 0.2 + 0.5 * rng.uniform())
              for _ in range(3)] for _ in range(3)]
    bias = [0.01, -0.02, 0.005]
    mag_e = (0.0, 50.0 * math.cos(60 * DEG), -50.0 * math.sin(60 * DEG))
    q = (1.0, 0.0, 0.0, 0.0)
    dt = 1.0 / RATE_HZ
    out = []
    for i in range(n):
        t = i * dt
        w = [sum(a * math.sin(2 * math.pi * f * t + p) for f, p, a in waves[k]) for k in range(3)]
        lin = [0.3 * math.sin(2 * math.pi * 0.7 * t + k) for k in range(3)]
        acc_e = (lin[0], lin[1], G + lin[2])
        acc = [a + 0.02 * rng.normal() for a in rotate_inverse(q, acc_e)]
        mag = [m + 0.3 * rng.normal() for m in rotate_inverse(q, mag_e)]
        gyr = [w[k] + bias[k] + 0.003 * rng.normal() for k in range(3)]
        out.append((gyr, acc, mag, q))
        q = advance(q, w, dt)
    return out


# The phase sequences (bench/firmware/phases.c): what a sensor delivers, int16 counts at fixed
# scales (bench.h, bench_raw_sample): gyro full scale 2000 deg/s, accelerometer 16 g, so that
# the over-range phase saturates as a real part does.
GYRO_LSB_Q25 = 35745      # rad/s per count, in Q7.25: 1.0653e-3 rad/s (2000 deg/s / 32768)
ACCEL_LSB_Q16 = 314       # m/s^2 per count, in Q16.16: 4.791e-3 m/s^2 (16 g / 32768)
MAG_LSB_Q16 = 4096        # uT per count, in Q16.16: 1/16 uT
START_MOTION, START_REST = "motion", "rest"


def counts(v, lsb_q, frac):
    lsb = lsb_q / 2.0**frac
    return [max(-32768, min(32767, round(x / lsb))) for x in v]


def sequence(rng, segments, mag_every):
    """Samples of a sequence of segments (kind, seconds, phase names with their lengths in
    samples); kinds: "motion" (the random body rate), "rest" (still), "spin" (a 40 rad/s spin
    about x with 20 g impacts: past both full scales). The rate ramps over 0.2 s at every
    change between motion and rest, as a hand or a vehicle does."""
    waves = [[(0.05 + 0.6 * rng.uniform(), 2 * math.pi * rng.uniform(), 0.2 + 0.5 * rng.uniform())
              for _ in range(3)] for _ in range(3)]
    bias = [0.01, -0.02, 0.005]
    mag_e = (0.0, 50.0 * math.cos(60 * DEG), -50.0 * math.sin(60 * DEG))
    q = (0.9, 0.3, -0.2, 0.25)
    qn = math.sqrt(sum(c * c for c in q))
    q = tuple(c / qn for c in q)
    dt = 1.0 / RATE_HZ
    rows, phases = [], []
    t, level = 0.0, 0.0 if segments[0][0] == "rest" else 1.0
    for kind, seconds, names in segments:
        n = round(seconds * RATE_HZ)
        at = len(rows)
        for name, length in names:
            phases.append((name, at, length))
            at += length
        if at != len(rows) + n:
            raise ValueError(f"phases of the {kind} segment do not add up to {n} samples")
        for i in range(n):
            target = 0.0 if kind == "rest" else 1.0
            level = min(1.0, level + dt / 0.2) if target > level else max(0.0, level - dt / 0.2)
            env = 0.5 - 0.5 * math.cos(math.pi * level)
            w = [env * sum(a * math.sin(2 * math.pi * f * t + p) for f, p, a in waves[k])
                 for k in range(3)]
            lin = [env * 0.3 * math.sin(2 * math.pi * 0.7 * t + k) for k in range(3)]
            if kind == "spin":
                w[0] += 40.0 * math.sin(math.pi * min(1.0, i / 20.0, (n - i) / 20.0)) ** 2
                if i % 25 < 3:
                    lin = [60.0, -150.0, 120.0]
            acc_e = (lin[0], lin[1], G + lin[2])
            acc = [a + 0.02 * rng.normal() for a in rotate_inverse(q, acc_e)]
            mag = [m + 0.3 * rng.normal() for m in rotate_inverse(q, mag_e)]
            gyr = [w[k] + bias[k] + 0.003 * rng.normal() for k in range(3)]
            rows.append((counts(gyr, GYRO_LSB_Q25, 25), counts(acc, ACCEL_LSB_Q16, 16),
                         counts(mag, MAG_LSB_Q16, 16)))
            q = advance(q, w, dt)
            t += dt
    return rows, phases, mag_every


# Each sequence: (name, magnetometer every n-th sample, segments). Phase lengths in samples at
# 100 Hz. "first" is the first update after init; "stop" the 2 s after motion ends (rest is
# declared after rest_time_s = 1.5 s, qimu's default), "rest-mean" the next 3 s (the rest-phase
# bias mean forming, rest_tau_s = 2 s), "rest" what follows; "restart" the first 0.5 s of motion.
SEQUENCES = [
    ("motion-rest-motion", 1, [
        ("motion", 6.0, [("first", 1), ("motion", 599)]),
        ("rest", 15.0, [("stop", 200), ("rest-mean", 300), ("rest", 1000)]),
        ("motion", 3.0, [("restart", 50), ("motion-again", 250)])]),
    ("rest-start", 1, [
        ("rest", 8.0, [("first", 1), ("startup", 99), ("rest", 700)]),
        ("motion", 3.0, [("restart", 50), ("motion", 250)])]),
    ("over-range", 1, [
        ("motion", 3.0, [("first", 1), ("motion", 299)]),
        ("spin", 1.5, [("over-range", 150)]),
        ("motion", 3.0, [("recovery", 300)])]),
    ("mag-25hz", 4, [
        ("motion", 5.0, [("first", 1), ("motion", 499)]),
        ("rest", 5.0, [("stop", 200), ("rest", 300)])]),
]


def write_phases(path, json_path, seed):
    rng = XorShift(seed + 1)
    lines = ["/* SPDX-License-Identifier: MIT */",
             f"/* Generated by bench/gen_inputs.py --phases (seed {seed}). */",
             '#include "bench.h"', "", "const bench_raw_sample bench_phase_samples[] = {"]
    seqs, index, first = [], [], 0
    for name, mag_every, segments in SEQUENCES:
        rows, phases, _ = sequence(rng, segments, mag_every)
        for g, a, m in rows:
            lines.append("    {{" + "}, {".join(", ".join(map(str, v)) for v in (g, a, m)) + "}},")
        index.append(f'    {{"{name}", {first}u, {len(rows)}u, {mag_every}u}},')
        seqs.append({"name": name, "samples": len(rows), "mag_every": mag_every,
                     "phases": [{"name": p, "start": s0, "n": n} for p, s0, n in phases]})
        first += len(rows)
    lines += ["};", "", "const bench_sequence bench_sequences[] = {"] + index + [
        "    {0, 0u, 0u, 0u},", "};", ""]
    with open(path, "w") as fh:
        fh.write("\n".join(lines))
    with open(json_path, "w") as fh:
        json.dump({"rate_hz": RATE_HZ, "sequences": seqs}, fh, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=512, help="default: %(default)s")
    ap.add_argument("--seed", type=int, default=20100430, help="default: %(default)s")
    ap.add_argument("--phases", metavar="JSON",
                    help="write the phase sequences instead (C to output, their phases to JSON)")
    ap.add_argument("output", help="C file to write")
    args = ap.parse_args()
    if args.samples <= 0:
        ap.error("--samples must be positive")
    if args.phases:
        write_phases(args.output, args.phases, args.seed)
        return
    rows = generate(args.samples, args.seed)
    lines = ["/* SPDX-License-Identifier: MIT */",
             f"/* Generated by bench/gen_inputs.py --samples {args.samples} --seed {args.seed}. */",
             '#include "bench.h"', "",
             f"const uint32_t bench_n_inputs = {args.samples}u;",
             "const bench_sample bench_inputs[] = {"]
    for gyr, acc, mag, quat in rows:
        dps = [g / DEG for g in gyr]
        acc_g = [a / G for a in acc]
        fields = [[c_float(v) for v in f] for f in (gyr, acc, mag, dps, acc_g)]
        fields += [[c_fixed(v, 25) for v in gyr], [c_fixed(v, 16) for v in acc],
                   [c_fixed(v, 16) for v in mag], [c_fixed(v, 30) for v in quat]]
        lines.append("    {" + ", ".join("{" + ", ".join(f) + "}" for f in fields) + ", 1u},")
    lines += ["};", ""]
    with open(args.output, "w") as fh:
        fh.write("\n".join(lines))


if __name__ == "__main__":
    main()
