# SPDX-License-Identifier: MIT
"""The wire protocol in Python against the golden frames, the C header and the C decoder."""
import random
import re
import runpy
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qimu import wire
from wire_model import REPO, c_decode

VECTORS = REPO / "tests" / "data" / "wire" / "vectors.txt"
WIRE_H = REPO / "lib" / "include" / "qimu" / "wire.h"


def vectors():
    out = []
    for line in VECTORS.read_text().splitlines():
        if line and not line.startswith("#"):
            name, kind, *items = line.split()
            out.append((name, kind, dict(item.split("=", 1) for item in items)))
    return out


def f32(bits):
    return struct.unpack("<f", struct.pack("<I", int(bits, 16)))[0]


def ints(text):
    return tuple(int(v) for v in text.split(","))


def message_of(kind, v):
    if kind == "orientation":
        return wire.Orientation(tuple(int(v[k]) for k in "wxyz"), int(v["flags"]))
    if kind == "raw":
        return wire.Raw(ints(v["gyro"]), ints(v["accel"]), ints(v["mag"]),
                        f32(v["gyro_scale_bits"]), f32(v["accel_scale_bits"]),
                        f32(v["mag_scale_bits"]), int(v["flags"]))
    if kind == "status":
        return wire.Status(int(v["sample_rate_mhz"]), ints(v["bias"]),
                           *(int(v[k]) for k in ("accel_rejected", "mag_rejected",
                                                 "invalid_samples", "bus_errors",
                                                 "dropped_frames")))
    if kind == "internals":
        return wire.Internals(int(v["tilt_cdeg"]), int(v["heading_cdeg"]),
                              *(int(v[k]) for k in ("accel_reject_ms", "mag_reject_ms",
                                                    "rest_ms")),
                              ints(v["gyro_lp"]),
                              *(int(v[k]) for k in ("tilt_gain", "heading_gain", "ref_h",
                                                    "ref_z", "flags")))
    assert kind == "device_info"
    return wire.DeviceInfo(int(v["library_version"]), int(v["sample_rate_mhz"]),
                           int(v["earth_frame"]), int(v["core"]), v["sensor"])


# --- Golden frames -------------------------------------------------------------------------------
def test_vector_file_is_what_the_generator_writes(tmp_path, monkeypatch):
    gen = REPO / "tests" / "data" / "wire" / "generate.py"
    module = runpy.run_path(str(gen))
    text = module["HEADER"] + "\n".join(module["lines"]()) + "\n"
    assert text == VECTORS.read_text(), "run tests/data/wire/generate.py and review the diff"


@pytest.mark.parametrize("name,kind,v", vectors(), ids=[v[0] for v in vectors()])
def test_golden_vector(name, kind, v):
    frame = bytes.fromhex(v["frame"])
    dec = wire.Decoder()
    got = dec.feed(frame)
    if kind == "error":
        assert got == []
        counts = dec.counters.as_dict()
        assert counts.pop(v["expect"]) == 1
        assert set(counts.values()) == {0}
        return
    assert len(got) == 1
    f = got[0]
    assert (f.version, f.seq, f.timestamp_us) == (wire.VERSION, int(v["seq"]), int(v["t_us"]))
    if kind == "unknown":
        body = bytes.fromhex(v["body"])
        assert wire.encode_frame(int(v["type"]), f.seq, f.timestamp_us, body) == frame
        assert (f.type, f.body) == (int(v["type"]), body)
        assert wire.parse(f) is None
        assert dec.counters.unknown_type == 1
        return
    m = message_of(kind, v)
    assert wire.encode_frame(m.TYPE, f.seq, f.timestamp_us, m.pack()) == frame
    assert wire.parse(f) == m


def test_the_largest_frame_is_one_full_cobs_block():
    (v,) = [v for name, _, v in vectors() if name == "unknown_max_nonzero"]
    frame = bytes.fromhex(v["frame"])
    assert len(frame) == wire.MAX_FRAME and frame[0] == 0xFF


# --- Constants agree with the C header ------------------------------------------------------------
def header_defines():
    """Every object-like #define QIMU_WIRE_* of wire.h, evaluated."""
    env = {"QIMU_WIRE_FRAME_SIZE": wire.frame_size}
    out = {}
    for m in re.finditer(r"^#define (QIMU_WIRE_\w+) (.+?)(?:\s*/\*.*)?$", WIRE_H.read_text(), re.M):
        name, expr = m.groups()
        expr = re.sub(r"\b(0x[0-9A-Fa-f]+|\d+)u\b", r"\1", expr)
        out[name] = env[name] = eval(expr, {}, env)  # noqa: S307 (our own header)
    return out


def test_every_constant_of_the_c_header_has_the_same_value_in_python():
    defines = header_defines()
    assert len(defines) > 30
    missing, differ = [], []
    for name, value in defines.items():
        short = name[len("QIMU_WIRE_"):]
        if short.endswith("_FRAME_SIZE"):
            py = wire.frame_size(getattr(wire, short.replace("_FRAME_SIZE", "_BODY_SIZE")))
        elif not hasattr(wire, short):
            missing.append(name)
            continue
        else:
            py = getattr(wire, short)
        if py != value:
            differ.append((name, value, py))
    assert missing == [] and differ == []


def test_crc32c_check_value():
    assert wire.crc32c(b"123456789") == wire.CRC_CHECK == 0xE3069283
    assert wire.crc32c(b"56789", wire.crc32c(b"1234")) == wire.CRC_CHECK


# --- Line mode -----------------------------------------------------------------------------------
def test_line_mode_matches_the_c_text():
    m = wire.Orientation((759250125, 0, -1, -(1 << 30)), 24)
    assert wire.encode_line(m) == b"w:0.707107 x:0.000000 y:0.000000 z:-1.000000 flags:24\r\n"
    ext = wire.Orientation((-(1 << 31), (1 << 31) - 1, 537, -537), 65535)
    assert wire.encode_line(ext) == b"w:-2.000000 x:2.000000 y:0.000001 z:-0.000001 flags:65535\r\n"
    back = wire.parse_line(wire.encode_line(m))
    assert back.flags == 24
    assert max(abs(a - b) for a, b in zip(back.q, m.q)) < 1e-6
    assert wire.parse_line(b"hello\r\n") is None
    assert wire.parse_line(b"w:nan x:0 y:0 z:0\r\n") is None


# --- Property tests ------------------------------------------------------------------------------
bodies = st.binary(max_size=wire.MAX_BODY)
messages = st.lists(st.tuples(st.integers(0, 255), bodies), max_size=20)


def chunked(data, cuts):
    """data split at the given (sorted, deduplicated) positions."""
    cuts = sorted({c % (len(data) + 1) for c in cuts})
    return [data[a:b] for a, b in zip([0, *cuts], [*cuts, len(data)])]


@settings(max_examples=300, deadline=None)
@given(messages, st.lists(st.integers(0, 10_000), max_size=30))
def test_any_frames_in_any_chunking_round_trip(msgs, cuts):
    sent = [(t, b, seq) for seq, (t, b) in enumerate(msgs)]
    data = b"".join(wire.encode_frame(t, seq, 0, b) for t, b, seq in sent)
    dec = wire.Decoder()
    got = [f for piece in chunked(data, cuts) for f in dec.feed(piece)]
    # Known types with a body shorter than version 1 defines are malformed, not delivered.
    want = [(t, b, s) for t, b, s in sent if len(b) >= wire.BODY_SIZES.get(t, 0)]
    assert [(f.type, f.body, f.seq) for f in got] == want
    assert dec.counters.malformed == len(sent) - len(want)
    assert dec.counters.lost == 0 and dec.pending == 0


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=4000))
def test_garbage_never_crashes_and_only_exact_frames_pass(data):
    dec = wire.Decoder()
    for f in dec.feed(data):
        assert wire.encode_frame(f.type, f.seq, f.timestamp_us, f.body) in data


@settings(max_examples=200, deadline=None)
@given(st.lists(bodies, min_size=1, max_size=12), st.data())
def test_damage_never_lets_an_unsent_frame_through(bodies_, data):
    frames = [wire.encode_frame(0x40 + i % 4, i, i, b) for i, b in enumerate(bodies_)]
    stream = bytearray(b"".join(frames))
    for _ in range(data.draw(st.integers(1, 6))):
        kind = data.draw(st.sampled_from(["flip", "drop", "insert", "burst"]))
        at = data.draw(st.integers(0, max(0, len(stream) - 1)))
        if kind == "flip" and stream:
            stream[at] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "drop" and stream:
            del stream[at]
        elif kind == "insert":
            stream.insert(at, data.draw(st.integers(0, 255)))
        else:
            stream[at:at] = data.draw(st.binary(min_size=1, max_size=300))
    dec = wire.Decoder()
    sent = set(frames)
    for f in dec.feed(bytes(stream)):
        assert wire.encode_frame(f.type, f.seq, f.timestamp_us, f.body) in sent


# --- Injected damage: counters, recovery, and the C decoder agreeing ------------------------------
def damaged_stream(n_frames, seed):
    """A stream of orientation frames with one damage every 10 frames, and what must come of it.

    Returns (stream, intact seqs, expected rejected runs). A frame is intact when its bytes and
    the delimiter before it are untouched and nothing was inserted between them.
    """
    rnd = random.Random(seed)
    enc = wire.Encoder()
    out = bytearray(b"\x00")
    intact, rejected = [], 0
    k = 0
    while k < n_frames:
        frame = bytearray(enc.encode(wire.Orientation((rnd.getrandbits(31), 0, -k, k), k & 0x7F),
                                     k * 1000))
        if k % 10 != 5 or k == n_frames - 1:
            out += frame
            intact.append(k)
            k += 1
            continue
        kind = rnd.choice(["flip", "drop", "insert", "burst", "merge", "split"])
        at = rnd.randrange(len(frame) - 1)
        if kind == "flip":
            bit = 1 << rnd.randrange(8)
            if frame[at] ^ bit == 0:
                bit = 1 if bit == 0x80 else bit << 1
            frame[at] ^= bit
            rejected += 1
        elif kind == "drop":
            del frame[at]
            rejected += 1
        elif kind == "insert":
            frame.insert(at, rnd.randrange(1, 256))
            rejected += 1
        elif kind == "split":
            # A zero inside (not before the first byte, which would only be an extra
            # delimiter): two runs, each rejected.
            frame.insert(max(at, 1), 0)
            rejected += 2
        elif kind == "burst":
            burst = bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 400)))
            pieces = burst.split(b"\x00")
            # Zero-separated runs of the burst are each rejected; the last one merges with the
            # frame after it, which is lost with it (one rejected run) -- unless the burst ends
            # with a zero, which delimits it, and the frame arrives.
            rejected += sum(1 for p in pieces[:-1] if p)
            if pieces[-1]:
                rejected += 1
            else:
                intact.append(k)
            frame[0:0] = burst
        else:  # merge: the delimiter dropped, the next frame is swallowed too
            del frame[-1]
            k += 1
            frame += enc.encode(wire.Orientation((1 << 30, 0, 0, 0), 0), k * 1000)
            rejected += 1
        out += frame
        k += 1
    return bytes(out), intact, rejected


@pytest.mark.parametrize("seed", range(4))
def test_injected_damage_is_counted_exactly_and_every_intact_frame_recovered(seed):
    n = 5000
    stream, intact, rejected = damaged_stream(n, seed)
    truncated_tail = wire.encode_frame(wire.TYPE_ORIENTATION, n, 0, bytes(18))[:20]
    stream += truncated_tail
    dec = wire.Decoder()
    got = []
    for piece in chunked(stream, random.Random(seed).sample(range(len(stream)), 500)):
        got += dec.feed(piece)
    assert [f.seq for f in got] == intact
    for f in got:
        assert wire.parse(f).flags == f.seq & 0x7F
    c = dec.counters
    assert c.frames == len(intact)
    assert c.lost == n - len(intact)
    assert dec.pending == len(truncated_tail)
    dec.flush()
    assert c.truncated == 1
    assert c.rejected == rejected + 1
    # The C decoder sees the same stream the same way (it has no end-of-stream count).
    c_frames, c_counts = c_decode(stream)
    assert [s for s, *_ in c_frames] == intact
    py = c.as_dict()
    py.pop("truncated")
    assert c_counts == py


def test_bad_version_and_unknown_type_are_skipped_not_fatal():
    enc = wire.Encoder()
    data = (wire.encode_frame(1, 0, 0, bytes(18), version=2)
            + wire.encode_frame(0x99, 1, 0, b"future")
            + enc.encode(wire.Orientation((1 << 30, 0, 0, 0)), 5))
    dec = wire.Decoder()
    got = dec.feed(data)
    assert [f.type for f in got] == [0x99, wire.TYPE_ORIENTATION]
    assert (dec.counters.bad_version, dec.counters.unknown_type) == (1, 1)
    c_frames, c_counts = c_decode(data)
    assert [t for _, t, *_ in c_frames] == [0x99, wire.TYPE_ORIENTATION]
    assert c_counts["bad_version"] == 1 and c_counts["unknown_type"] == 1


def test_euler_angles_follow_the_conventions():
    import math
    h = math.sqrt(0.5)
    assert wire.euler_zyx_deg((h, 0, 0, h)) == pytest.approx((90, 0, 0))
    assert wire.euler_zyx_deg((h, h, 0, 0)) == pytest.approx((0, 0, 90))
    yaw, pitch, roll = wire.euler_zyx_deg((h, 0, h, 0))
    assert (pitch, roll) == pytest.approx((90, 0))
