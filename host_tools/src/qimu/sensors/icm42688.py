# SPDX-License-Identifier: MIT
"""TDK InvenSense ICM-42688-P.

Source: datasheet DS-000347 rev 1.6: section 3.1 (gyro sensitivity 16.4 ... 2097.2 LSB/(deg/s)
for +-2000 ... +-15.625 deg/s), 3.2 (accel sensitivity 2048 ... 16384 LSB/g for +-16 ... +-2 g),
section 14 (user bank 0 register map and descriptions: DEVICE_CONFIG, INT_CONFIG, TEMP_DATA1,
INT_STATUS, PWR_MGMT0, GYRO_CONFIG0, ACCEL_CONFIG0, INT_CONFIG1, INT_SOURCE0, WHO_AM_I,
REG_BANK_SEL), 12.9 (do not write registers for 200 us after leaving the off mode), and
14.6 / TEMP_DATA (temperature degC = TEMP_DATA / 132.48 + 25).
"""
from qimu.sensors import Part, Range, RawSample, Step, be16

# User bank 0 registers.
DEVICE_CONFIG = 0x11   # SOFT_RESET_CONFIG [0]
INT_CONFIG = 0x14      # INT1_MODE [2], INT1_DRIVE_CIRCUIT [1], INT1_POLARITY [0]
TEMP_DATA1 = 0x1D      # temperature, accel x y z, gyro x y z: 16 bit big endian each
ACCEL_DATA_X1 = 0x1F
GYRO_DATA_X1 = 0x25
INT_STATUS = 0x2D      # DATA_RDY_INT [3], RESET_DONE_INT [4]; cleared by reading it
PWR_MGMT0 = 0x4E       # GYRO_MODE [3:2], ACCEL_MODE [1:0]
GYRO_CONFIG0 = 0x4F    # GYRO_FS_SEL [7:5], GYRO_ODR [3:0]
ACCEL_CONFIG0 = 0x50   # ACCEL_FS_SEL [7:5], ACCEL_ODR [3:0]
INT_CONFIG1 = 0x64     # INT_TPULSE_DURATION [6], INT_TDEASSERT_DISABLE [5], INT_ASYNC_RESET [4]
INT_SOURCE0 = 0x65     # UI_DRDY_INT1_EN [3]
WHO_AM_I = 0x75
REG_BANK_SEL = 0x76    # reachable from every bank

WHO_AM_I_VALUE = 0x47
DATA_BYTES = 14   # one burst: temperature, accel, gyro
INVALID = -32768  # a data register of a sensor that is off

SOFT_RESET_CONFIG = 0x01
INT_DATA_RDY = 0x08
INT_RESET_DONE = 0x10
PWR_GYRO_ACCEL_LN = 0x0F      # gyro and accel in low-noise mode
INT_CONFIG_PULSE_PUSH_PULL_HIGH = 0x03  # INT1 pulsed, push-pull, active high
# INT_CONFIG1: the datasheet asks to clear INT_ASYNC_RESET (reset value 1) for the INT pins to
# work; 100 us pulses and de-assert kept on (both right below 4 kHz).
INT_CONFIG1_PINS_ON = 0x00
INT_SOURCE0_UI_DRDY_INT1 = 0x08
FS_SHIFT = 5

RESET_WAIT_US = 1000       # 1 ms after a soft reset before any register access
START_WAIT_US = 45000      # gyro data valid 45 ms after it is switched on (section 12)

GYRO_RANGES = (Range(2000.0, 0, 16.4), Range(1000.0, 1, 32.8), Range(500.0, 2, 65.5),
               Range(250.0, 3, 131.0), Range(125.0, 4, 262.0), Range(62.5, 5, 524.3),
               Range(31.25, 6, 1048.6), Range(15.625, 7, 2097.2))
ACCEL_RANGES = (Range(16.0, 0, 2048.0), Range(8.0, 1, 4096.0), Range(4.0, 2, 8192.0),
                Range(2.0, 3, 16384.0))
# GYRO_ODR / ACCEL_ODR codes in low-noise mode (both sensors share the table).
ODR_CODES = {32000.0: 1, 16000.0: 2, 8000.0: 3, 4000.0: 4, 2000.0: 5, 1000.0: 6, 500.0: 15,
             200.0: 7, 100.0: 8, 50.0: 9, 25.0: 10, 12.5: 11}


class ICM42688P(Part):
    name = "icm42688"
    aliases = ("icm42688p",)
    title = "ICM-42688-P"
    datasheet = "DS-000347 rev 1.6"
    who_am_i = WHO_AM_I_VALUE
    status_reg = INT_STATUS
    data_ready_mask = INT_DATA_RDY
    data_reg = TEMP_DATA1
    data_len = DATA_BYTES
    gyro_ranges = GYRO_RANGES
    accel_ranges = ACCEL_RANGES
    odr_codes = ODR_CODES
    TEMP_LSB_PER_C = 132.48
    TEMP_OFFSET_C = 25.0

    def setup_steps(self, odr: int, gyro: Range, accel: Range) -> "list[Step]":
        return [Step(REG_BANK_SEL, 0),
                Step(DEVICE_CONFIG, SOFT_RESET_CONFIG, RESET_WAIT_US, verify=False),
                Step(INT_CONFIG, INT_CONFIG_PULSE_PUSH_PULL_HIGH),
                Step(INT_CONFIG1, INT_CONFIG1_PINS_ON),
                Step(INT_SOURCE0, INT_SOURCE0_UI_DRDY_INT1),
                Step(GYRO_CONFIG0, (gyro.code << FS_SHIFT) | odr),
                Step(ACCEL_CONFIG0, (accel.code << FS_SHIFT) | odr),
                Step(PWR_MGMT0, PWR_GYRO_ACCEL_LN, START_WAIT_US)]

    def invalid(self, raw: RawSample) -> bool:
        # -32768 marks invalid data (section 6, FIFO packets); the data registers of a sensor
        # that is off (after a reset, before it starts) read it too. Measurements saturate at
        # +-32767.
        g, a, _ = raw
        return INVALID in g or INVALID in a

    def decode(self, data: bytes) -> RawSample:
        temp = be16(data, 0)
        a = (be16(data, 2), be16(data, 4), be16(data, 6))
        g = (be16(data, 8), be16(data, 10), be16(data, 12))
        return g, a, temp
