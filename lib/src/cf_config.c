/* SPDX-License-Identifier: MIT */
/*
 * The configuration both filters share (cf_config.h): defaults, the check of every range, the
 * gains per sample the check limits (cf_private.h), and the axis-permutation alignments. Float
 * code: the fixed-point filter converts a checked configuration once (cf_q30_config.c).
 */
#include "qimu/cf_config.h"
#include "qimu/quat_f32.h"

#include "cf_private.h"

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

void qimu_cf_config_default_f32(qimu_cf_config_f32 *cfg)
{
    const float deg = 0.017453293f;
    cfg->sample_rate_hz = 100.0f;
    cfg->earth_frame = QIMU_EARTH_ENU;
    cfg->alignment.w = 1.0f;
    cfg->alignment.x = cfg->alignment.y = cfg->alignment.z = 0.0f;
    cfg->tau_accel_s = 3.0f;
    cfg->tau_mag_s = 9.0f;
    cfg->startup_s = 1.0f;
    cfg->bias_tau_motion_s = 100.0f;
    cfg->rest_tau_s = 2.0f;
    cfg->bias_limit_rad_s = 20.0f * deg;
    cfg->rest_gyro_rad_s = 2.0f * deg;
    cfg->rest_accel_m_s2 = 0.5f;
    cfg->rest_time_s = 1.5f;
    cfg->accel_reject_rad = 10.0f * deg;
    cfg->accel_recovery_s = 5.0f;
    cfg->mag_tol = 0.1f;
    cfg->mag_reject_max_s = 60.0f;
    cfg->gyro_range_rad_s = 0.0f;
    cfg->max_gap_s = 0.5f;
    cfg->mag_rate_hz = 0.0f;
}

int qimu_cf_config_check(const qimu_cf_config_f32 *c)
{
    qimu_cf_gains_f32 k;
    float mag_dt_s;
    return qimu_cf_gains_at_rate_f32(c, &k, &mag_dt_s);
}

/* Every field's byte offset fits the byte ranges_ok() keeps it in. */
typedef char cf_config_offsets_fit[offsetof(qimu_cf_config_f32, mag_rate_hz) < 256u ? 1 : -1];

/* The ranges of every field (cf_config.h); qimu_cf_gains_at_rate_f32() then checks the gains. */
static int ranges_ok(const qimu_cf_config_f32 *c)
{
    qimu_quat_f32 align = c->alignment;
    float n2 = align.w * align.w + align.x * align.x + align.y * align.y + align.z * align.z;
    /* Each field positive (the first ten) or non-negative (the rest), and at most the bound
     * that keeps every product of the update finite for bounded inputs (cf_config.h, "Input
     * range"): per field its byte offset (not a multiple of 4 where an enum is 2 bytes, as
     * on AVR) and the index of its bound, read in one loop. */
    static const float bound[6] = {
        FLT_MAX, QIMU_CF_RATE_LIMIT_HZ,  QIMU_CF_GYRO_LIMIT_RAD_S, QIMU_CF_ACCEL_LIMIT_M_S2,
        1e3f,    QIMU_CF_MAX_GAP_LIMIT_S};
#define FIELD(name, b)                                                                             \
    {                                                                                              \
        (unsigned char)offsetof(qimu_cf_config_f32, name), (unsigned char)(b)                      \
    }
    static const struct {
        unsigned char offset, bound;
    } field[17] = {
        FIELD(sample_rate_hz, 1u),   FIELD(tau_accel_s, 0u),       FIELD(tau_mag_s, 0u),
        FIELD(startup_s, 0u),        FIELD(rest_tau_s, 0u),        FIELD(rest_gyro_rad_s, 2u),
        FIELD(rest_accel_m_s2, 3u),  FIELD(accel_reject_rad, 0u),  FIELD(mag_tol, 4u),
        FIELD(max_gap_s, 5u),        FIELD(bias_tau_motion_s, 0u), FIELD(bias_limit_rad_s, 2u),
        FIELD(rest_time_s, 0u),      FIELD(accel_recovery_s, 0u),  FIELD(mag_reject_max_s, 0u),
        FIELD(gyro_range_rad_s, 2u), FIELD(mag_rate_hz, 0u)};
#undef FIELD
    for (unsigned i = 0; i < 17u; i++) {
        float v;
        memcpy(&v, (const unsigned char *)c + field[i].offset, sizeof v);
        if (!(i < 10u ? v > 0.0f : v >= 0.0f) || !(v <= bound[field[i].bound])) {
            return 0;
        }
    }
    if (!(fabsf(n2 - 1.0f) < 1e-3f) ||
        (c->earth_frame != QIMU_EARTH_ENU && c->earth_frame != QIMU_EARTH_NED &&
         c->earth_frame != QIMU_EARTH_NWU)) {
        return 0;
    }
    return 1;
}

int qimu_cf_gains_at_rate_f32(const qimu_cf_config_f32 *c, qimu_cf_gains_f32 *out,
                              float *mag_dt_out)
{
    if (!ranges_ok(c)) {
        return QIMU_CF_BAD_CONFIG;
    }
    /* Gains per sample at the configured rate; each must stay at most its limit (GAIN_MAX;
     * the rest low-pass at REST_LP_RATIO times the rest gain at most 1) so that the fixed-rate
     * update needs no limits (docs/filter.md, "Cost"). */
    qimu_cf_gains_f32 k;
    float dt_s = 1.0f / c->sample_rate_hz;
    k.half_dt_s = 0.5f * dt_s;
    k.accel = (1.0f / c->tau_accel_s) * dt_s;
    /* The magnetometer interval: 1 / mag_rate_hz when slower than the gyro, else 0 (one
     * reading per gyro sample). Stored to 8 significant bits
     * for the start-up gain and the rejection timer (0.4 %). */
    float mag_dt_s = 0.0f;
    /* half: the heading correction takes half angles; per magnetometer interval */
    k.mag = (0.5f / c->tau_mag_s) * dt_s;
    if (c->mag_rate_hz > 0.0f && c->mag_rate_hz < c->sample_rate_hz) {
        mag_dt_s = 1.0f / c->mag_rate_hz;
        k.mag = (0.5f / c->tau_mag_s) * mag_dt_s;
    }
    k.fast = (STARTUP_TAUS / c->startup_s) * dt_s;
    /* The bias follows the low-passed negative tilt-correction rate (docs/filter.md, "Gyro
     * bias"): b' = -(k_accel e) / tau_bias, e in units of g; per sample, relative to the half
     * correction rotation c = (k_accel dt / 2) e: b -= (2 / tau_bias) c. */
    k.bias = c->bias_tau_motion_s > 0.0f ? 2.0f / c->bias_tau_motion_s : 0.0f;
    k.rest = (REST_LP_RATIO / c->rest_tau_s) * dt_s; /* the rest detector's low-pass */
    /* (the start-up heading gain spans a magnetometer interval too) */
    /* The motion bias gain per sample, k.bias k.accel / 2 = dt / (tau_accel tau_bias), at most
     * GAIN_MAX as the others (cf_q30 keeps it as a gain too); this also keeps k.bias finite.
     * And the bias loop no faster than the tilt correction: with the correction
     * 1 / tau_accel and its integral 1 / (tau_accel tau_bias) (the proportional and integral
     * gains of Mahony et al. 2008's explicit complementary filter), the tilt error
     * obeys s^2 + s / tau_accel + 1 / (tau_accel tau_bias) = 0, damped by
     * sqrt(tau_bias / tau_accel) / 2: tau_bias >= tau_accel (k.bias tau_accel <= 2, with a
     * rounding's margin) keeps that at 0.5 or more (below, the tilt rings, and the two
     * arithmetics' roundings are amplified apart). */
    if (!(k.accel <= GAIN_MAX && k.mag <= 0.5f * GAIN_MAX && k.fast <= GAIN_MAX && k.rest <= 1.0f &&
          (STARTUP_TAUS / c->startup_s) * mag_dt_s <= GAIN_MAX &&
          0.5f * k.bias * k.accel <= GAIN_MAX && k.bias * c->tau_accel_s <= 2.000001f)) {
        return QIMU_CF_BAD_CONFIG;
    }
    *out = k;
    *mag_dt_out = mag_dt_s;
    return QIMU_CF_OK;
}

int qimu_cf_alignment_from_axes_f32(qimu_axis body_x, qimu_axis body_y, qimu_quat_f32 *q_sb)
{
    float bx[3] = {0.0f, 0.0f, 0.0f}, by[3] = {0.0f, 0.0f, 0.0f}, m[3][3];
    unsigned ix = (unsigned)body_x, iy = (unsigned)body_y;
    if (ix > 5u || iy > 5u || ix / 2u == iy / 2u) {
        return QIMU_CF_BAD_CONFIG;
    }
    bx[ix / 2u] = (ix & 1u) ? -1.0f : 1.0f;
    by[iy / 2u] = (iy & 1u) ? -1.0f : 1.0f;
    /* Columns of the body -> sensor matrix are the body axes in sensor coordinates. */
    for (unsigned r = 0; r < 3u; r++) {
        m[r][0] = bx[r];
        m[r][1] = by[r];
    }
    m[0][2] = bx[1] * by[2] - bx[2] * by[1];
    m[1][2] = bx[2] * by[0] - bx[0] * by[2];
    m[2][2] = bx[0] * by[1] - bx[1] * by[0];
    *q_sb = qimu_quat_from_matrix_f32((const float(*)[3])m);
    return QIMU_CF_OK;
}
