# SPDX-License-Identifier: MIT
"""The orientation stream (docs/wire-protocol.md): frame encoder and streaming decoder.

The same protocol as lib/include/qimu/wire.h; a test checks that the constants agree.
A frame on the wire is COBS(header | body | CRC-32C) + b"\\x00", little-endian fields, header
`version u8 | type u8 | seq u16 | timestamp_us u32`.
"""
import math
import struct
from dataclasses import dataclass, fields
from typing import Any, Optional, Sequence, Union

# --- Protocol constants (the same names as in wire.h, without the QIMU_WIRE_ prefix) ---------
VERSION = 1
DELIMITER = 0x00
HEADER_SIZE = 8
CRC_SIZE = 4
MAX_PAYLOAD = 254
MAX_BODY = 242
MAX_FRAME = 256
CRC_INIT = 0xFFFFFFFF
CRC_POLY_REFLECTED = 0x82F63B78
CRC_XOROUT = 0xFFFFFFFF
CRC_CHECK = 0xE3069283

TYPE_ORIENTATION = 0x01
TYPE_RAW = 0x02
TYPE_STATUS = 0x03
TYPE_DEVICE_INFO = 0x04
TYPE_INTERNALS = 0x05

ORIENTATION_BODY_SIZE = 18
RAW_BODY_SIZE = 32
STATUS_BODY_SIZE = 36
DEVICE_INFO_BODY_SIZE = 28
INTERNALS_BODY_SIZE = 46
SENSOR_NAME_SIZE = 16
LINE_MAX = 64

OFLAG_INITIALISING = 1 << 0
OFLAG_ACCEL_REJECTED = 1 << 1
OFLAG_MAG_REJECTED = 1 << 2
OFLAG_MAG_USED = 1 << 3
OFLAG_REST = 1 << 4
OFLAG_INPUT_INVALID = 1 << 5
OFLAG_GYRO_SATURATED = 1 << 6
RFLAG_MAG_VALID = 1 << 0
RFLAG_SATURATED = 1 << 1
IFLAG_HEADING_VALID = 1 << 0
CORE_NONE = 0
CORE_F32 = 1
CORE_Q30 = 2

OFLAG_NAMES = {
    OFLAG_INITIALISING: "init",
    OFLAG_ACCEL_REJECTED: "acc-rej",
    OFLAG_MAG_REJECTED: "mag-rej",
    OFLAG_MAG_USED: "mag",
    OFLAG_REST: "rest",
    OFLAG_INPUT_INVALID: "invalid",
    OFLAG_GYRO_SATURATED: "gyro-sat",
}
TYPE_NAMES = {
    TYPE_ORIENTATION: "orientation",
    TYPE_RAW: "raw",
    TYPE_STATUS: "status",
    TYPE_DEVICE_INFO: "device_info",
    TYPE_INTERNALS: "internals",
}
EARTH_FRAMES = ("ENU", "NED", "NWU")
CORES = {CORE_NONE: "none", CORE_F32: "f32", CORE_Q30: "q30"}
Q30_ONE = 1 << 30


def frame_size(body_size: int) -> int:
    """Bytes on the wire of a frame with a body of body_size bytes (COBS byte and delimiter)."""
    return body_size + HEADER_SIZE + CRC_SIZE + 2


# --- CRC-32C -----------------------------------------------------------------------------------
def _crc_table():
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ CRC_POLY_REFLECTED if c & 1 else c >> 1
        table.append(c)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc32c(data: bytes, crc: int = 0) -> int:
    """CRC-32C (Castagnoli) of data; pass a previous result as crc to continue."""
    c = crc ^ CRC_XOROUT
    table = _CRC_TABLE
    for b in data:
        c = table[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ CRC_XOROUT


# --- COBS (Cheshire and Baker, IEEE/ACM Trans. Networking 7(2), 1999) ---------------------------
def cobs_encode(data: bytes) -> bytes:
    """COBS of data, without the delimiter. Blocks of at most 254 non-zero bytes."""
    out = bytearray()
    for i, run in enumerate(bytes(data).split(b"\x00")):
        last = i == data.count(0)
        while len(run) >= 254 and not (last and len(run) == 254):
            out.append(0xFF)
            out += run[:254]
            run = run[254:]
        out.append(len(run) + 1)
        out += run
    return bytes(out)


def cobs_decode(data: bytes) -> Optional[bytes]:
    """Inverse of cobs_encode; None when data is not valid COBS (truncated or zero inside)."""
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            return None
        end = i + code
        if end > n:
            return None
        out += data[i + 1 : end]
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# --- Messages ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Frame:
    """A decoded frame: header fields and the raw body bytes."""

    version: int
    type: int
    seq: int
    timestamp_us: int
    body: bytes


@dataclass(frozen=True)
class Orientation:
    """Orientation: q_raw (w, x, y, z) Q2.30 maps the sensor frame to the earth frame."""

    q_raw: "tuple[int, ...]"
    flags: int = 0
    TYPE = TYPE_ORIENTATION

    @property
    def q(self) -> "tuple[float, ...]":
        return tuple(v / Q30_ONE for v in self.q_raw)

    def pack(self) -> bytes:
        return struct.pack("<4iH", *self.q_raw, self.flags)

    @classmethod
    def unpack(cls, body: bytes) -> "Orientation":
        v = struct.unpack_from("<4iH", body)
        return cls(v[:4], v[4])

    @classmethod
    def from_float(cls, q: "Sequence[float]", flags: int = 0) -> "Orientation":
        """From float components, rounded to nearest and saturated to the Q2.30 range."""
        lo, hi = -(1 << 31), (1 << 31) - 1
        return cls(tuple(min(hi, max(lo, round(c * Q30_ONE))) for c in q), flags)


@dataclass(frozen=True)
class Raw:
    """Raw sample in sensor LSB (gyro, accel, mag: 3 ints each) and scales in SI per LSB."""

    gyro: tuple
    accel: tuple
    mag: tuple
    gyro_scale_rad_s: float
    accel_scale_m_s2: float
    mag_scale_ut: float
    flags: int = 0
    TYPE = TYPE_RAW

    def pack(self) -> bytes:
        return struct.pack(
            "<9h3fH", *self.gyro, *self.accel, *self.mag, self.gyro_scale_rad_s,
            self.accel_scale_m_s2, self.mag_scale_ut, self.flags,
        )

    @classmethod
    def unpack(cls, body: bytes) -> "Raw":
        v = struct.unpack_from("<9h3fH", body)
        return cls(v[0:3], v[3:6], v[6:9], v[9], v[10], v[11], v[12])


@dataclass(frozen=True)
class Status:
    """Status / health counters."""

    sample_rate_mhz: int
    gyro_bias_urad_s: tuple
    accel_rejected: int = 0
    mag_rejected: int = 0
    invalid_samples: int = 0
    bus_errors: int = 0
    dropped_frames: int = 0
    TYPE = TYPE_STATUS

    def pack(self) -> bytes:
        return struct.pack(
            "<I3i5I", self.sample_rate_mhz, *self.gyro_bias_urad_s, self.accel_rejected,
            self.mag_rejected, self.invalid_samples, self.bus_errors, self.dropped_frames,
        )

    @classmethod
    def unpack(cls, body: bytes) -> "Status":
        v = struct.unpack_from("<I3i5I", body)
        return cls(v[0], v[1:4], *v[4:])


@dataclass(frozen=True)
class DeviceInfo:
    """Device information: library version, configured rate, earth frame, core, sensor name."""

    library_version: int
    sample_rate_mhz: int
    earth_frame: int
    core: int
    sensor: str
    TYPE = TYPE_DEVICE_INFO

    def pack(self) -> bytes:
        name = self.sensor.encode("ascii")[:SENSOR_NAME_SIZE]
        return struct.pack(
            "<IIBBxx16s", self.library_version, self.sample_rate_mhz, self.earth_frame,
            self.core, name,
        )

    @classmethod
    def unpack(cls, body: bytes) -> "DeviceInfo":
        v = struct.unpack_from("<IIBBxx16s", body)
        return cls(v[0], v[1], v[2], v[3], v[4].split(b"\x00", 1)[0].decode("ascii", "replace"))

    @property
    def version_string(self) -> str:
        v = self.library_version
        return f"{v >> 16}.{(v >> 8) & 0xFF}.{v & 0xFF}"


@dataclass(frozen=True)
class Internals:
    """Filter internals in the wire's integer units (docs/wire-protocol.md, 0x05); the
    properties give them in SI units (rad, s, rad/s, 1/s, uT)."""

    tilt_innovation_cdeg: int
    heading_innovation_cdeg: int
    accel_reject_ms: int
    mag_reject_ms: int
    rest_ms: int
    rest_gyro_lp_urad_s: tuple
    tilt_gain_u_per_s: int
    heading_gain_u_per_s: int
    mag_ref_h_nt: int
    mag_ref_z_nt: int
    flags: int = 0
    TYPE = TYPE_INTERNALS
    _FORMAT = "<hh3I3i2I2iH"

    def pack(self) -> bytes:
        return struct.pack(
            self._FORMAT, self.tilt_innovation_cdeg, self.heading_innovation_cdeg,
            self.accel_reject_ms, self.mag_reject_ms, self.rest_ms, *self.rest_gyro_lp_urad_s,
            self.tilt_gain_u_per_s, self.heading_gain_u_per_s, self.mag_ref_h_nt,
            self.mag_ref_z_nt, self.flags,
        )

    @classmethod
    def unpack(cls, body: bytes) -> "Internals":
        v = struct.unpack_from(cls._FORMAT, body)
        return cls(v[0], v[1], v[2], v[3], v[4], v[5:8], v[8], v[9], v[10], v[11], v[12])

    @property
    def heading_valid(self) -> bool:
        return bool(self.flags & IFLAG_HEADING_VALID)

    @property
    def tilt_innovation_rad(self) -> float:
        return math.radians(self.tilt_innovation_cdeg / 100)

    @property
    def heading_innovation_rad(self) -> float:
        return math.radians(self.heading_innovation_cdeg / 100)

    @property
    def accel_reject_s(self) -> float:
        return self.accel_reject_ms / 1000

    @property
    def mag_reject_s(self) -> float:
        return self.mag_reject_ms / 1000

    @property
    def rest_s(self) -> float:
        return self.rest_ms / 1000

    @property
    def rest_gyro_lp_rad_s(self) -> "tuple[float, ...]":
        return tuple(v * 1e-6 for v in self.rest_gyro_lp_urad_s)

    @property
    def tilt_gain_per_s(self) -> float:
        return self.tilt_gain_u_per_s * 1e-6

    @property
    def heading_gain_per_s(self) -> float:
        return self.heading_gain_u_per_s * 1e-6

    @property
    def mag_ref_ut(self) -> "tuple[float, float]":
        """Learned field reference (horizontal, vertical up) [uT]."""
        return self.mag_ref_h_nt * 1e-3, self.mag_ref_z_nt * 1e-3


Message = Union[Orientation, Raw, Status, DeviceInfo, Internals]
MESSAGES: "dict[int, Any]" = {m.TYPE: m for m in (Orientation, Raw, Status, DeviceInfo, Internals)}
BODY_SIZES = {
    TYPE_ORIENTATION: ORIENTATION_BODY_SIZE,
    TYPE_RAW: RAW_BODY_SIZE,
    TYPE_STATUS: STATUS_BODY_SIZE,
    TYPE_DEVICE_INFO: DEVICE_INFO_BODY_SIZE,
    TYPE_INTERNALS: INTERNALS_BODY_SIZE,
}


def parse(frame: Frame) -> Optional[Message]:
    """The message of a frame (Orientation, Raw, Status, DeviceInfo, Internals), or None for an
    unknown type."""
    cls = MESSAGES.get(frame.type)
    return None if cls is None else cls.unpack(frame.body)


# --- Encoding ------------------------------------------------------------------------------------
def encode_frame(type_: int, seq: int, timestamp_us: int, body: bytes,
                 version: int = VERSION) -> bytes:
    """One frame on the wire: COBS(header | body | CRC-32C) + delimiter."""
    if len(body) > MAX_BODY:
        raise ValueError(f"body of {len(body)} bytes is longer than {MAX_BODY}")
    payload = struct.pack("<BBHI", version, type_, seq & 0xFFFF, timestamp_us & 0xFFFFFFFF) + body
    payload += struct.pack("<I", crc32c(payload))
    return cobs_encode(payload) + b"\x00"


class Encoder:
    """A sender: numbers its frames from 0 (wrapping at 2^16)."""

    def __init__(self, seq=0):
        self.seq = seq

    def encode(self, message: "Message", timestamp_us: int) -> bytes:
        data = encode_frame(message.TYPE, self.seq, timestamp_us, message.pack())
        self.seq = (self.seq + 1) & 0xFFFF
        return data


# --- Decoding ------------------------------------------------------------------------------------
@dataclass
class Counters:
    """The same counters as qimu_wire_counters, plus truncated (a partial frame at the end)."""

    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    oversize: int = 0
    too_short: int = 0
    bad_version: int = 0
    unknown_type: int = 0
    malformed: int = 0
    lost: int = 0
    truncated: int = 0

    @property
    def rejected(self) -> int:
        """Byte runs rejected for damage of any kind."""
        return (self.crc_errors + self.framing_errors + self.oversize + self.too_short
                + self.malformed + self.truncated)

    def as_dict(self) -> "dict[str, int]":
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Decoder:
    """Streaming decoder: feed() bytes as they arrive, get the good frames back.

    Rejects everything damaged (and counts why), resynchronizes at the next delimiter, and
    counts frames missing from the sequence numbers in counters.lost.
    """

    def __init__(self):
        self.counters = Counters()
        self._partial = bytearray()
        self._discarding = False
        self._next_seq = None

    @property
    def pending(self) -> int:
        """Bytes of an unfinished frame held back."""
        return len(self._partial)

    def reset_sequence(self) -> None:
        """Forget the last sequence number (after reopening a port: the gap is not a loss)."""
        self._next_seq = None

    def feed(self, data: bytes) -> "list[Frame]":
        """Decode data; returns the list of good frames completed by it."""
        if 0 not in data:
            self._append(data)
            return []
        pieces = data.split(b"\x00")
        self._append(pieces[0])
        first = bytes(self._partial) if not self._discarding else None
        frames: "list[Frame]" = []
        self._end(first, frames)
        for piece in pieces[1:-1]:
            self._end(piece, frames)
        self._partial = bytearray()
        self._discarding = False
        self._append(pieces[-1])
        return frames

    def flush(self) -> None:
        """End of stream: a partial frame left over is counted as truncated."""
        if self._partial or self._discarding:
            self.counters.truncated += 1
        self._partial = bytearray()
        self._discarding = False

    def _append(self, data):
        if self._discarding or not data:
            return
        if len(self._partial) + len(data) > MAX_FRAME - 1:
            self.counters.oversize += 1
            self._discarding = True
            self._partial = bytearray()
        else:
            self._partial += data

    def _end(self, run, frames):
        c = self.counters
        if run is None:  # oversize, already counted
            return
        n = len(run)
        if n == 0:
            return  # back-to-back delimiters
        if n > MAX_FRAME - 1:
            c.oversize += 1
            return
        payload = cobs_decode(run)
        if payload is None:
            c.framing_errors += 1
            return
        n = len(payload)
        if n < HEADER_SIZE + CRC_SIZE:
            c.too_short += 1
            return
        if crc32c(payload[:-CRC_SIZE]) != int.from_bytes(payload[-CRC_SIZE:], "little"):
            c.crc_errors += 1
            return
        if payload[0] != VERSION:
            c.bad_version += 1
            return
        type_ = payload[1]
        seq, timestamp_us = struct.unpack_from("<HI", payload, 2)
        if self._next_seq is not None:
            c.lost += (seq - self._next_seq) & 0xFFFF
        self._next_seq = (seq + 1) & 0xFFFF
        body = payload[HEADER_SIZE:-CRC_SIZE]
        known = BODY_SIZES.get(type_)
        if known is None:
            c.unknown_type += 1
        elif len(body) < known:
            c.malformed += 1
            return
        c.frames += 1
        frames.append(Frame(payload[0], type_, seq, timestamp_us, body))


def decode_all(data: bytes) -> "tuple[list[Frame], Counters]":
    """Every good frame of a complete recording (a partial frame at its end counts as
    truncated), and the decoder's counters."""
    dec = Decoder()
    frames = dec.feed(data)
    dec.flush()
    return frames, dec.counters


# --- Line mode (secondary) -----------------------------------------------------------------------
def encode_line(orientation: Orientation) -> bytes:
    """The line mode text of an orientation, as qimu_wire_line_orientation writes it."""
    parts = []
    for label, raw in zip("wxyz", orientation.q_raw):
        micro = (abs(raw) * 1000000 + (1 << 29)) >> 30
        sign = "-" if raw < 0 and micro else ""
        parts.append(f"{label}:{sign}{micro // 1000000}.{micro % 1000000:06d}")
    parts.append(f"flags:{orientation.flags}")
    return (" ".join(parts) + "\r\n").encode("ascii")


def parse_line(line: bytes) -> Optional[Orientation]:
    """An Orientation from one line-mode line, or None when the line is not one."""
    try:
        text = line.decode("ascii").strip()
        values = dict(item.split(":", 1) for item in text.replace(",", " ").split())
        q = [float(values[k]) for k in "wxyz"]
        flags = int(values.get("flags", "0"))
    except (UnicodeDecodeError, ValueError, KeyError):
        return None
    if not all(math.isfinite(c) for c in q):
        return None
    return Orientation.from_float(q, flags)


# --- Helpers for views -------------------------------------------------------------------------------
def euler_zyx_deg(q: "Sequence[float]") -> "tuple[float, float, float]":
    """Yaw, pitch, roll [deg] of a quaternion (w, x, y, z), ZYX convention (conventions.h)."""
    w, x, y, z = q
    norm = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    s = max(-1.0, min(1.0, 2.0 * (w * y - x * z)))
    pitch = math.asin(s)
    if abs(s) >= 1.0 - 1e-12:
        # Gimbal lock: conventions.h puts the whole combined angle into yaw, roll = 0.
        yaw = -2.0 * math.atan2(x, w) * (1.0 if s > 0 else -1.0)
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        return math.degrees(yaw), math.degrees(pitch), 0.0
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def flag_names(flags: int) -> str:
    """Short names of the set orientation flags, e.g. 'init mag'; unknown bits as 0x.."""
    names = [name for bit, name in OFLAG_NAMES.items() if flags & bit]
    rest = flags & ~sum(OFLAG_NAMES)
    if rest:
        names.append(f"0x{rest:04x}")
    return " ".join(names) or "-"
