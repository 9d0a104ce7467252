/* SPDX-License-Identifier: MIT */
/* TDK InvenSense ICM-20948 driver with its AK09916 magnetometer (register maps:
 * icm20948_regs.h, akm_regs.h).
 *
 * Why this part for the second magnetometer-bearing driver (besides the MPU-9250): it is the
 * MPU-9250's successor on the hobbyist 9-axis boards (the MPU-9250 is discontinued), a single
 * 9-axis part like it, so it fits the driver model as it is; a QMC5883L or HMC5883L would be a
 * second chip beside some other part's driver, and the BMM150 is most often sold inside the
 * BMX160 or beside a BMI. Its magnetometer is reached the way the MPU-9250's is (akm.c):
 * pass-through (INT_PIN_CFG.BYPASS_EN) for the set-up, then the auxiliary I2C master reads
 * ST1 .. ST2 into EXT_SLV_SENS_DATA_00 .. 08 at every sample, so one 23-byte burst from
 * ACCEL_XOUT_H is a whole sample.
 *
 * Registers live in four banks: every function leaves bank 0 selected, which is where the
 * part starts after a reset and where data_ready() and read() find their registers; probe
 * selects bank 0 first (prepare), in case a configuration was cut short in another bank.
 * No FIFO in this driver (QIMU_SENSOR_ERR_UNSUPPORTED). I2C_MST_STATUS (0x17)
 * is too far from the data for one 32-byte burst and is not read: an AK09916 that stops
 * answering the master repeats its last reading (the MPU-9250 driver drops those). */
#include "akm_regs.h"
#include "icm20948_regs.h"
#include "sensor_internal.h"

/* Sensitivities ([DS20948] tables 1 and 2): the MPU-6500's. */
static const float gyro_fs_dps[4] = {250.0f, 500.0f, 1000.0f, 2000.0f};
static const float gyro_lsb_per_dps[4] = {131.0f, 65.5f, 32.8f, 16.4f};
static const float accel_fs_g[4] = {2.0f, 4.0f, 8.0f, 16.0f};
static const float accel_lsb_per_g[4] = {16384.0f, 8192.0f, 4096.0f, 2048.0f};
/* 3 dB bandwidth of GYRO_DLPFCFG 1..6 with GYRO_FCHOICE = 1 ([DS20948] GYRO_CONFIG_1 table);
 * ACCEL_DLPFCFG with the same index is close (246, 111.4, 50.4, 23.9, 11.5, 5.7 Hz). */
static const float dlpf_bw_hz[6] = {151.8f, 119.5f, 51.2f, 23.9f, 11.6f, 5.7f};

/* Wait after DEVICE_RESET (as for the MPU-6500 family: 100 ms); gyro start-up from sleep
 * 35 ms ([DS20948] table 1). */
#define ICM20_RESET_WAIT_US 100000u
#define ICM20_WAKE_WAIT_US  35000u

static int bank(const qimu_sensor *dev, unsigned b)
{
    return qimu_sensor_wr_(dev, ICM20_REG_BANK_SEL, (uint8_t)(b << 4));
}

/* Writes n registers of bank b, then selects bank 0 again. */
static int bank_write(const qimu_sensor *dev, unsigned b, const uint8_t (*regs)[2], size_t n)
{
    int rc = bank(dev, b);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, n);
    }
    return rc == QIMU_SENSOR_OK ? bank(dev, 0) : rc;
}

typedef struct {
    uint8_t gyro_div, dlpf, int_pin_cfg;
    uint16_t accel_div;
    float odr_hz;
    int gfs, afs;
} icm20_plan;

/* Gyro rate 1.1 kHz / (1 + GYRO_SMPLRT_DIV), the accelerometer's divider the nearest for the
 * same rate (1.125 kHz / (1 + ACCEL_SMPLRT_DIV)); the gyro is the sample clock. Near 100 Hz
 * and below the rates are close together; above, they are 1100 / n Hz (110, 122, 138, 157,
 * 183, 220, 275, ... Hz). */
static int icm20_plan_config(const qimu_sensor_config *cfg, icm20_plan *p)
{
    float div_f;
    unsigned i, adiv;

    p->gfs = qimu_sensor_fs_index_(gyro_fs_dps, 4, cfg->gyro_range_dps);
    p->afs = qimu_sensor_fs_index_(accel_fs_g, 4, cfg->accel_range_g);
    if (p->gfs < 0 || p->afs < 0 || !(cfg->odr_hz > 0.0f) || cfg->odr_hz > 1200.0f) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    div_f = ICM20_GYRO_RATE_HZ / cfg->odr_hz - 0.5f;
    if (div_f < 0.0f) {
        div_f = 0.0f;
    }
    if (div_f > 255.0f) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    p->gyro_div = (uint8_t)div_f;
    p->odr_hz = ICM20_GYRO_RATE_HZ / (float)(1u + p->gyro_div);
    if (p->odr_hz > 1.05f * cfg->odr_hz || p->odr_hz < 0.95f * cfg->odr_hz) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    adiv = (unsigned)(ICM20_ACCEL_RATE_HZ / p->odr_hz - 0.5f);
    p->accel_div = (uint16_t)adiv;
    for (i = 0; i < 5u && dlpf_bw_hz[i] > 0.5f * p->odr_hz; i++) {
    }
    p->dlpf = (uint8_t)(i + 1u);
    /* Active high, push-pull, 50 us pulse; INT_ANYRD_2CLEAR: the data burst clears the
     * status (it cannot reach INT_STATUS_1), so a sample read on its pulse is not announced
     * again to a later status poll. Without drdy_int: open-drain active-low, as the MPUs. */
    p->int_pin_cfg = (uint8_t)(ICM20_INT_ANYRD_2CLEAR |
                               (cfg->drdy_int ? 0u : ICM20_INT_ACTL_LOW | ICM20_INT_OPEN_DRAIN));
    return QIMU_SENSOR_OK;
}

static int icm20_reset(qimu_sensor *dev)
{
    uint8_t id;
    int rc = bank(dev, 0);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM20_PWR_MGMT_1, ICM20_PWR1_DEVICE_RESET);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, ICM20_RESET_WAIT_US);
    rc = qimu_sensor_rd_(dev, ICM20_WHO_AM_I, &id, 1); /* bank 0 after the reset */
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    return id == ICM20_WHO_AM_I_VALUE ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_ID;
}

/* Pass-through for the AK09916's set-up, then slave 0 of the master reads ST1 .. ST2. */
static int icm20_mag_setup(qimu_sensor *dev, uint8_t pin)
{
    int rc = qimu_sensor_wr_(dev, ICM20_INT_PIN_CFG, (uint8_t)(pin | ICM20_INT_BYPASS_EN));
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_akm_setup_(dev, &qimu_akm_ak09916);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM20_INT_PIN_CFG, pin);
    }
    if (rc == QIMU_SENSOR_OK) {
        const uint8_t regs[][2] = {
            {ICM20_B3_I2C_MST_CTRL, ICM20_I2C_MST_CLK_345K},
            {ICM20_B3_I2C_SLV0_ADDR, (uint8_t)(ICM20_I2C_SLV_READ | dev->mag_addr)},
            {ICM20_B3_I2C_SLV0_REG, AK09916_ST1},
            {ICM20_B3_I2C_SLV0_CTRL, (uint8_t)(ICM20_I2C_SLV_EN | AK09916_BLOCK_BYTES)},
        };
        rc = bank_write(dev, 3, regs, sizeof regs / sizeof regs[0]);
    }
    return rc == QIMU_SENSOR_OK ? qimu_sensor_wr_(dev, ICM20_USER_CTRL, ICM20_USER_I2C_MST_EN) : rc;
}

static int icm20_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    icm20_plan p;
    int rc = icm20_plan_config(cfg, &p);

    if (rc == QIMU_SENSOR_OK) {
        rc = icm20_reset(dev);
    }
    if (rc == QIMU_SENSOR_OK) {
        /* Awake, all sensors on, none duty-cycled (LP_CONFIG resets to a cycled master). */
        const uint8_t regs[][2] = {
            {ICM20_PWR_MGMT_1, ICM20_PWR1_CLKSEL_AUTO},
            {ICM20_PWR_MGMT_2, 0x00u},
            {ICM20_LP_CONFIG, 0x00u},
            {ICM20_INT_PIN_CFG, p.int_pin_cfg},
            {ICM20_INT_ENABLE_1, ICM20_RAW_DATA_RDY},
            {ICM20_USER_CTRL, 0x00u},
        };
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, sizeof regs / sizeof regs[0]);
    }
    if (rc == QIMU_SENSOR_OK) {
        const uint8_t regs[][2] = {
            {ICM20_B2_GYRO_SMPLRT_DIV, p.gyro_div},
            {ICM20_B2_GYRO_CONFIG_1,
             (uint8_t)((unsigned)p.dlpf << 3 | (unsigned)p.gfs << 1 | ICM20_FCHOICE)},
            {ICM20_B2_ACCEL_SMPLRT_DIV_1, (uint8_t)(p.accel_div >> 8)},
            {ICM20_B2_ACCEL_SMPLRT_DIV_2, (uint8_t)(p.accel_div & 0xFFu)},
            {ICM20_B2_ACCEL_CONFIG,
             (uint8_t)((unsigned)p.dlpf << 3 | (unsigned)p.afs << 1 | ICM20_FCHOICE)},
            {ICM20_B2_ODR_ALIGN_EN, 0x01u},
        };
        rc = bank_write(dev, 2, regs, sizeof regs / sizeof regs[0]);
    }
    if (rc == QIMU_SENSOR_OK && dev->mag_addr != 0u) {
        rc = icm20_mag_setup(dev, p.int_pin_cfg);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, ICM20_WAKE_WAIT_US);
    dev->config = *cfg;
    dev->config.odr_hz = p.odr_hz;
    dev->gyro_rad_s_per_lsb = QIMU_DEG_TO_RAD / gyro_lsb_per_dps[p.gfs];
    dev->accel_m_s2_per_lsb = QIMU_STANDARD_GRAVITY_M_S2 / accel_lsb_per_g[p.afs];
    /* TEMP_degC = (TEMP_OUT - RoomTemp_Offset) / 333.87 + 21, offset 0 ([DS20948] TEMP_OUT). */
    dev->temp_c_per_lsb = 1.0f / 333.87f;
    dev->temp_offset_c = 21.0f;
    dev->fifo_packet_bytes = 0u;
    dev->mag_rate_hz = dev->mag_addr != 0u && AKM_RATE_HZ < p.odr_hz ? AKM_RATE_HZ : 0.0f;
    return QIMU_SENSOR_OK;
}

static int icm20_data_ready(qimu_sensor *dev)
{
    return qimu_sensor_status_ready_(dev, ICM20_INT_STATUS_1, ICM20_RAW_DATA_RDY);
}

/* ACCEL_XOUT_H .. TEMP_OUT_L, then the magnetometer's ST1 .. ST2 from EXT_SLV_SENS_DATA_00. */
static int icm20_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    uint8_t b[ICM20_DATA_BYTES + AK09916_BLOCK_BYTES];
    size_t n = dev->mag_addr != 0u ? sizeof b : ICM20_DATA_BYTES;
    unsigned k;
    int rc = qimu_sensor_rd_(dev, ICM20_ACCEL_XOUT_H, b, n);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    for (k = 0; k < 3; k++) {
        out->accel_m_s2[k] = (float)qimu_sensor_be16_(&b[2 * k]) * dev->accel_m_s2_per_lsb;
        out->gyro_rad_s[k] = (float)qimu_sensor_be16_(&b[6 + 2 * k]) * dev->gyro_rad_s_per_lsb;
        out->mag_ut[k] = 0.0f;
    }
    out->has_mag = 0;
    out->temp_c = (float)qimu_sensor_be16_(&b[12]) * dev->temp_c_per_lsb + dev->temp_offset_c;
    if (dev->mag_addr != 0u) {
        qimu_akm_convert_(dev, &qimu_akm_ak09916, &b[ICM20_DATA_BYTES], out);
    }
    return QIMU_SENSOR_OK;
}

#if ICM20_TEMP_OUT_L + 1 != ICM20_EXT_SLV_SENS_DATA_00
#error "EXT_SLV_SENS_DATA_00 must come just after the data registers"
#endif

/* Bank 0 before the identity read: REG_BANK_SEL is at 0x7F in every bank. */
static int icm20_prepare(qimu_sensor *dev)
{
    return bank(dev, 0);
}

/* Factory self-test responses from the OTP codes of bank 1: ST_OTP = 2620 * 1.01^(code - 1) LSB
 * at +-250 deg/s and +-2 g, 0 when the code is 0 (the formula of the MPU-6500 family, AN6500
 * section 3; [DS20948] SELF_TEST_X_GYRO .. SELF_TEST_Z_ACCEL). */
static int icm20_factory(qimu_sensor *dev, float gyro_dps[3], float accel_g[3])
{
    uint8_t g[3], a[3];
    unsigned k;
    int rc = bank(dev, 1);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_rd_(dev, ICM20_B1_SELF_TEST_X_GYRO, g, 3);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_rd_(dev, ICM20_B1_SELF_TEST_X_ACCEL, a, 3);
    }
    rc = rc == QIMU_SENSOR_OK ? bank(dev, 0) : rc;
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    for (k = 0; k < 3; k++) {
        gyro_dps[k] = g[k] == 0u ? 0.0f : 2620.0f * qimu_sensor_powi_(1.01f, g[k] - 1u) / 131.0f;
        accel_g[k] = a[k] == 0u ? 0.0f : 2620.0f * qimu_sensor_powi_(1.01f, a[k] - 1u) / 16384.0f;
    }
    return QIMU_SENSOR_OK;
}

/* Self-test bits of every axis on (on = 1) or off, in bank 2. */
static int icm20_st_bits(qimu_sensor *dev, int on)
{
    const uint8_t regs[][2] = {
        {ICM20_B2_GYRO_CONFIG_2, on ? 0x38u : 0x00u},
        {ICM20_B2_ACCEL_CONFIG_2, on ? 0x1Cu : 0x00u},
    };
    return bank_write(dev, 2, regs, 2);
}

/* The MPU-6500 family's procedure (AN6500 sections 2-3): at +-250 deg/s and +-2 g, the mean
 * of QIMU_SELFTEST_SAMPLES with the self-test off and on (20 ms to settle), the responses
 * against the factory values; the criteria of qimu_sensor_st_ratio_(). */
#define ICM20_ST_SETTLE_US 20000u

static int icm20_self_test(qimu_sensor *dev, qimu_sensor_selftest *r)
{
    qimu_sensor_config st = {1100.0f, 250.0f, 2.0f, 0, 0};
    float g_off[3], a_off[3], g_on[3], a_on[3];
    int rc = icm20_configure(dev, &st);

    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_off, a_off);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = icm20_st_bits(dev, 1);
    }
    if (rc == QIMU_SENSOR_OK) {
        qimu_sensor_delay_(dev, ICM20_ST_SETTLE_US);
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_on, a_on);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = icm20_st_bits(dev, 0);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = icm20_factory(dev, r->gyro_factory_dps, r->accel_factory_g);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_st_ratio_(r, g_off, g_on, a_off, a_on, 0.225f, 0.675f);
    return r->gyro_pass && r->accel_pass ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_SELFTEST;
}

const qimu_sensor_driver qimu_sensor_icm20948 = {
    "icm20948",
    "TDK InvenSense ICM-20948 with its AK09916 magnetometer",
    QIMU_PART_ICM20948,
    ICM20_WHO_AM_I,
    ICM20_WHO_AM_I_VALUE,
    {0x68, 0x69},
    0,
    icm20_configure,
    icm20_data_ready,
    icm20_read,
    NULL,
    icm20_self_test,
    AKM_I2C_ADDR,
    icm20_prepare,
};
