/* SPDX-License-Identifier: MIT */
/* The sensor drivers (ports/sensors) against the register-level models (tests/emu), in-process:
 * probe, identity, configuration, conversion against a double reference, data-ready, FIFO,
 * self-test and bus errors. */
#include <criterion/criterion.h>
#include <errno.h>
#include <math.h>
#include <string.h>

#include "emu_bus.h"
#include "emu_imu.h"
#include "emu_trace.h"
#include "icm42688_regs.h"
#include "lsm6dsox_regs.h"
#include "mpu6xxx_regs.h"
#include "sensor.h"

/* Quantisation is 0.5 LSB; float conversion adds a few float epsilons of the value. */
#define SENSOR_CONV_TOL_LSB 0.5
#define SENSOR_FLOAT_REL    (4.0 * 1.1920929e-7)
#define SENSOR_G            9.80665
#define SENSOR_D2R          0.017453292519943295

/* A source: sample k = base + k * step (per axis), forever. */
typedef struct {
    emu_sample base, step;
    long k;
    int mag; /* 1: every sample has a magnetometer value 20 + 5 i + 0.01 k uT */
} sensor_ramp;

static int sensor_ramp_next(void *ctx, emu_sample *out)
{
    sensor_ramp *r = ctx;
    int i;
    for (i = 0; i < 3; i++) {
        out->gyro_rad_s[i] = r->base.gyro_rad_s[i] + (double)r->k * r->step.gyro_rad_s[i];
        out->accel_m_s2[i] = r->base.accel_m_s2[i] + (double)r->k * r->step.accel_m_s2[i];
    }
    out->row = -1;
    out->has_mag = r->mag;
    for (i = 0; i < 3; i++) {
        out->mag_ut[i] = r->mag ? 20.0 + 5.0 * i + 0.01 * (double)r->k : 0.0;
    }
    r->k++;
    return 1;
}

typedef struct {
    emu_imu m;
    emu_bus b;
    qimu_bus q;
    qimu_sensor dev;
    sensor_ramp ramp;
} sensor_rig;

/* The parts' addresses with SA0 / AD0 low. */
static uint8_t sensor_addr(emu_part part)
{
    return part == EMU_PART_LSM6DSOX ? 0x6A : 0x68;
}

/* At rest, level: small constant rates, +1 g on z. */
static void sensor_rig_init(sensor_rig *r, emu_part part, emu_time_mode mode, const char *drv)
{
    memset(r, 0, sizeof *r);
    r->ramp.base.gyro_rad_s[0] = 0.01;
    r->ramp.base.gyro_rad_s[1] = -0.02;
    r->ramp.base.gyro_rad_s[2] = 0.005;
    r->ramp.base.accel_m_s2[0] = 0.1;
    r->ramp.base.accel_m_s2[1] = -0.2;
    r->ramp.base.accel_m_s2[2] = SENSOR_G;
    emu_imu_init(&r->m, part, mode, sensor_ramp_next, &r->ramp);
    emu_bus_init(&r->b, &r->m, sensor_addr(part));
    if (drv != NULL && strstr(drv, "+lis3mdl") != NULL) {
        r->b.mag_addr = 0x1C;
        r->ramp.mag = 1;
    }
    emu_bus_as_qimu(&r->b, &r->q);
    cr_assert_eq(qimu_sensor_init(&r->dev, &r->q, sensor_addr(part),
                                  drv != NULL ? qimu_sensor_driver_find(drv) : NULL),
                 QIMU_SENSOR_OK);
}

static void sensor_rig_up(sensor_rig *r, float odr, float gfs, float afs, int fifo)
{
    qimu_sensor_config c;
    qimu_sensor_config_default(&c);
    c.odr_hz = odr;
    c.gyro_range_dps = gfs;
    c.accel_range_g = afs;
    c.fifo = fifo;
    cr_assert_eq(qimu_sensor_probe(&r->dev), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_configure(&r->dev, &c), QIMU_SENSOR_OK);
}

static const struct {
    emu_part part;
    const char *name;
} sensor_parts[] = {
    {EMU_PART_MPU6050, "mpu6050"},
    {EMU_PART_MPU6500, "mpu6500"},
    {EMU_PART_ICM42688P, "icm42688"},
    {EMU_PART_LSM6DSOX, "lsm6dsox"},
};
#define SENSOR_N_PARTS 4
/* The first three: status registers cleared by reading, FIFO tests at 1 kHz. */
#define SENSOR_N_FIFO_PARTS 3

/* ------------------------------------------------------------------------------------------ */

Test(sensor_api, driver_table_and_names)
{
    cr_assert_not_null(qimu_sensor_driver_find("mpu6050"));
    cr_assert_not_null(qimu_sensor_driver_find("mpu6500"));
    cr_assert_eq(qimu_sensor_driver_find("icm42688p"), qimu_sensor_driver_find("icm42688"));
    cr_assert_not_null(qimu_sensor_driver_find("lsm6dsox"));
    cr_assert_eq(qimu_sensor_driver_find("lsm6dsox+lis3mdl")->mag_addr, 0x1C);
    cr_assert_null(qimu_sensor_driver_find("bmi088"));
    cr_assert_null(qimu_sensor_driver_find(NULL));
    cr_assert_not_null(qimu_sensor_driver_find("mpu9250"));
    cr_assert_not_null(qimu_sensor_driver_find("icm20948"));
    cr_assert_eq(qimu_sensor_drivers[7], NULL);
    cr_assert_str_eq(qimu_sensor_strerror(QIMU_BUS_ERR_NACK), "bus: no ACK from the device");
}

Test(sensor_api, calls_before_probe_or_configure_fail)
{
    sensor_rig r;
    qimu_sensor_sample s;
    qimu_sensor_config c;
    size_t n = 7;
    sensor_rig_init(&r, EMU_PART_MPU6050, EMU_TIME_LOCKSTEP, "mpu6050");
    qimu_sensor_config_default(&c);
    cr_assert_eq(qimu_sensor_configure(&r.dev, &c), QIMU_SENSOR_ERR_ARG);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_ERR_ARG);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_ARG);
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, &s, 1, &n), QIMU_SENSOR_ERR_ARG);
    cr_assert_eq(n, 0);
    cr_assert_eq(qimu_sensor_init(&r.dev, NULL, 0x68, NULL), QIMU_SENSOR_ERR_ARG);
    cr_assert_eq(qimu_sensor_init(&r.dev, &r.q, 0x80, NULL), QIMU_SENSOR_ERR_ARG);
}

Test(sensor_probe, every_part_named_and_detected)
{
    int i;
    for (i = 0; i < SENSOR_N_PARTS; i++) {
        sensor_rig r;
        sensor_rig_init(&r, sensor_parts[i].part, EMU_TIME_LOCKSTEP, sensor_parts[i].name);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK, "%s", sensor_parts[i].name);
        sensor_rig_init(&r, sensor_parts[i].part, EMU_TIME_LOCKSTEP, NULL);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
        cr_assert_str_eq(r.dev.drv->name, sensor_parts[i].name);
    }
}

Test(sensor_probe, wrong_who_am_i)
{
    sensor_rig r;
    /* The MPU-6050 driver on an ICM-42688-P, and an unknown identity for detection. */
    sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_LOCKSTEP, "mpu6050");
    cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_ERR_ID);
    cr_assert_eq(r.dev.probed, 0);
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_LOCKSTEP, NULL);
    r.m.regs[0][MPU_WHO_AM_I] = 0x73; /* an MPU-9255 (no driver) */
    cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_ERR_ID);
    cr_assert_null(r.dev.drv);
}

Test(sensor_probe, nothing_at_the_address)
{
    sensor_rig r;
    sensor_rig_init(&r, EMU_PART_MPU6050, EMU_TIME_LOCKSTEP, NULL);
    r.dev.addr = 0x69;
    cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_BUS_ERR_NACK);
    cr_assert_eq(r.b.n.wrong_addr, 1);
}

/* ------------------------------------------------------------------------------------------ */

Test(sensor_configure, mpu6050_registers)
{
    sensor_rig r;
    sensor_rig_init(&r, EMU_PART_MPU6050, EMU_TIME_LOCKSTEP, "mpu6050");
    sensor_rig_up(&r, 100.0f, 500.0f, 4.0f, 0);
    cr_assert_eq(r.m.regs[0][MPU_PWR_MGMT_1], MPU_PWR1_CLKSEL_PLL_X);
    cr_assert_eq(r.m.regs[0][MPU_SMPLRT_DIV], 9); /* 1 kHz / 10 */
    cr_assert_eq(r.m.regs[0][MPU_CONFIG], 3);     /* 42 Hz <= 50 Hz */
    cr_assert_eq(r.m.regs[0][MPU_GYRO_CONFIG], 1 << 3);
    cr_assert_eq(r.m.regs[0][MPU_ACCEL_CONFIG], 1 << 3);
    cr_assert_eq(r.m.regs[0][MPU_INT_ENABLE], MPU_INT_DATA_RDY);
    cr_assert_eq(r.m.regs[0][MPU_INT_PIN_CFG], 0); /* active high push-pull pulse */
    cr_assert_float_eq(r.dev.config.odr_hz, 100.0f, 1e-4f);
    cr_assert_float_eq(emu_imu_odr_hz(&r.m), 100.0, 1e-9);
    cr_assert_float_eq(r.dev.gyro_rad_s_per_lsb, (float)(SENSOR_D2R / 65.5), 1e-9f);
    cr_assert_float_eq(r.dev.accel_m_s2_per_lsb, (float)(SENSOR_G / 8192.0), 1e-9f);
    cr_assert_eq(r.m.n.resets, 1);
}

Test(sensor_configure, mpu6500_accel_filter_and_rate)
{
    sensor_rig r;
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_LOCKSTEP, "mpu6500");
    sensor_rig_up(&r, 333.0f, 2000.0f, 16.0f, 0);
    cr_assert_eq(r.m.regs[0][MPU_SMPLRT_DIV], 2);
    cr_assert_eq(r.m.regs[0][MPU_CONFIG], 2); /* 92 Hz <= 166 Hz */
    cr_assert_eq(r.m.regs[0][MPU6500_ACCEL_CONFIG2], 2);
    cr_assert_float_eq(r.dev.config.odr_hz, 1000.0f / 3.0f, 1e-3f);
}

Test(sensor_configure, icm42688_registers)
{
    sensor_rig r;
    sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_LOCKSTEP, "icm42688");
    sensor_rig_up(&r, 200.0f, 125.0f, 2.0f, 0);
    cr_assert_eq(r.m.regs[0][ICM_GYRO_CONFIG0], (4 << 5) | 7);
    cr_assert_eq(r.m.regs[0][ICM_ACCEL_CONFIG0], (3 << 5) | 7);
    cr_assert_eq(r.m.regs[0][ICM_PWR_MGMT0], 0x0F);
    cr_assert_eq(r.m.regs[0][ICM_INT_SOURCE0], ICM_INT_DATA_RDY);
    cr_assert_eq(r.m.regs[0][ICM_INT_CONFIG1], 0);
    cr_assert_float_eq(emu_imu_odr_hz(&r.m), 200.0, 1e-9);
    cr_assert_float_eq(r.dev.gyro_rad_s_per_lsb, (float)(SENSOR_D2R / 262.0), 1e-9f);
}

Test(sensor_configure, unsupported_values_write_nothing)
{
    static const float bad[][3] = {
        {100.0f, 300.0f, 16.0f}, {100.0f, 2000.0f, 3.0f}, {2000.0f, 2000.0f, 16.0f},
        {0.0f, 2000.0f, 16.0f},  {2.0f, 2000.0f, 16.0f},  {150.0f, 2000.0f, 16.0f},
    };
    size_t i;
    int p;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            sensor_rig r;
            qimu_sensor_config c;
            uint64_t before;
            int want = QIMU_SENSOR_ERR_CONFIG;
            sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_LOCKSTEP, sensor_parts[p].name);
            cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
            qimu_sensor_config_default(&c);
            c.odr_hz = bad[i][0];
            c.gyro_range_dps = bad[i][1];
            c.accel_range_g = bad[i][2];
            /* 2 kHz and 150 Hz are ICM-42688-P rates within 5 %? 2 kHz is; 150 Hz is not. */
            if (sensor_parts[p].part == EMU_PART_ICM42688P && i == 2) {
                want = QIMU_SENSOR_OK;
            }
            /* 150 Hz on the MPU parts: 1 kHz / 7 = 142.9 Hz, within 5 %. */
            if ((sensor_parts[p].part == EMU_PART_MPU6050 ||
                 sensor_parts[p].part == EMU_PART_MPU6500) &&
                i == 5) {
                want = QIMU_SENSOR_OK;
            }
            before = r.b.n.transfers;
            cr_assert_eq(qimu_sensor_configure(&r.dev, &c), want, "%s case %zu",
                         sensor_parts[p].name, i);
            if (want != QIMU_SENSOR_OK) {
                cr_assert_eq(r.b.n.transfers, before, "nothing written");
                cr_assert_eq(r.dev.configured, 0);
            }
        }
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Conversion: each part, each full scale, a ramp over +-1.1 full scale, against the double
 * value the model was given (0.5 LSB + float rounding) and the exact double of the raw count. */

static void sensor_check_conversion(emu_part part, const char *name, float gfs, float afs,
                                    double *worst_lsb)
{
    sensor_rig r;
    double gscale, ascale, gfs_rad = gfs * SENSOR_D2R, afs_ms2 = afs * SENSOR_G;
    int n, i, steps = 997;

    sensor_rig_init(&r, part, EMU_TIME_LOCKSTEP, name);
    for (i = 0; i < 3; i++) {
        r.ramp.base.gyro_rad_s[i] = -1.1 * gfs_rad * (1.0 - 0.01 * i);
        r.ramp.step.gyro_rad_s[i] = 2.2 * gfs_rad / steps;
        r.ramp.base.accel_m_s2[i] = -1.1 * afs_ms2 * (1.0 - 0.013 * i);
        r.ramp.step.accel_m_s2[i] = 2.2 * afs_ms2 / steps;
    }
    sensor_rig_up(&r, 100.0f, gfs, afs, 0);
    gscale = emu_imu_gyro_scale(&r.m);
    ascale = emu_imu_accel_scale(&r.m);
    cr_assert_float_eq(r.dev.gyro_rad_s_per_lsb, gscale, gscale * SENSOR_FLOAT_REL);
    cr_assert_float_eq(r.dev.accel_m_s2_per_lsb, ascale, ascale * SENSOR_FLOAT_REL);
    for (n = 0; n < steps; n++) {
        qimu_sensor_sample s;
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        for (i = 0; i < 3; i++) {
            double tg = r.m.cur.gyro_rad_s[i], ta = r.m.cur.accel_m_s2[i];
            int cg = emu_imu_to_counts(&r.m, tg, gscale), ca = emu_imu_to_counts(&r.m, ta, ascale);
            double lim_g = (part == EMU_PART_ICM42688P ? -32767 : -32768) * gscale;
            double lim_a = (part == EMU_PART_ICM42688P ? -32767 : -32768) * ascale;
            double eg, ea;
            /* Exact: the driver's float of raw * scale. */
            cr_assert_float_eq(s.gyro_rad_s[i], cg * gscale,
                               fabs(cg * gscale) * SENSOR_FLOAT_REL + 1e-12);
            cr_assert_float_eq(s.accel_m_s2[i], ca * ascale,
                               fabs(ca * ascale) * SENSOR_FLOAT_REL + 1e-12);
            /* Against the true value, inside the range; saturated outside. */
            if (tg > lim_g && tg < 32767 * gscale) {
                eg = fabs(s.gyro_rad_s[i] - tg) / gscale;
                cr_assert_leq(eg, SENSOR_CONV_TOL_LSB + 32768 * SENSOR_FLOAT_REL);
                if (eg > *worst_lsb) {
                    *worst_lsb = eg;
                }
            } else {
                cr_assert(cg == 32767 || cg == (int)(lim_g / gscale - (lim_g < 0 ? 0.5 : -0.5)),
                          "saturated gyro count %d", cg);
            }
            if (ta > lim_a && ta < 32767 * ascale) {
                ea = fabs(s.accel_m_s2[i] - ta) / ascale;
                cr_assert_leq(ea, SENSOR_CONV_TOL_LSB + 32768 * SENSOR_FLOAT_REL);
                if (ea > *worst_lsb) {
                    *worst_lsb = ea;
                }
            }
        }
        cr_assert_float_eq(s.temp_c, 25.0f, 0.01f);
    }
}

Test(sensor_convert, every_part_and_full_scale)
{
    static const float gfs[4] = {250.0f, 500.0f, 1000.0f, 2000.0f};
    static const float afs[4] = {2.0f, 4.0f, 8.0f, 16.0f};
    double worst = 0.0;
    int p, i;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        for (i = 0; i < 4; i++) {
            sensor_check_conversion(sensor_parts[p].part, sensor_parts[p].name, gfs[i], afs[i],
                                    &worst);
        }
    }
    sensor_check_conversion(EMU_PART_ICM42688P, "icm42688", 15.625f, 2.0f, &worst);
    cr_log_info("sensor conversion: worst error %.6f LSB", worst);
    cr_assert_gt(worst, 0.4, "the ramp crosses rounding boundaries");
}

Test(sensor_convert, saturation_at_full_scale)
{
    int p;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_LOCKSTEP, sensor_parts[p].name);
        r.ramp.base.gyro_rad_s[0] = 100.0; /* 5730 deg/s */
        r.ramp.base.gyro_rad_s[1] = -100.0;
        r.ramp.base.accel_m_s2[2] = -500.0; /* -51 g */
        sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_float_eq(s.gyro_rad_s[0], 32767 * r.dev.gyro_rad_s_per_lsb, 1e-6f);
        cr_assert_float_eq(s.gyro_rad_s[1],
                           (sensor_parts[p].part == EMU_PART_ICM42688P ? -32767 : -32768) *
                               r.dev.gyro_rad_s_per_lsb,
                           1e-6f);
        cr_assert_lt(s.accel_m_s2[2], -15.99f * 9.80665f);
    }
}

/* The committed trace through the emulated part and the driver, against the trace values. */
Test(sensor_convert, trace_through_every_part)
{
    emu_trace t;
    char err[256];
    int p;
    double worst_g = 0.0, worst_a = 0.0;
    cr_assert_eq(emu_trace_load(&t, "tests/data/rotations-rests.csv.gz", err, sizeof err), 0, "%s",
                 err);
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        emu_imu m;
        emu_bus b;
        qimu_bus q;
        qimu_sensor dev;
        qimu_sensor_config c;
        size_t n;
        t.next = 0;
        emu_imu_init(&m, sensor_parts[p].part, EMU_TIME_LOCKSTEP, emu_trace_next, &t);
        emu_bus_init(&b, &m, sensor_addr(sensor_parts[p].part));
        emu_bus_as_qimu(&b, &q);
        cr_assert_eq(qimu_sensor_init(&dev, &q, sensor_addr(sensor_parts[p].part), NULL),
                     QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_probe(&dev), QIMU_SENSOR_OK);
        qimu_sensor_config_default(&c);
        cr_assert_eq(qimu_sensor_configure(&dev, &c), QIMU_SENSOR_OK);
        for (n = 0; n < t.n; n++) {
            qimu_sensor_sample s;
            int i;
            cr_assert_eq(qimu_sensor_data_ready(&dev), QIMU_SENSOR_OK, "row %zu", n);
            cr_assert_eq(qimu_sensor_read(&dev, &s), QIMU_SENSOR_OK);
            cr_assert_eq(m.sample_index, n + 1, "one row per sample");
            for (i = 0; i < 3; i++) {
                double eg = fabs(s.gyro_rad_s[i] - t.rows[n].gyro_rad_s[i]);
                double ea = fabs(s.accel_m_s2[i] - t.rows[n].accel_m_s2[i]);
                worst_g = eg > worst_g ? eg : worst_g;
                worst_a = ea > worst_a ? ea : worst_a;
                cr_assert_leq(eg, SENSOR_CONV_TOL_LSB * dev.gyro_rad_s_per_lsb +
                                      fabs(t.rows[n].gyro_rad_s[i]) * SENSOR_FLOAT_REL);
                cr_assert_leq(ea,
                              SENSOR_CONV_TOL_LSB * dev.accel_m_s2_per_lsb +
                                  fabs(t.rows[n].accel_m_s2[i]) * SENSOR_FLOAT_REL,
                              "row %zu axis %d: %g vs %g", n, i, (double)s.accel_m_s2[i],
                              t.rows[n].accel_m_s2[i]);
            }
        }
        cr_assert_eq(qimu_sensor_data_ready(&dev), QIMU_SENSOR_ERR_NO_DATA, "end of trace");
        cr_assert(m.src_ended);
    }
    cr_log_info("sensor trace: %zu rows, worst gyro %.3g rad/s, accel %.3g m/s^2", t.n, worst_g,
                worst_a);
    emu_trace_free(&t);
}

/* ------------------------------------------------------------------------------------------ */

Test(sensor_drdy, clocked_status_clears_on_read)
{
    int p;
    for (p = 0; p < SENSOR_N_FIFO_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_CLOCKED, sensor_parts[p].name);
        sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
        /* Whatever came during the start-up wait: take it, then nothing until 10 ms later. */
        if (qimu_sensor_data_ready(&r.dev) == QIMU_SENSOR_OK) {
            cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        }
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA, "%s",
                     sensor_parts[p].name);
        r.b.sim_now_s += 0.0101;
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "%s", sensor_parts[p].name);
        /* The MPUs clear it on the status read; the ICM-42688-P, polled, on the data read. */
        cr_assert_eq(qimu_sensor_data_ready(&r.dev),
                     sensor_parts[p].part == EMU_PART_ICM42688P ? QIMU_SENSOR_OK
                                                                : QIMU_SENSOR_ERR_NO_DATA,
                     "clear on read %s", sensor_parts[p].name);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        r.b.sim_now_s += 0.003;
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA,
                     "%s t=%f start=%f n=%llu", sensor_parts[p].name, r.b.sim_now_s,
                     r.m.run_start_s, (unsigned long long)r.m.run_samples);
        /* Three periods: one data-ready, two samples overwritten unread. */
        {
            uint64_t ow = r.m.n.overwritten;
            r.b.sim_now_s += 0.03;
            cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
            cr_assert_eq(r.m.n.overwritten - ow, 2);
        }
    }
}

/* Edge timing reads the data without the status (qimu_sensor_read() after the INT pin); if
 * the line then stops and the program polls, the status must not announce the sample it
 * already has: reading a sample clears its data-ready (MPU/ICM: INT_STATUS in the burst;
 * LSM6DSOX: GDA clears when the gyro outputs are read). Else it is read twice. */
Test(sensor_drdy, read_after_an_edge_clears_data_ready)
{
    int p;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s;
        uint64_t consumed;
        int k;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_CLOCKED, sensor_parts[p].name);
        sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
        for (k = 0; k < 3; k++) {
            /* A tenth of a period after the next sample (announced by its INT pulse). */
            double period = 1.0 / r.m.run_odr_hz;
            r.b.sim_now_s =
                r.m.run_start_s + (double)(r.m.run_samples + 1u) * period + 0.1 * period;
            consumed = r.m.n.consumed;
            cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
            cr_assert_eq(r.m.n.consumed, consumed + 1, "%s: a new sample", sensor_parts[p].name);
            r.b.sim_now_s += 0.5 * period; /* no new sample yet */
            cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA,
                         "%s sample %d: data ready for the sample already read",
                         sensor_parts[p].name, k);
        }
        r.b.sim_now_s += 1.0 / r.m.run_odr_hz;
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "%s", sensor_parts[p].name);
        consumed = r.m.n.consumed;
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(r.m.n.consumed, consumed + 1, "%s: polled sample", sensor_parts[p].name);
    }
}

/* The model's INT_CONFIG0.UI_DRDY_INT_CLEAR modes, over the raw bus: 00 and 01 clear
 * DATA_RDY_INT when INT_STATUS is read, 10 when the sensor data are read (not by the status
 * read), 11 by either. */
Test(sensor_drdy, icm_model_drdy_clear_modes)
{
    unsigned mode;
    for (mode = 0; mode < 4; mode++) {
        sensor_rig r;
        uint8_t st, d[ICM_DATA_BYTES];
        int on_status = mode != 2u, on_data = mode >= 2u;
        sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_CLOCKED, "icm42688");
        sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
        cr_assert_eq(
            r.q.write_reg(r.q.ctx, 0x68, ICM_INT_CONFIG0, (uint8_t)(mode << ICM_DRDY_CLEAR_SHIFT)),
            0);
        r.b.sim_now_s += 0.0101;
        cr_assert_eq(r.q.read_regs(r.q.ctx, 0x68, ICM_INT_STATUS, &st, 1), 0);
        cr_assert_neq(st & ICM_INT_DATA_RDY, 0, "mode %u: set", mode);
        cr_assert_eq(r.q.read_regs(r.q.ctx, 0x68, ICM_INT_STATUS, &st, 1), 0);
        cr_assert_eq((st & ICM_INT_DATA_RDY) != 0, !on_status, "mode %u: after a status read",
                     mode);
        r.b.sim_now_s += 0.0101;
        cr_assert_eq(r.q.read_regs(r.q.ctx, 0x68, ICM_TEMP_DATA1, d, sizeof d), 0);
        cr_assert_eq(r.q.read_regs(r.q.ctx, 0x68, ICM_INT_STATUS, &st, 1), 0);
        cr_assert_eq((st & ICM_INT_DATA_RDY) != 0, !on_data, "mode %u: after a data read", mode);
    }
}

/* Polled, the driver has the data read clear data-ready (INT_CONFIG0 = 10) and reads no status
 * in the burst: a status poll does not clear it, so poll, poll, read, poll says ready, ready,
 * not ready, and the next sample is seen. */
Test(sensor_drdy, icm_polled_clears_on_the_data_read)
{
    sensor_rig r;
    qimu_sensor_sample s;
    qimu_sensor_config c;
    sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_CLOCKED, "icm42688");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    (void)qimu_sensor_read(&r.dev, &s); /* whatever came during the start-up wait */
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    r.b.sim_now_s += 0.0101;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "a poll does not clear it");
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA, "the read clears it");
    r.b.sim_now_s += 0.0101;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "the next sample");
    cr_assert_eq(r.m.regs[0][ICM_INT_CONFIG0] & ICM_DRDY_CLEAR_MASK, ICM_DRDY_CLEAR_ON_DATA);
    /* With the FIFO on, the status read clears (FIFO_FULL must be seen by the FIFO read). */
    qimu_sensor_config_default(&c);
    c.fifo = 1;
    cr_assert_eq(qimu_sensor_configure(&r.dev, &c), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.regs[0][ICM_INT_CONFIG0] & ICM_DRDY_CLEAR_MASK, ICM_DRDY_CLEAR_ON_STATUS);
}

/* A sample that becomes ready while a burst reads the one before (after the data were latched)
 * keeps its data-ready and is read next: before the fix the burst ran on to INT_STATUS, whose
 * read cleared the new flag, and the sample was lost. */
Test(sensor_drdy, icm_sample_ready_during_the_read_is_not_lost)
{
    sensor_rig r;
    qimu_sensor_sample s;
    uint64_t consumed, overwritten;
    int k;
    sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_CLOCKED, "icm42688");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    for (k = 0; k < 3; k++) {
        double period = 1.0 / r.m.run_odr_hz;
        r.b.sim_now_s = r.m.run_start_s + (double)(r.m.run_samples + 1u) * period + 0.1 * period;
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        consumed = r.m.n.consumed;
        overwritten = r.m.n.overwritten;
        r.m.produce_before_byte = (int)ICM_DATA_BYTES - 1; /* before GYRO_DATA_Z0 */
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(r.m.produce_before_byte, -1, "the sample came during the burst");
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK,
                     "burst %d: the sample that came during the read is announced", k);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(r.m.n.consumed, consumed + 2, "burst %d: both samples read", k);
        cr_assert_eq(r.m.n.overwritten, overwritten, "burst %d: none lost", k);
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA,
                     "burst %d: not read twice", k);
    }
}

Test(sensor_drdy, mpu_int_rd_clear_and_disabled_source)
{
    sensor_rig r;
    qimu_sensor_sample s;
    sensor_rig_init(&r, EMU_PART_MPU6050, EMU_TIME_CLOCKED, "mpu6050");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    (void)qimu_sensor_data_ready(&r.dev);
    /* INT_RD_CLEAR: reading the data clears the status too. */
    cr_assert_eq(r.q.write_reg(r.q.ctx, 0x68, MPU_INT_PIN_CFG, MPU_INT_RD_CLEAR), 0);
    r.b.sim_now_s += 0.0101;
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    /* Without DATA_RDY_EN the status bit never sets. */
    cr_assert_eq(r.q.write_reg(r.q.ctx, 0x68, MPU_INT_ENABLE, 0), 0);
    r.b.sim_now_s += 0.0101;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
}

Test(sensor_drdy, icm_interrupt_routing_counts_pulses)
{
    sensor_rig r;
    qimu_sensor_config c;
    sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_CLOCKED, "icm42688");
    cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
    qimu_sensor_config_default(&c);
    c.drdy_int = 0;
    cr_assert_eq(qimu_sensor_configure(&r.dev, &c), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.regs[0][ICM_INT_SOURCE0], 0);
    r.b.sim_now_s += 0.1;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "status without the pin");
    cr_assert_eq(r.m.n.int_pulses, 0);
    c.drdy_int = 1;
    cr_assert_eq(qimu_sensor_configure(&r.dev, &c), QIMU_SENSOR_OK);
    r.b.sim_now_s += 0.1;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_geq(r.m.n.int_pulses, 10);
}

Test(sensor_drdy, sleep_produces_nothing)
{
    sensor_rig r;
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_CLOCKED, "mpu6500");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    cr_assert_eq(r.q.write_reg(r.q.ctx, 0x68, MPU_PWR_MGMT_1, MPU_PWR1_SLEEP), 0);
    (void)qimu_sensor_data_ready(&r.dev);
    r.b.sim_now_s += 1.0;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
}

/* ------------------------------------------------------------------------------------------ */

Test(sensor_fifo, records_in_order)
{
    int p;
    for (p = 0; p < SENSOR_N_FIFO_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s[64];
        size_t n, i, total = 0;
        uint64_t pushed0;
        long k0;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_CLOCKED, sensor_parts[p].name);
        r.ramp.step.gyro_rad_s[0] = 0.001;
        r.ramp.step.accel_m_s2[1] = 0.01;
        sensor_rig_up(&r, 1000.0f, 2000.0f, 16.0f, 1);
        cr_assert_eq(r.dev.fifo_packet_bytes, sensor_parts[p].part == EMU_PART_ICM42688P ? 16 : 14);
        /* The start-up wait filled the FIFO: drain it. */
        while (qimu_sensor_fifo_read(&r.dev, s, 64, &n) == QIMU_SENSOR_OK) {
        }
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 64, &n), QIMU_SENSOR_ERR_NO_DATA);
        pushed0 = r.m.n.fifo_pushed;
        r.b.sim_now_s += 0.0205; /* 20 samples */
        k0 = r.ramp.k;
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 7, &n), QIMU_SENSOR_OK);
        cr_assert_eq(n, 7);
        total += n;
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s + 7, 64, &n), QIMU_SENSOR_OK);
        total += n;
        cr_assert_eq(total, 20, "%s", sensor_parts[p].name);
        for (i = 0; i < total; i++) {
            long k = k0 + (long)i;
            double g = 0.01 + 0.001 * (double)k, a = -0.2 + 0.01 * (double)k;
            cr_assert_float_eq(s[i].gyro_rad_s[0], g, 0.5 * r.dev.gyro_rad_s_per_lsb + 1e-6);
            cr_assert_float_eq(s[i].accel_m_s2[1], a, 0.5 * r.dev.accel_m_s2_per_lsb + 1e-6);
            cr_assert_float_eq(s[i].temp_c, 25.0f, 0.5f);
        }
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 64, &n), QIMU_SENSOR_ERR_NO_DATA);
        cr_assert_eq(r.m.n.fifo_pushed - pushed0, 20);
    }
}

Test(sensor_fifo, overflow_is_reported_and_recovered)
{
    int p;
    for (p = 0; p < SENSOR_N_FIFO_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s[16];
        size_t n;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_CLOCKED, sensor_parts[p].name);
        sensor_rig_up(&r, 1000.0f, 2000.0f, 16.0f, 1);
        r.b.sim_now_s += 0.2005; /* 200 samples: more than any of the FIFOs holds */
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 16, &n), QIMU_SENSOR_ERR_OVERFLOW, "%s",
                     sensor_parts[p].name);
        cr_assert_eq(n, 0);
        cr_assert_gt(r.m.n.fifo_dropped, 0);
        cr_assert_eq(r.m.fifo_len, 0, "flushed");
        r.b.sim_now_s += 0.003;
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 16, &n), QIMU_SENSOR_OK);
        cr_assert_eq(n, 3);
    }
    {
        /* The ICM-42688-P stops when full: exactly the 128 packets that fit are kept. */
        sensor_rig r;
        qimu_sensor_sample s[1];
        size_t n;
        sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_CLOCKED, "icm42688");
        sensor_rig_up(&r, 1000.0f, 2000.0f, 16.0f, 1);
        r.b.sim_now_s += 0.2005;
        cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 1, &n), QIMU_SENSOR_ERR_OVERFLOW);
        cr_assert_eq(r.m.n.fifo_dropped, 200 - 128);
    }
}

Test(sensor_fifo, lockstep_one_record_at_a_time)
{
    int p, i;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        sensor_rig r;
        qimu_sensor_sample s[4];
        size_t n;
        sensor_rig_init(&r, sensor_parts[p].part, EMU_TIME_LOCKSTEP, sensor_parts[p].name);
        r.ramp.step.gyro_rad_s[2] = 0.01;
        sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 1);
        for (i = 0; i < 50; i++) {
            cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 4, &n), QIMU_SENSOR_OK, "%s",
                         sensor_parts[p].name);
            cr_assert_eq(n, 1);
            cr_assert_float_eq(s[0].gyro_rad_s[2], 0.005 + 0.01 * (double)(r.m.sample_index - 1),
                               r.dev.gyro_rad_s_per_lsb);
        }
    }
}

Test(sensor_fifo, lsm6dsox_words_paired_and_overrun)
{
    sensor_rig r;
    qimu_sensor_sample s[64];
    size_t n, i, total = 0;
    uint64_t pushed0;
    long k0;
    sensor_rig_init(&r, EMU_PART_LSM6DSOX, EMU_TIME_CLOCKED, "lsm6dsox");
    r.ramp.step.gyro_rad_s[0] = 0.001;
    r.ramp.step.accel_m_s2[1] = 0.01;
    sensor_rig_up(&r, 208.0f, 2000.0f, 16.0f, 1);
    cr_assert_eq(r.m.regs[0][LSM_FIFO_CTRL3], 0x55);
    cr_assert_eq(r.dev.fifo_packet_bytes, 14);
    while (qimu_sensor_fifo_read(&r.dev, s, 64, &n) == QIMU_SENSOR_OK) {
    }
    pushed0 = r.m.n.fifo_pushed;
    k0 = r.ramp.k;
    r.b.sim_now_s += 0.1; /* 20 or 21 samples at 208 Hz */
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 5, &n), QIMU_SENSOR_OK);
    cr_assert_eq(n, 5);
    total = n;
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s + 5, 59, &n), QIMU_SENSOR_OK);
    total += n;
    cr_assert_eq(total, r.m.n.fifo_pushed - pushed0);
    cr_assert_geq(total, 20);
    for (i = 0; i < total; i++) {
        double g = 0.01 + 0.001 * (double)(k0 + (long)i), a = -0.2 + 0.01 * (double)(k0 + (long)i);
        cr_assert_float_eq(s[i].gyro_rad_s[0], g, 0.5 * r.dev.gyro_rad_s_per_lsb + 1e-6);
        cr_assert_float_eq(s[i].accel_m_s2[1], a, 0.5 * r.dev.accel_m_s2_per_lsb + 1e-6);
    }
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 64, &n), QIMU_SENSOR_ERR_NO_DATA);
    /* 2 s: more than the 256 samples the modelled FIFO holds; stop-when-full reports it. */
    r.b.sim_now_s += 2.0;
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 64, &n), QIMU_SENSOR_ERR_OVERFLOW);
    cr_assert_gt(r.m.n.fifo_dropped, 0);
    cr_assert_eq(r.m.fifo_len, 0);
    r.b.sim_now_s += 0.05;
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, s, 64, &n), QIMU_SENSOR_OK);
    cr_assert_geq(n, 10);
}

Test(sensor_fifo, not_enabled_is_unsupported)
{
    sensor_rig r;
    qimu_sensor_sample s;
    size_t n;
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_LOCKSTEP, "mpu6500");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    cr_assert_eq(qimu_sensor_fifo_read(&r.dev, &s, 1, &n), QIMU_SENSOR_ERR_UNSUPPORTED);
}

/* ------------------------------------------------------------------------------------------ */

static int sensor_run_self_test(emu_part part, const char *name, double gscale, double ascale,
                                qimu_sensor_selftest *res)
{
    sensor_rig r;
    int rc;
    sensor_rig_init(&r, part, EMU_TIME_CLOCKED, name);
    r.m.st_gyro_scale = gscale;
    r.m.st_accel_scale = ascale;
    sensor_rig_up(&r, 200.0f, 2000.0f, 16.0f, 0);
    rc = qimu_sensor_self_test(&r.dev, res);
    /* The configuration is back afterwards. */
    cr_assert_eq(r.dev.configured, 1);
    cr_assert_float_eq(r.dev.config.odr_hz, part == EMU_PART_LSM6DSOX ? 208.0f : 200.0f, 1e-3f);
    cr_assert_float_eq(r.dev.config.gyro_range_dps, 2000.0f, 1e-3f);
    cr_assert_float_eq(emu_imu_odr_hz(&r.m), r.dev.config.odr_hz, 1e-3);
    return rc;
}

Test(sensor_selftest, passes_with_the_factory_response)
{
    int p, k;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        qimu_sensor_selftest res;
        cr_assert_eq(
            sensor_run_self_test(sensor_parts[p].part, sensor_parts[p].name, 1.0, 1.0, &res),
            QIMU_SENSOR_OK, "%s", sensor_parts[p].name);
        for (k = 0; k < 3 && sensor_parts[p].part == EMU_PART_LSM6DSOX; k++) {
            /* No factory values: the model's 0.15 full scale and 0.5 g (limits 150 ... 700
             * deg/s, 50 ... 1700 mg). */
            cr_assert_float_eq(res.gyro_response_dps[k], 300.0f, 0.5f);
            cr_assert_float_eq(res.accel_response_g[k], 0.5f, 0.002f);
        }
        for (k = 0; k < 3 && sensor_parts[p].part != EMU_PART_LSM6DSOX; k++) {
            /* The model's response is the factory one: ratio 1 within the quantisation. */
            cr_assert_float_eq(res.gyro_ratio[k], 1.0f, 0.01f, "%s gyro %d ratio %f",
                               sensor_parts[p].name, k, (double)res.gyro_ratio[k]);
            cr_assert_float_eq(res.accel_ratio[k], 1.0f, 0.01f, "%s accel %d ratio %f",
                               sensor_parts[p].name, k, (double)res.accel_ratio[k]);
        }
        cr_assert(res.gyro_pass && res.accel_pass);
    }
}

Test(sensor_selftest, fails_outside_the_limits)
{
    int p;
    for (p = 0; p < SENSOR_N_PARTS; p++) {
        qimu_sensor_selftest res;
        int mpu6050 = sensor_parts[p].part == EMU_PART_MPU6050;
        /* MPU-6050: +-14 % of factory trim; the others: gyro ratio > 0.5, accel 0.5 ... 1.5. */
        int lsm = sensor_parts[p].part == EMU_PART_LSM6DSOX;
        double weak_gyro = mpu6050 ? 0.8 : 0.45;
        double strong_accel = mpu6050 ? 1.2 : lsm ? 4.0 : 1.6;
        cr_assert_eq(
            sensor_run_self_test(sensor_parts[p].part, sensor_parts[p].name, weak_gyro, 1.0, &res),
            QIMU_SENSOR_ERR_SELFTEST, "%s", sensor_parts[p].name);
        cr_assert(!res.gyro_pass && res.accel_pass);
        cr_assert_eq(sensor_run_self_test(sensor_parts[p].part, sensor_parts[p].name, 1.0,
                                          strong_accel, &res),
                     QIMU_SENSOR_ERR_SELFTEST);
        cr_assert(res.gyro_pass && !res.accel_pass);
        /* Just inside the limits still passes. */
        cr_assert_eq(sensor_run_self_test(sensor_parts[p].part, sensor_parts[p].name,
                                          mpu6050 ? 0.88 : 0.55, mpu6050 ? 1.12 : 1.45, &res),
                     QIMU_SENSOR_OK, "%s", sensor_parts[p].name);
    }
}

Test(sensor_selftest, no_factory_code_uses_absolute_limits)
{
    sensor_rig r;
    qimu_sensor_selftest res;
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_CLOCKED, "mpu6500");
    r.m.st_code_gyro[0] = 0;
    emu_imu_reset(&r.m);
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    /* Without a code the model has no response on that axis: below 60 deg/s, a fail. */
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_ERR_SELFTEST);
    cr_assert_float_eq(res.gyro_factory_dps[0], 0.0f, 1e-9f);
    cr_assert(!res.gyro_pass);
}

/* ------------------------------------------------------------------------------------------ */

Test(sensor_bus, errors_propagate_unchanged)
{
    static const struct {
        const char *spec;
        int want;
    } cases[] = {
        {"nack@1", QIMU_BUS_ERR_NACK},
        {"eio@1", QIMU_BUS_ERR_IO},
        {"timeout@1", QIMU_BUS_ERR_TIMEOUT},
    };
    size_t i;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sensor_rig r;
        char err[128];
        qimu_sensor_config c;
        sensor_rig_init(&r, EMU_PART_ICM42688P, EMU_TIME_LOCKSTEP, "icm42688");
        cr_assert_eq(emu_bus_add_faults(&r.b, cases[i].spec, err, sizeof err), 0);
        cr_assert_eq(qimu_sensor_probe(&r.dev), cases[i].want, "%s", cases[i].spec);
        cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
        /* The same fault in the middle of configure (transfer 5). */
        r.b.n_faults = 0;
        cr_assert_eq(emu_bus_add_faults(&r.b, cases[i].spec, err, sizeof err), 0);
        r.b.faults[0].start = r.b.n.transfers + 5;
        qimu_sensor_config_default(&c);
        cr_assert_eq(qimu_sensor_configure(&r.dev, &c), cases[i].want);
        cr_assert_eq(r.dev.configured, 0);
        cr_assert_eq(r.b.n.injected[r.b.faults[0].kind], 2);
    }
}

Test(sensor_bus, short_read_and_stuck_drdy)
{
    sensor_rig r;
    qimu_sensor_sample s;
    char err[128];
    uint64_t t;
    sensor_rig_init(&r, EMU_PART_MPU6050, EMU_TIME_LOCKSTEP, "mpu6050");
    sensor_rig_up(&r, 100.0f, 2000.0f, 16.0f, 0);
    t = r.b.n.transfers;
    snprintf(err, sizeof err, "short@%llu,drdy_low@%llux3,drdy_high@%llu",
             (unsigned long long)t + 1, (unsigned long long)t + 2, (unsigned long long)t + 6);
    cr_assert_eq(emu_bus_add_faults(&r.b, err, err, sizeof err), 0, "%s", err);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_BUS_ERR_SHORT);
    cr_assert_eq(r.m.n.consumed, 0, "a short read does not consume the sample");
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    /* Released: the stuck reads cleared the status, so lockstep moves on to a new sample and
     * the unread one is lost. */
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.n.overwritten, 1);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "stuck high");
    cr_assert_eq(r.b.n.injected[EMU_FAULT_SHORT], 1);
    cr_assert_eq(r.b.n.injected[EMU_FAULT_DRDY_LOW], 3);
    cr_assert_eq(r.b.n.injected[EMU_FAULT_DRDY_HIGH], 1);
}

Test(sensor_bus, vanish_then_return_in_reset_state)
{
    sensor_rig r;
    qimu_sensor_sample s;
    qimu_sensor_config c;
    char spec[64];
    int i;
    sensor_rig_init(&r, EMU_PART_MPU6500, EMU_TIME_LOCKSTEP, "mpu6500");
    sensor_rig_up(&r, 100.0f, 500.0f, 4.0f, 0);
    snprintf(spec, sizeof spec, "vanish@%llux10", (unsigned long long)r.b.n.transfers + 3);
    cr_assert_eq(emu_bus_add_faults(&r.b, spec, spec, sizeof spec), 0);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    for (i = 0; i < 10; i++) {
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_BUS_ERR_NACK);
    }
    /* Back: asleep at power-on values, so it must be probed and configured again. */
    cr_assert_eq(qimu_sensor_probe(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(r.m.regs[0][MPU_PWR_MGMT_1], MPU_PWR1_RESET_VALUE);
    cr_assert_eq(r.m.regs[0][MPU_GYRO_CONFIG], 0);
    qimu_sensor_config_default(&c);
    c.gyro_range_dps = 500.0f;
    c.accel_range_g = 4.0f;
    cr_assert_eq(qimu_sensor_configure(&r.dev, &c), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(r.b.n.vanish_episodes, 1);
    cr_assert_eq(r.b.n.returns, 1);
    cr_assert_eq(r.b.n.injected[EMU_FAULT_VANISH], 10);
}

Test(sensor_bus, fault_spec_errors)
{
    emu_imu m;
    emu_bus b;
    char err[200];
    static const char *const bad[] = {"nack",      "nack@0",   "boom@3", "eio@3x0",
                                      "eio@3x4/2", "short@2,", "eio@1y"};
    size_t i;
    emu_imu_init(&m, EMU_PART_MPU6050, EMU_TIME_LOCKSTEP, NULL, NULL);
    emu_bus_init(&b, &m, 0x68);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        if (i == 5) {
            continue; /* a trailing comma is accepted */
        }
        cr_assert_eq(emu_bus_add_faults(&b, bad[i], err, sizeof err), -1, "%s", bad[i]);
    }
    cr_assert_eq(emu_bus_add_faults(&b, "eio@3x2/10,vanish@100x5,again@7x3", err, sizeof err), 0);
    cr_assert_eq(b.n_faults, 3);
    cr_assert_eq(b.faults[0].every, 10);
    cr_assert_eq(b.faults[2].kind, EMU_FAULT_AGAIN);
    cr_assert_eq(b.faults[2].count, 3);
}

/* ------------------------------------------------------------------------------------------ */

Test(sensor_lsm6dsox, status_clears_when_the_outputs_are_read)
{
    sensor_rig r;
    qimu_sensor_sample s;
    sensor_rig_init(&r, EMU_PART_LSM6DSOX, EMU_TIME_CLOCKED, "lsm6dsox");
    sensor_rig_up(&r, 104.0f, 2000.0f, 16.0f, 0);
    cr_assert_eq(r.m.regs[0][LSM_CTRL2_G], (4 << 4) | (3 << 2));
    cr_assert_eq(r.m.regs[0][LSM_CTRL1_XL], (4 << 4) | (1 << 2));
    cr_assert_eq(r.m.regs[0][LSM_INT1_CTRL], LSM_STATUS_GDA);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK, "not cleared by the status read");
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_ERR_NO_DATA);
    r.b.sim_now_s += 1.0 / 104.0;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(s.has_mag, 0);
}

Test(sensor_lsm6dsox, with_lis3mdl_mag_and_self_test)
{
    sensor_rig r;
    qimu_sensor_sample s;
    qimu_sensor_selftest res;
    int n, k;
    sensor_rig_init(&r, EMU_PART_LSM6DSOX, EMU_TIME_LOCKSTEP, "lsm6dsox+lis3mdl");
    cr_assert_eq(r.dev.mag_addr, 0x1C);
    sensor_rig_up(&r, 208.0f, 500.0f, 4.0f, 0);
    cr_assert_eq(r.m.mag_regs[LIS3MDL_CTRL_REG3], 0);
    cr_assert_float_eq(r.dev.mag_ut_per_lsb, 100.0f / 6842.0f, 1e-9f);
    /* The rate the LIS3MDL was set to: DO (CTRL_REG1 bits 4:2) = 7 without FAST_ODR is 80 Hz
     * (LIS3MDL datasheet, CTRL_REG1), below the 208 Hz of the LSM6DSOX. */
    cr_assert_eq((r.m.mag_regs[LIS3MDL_CTRL_REG1] >> 2) & 7u, 7u);
    cr_assert_eq(r.m.mag_regs[LIS3MDL_CTRL_REG1] & 0x02u, 0u);
    cr_assert_float_eq(r.dev.mag_rate_hz, 80.0f, 1e-6f);
    /* The first sample came while the LIS3MDL was still powered down. */
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(s.has_mag, 0);
    for (n = 0; n < 50; n++) {
        cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
        cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
        cr_assert_eq(s.has_mag, 1);
        for (k = 0; k < 3; k++) {
            cr_assert_float_eq(s.mag_ut[k], r.m.mag_cur[k], 0.5 * r.dev.mag_ut_per_lsb + 1e-5,
                               "mag %d: %f vs %f", k, (double)s.mag_ut[k], r.m.mag_cur[k]);
        }
    }
    /* Without a new mag sample, has_mag is 0. */
    r.ramp.mag = 0;
    cr_assert_eq(qimu_sensor_data_ready(&r.dev), QIMU_SENSOR_OK);
    cr_assert_eq(qimu_sensor_read(&r.dev, &s), QIMU_SENSOR_OK);
    cr_assert_eq(s.has_mag, 0);
    /* A missing LIS3MDL is a NACK at configure. */
    r.b.mag_addr = 0x1E;
    cr_assert_eq(qimu_sensor_configure(&r.dev, &r.dev.config), QIMU_BUS_ERR_NACK);
    r.b.mag_addr = 0x1C;
    r.ramp.mag = 1;
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_OK);
    cr_assert(res.mag_tested && res.mag_pass);
    cr_assert_float_eq(res.mag_response_ut[0], 200.0f, 0.1f);
    cr_assert_float_eq(res.mag_response_ut[2], 50.0f, 0.1f);
    r.m.st_mag_scale = 2.0; /* 4 gauss on X and Y: above 3 */
    cr_assert_eq(qimu_sensor_self_test(&r.dev, &res), QIMU_SENSOR_ERR_SELFTEST);
    cr_assert(!res.mag_pass && res.gyro_pass && res.accel_pass);
    cr_assert_eq(r.dev.configured, 1);
    cr_assert_float_eq(r.dev.mag_rate_hz, 80.0f, 1e-6f, "restored after the self-test");
    /* At 52 Hz every sample has a new reading: 0, as without a magnetometer. */
    sensor_rig_up(&r, 52.0f, 500.0f, 4.0f, 0);
    cr_assert_float_eq(r.dev.mag_rate_hz, 0.0f, 1e-9f);
    /* The FIFO path delivers no magnetometer readings: 0 as well. */
    sensor_rig_up(&r, 208.0f, 500.0f, 4.0f, 1);
    cr_assert_float_eq(r.dev.mag_rate_hz, 0.0f, 1e-9f, "FIFO");
    sensor_rig_up(&r, 208.0f, 500.0f, 4.0f, 0);
    cr_assert_float_eq(r.dev.mag_rate_hz, 80.0f, 1e-6f);
    r.dev.mag_addr = 0;
    sensor_rig_up(&r, 208.0f, 500.0f, 4.0f, 0);
    cr_assert_float_eq(r.dev.mag_rate_hz, 0.0f, 1e-9f);
}
