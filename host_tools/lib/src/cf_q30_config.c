/* SPDX-License-Identifier: MIT */
/*
 * Float configuration -> fixed-point configuration of the cf_q30 filter. This file is float
 * code on purpose: it runs once, before the filter, and keeps the float helpers out of the
 * fixed-point object (lib/src/cf_q30.c uses integers only).
 */
#include "qimu/cf_q30.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30_float.h"

#include "cf_private.h"

#include <math.h>
#include <string.h>

/* Time parameters are kept as unsigned Q8.8 s (compared with Q8.24 timers). */
#define TIME_MAX_S 255.0f

static uint16_t time_q8(float t_s)
{
    return (uint16_t)(t_s * 256.0f + 0.5f);
}

/* As cf_f32.c keeps rest_time_s, accel_recovery_s, mag_reject_max_s, rest_accel_m_s2^2 and the
 * magnetometer interval: to 8 significant bits (the upper half of the float, rounded to
 * nearest). */
static float round_b16(float x)
{
    uint32_t u;
    float r;
    memcpy(&u, &x, sizeof u);
    u += 0x7FFFu + ((u >> 16) & 1u);
    u &= 0xFFFF0000u;
    memcpy(&r, &u, sizeof r);
    return r;
}

/* A time limit so rounded, in Q8.8 s. */
static uint16_t time_q8_b16(float t_s)
{
    return time_q8(round_b16(t_s));
}

static uint16_t u16_q(float v, int frac)
{
    float r = ldexpf(v, frac) + 0.5f;
    return (uint16_t)(r < 65535.0f ? r : 65535.0f);
}

/* A per-step gain g = rate * dt as mantissa m <= 2^15 and shift s >= 16 (g = m / 2^s), capped
 * at 1/2; g = 0 gives m = 0. */
static void gain_split(float g, uint16_t *m, uint8_t *s)
{
    int e = 16;
    if (!(g > 0.0f)) {
        *m = 0;
        *s = 16;
        return;
    }
    if (g > 0.5f) {
        g = 0.5f;
    }
    while (e < 62 && ldexpf(g, e + 1) <= 32768.0f) {
        e++;
    }
    float r = floorf(ldexpf(g, e) + 0.5f);
    *m = (uint16_t)(r < 32768.0f ? r : 32768.0f);
    *s = (uint8_t)e;
}

/* The fixed-point filter's own limits, beyond qimu_cf_config_check()'s (cf_q30.h). */
static int q30_limits_ok(const qimu_cf_config_f32 *c)
{
    return qimu_cf_config_check(c) == QIMU_CF_OK && c->max_gap_s < 1.0f &&
           c->sample_rate_hz > 1.0f && c->sample_rate_hz < 65536.0f && c->bias_limit_rad_s < 2.0f &&
           c->mag_tol < 2.0f && c->startup_s > STARTUP_TAUS / 127.0f &&
           c->tau_accel_s > 1.0f / 127.0f && c->tau_mag_s > 1.0f / 127.0f &&
           c->rest_tau_s > 1.0f / 127.0f && c->startup_s < TIME_MAX_S &&
           c->accel_recovery_s < TIME_MAX_S && c->mag_reject_max_s < TIME_MAX_S &&
           c->rest_time_s < TIME_MAX_S && c->rest_tau_s < TIME_MAX_S && c->rest_gyro_rad_s < 1.0f &&
           c->rest_accel_m_s2 < 2.0f && c->gyro_range_rad_s * OVERRANGE_FRACTION < 64.0f;
}

int qimu_cf_config_to_q30(const qimu_cf_config_f32 *c, qimu_cf_config_q30 *out)
{
    const float pi = 3.14159265f;
    qimu_cf_config_q30 q;
    if (!q30_limits_ok(c)) {
        return QIMU_CF_BAD_CONFIG;
    }
    /* The magnetometer interval as cf_f32.c init takes it: 1 / mag_rate_hz when slower than
     * the gyro, else 0 (one reading per gyro sample); in Q0.16 s here, so below 1 s. */
    float mag_dt = 0.0f;
    if (c->mag_rate_hz > 0.0f && c->mag_rate_hz < c->sample_rate_hz) {
        if (!(c->mag_rate_hz > 1.0f)) {
            return QIMU_CF_BAD_CONFIG;
        }
        mag_dt = 1.0f / c->mag_rate_hz;
    }
    /* The float filter's gains (cf_f32.c init) times its dt; the heading gain per
     * magnetometer interval with mag_rate_hz (the start-up gain for that interval is formed
     * by the filter from mag_dt, rounded as the float filter keeps it). */
    float dt = 1.0f / c->sample_rate_hz;
    float k_accel = 1.0f / c->tau_accel_s;
    float rates[QIMU_CF_Q30_GAINS];
    rates[QIMU_CF_Q30_GAIN_ACCEL] = k_accel;
    rates[QIMU_CF_Q30_GAIN_FAST] = STARTUP_TAUS / c->startup_s;
    rates[QIMU_CF_Q30_GAIN_REST] = REST_LP_RATIO / c->rest_tau_s;
    rates[QIMU_CF_Q30_GAIN_BIAS] =
        c->bias_tau_motion_s > 0.0f ? k_accel / c->bias_tau_motion_s : 0.0f;
    rates[QIMU_CF_Q30_GAIN_MAG] = 1.0f / c->tau_mag_s;
    q.align = qimu_quat_q30_from_f32(qimu_quat_normalize_f32(c->alignment));
    q.dt = qimu_fix_dt_from_f32(1.0f / c->sample_rate_hz);
    q.max_gap = u16_q(c->max_gap_s, 16);
    q.bias_limit = qimu_fix_from_f32(c->bias_limit_rad_s, 30u);
    q.gyro_range = u16_q(OVERRANGE_FRACTION * c->gyro_range_rad_s, 9);
    q.rest_gyro = u16_q(c->rest_gyro_rad_s, 15);
    q.rest_accel2 = u16_q(round_b16(c->rest_accel_m_s2 * c->rest_accel_m_s2), 14);
    q.mag_dt = u16_q(round_b16(mag_dt), 16);
    q.accel_sin =
        c->accel_reject_rad < 0.5f * pi ? u16_q(sinf(c->accel_reject_rad), 14) : (uint16_t)0xFFFFu;
    q.mag_tol2 = u16_q(c->mag_tol * c->mag_tol, 14);
    q.startup = time_q8(c->startup_s);
    q.rest_time = time_q8_b16(c->rest_time_s);
    q.rest_tau = time_q8(c->rest_tau_s);
    q.accel_recovery = time_q8_b16(c->accel_recovery_s);
    q.mag_reject_max = time_q8_b16(c->mag_reject_max_s);
    for (unsigned i = 0; i < (unsigned)QIMU_CF_Q30_GAINS; i++) {
        gain_split(rates[i] * dt, &q.gain_m[i], &q.gain_s[i]);
    }
    if (mag_dt > 0.0f) {
        gain_split(rates[QIMU_CF_Q30_GAIN_MAG] * mag_dt, &q.gain_m[QIMU_CF_Q30_GAIN_MAG],
                   &q.gain_s[QIMU_CF_Q30_GAIN_MAG]);
    }
    q.earth_frame = (uint8_t)c->earth_frame;
    /* A positive limit or gain that rounds to zero in its format is one the filter cannot
     * keep: refused here rather than by qimu_cf_init_q30(). */
    if (!qimu_cf_config_ok_q30(&q)) {
        return QIMU_CF_BAD_CONFIG;
    }
    *out = q;
    return QIMU_CF_OK;
}
