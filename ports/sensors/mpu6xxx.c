/* SPDX-License-Identifier: MIT */
/* InvenSense MPU-6050 / MPU-6000, MPU-6500 and MPU-9250 drivers (register map:
 * mpu6xxx_regs.h; the MPU-9250's AK8963: akm_regs.h). */
#include "akm_regs.h"
#include "mpu6xxx_regs.h"
#include "sensor_internal.h"

/* Gyro sensitivity [LSB/(deg/s)] per FS_SEL 0..3 (PS6050 table 6.1, PS6500 table 3.1). */
static const float gyro_fs_dps[4] = {250.0f, 500.0f, 1000.0f, 2000.0f};
static const float gyro_lsb_per_dps[4] = {131.0f, 65.5f, 32.8f, 16.4f};
/* Accel sensitivity [LSB/g] per AFS_SEL 0..3 (PS6050 table 6.2, PS6500 table 3.2). */
static const float accel_fs_g[4] = {2.0f, 4.0f, 8.0f, 16.0f};
static const float accel_lsb_per_g[4] = {16384.0f, 8192.0f, 4096.0f, 2048.0f};

/* DLPF_CFG 1..6 run the gyro at 1 kHz (RM6050 reg 26, RM6500 reg 26); the 3 dB bandwidth of
 * the gyro for each (MPU-6050 / MPU-6500) decides which one a rate gets: the widest at most
 * half the rate. The MPU-6500 accel filter (ACCEL_CONFIG2, RM6500 reg 29) uses the same index:
 * 218.1, 99, 44.8, 21.2, 10.2, 5.05 Hz. */
static const float dlpf_bw_6050[6] = {188.0f, 98.0f, 42.0f, 20.0f, 10.0f, 5.0f};
static const float dlpf_bw_6500[6] = {184.0f, 92.0f, 41.0f, 20.0f, 10.0f, 5.0f};
#define MPU_INTERNAL_RATE_HZ 1000.0f

/* Wait after DEVICE_RESET before touching the part (RM6500 reg 107 note: 100 ms). */
#define MPU_RESET_WAIT_US 100000u
/* Gyro start-up time from sleep (PS6050 table 6.1: 30 ms typical). */
#define MPU_WAKE_WAIT_US 30000u
/* Self-test settling time after the ST bits are set (AN6500: 20 ms). */
#define MPU_ST_SETTLE_US 20000u

/* The MPU-9250's accelerometer and gyro are an MPU-6500's: the same registers, scales,
 * temperature and self-test (RM9250, PS9250 sections 3.1-3.2, 3.4.2). */
static int is_6500(const qimu_sensor *dev)
{
    return dev->drv->part == QIMU_PART_MPU6500 || dev->drv->part == QIMU_PART_MPU9250;
}

/* The MPU-9250 reads its AK8963 with the auxiliary I2C master (USER_CTRL.I2C_MST_EN), which
 * every write of USER_CTRL must keep on. */
static int mag_master(const qimu_sensor *dev)
{
    return dev->drv->part == QIMU_PART_MPU9250 && dev->mag_addr != 0u;
}

/* Registers a configuration writes, computed before anything is written. */
typedef struct {
    uint8_t smplrt_div, config, gyro_config, accel_config, accel_config2, int_pin_cfg;
    float odr_hz;
    int gfs, afs;
} mpu_plan;

static int mpu_plan_config(const qimu_sensor *dev, const qimu_sensor_config *cfg, mpu_plan *p)
{
    const float *bw = is_6500(dev) ? dlpf_bw_6500 : dlpf_bw_6050;
    float div_f;
    unsigned div, i;

    p->gfs = qimu_sensor_fs_index_(gyro_fs_dps, 4, cfg->gyro_range_dps);
    p->afs = qimu_sensor_fs_index_(accel_fs_g, 4, cfg->accel_range_g);
    if (p->gfs < 0 || p->afs < 0 || !(cfg->odr_hz > 0.0f) || cfg->odr_hz > 1050.0f) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    /* Sample rate = 1 kHz / (1 + SMPLRT_DIV) with the DLPF on (RM6050 reg 25). */
    div_f = MPU_INTERNAL_RATE_HZ / cfg->odr_hz - 1.0f + 0.5f;
    if (div_f < 0.0f) {
        div_f = 0.0f;
    }
    if (div_f > 255.0f) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    div = (unsigned)div_f;
    p->odr_hz = MPU_INTERNAL_RATE_HZ / (float)(1u + div);
    if (p->odr_hz > 1.05f * cfg->odr_hz || p->odr_hz < 0.95f * cfg->odr_hz) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    p->smplrt_div = (uint8_t)div;
    for (i = 0; i < 5u && bw[i] > 0.5f * p->odr_hz; i++) {
    }
    p->config = (uint8_t)(i + 1u);
    p->accel_config2 = (uint8_t)(i + 1u); /* ACCEL_FCHOICE_B = 0: the filter is used */
    p->gyro_config = (uint8_t)(p->gfs << 3);
    p->accel_config = (uint8_t)(p->afs << 3);
    /* Active high, push-pull, 50 us pulse, status cleared by reading INT_STATUS (RM6050 reg
     * 55). These parts set DATA_RDY_INT only for an enabled interrupt, so polling needs
     * DATA_RDY_EN too: without drdy_int the pin is made open-drain active-low, which drives
     * nothing on an unconnected or pulled-up line. */
    p->int_pin_cfg = cfg->drdy_int ? 0x00u : (uint8_t)(MPU_INT_LEVEL_LOW | MPU_INT_OPEN_DRAIN);
    return QIMU_SENSOR_OK;
}

static int mpu_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    mpu_plan p;
    uint8_t id;
    int rc = mpu_plan_config(dev, cfg, &p);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    rc = qimu_sensor_wr_(dev, MPU_PWR_MGMT_1, MPU_PWR1_DEVICE_RESET);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, MPU_RESET_WAIT_US);
    rc = qimu_sensor_rd_(dev, MPU_WHO_AM_I, &id, 1);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (id != dev->drv->whoami) {
        return QIMU_SENSOR_ERR_ID;
    }
    {
        const uint8_t regs[][2] = {
            /* awake, PLL clock */
            {MPU_PWR_MGMT_1, MPU_PWR1_CLKSEL_PLL_X},
            {MPU_SMPLRT_DIV, p.smplrt_div},
            {MPU_CONFIG, p.config},
            {MPU_GYRO_CONFIG, p.gyro_config},
            {MPU_ACCEL_CONFIG, p.accel_config},
            {MPU_INT_PIN_CFG, p.int_pin_cfg},
            {MPU_INT_ENABLE, (uint8_t)(MPU_INT_DATA_RDY | (cfg->fifo ? MPU_INT_FIFO_OFLOW : 0u))},
            /* 14-byte records like the data registers, started empty (RM6050 reg 35, 106) */
            {MPU_FIFO_EN, cfg->fifo ? MPU_FIFO_EN_ALL : 0u},
            {MPU_USER_CTRL, cfg->fifo ? (uint8_t)(MPU_USER_FIFO_EN | MPU_USER_FIFO_RESET) : 0u},
        };
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, sizeof regs / sizeof regs[0]);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    if (is_6500(dev)) {
        rc = qimu_sensor_wr_(dev, MPU6500_ACCEL_CONFIG2, p.accel_config2);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    qimu_sensor_delay_(dev, MPU_WAKE_WAIT_US);
    dev->config = *cfg;
    dev->config.odr_hz = p.odr_hz;
    dev->gyro_rad_s_per_lsb = QIMU_DEG_TO_RAD / gyro_lsb_per_dps[p.gfs];
    dev->accel_m_s2_per_lsb = QIMU_STANDARD_GRAVITY_M_S2 / accel_lsb_per_g[p.afs];
    if (is_6500(dev)) {
        /* TEMP_degC = (TEMP_OUT - RoomTemp_Offset) / 333.87 + 21, offset 0 (RM6500 reg 65). */
        dev->temp_c_per_lsb = 1.0f / 333.87f;
        dev->temp_offset_c = 21.0f;
    } else {
        /* Temperature in degC = TEMP_OUT / 340 + 36.53 (RM6050 reg 65). */
        dev->temp_c_per_lsb = 1.0f / 340.0f;
        dev->temp_offset_c = 36.53f;
    }
    dev->fifo_packet_bytes = cfg->fifo ? (uint8_t)MPU_DATA_BYTES : 0u;
    return QIMU_SENSOR_OK;
}

static int mpu_data_ready(qimu_sensor *dev)
{
    return qimu_sensor_status_ready_(dev, MPU_INT_STATUS, MPU_INT_DATA_RDY);
}

/* ACCEL_XOUT_H .. GYRO_ZOUT_L: accel X Y Z, temperature, gyro X Y Z (RM6050 reg 59-72); the
 * FIFO records with MPU_FIFO_EN_ALL have the same layout. */
static void mpu_convert(const qimu_sensor *dev, const uint8_t *b, qimu_sensor_sample *out)
{
    unsigned k;
    for (k = 0; k < 3; k++) {
        out->accel_m_s2[k] = (float)qimu_sensor_be16_(&b[2 * k]) * dev->accel_m_s2_per_lsb;
        out->gyro_rad_s[k] = (float)qimu_sensor_be16_(&b[8 + 2 * k]) * dev->gyro_rad_s_per_lsb;
        out->mag_ut[k] = 0.0f;
    }
    out->has_mag = 0;
    out->temp_c = (float)qimu_sensor_be16_(&b[6]) * dev->temp_c_per_lsb + dev->temp_offset_c;
}

#if MPU_INT_STATUS + 1 != MPU_ACCEL_XOUT_H
#error "INT_STATUS must come just before the data registers"
#endif

/* INT_STATUS in the same burst as the data: reading it clears DATA_RDY_INT (RM6050 reg 58),
 * so a sample read on its INT pulse is not announced again to a later status poll (qimud
 * polls when the line stops toggling) and read twice. With the FIFO on the data alone: the
 * read would clear FIFO_OFLOW_INT, which mpu_fifo_read() must see. */
static int mpu_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    uint8_t b[1 + MPU_DATA_BYTES];
    size_t skip = dev->config.fifo ? 1u : 0u;
    int rc = qimu_sensor_rd_(dev, (uint8_t)(MPU_INT_STATUS + skip), &b[skip], sizeof b - skip);

    if (rc == QIMU_SENSOR_OK) {
        mpu_convert(dev, &b[1], out);
    }
    return rc;
}

static int mpu_fifo_reset(qimu_sensor *dev)
{
    return qimu_sensor_wr_(dev, MPU_USER_CTRL,
                           (uint8_t)(MPU_USER_FIFO_EN | MPU_USER_FIFO_RESET |
                                     (mag_master(dev) ? MPU_USER_I2C_MST_EN : 0u)));
}

/* The FIFO loses its oldest bytes when it overflows (RM6050 reg 116), so after FIFO_OFLOW_INT,
 * or a count that is not whole records, the records are out of step: reset it. */
static int mpu_fifo_read(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n)
{
    uint8_t st, cnt[2], b[2 * MPU_DATA_BYTES];
    size_t count, avail, got = 0;
    int rc = qimu_sensor_rd_(dev, MPU_INT_STATUS, &st, 1);

    if (rc == QIMU_SENSOR_OK && (st & MPU_INT_FIFO_OFLOW) == 0u) {
        rc = qimu_sensor_rd_(dev, MPU_FIFO_COUNTH, cnt, 2); /* high byte first: latches both */
        count = ((size_t)cnt[0] << 8) | cnt[1];
        if (rc == QIMU_SENSOR_OK && count % MPU_DATA_BYTES == 0u) {
            avail = count / MPU_DATA_BYTES;
            if (avail == 0) {
                return QIMU_SENSOR_ERR_NO_DATA;
            }
            avail = avail < max ? avail : max;
            while (got < avail) {
                size_t k, chunk = avail - got >= 2 ? 2 : 1;
                rc = qimu_sensor_rd_(dev, MPU_FIFO_R_W, b, chunk * MPU_DATA_BYTES);
                if (rc != QIMU_SENSOR_OK) {
                    *n = got;
                    return got > 0 ? QIMU_SENSOR_OK : rc;
                }
                for (k = 0; k < chunk; k++) {
                    mpu_convert(dev, &b[k * MPU_DATA_BYTES], &out[got++]);
                }
            }
            *n = got;
            return QIMU_SENSOR_OK;
        }
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    rc = mpu_fifo_reset(dev);
    return rc != QIMU_SENSOR_OK ? rc : QIMU_SENSOR_ERR_OVERFLOW;
}

/* Factory self-test responses from the OTP codes, in deg/s and g at the self-test full scales.
 * MPU-6050 (RM6050 reg 13-16, "Obtaining the ... Factory Trim (FT) Value"), at +-250 deg/s and
 * +-8 g: FT[Xg] = 25 * 131 * 1.046^(XG_TEST - 1) LSB, FT[Yg] the same negated, FT[Zg] as X;
 * FT[Xa] = 4096 * 0.34 * (0.92 / 0.34)^((XA_TEST - 1) / (2^5 - 2)) LSB; 0 when the code is 0.
 * MPU-6500 (AN6500 section 3), at +-250 deg/s and +-2 g: ST_OTP = 2620 * 1.01^(code - 1) LSB,
 * 0 when the code is 0. */
#define MPU6050_ACCEL_ST_STEP 1.0337375617108926f /* (0.92 / 0.34)^(1 / 30) */

static int mpu_factory(const qimu_sensor *dev, float gyro_dps[3], float accel_g[3])
{
    uint8_t b[4];
    unsigned k;
    int rc;

    if (is_6500(dev)) {
        uint8_t a[3];
        rc = qimu_sensor_rd_(dev, MPU6500_SELF_TEST_X_GYRO, b, 3);
        if (rc == QIMU_SENSOR_OK) {
            rc = qimu_sensor_rd_(dev, MPU6500_SELF_TEST_X_ACCEL, a, 3);
        }
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        for (k = 0; k < 3; k++) {
            gyro_dps[k] =
                b[k] == 0u ? 0.0f : 2620.0f * qimu_sensor_powi_(1.01f, b[k] - 1u) / 131.0f;
            accel_g[k] =
                a[k] == 0u ? 0.0f : 2620.0f * qimu_sensor_powi_(1.01f, a[k] - 1u) / 16384.0f;
        }
        return QIMU_SENSOR_OK;
    }
    rc = qimu_sensor_rd_(dev, MPU6050_SELF_TEST_X, b, 4);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    for (k = 0; k < 3; k++) {
        unsigned g = b[k] & 0x1Fu;
        unsigned a = (((unsigned)b[k] >> 3) & 0x1Cu) | (((unsigned)b[3] >> (4u - 2u * k)) & 0x03u);
        gyro_dps[k] = g == 0u ? 0.0f : 25.0f * qimu_sensor_powi_(1.046f, g - 1u);
        if (k == 1) {
            gyro_dps[k] = -gyro_dps[k];
        }
        accel_g[k] = a == 0u ? 0.0f : 0.34f * qimu_sensor_powi_(MPU6050_ACCEL_ST_STEP, a - 1u);
    }
    return QIMU_SENSOR_OK;
}

/* Limits. MPU-6050: change from factory trim within +-14 % (PS6050 tables 6.1 and 6.2,
 * "Self-Test Response ... Relative"). MPU-6500 (AN6500 section 3): gyro response / ST_OTP
 * > 0.5, or >= 60 deg/s without an OTP value, and |offset| <= 20 deg/s; accel 0.5 < response
 * / ST_OTP < 1.5, or 225 ... 675 mg without an OTP value. */
static int mpu_self_test(qimu_sensor *dev, qimu_sensor_selftest *r)
{
    qimu_sensor_config st;
    float g_off[3], a_off[3], g_on[3], a_on[3];
    unsigned k;
    int rc;
    int m6500 = is_6500(dev);

    st.odr_hz = 1000.0f;
    st.gyro_range_dps = 250.0f;
    st.accel_range_g = m6500 ? 2.0f : 8.0f;
    st.drdy_int = 0;
    st.fifo = 0;
    rc = mpu_configure(dev, &st);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    /* AN6500: DLPF at 92 Hz (gyro) and 99 Hz (accel) for the self-test. */
    rc = qimu_sensor_wr_(dev, MPU_CONFIG, 2);
    if (rc == QIMU_SENSOR_OK && m6500) {
        rc = qimu_sensor_wr_(dev, MPU6500_ACCEL_CONFIG2, 2);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_off, a_off);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, MPU_GYRO_CONFIG, 0xE0u);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, MPU_ACCEL_CONFIG, (uint8_t)(0xE0u | (m6500 ? 0u : 2u << 3)));
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, MPU_ST_SETTLE_US);
    rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_on, a_on);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, MPU_GYRO_CONFIG, 0x00u);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, MPU_ACCEL_CONFIG, (uint8_t)(m6500 ? 0u : 2u << 3));
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = mpu_factory(dev, r->gyro_factory_dps, r->accel_factory_g);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (m6500) {
        qimu_sensor_st_ratio_(r, g_off, g_on, a_off, a_on, 0.225f, 0.675f);
        return r->gyro_pass && r->accel_pass ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_SELFTEST;
    }
    r->gyro_pass = 1;
    r->accel_pass = 1;
    for (k = 0; k < 3; k++) {
        float gf = r->gyro_factory_dps[k], af = r->accel_factory_g[k];
        r->gyro_response_dps[k] = g_on[k] - g_off[k];
        r->accel_response_g[k] = a_on[k] - a_off[k];
        /* No factory value: the relative limit cannot be checked, which fails (ratio 0). */
        r->gyro_ratio[k] = qimu_sensor_nonzero_(gf) ? r->gyro_response_dps[k] / gf : 0.0f;
        r->accel_ratio[k] = qimu_sensor_nonzero_(af) ? r->accel_response_g[k] / af : 0.0f;
        if (!(r->gyro_ratio[k] >= 1.0f - 0.14f && r->gyro_ratio[k] <= 1.0f + 0.14f)) {
            r->gyro_pass = 0;
        }
        if (!(r->accel_ratio[k] >= 1.0f - 0.14f && r->accel_ratio[k] <= 1.0f + 0.14f)) {
            r->accel_pass = 0;
        }
    }
    return r->gyro_pass && r->accel_pass ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_SELFTEST;
}

/* ------------------------------------------------------------------------------------------ */
/* MPU-9250: the MPU-6500 with an AK8963 on its auxiliary I2C bus (PS9250 section 7.14).
 *
 * How the magnetometer is reached is the choice InvenSense's own Embedded MotionDriver makes:
 * pass-through (INT_PIN_CFG.BYPASS_EN with the master off joins the auxiliary bus to the host
 * bus) only to set the AK8963 up, reading its fuse ROM with ordinary host reads; then the
 * part's I2C master reads ST1 .. ST2 into EXT_SENS_DATA_00 .. 07 at every sample (slave 0,
 * PS9250 7.13). So a sample is one burst from I2C_MST_STATUS through EXT_SENS_DATA_07, the
 * magnetometer read in step with the accel and gyro, and the host bus carries one transfer
 * per sample instead of two, on every adapter (an SMBus block read holds the 27 bytes).
 * WAIT_FOR_ES holds data-ready until the slave's data is in. */

#if MPU_GYRO_ZOUT_L + 1 != MPU_EXT_SENS_DATA_00
#error "EXT_SENS_DATA_00 must come just after the data registers"
#endif

static int mpu9250_mag_setup(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    uint8_t pin = cfg->drdy_int ? 0x00u : (uint8_t)(MPU_INT_LEVEL_LOW | MPU_INT_OPEN_DRAIN);
    int rc = qimu_sensor_wr_(dev, MPU_INT_PIN_CFG, (uint8_t)(pin | MPU_INT_BYPASS_EN));

    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_akm_setup_(dev, &qimu_akm_ak8963);
    }
    if (rc == QIMU_SENSOR_OK) {
        const uint8_t regs[][2] = {
            {MPU_INT_PIN_CFG, pin}, /* bypass closed: the AK8963 leaves the host bus */
            {MPU_I2C_MST_CTRL, MPU_I2C_MST_WAIT_FOR_ES | MPU_I2C_MST_CLK_400KHZ},
            {MPU_I2C_SLV0_ADDR, (uint8_t)(MPU_I2C_SLV_READ | dev->mag_addr)},
            {MPU_I2C_SLV0_REG, AK8963_ST1},
            {MPU_I2C_SLV0_CTRL, (uint8_t)(MPU_I2C_SLV_EN | AK8963_BLOCK_BYTES)},
            {MPU_USER_CTRL, (uint8_t)(MPU_USER_I2C_MST_EN | (cfg->fifo ? MPU_USER_FIFO_EN : 0u))},
        };
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, sizeof regs / sizeof regs[0]);
    }
    return rc;
}

static int mpu9250_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    int rc = mpu_configure(dev, cfg);

    if (rc != QIMU_SENSOR_OK || dev->mag_addr == 0u) {
        return rc;
    }
    rc = mpu9250_mag_setup(dev, cfg);
    /* The FIFO records hold no magnetometer readings. */
    dev->mag_rate_hz = rc == QIMU_SENSOR_OK && !cfg->fifo && AKM_RATE_HZ < dev->config.odr_hz
                           ? AKM_RATE_HZ
                           : 0.0f;
    return rc;
}

/* I2C_MST_STATUS .. EXT_SENS_DATA_07 in one burst (27 bytes): the master's status (reading it
 * clears it: RM9250 reg 54), INT_PIN_CFG, INT_ENABLE, INT_STATUS (clears data-ready, as
 * mpu_read()), the data, the AK8963's ST1 .. ST2. A reading the master got no answer for
 * (I2C_SLV0_NACK) is an old copy: dropped and counted. With the FIFO on, from ACCEL_XOUT_H (a
 * read of INT_STATUS would clear FIFO_OFLOW_INT) and without that check. */
#define MPU9250_BURST_FROM   MPU_I2C_MST_STATUS
#define MPU9250_STATUS_BYTES (MPU_ACCEL_XOUT_H - MPU9250_BURST_FROM)

static int mpu9250_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    uint8_t b[MPU9250_STATUS_BYTES + MPU_DATA_BYTES + AK8963_BLOCK_BYTES];
    size_t skip = dev->config.fifo ? (size_t)MPU9250_STATUS_BYTES : 0u;
    int rc;

    if (dev->mag_addr == 0u) {
        return mpu_read(dev, out);
    }
    rc = qimu_sensor_rd_(dev, (uint8_t)(MPU9250_BURST_FROM + skip), &b[skip], sizeof b - skip);
    if (rc == QIMU_SENSOR_OK) {
        mpu_convert(dev, &b[MPU9250_STATUS_BYTES], out);
        if (skip == 0u && (b[0] & MPU_I2C_SLV0_NACK) != 0u) {
            dev->mag_read_errors++;
            return QIMU_SENSOR_OK; /* has_mag 0 from mpu_convert() */
        }
        qimu_akm_convert_(dev, &qimu_akm_ak8963, &b[MPU9250_STATUS_BYTES + MPU_DATA_BYTES], out);
    }
    return rc;
}

const qimu_sensor_driver qimu_sensor_mpu6050 = {
    "mpu6050",
    "InvenSense MPU-6050 / MPU-6000",
    QIMU_PART_MPU6050,
    MPU_WHO_AM_I,
    MPU6050_WHO_AM_I_VALUE,
    {0x68, 0x69},
    1,
    mpu_configure,
    mpu_data_ready,
    mpu_read,
    mpu_fifo_read,
    mpu_self_test,
    0,
    NULL,
};

const qimu_sensor_driver qimu_sensor_mpu6500 = {
    "mpu6500",
    "InvenSense MPU-6500",
    QIMU_PART_MPU6500,
    MPU_WHO_AM_I,
    MPU6500_WHO_AM_I_VALUE,
    {0x68, 0x69},
    1,
    mpu_configure,
    mpu_data_ready,
    mpu_read,
    mpu_fifo_read,
    mpu_self_test,
    0,
    NULL,
};

const qimu_sensor_driver qimu_sensor_mpu9250 = {
    "mpu9250",
    "InvenSense MPU-9250 with its AK8963 magnetometer",
    QIMU_PART_MPU9250,
    MPU_WHO_AM_I,
    MPU9250_WHO_AM_I_VALUE,
    {0x68, 0x69},
    1,
    mpu9250_configure,
    mpu_data_ready,
    mpu9250_read,
    mpu_fifo_read,
    mpu_self_test,
    AKM_I2C_ADDR,
    NULL,
};
