# SPDX-License-Identifier: MIT
"""usage: seed_cf.py DIR -- seed inputs of the filter fuzzer (fuzz_cf.c explains the layout)."""
import sys
from pathlib import Path

out = Path(sys.argv[1])


def good(count, scale, wx, wy, wz, jitter=0):
    # op 0: a run of 16 * (count + 1) realistic samples at a constant body rate
    return bytes([0, count, scale, wx, wy, wz, jitter])


def sample(gyro=b"\0", accel=b"\0", mag=b"\0", dt=b"\0"):
    # op 3: one sample; each field's class byte (and its values) as fuzz_cf.c garble() reads them
    return bytes([3]) + gyro + accel + mag + dt


POSE = bytes([150, 100, 200]) + bytes([160, 90, 140])  # start pose, then the gyro bias
# about 10 s of motion and rest; the long one (about 90 s) reaches the settled check after garbage
SHORT = good(20, 2, 200, 90, 140) + good(30, 0, 128, 128, 128) + good(10, 3, 140, 100, 128)
MOTION = (good(60, 2, 200, 90, 140) + good(150, 0, 128, 128, 128) + good(60, 3, 140, 100, 128)
          + good(200, 0, 128, 128, 128))
seeds = {
    "clean-update": bytes([0, 0]) + POSE + SHORT,
    "clean-update-dt": bytes([1, 0]) + POSE + good(20, 2, 200, 90, 140, 37) + SHORT,
    # a hostile common config: tau_accel 0.5 s, startup 0.2 s, rest_time 0.2 s, mag_tol 0.05
    "hostile-config": bytes([2, 4, 1, 2, 3, 2, 9, 3, 12, 2]) + POSE + SHORT,
    # the first sample's accelerometer reads (1e18, 0, 0), then realistic data
    "huge-accel-first": bytes([0, 0]) + POSE + sample(accel=bytes([2, 0, 13, 13])) + SHORT,
    # a gyro of 1e10 rad/s on x in the middle of the motion
    "huge-gyro": bytes([0, 0]) + POSE + good(100, 2, 200, 90, 140)
    + sample(gyro=bytes([1, 8])) + SHORT,
    # update_dt with dt = 1.4e-45 s once
    "tiny-dt": bytes([1, 0]) + POSE + good(100, 2, 200, 90, 140) + sample(dt=bytes([1, 10]))
    + SHORT,
    # NaN, Inf and -0 on every sensor, then a long realistic run
    "nan-inf": bytes([0, 0]) + POSE + good(100, 1, 180, 60, 128)
    + sample(gyro=bytes([2, 14, 15, 12]), accel=bytes([2, 16, 14, 12]), mag=bytes([2, 15, 16, 14]))
    + MOTION + MOTION,
}
for name, data in seeds.items():
    (out / name).write_bytes(data)
