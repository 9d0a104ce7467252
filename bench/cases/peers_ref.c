/* SPDX-License-Identifier: MIT */
/* Bench cases for the reference peers written here (bench/peers/): Madgwick and Mahony. */
#include "bench.h"
#include "madgwick.h"
#include "mahony.h"

/* 9D: the MARG update with a new magnetometer sample (bench_sample.mag_new), else the IMU one.
 * Gains: Madgwick beta = 0.1 rad/s and Mahony k_P = 1 /s, k_I = 0.3 /s^2, the values the
 * authors' own example code ships with; the bench measures cost, not accuracy. */
#define MADGWICK_BETA 0.1f
#define MAHONY_KP     1.0f
#define MAHONY_KI     0.3f

static void quat_bits(const qimu_quat_f32 *q, uint32_t out[4])
{
    out[0] = bench_f32_bits(q->w);
    out[1] = bench_f32_bits(q->x);
    out[2] = bench_f32_bits(q->y);
    out[3] = bench_f32_bits(q->z);
}

static void madgwick_init(void *st)
{
    madgwick_init_f32(st, MADGWICK_BETA, BENCH_DT_S);
}

static void madgwick_6d(void *st, const bench_sample *s)
{
    madgwick_update_imu_f32(st, s->gyro_rad_s, s->accel_m_s2);
}

static void madgwick_9d(void *st, const bench_sample *s)
{
    if (s->mag_new) {
        madgwick_update_marg_f32(st, s->gyro_rad_s, s->accel_m_s2, s->mag_ut);
    } else {
        madgwick_update_imu_f32(st, s->gyro_rad_s, s->accel_m_s2);
    }
}

static void madgwick_quat(const void *st, uint32_t out[4])
{
    quat_bits(&((const madgwick_f32 *)st)->q, out);
}

const bench_case bench_cases_madgwick[] = {
    {"madgwick", "6d", "f32", sizeof(madgwick_f32), madgwick_init, madgwick_6d, madgwick_quat},
    {"madgwick", "9d", "f32", sizeof(madgwick_f32), madgwick_init, madgwick_9d, madgwick_quat},
    {0},
};

static void mahony_init(void *st)
{
    mahony_init_f32(st, MAHONY_KP, MAHONY_KI, BENCH_DT_S);
}

static void mahony_6d(void *st, const bench_sample *s)
{
    mahony_update_imu_f32(st, s->gyro_rad_s, s->accel_m_s2);
}

static void mahony_9d(void *st, const bench_sample *s)
{
    if (s->mag_new) {
        mahony_update_marg_f32(st, s->gyro_rad_s, s->accel_m_s2, s->mag_ut);
    } else {
        mahony_update_imu_f32(st, s->gyro_rad_s, s->accel_m_s2);
    }
}

static void mahony_quat(const void *st, uint32_t out[4])
{
    quat_bits(&((const mahony_f32 *)st)->q, out);
}

const bench_case bench_cases_mahony[] = {
    {"mahony", "6d", "f32", sizeof(mahony_f32), mahony_init, mahony_6d, mahony_quat},
    {"mahony", "9d", "f32", sizeof(mahony_f32), mahony_init, mahony_9d, mahony_quat},
    {0},
};
