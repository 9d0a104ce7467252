# SPDX-License-Identifier: MIT
"""Writes vectors.txt, the golden frames shared by the C and Python tests.

Run from the repository root: build/venv/bin/python tests/data/wire/generate.py
Each line: NAME KIND key=value ... frame=HEX (the whole frame on the wire, delimiter included).
Floats are given as their IEEE-754 binary32 bits (key_bits=0x...), so both sides compare exactly.
tests/python/test_wire.py checks that this file is what the Python encoder writes, and
tests/c/test_wire.c that the C encoder writes the same bytes and the C decoder reads the fields.
"""
import struct
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "host_tools" / "src"))
from qimu import wire  # noqa: E402

HEADER = """# SPDX-License-Identifier: MIT
# Golden frames of the qimu wire protocol, version 1 (docs/wire-protocol.md).
# Written by tests/data/wire/generate.py; read by tests/c/test_wire.c and tests/python/test_wire.py.
# NAME KIND key=value ... frame=HEX   (KIND: orientation raw status device_info internals unknown
#   error)
"""


def f32_bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def ints(v):
    return ",".join(str(int(x)) for x in v)


def lines():
    half = 1 << 29
    r = 759250125  # round(cos(45 deg) * 2^30)
    orients = [
        ("orientation_identity", 0, 0, (1 << 30, 0, 0, 0), 0),
        ("orientation_yaw90", 1, 1000, (r, 0, 0, r), wire.OFLAG_MAG_USED | wire.OFLAG_REST),
        ("orientation_extremes", 0xFFFF, 0xFFFFFFFF, (-(1 << 31), (1 << 31) - 1, -1, half),
         0xFFFF),
        ("orientation_all_flags", 300, 123456789, (half, -half, half, -half), 0x7F),
    ]
    for name, seq, t, q, flags in orients:
        m = wire.Orientation(q, flags)
        frame = wire.encode_frame(m.TYPE, seq, t, m.pack())
        yield (f"{name} orientation seq={seq} t_us={t} w={q[0]} x={q[1]} y={q[2]} z={q[3]} "
               f"flags={flags} frame={frame.hex()}")
    raw = wire.Raw((12, -34, 32767), (-32768, 0, 16384), (100, -200, 300),
                   0.00106526, 0.000598550, 0.15, wire.RFLAG_MAG_VALID)
    frame = wire.encode_frame(raw.TYPE, 7, 2000, raw.pack())
    m = wire.Raw.unpack(raw.pack())
    yield (f"raw_sample raw seq=7 t_us=2000 gyro={ints(m.gyro)} accel={ints(m.accel)} "
           f"mag={ints(m.mag)} gyro_scale_bits=0x{f32_bits(m.gyro_scale_rad_s):08x} "
           f"accel_scale_bits=0x{f32_bits(m.accel_scale_m_s2):08x} "
           f"mag_scale_bits=0x{f32_bits(m.mag_scale_ut):08x} flags={m.flags} "
           f"frame={frame.hex()}")
    st = wire.Status(1000000, (-1200, 0, 35000), 5, 6, 7, 8, 9)
    frame = wire.encode_frame(st.TYPE, 8, 1000000, st.pack())
    yield (f"status status seq=8 t_us=1000000 sample_rate_mhz={st.sample_rate_mhz} "
           f"bias={ints(st.gyro_bias_urad_s)} accel_rejected=5 mag_rejected=6 "
           f"invalid_samples=7 bus_errors=8 dropped_frames=9 frame={frame.hex()}")
    di = wire.DeviceInfo(0x000100, 1000000, 0, wire.CORE_F32, "MPU-6500")
    frame = wire.encode_frame(di.TYPE, 0, 0, di.pack())
    yield (f"device_info device_info seq=0 t_us=0 library_version={di.library_version} "
           f"sample_rate_mhz={di.sample_rate_mhz} earth_frame={di.earth_frame} core={di.core} "
           f"sensor={di.sensor} frame={frame.hex()}")
    internals = [
        ("internals_typical", 12, 2500000,
         wire.Internals(1234, -4567, 850, 0, 0, (-1200, 350, 87000), 333333, 111111, 20000,
                        -40000, wire.IFLAG_HEADING_VALID)),
        ("internals_extremes", 0xFFFF, 0xFFFFFFFF,
         wire.Internals(-(1 << 15), (1 << 15) - 1, 0xFFFFFFFF, 0, 123456789,
                        (-(1 << 31), (1 << 31) - 1, 0), 0, 0xFFFFFFFF, -(1 << 31), (1 << 31) - 1,
                        0xFFFF)),
    ]
    for name, seq, t, m in internals:
        frame = wire.encode_frame(m.TYPE, seq, t, m.pack())
        yield (f"{name} internals seq={seq} t_us={t} tilt_cdeg={m.tilt_innovation_cdeg} "
               f"heading_cdeg={m.heading_innovation_cdeg} accel_reject_ms={m.accel_reject_ms} "
               f"mag_reject_ms={m.mag_reject_ms} rest_ms={m.rest_ms} "
               f"gyro_lp={ints(m.rest_gyro_lp_urad_s)} tilt_gain={m.tilt_gain_u_per_s} "
               f"heading_gain={m.heading_gain_u_per_s} ref_h={m.mag_ref_h_nt} "
               f"ref_z={m.mag_ref_z_nt} flags={m.flags} frame={frame.hex()}")
    # A type from the future: reported, skipped, never fatal. One is the largest frame.
    # The largest frame has 254 non-zero payload bytes: one full 0xFF COBS block.
    seq, t = 0x0909, 0x01020304
    for last in range(1, 256):
        big = bytes(range(1, 242)) + bytes([last])
        if wire.encode_frame(0xA0, seq, t, big)[0] == 0xFF:
            break
    for name, type_, s, body in (("unknown_small", 0x7F, 9, b"\x01\x00\x02"),
                                 ("unknown_max_nonzero", 0xA0, seq, big)):
        frame = wire.encode_frame(type_, s, t, body)
        yield (f"{name} unknown seq={s} t_us={t} type={type_} body={body.hex()} "
               f"frame={frame.hex()}")
    good = wire.encode_frame(wire.TYPE_ORIENTATION, 1, 1000,
                             wire.Orientation((r, 0, 0, r), 0).pack())
    bad_crc = bytearray(good)
    bad_crc[10] ^= 0x04  # a data byte of the body, not a COBS code byte, stays non-zero
    yield f"error_crc error expect=crc_errors frame={bytes(bad_crc).hex()}"
    yield f"error_truncated error expect=framing_errors frame={good[:-3].hex()}00"  # inside the CRC block
    yield f"error_too_short error expect=too_short frame={wire.cobs_encode(b'123').hex()}00"
    v2 = wire.encode_frame(wire.TYPE_ORIENTATION, 1, 1000,
                           wire.Orientation((r, 0, 0, r), 0).pack(), version=2)
    yield f"error_version error expect=bad_version frame={v2.hex()}"
    short = wire.encode_frame(wire.TYPE_ORIENTATION, 1, 1000, b"\x00" * 17)
    yield f"error_short_body error expect=malformed frame={short.hex()}"
    yield f"error_oversize error expect=oversize frame={'01' * 256}00"


def main():
    out = Path(__file__).with_name("vectors.txt")
    out.write_text(HEADER + "\n".join(lines()) + "\n")


if __name__ == "__main__":
    main()
