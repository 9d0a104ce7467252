/* SPDX-License-Identifier: MIT */
/* TDK InvenSense ICM-42688-P driver (register map: icm42688_regs.h). */
#include "icm42688_regs.h"
#include "sensor_internal.h"

/* GYRO_FS_SEL 0..7 and sensitivity [LSB/(deg/s)] (DS42688 table 1, GYRO_CONFIG0). */
static const float gyro_fs_dps[8] = {2000.0f, 1000.0f, 500.0f, 250.0f,
                                     125.0f,  62.5f,   31.25f, 15.625f};
static const float gyro_lsb_per_dps[8] = {16.4f,  32.8f,  65.5f,   131.0f,
                                          262.0f, 524.3f, 1048.6f, 2097.2f};
/* ACCEL_FS_SEL 0..3 and sensitivity [LSB/g] (DS42688 table 2, ACCEL_CONFIG0). */
static const float accel_fs_g[4] = {16.0f, 8.0f, 4.0f, 2.0f};
static const float accel_lsb_per_g[4] = {2048.0f, 4096.0f, 8192.0f, 16384.0f};
/* GYRO_ODR / ACCEL_ODR codes and their rates in low-noise mode (GYRO_CONFIG0, ACCEL_CONFIG0). */
static const float odr_hz_table[12] = {32000.0f, 16000.0f, 8000.0f, 4000.0f, 2000.0f, 1000.0f,
                                       500.0f,   200.0f,   100.0f,  50.0f,   25.0f,   12.5f};
static const uint8_t odr_code[12] = {1, 2, 3, 4, 5, 6, 15, 7, 8, 9, 10, 11};

/* Soft reset: wait 1 ms (DEVICE_CONFIG). Sensors on: no register writes for 200 us, gyro valid
 * after 45 ms (DS42688 section 12, PWR_MGMT0). */
#define ICM_RESET_WAIT_US 1000u
#define ICM_MODE_WAIT_US  200u
#define ICM_START_WAIT_US 45000u
/* Self-test waits (eMD procedure): 200 ms after enabling the gyro self-test, 25 ms the accel. */
#define ICM_ST_SETTLE_US       200000u
#define ICM_ST_ACCEL_SETTLE_US 25000u

#define ICM_PWR_GYRO_ACCEL_LN    0x0Fu
#define ICM_FIFO_TEMP_GYRO_ACCEL 0x07u

static int icm_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    int gfs = qimu_sensor_fs_index_(gyro_fs_dps, 8, cfg->gyro_range_dps);
    int afs = qimu_sensor_fs_index_(accel_fs_g, 4, cfg->accel_range_g);
    int odr = qimu_sensor_pick_rate_(odr_hz_table, 12, cfg->odr_hz);
    uint8_t id;
    int rc;

    if (gfs < 0 || afs < 0 || odr < 0) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    rc = qimu_sensor_wr_(dev, ICM_REG_BANK_SEL, 0);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_DEVICE_CONFIG, 0x01u);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, ICM_RESET_WAIT_US);
    rc = qimu_sensor_rd_(dev, ICM_WHO_AM_I, &id, 1);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (id != ICM_WHO_AM_I_VALUE) {
        return QIMU_SENSOR_ERR_ID;
    }
    {
        /* INT1 pulsed, push-pull, active high (INT_CONFIG); INT_ASYNC_RESET cleared, 100 us
         * pulses (INT_CONFIG1: the datasheet asks for 0 for proper INT pin operation); the
         * data-ready interrupt routed to INT1 or nothing (INT_SOURCE0). The status bit in
         * INT_STATUS is set either way, so polling works without the pin.
         * Polled, DATA_RDY_INT clears on the sensor data read (INT_CONFIG0 UI_DRDY_INT_CLEAR =
         * 10), not on the status read: the data_ready() poll leaves it for the read, and the
         * read clears it without reading INT_STATUS. A burst that ran on to INT_STATUS (after
         * the data, past TMST_FSYNC) would clear the flag of a sample that became ready during
         * the burst, and that sample would be lost. With the FIFO on, the reset value: the
         * FIFO read finds FIFO_FULL in INT_STATUS and the data registers are not read. */
        const uint8_t regs[][2] = {
            {ICM_INT_CONFIG, 0x03u},
            {ICM_INT_CONFIG0, cfg->fifo ? ICM_DRDY_CLEAR_ON_STATUS : ICM_DRDY_CLEAR_ON_DATA},
            {ICM_INT_CONFIG1, 0x00u},
            {ICM_INT_SOURCE0, cfg->drdy_int ? ICM_INT_DATA_RDY : 0x00u},
            {ICM_GYRO_CONFIG0, (uint8_t)((unsigned)gfs << 5 | odr_code[odr])},
            {ICM_ACCEL_CONFIG0, (uint8_t)((unsigned)afs << 5 | odr_code[odr])},
            /* Packet 3 (accel, gyro, temperature, timestamp); stop when full, so an overflow
             * is seen as FIFO_FULL instead of silently lost samples. */
            {ICM_FIFO_CONFIG1, cfg->fifo ? ICM_FIFO_TEMP_GYRO_ACCEL : 0x00u},
            {ICM_FIFO_CONFIG, cfg->fifo ? ICM_FIFO_MODE_STOP_ON_FULL : 0x00u},
            {ICM_PWR_MGMT0, ICM_PWR_GYRO_ACCEL_LN},
        };
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, sizeof regs / sizeof regs[0]);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    qimu_sensor_delay_(dev, ICM_START_WAIT_US);
    if (cfg->fifo) {
        /* Drop what was queued while the sensors started. */
        rc = qimu_sensor_wr_(dev, ICM_SIGNAL_PATH_RESET, 0x02u);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    dev->config = *cfg;
    dev->config.odr_hz = odr_hz_table[odr];
    dev->gyro_rad_s_per_lsb = QIMU_DEG_TO_RAD / gyro_lsb_per_dps[gfs];
    dev->accel_m_s2_per_lsb = QIMU_STANDARD_GRAVITY_M_S2 / accel_lsb_per_g[afs];
    /* Temperature in degC = TEMP_DATA / 132.48 + 25 (TEMP_DATA1). */
    dev->temp_c_per_lsb = 1.0f / 132.48f;
    dev->temp_offset_c = 25.0f;
    dev->fifo_packet_bytes = cfg->fifo ? (uint8_t)ICM_FIFO_PACKET3_BYTES : 0u;
    return QIMU_SENSOR_OK;
}

static int icm_data_ready(qimu_sensor *dev)
{
    return qimu_sensor_status_ready_(dev, ICM_INT_STATUS, ICM_INT_DATA_RDY);
}

/* accel X Y Z then gyro X Y Z, big-endian, at a and g. */
static void icm_convert(const qimu_sensor *dev, const uint8_t *a, const uint8_t *g,
                        qimu_sensor_sample *out)
{
    unsigned k;
    for (k = 0; k < 3; k++) {
        out->accel_m_s2[k] = (float)qimu_sensor_be16_(&a[2 * k]) * dev->accel_m_s2_per_lsb;
        out->gyro_rad_s[k] = (float)qimu_sensor_be16_(&g[2 * k]) * dev->gyro_rad_s_per_lsb;
        out->mag_ut[k] = 0.0f;
    }
    out->has_mag = 0;
}

/* The data alone: polled, reading them clears DATA_RDY_INT (INT_CONFIG0 set in
 * icm_configure()), so a sample read on its INT pulse is not announced again to a later
 * status poll (qimud polls when the line stops toggling) and read twice. */
static int icm_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    uint8_t b[ICM_DATA_BYTES];
    int rc = qimu_sensor_rd_(dev, ICM_TEMP_DATA1, b, sizeof b);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    /* TEMP_DATA1 .. GYRO_DATA_Z0: temperature, accel X Y Z, gyro X Y Z. */
    icm_convert(dev, &b[2], &b[8], out);
    out->temp_c = (float)qimu_sensor_be16_(&b[0]) * dev->temp_c_per_lsb + dev->temp_offset_c;
    return QIMU_SENSOR_OK;
}

static int icm_fifo_flush(qimu_sensor *dev)
{
    return qimu_sensor_wr_(dev, ICM_SIGNAL_PATH_RESET, 0x02u);
}

static int icm_fifo_read(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n)
{
    uint8_t st, cnt[2];
    uint8_t b[2 * ICM_FIFO_PACKET3_BYTES];
    size_t avail, got = 0;
    int rc = qimu_sensor_rd_(dev, ICM_INT_STATUS, &st, 1);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if ((st & ICM_INT_FIFO_FULL) != 0u) {
        rc = icm_fifo_flush(dev);
        return rc != QIMU_SENSOR_OK ? rc : QIMU_SENSOR_ERR_OVERFLOW;
    }
    rc = qimu_sensor_rd_(dev, ICM_FIFO_COUNTH, cnt, 2);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    avail = (((size_t)cnt[0] << 8) | cnt[1]) / ICM_FIFO_PACKET3_BYTES;
    if (avail == 0) {
        return QIMU_SENSOR_ERR_NO_DATA;
    }
    if (avail > max) {
        avail = max;
    }
    /* At most two packets per read (QIMU_BUS_MAX_READ); FIFO_DATA does not auto-increment. */
    while (got < avail) {
        size_t k, chunk = avail - got >= 2 ? 2 : 1;
        rc = qimu_sensor_rd_(dev, ICM_FIFO_DATA, b, chunk * ICM_FIFO_PACKET3_BYTES);
        if (rc != QIMU_SENSOR_OK) {
            *n = got;
            return got > 0 ? QIMU_SENSOR_OK : rc;
        }
        for (k = 0; k < chunk; k++) {
            const uint8_t *p = &b[k * ICM_FIFO_PACKET3_BYTES];
            const uint8_t want = ICM_FIFO_HDR_ACCEL | ICM_FIFO_HDR_GYRO;
            if ((p[0] & (ICM_FIFO_HDR_EMPTY | ICM_FIFO_HDR_20BIT | want)) != want) {
                /* Not a packet 3: out of step with the FIFO; start again from empty. */
                *n = 0;
                rc = icm_fifo_flush(dev);
                return rc != QIMU_SENSOR_OK ? rc : QIMU_SENSOR_ERR_OVERFLOW;
            }
            icm_convert(dev, &p[1], &p[7], &out[got]);
            /* FIFO temperature: one byte, degC = raw / 2.07 + 25 (DS42688 section 6). */
            out[got].temp_c =
                (float)(int8_t)(p[13] >= 128u ? (int)p[13] - 256 : (int)p[13]) / 2.07f + 25.0f;
            got++;
        }
    }
    *n = got;
    return QIMU_SENSOR_OK;
}

/* Self-test (eMD procedure for the ICM-426xx family; codes in banks 1 and 2): gyro at
 * +-250 deg/s and accel at +-4 g, 1 kHz, 200 samples averaged with the self-test off and on.
 * ST_OTP = 2620 / 2^(3 - FS_SEL code of 250 deg/s or 4 g... ) * 1.01^(code - 1) LSB, which is
 * 2620 LSB at 250 deg/s (20.0 deg/s) and 1310 LSB at 4 g (0.16 g). Limits: gyro |response| /
 * ST_OTP > 0.5 (>= 60 deg/s without OTP) and |offset| <= 20 deg/s; accel 0.5 < ratio < 1.5
 * (50 ... 1200 mg without OTP). */
static int icm_self_test(qimu_sensor *dev, qimu_sensor_selftest *r)
{
    qimu_sensor_config st;
    float g_off[3], a_off[3], g_on[3], a_on[3], unused[3];
    uint8_t gc[3], ac[3];
    unsigned k;
    int rc;

    st.odr_hz = 1000.0f;
    st.gyro_range_dps = 250.0f;
    st.accel_range_g = 4.0f;
    st.drdy_int = 0;
    st.fifo = 0;
    rc = icm_configure(dev, &st);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_off, a_off);
    }
    /* Gyro first (EN_GX/GY/GZ, 200 ms to settle), then the accel (ACCEL_ST_POWER and
     * EN_AX/AY/AZ, 25 ms), as the eMD procedure does; each keeps the other's "on" average. */
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_SELF_TEST_CONFIG, 0x07u);
    }
    if (rc == QIMU_SENSOR_OK) {
        qimu_sensor_delay_(dev, ICM_ST_SETTLE_US);
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, g_on, unused);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_SELF_TEST_CONFIG, 0x78u);
    }
    if (rc == QIMU_SENSOR_OK) {
        qimu_sensor_delay_(dev, ICM_ST_ACCEL_SETTLE_US);
        rc = qimu_sensor_average_(dev, QIMU_SELFTEST_SAMPLES, unused, a_on);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_SELF_TEST_CONFIG, 0x00u);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_REG_BANK_SEL, 1);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_rd_(dev, ICM_B1_XG_ST_DATA, gc, 3);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_REG_BANK_SEL, 2);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_rd_(dev, ICM_B2_XA_ST_DATA, ac, 3);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, ICM_REG_BANK_SEL, 0);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    for (k = 0; k < 3; k++) {
        r->gyro_factory_dps[k] =
            gc[k] == 0u ? 0.0f : 2620.0f * qimu_sensor_powi_(1.01f, gc[k] - 1u) / 131.0f;
        r->accel_factory_g[k] =
            ac[k] == 0u ? 0.0f : 1310.0f * qimu_sensor_powi_(1.01f, ac[k] - 1u) / 8192.0f;
    }
    qimu_sensor_st_ratio_(r, g_off, g_on, a_off, a_on, 0.05f, 1.2f);
    return r->gyro_pass && r->accel_pass ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_SELFTEST;
}

const qimu_sensor_driver qimu_sensor_icm42688 = {
    "icm42688",
    "TDK InvenSense ICM-42688-P",
    QIMU_PART_ICM42688P,
    ICM_WHO_AM_I,
    ICM_WHO_AM_I_VALUE,
    {0x68, 0x69},
    1,
    icm_configure,
    icm_data_ready,
    icm_read,
    icm_fifo_read,
    icm_self_test,
    0,
    NULL,
};
