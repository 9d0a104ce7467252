# SPDX-License-Identifier: MIT
"""InvenSense MPU-6050 and MPU-6500: one register layout, two identities.

Sources (register numbers are the decimal ones of the register maps):
- MPU-6050: Register Map RM-MPU-6000A-00 rev 4.2 (registers 25-28, 55-56, 58-72, 107, 117) and
  Product Specification PS-MPU-6000A-00 rev 3.4, section 6.1 (gyro sensitivity 131, 65.5, 32.8,
  16.4 LSB/(deg/s)) and 6.2 (accel sensitivity 16384, 8192, 4096, 2048 LSB/g).
- MPU-6500: Register Map RM-MPU-6500A-00 rev 2.1 (same addresses; ACCEL_CONFIG 2 is register
  29) and Product Specification PS-MPU-6500A-01 rev 1.1, sections 3.1 and 3.2 (the same
  sensitivities), 3.4.2 (temperature sensitivity 333.87 LSB/degC, 0 LSB at 21 degC).
"""
from qimu.sensors import RATE_TOLERANCE, ConfigError, Part, Range, RawSample, Step, be16

# Registers (the same address in both parts).
SMPLRT_DIV = 0x19      # 25: sample rate = internal rate / (1 + SMPLRT_DIV)
CONFIG = 0x1A          # 26: DLPF_CFG [2:0]
GYRO_CONFIG = 0x1B     # 27: FS_SEL [4:3]
ACCEL_CONFIG = 0x1C    # 28: AFS_SEL [4:3]
MPU6500_ACCEL_CONFIG2 = 0x1D  # 29 (MPU-6500 only): A_DLPF_CFG [2:0], ACCEL_FCHOICE_B [3]
INT_PIN_CFG = 0x37     # 55
INT_ENABLE = 0x38      # 56
INT_STATUS = 0x3A      # 58: DATA_RDY_INT [0], cleared by reading it
ACCEL_XOUT_H = 0x3B    # 59: accel x y z, temperature, gyro x y z, 16 bit big endian each
TEMP_OUT_H = 0x41      # 65
GYRO_XOUT_H = 0x43     # 67
SIGNAL_PATH_RESET = 0x68  # 104
USER_CTRL = 0x6A       # 106
PWR_MGMT_1 = 0x6B      # 107: DEVICE_RESET [7], SLEEP [6], CLKSEL [2:0]
PWR_MGMT_2 = 0x6C      # 108
WHO_AM_I = 0x75        # 117

MPU6050_WHO_AM_I_VALUE = 0x68
MPU6500_WHO_AM_I_VALUE = 0x70

PWR1_DEVICE_RESET = 0x80
PWR1_CLKSEL_PLL_X = 0x01  # PLL with the X gyro as reference (6500: auto-select, same code)
INT_DATA_RDY = 0x01   # INT_ENABLE DATA_RDY_EN and INT_STATUS DATA_RDY_INT
# INT_PIN_CFG 0: active high, push-pull, a 50 us pulse, status cleared only by reading INT_STATUS.
INT_PIN_CFG_PULSE_ACTIVE_HIGH = 0x00
FS_SHIFT = 3

INTERNAL_RATE_HZ = 1000.0  # with the low-pass filter on (DLPF_CFG 1..6)
DATA_BYTES = 14           # one burst: accel, temperature, gyro
MAX_DIVIDER = 256          # 1 + SMPLRT_DIV, SMPLRT_DIV is 8 bit

RESET_WAIT_US = 100000     # after DEVICE_RESET (RM-MPU-6500A-00 register 107 note: 100 ms)
WAKE_WAIT_US = 30000       # gyro start-up from sleep, 30 ms typical (PS-MPU-6000A-00 6.1)

GYRO_RANGES = (Range(250.0, 0, 131.0), Range(500.0, 1, 65.5), Range(1000.0, 2, 32.8),
               Range(2000.0, 3, 16.4))
ACCEL_RANGES = (Range(2.0, 0, 16384.0), Range(4.0, 1, 8192.0), Range(8.0, 2, 4096.0),
                Range(16.0, 3, 2048.0))


class _MPU(Part):
    status_reg = INT_STATUS
    data_ready_mask = INT_DATA_RDY
    data_reg = ACCEL_XOUT_H
    data_len = DATA_BYTES
    gyro_ranges = GYRO_RANGES
    accel_ranges = ACCEL_RANGES
    gyro_dlpf_hz: "tuple[float, ...]" = ()  # gyro bandwidth of DLPF_CFG 0..6 (register 26)

    def rates(self) -> "list[float]":
        return [INTERNAL_RATE_HZ / n for n in range(1, MAX_DIVIDER + 1)]

    def rate_setting(self, rate_hz: float) -> "tuple[float, tuple[int, int]]":
        # Sample rate = 1 kHz / (1 + SMPLRT_DIV) (register 25): the nearest divider, within
        # RATE_TOLERANCE of the request as the C driver has it.
        if not rate_hz > 0:
            raise ConfigError(f"rate must be positive, not {rate_hz:g}")
        n = min(max(round(INTERNAL_RATE_HZ / rate_hz), 1), MAX_DIVIDER)
        actual = INTERNAL_RATE_HZ / n
        if abs(actual - rate_hz) > RATE_TOLERANCE * rate_hz:
            raise ConfigError(f"{self.title} rates are 1000/N Hz for N = 1..{MAX_DIVIDER}; the "
                              f"nearest to {rate_hz:g} Hz is {actual:g} Hz, more than "
                              f"{RATE_TOLERANCE:.0%} away")
        # The widest low-pass filter whose gyro bandwidth stays below half the sample rate
        # (no aliasing of what it passes); the narrowest (DLPF_CFG 6) below 10 Hz.
        dlpf = 6
        for cfg in range(1, 7):
            if self.gyro_dlpf_hz[cfg] <= actual / 2:
                dlpf = cfg
                break
        return actual, (n - 1, dlpf)

    def setup_steps(self, setting: "tuple[int, int]", gyro: Range, accel: Range) -> "list[Step]":
        div, dlpf = setting
        steps = [Step(PWR_MGMT_1, PWR1_DEVICE_RESET, RESET_WAIT_US, verify=False),
                 Step(PWR_MGMT_1, PWR1_CLKSEL_PLL_X),
                 Step(SMPLRT_DIV, div),
                 Step(CONFIG, dlpf),
                 Step(GYRO_CONFIG, gyro.code << FS_SHIFT),
                 Step(ACCEL_CONFIG, accel.code << FS_SHIFT)]
        steps += self._extra_steps(dlpf)
        steps += [Step(INT_PIN_CFG, INT_PIN_CFG_PULSE_ACTIVE_HIGH),
                  Step(INT_ENABLE, INT_DATA_RDY, WAKE_WAIT_US)]
        return steps

    def _extra_steps(self, dlpf: int) -> "list[Step]":
        return []

    def decode(self, data: bytes) -> RawSample:
        a = (be16(data, 0), be16(data, 2), be16(data, 4))
        temp = be16(data, 6)
        g = (be16(data, 8), be16(data, 10), be16(data, 12))
        return g, a, temp


class MPU6050(_MPU):
    name = "mpu6050"
    title = "MPU-6050"
    datasheet = "RM-MPU-6000A-00 rev 4.2, PS-MPU-6000A-00 rev 3.4"
    who_am_i = MPU6050_WHO_AM_I_VALUE
    # Register 26: DLPF_CFG 0..6 gyro bandwidth (Hz); 0 runs the gyro at 8 kHz (not used).
    gyro_dlpf_hz = (256.0, 188.0, 98.0, 42.0, 20.0, 10.0, 5.0)
    TEMP_LSB_PER_C = 340.0   # register map, registers 65-66: TEMP_OUT / 340 + 36.53
    TEMP_OFFSET_C = 36.53


class MPU6500(_MPU):
    name = "mpu6500"
    title = "MPU-6500"
    datasheet = "RM-MPU-6500A-00 rev 2.1, PS-MPU-6500A-01 rev 1.1"
    who_am_i = MPU6500_WHO_AM_I_VALUE
    # Register 26 with FCHOICE_B = 0: DLPF_CFG 0..6 gyro bandwidth (Hz); 0 is the 8 kHz path.
    gyro_dlpf_hz = (250.0, 184.0, 92.0, 41.0, 20.0, 10.0, 5.0)
    TEMP_LSB_PER_C = 333.87  # PS section 3.4.2; register map registers 65-66
    TEMP_OFFSET_C = 21.0     # RoomTemp_Offset 0 LSB at 21 degC

    def _extra_steps(self, dlpf: int) -> "list[Step]":
        # Register 29: the accelerometer's own filter, A_DLPF_CFG the same index as the gyro's
        # (bandwidths 218.1, 99, 44.8, 21.2, 10.2, 5.05 Hz for 1..6: each close to the gyro's).
        return [Step(MPU6500_ACCEL_CONFIG2, dlpf)]
