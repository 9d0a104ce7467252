/* SPDX-License-Identifier: MIT */
/* ST LSM6DSOX driver, optionally with a LIS3MDL magnetometer (register maps: lsm6dsox_regs.h). */
#include "lsm6dsox_regs.h"
#include "sensor_internal.h"

/* Sensitivities (DSOX table 2): gyro [mdps/LSB] for FS_G 0..3 = 250, 500, 1000, 2000 dps and
 * 4.375 at 125 dps; accel [mg/LSB] for FS_XL 0..3 = 2, 16, 4, 8 g (that order in CTRL1_XL). */
static const float gyro_fs_dps[4] = {250.0f, 500.0f, 1000.0f, 2000.0f};
static const float gyro_mdps_per_lsb[4] = {8.75f, 17.5f, 35.0f, 70.0f};
static const float accel_fs_g[4] = {2.0f, 16.0f, 4.0f, 8.0f};
static const float accel_mg_per_lsb[4] = {0.061f, 0.488f, 0.122f, 0.244f};
/* ODR_XL / ODR_G codes 1..10 in high-performance mode (CTRL1_XL, CTRL2_G). */
static const float odr_hz_table[10] = {12.5f,  26.0f,  52.0f,   104.0f,  208.0f,
                                       416.0f, 833.0f, 1666.0f, 3332.0f, 6667.0f};
/* LIS3MDL: 6842 LSB/gauss at +-4 gauss, 2281 at +-12 gauss (DS3M table 3); 1 gauss = 100 uT. */
#define LIS3MDL_LSB_PER_GAUSS_4  6842.0f
#define LIS3MDL_LSB_PER_GAUSS_12 2281.0f
/* LIS3MDL output data rate with DO = 7 and FAST_ODR = 0 (DS3M, CTRL_REG1 description). */
#define LIS3MDL_ODR_HZ 80.0f

/* Software reset: the bit clears itself within 50 us (DSOX CTRL3_C); turn-on time 35 ms
 * (DSOX table 4). LIS3MDL: SOFT_RST, then wait (DS3M table 3: 1 ms boot is ample). */
#define LSM_RESET_WAIT_US     1000u
#define LSM_START_WAIT_US     35000u
#define LIS3MDL_RESET_WAIT_US 1000u
/* Self-test (STSO): wait 100 ms after changing the configuration or the self-test bits, drop
 * one sample, average five. LIS3MDL: 60 ms. */
#define LSM_ST_WAIT_US     100000u
#define LSM_ST_SAMPLES     5u
#define LIS3MDL_ST_WAIT_US 60000u

static int mag_wr(const qimu_sensor *dev, uint8_t reg, uint8_t v)
{
    return dev->bus.write_reg(dev->bus.ctx, dev->mag_addr, reg, v);
}

static int mag_rd(const qimu_sensor *dev, uint8_t reg, uint8_t *b, size_t n)
{
    return dev->bus.read_regs(dev->bus.ctx, dev->mag_addr,
                              (uint8_t)(n > 1 ? reg | LIS3MDL_AUTO_INC : reg), b, n);
}

/* LIS3MDL: reset, identity, ultra-high performance on every axis at 80 Hz, continuous, BDU. */
static int mag_configure(qimu_sensor *dev, int fs_12_gauss)
{
    uint8_t id;
    int rc = mag_wr(dev, LIS3MDL_CTRL_REG2, 0x04u);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, LIS3MDL_RESET_WAIT_US);
    rc = mag_rd(dev, LIS3MDL_WHO_AM_I, &id, 1);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (id != LIS3MDL_WHO_AM_I_VALUE) {
        return QIMU_SENSOR_ERR_ID;
    }
    {
        const uint8_t regs[][2] = {
            {LIS3MDL_CTRL_REG1, 0x7Cu}, /* OM = 3, DO = 7 (LIS3MDL_ODR_HZ) */
            {LIS3MDL_CTRL_REG2, fs_12_gauss ? 0x40u : 0x00u},
            {LIS3MDL_CTRL_REG4, 0x0Cu}, /* OMZ = 3 */
            {LIS3MDL_CTRL_REG5, 0x40u}, /* BDU */
            {LIS3MDL_CTRL_REG3, 0x00u}, /* continuous conversion */
        };
        rc = qimu_sensor_write_regs_(dev, dev->mag_addr, regs, sizeof regs / sizeof regs[0]);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    dev->mag_ut_per_lsb =
        100.0f / (fs_12_gauss ? LIS3MDL_LSB_PER_GAUSS_12 : LIS3MDL_LSB_PER_GAUSS_4);
    return QIMU_SENSOR_OK;
}

static int lsm_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    int gfs = qimu_sensor_fs_index_(gyro_fs_dps, 4, cfg->gyro_range_dps);
    int afs = qimu_sensor_fs_index_(accel_fs_g, 4, cfg->accel_range_g);
    int g125 = cfg->gyro_range_dps > 124.999f && cfg->gyro_range_dps < 125.001f;
    int odr = qimu_sensor_pick_rate_(odr_hz_table, 10, cfg->odr_hz);
    uint8_t id, odr_bits;
    int rc;

    if ((gfs < 0 && !g125) || afs < 0 || odr < 0) {
        return QIMU_SENSOR_ERR_CONFIG;
    }
    odr_bits = (uint8_t)((unsigned)(odr + 1) << 4);
    rc = qimu_sensor_wr_(dev, LSM_CTRL3_C, LSM_CTRL3_SW_RESET);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, LSM_RESET_WAIT_US);
    rc = qimu_sensor_rd_(dev, LSM_WHO_AM_I, &id, 1);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (id != LSM_WHO_AM_I_VALUE) {
        return QIMU_SENSOR_ERR_ID;
    }
    {
        /* BDU: output registers not updated between the reads of a sample; data-ready on
         * INT1 as 75 us pulses (COUNTER_BDR_REG1), from the gyro (the filter's clock). */
        const uint8_t regs[][2] = {
            {LSM_CTRL3_C, LSM_CTRL3_BDU | LSM_CTRL3_IF_INC},
            {LSM_COUNTER_BDR_REG1, 0x80u},
            {LSM_INT1_CTRL, cfg->drdy_int ? LSM_STATUS_GDA : 0x00u},
            {LSM_CTRL1_XL, (uint8_t)(odr_bits | (unsigned)afs << 2)},
            {LSM_CTRL2_G, (uint8_t)(odr_bits | (g125 ? 0x02u : (unsigned)gfs << 2))},
            /* Batch both at the output rate; stop when full, so an overrun is seen. */
            {LSM_FIFO_CTRL3, cfg->fifo ? (uint8_t)(odr_bits | (odr_bits >> 4)) : 0x00u},
            {LSM_FIFO_CTRL4, cfg->fifo ? LSM_FIFO_MODE_FIFO : 0x00u},
        };
        rc = qimu_sensor_write_regs_(dev, dev->addr, regs, sizeof regs / sizeof regs[0]);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    if (dev->mag_addr != 0u) {
        rc = mag_configure(dev, 0);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    qimu_sensor_delay_(dev, LSM_START_WAIT_US);
    dev->config = *cfg;
    dev->config.odr_hz = odr_hz_table[odr];
    dev->gyro_rad_s_per_lsb = (g125 ? 4.375f : gyro_mdps_per_lsb[gfs]) * 1e-3f * QIMU_DEG_TO_RAD;
    dev->accel_m_s2_per_lsb = accel_mg_per_lsb[afs] * 1e-3f * QIMU_STANDARD_GRAVITY_M_S2;
    /* Temperature: 256 LSB/degC, 0 at 25 degC (DSOX table 3). */
    dev->temp_c_per_lsb = 1.0f / 256.0f;
    dev->temp_offset_c = 25.0f;
    dev->fifo_packet_bytes = cfg->fifo ? (uint8_t)(2u * LSM_FIFO_WORD_BYTES) : 0u;
    /* Slower than the gyro, the LIS3MDL has a new reading on some samples only (ZYXDA); the
     * FIFO path delivers no magnetometer readings at all. */
    dev->mag_rate_hz = dev->mag_addr != 0u && !cfg->fifo && LIS3MDL_ODR_HZ < dev->config.odr_hz
                           ? LIS3MDL_ODR_HZ
                           : 0.0f;
    return QIMU_SENSOR_OK;
}

/* GDA is cleared when the gyro output registers are read, not by reading STATUS_REG. */
static int lsm_data_ready(qimu_sensor *dev)
{
    return qimu_sensor_status_ready_(dev, LSM_STATUS_REG, LSM_STATUS_GDA);
}

static int lsm_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    uint8_t b[LSM_DATA_BYTES], m[7] = {0};
    unsigned k;
    int rc = qimu_sensor_rd_(dev, LSM_OUT_TEMP_L, b, sizeof b);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (dev->mag_addr != 0u) {
        /* STATUS_REG and the outputs in one read; the data count only when ZYXDA is set. */
        rc = mag_rd(dev, LIS3MDL_STATUS_REG, m, sizeof m);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    /* OUT_TEMP_L .. OUTZ_H_A: temperature, gyro X Y Z, accel X Y Z, little-endian. */
    for (k = 0; k < 3; k++) {
        out->gyro_rad_s[k] = (float)qimu_sensor_le16_(&b[2 + 2 * k]) * dev->gyro_rad_s_per_lsb;
        out->accel_m_s2[k] = (float)qimu_sensor_le16_(&b[8 + 2 * k]) * dev->accel_m_s2_per_lsb;
        out->mag_ut[k] = 0.0f;
    }
    out->has_mag = dev->mag_addr != 0u && (m[0] & LIS3MDL_ZYXDA) != 0u;
    if (out->has_mag) {
        for (k = 0; k < 3; k++) {
            out->mag_ut[k] = (float)qimu_sensor_le16_(&m[1 + 2 * k]) * dev->mag_ut_per_lsb;
        }
    }
    out->temp_c = (float)qimu_sensor_le16_(&b[0]) * dev->temp_c_per_lsb + dev->temp_offset_c;
    return QIMU_SENSOR_OK;
}

/* Bypass mode empties the FIFO; then FIFO mode again. */
static int lsm_fifo_reset(qimu_sensor *dev)
{
    static const uint8_t regs[][2] = {{LSM_FIFO_CTRL4, 0x00u},
                                      {LSM_FIFO_CTRL4, LSM_FIFO_MODE_FIFO}};
    return qimu_sensor_write_regs_(dev, dev->addr, regs, 2);
}

/* One word per read (7 bytes from FIFO_DATA_OUT_TAG); a gyro word followed by an accel word
 * is one sample (both batched at the same rate). The temperature is not batched: every
 * sample of a call gets the current one. */
static int lsm_fifo_read(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n)
{
    uint8_t st[2], t[2], w[LSM_FIFO_WORD_BYTES], gyro[6];
    size_t words, got = 0;
    int have_gyro = 0, rc = qimu_sensor_rd_(dev, LSM_FIFO_STATUS1, st, 2);
    unsigned k;

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if ((st[1] & (LSM_FIFO_OVR_IA | LSM_FIFO_FULL_IA)) != 0u) {
        rc = lsm_fifo_reset(dev);
        return rc != QIMU_SENSOR_OK ? rc : QIMU_SENSOR_ERR_OVERFLOW;
    }
    words = ((size_t)(st[1] & 3u) << 8) | st[0];
    if (words < 2u) {
        return QIMU_SENSOR_ERR_NO_DATA;
    }
    rc = qimu_sensor_rd_(dev, LSM_OUT_TEMP_L, t, 2);
    while (rc == QIMU_SENSOR_OK && words-- > 0u && got < max) {
        rc = qimu_sensor_rd_(dev, LSM_FIFO_DATA_OUT_TAG, w, sizeof w);
        if (rc != QIMU_SENSOR_OK) {
            break;
        }
        if ((w[0] >> 3) == LSM_FIFO_TAG_GYRO) {
            for (k = 0; k < 6; k++) {
                gyro[k] = w[1 + k];
            }
            have_gyro = 1;
        } else if ((w[0] >> 3) == LSM_FIFO_TAG_ACCEL && have_gyro) {
            qimu_sensor_sample *s = &out[got++];
            for (k = 0; k < 3; k++) {
                s->gyro_rad_s[k] = (float)qimu_sensor_le16_(&gyro[2 * k]) * dev->gyro_rad_s_per_lsb;
                s->accel_m_s2[k] = (float)qimu_sensor_le16_(&w[1 + 2 * k]) * dev->accel_m_s2_per_lsb;
                s->mag_ut[k] = 0.0f;
            }
            s->has_mag = 0;
            s->temp_c = (float)qimu_sensor_le16_(t) * dev->temp_c_per_lsb + dev->temp_offset_c;
            have_gyro = 0;
        }
    }
    *n = got;
    if (got > 0) {
        return QIMU_SENSOR_OK;
    }
    return rc != QIMU_SENSOR_OK ? rc : QIMU_SENSOR_ERR_NO_DATA;
}

static int lsm_st_phase(qimu_sensor *dev, uint8_t ctrl5, float gyro_dps[3], float accel_g[3])
{
    int rc = qimu_sensor_wr_(dev, LSM_CTRL5_C, ctrl5);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    qimu_sensor_delay_(dev, LSM_ST_WAIT_US);
    rc = qimu_sensor_average_(dev, 1, gyro_dps, accel_g); /* dropped */
    return rc != QIMU_SENSOR_OK ? rc : qimu_sensor_average_(dev, LSM_ST_SAMPLES, gyro_dps, accel_g);
}

static int mag_average(qimu_sensor *dev, float gauss[3])
{
    float sum[3] = {0.0f, 0.0f, 0.0f};
    unsigned got = 0, polls = 0, k;
    while (got < LSM_ST_SAMPLES + 1u) {
        uint8_t m[7];
        int rc = mag_rd(dev, LIS3MDL_STATUS_REG, m, 1);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        if ((m[0] & LIS3MDL_ZYXDA) == 0u) {
            if (++polls > 400u) {
                return QIMU_BUS_ERR_TIMEOUT;
            }
            qimu_sensor_delay_(dev, 3125u); /* a quarter of the 80 Hz period */
            continue;
        }
        rc = mag_rd(dev, LIS3MDL_OUT_X_L, &m[1], 6);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        if (got++ == 0u) {
            continue; /* the first sample after a change is dropped */
        }
        for (k = 0; k < 3; k++) {
            sum[k] += (float)qimu_sensor_le16_(&m[1 + 2 * k]) / LIS3MDL_LSB_PER_GAUSS_12;
        }
    }
    for (k = 0; k < 3; k++) {
        gauss[k] = sum[k] / (float)LSM_ST_SAMPLES;
    }
    return QIMU_SENSOR_OK;
}

/* Limits (DSOX table 2, STSO): accel |change| 50 ... 1700 mg at +-4 g, 52 Hz; gyro 150 ... 700
 * deg/s at +-2000 deg/s, 208 Hz. LIS3MDL (DS3M table 3) at +-12 gauss: X and Y 1 ... 3 gauss,
 * Z 0.1 ... 1 gauss. No factory values: the factory and ratio fields stay 0. */
static int lsm_self_test(qimu_sensor *dev, qimu_sensor_selftest *r)
{
    qimu_sensor_config st = {52.0f, 2000.0f, 4.0f, 0, 0};
    float g_off[3], a_off[3], g_on[3], a_on[3], unused[3];
    unsigned k;
    int rc = lsm_configure(dev, &st);

    if (rc == QIMU_SENSOR_OK) {
        rc = lsm_st_phase(dev, 0x00u, unused, a_off);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = lsm_st_phase(dev, 0x01u, unused, a_on);
    }
    if (rc == QIMU_SENSOR_OK) {
        st.odr_hz = 208.0f;
        rc = lsm_configure(dev, &st);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = lsm_st_phase(dev, 0x00u, g_off, unused);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = lsm_st_phase(dev, 0x04u, g_on, unused);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_wr_(dev, LSM_CTRL5_C, 0x00u);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    r->gyro_pass = 1;
    r->accel_pass = 1;
    for (k = 0; k < 3; k++) {
        float gs = g_on[k] - g_off[k], as = a_on[k] - a_off[k];
        r->gyro_response_dps[k] = gs < 0.0f ? -gs : gs;
        r->accel_response_g[k] = as < 0.0f ? -as : as;
        r->gyro_factory_dps[k] = r->accel_factory_g[k] = 0.0f;
        r->gyro_ratio[k] = r->accel_ratio[k] = 0.0f;
        if (!(r->gyro_response_dps[k] >= 150.0f && r->gyro_response_dps[k] <= 700.0f)) {
            r->gyro_pass = 0;
        }
        if (!(r->accel_response_g[k] >= 0.05f && r->accel_response_g[k] <= 1.7f)) {
            r->accel_pass = 0;
        }
    }
    if (dev->mag_addr != 0u) {
        float off[3], on[3];
        rc = mag_configure(dev, 1);
        if (rc == QIMU_SENSOR_OK) {
            qimu_sensor_delay_(dev, LIS3MDL_ST_WAIT_US);
            rc = mag_average(dev, off);
        }
        if (rc == QIMU_SENSOR_OK) {
            rc = mag_wr(dev, LIS3MDL_CTRL_REG1, 0x7Du); /* ST */
        }
        if (rc == QIMU_SENSOR_OK) {
            qimu_sensor_delay_(dev, LIS3MDL_ST_WAIT_US);
            rc = mag_average(dev, on);
        }
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        r->mag_tested = 1;
        r->mag_pass = 1;
        for (k = 0; k < 3; k++) {
            float d = on[k] - off[k];
            d = d < 0.0f ? -d : d;
            r->mag_response_ut[k] = d * 100.0f;
            if (k < 2 ? !(d >= 1.0f && d <= 3.0f) : !(d >= 0.1f && d <= 1.0f)) {
                r->mag_pass = 0;
            }
        }
    }
    return r->gyro_pass && r->accel_pass && r->mag_pass ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_SELFTEST;
}

const qimu_sensor_driver qimu_sensor_lsm6dsox = {
    "lsm6dsox", "ST LSM6DSOX", QIMU_PART_LSM6DSOX, LSM_WHO_AM_I, LSM_WHO_AM_I_VALUE, {0x6A, 0x6B},
    1,          lsm_configure, lsm_data_ready,     lsm_read,     lsm_fifo_read,      lsm_self_test,
    0,
    NULL,
};

const qimu_sensor_driver qimu_sensor_lsm6dsox_lis3mdl = {
    "lsm6dsox+lis3mdl",
    "ST LSM6DSOX with a LIS3MDL magnetometer",
    QIMU_PART_LSM6DSOX,
    LSM_WHO_AM_I,
    LSM_WHO_AM_I_VALUE,
    {0x6A, 0x6B},
    1,
    lsm_configure,
    lsm_data_ready,
    lsm_read,
    lsm_fifo_read,
    lsm_self_test,
    0x1C,
    NULL,
};
