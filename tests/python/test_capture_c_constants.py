# SPDX-License-Identifier: MIT
"""The Python register maps (qimu.sensors) against the C drivers (ports/sensors/): the same
registers, bits, identities, full-scale and sensitivity tables, rates, filter bandwidths,
temperature formulas and waits, read from the C sources themselves."""
import re

import pytest

from qimu import sensors
from qimu.sensors import icm42688, lsm6dsox, mpu6050
from wire_model import REPO

SRC = REPO / "ports" / "sensors"
# (Python module, C register header, C driver source, prefix the C names have and Python's lack)
PARTS = {
    "mpu": (mpu6050, SRC / "mpu6xxx_regs.h", SRC / "mpu6xxx.c", "MPU_"),
    "icm": (icm42688, SRC / "icm42688_regs.h", SRC / "icm42688.c", "ICM_"),
    "lsm": (lsm6dsox, SRC / "lsm6dsox_regs.h", SRC / "lsm6dsox.c", "LSM_"),
}
# C drivers capture does not offer (of the C sources scanned here): the MPU-9250 (and the
# ICM-20948 of icm20948.c) need reads during the set-up (the AK8963's fuse ROM), a
# magnetometer reached only while pass-through is open, per-axis adjustments and, on the
# ICM-20948, register banks, which capture's list of register writes verified afterwards and
# one magnetometer scale do not hold.
C_ONLY_DRIVERS = {"mpu9250"}
# Names each Python module must share with its C sources (so the comparison cannot pass by
# matching nothing).
REQUIRED = {
    "mpu": ["SMPLRT_DIV", "CONFIG", "GYRO_CONFIG", "ACCEL_CONFIG", "MPU6500_ACCEL_CONFIG2",
            "INT_PIN_CFG", "INT_ENABLE", "INT_STATUS", "ACCEL_XOUT_H", "TEMP_OUT_H",
            "GYRO_XOUT_H", "PWR_MGMT_1", "WHO_AM_I", "DATA_BYTES", "INT_DATA_RDY",
            "PWR1_DEVICE_RESET", "PWR1_CLKSEL_PLL_X", "MPU6050_WHO_AM_I_VALUE",
            "MPU6500_WHO_AM_I_VALUE", "INTERNAL_RATE_HZ", "RESET_WAIT_US", "WAKE_WAIT_US"],
    "icm": ["DEVICE_CONFIG", "INT_CONFIG", "TEMP_DATA1", "ACCEL_DATA_X1", "GYRO_DATA_X1",
            "INT_STATUS", "PWR_MGMT0", "GYRO_CONFIG0", "ACCEL_CONFIG0", "INT_CONFIG1",
            "INT_SOURCE0", "WHO_AM_I", "REG_BANK_SEL", "WHO_AM_I_VALUE", "DATA_BYTES",
            "INT_DATA_RDY", "INT_RESET_DONE", "PWR_GYRO_ACCEL_LN", "RESET_WAIT_US",
            "START_WAIT_US"],
    "lsm": ["COUNTER_BDR_REG1", "INT1_CTRL", "WHO_AM_I", "CTRL1_XL", "CTRL2_G", "CTRL3_C",
            "STATUS_REG", "OUT_TEMP_L", "OUTX_L_G", "OUTX_L_A", "WHO_AM_I_VALUE", "DATA_BYTES",
            "STATUS_GDA", "CTRL3_SW_RESET", "CTRL3_IF_INC", "CTRL3_BDU", "RESET_WAIT_US",
            "START_WAIT_US", "LIS3MDL_WHO_AM_I", "LIS3MDL_CTRL_REG1", "LIS3MDL_CTRL_REG2",
            "LIS3MDL_CTRL_REG3", "LIS3MDL_CTRL_REG4", "LIS3MDL_CTRL_REG5", "LIS3MDL_STATUS_REG",
            "LIS3MDL_OUT_X_L", "LIS3MDL_AUTO_INC", "LIS3MDL_WHO_AM_I_VALUE", "LIS3MDL_ZYXDA",
            "LIS3MDL_LSB_PER_GAUSS_4", "LIS3MDL_RESET_WAIT_US"],
}
_NUMBER = r"(0[xX][0-9a-fA-F]+|[0-9]+(?:\.[0-9]*)?)[uUfF]?"
_DEFINE = re.compile(rf"^\s*#define\s+(\w+)\s+\(?{_NUMBER}\)?\s*(?:/\*.*)?$", re.M)


def number(text):
    return int(text, 16) if text.lower().startswith("0x") else \
        (float(text) if "." in text else int(text))


def c_defines(*paths):
    out = {}
    for path in paths:
        text = re.sub(r"\\\n", " ", path.read_text())  # line continuations
        for m in _DEFINE.finditer(text):
            out[m.group(1)] = number(m.group(2))
    return out


def c_array(path, name):
    m = re.search(rf"static const \w+ {name}\[\w*\]\s*=\s*\{{([^}}]*)\}};", path.read_text())
    assert m, f"{path.name} has no array {name}"
    return [number(re.fullmatch(_NUMBER, v.strip()).group(1)) for v in m.group(1).split(",")
            if v.strip()]


def shared(key):
    module, header, source, prefix = PARTS[key]
    defines = c_defines(header, source)
    pairs = {}
    for c_name, value in defines.items():
        name = c_name[len(prefix):] if c_name.startswith(prefix) else c_name
        if hasattr(module, name):
            pairs[name] = (c_name, value, getattr(module, name))
    return pairs


@pytest.mark.parametrize("key", sorted(PARTS))
def test_registers_and_bits_agree(key):
    pairs = shared(key)
    missing = [n for n in REQUIRED[key] if n not in pairs]
    assert not missing, f"not found in both C and Python: {missing}"
    for name, (c_name, c_value, py_value) in pairs.items():
        assert py_value == c_value, f"{c_name} = {c_value} in C, {name} = {py_value} in Python"


def ranges(table):
    return [(r.full_scale, r.lsb_per_unit) for r in sorted(table, key=lambda r: r.code)]


def test_lsm_tables_agree():
    """The LSM6DSOX's sensitivities are milli-units per LSB in the datasheet and in C."""
    source = PARTS["lsm"][2]
    milli = [(r.full_scale, r.milli_per_lsb) for r in sorted(lsm6dsox.GYRO_RANGES,
                                                               key=lambda r: r.code)]
    assert milli == list(zip(c_array(source, "gyro_fs_dps"), c_array(source, "gyro_mdps_per_lsb")))
    assert "4.375" in source.read_text() and lsm6dsox.GYRO_125.milli_per_lsb == 4.375
    milli = [(r.full_scale, r.milli_per_lsb) for r in sorted(lsm6dsox.ACCEL_RANGES,
                                                               key=lambda r: r.code)]
    assert milli == list(zip(c_array(source, "accel_fs_g"), c_array(source, "accel_mg_per_lsb")))
    rates = c_array(source, "odr_hz_table")
    assert lsm6dsox.ODR_CODES == {float(r): i + 1 for i, r in enumerate(rates)}


@pytest.mark.parametrize("key", ["icm", "mpu"])
def test_full_scale_and_sensitivity_tables_agree(key):
    module, _, source, _ = PARTS[key]
    assert ranges(module.GYRO_RANGES) == list(zip(c_array(source, "gyro_fs_dps"),
                                                 c_array(source, "gyro_lsb_per_dps")))
    assert ranges(module.ACCEL_RANGES) == list(zip(c_array(source, "accel_fs_g"),
                                                  c_array(source, "accel_lsb_per_g")))
    # The table index is the register field value in both.
    for table in (module.GYRO_RANGES, module.ACCEL_RANGES):
        assert sorted(r.code for r in table) == list(range(len(table)))


def test_icm_output_data_rates_agree():
    source = PARTS["icm"][2]
    rates = c_array(source, "odr_hz_table")
    codes = c_array(source, "odr_code")
    assert icm42688.ODR_CODES == dict(zip(map(float, rates), codes))


def test_mpu_low_pass_filter_bandwidths_agree():
    source = PARTS["mpu"][2]
    # C lists DLPF_CFG 1..6; Python indexes by DLPF_CFG from 0.
    assert list(sensors.PARTS["mpu6050"].gyro_dlpf_hz[1:]) == c_array(source, "dlpf_bw_6050")
    assert list(sensors.PARTS["mpu6500"].gyro_dlpf_hz[1:]) == c_array(source, "dlpf_bw_6500")


def test_temperature_formulas_agree():
    """C writes temp_c_per_lsb = 1 / LSB_PER_C and temp_offset_c = OFFSET per part."""
    found = set()
    for key in PARTS:
        text = PARTS[key][2].read_text()
        found |= {(float(a), float(b)) for a, b in re.findall(
            r"temp_c_per_lsb = 1\.0f / ([0-9.]+)f;\s*dev->temp_offset_c = ([0-9.]+)f;", text)}
    assert found == {(p.TEMP_LSB_PER_C, p.TEMP_OFFSET_C) for p in sensors.PARTS.values()}


def test_driver_names_identities_and_addresses_agree():
    """Each C driver table starts: name, description, part, WHO_AM_I register, its value,
    addresses."""
    entry = re.compile(r"const qimu_sensor_driver qimu_sensor_\w+ = \{\s*\"([\w+]+)\",\s*\"[^\"]*\","
                       r"\s*\w+,\s*(\w+),\s*(\w+),\s*\{(0x[0-9a-fA-F]+),\s*(0x[0-9a-fA-F]+)\}")
    seen = {}
    for key, (module, header, source, prefix) in PARTS.items():
        defines = c_defines(header, source)
        for name, reg, value, a0, a1 in entry.findall(source.read_text()):
            seen[name] = (defines[reg], defines[value], (int(a0, 16), int(a1, 16)))
    assert set(seen) == set(sensors.PARTS) | C_ONLY_DRIVERS
    assert {n: seen[n] for n in sensors.PARTS} == {
        p.name: (p.who_am_i_reg, p.who_am_i, p.addresses) for p in sensors.PARTS.values()}
