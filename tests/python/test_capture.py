# SPDX-License-Identifier: MIT
"""qimu capture without a bus: register maps, conversions against values worked out by hand from
the datasheets, the trace it writes, and its command line errors."""
import re
import subprocess
import sys

import numpy as np
import pytest

from qimu import sensors, trace
from qimu.capture import bus as capture_bus, output as capture_output
from qimu.sensors import icm42688, mpu6050
from wire_model import REPO

SI_TOL = 1e-9      # rad/s, m/s^2: the conversions are exact arithmetic on the same constants
TEMP_TOL_C = 1e-9

MPU6050 = sensors.PARTS["mpu6050"]
MPU6500 = sensors.PARTS["mpu6500"]
ICM = sensors.PARTS["icm42688"]
LSM = sensors.PARTS["lsm6dsox"]


# --- Identity ----------------------------------------------------------------------------------
def test_who_am_i_values_identify_the_parts():
    # MPU-6050 register map, register 117: 0x68; MPU-6500: 0x70; ICM-42688-P: 0x47.
    assert sensors.identify(0x68) is MPU6050
    assert sensors.identify(0x70) is MPU6500
    assert sensors.identify(0x47) is ICM
    assert sensors.identify(0x71) is None  # an MPU-9250 is not one of them
    assert sensors.identify(0x6C, reg=0x0F) is LSM and sensors.identify(0x6C) is None
    assert {p.name for p in sensors.PARTS.values()} == {"mpu6050", "mpu6500", "icm42688",
                                                        "lsm6dsox", "lsm6dsox+lis3mdl"}
    # Auto probe: each part's addresses with its identity register.
    assert sensors.probe_plan() == [(0x68, 0x75), (0x69, 0x75), (0x6A, 0x0F), (0x6B, 0x0F)]
    assert sensors.probe_plan(0x6A) == [(0x6A, 0x75), (0x6A, 0x0F)]
    assert sensors.NAMES["icm42688p"] is ICM


# --- Conversions (hand-computed from the datasheet sensitivities) --------------------------------
@pytest.mark.parametrize("part", [MPU6050, MPU6500], ids=["mpu6050", "mpu6500"])
def test_mpu_gyro_and_accel_conversion(part):
    cfg = part.config(100, 2000, 2)
    # +-2000 deg/s: 16.4 LSB/(deg/s); 32767 LSB = 1997.99 deg/s = 34.871466 rad/s.
    # +-2 g: 16384 LSB/g; 16384 LSB = 1 g = 9.80665 m/s^2.
    g, a, _ = cfg.convert(((32767, 0, -164), (16384, -16384, 0), 0))
    assert g[0] == pytest.approx(34.87146560981598, abs=SI_TOL)
    assert g[1] == 0.0
    assert g[2] == pytest.approx(-10.0 * np.pi / 180, abs=SI_TOL)   # -164 / 16.4 = -10 deg/s
    assert a == pytest.approx((9.80665, -9.80665, 0.0), abs=SI_TOL)
    cfg = part.config(100, 250, 16)
    # +-250 deg/s: 131 LSB/(deg/s): -32768 LSB = -250.14 deg/s = -4.365721 rad/s.
    # +-16 g: 2048 LSB/g: 2048 LSB = 9.80665 m/s^2.
    g, a, _ = cfg.convert(((-32768, 131, 0), (2048, 0, 0), 0))
    assert g[0] == pytest.approx(-4.365721292316808, abs=SI_TOL)
    assert g[1] == pytest.approx(np.pi / 180, abs=SI_TOL)
    assert a[0] == pytest.approx(9.80665, abs=SI_TOL)
    cfg = part.config(100, 500, 4)
    # 65.5 LSB/(deg/s): 100 LSB = 1.52672 deg/s = 0.026646 rad/s; 8192 LSB/g: 12345 LSB = 14.7782
    g, a, _ = cfg.convert(((100, 0, 0), (12345, 0, 0), 0))
    assert g[0] == pytest.approx(0.026646248122050832, abs=SI_TOL)
    assert a[0] == pytest.approx(14.778209747314452, abs=SI_TOL)
    assert part.config(100, 1000, 8).gyro.lsb_per_unit == 32.8
    assert part.config(100, 1000, 8).accel.lsb_per_unit == 4096


def test_icm42688_gyro_and_accel_conversion():
    # DS-000347 section 3.1: 2097.2 LSB/(deg/s) at +-15.625: 1000 LSB = 0.47683 deg/s.
    cfg = ICM.config(100, 15.625, 16)
    g, a, _ = cfg.convert(((1000, 0, 0), (-2048, 0, 0), 0))
    assert g[0] == pytest.approx(0.008322187926732451, abs=SI_TOL)
    assert a[0] == pytest.approx(-9.80665, abs=SI_TOL)
    expect = {2000: 16.4, 1000: 32.8, 500: 65.5, 250: 131, 125: 262, 62.5: 524.3,
              31.25: 1048.6, 15.625: 2097.2}
    for fs, lsb in expect.items():
        assert ICM.config(100, fs, 2).gyro.lsb_per_unit == lsb
    for fs, lsb in {16: 2048, 8: 4096, 4: 8192, 2: 16384}.items():
        assert ICM.config(100, 2000, fs).accel.lsb_per_unit == lsb


def test_lsm6dsox_conversion():
    # DS13140 table 2: 8.75 mdps/LSB at +-250 deg/s: 1000 LSB = 8.75 deg/s = 0.152716 rad/s;
    # 4.375 mdps/LSB at +-125; 0.488 mg/LSB at +-16 g: 2049 LSB = 0.999912 g = 9.805787 m/s^2.
    g, a, t = LSM.config(104, 250, 16).convert(((1000, 0, 0), (2049, 0, 0), 512))
    assert g[0] == pytest.approx(0.15271630954950383, abs=SI_TOL)
    assert a[0] == pytest.approx(9.8057870148, abs=SI_TOL)  # 9.80665 - 0.000088 * 9.80665
    assert t == pytest.approx(27.0, abs=TEMP_TOL_C)          # 512 / 256 + 25
    g, _, _ = LSM.config(104, 125, 2).convert(((-2000, 0, 0), (0, 0, 0), 0))
    assert g[0] == pytest.approx(-8.75 * np.pi / 180, abs=SI_TOL)


def test_lsm6dsox_burst_and_setup():
    # Little endian: temperature, gyro x y z, accel x y z.
    g, a, temp = LSM.decode(bytes([0x00, 0x40, 0x00, 0xC0, 0x01, 0x00, 0xFE, 0xFF,
                                   0xFF, 0x7F, 0x00, 0x80, 0x34, 0x12]))
    assert temp == 16384 and g == (-16384, 1, -2) and a == (32767, -32768, 0x1234)
    assert LSM.data_reg == 0x20 and LSM.status_reg == 0x1E and LSM.data_ready(0x02)
    w = writes(LSM.config(104, 2000, 4))
    assert w[0x10] == 0x48 and w[0x11] == 0x4C    # ODR 4 (104 Hz), FS_XL 2 (4 g), FS_G 3
    assert writes(LSM.config(208, 125, 16))[0x11] == 0x52   # ODR 5, FS_125
    assert w[0x12] == 0x44 and w[0x0D] == 0x02    # BDU + IF_INC; gyro data-ready on INT1
    assert LSM.config(100, 250, 2).rate_hz == 104


def test_lis3mdl_beside_the_lsm6dsox():
    part = sensors.PARTS["lsm6dsox+lis3mdl"]
    cfg = part.config(104, 2000, 4)
    # DS10530 table 3: 6842 LSB/gauss at +-4 gauss; 1 gauss = 100 uT.
    assert cfg.mag.ut_per_lsb * 6842 == pytest.approx(100.0, abs=1e-12)
    assert cfg.mag.range_ut == 400 and cfg.mag.rate_hz == 80
    # Status (ZYXDA) then x y z little endian; no new field: None.
    assert cfg.mag.decode(bytes([0x08, 0x1A, 0x1B, 0x00, 0x80, 0xFF, 0xFF])) == \
        (0x1B1A, -32768, -1)
    assert cfg.mag.decode(bytes([0x00, 1, 2, 3, 4, 5, 6])) is None
    assert cfg.mag.read_reg == 0x27 | 0x80   # auto-increment bit (DS10530 6.1.1)
    mag_steps = [s for s in cfg.setup if s.addr is not None]
    assert {s.addr for s in mag_steps} == {0x1C}
    assert {s.reg: s.value for s in mag_steps if s.verify} == {
        0x20: 0x7C, 0x21: 0x00, 0x23: 0x0C, 0x24: 0x40, 0x22: 0x00}
    assert {s.addr for s in part.config(104, 2000, 4, 0x1E).setup if s.addr} == {0x1E}
    # The LSM6DSOX alone identifies as itself; the pair is chosen by name.
    assert sensors.identify(0x6C, reg=0x0F) is LSM and LSM.mag is None


def test_full_scale_in_si_for_the_trace_header():
    cfg = MPU6050.config(100, 2000, 8)
    assert cfg.gyro_range_rad_s == pytest.approx(34.906585, abs=1e-6)   # 2000 deg/s
    assert cfg.accel_range_m_s2 == pytest.approx(78.4532, abs=1e-6)     # 8 g


def test_temperature_formulas():
    # MPU-6050: TEMP_OUT / 340 + 36.53; -521 -> 34.9976 degC.
    assert MPU6050.temperature_c(-521) == pytest.approx(34.99764705882353, abs=TEMP_TOL_C)
    assert MPU6050.temperature_c(0) == pytest.approx(36.53, abs=TEMP_TOL_C)
    # MPU-6500: TEMP_OUT / 333.87 + 21; 3339 -> 31.0009 degC.
    assert MPU6500.temperature_c(3339) == pytest.approx(31.00089855332914, abs=TEMP_TOL_C)
    # ICM-42688-P: TEMP_DATA / 132.48 + 25; 1325 -> 35.0015 degC.
    assert ICM.temperature_c(1325) == pytest.approx(35.00150966183575, abs=TEMP_TOL_C)


# --- Burst layout -------------------------------------------------------------------------------
BURST = bytes([0x40, 0x00, 0xC0, 0x00, 0x00, 0x01, 0xFF, 0xFE, 0x7F, 0xFF, 0x80, 0x00, 0x12, 0x34])


def test_mpu_burst_is_accel_temperature_gyro_big_endian():
    assert MPU6050.data_reg == 0x3B and MPU6050.data_len == 14
    g, a, temp = MPU6050.decode(BURST)
    assert a == (16384, -16384, 1)
    assert temp == -2
    assert g == (32767, -32768, 0x1234)


def test_icm_burst_is_temperature_accel_gyro_big_endian():
    assert ICM.data_reg == 0x1D and ICM.data_len == 14
    g, a, temp = ICM.decode(BURST)
    assert temp == 16384
    assert a == (-16384, 1, -2)
    assert g == (32767, -32768, 0x1234)


def test_data_ready_bits():
    assert MPU6050.status_reg == 0x3A and MPU6050.data_ready(0x01) and not MPU6050.data_ready(0x10)
    assert ICM.status_reg == 0x2D and ICM.data_ready(0x08) and not ICM.data_ready(0x10)


# --- Configuration writes -----------------------------------------------------------------------
def writes(cfg):
    return {s.reg: s.value for s in cfg.setup if s.verify}


def test_mpu6050_setup_registers():
    cfg = MPU6050.config(100, 2000, 8)
    w = writes(cfg)
    assert cfg.setup[0] == sensors.Step(0x6B, 0x80, mpu6050.RESET_WAIT_US, verify=False)
    assert w[0x19] == 9        # 1 kHz / (1 + 9) = 100 Hz
    assert w[0x1A] == 3        # DLPF_CFG 3: gyro 42 Hz, the widest below 50 Hz
    assert w[0x1B] == 0x18     # FS_SEL 3 (+-2000) in bits 4:3
    assert w[0x1C] == 0x10     # AFS_SEL 2 (+-8 g)
    assert w[0x6B] == 0x01     # awake, PLL clock
    assert w[0x38] == 0x01     # DATA_RDY_EN
    assert 0x1D not in w       # the MPU-6050 has no ACCEL_CONFIG 2
    assert writes(MPU6050.config(1000, 250, 2))[0x1A] == 1    # 188 Hz below 500 Hz
    assert writes(MPU6050.config(1000 / 256, 250, 2))[0x19] == 255
    # The divider nearest the period, within 5 %: 330 Hz runs at 1000 / 3 Hz, 98 Hz at 100 Hz
    # (1 kHz / (1 + 9)), 95 Hz at 1000 / 11 = 90.9 Hz (period 10.5 ms rounds to 11).
    assert MPU6050.config(330, 250, 2).rate_hz == pytest.approx(1000 / 3)
    assert writes(MPU6050.config(98, 250, 2))[0x19] == 9
    assert writes(MPU6050.config(95, 250, 2))[0x19] == 10
    assert ICM.config(97, 250, 2).rate_hz == 100
    assert writes(MPU6500.config(200, 250, 2))[0x1D] == 2      # accel DLPF 99 Hz, as the gyro's


def test_icm42688_setup_registers():
    w = writes(ICM.config(100, 2000, 16))
    assert w[0x4F] == 0x08 and w[0x50] == 0x08    # FS_SEL 0, ODR 8 (100 Hz)
    w = writes(ICM.config(1000, 250, 2))
    assert w[0x4F] == 0x66 and w[0x50] == 0x66    # FS_SEL 3, ODR 6 (1 kHz)
    assert writes(ICM.config(500, 2000, 16))[0x4F] == 0x0F   # 500 Hz is code 15
    assert w[0x4E] == 0x0F and w[0x76] == 0 and w[0x65] == 0x08 and w[0x64] == 0x00
    steps = ICM.config(100, 2000, 16).setup
    assert steps[-1].reg == icm42688.PWR_MGMT0 and steps[-1].delay_us >= 200  # 200 us rule


@pytest.mark.parametrize("part,rate,gyro,accel,message", [
    (MPU6050, 300, 2000, 8, "the nearest to 300 Hz is 333.333 Hz, more than 5% away"),
    (MPU6050, 2000, 2000, 8, "1000/N Hz"),
    (MPU6050, 2.0, 2000, 8, "is 3.90625 Hz"),
    (MPU6050, 100, 125, 8, "no gyro range of 125 deg/s (it has 250, 500, 1000, 2000)"),
    (MPU6500, 100, 2000, 3, "no accel range of 3 g"),
    (ICM, 300, 2000, 8, "no rate within 5% of 300 Hz"),
])
def test_unsupported_settings_name_what_the_part_has(part, rate, gyro, accel, message):
    with pytest.raises(sensors.ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        part.config(rate, gyro, accel)


# --- The trace written --------------------------------------------------------------------------
class FakeBus:
    path = "/dev/i2c-1"
    address = 0x68


def test_samples_become_a_trace_that_reads_back(tmp_path):
    cfg = ICM.config(200, 500, 4)
    s = capture_output.Samples()
    t0 = 123_456_789_000
    # The third sample comes 0.4 us after the second: rounded to the same microsecond it is
    # pushed 1 us on, so t stays strictly increasing in the file.
    for i, dt in enumerate([0, 5_000_000, 5_000_400, 15_000_000]):
        s.add(t0 + dt, ((655 * i, -655, 0), (8192, 0, -8192 * i), 1325))
    counters = capture_bus.Counters()
    counters.errors["io"] = 2
    meta = capture_output.trace_meta(cfg, FakeBus(), "polling register 0x2d", s, counters)
    out = tmp_path / "c.csv.gz"
    trace.write(capture_output.to_trace(s, cfg, meta), out)
    tr = trace.read(out)
    assert tr.meta["source"] == "recorded" and tr.meta["rate_hz"] == "200"
    assert tr.meta["sensor"] == "ICM-42688-P"
    assert "gyro +-500 deg/s" in tr.meta["capture"] and "accel +-4 g" in tr.meta["capture"]
    assert "200 Hz" in tr.meta["capture"]
    assert float(tr.meta["gyr_range_rad_s"]) == pytest.approx(500 * np.pi / 180, abs=1e-6)
    assert float(tr.meta["acc_range_m_s2"]) == pytest.approx(4 * 9.80665, abs=1e-6)
    assert tr.meta["temperature_c"] == "35.0 (mean)"
    assert "io 2" in tr.meta["i2c_errors"]
    np.testing.assert_allclose(tr.t, [0, 0.005, 0.005001, 0.015], atol=1e-9)
    # 655 LSB / 65.5 = 10 deg/s per step; 8192 LSB = 1 g.
    np.testing.assert_allclose(tr.gyr[:, 0], np.arange(4) * 10 * np.pi / 180, atol=1e-6)
    np.testing.assert_allclose(tr.acc[:, 2], -np.arange(4) * 9.80665, atol=1e-6)
    assert np.isnan(tr.mag).all() and np.isnan(tr.quat).all() and not tr.truth_valid.any()


def test_header_values_fit_the_c_reader():
    """ports/host/trace_csv.h keeps values shorter than QIMU_TRACE_MAX_VALUE characters; the
    longest header capture writes: the part with a magnetometer, a GPIO line, every error."""
    limit = int(re.search(r"#define QIMU_TRACE_MAX_VALUE\s+(\d+)",
                          (REPO / "ports/host/trace_csv.h").read_text()).group(1))
    cfg = sensors.PARTS["lsm6dsox+lis3mdl"].config(104, 125, 16)
    s = capture_output.Samples()
    s.add(1, ((1, 2, 3), (4, 5, 6), 7), (8, 9, 10))
    counters = capture_bus.Counters(errors={k: 123456 for k in capture_bus.COUNTER_ORDER})
    counters.retries = counters.reconfigures = 123456

    class Bus:
        path = "/dev/i2c-255"
        address = 0x6B

    meta = capture_output.trace_meta(cfg, Bus(), "GPIO line 1023 of /dev/gpiochip12", s, counters,
                              "NWU")
    assert max(len(v) for v in meta.values()) < limit, max(meta.values(), key=len)
    assert len(meta) + 3 <= 32   # QIMU_TRACE_MAX_META, with room for a few more


# --- Command line -------------------------------------------------------------------------------
def cli(*args):
    return subprocess.run([sys.executable, "-m", "qimu", "capture", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("args,words", [
    (["-o", "x.txt"], ".csv or .csv.gz"),
    (["-o", "no/such/folder/x.csv"], "does not exist"),
    (["-o", "x.csv", "--address", "0x99"], "0x03..0x77"),
    (["-o", "x.csv", "--address", "sixty"], "--address"),
    (["-o", "x.csv", "--bus", "-1"], "--bus"),
    (["-o", "x.csv", "--bus", "250"], "/dev/i2c-250 does not exist"),
    (["-o", "x.csv", "--rate", "0"], "--rate"),
    (["-o", "x.csv", "--rate", "5000"], "up to 1000 Hz"),
    (["-o", "x.csv", "--samples", "1.5"], "--samples"),
    (["-o", "x.csv", "--duration", "-1"], "--duration"),
    (["-o", "x.csv", "--sensor", "bmi270"], "invalid choice"),
    (["-o", "x.csv", "--gpio-line", "x"], "--gpio-line"),
    (["-o", "x.csv", "--gpio-line", "17"], "needs the Python package gpiod"),
    ([], "-o"),
])
def test_bad_arguments_are_one_line_errors(args, words, tmp_path):
    r = cli(*args)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert words in lines[0] and lines[0].startswith("qimu")


def test_help_has_groups_and_defaults():
    r = cli("--help")
    assert r.returncode == 0
    for text in ("sensor:", "configuration:", "data ready:", "run:", "output:",
                 "(default: 100)", "(default: 2000)", "(default: 16)", "icm42688p",
                 "ICM-42688-P, 0x47"):
        assert text in r.stdout, text
