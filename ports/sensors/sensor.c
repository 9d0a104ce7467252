/* SPDX-License-Identifier: MIT */
/* The generic part of the sensor drivers: the driver table, argument checks, helpers. */
#include "sensor.h"

#include "sensor_internal.h"

const qimu_sensor_driver *const qimu_sensor_drivers[] = {
    &qimu_sensor_mpu6050,
    &qimu_sensor_mpu6500,
    &qimu_sensor_icm42688,
    &qimu_sensor_lsm6dsox,
    &qimu_sensor_lsm6dsox_lis3mdl, /* never detected: the LSM6DSOX alone matches first */
    &qimu_sensor_mpu9250,
    /* Last: its identity is at register 0x00, which holds other data on the parts above. */
    &qimu_sensor_icm20948,
    NULL,
};

static int name_eq(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        a++;
        b++;
    }
    return *a == *b;
}

const qimu_sensor_driver *qimu_sensor_driver_find(const char *name)
{
    size_t i;

    if (name == NULL) {
        return NULL;
    }
    if (name_eq(name, "icm42688p")) {
        name = "icm42688";
    }
    for (i = 0; qimu_sensor_drivers[i] != NULL; i++) {
        if (name_eq(name, qimu_sensor_drivers[i]->name)) {
            return qimu_sensor_drivers[i];
        }
    }
    return NULL;
}

void qimu_sensor_config_default(qimu_sensor_config *cfg)
{
    cfg->odr_hz = 100.0f;
    cfg->gyro_range_dps = 2000.0f;
    cfg->accel_range_g = 16.0f;
    cfg->drdy_int = 1;
    cfg->fifo = 0;
}

int qimu_sensor_init(qimu_sensor *dev, const qimu_bus *bus, uint8_t addr,
                     const qimu_sensor_driver *drv)
{
    if (dev == NULL || bus == NULL || bus->read_regs == NULL || bus->write_reg == NULL ||
        bus->delay_us == NULL || addr > 0x7Fu) {
        return QIMU_SENSOR_ERR_ARG;
    }
    dev->bus = *bus;
    dev->addr = addr;
    dev->drv = drv;
    dev->probed = 0;
    dev->configured = 0;
    qimu_sensor_config_default(&dev->config);
    dev->gyro_rad_s_per_lsb = 0.0f;
    dev->accel_m_s2_per_lsb = 0.0f;
    dev->temp_c_per_lsb = 0.0f;
    dev->temp_offset_c = 0.0f;
    dev->fifo_packet_bytes = 0;
    dev->mag_addr = drv != NULL ? drv->mag_addr : 0u;
    dev->mag_ut_per_lsb = 0.0f;
    dev->mag_adjust[0] = dev->mag_adjust[1] = dev->mag_adjust[2] = 1.0f;
    dev->mag_overflows = 0;
    dev->mag_read_errors = 0;
    dev->mag_rate_hz = 0.0f;
    return QIMU_SENSOR_OK;
}

int qimu_sensor_probe(qimu_sensor *dev)
{
    size_t i;
    int rc;
    uint8_t id;

    if (dev == NULL) {
        return QIMU_SENSOR_ERR_ARG;
    }
    dev->probed = 0;
    dev->configured = 0;
    if (dev->drv != NULL) {
        rc = dev->drv->prepare != NULL ? dev->drv->prepare(dev) : QIMU_SENSOR_OK;
        if (rc == QIMU_SENSOR_OK) {
            rc = qimu_sensor_rd_(dev, dev->drv->whoami_reg, &id, 1);
        }
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        if (id != dev->drv->whoami) {
            return QIMU_SENSOR_ERR_ID;
        }
        dev->probed = 1;
        return QIMU_SENSOR_OK;
    }
    /* Each driver's identity register is read in turn (most keep WHO_AM_I at 0x75). */
    for (i = 0; qimu_sensor_drivers[i] != NULL; i++) {
        const qimu_sensor_driver *d = qimu_sensor_drivers[i];
        /* Only the last driver has a prepare step (a register write): a part that any driver
         * before it identifies never gets that write. */
        rc = d->prepare != NULL ? d->prepare(dev) : QIMU_SENSOR_OK;
        if (rc == QIMU_SENSOR_OK) {
            rc = qimu_sensor_rd_(dev, d->whoami_reg, &id, 1);
        }
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        if (id == d->whoami) {
            dev->drv = d;
            dev->mag_addr = d->mag_addr;
            dev->probed = 1;
            return QIMU_SENSOR_OK;
        }
    }
    return QIMU_SENSOR_ERR_ID;
}

int qimu_sensor_configure(qimu_sensor *dev, const qimu_sensor_config *cfg)
{
    int rc;

    if (dev == NULL || cfg == NULL || !dev->probed || dev->drv == NULL) {
        return QIMU_SENSOR_ERR_ARG;
    }
    if (cfg->fifo && !dev->drv->has_fifo) {
        return QIMU_SENSOR_ERR_UNSUPPORTED;
    }
    dev->configured = 0;
    dev->mag_rate_hz = 0.0f; /* a driver with a slower magnetometer sets it */
    rc = dev->drv->configure(dev, cfg);
    if (rc == QIMU_SENSOR_OK) {
        dev->configured = 1;
    }
    return rc;
}

int qimu_sensor_data_ready(qimu_sensor *dev)
{
    if (dev == NULL || !dev->configured) {
        return QIMU_SENSOR_ERR_ARG;
    }
    return dev->drv->data_ready(dev);
}

int qimu_sensor_read(qimu_sensor *dev, qimu_sensor_sample *out)
{
    if (dev == NULL || out == NULL || !dev->configured) {
        return QIMU_SENSOR_ERR_ARG;
    }
    return dev->drv->read(dev, out);
}

int qimu_sensor_fifo_read(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n)
{
    if (n != NULL) {
        *n = 0;
    }
    if (dev == NULL || out == NULL || n == NULL || max == 0 || !dev->configured) {
        return QIMU_SENSOR_ERR_ARG;
    }
    if (dev->drv->fifo_read == NULL || !dev->config.fifo) {
        return QIMU_SENSOR_ERR_UNSUPPORTED;
    }
    return dev->drv->fifo_read(dev, out, max, n);
}

int qimu_sensor_self_test(qimu_sensor *dev, qimu_sensor_selftest *result)
{
    qimu_sensor_selftest local;
    qimu_sensor_config restore;
    int rc, rc2;

    if (dev == NULL || !dev->probed || dev->drv == NULL) {
        return QIMU_SENSOR_ERR_ARG;
    }
    if (dev->configured) {
        restore = dev->config;
    } else {
        qimu_sensor_config_default(&restore);
    }
    if (result == NULL) {
        result = &local;
    }
    result->mag_tested = 0;
    result->mag_pass = 1;
    rc = dev->drv->self_test(dev, result);
    dev->configured = 0;
    rc2 = dev->drv->configure(dev, &restore);
    if (rc2 == QIMU_SENSOR_OK) {
        dev->configured = 1;
    }
    /* A bus error of either step matters more than the verdict. */
    if (rc != QIMU_SENSOR_OK && rc != QIMU_SENSOR_ERR_SELFTEST) {
        return rc;
    }
    return rc2 != QIMU_SENSOR_OK ? rc2 : rc;
}

const char *qimu_sensor_strerror(int rc)
{
    switch (rc) {
    case QIMU_SENSOR_OK:
        return "ok";
    case QIMU_BUS_ERR_IO:
        return "bus: I/O error";
    case QIMU_BUS_ERR_NACK:
        return "bus: no ACK from the device";
    case QIMU_BUS_ERR_TIMEOUT:
        return "bus: timeout";
    case QIMU_BUS_ERR_SHORT:
        return "bus: short transfer";
    case QIMU_SENSOR_ERR_ID:
        return "sensor: WHO_AM_I does not match";
    case QIMU_SENSOR_ERR_CONFIG:
        return "sensor: rate or full scale not supported";
    case QIMU_SENSOR_ERR_NO_DATA:
        return "sensor: no new sample";
    case QIMU_SENSOR_ERR_SELFTEST:
        return "sensor: self-test out of limits";
    case QIMU_SENSOR_ERR_OVERFLOW:
        return "sensor: FIFO overflow";
    case QIMU_SENSOR_ERR_UNSUPPORTED:
        return "sensor: not supported by the part";
    case QIMU_SENSOR_ERR_ARG:
        return "sensor: bad argument or not probed/configured";
    default:
        return "sensor: unknown status";
    }
}

/* ------------------------------------------------------------------------------------------ */

int qimu_sensor_rd_(const qimu_sensor *dev, uint8_t reg, uint8_t *buf, size_t len)
{
    return dev->bus.read_regs(dev->bus.ctx, dev->addr, reg, buf, len);
}

int qimu_sensor_status_ready_(const qimu_sensor *dev, uint8_t reg, uint8_t mask)
{
    uint8_t st;
    int rc = qimu_sensor_rd_(dev, reg, &st, 1);
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    return (st & mask) != 0u ? QIMU_SENSOR_OK : QIMU_SENSOR_ERR_NO_DATA;
}

int qimu_sensor_wr_(const qimu_sensor *dev, uint8_t reg, uint8_t value)
{
    return dev->bus.write_reg(dev->bus.ctx, dev->addr, reg, value);
}

void qimu_sensor_delay_(const qimu_sensor *dev, uint32_t us)
{
    dev->bus.delay_us(dev->bus.ctx, us);
}

int16_t qimu_sensor_be16_(const uint8_t *p)
{
    /* Two's complement from the unsigned value without implementation-defined conversion. */
    int32_t v = ((int32_t)p[0] << 8) | (int32_t)p[1];
    if (v >= 32768) {
        v -= 65536;
    }
    return (int16_t)v;
}

int16_t qimu_sensor_le16_(const uint8_t *p)
{
    const uint8_t be[2] = {p[1], p[0]};
    return qimu_sensor_be16_(be);
}

float qimu_sensor_powi_(float base, unsigned n)
{
    float r = 1.0f;
    while (n-- > 0u) {
        r *= base;
    }
    return r;
}

int qimu_sensor_pick_rate_(const float *table, size_t n, float hz)
{
    size_t i;
    int best = -1;
    float best_err = 0.0f;

    if (!(hz > 0.0f)) {
        return -1;
    }
    for (i = 0; i < n; i++) {
        float err = table[i] > hz ? table[i] - hz : hz - table[i];
        if (best < 0 || err < best_err) {
            best = (int)i;
            best_err = err;
        }
    }
    if (best < 0 || best_err > 0.05f * hz) {
        return -1;
    }
    return best;
}

int qimu_sensor_average_(qimu_sensor *dev, unsigned n, float gyro_dps[3], float accel_g[3])
{
    unsigned got = 0, waited = 0, k;
    float g[3] = {0.0f, 0.0f, 0.0f}, a[3] = {0.0f, 0.0f, 0.0f};
    /* Poll four times per sample period. */
    uint32_t poll_us = (uint32_t)(250000.0f / dev->config.odr_hz) + 1u;

    while (got < n) {
        qimu_sensor_sample s;
        int rc = dev->drv->data_ready(dev);
        if (rc == QIMU_SENSOR_ERR_NO_DATA) {
            if (++waited > 400u) {
                return QIMU_BUS_ERR_TIMEOUT;
            }
            qimu_sensor_delay_(dev, poll_us);
            continue;
        }
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        rc = dev->drv->read(dev, &s);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
        waited = 0;
        for (k = 0; k < 3; k++) {
            g[k] += s.gyro_rad_s[k];
            a[k] += s.accel_m_s2[k];
        }
        got++;
    }
    for (k = 0; k < 3; k++) {
        gyro_dps[k] = g[k] / ((float)n * QIMU_DEG_TO_RAD);
        accel_g[k] = a[k] / ((float)n * QIMU_STANDARD_GRAVITY_M_S2);
    }
    return QIMU_SENSOR_OK;
}

int qimu_sensor_nonzero_(float x)
{
    return x > 0.0f || x < 0.0f;
}

void qimu_sensor_st_ratio_(qimu_sensor_selftest *r, const float g_off[3], const float g_on[3],
                           const float a_off[3], const float a_on[3], float accel_min_g,
                           float accel_max_g)
{
    unsigned k;

    r->gyro_pass = 1;
    r->accel_pass = 1;
    for (k = 0; k < 3; k++) {
        float gs = g_on[k] - g_off[k], as = a_on[k] - a_off[k];
        float gf = r->gyro_factory_dps[k], af = r->accel_factory_g[k];
        gs = gs < 0.0f ? -gs : gs;
        as = as < 0.0f ? -as : as;
        r->gyro_response_dps[k] = gs;
        r->accel_response_g[k] = as;
        r->gyro_ratio[k] = qimu_sensor_nonzero_(gf) ? gs / gf : 0.0f;
        r->accel_ratio[k] = qimu_sensor_nonzero_(af) ? as / af : 0.0f;
        if (qimu_sensor_nonzero_(gf) ? !(r->gyro_ratio[k] > 0.5f) : !(gs >= 60.0f)) {
            r->gyro_pass = 0;
        }
        if (g_off[k] > 20.0f || g_off[k] < -20.0f) {
            r->gyro_pass = 0;
        }
        if (qimu_sensor_nonzero_(af) ? !(r->accel_ratio[k] > 0.5f && r->accel_ratio[k] < 1.5f)
                                     : !(as >= accel_min_g && as <= accel_max_g)) {
            r->accel_pass = 0;
        }
    }
}

int qimu_sensor_fs_index_(const float *table, int n, float value)
{
    int i;
    for (i = 0; i < n; i++) {
        float d = table[i] - value;
        if (d < 1e-3f && d > -1e-3f) {
            return i;
        }
    }
    return -1;
}

int qimu_sensor_write_regs_(const qimu_sensor *dev, uint8_t addr, const uint8_t (*regs)[2],
                            size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        int rc = dev->bus.write_reg(dev->bus.ctx, addr, regs[i][0], regs[i][1]);
        if (rc != QIMU_SENSOR_OK) {
            return rc;
        }
    }
    return QIMU_SENSOR_OK;
}
