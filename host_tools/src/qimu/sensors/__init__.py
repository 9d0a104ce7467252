# SPDX-License-Identifier: MIT
"""Register maps of the IMUs `qimu capture` reads, in Python.

The same parts, registers and scale factors as the C drivers in ports/sensors/ (a test parses the
C sources and compares). A part is described by data: registers, full-scale tables, rates. The
register traffic itself (probe, configure, read a sample) is a list of steps that the caller
runs over its own bus, so this package does no I/O and is tested without hardware.

    part = PARTS["mpu6050"]
    cfg = part.config(rate_hz=100, gyro_range_dps=2000, accel_range_g=16)
    for step in cfg.setup: ...            # write step.reg = step.value, then wait step.delay_us
    gyro_rad_s, accel_m_s2, temp_c = cfg.convert(part.decode(data_bytes))
"""
import math
from dataclasses import dataclass
from typing import Any, Optional, Protocol, Sequence

# One sample as a part's registers give it: ((gx, gy, gz), (ax, ay, az), temperature) in LSB.
Triple = tuple[int, int, int]
RawSample = tuple[Triple, Triple, int]

STANDARD_GRAVITY_M_S2 = 9.80665  # lib/include/qimu/conventions.h QIMU_STANDARD_GRAVITY_M_S2
RAD_PER_DEG = math.pi / 180.0
WHO_AM_I = 0x75  # the identity register of the InvenSense parts
ADDRESSES = (0x68, 0x69)  # 7-bit addresses of the InvenSense parts (address pin low, high)
RATE_TOLERANCE = 0.05     # a part runs at its rate nearest the request, if this close


class ConfigError(ValueError):
    """A rate or full scale the part does not have (a one-line message naming what it has)."""


@dataclass(frozen=True)
class Range:
    """One full-scale setting: +-full_scale in the datasheet unit (deg/s or g), the value of the
    register field that selects it and the sensitivity in LSB per unit; milli_per_lsb when the
    datasheet gives it as milli-units per LSB instead (mdps/LSB, mg/LSB), so that the scale is
    computed as the C driver does."""

    full_scale: float
    code: int
    lsb_per_unit: float
    milli_per_lsb: float = 0.0

    def si_per_lsb(self, si_per_unit: float) -> float:
        if self.milli_per_lsb:
            return self.milli_per_lsb * 1e-3 * si_per_unit
        return si_per_unit / self.lsb_per_unit

    def sensitivity(self, unit: str) -> str:
        if self.milli_per_lsb:
            return f"{self.milli_per_lsb:g} m{unit} per LSB"
        return f"{self.lsb_per_unit:g} LSB per {unit}"


@dataclass(frozen=True)
class Step:
    """Write value to register reg, then wait delay_us. verify: read it back afterwards."""

    reg: int
    value: int
    delay_us: int = 0
    verify: bool = True
    addr: Optional[int] = None  # another chip beside the part (its magnetometer); None: the part


class MagChip(Protocol):
    """A magnetometer chip read beside a part (lsm6dsox.LIS3MDL)."""

    title: str
    rate_hz: float
    range_ut: float
    ut_per_lsb: float
    read_reg: int
    read_len: int
    address: int

    def __init__(self, address: int) -> None: ...

    def setup_steps(self) -> "list[Step]": ...

    def decode(self, data: bytes) -> Optional[Triple]: ...


@dataclass(frozen=True)
class Config:
    """A part set up for one rate and full scale: the register writes and the conversion."""

    part: "Part"
    rate_hz: float
    gyro: Range
    accel: Range
    setup: "tuple[Step, ...]"  # in order
    mag: Optional[MagChip] = None  # the magnetometer chip read beside the part, at its address

    @property
    def gyro_rad_s_per_lsb(self) -> float:
        return self.gyro.si_per_lsb(RAD_PER_DEG)

    @property
    def accel_m_s2_per_lsb(self) -> float:
        return self.accel.si_per_lsb(STANDARD_GRAVITY_M_S2)

    @property
    def gyro_range_rad_s(self) -> float:
        return self.gyro.full_scale * RAD_PER_DEG

    @property
    def accel_range_m_s2(self) -> float:
        return self.accel.full_scale * STANDARD_GRAVITY_M_S2

    def convert(self, raw: RawSample) -> "tuple[tuple[float, ...], tuple[float, ...], float]":
        """(gyro xyz, accel xyz, temperature) in LSB -> (rad/s tuple, m/s^2 tuple, degC)."""
        g, a, temp = raw
        sg, sa = self.gyro_rad_s_per_lsb, self.accel_m_s2_per_lsb
        return (tuple(v * sg for v in g), tuple(v * sa for v in a),
                self.part.temperature_c(temp))


def _fmt(x):
    return f"{x:g}"


class Part:
    """A supported IMU. Subclasses fill in the class attributes and the three methods."""

    name: str = ""       # --sensor name (the C driver's name)
    aliases: "tuple[str, ...]" = ()  # other names accepted for it
    title: str = ""      # as the datasheet spells it
    datasheet: str = ""
    who_am_i: int = 0    # value of WHO_AM_I
    who_am_i_reg: int = WHO_AM_I  # the register that holds it
    addresses: "tuple[int, ...]" = ADDRESSES  # 7-bit addresses it answers at (pin low, high)
    status_reg: int = 0  # register whose data_ready_mask bit says a new sample is ready
    data_ready_mask: int = 0
    data_reg: int = 0    # first register of the burst read of one sample
    data_len: int = 0
    gyro_ranges: "tuple[Range, ...]" = ()   # deg/s
    accel_ranges: "tuple[Range, ...]" = ()  # g
    mag: Optional[MagChip] = None  # a magnetometer chip read beside the part, or None

    odr_codes: Optional["dict[float, int]"] = None  # {rate [Hz]: register code}, for a part
    #                                                  with a table of rates

    def rate_setting(self, rate_hz: float) -> "tuple[float, Any]":
        """(actual rate, register settings) for a requested rate; ConfigError if it has none.
        With a table: its rate nearest the request, if within RATE_TOLERANCE (as in C)."""
        if not rate_hz > 0:
            raise ConfigError(f"rate must be positive, not {rate_hz:g}")
        assert self.odr_codes is not None  # a part without a table overrides this method
        rate = min(self.odr_codes, key=lambda r: abs(r - rate_hz))
        if abs(rate - rate_hz) > RATE_TOLERANCE * rate_hz:
            raise ConfigError(f"{self.title} has no rate within {RATE_TOLERANCE:.0%} of "
                              f"{rate_hz:g} Hz (it has "
                              + ", ".join(f"{r:g}" for r in sorted(self.odr_codes)) + ")")
        return rate, self.odr_codes[rate]

    def setup_steps(self, rate_setting: Any, gyro: Range, accel: Range) -> "list[Step]":
        """The register writes that reset the part and configure it, data-ready pin included."""
        raise NotImplementedError

    def decode(self, data: bytes) -> RawSample:
        """The bytes of one burst read -> ((gx, gy, gz), (ax, ay, az), temperature) in LSB."""
        raise NotImplementedError

    TEMP_LSB_PER_C = 1.0  # temperature = raw / TEMP_LSB_PER_C + TEMP_OFFSET_C
    TEMP_OFFSET_C = 0.0

    def temperature_c(self, raw: float) -> float:
        return raw / self.TEMP_LSB_PER_C + self.TEMP_OFFSET_C

    def rates(self) -> "list[float]":
        """The rates (Hz) the part offers, highest first."""
        return sorted(self.odr_codes or (), reverse=True)

    def invalid(self, raw: RawSample) -> bool:
        """Whether the part marks this sample as no measurement."""
        return False

    def data_ready(self, status: int) -> bool:
        return bool(status & self.data_ready_mask)

    def _range(self, table: "Sequence[Range]", value: float, what: str, unit: str) -> Range:
        for r in table:
            if math.isclose(r.full_scale, value, rel_tol=1e-9):
                return r
        have = ", ".join(_fmt(r.full_scale) for r in sorted(table, key=lambda r: r.full_scale))
        raise ConfigError(f"{self.title} has no {what} range of {_fmt(value)} {unit} "
                          f"(it has {have})")

    def config(self, rate_hz: float, gyro_range_dps: float, accel_range_g: float,
               mag_address: Optional[int] = None) -> Config:
        """The configuration for a rate [Hz] and full scales in the datasheet units (+-deg/s,
        +-g), as `qimu capture --rate --gyro-range --accel-range` give them."""
        gyro = self._range(self.gyro_ranges, gyro_range_dps, "gyro", "deg/s")
        accel = self._range(self.accel_ranges, accel_range_g, "accel", "g")
        actual, setting = self.rate_setting(rate_hz)
        steps = list(self.setup_steps(setting, gyro, accel))
        mag: Optional[MagChip] = None
        if self.mag is not None:
            # The magnetometer first: it is running when the part's first sample comes.
            mag = type(self.mag)(mag_address or self.mag.address)
            steps = mag.setup_steps() + steps
        return Config(self, actual, gyro, accel, tuple(steps), mag)


def be16(data: bytes, i: int) -> int:
    """The signed 16-bit big-endian value at data[i], data[i + 1]."""
    v = (data[i] << 8) | data[i + 1]
    return v - 0x10000 if v & 0x8000 else v


from qimu.sensors import icm42688, lsm6dsox, mpu6050  # noqa: E402  (they use the base above)

_ALL: "tuple[Part, ...]" = (mpu6050.MPU6050(), mpu6050.MPU6500(), icm42688.ICM42688P(),
                           lsm6dsox.LSM6DSOX(), lsm6dsox.LSM6DSOXWithLIS3MDL())
PARTS: "dict[str, Part]" = {p.name: p for p in _ALL}
# Names and aliases.
NAMES: "dict[str, Part]" = {n: p for p in PARTS.values() for n in (p.name, *p.aliases)}


def identify(who_am_i: int, reg: int = WHO_AM_I) -> Optional[Part]:
    """The part whose identity register reg holds the value who_am_i, or None (a part with a
    magnetometer beside it identifies as the part alone)."""
    for p in PARTS.values():
        if p.who_am_i_reg == reg and p.who_am_i == who_am_i and p.mag is None:
            return p
    return None


def probe_plan(address: Optional[int] = None) -> "list[tuple[int, int]]":
    """(address, identity register) pairs to read, in order: the addresses of every part (or
    the one given), each with the identity registers of the parts that answer there."""
    plan: "list[tuple[int, int]]" = []
    for p in (p for p in PARTS.values() if p.mag is None):
        for a in p.addresses if address is None else (address,):
            if address is not None or a in p.addresses:
                if (a, p.who_am_i_reg) not in plan:
                    plan.append((a, p.who_am_i_reg))
    return plan
