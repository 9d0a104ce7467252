# SPDX-License-Identifier: MIT
"""ST LSM6DSOX (accelerometer and gyroscope), optionally with an ST LIS3MDL magnetometer.

Source: datasheet DS13140 rev 3: table 2 (sensitivities: gyro 4.375, 8.75, 17.5, 35, 70
mdps/LSB at +-125 ... +-2000 deg/s; accel 0.061, 0.122, 0.244, 0.488 mg/LSB at +-2 ... +-16 g),
table 3 (temperature: 256 LSB/degC, 0 LSB at 25 degC), table 4 (turn-on time 35 ms), section 9
(registers by name: CTRL1_XL, CTRL2_G, CTRL3_C, COUNTER_BDR_REG1, INT1_CTRL, STATUS_REG,
OUT_TEMP_L ... OUTZ_H_A). Outputs are little-endian.
"""
from typing import Optional

from qimu.sensors import Part, Range, RawSample, Step, Triple

COUNTER_BDR_REG1 = 0x0B  # DATAREADY_PULSED [7]
INT1_CTRL = 0x0D         # INT1_DRDY_G [1], INT1_DRDY_XL [0]
WHO_AM_I = 0x0F
CTRL1_XL = 0x10          # ODR_XL [7:4], FS_XL [3:2]
CTRL2_G = 0x11           # ODR_G [7:4], FS_G [3:2], FS_125 [1]
CTRL3_C = 0x12           # BDU [6], IF_INC [2], SW_RESET [0]
STATUS_REG = 0x1E        # TDA [2], GDA [1], XLDA [0]; GDA clears when the gyro outputs are read
OUT_TEMP_L = 0x20        # temperature, gyro x y z, accel x y z: 16 bit little endian each
OUTX_L_G = 0x22
OUTX_L_A = 0x28

WHO_AM_I_VALUE = 0x6C
DATA_BYTES = 14
STATUS_GDA = 0x02
STATUS_XLDA = 0x01
CTRL3_SW_RESET = 0x01
CTRL3_IF_INC = 0x04
CTRL3_BDU = 0x40
DATAREADY_PULSED = 0x80  # COUNTER_BDR_REG1: 75 us data-ready pulses
FS_125 = 0x02            # CTRL2_G: +-125 deg/s, whatever FS_G says
ADDRESSES = (0x6A, 0x6B)  # SA0 low, high

# LIS3MDL (its own address)
LIS3MDL_WHO_AM_I = 0x0F
LIS3MDL_CTRL_REG1 = 0x20   # TEMP_EN 7, OM 6:5, DO 4:2, FAST_ODR 1, ST 0
LIS3MDL_CTRL_REG2 = 0x21   # FS 6:5, REBOOT 3, SOFT_RST 2
LIS3MDL_CTRL_REG3 = 0x22   # MD 1:0 (0: continuous)
LIS3MDL_CTRL_REG4 = 0x23   # OMZ 3:2
LIS3MDL_CTRL_REG5 = 0x24   # BDU 6
LIS3MDL_STATUS_REG = 0x27  # ZYXDA 3
LIS3MDL_OUT_X_L = 0x28
LIS3MDL_AUTO_INC = 0x80
LIS3MDL_WHO_AM_I_VALUE = 0x3D
LIS3MDL_ZYXDA = 0x08
LIS3MDL_LSB_PER_GAUSS_4 = 6842.0
LIS3MDL_RESET_WAIT_US = 1000
LIS3MDL_ADDRESSES = (0x1C, 0x1E)  # SA1 low, high
LIS3MDL_RATE_HZ = 80.0            # DO = 7
UT_PER_GAUSS = 100.0

RESET_WAIT_US = 1000     # SW_RESET clears itself within 50 us
START_WAIT_US = 35000    # turn-on time (table 4)


def _range(full_scale, code, milli_per_lsb):
    return Range(full_scale, code, 1000.0 / milli_per_lsb, milli_per_lsb)


# FS_G codes 0..3; +-125 deg/s is FS_125 (code -1 here, written as the FS_125 bit).
GYRO_RANGES = (_range(250.0, 0, 8.75), _range(500.0, 1, 17.5),
               _range(1000.0, 2, 35.0), _range(2000.0, 3, 70.0))
GYRO_125 = _range(125.0, -1, 4.375)
# FS_XL codes 0..3 are +-2, 16, 4, 8 g (that order).
ACCEL_RANGES = (_range(2.0, 0, 0.061), _range(16.0, 1, 0.488),
                _range(4.0, 2, 0.122), _range(8.0, 3, 0.244))
# ODR_XL / ODR_G codes 1..10 in high-performance mode.
ODR_CODES = {12.5: 1, 26.0: 2, 52.0: 3, 104.0: 4, 208.0: 5, 416.0: 6, 833.0: 7, 1666.0: 8,
             3332.0: 9, 6667.0: 10}


def le16(data: bytes, i: int) -> int:
    v = data[i] | (data[i + 1] << 8)
    return v - 0x10000 if v & 0x8000 else v


class LSM6DSOX(Part):
    name = "lsm6dsox"
    title = "LSM6DSOX"
    datasheet = "DS13140 rev 3"
    who_am_i = WHO_AM_I_VALUE
    who_am_i_reg = WHO_AM_I
    addresses = ADDRESSES
    status_reg = STATUS_REG
    data_ready_mask = STATUS_GDA   # the gyro's: the filter's clock (as the C driver)
    data_reg = OUT_TEMP_L
    data_len = DATA_BYTES
    gyro_ranges = GYRO_RANGES + (GYRO_125,)
    accel_ranges = ACCEL_RANGES
    odr_codes = ODR_CODES
    TEMP_LSB_PER_C = 256.0
    TEMP_OFFSET_C = 25.0

    def setup_steps(self, odr: int, gyro: Range, accel: Range) -> "list[Step]":
        g_bits = FS_125 if gyro is GYRO_125 else gyro.code << 2
        return [Step(CTRL3_C, CTRL3_SW_RESET, RESET_WAIT_US, verify=False),
                Step(CTRL3_C, CTRL3_BDU | CTRL3_IF_INC),
                Step(COUNTER_BDR_REG1, DATAREADY_PULSED),
                Step(INT1_CTRL, STATUS_GDA),
                Step(CTRL1_XL, (odr << 4) | (accel.code << 2)),
                Step(CTRL2_G, (odr << 4) | g_bits, START_WAIT_US)]

    def decode(self, data: bytes) -> RawSample:
        temp = le16(data, 0)
        g = (le16(data, 2), le16(data, 4), le16(data, 6))
        a = (le16(data, 8), le16(data, 10), le16(data, 12))
        return g, a, temp


class LIS3MDL:
    """The magnetometer beside an LSM6DSOX: reset, ultra-high performance on every axis at
    80 Hz, +-4 gauss, block data update, continuous conversion (as the C driver)."""

    title = "LIS3MDL"
    rate_hz = LIS3MDL_RATE_HZ
    range_ut = 4 * UT_PER_GAUSS
    ut_per_lsb = UT_PER_GAUSS / LIS3MDL_LSB_PER_GAUSS_4
    read_reg = LIS3MDL_STATUS_REG | LIS3MDL_AUTO_INC   # status and x y z in one read
    read_len = 7

    def __init__(self, address: int = LIS3MDL_ADDRESSES[0]) -> None:
        self.address = address

    def setup_steps(self) -> "list[Step]":
        a = self.address
        return [Step(LIS3MDL_CTRL_REG2, 0x04, LIS3MDL_RESET_WAIT_US, verify=False, addr=a),
                Step(LIS3MDL_CTRL_REG1, 0x7C, addr=a),   # OM 3, DO 7 (80 Hz)
                Step(LIS3MDL_CTRL_REG2, 0x00, addr=a),   # +-4 gauss
                Step(LIS3MDL_CTRL_REG4, 0x0C, addr=a),   # OMZ 3
                Step(LIS3MDL_CTRL_REG5, 0x40, addr=a),   # BDU
                Step(LIS3MDL_CTRL_REG3, 0x00, addr=a)]   # continuous

    def decode(self, data: bytes) -> Optional[Triple]:
        """Status, x, y, z -> (x, y, z) in LSB, or None without a new field."""
        if not data[0] & LIS3MDL_ZYXDA:
            return None
        return le16(data, 1), le16(data, 3), le16(data, 5)


class LSM6DSOXWithLIS3MDL(LSM6DSOX):
    name = "lsm6dsox+lis3mdl"
    title = "LSM6DSOX with LIS3MDL"
    mag = LIS3MDL()
