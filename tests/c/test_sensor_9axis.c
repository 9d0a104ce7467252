/* SPDX-License-Identifier: MIT */
/* The 9-axis drivers (MPU-9250 + AK8963, ICM-20948 + AK09916) against the register models of
 * tests/emu, in-process: identity, the registers the set-up leaves, the magnetometer through
 * the part's I2C master with the right axes and the AK8963's sensitivity adjustment, data-ready
 * and overflow of the magnetometer, bus errors, a trace through both parts. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "akm_regs.h"
#include "emu_bus.h"
#include "emu_imu.h"
#include "emu_trace.h"
#include "icm20948_regs.h"
#include "mpu6xxx_regs.h"
#include "sensor.h"

/* A magnetometer value: 0.5 LSB of the part's rounding (0.15 uT times the adjustment) and the
 * float conversion (a few float epsilons of the value). */
#define MAG9_TOL_LSB   0.5
#define MAG9_FLOAT_REL (4.0 * 1.1920929e-7)
#define MAG9_G         9.80665

/* A source: a field that turns about every axis over the samples, with a new field on every
 * sample (or only every mag_every-th), gyro and accel at rest. */
typedef struct {
    double field_ut[3]; /* when fixed, this field; else a rotating 50 uT */
    int fixed;
    int mag_every;
    long k;
} mag9_src;

static int mag9_next(void *ctx, emu_sample *out)
{
    mag9_src *s = ctx;
    double a = 0.037 * (double)s->k, b = 0.011 * (double)s->k;
    memset(out, 0, sizeof *out);
    out->gyro_rad_s[0] = 0.01;
    out->gyro_rad_s[1] = -0.02;
    out->gyro_rad_s[2] = 0.03;
    out->accel_m_s2[2] = MAG9_G;
    out->row = -1;
    out->has_mag = s->mag_every <= 1 || s->k % s->mag_every == 0;
    if (s->fixed) {
        memcpy(out->mag_ut, s->field_ut, sizeof out->mag_ut);
    } else {
        out->mag_ut[0] = 50.0 * cos(a) * cos(b);
        out->mag_ut[1] = 50.0 * sin(a) * cos(b);
        out->mag_ut[2] = -50.0 * sin(b);
    }
    s->k++;
    return 1;
}

typedef struct {
    emu_imu m;
    emu_bus b;
    qimu_bus q;
    qimu_sensor dev;
    mag9_src src;
} mag9_rig;

static void mag9_init(mag9_rig *r, emu_part part, const char *drv)
{
    memset(r, 0, sizeof *r);
    emu_imu_init(&r->m, part, EMU_TIME_LOCKSTEP, mag9_next, &r->src);
    emu_bus_init(&r->b, &r->m, 0x68);
    emu_bus_as_qimu(&r->b, &r->q);
    cr_assert_eq(
        qimu_sensor_init(&r->dev, &r->q, 0x68, drv != NULL ? qimu_sensor_driver_find(drv) : NULL),
        QIMU_SENSOR_OK);
}

/* Probe and configure; the sample the part made while its magnetometer was still being set
 * up (lockstep: the first) is read and dropped, unless a trace row is waiting for it. */
static int mag9_up_keep(mag9_rig *r, float odr, int fifo)
{
    qimu_sensor_config c;
    qimu_sensor_config_default(&c);
    c.odr_hz = odr;
    c.fifo = fifo;
    cr_assert_eq(qimu_sensor_probe(&r->dev), QIMU_SENSOR_OK);
    return qimu_sensor_configure(&r->dev, &c);
}

static int mag9_up(mag9_rig *r, float odr, int fifo)
{
    qimu_sensor_sample s;
    int rc = mag9_up_keep(r, odr, fifo);
    if (rc == QIMU_SENSOR_OK && !fifo) {
        cr_assert_eq(qimu_sensor_read(&r->dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 0, "the first sample came before the magnetometer ran");
    }
    return rc;
}

/* Reads n samples and checks every magnetometer value against the source's field. */
static unsigned mag9_check(mag9_rig *r, int n, double *worst_lsb)
{
    unsigned got = 0;
    int i, k;
    for (i = 0; i < n; i++) {
        qimu_sensor_sample s;
        cr_assert_eq(qimu_sensor_data_ready(&r->dev), QIMU_SENSOR_OK, "sample %d", i);
        cr_assert_eq(qimu_sensor_read(&r->dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, r->m.cur.has_mag, "sample %d: has_mag", i);
        if (!s.has_mag) {
            continue;
        }
        got++;
        for (k = 0; k < 3; k++) {
            /* The sensor axis k is on a magnetometer axis whose adjustment is one of the
             * three: take the largest for the bound. */
            double lsb = 0.15 * fmax(fmax(emu_ak_adjust(&r->m.ak, 0), emu_ak_adjust(&r->m.ak, 1)),
                                     emu_ak_adjust(&r->m.ak, 2));
            double want = r->m.cur.mag_ut[k], e = fabs(s.mag_ut[k] - want);
            cr_assert_leq(e, MAG9_TOL_LSB * lsb + fabs(want) * MAG9_FLOAT_REL,
                          "sample %d axis %d: %f uT, want %f", i, k, (double)s.mag_ut[k], want);
            *worst_lsb = fmax(*worst_lsb, e / lsb);
        }
    }
    return got;
}

static const struct {
    emu_part part;
    const char *name;
} mag9_parts[] = {{EMU_PART_MPU9250, "mpu9250"}, {EMU_PART_ICM20948, "icm20948"}};

/* ------------------------------------------------------------------------------------------ */

Test(sensor_9axis, named_and_detected)
{
    size_t i;
    for (i = 0; i < 2; i++) {
        mag9_rig r;
        mag9_init(&r, mag9_parts[i].part, NULL);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
        cr_assert_str_eq(r.dev.drv->name, mag9_parts[i].name);
        cr_assert_eq(r.dev.mag_addr, AKM_I2C_ADDR);
        mag9_init(&r, mag9_parts[i].part, mag9_parts[i].name);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
    }
    /* And an MPU-6500 is not taken for an MPU-9250 (or the other way). */
    {
        mag9_rig r;
        mag9_init(&r, EMU_PART_MPU6500, "mpu9250");
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_ERR_ID);
        mag9_init(&r, EMU_PART_MPU9250, "mpu6500");
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_ERR_ID);
    }
}

Test(sensor_9axis, mpu9250_setup_registers)
{
    mag9_rig r;
    int k;
    mag9_init(&r, EMU_PART_MPU9250, "mpu9250");
    cr_assert_eq(mag9_up(&r, 200.0f, 0), QIMU_SENSOR_OK);
    /* Pass-through closed again, the master on, slave 0 reading ST1 .. ST2 of 0x0C. */
    cr_assert_eq(r.m.regs[0][MPU_INT_PIN_CFG] & MPU_INT_BYPASS_EN, 0);
    cr_assert_eq(r.m.regs[0][MPU_USER_CTRL], MPU_USER_I2C_MST_EN);
    cr_assert_eq(r.m.regs[0][MPU_I2C_SLV0_ADDR], 0x80 | 0x0C);
    cr_assert_eq(r.m.regs[0][MPU_I2C_SLV0_REG], AK8963_ST1);
    cr_assert_eq(r.m.regs[0][MPU_I2C_SLV0_CTRL], 0x80 | 8);
    cr_assert_eq(r.m.regs[0][MPU_I2C_MST_CTRL], 0x40 | 13);
    /* The AK8963: 16-bit, continuous mode 2 (100 Hz), reached only through power-down. */
    cr_assert_eq(r.m.ak.regs[AK8963_CNTL1], 0x16);
    cr_assert_eq(r.m.ak.mode_violations, 0);
    cr_assert_eq(r.m.ak.resets, 1, "soft reset");
    /* ASA 176, 177, 165: (ASA - 128) * 0.5 / 128 + 1 = 1.1875, 1.19140625, 1.14453125. */
    cr_assert_float_eq(r.dev.mag_adjust[0], 1.1875f, 1e-7f);
    cr_assert_float_eq(r.dev.mag_adjust[1], 1.19140625f, 1e-7f);
    cr_assert_float_eq(r.dev.mag_adjust[2], 1.14453125f, 1e-7f);
    for (k = 0; k < 3; k++) {
        cr_assert_float_eq(r.dev.mag_adjust[k], emu_ak_adjust(&r.m.ak, k), 1e-7);
    }
    cr_assert_float_eq(r.dev.mag_ut_per_lsb, 0.15f, 1e-9f);
    cr_assert_float_eq(r.dev.mag_rate_hz, 100.0f, 1e-6f, "100 Hz below the 200 Hz samples");
    cr_assert_float_eq(r.dev.config.odr_hz, 200.0f, 1e-3f);
    /* Closed pass-through: the AK8963 is not on the host bus. */
    {
        uint8_t id;
        cr_assert_eq(r.q.read_regs(r.q.ctx, 0x0C, AK8963_WIA, &id, 1), QIMU_BUS_ERR_NACK);
    }
    /* At 100 Hz every sample can have a new reading: 0, as without a magnetometer. */
    cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
    cr_assert_float_eq(r.dev.mag_rate_hz, 0.0f, 1e-9f);
    /* The FIFO path keeps the master on (FIFO resets included) and has no readings. */
    cr_assert_eq(mag9_up(&r, 1000.0f, 1), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.regs[0][MPU_USER_CTRL], MPU_USER_I2C_MST_EN | MPU_USER_FIFO_EN);
    cr_assert_float_eq(r.dev.mag_rate_hz, 0.0f, 1e-9f);
}

Test(sensor_9axis, icm20948_setup_registers)
{
    mag9_rig r;
    mag9_init(&r, EMU_PART_ICM20948, "icm20948");
    cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.bank, 0, "left in bank 0");
    cr_assert_eq(r.m.regs[0][ICM20_PWR_MGMT_1], ICM20_PWR1_CLKSEL_AUTO);
    cr_assert_eq(r.m.regs[0][ICM20_LP_CONFIG], 0);
    cr_assert_eq(r.m.regs[0][ICM20_INT_ENABLE_1], ICM20_RAW_DATA_RDY);
    cr_assert_eq(r.m.regs[0][ICM20_INT_PIN_CFG], ICM20_INT_ANYRD_2CLEAR);
    cr_assert_eq(r.m.regs[0][ICM20_USER_CTRL], ICM20_USER_I2C_MST_EN);
    /* 1.1 kHz / 11 = 100 Hz; accel 1.125 kHz / 11; DLPF 4 (23.9 Hz), 2000 dps, 16 g. */
    cr_assert_eq(r.m.regs[2][ICM20_B2_GYRO_SMPLRT_DIV], 10);
    cr_assert_eq(r.m.regs[2][ICM20_B2_ACCEL_SMPLRT_DIV_2], 10);
    cr_assert_eq(r.m.regs[2][ICM20_B2_GYRO_CONFIG_1], (4 << 3) | (3 << 1) | 1);
    cr_assert_eq(r.m.regs[2][ICM20_B2_ACCEL_CONFIG], (4 << 3) | (3 << 1) | 1);
    cr_assert_eq(r.m.regs[3][ICM20_B3_I2C_SLV0_ADDR], 0x80 | 0x0C);
    cr_assert_eq(r.m.regs[3][ICM20_B3_I2C_SLV0_REG], AK09916_ST1);
    cr_assert_eq(r.m.regs[3][ICM20_B3_I2C_SLV0_CTRL], 0x80 | 9);
    cr_assert_eq(r.m.ak.regs[AK09916_CNTL2], AK09916_MODE_CONT4);
    cr_assert_eq(r.m.ak.mode_violations, 0);
    cr_assert_float_eq(emu_imu_odr_hz(&r.m), 100.0, 1e-9);
    cr_assert_float_eq(r.dev.config.odr_hz, 100.0f, 1e-4f);
    cr_assert_float_eq(r.dev.mag_adjust[1], 1.0f, 1e-9f, "no fuse ROM");
    cr_assert_float_eq(r.dev.gyro_rad_s_per_lsb, emu_imu_gyro_scale(&r.m),
                       emu_imu_gyro_scale(&r.m) * MAG9_FLOAT_REL);
    cr_assert_float_eq(r.dev.accel_m_s2_per_lsb, emu_imu_accel_scale(&r.m),
                       emu_imu_accel_scale(&r.m) * MAG9_FLOAT_REL);
    /* The gyro's rates are 1100 / n Hz: 200 Hz is 9 % from 183 and 220: refused. */
    cr_assert_eq(mag9_up(&r, 200.0f, 0), QIMU_SENSOR_ERR_CONFIG);
    cr_assert_eq(mag9_up(&r, 220.0f, 0), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.regs[2][ICM20_B2_GYRO_SMPLRT_DIV], 4);
    cr_assert_float_eq(r.dev.mag_rate_hz, 100.0f, 1e-6f);
    cr_assert_eq(mag9_up(&r, 100.0f, 1), QIMU_SENSOR_ERR_UNSUPPORTED, "no FIFO driver");
}

/* The classic sign mistake, from the datasheets' axis figures: a field along one sensor axis
 * lands on the magnetometer axis they show, with their sign, and comes back on that sensor
 * axis. MPU-9250 (PS-MPU-9250A-01 9.1): sensor +x on AK8963 +Y, +y on +X, +z on -Z.
 * ICM-20948 (DS-000189 10.1): +x on AK09916 +X, +y on -Y, +z on -Z. */
Test(sensor_9axis, axes_as_the_datasheet_figures)
{
    static const int ak_axis[2][3] = {{1, 0, 2}, {0, 1, 2}};
    static const int ak_sign[2][3] = {{1, 1, -1}, {1, -1, -1}};
    size_t p;
    int ax, k;
    for (p = 0; p < 2; p++) {
        for (ax = 0; ax < 3; ax++) {
            mag9_rig r;
            qimu_sensor_sample s;
            uint8_t hxl = p == 0 ? AK8963_HXL : AK09916_HXL;
            int16_t raw[3];
            mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
            r.src.fixed = 1;
            r.src.field_ut[ax] = 40.0;
            cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
            cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
            cr_assert(s.has_mag);
            for (k = 0; k < 3; k++) {
                raw[k] = (int16_t)(r.m.ak.regs[hxl + 2 * k] | r.m.ak.regs[hxl + 2 * k + 1] << 8);
            }
            for (k = 0; k < 3; k++) {
                int want = k == ak_axis[p][ax] ? ak_sign[p][ax] : 0;
                cr_assert_eq(raw[k] > 100    ? 1
                             : raw[k] < -100 ? -1
                                             : 0,
                             want, "%s: sensor axis %d -> magnetometer axis %d count %d",
                             mag9_parts[p].name, ax, k, raw[k]);
                cr_assert_float_eq(s.mag_ut[k], k == ax ? 40.0f : 0.0f, 0.1f,
                                   "%s: field on sensor axis %d, out %d", mag9_parts[p].name, ax,
                                   k);
            }
        }
    }
}

/* n samples of part p with a new field on every mag_every-th: the readings checked by
 * mag9_check(); returns how many there were. */
static unsigned mag9_run(size_t p, int mag_every, int n, double *worst)
{
    mag9_rig r;
    mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
    r.src.mag_every = mag_every;
    cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
    return mag9_check(&r, n, worst);
}

/* A rotating field through each part: every reading recovered within half an adjusted LSB;
 * the AK8963's adjustment makes its raw counts 14-19 % smaller than the field / 0.15 uT, so a
 * driver without it would miss by far more. */
Test(sensor_9axis, field_recovered_with_the_sensitivity_adjustment)
{
    size_t p;
    for (p = 0; p < 2; p++) {
        double worst = 0.0;
        unsigned got = mag9_run(p, 1, 600, &worst);
        cr_assert_geq(got, 599, "%s: %u readings", mag9_parts[p].name, got);
        cr_assert_gt(worst, 0.3, "the field crosses rounding boundaries");
        cr_log_info("%s: %u readings, worst %.3f adjusted LSB", mag9_parts[p].name, got, worst);
    }
    /* Other fuse values: the driver reads them, not constants. */
    {
        mag9_rig r;
        double worst = 0.0;
        mag9_init(&r, EMU_PART_MPU9250, "mpu9250");
        r.m.ak.asa[0] = 100;
        r.m.ak.asa[1] = 128;
        r.m.ak.asa[2] = 255;
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
        cr_assert_float_eq(r.dev.mag_adjust[0], 0.890625f, 1e-7f);
        cr_assert_float_eq(r.dev.mag_adjust[2], 1.49609375f, 1e-7f);
        cr_assert_geq(mag9_check(&r, 200, &worst), 199);
    }
}

/* A reading only when the AK had a new one (ST1.DRDY as the master fetched it); the others
 * have has_mag 0. */
Test(sensor_9axis, readings_only_when_the_magnetometer_had_one)
{
    size_t p;
    for (p = 0; p < 2; p++) {
        double worst = 0.0;
        unsigned got = mag9_run(p, 3, 300, &worst);
        cr_assert(got >= 99 && got <= 101, "%s: %u of 300", mag9_parts[p].name, got);
    }
}

/* ST2.HOFL: |X| + |Y| + |Z| >= 4912 uT; the reading is dropped and counted, the next one
 * counts again. */
Test(sensor_9axis, magnetic_overflow_is_dropped_and_counted)
{
    size_t p;
    for (p = 0; p < 2; p++) {
        mag9_rig r;
        qimu_sensor_sample s;
        mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
        r.src.fixed = 1;
        r.src.field_ut[0] = 3000.0;
        r.src.field_ut[1] = -1500.0;
        r.src.field_ut[2] = 500.0; /* 5000 uT */
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 0);
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 0);
        cr_assert_eq(r.dev.mag_overflows, 2);
        cr_assert_geq(r.m.ak.overflows, 2);
        r.src.field_ut[0] = 3000.0 - 1500.0; /* 3500 uT: in range */
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 1);
        cr_assert_float_eq(s.mag_ut[0], 1500.0f, 0.2f);
        cr_assert_eq(r.dev.mag_overflows, 2);
    }
}

/* The MPU-9250's master gets no answer from the AK8963 (I2C_SLV0_NACK): the external sensor
 * data keep the last reading, DRDY included; the driver drops it and counts it, then reads
 * again when the magnetometer answers. */
Test(sensor_9axis, mpu9250_magnetometer_silent_to_the_master)
{
    mag9_rig r;
    qimu_sensor_sample s;
    int i;
    mag9_init(&r, EMU_PART_MPU9250, "mpu9250");
    cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert(s.has_mag);
    r.m.ak.silent = 1;
    for (i = 0; i < 3; i++) {
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 0, "an old copy is no reading");
        cr_assert(r.m.regs[0][MPU_EXT_SENS_DATA_00] & AKM_ST1_DRDY, "the copy says DRDY");
    }
    cr_assert_eq(r.dev.mag_read_errors, 3);
    r.m.ak.silent = 0;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert(s.has_mag);
    cr_assert_eq(r.dev.mag_read_errors, 3);
    cr_assert_eq(r.m.regs[0][MPU_I2C_MST_STATUS], 0, "cleared by the read");
}

/* A magnetometer that is not there, or not an AK, fails the configuration. */
Test(sensor_9axis, missing_or_wrong_magnetometer)
{
    size_t p;
    for (p = 0; p < 2; p++) {
        mag9_rig r;
        mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
        r.m.ak.regs[p == 0 ? AK8963_WIA : AK09916_WIA2] = 0x10;
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_ERR_ID);
        cr_assert_eq(r.dev.configured, 0);
        mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
        r.b.mag_addr = 0; /* nothing answers at 0x0C */
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_BUS_ERR_NACK);
        /* Without a magnetometer address: 6D only, no pass-through, no master. */
        mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
        r.dev.mag_addr = 0;
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
        cr_assert_eq(r.m.ak.master_reads, 0);
        cr_assert_eq(r.m.ak.regs[p == 0 ? AK8963_CNTL1 : AK09916_CNTL2], 0, "power-down");
        {
            qimu_sensor_sample s;
            cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
            cr_assert_eq(s.has_mag, 0);
            cr_assert_float_eq(s.accel_m_s2[2], MAG9_G, 0.01);
        }
    }
}

/* A failed burst returns the bus error and leaves the sample unread: the next read gets it. */
Test(sensor_9axis, failed_read_then_the_same_sample)
{
    size_t p;
    for (p = 0; p < 2; p++) {
        mag9_rig r;
        qimu_sensor_sample s;
        char spec[64];
        uint64_t consumed, index;
        mag9_init(&r, mag9_parts[p].part, mag9_parts[p].name);
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        consumed = r.m.n.consumed;
        index = r.m.sample_index;
        snprintf(spec, sizeof spec, "eio@%llu,timeout@%llu",
                 (unsigned long long)r.b.n.transfers + 1, (unsigned long long)r.b.n.transfers + 2);
        cr_assert_eq(emu_bus_add_faults(&r.b, spec, spec, sizeof spec), 0, "%s", spec);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_BUS_ERR_IO);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_BUS_ERR_TIMEOUT);
        cr_assert_eq(r.m.n.consumed, consumed);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(r.m.n.consumed, consumed + 1);
        cr_assert_eq(r.m.sample_index, index);
        cr_assert(s.has_mag);
    }
}

/* The MPU-9250's accel and gyro self-test is the MPU-6500's; the magnetometer is running again
 * after it. */
Test(sensor_9axis, mpu9250_self_test_restores_the_magnetometer)
{
    mag9_rig r;
    qimu_sensor_selftest res;
    double worst = 0.0;
    mag9_init(&r, EMU_PART_MPU9250, "mpu9250");
    cr_assert_eq(mag9_up(&r, 200.0f, 0), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_OK);
    cr_assert(res.gyro_pass && res.accel_pass && !res.mag_tested);
    cr_assert_eq(r.m.regs[0][MPU_USER_CTRL], MPU_USER_I2C_MST_EN);
    cr_assert_float_eq(r.dev.mag_rate_hz, 100.0f, 1e-6f);
    {
        qimu_sensor_sample s; /* made while the magnetometer was set up again */
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    }
    cr_assert_geq(mag9_check(&r, 50, &worst), 49);
}

/* The committed trace through both parts: accel and gyro within half an LSB, the
 * magnetometer on the rows that have one within half an adjusted LSB. */
Test(sensor_9axis, trace_through_both_parts)
{
    emu_trace t;
    char err[256];
    size_t p;
    cr_assert_eq(emu_trace_load(&t, "tests/data/rotations-rests.csv.gz", err, sizeof err), 0, "%s",
                 err);
    for (p = 0; p < 2; p++) {
        mag9_rig r;
        size_t n, mags = 0;
        memset(&r, 0, sizeof r);
        t.next = 0;
        emu_imu_init(&r.m, mag9_parts[p].part, EMU_TIME_LOCKSTEP, emu_trace_next, &t);
        emu_bus_init(&r.b, &r.m, 0x68);
        emu_bus_as_qimu(&r.b, &r.q);
        cr_assert_eq(qimu_sensor_init(&r.dev, &r.q, 0x68, NULL), QIMU_SENSOR_OK);
        cr_assert_eq(mag9_up_keep(&r, 100.0f, 0), QIMU_SENSOR_OK);
        for (n = 0; n < t.n; n++) {
            qimu_sensor_sample s;
            int k;
            cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "row %zu", n);
            cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
            /* Row 0 came before the magnetometer ran. */
            cr_assert_eq(s.has_mag, n > 0 && t.rows[n].has_mag, "row %zu", n);
            for (k = 0; k < 3; k++) {
                cr_assert_leq(fabs(s.gyro_rad_s[k] - t.rows[n].gyro_rad_s[k]),
                              0.5 * r.dev.gyro_rad_s_per_lsb + 1e-6);
                cr_assert_leq(fabs(s.accel_m_s2[k] - t.rows[n].accel_m_s2[k]),
                              0.5 * r.dev.accel_m_s2_per_lsb + 1e-5);
                if (s.has_mag) {
                    cr_assert_leq(fabs(s.mag_ut[k] - t.rows[n].mag_ut[k]),
                                  0.5 * 0.15 * 1.1915 + 1e-4, "row %zu axis %d", n, k);
                }
            }
            mags += (size_t)s.has_mag;
        }
        cr_assert_gt(mags, t.n / 5);
        cr_log_info("%s: %zu rows, %zu magnetometer readings", mag9_parts[p].name, t.n, mags);
    }
    emu_trace_free(&t);
}

/* A configuration cut short in bank 2 leaves the ICM-20948 there; probe finds it all the same
 * (bank 0 selected before WHO_AM_I), by name and by detection. */
Test(sensor_9axis, icm20948_found_after_a_configuration_cut_short_in_another_bank)
{
    int named;
    for (named = 0; named < 2; named++) {
        mag9_rig r;
        char spec[32];
        mag9_init(&r, EMU_PART_ICM20948, named ? "icm20948" : NULL);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
        /* Transfer 14 from here (after the two of probe) is a bank-2 register write. */
        snprintf(spec, sizeof spec, "eio@%llu", (unsigned long long)r.b.n.transfers + 14);
        cr_assert_eq(emu_bus_add_faults(&r.b, spec, spec, sizeof spec), 0, "%s", spec);
        cr_assert_eq(mag9_up_keep(&r, 100.0f, 0), QIMU_BUS_ERR_IO);
        cr_assert_eq(r.m.bank, 2);
        if (!named) {
            r.dev.drv = NULL;
        }
        cr_assert_eq(mag9_up(&r, 100.0f, 0), QIMU_SENSOR_OK);
        cr_assert_str_eq(r.dev.drv->name, "icm20948");
        cr_assert_eq(r.m.bank, 0);
    }
}

/* The ICM-20948's self-test (the MPU-6500 family's procedure, factory codes in bank 1): passes
 * with the factory response, fails at 0.3 of it, and leaves the configuration and the
 * magnetometer as they were. */
Test(sensor_9axis, icm20948_self_test)
{
    mag9_rig r;
    qimu_sensor_selftest res;
    double worst = 0.0;
    int k;
    mag9_init(&r, EMU_PART_ICM20948, "icm20948");
    cr_assert_eq(mag9_up(&r, 220.0f, 0), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_OK);
    cr_assert(res.gyro_pass && res.accel_pass && !res.mag_tested);
    for (k = 0; k < 3; k++) {
        cr_assert_float_eq(res.gyro_ratio[k], 1.0f, 0.01f, "gyro %d", k);
        cr_assert_float_eq(res.accel_ratio[k], 1.0f, 0.01f, "accel %d", k);
        cr_assert_gt(res.gyro_factory_dps[k], 0.0f);
    }
    cr_assert_eq(r.m.regs[2][ICM20_B2_GYRO_CONFIG_2], 0, "self-test bits off again");
    cr_assert_eq(r.m.regs[2][ICM20_B2_GYRO_SMPLRT_DIV], 4, "220 Hz restored");
    cr_assert_eq(r.m.bank, 0);
    {
        qimu_sensor_sample s; /* made while the magnetometer was set up again */
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    }
    cr_assert_geq(mag9_check(&r, 50, &worst), 49);
    r.m.st_gyro_scale = 0.3;
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_ERR_SELFTEST);
    cr_assert(!res.gyro_pass && res.accel_pass);
    r.m.st_gyro_scale = 1.0;
    r.m.st_accel_scale = 1.6;
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_ERR_SELFTEST);
    cr_assert(res.gyro_pass && !res.accel_pass);
}
