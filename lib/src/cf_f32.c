/* SPDX-License-Identifier: MIT */
/*
 * Quaternion complementary filter, float. The design, with the papers and equations it rests
 * on, is in docs/filter.md; the comments here point to its sections.
 *
 * Hot path (one update): third row of R(q) (the estimated "up" in sensor axes), a tilt
 * correction rate from accel x up, a heading correction rate about up from the magnetometer in
 * the earth frame, both added to the bias-corrected gyro, and one exact exponential-map step.
 * No trigonometric function is called per sample; one square root per correction.
 */
#include "qimu/cf_f32.h"
#include "qimu/quat_f32.h"

#include "cf_private.h"
#include "quat_f32_core.h"

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

/* C99 7.12 p3; avr-libc 2.0 has neither HUGE_VALF nor HUGE_VAL, only INFINITY (7.12 p4, a float
 * constant), which is the same value where float has infinities. */
#ifndef HUGE_VALF
#define HUGE_VALF INFINITY
#endif

/* Bias is declared valid once the rest-phase mean spans this many rest_tau_s. */
#define BIAS_VALID_TAUS 0.5f
/* At rest the gyro low-pass may deviate from the rest-phase mean by sqrt(this) rest_gyro. */
/* The rest detector's accel low-pass is kept in 1/ACC_REF_SCALE m/s^2 in 16 bits (rounding
 * leaves it within 0.03 m/s^2 of the mean at 1 kHz); a sample with an axis beyond ACC_REF_MAX
 * [m/s^2] (1.58 g, never at rest) is not still. */
#define ACC_REF_SCALE   2048.0f
#define ACC_REF_MAX     15.5f
#define REST_MEAN_DEV2  (1.0f / 256.0f)
#define REST_BIAS_BAND2 0.375f
/* Squared norms below this are treated as zero input [unit^2]. */
#define TINY2 1e-12f
/* Input bounds (cf_config.h, "Input range"): an accelerometer or magnetometer sample beyond its
 * bound is skipped before any arithmetic that could overflow. A squared norm up to the square
 * of a bound implies that every axis is within it, so the common case is decided by the norm
 * test the update makes anyway. The heading path tests the earth-frame field, whose norm
 * may exceed |m| by 1e-5 relative (|q| within 1e-5 of 1): MAG_FAST2 leaves that margin. */
#define ACCEL_LIM2 (QIMU_CF_ACCEL_LIMIT_M_S2 * QIMU_CF_ACCEL_LIMIT_M_S2)
#define MAG_FAST2  (0.999f * QIMU_CF_MAG_LIMIT_UT * QIMU_CF_MAG_LIMIT_UT)
/* Below this squared half-angle [rad^2] the fourth-order terms of the exponential map's series
 * (t^4/24, t^4/120) are below 2^-26, a quarter unit in the last place of values just below 1,
 * so the second-order series gives the same floats but for a rare last-bit rounding. */
#define EXP_SERIES2_MAX2 5.9e-4f
/* Above this squared half-angle [rad^2] the exponential map uses sinf/cosf (cold path). */
#define EXP_SERIES_MAX2 0.0625f

static const float SQRT1_2 = 0.70710678f;

/* a * b + c. Where the target has a fused multiply-add (C99's FP_FAST_FMAF; GCC and Clang
 * also predefine __FP_FAST_FMAF, e.g. for the Cortex-M4F's VFMA), one instruction and one
 * rounding; elsewhere the same expression in two (bit for bit what a * b + c gives). */
#if defined(FP_FAST_FMAF) || defined(__FP_FAST_FMAF)
#define MADD(a, b, c) fmaf((a), (b), (c))
#else
#define MADD(a, b, c) ((a) * (b) + (c))
#endif
/* x^2 + y^2 + z^2, in the order ((x x + y y) + z z). */
#define NORM2(x, y, z) MADD((z), (z), MADD((y), (y), (x) * (x)))
/* a . b for the components (ax, ay, az) and (bx, by, bz), in the order of NORM2. */
#define DOT3(ax, ay, az, bx, by, bz) MADD((az), (bz), MADD((ay), (by), (ax) * (bx)))

/* The hot path (update) keeps its arithmetic inline instead of calling the quaternion core:
 * the cost target (about 220 instructions per update on Cortex-M4F) leaves no room for calls
 * that pass structs and recompute products that the update shares (the nine products of R(q)
 * serve the tilt, the heading and the rest test). Everything else uses quat_f32. */

/* q_fe: internal ENU -> configured earth frame. NED is a half turn about (1,1,0)/sqrt2, NWU a
 * quarter turn about z (east becomes -y). */
static qimu_quat_f32 frame_quat(uint16_t bits)
{
    qimu_quat_f32 q = {1.0f, 0.0f, 0.0f, 0.0f};
    unsigned frame = (bits & FRAME_MASK) >> FRAME_SHIFT;
    if (frame == (unsigned)QIMU_EARTH_NED) {
        q.w = 0.0f;
        q.x = SQRT1_2;
        q.y = SQRT1_2;
    } else if (frame == (unsigned)QIMU_EARTH_NWU) {
        q.w = SQRT1_2;
        q.z = -SQRT1_2;
    }
    return q;
}

static uint16_t sat_inc(uint16_t n)
{
    return (uint16_t)(n < 0xFFFFu ? n + 1u : n);
}

/* How far the accelerometer reads gravity alone, from its norm (Valenti et al. 2015, "Keeping a
 * Good Attitude", Sensors 15(8), eq. (60): a gain factor 1 below one magnitude error, falling
 * linearly to 0 at a second): 1 while |a|^2 is within GRAVITY_TOL1 of g^2, 0 beyond
 * GRAVITY_TOL2. */
static float gravity_weight(float a2)
{
    const float g2 = QIMU_STANDARD_GRAVITY_M_S2 * QIMU_STANDARD_GRAVITY_M_S2;
    float e = fabsf(a2 - g2) * (1.0f / g2);
    float w = (GRAVITY_TOL2 - e) * (1.0f / (GRAVITY_TOL2 - GRAVITY_TOL1));
    return w >= 1.0f ? 1.0f : (w > 0.0f ? w : 0.0f);
}

/* The start-up gain of a sample re-converging after an over-range (docs/filter.md, "Gyro over
 * range"): k->fast weighted by gravity_weight(); the sample counts its weighted share of the
 * start-up time (advance_startup() adds the whole step to t_startup: the rest is taken off
 * here). */
COLD static float recovery_gain(qimu_cf_f32 *cf, const qimu_cf_gains_f32 *k, float a2, float hdt)
{
    float w = gravity_weight(a2);
    cf->t_startup -= (1.0f - w) * (hdt + hdt);
    return k->fast * w;
}

/* x == +0 by its bits: one integer test where a float compare takes three instructions (for a
 * timer that is +0 or positive). */
static int float_is_zero(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u == 0u;
}

static float clampf(float x, float lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

/* a2 > TINY2 and a2 <= ACCEL_LIM2 for a squared norm a2 >= 0 (so also not NaN or Inf), in one
 * unsigned comparison of the bit patterns: non-negative floats order as their bits do. */
static int accel_usable(float x)
{
    uint32_t u, lo, hi;
    const float tiny = TINY2, big = ACCEL_LIM2;
    memcpy(&u, &x, sizeof u);
    memcpy(&lo, &tiny, sizeof lo);
    memcpy(&hi, &big, sizeof hi);
    return u - lo - 1u < hi - lo;
}

/* Every axis of a magnetometer sample finite and within QIMU_CF_MAG_LIMIT_UT (beyond any
 * magnetometer's full scale: a glitch, which is skipped rather than saturated). */
static int mag_in_range(const qimu_vec3_f32 *m)
{
    const float lim = QIMU_CF_MAG_LIMIT_UT;
    return fabsf(m->x) <= lim && fabsf(m->y) <= lim && fabsf(m->z) <= lim;
}

/* A non-negative finite float kept in 16 bits: its upper half, rounded to nearest (8
 * significant bits); from_b16 is exact. Used for the time limits tested off the hot path. */
NOINLINE static uint16_t to_b16(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    u += 0x7FFFu + ((u >> 16) & 1u);
    return (uint16_t)(u >> 16);
}

static float from_b16(uint16_t b)
{
    uint32_t u = (uint32_t)b << 16;
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

int qimu_cf_init_f32(qimu_cf_f32 *cf, const qimu_cf_config_f32 *c)
{
    const float pi = 3.14159265f;
    qimu_cf_gains_f32 k;
    float mag_dt_s;
    if (qimu_cf_gains_at_rate_f32(c, &k, &mag_dt_s) != QIMU_CF_OK) {
        return QIMU_CF_BAD_CONFIG;
    }
    cf->align = qimu_quat_normalize_f32(c->alignment);
    cf->gain = k;
    cf->rest_gyro2 = c->rest_gyro_rad_s * c->rest_gyro_rad_s;
    cf->rest_accel2_b16 = to_b16(c->rest_accel_m_s2 * c->rest_accel_m_s2);
    cf->rest_time_b16 = to_b16(c->rest_time_s);
    cf->bias_limit2 = c->bias_limit_rad_s * c->bias_limit_rad_s;
    /* The low-passed horizontal specific force may reach g sin(accel_reject_rad) [m/s^2]. */
    {
        float lim = QIMU_STANDARD_GRAVITY_M_S2 * sinf(c->accel_reject_rad);
        cf->accel_lim2 = c->accel_reject_rad < 0.5f * pi ? lim * lim : HUGE_VALF;
    }
    cf->accel_recovery_b16 = to_b16(c->accel_recovery_s);
    cf->mag_tol2 = c->mag_tol * c->mag_tol;
    cf->mag_reject_max_b16 = to_b16(c->mag_reject_max_s);
    /* QIMU_CF_GYRO_LIMIT_RAD_S stands for an unknown full scale: beyond any gyro's. */
    {
        float fs = c->gyro_range_rad_s > 0.0f ? c->gyro_range_rad_s : QIMU_CF_GYRO_LIMIT_RAD_S;
        float r = OVERRANGE_FRACTION * fs;
        cf->gyro_range2 = r * r;
    }
    cf->max_gap_s = c->max_gap_s;
    cf->mag_dt_b16 = to_b16(mag_dt_s);
    cf->bias.x = cf->bias.y = cf->bias.z = 0.0f;
    cf->t_bias_age = 0.0f;
    cf->bits = (uint16_t)((unsigned)c->earth_frame << FRAME_SHIFT);
    qimu_cf_reset_f32(cf);
    return QIMU_CF_OK;
}

void qimu_cf_reset_f32(qimu_cf_f32 *cf)
{
    cf->q.w = 1.0f;
    cf->q.x = cf->q.y = cf->q.z = 0.0f;
    cf->gyro_lp.x = cf->gyro_lp.y = cf->gyro_lp.z = 0.0f;
    cf->mag_ref_h = cf->mag_ref_z = 0.0f;
    cf->acc_lp_x = cf->acc_lp_y = 0.0f;
    cf->t_startup = cf->t_rest = cf->t_accel_rej = cf->t_mag_rej = 0.0f;
    cf->skipped.samples = cf->skipped.accel = cf->skipped.mag = 0;
    cf->bits =
        (uint16_t)((cf->bits & (FRAME_MASK | QIMU_CF_FLAG_BIAS_VALID)) | QIMU_CF_FLAG_INITIALIZING);
}

/* The first update (init_from(), init_heading(), snap_heading()) normalizes, multiplies and
 * rotates: with the core's arithmetic in the core's order, inline, so that the results are
 * quat_f32's bit for bit without the calls and their library sqrtf (docs/filter.md, "Cost").
 * unit_quat() is qimu_quat_normalize_f32() in place, in its common range (|q|^2 in [2^-100,
 * FLT_MAX]), which it calls outside that range; unit_quat_in_range() is that range's arithmetic
 * alone, for a q the caller knows to be in it. */
static INLINE void unit_quat_in_range(qimu_quat_f32 *q)
{
    float n2 = q->w * q->w + q->x * q->x + q->y * q->y + q->z * q->z;
    float s = 1.0f / sqrtf(fabsf(n2)); /* (n2 > 0: fabsf lets the compiler see it) */
    q->w *= s;
    q->x *= s;
    q->y *= s;
    q->z *= s;
}

static INLINE void unit_quat(qimu_quat_f32 *q)
{
    float n2 = q->w * q->w + q->x * q->x + q->y * q->y + q->z * q->z;
    if (!(n2 >= 0x1p-100f && n2 <= FLT_MAX)) {
        *q = qimu_quat_normalize_f32(*q);
        return;
    }
    unit_quat_in_range(q);
}

/* qimu_quat_rotate_f32(): v + w t + u x t with t = 2 (u x v). */
static INLINE qimu_vec3_f32 rotate_vec(qimu_quat_f32 q, const qimu_vec3_f32 *v)
{
    float tx = (q.y * v->z - q.z * v->y) * 2.0f, ty = (q.z * v->x - q.x * v->z) * 2.0f;
    float tz = (q.x * v->y - q.y * v->x) * 2.0f;
    qimu_vec3_f32 r = {(v->x + tx * q.w) + (q.y * tz - q.z * ty),
                       (v->y + ty * q.w) + (q.z * tx - q.x * tz),
                       (v->z + tz * q.w) + (q.x * ty - q.y * tx)};
    return r;
}

/* Rotate the state about the internal vertical so that the horizontal field (mx_e, my_e) in
 * ENU points north (+y), and learn the field reference m (horizontal and vertical components in
 * the earth frame) there; the heading is then known (STATE_HEADING). The half-angle quaternion
 * (1 + c, 0, 0, s), normalized, is the rotation by atan2(s, c) without a trigonometric call
 * (c = my_e / h, s = mx_e / h). qz is in the core's common range, so it is normalized without
 * the range test: h^2 is in (1e-12, 3 QIMU_CF_MAG_LIMIT_UT^2] (the callers' tests), so |qz|^2 is
 * in [1e-24, 5 h^2] (w above 1e-6 h, else qz = (0, 0, 0, 1)). The product keeps the test
 * (|q|^2 is near 1 there too, but without it the update's own frame measured 8 bytes more). */
NOINLINE static void snap_heading(qimu_cf_f32 *cf, float mx_e, float my_e, float h,
                                  const qimu_vec3_f32 *m)
{
    qimu_quat_f32 qz = {h + my_e, 0.0f, 0.0f, mx_e};
    if (!(qz.w > 1e-6f * h)) {
        qz.w = 0.0f;
        qz.z = 1.0f;
    }
    unit_quat_in_range(&qz);
    cf->q = quat_mul_core_f32(qz, cf->q); /* qimu_quat_mul_f32(), inline */
    unit_quat(&cf->q);
    qimu_vec3_f32 me = rotate_vec(cf->q, m);
    cf->mag_ref_h = sqrtf(fabsf(me.x * me.x + me.y * me.y));
    cf->mag_ref_z = me.z;
    cf->t_mag_rej = 0.0f;
    cf->bits |= STATE_HEADING;
}

/* First valid accelerometer sample: the shortest rotation taking the measured up to +z
 * (normalize(1 + a.z, a.y, -a.x, 0) for unit a). */
NOINLINE static void init_from(qimu_cf_f32 *cf, float ax, float ay, float az, float na)
{
    qimu_quat_f32 q = {1.0f + az * na, ay * na, -ax * na, 0.0f};
    if (az < 0.0f) {
        /* Near upside down 1 + a.z cancels: the same rotation, from 1 + a.z = (a.x^2 + a.y^2) /
         * (1 - a.z), scaled by 1 - a.z (so that both branches give one rotation, and the two
         * arithmetics never take different headings at a.z = 0). Exactly upside down, any
         * half turn about a horizontal axis takes -z to +z: the one about x. */
        float hx = ax * na, hy = ay * na, s = 1.0f - az * na;
        q.w = hx * hx + hy * hy;
        q.x = q.w > 0.0f ? hy * s : 1.0f; /* (then h = 0, and q.y below is 0 as well) */
        q.y = -hx * s;
    }
    unit_quat(&q);
    cf->q = q;
    cf->bits |= STATE_INIT;
    cf->t_startup = 0.0f;
}

/* With a valid magnetometer sample at the first accelerometer sample, the heading then points
 * the horizontal field north (a call of its own after init_from(), so that the 6D first update
 * does not carry its stack). */
NOINLINE static void init_heading(qimu_cf_f32 *cf, const qimu_vec3_f32 *m)
{
    qimu_vec3_f32 me = rotate_vec(cf->q, m);
    float h2 = me.x * me.x + me.y * me.y;
    if (h2 > TINY2 && isfinite(h2)) {
        snap_heading(cf, me.x, me.y, sqrtf(fabsf(h2)), m); /* (a tail call) */
    }
}

/* cos|t| and sin|t| / |t| beyond the series range (gaps and extreme rates only): the angle
 * halved n times into the fourth-order range, then doubled back with cos 2a = cos^2 a -
 * sin^2 a and sin(2a) / (2a) = (sin a / a) cos a; the truncation error (below 1e-8) grows by
 * at most 2^n, and the norm of the result is restored by one Newton step. The input bounds
 * (QIMU_CF_GYRO_LIMIT_RAD_S, bias limit and max_gap_s, QIMU_CF_MAX_GAP_LIMIT_S) keep the
 * half-angle below 2000 rad, so n <= 13; the loop is bounded regardless. */
COLD static void exp_large(float t2, float *c, float *s)
{
    unsigned n = 0;
    while (t2 > EXP_SERIES_MAX2 && n < 64u) {
        t2 *= 0.25f;
        n++;
    }
    float cu = MADD(t2, MADD(t2, 1.0f / 24.0f, -0.5f), 1.0f);
    float su = MADD(t2, MADD(t2, 1.0f / 120.0f, -1.0f / 6.0f), 1.0f);
    while (n-- > 0u) {
        float c2 = MADD(cu, cu, -(su * su) * t2);
        su *= cu;
        cu = c2;
        t2 *= 4.0f;
    }
    /* The doubling lets |exp|^2 = c^2 + s^2 t^2 drift from 1 by up to 2^n ulp: one Newton step. */
    float k = MADD(-0.5f, MADD(cu, cu, su * su * t2), 1.5f);
    *c = cu * k;
    *s = su * k;
}

/* q <- k q * exp(theta), theta = half the rotation vector (docs/filter.md, "Propagation"),
 * with k = (3 - |q|^2) / 2 from the caller (n2 = |q|^2): one Newton step of 1/|q| about 1,
 * folded into the exponential's two scalars. Series of cos|t| and sin|t|/|t|: second order
 * while the fourth-order terms are below float resolution (|t| <= 0.024, e.g. 4.8 rad/s at
 * 100 Hz), fourth order up to |t| = 0.25 (truncation below 1e-8). */
static void integrate(qimu_quat_f32 *q, float n2, float tx, float ty, float tz)
{
    float t2 = NORM2(tx, ty, tz);
    float k = MADD(-0.5f, n2, 1.5f);
    float c, s;
    if (t2 <= EXP_SERIES2_MAX2) {
        c = MADD(t2, -0.5f, 1.0f);
        s = MADD(t2, -1.0f / 6.0f, 1.0f);
    } else if (t2 <= EXP_SERIES_MAX2) {
        c = MADD(t2, MADD(t2, 1.0f / 24.0f, -0.5f), 1.0f);
        s = MADD(t2, MADD(t2, 1.0f / 120.0f, -1.0f / 6.0f), 1.0f);
    } else {
        exp_large(t2, &c, &s);
    }
    c *= k;
    s *= k;
    tx *= s;
    ty *= s;
    tz *= s;
    float w = q->w, x = q->x, y = q->y, z = q->z;
    q->w = MADD(-z, tz, MADD(-y, ty, MADD(-x, tx, w * c)));
    q->x = MADD(-z, ty, MADD(y, tz, MADD(w, tx, x * c)));
    q->y = MADD(z, tx, MADD(-x, tz, MADD(w, ty, y * c)));
    q->z = MADD(-y, tx, MADD(x, ty, MADD(w, tz, z * c)));
}

/* q <- q exp(theta) for the half rotation vector theta = (gyro_lp - bias) hdt (cold: for
 * skipped samples; see skip_sample()). exp_large() rather than the core's
 * qimu_quat_integrate_gyro_f32(), whose sinf / cosf take the update's worst-case stack from
 * 392 to 856 bytes on Cortex-M4F (budget 493), and rather than integrate(), which inlined
 * twice no longer inlines into the update (+9 instructions per update). */
COLD static void hold_rotation(qimu_cf_f32 *cf, float hdt)
{
    float tx = (cf->gyro_lp.x - cf->bias.x) * hdt, ty = (cf->gyro_lp.y - cf->bias.y) * hdt;
    float tz = (cf->gyro_lp.z - cf->bias.z) * hdt, c, s;
    exp_large(NORM2(tx, ty, tz), &c, &s);
    qimu_quat_f32 e = {c, tx * s, ty * s, tz * s};
    cf->q = qimu_quat_mul_f32(cf->q, e); /* both unit: the update's Newton step keeps |q| */
}

/* Skip the whole sample: b holds DT_INVALID, BAD_GYRO or GAP (docs/filter.md, "Start-up, gaps,
 * over-range, bad input"). A sample skipped for a bad gyro reading spans dt_s, and the rotation
 * over it is not measured; left to the slow tilt correction, the tilt it loses would be learned
 * as gyro bias (1/100 of the lost angle per second with the default bias_tau_motion_s). So the
 * estimate is carried over it at the rest detector's gyro low-pass less the bias, the best
 * estimate of the rate there is (time constant rest_tau_s / 4: it carries a smooth motion, at
 * rest it is the bias), and such samples in a row are a gap once they span more than max_gap_s.
 * A sample skipped for a bad time step spans no time: the caller's next time step covers what
 * elapsed (a coarse clock gives 0 and then twice the period). While the filter runs (not
 * INITIALIZING) t_startup is free and times a run; every way into the start-up phase sets it
 * to zero. */
COLD static void skip_sample(qimu_cf_f32 *cf, uint16_t b, float dt_s)
{
    cf->skipped.samples = sat_inc(cf->skipped.samples);
    if ((b & QIMU_CF_FLAG_BAD_GYRO) && !(cf->bits & QIMU_CF_FLAG_INITIALIZING)) {
        int in_run = (cf->bits & QIMU_CF_FLAG_BAD_GYRO) != 0;
        float t = (in_run ? cf->t_startup : 0.0f) + dt_s;
        cf->t_startup = t;
        if (t > cf->max_gap_s) {
            b |= QIMU_CF_FLAG_GAP;
        } else if (cf->bits & STATE_INIT) {
            hold_rotation(cf, 0.5f * dt_s);
        }
    }
    if (b & QIMU_CF_FLAG_GAP) {
        b = (uint16_t)((b | QIMU_CF_FLAG_INITIALIZING) & ~QIMU_CF_FLAG_GYRO_OVERRANGE);
        cf->t_startup = 0.0f;
        cf->t_rest = 0.0f;
    } else {
        b |= (uint16_t)(cf->bits & (QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_AT_REST |
                                    QIMU_CF_FLAG_GYRO_OVERRANGE));
    }
    cf->bits = b;
}

/* A gyro sample that failed the update's combined test (|gyro|^2 below gyro_range2, the
 * over-range threshold squared): NaN/Inf skips the
 * sample (BAD_GYRO in the result), an axis at the threshold is over-range; out is the sample
 * saturated at QIMU_CF_GYRO_LIMIT_RAD_S.
 * - Over-range: the rotation beyond the full scale is lost, so the orientation is off by an
 *   unknown angle. The clipped rate is integrated and the start-up phase begins again (flagged
 *   GYRO_OVERRANGE until it ends), but its correction runs only on samples where the
 *   accelerometer reads gravity alone (gravity_only(): a swing's centripetal force would pull
 *   the tilt towards it, docs/filter.md, "Gyro over range"); the others are rejected and do not
 *   count towards startup_s. The bias is not learned meanwhile (start-up). */
COLD static uint16_t check_gyro(qimu_cf_f32 *cf, const qimu_vec3_f32 *g, uint16_t b, float out[3],
                                float dt_s)
{
    const float v[3] = {g->x, g->y, g->z};
    float lim = sqrtf(cf->gyro_range2);
    int over = 0;
    /* (a sum beyond the float range, |g| near 1e38, counts as non-finite too) */
    if (!isfinite(v[0] + v[1] + v[2])) {
        b |= QIMU_CF_FLAG_BAD_GYRO;
        skip_sample(cf, b, dt_s);
        return b;
    }
    for (unsigned i = 0; i < 3u; i++) {
        over |= fabsf(v[i]) >= lim;
        out[i] = clampf(v[i], QIMU_CF_GYRO_LIMIT_RAD_S);
    }
    if (over) {
        cf->t_startup = 0.0f;
        b |= QIMU_CF_FLAG_GYRO_OVERRANGE | QIMU_CF_FLAG_INITIALIZING;
    }
    return b;
}

/* The exact magnetometer sample test, for a sample that failed the hot path's test on the
 * earth-frame field: every axis finite and within QIMU_CF_MAG_LIMIT_UT (beyond any
 * magnetometer's full scale: a glitch, skipped), the field nonzero with a horizontal part. */
COLD static int mag_usable(const qimu_vec3_f32 *m, float h2)
{
    float m2 = m->x * m->x + m->y * m->y + m->z * m->z;
    return mag_in_range(m) && m2 > TINY2 && h2 > TINY2;
}

/* The per-axis clamp to the bias limit (sqrt of its exact square is the limit itself). */
COLD static void clamp_bias(qimu_cf_f32 *cf, const qimu_vec3_f32 *b)
{
    float lim = sqrtf(cf->bias_limit2);
    cf->bias.x = clampf(b->x, lim);
    cf->bias.y = clampf(b->y, lim);
    cf->bias.z = clampf(b->z, lim);
}

/* At rest the gyro reads its bias: the mean of the detector low-pass lp over the rest phase so
 * far, t_in (gain dt / t_in), over at most the last rest_tau_s (from the start when a confirmed
 * valid estimate continues); the bias b becomes it. BIAS_VALID once the mean spans
 * BIAS_VALID_TAUS rest_tau_s. Returns the flags. */
static INLINE unsigned rest_mean(qimu_cf_f32 *cf, const qimu_cf_gains_f32 *k, float t_in, float lx,
                                 float ly, float lz, float *bx, float *by, float *bz, unsigned bits)
{
    float dt = k->half_dt_s + k->half_dt_s, dt_s = cf->gain.half_dt_s + cf->gain.half_dt_s;
    float tk = t_in * cf->gain.rest; /* REST_LP_RATIO t_in / rest_tau_s, times dt_s */
    float kb = tk > REST_LP_RATIO * dt_s ? (1.0f / REST_LP_RATIO) * k->rest : dt / t_in;
    cf->t_bias_age = 0.0f;
    bits |= QIMU_CF_FLAG_AT_REST;
    *bx = MADD(kb, lx - *bx, *bx);
    *by = MADD(kb, ly - *by, *by);
    *bz = MADD(kb, lz - *bz, *bz);
    if (tk >= (REST_LP_RATIO * BIAS_VALID_TAUS) * dt_s) {
        bits |= QIMU_CF_FLAG_BIAS_VALID;
    }
    return bits;
}

/* The accelerometer low-pass r + k e in 1/ACC_REF_SCALE m/s^2, rounded half away from zero to
 * 16 bits, as acc_ref_saturated() rounds it (x + 0.5 or x - 0.5 truncated, exact for
 * |x| < 2^22), here from n = trunc(2 x), exact (one fixed-point conversion on a VFPv3+ FPU):
 * floor((n + 1) / 2) for n >= 0, floor(n / 2) for n < 0 (one arithmetic shift; no negative value
 * is shifted, as in fix_core.h). Unsaturated: the caller has |a| < ACC_REF_MAX on every axis and
 * |r| <= 32767 / ACC_REF_SCALE, so r + k e (0 <= k <= 1, one rounding) stays below
 * 32767.5 / ACC_REF_SCALE. */
static INLINE int16_t acc_ref_q11(float v)
{
    int32_t m = (int32_t)(v * (2.0f * ACC_REF_SCALE));
    m += m >= 0;
    return (int16_t)(m < 0 ? ~(~m >> 1) : m >> 1);
}

/* The low-pass r_i + k (a_i - r_i) saturated to the 16 bits it is kept in (as cf_q30), for a
 * sample with |a|^2 of at least ACC_REF_MAX^2 (an axis beyond ACC_REF_MAX, not still anyway,
 * may take it there: a first still sample of 2 g, say); returns whether every axis is below
 * ACC_REF_MAX. */
COLD static int acc_ref_saturated(qimu_cf_f32 *cf, float kr, const float a[3], const float r[3])
{
    int ok = 1;
    for (unsigned i = 0; i < 3u; i++) {
        float v = clampf(MADD(kr, a[i] - r[i], r[i]) * ACC_REF_SCALE, 32767.0f);
        cf->acc_ref[i] = (int16_t)(v < 0.0f ? v - 0.5f : v + 0.5f);
        if (!(fabsf(a[i]) < ACC_REF_MAX)) {
            ok = 0;
        }
    }
    return ok;
}

/* Still for this sample: the rest phase (docs/filter.md, "Rest" and "Gyro bias"); (lx, ly, lz)
 * is the gyro low-pass, a2 = |a|^2, (*bx, *by, *bz) the bias in and out, prev the flags the
 * update started with. Inlined into the update (no call, nothing spilled around it), with the
 * per-axis limits tested on the squared norms first. */
static INLINE unsigned at_rest(qimu_cf_f32 *cf, float ax, float ay, float az, float a2, float lx,
                               float ly, float lz, const qimu_cf_gains_f32 *k, unsigned prev,
                               float *bx, float *by, float *bz, unsigned bits)
{
    float t = cf->t_rest, rest_time = from_b16(cf->rest_time_b16);
    float dt = k->half_dt_s + k->half_dt_s, dt_s = cf->gain.half_dt_s + cf->gain.half_dt_s;
    float kr = k->rest;
    cf->t_bias_age += dt; /* the rest-phase mean sets it to 0 */
    if (!accel_usable(a2)) {
        /* A bad accelerometer sample leaves the rest timer as it is: one glitch neither
         * declares nor ends a rest. */
        return bits | (prev & QIMU_CF_FLAG_AT_REST);
    }
    /* The accelerometer close to its low-pass in the sensor frame (VQF's rest test), which
     * neither a gyro bias nor the estimate's tilt can disturb. The low-pass starts at the first
     * sample the gyro is still; it is kept in 16 bits (ACC_REF_SCALE). */
    float rx = ax, ry = ay, rz = az;
    if (t > 0.0f) {
        rx = (float)cf->acc_ref[0] / ACC_REF_SCALE; /* (exact: one fixed-point conversion) */
        ry = (float)cf->acc_ref[1] / ACC_REF_SCALE;
        rz = (float)cf->acc_ref[2] / ACC_REF_SCALE;
    }
    float ex = ax - rx, ey = ay - ry, ez = az - rz;
    float d2 = NORM2(ex, ey, ez);
    /* A rate beyond the bias limit cannot be bias: a steady rotation, never rest (VQF's bias
     * clip test); an axis beyond ACC_REF_MAX is never still either. Both per axis, decided
     * by the squared norms where they can be: |lp|^2 within the limit squared implies every
     * lp_i^2 within it, |a|^2 below ACC_REF_MAX^2 every |a_i| below ACC_REF_MAX (rounding is
     * monotonic). */
    float lim2 = cf->bias_limit2;
    int ok = NORM2(lx, ly, lz) <= lim2 || (lx * lx <= lim2 && ly * ly <= lim2 && lz * lz <= lim2);
    if (LIKELY(a2 < ACC_REF_MAX * ACC_REF_MAX)) {
        cf->acc_ref[0] = acc_ref_q11(MADD(kr, ex, rx));
        cf->acc_ref[1] = acc_ref_q11(MADD(kr, ey, ry));
        cf->acc_ref[2] = acc_ref_q11(MADD(kr, ez, rz));
    } else {
        const float a[3] = {ax, ay, az}, r[3] = {rx, ry, rz};
        ok &= acc_ref_saturated(cf, kr, a, r);
    }
    if (!ok) {
        d2 = HUGE_VALF;
    }
    if (!(d2 < from_b16(cf->rest_accel2_b16))) {
        cf->t_rest = 0.0f;
        return bits;
    }
    if (t >= rest_time || t + dt >= rest_time) {
        /* Already at rest: the gyro low-pass must stay close to the rest-phase mean, which
         * ends the rest phase early in a slow start of motion (tested from the sample that
         * declares it on: not before, so the timing phase skips it). */
        int near = NORM2(lx - *bx, ly - *by, lz - *bz) < REST_MEAN_DEV2 * cf->rest_gyro2;
        if (t >= rest_time) {
            if (!near) {
                cf->t_rest = 0.0f;
                return bits;
            }
        } else {
            t = rest_time - dt; /* rest declared now: the mean starts with this sample alone */
            float drift = BIAS_DRIFT_RAD_S2 * cf->t_bias_age;
            if ((bits & QIMU_CF_FLAG_BIAS_VALID) && !near &&
                !(NORM2(lx - *bx, ly - *by, lz - *bz) <
                  MADD(REST_MEAN_DEV2, cf->rest_gyro2, drift * drift))) {
                /* further from a valid bias than it can have drifted since the rest-phase mean
                 * last ran (the mean's band and the drift added in quadrature): a slow turn
                 * (docs/filter.md, "Slow turns") */
                cf->t_rest = 0.0f;
                return bits;
            }
            if ((bits & QIMU_CF_FLAG_BIAS_VALID) && near) {
                /* A valid estimate that the low-pass confirms counts as a mean over
                 * rest_tau_s (the window of the exponential mean it came from): the rest
                 * continues that mean (gain dt / rest_tau_s) instead of restarting it, so a
                 * short rest refines the bias rather than replacing it with the mean of its
                 * last half second (as a Kalman update weighs a measurement against the prior;
                 * cf. VQF's rest-phase bias update). Once per rest: the division is off the
                 * hot path. */
                t += (REST_LP_RATIO * dt_s) / cf->gain.rest; /* + rest_tau_s */
            }
        }
    }
    t += dt;
    cf->t_rest = t;
    return t >= rest_time ? rest_mean(cf, k, t - rest_time + dt, lx, ly, lz, bx, by, bz, bits)
                          : bits;
}

/* The gains of a time step dt that is not the configured one: the per-sample gains scaled by
 * dt / dt_s (exact for dt = dt_s) and limited as at init. */
static float minf(float a, float b)
{
    return a < b ? a : b;
}

/* The time one magnetometer sample spans: 1 / mag_rate_hz, or this sample's dt. */
COLD static float mag_interval(const qimu_cf_f32 *cf, float hdt)
{
    return cf->mag_dt_b16 != 0u ? from_b16(cf->mag_dt_b16) : hdt + hdt;
}

/* A long time step (LONG_STEP_S, cf_private.h): once the filter runs, the start-up phase
 * begins with this sample (docs/filter.md, "Timing faults"). */
COLD static void long_step(qimu_cf_f32 *cf)
{
    if (cf->bits & STATE_INIT) {
        cf->t_startup = 0.0f;
        cf->bits |= QIMU_CF_FLAG_INITIALIZING;
    }
}

COLD static void gains_for(const qimu_cf_f32 *cf, float dt, qimu_cf_gains_f32 *k)
{
    float r = dt / (cf->gain.half_dt_s + cf->gain.half_dt_s);
    float ka = cf->gain.accel * r;
    k->half_dt_s = 0.5f * dt;
    k->accel = minf(ka, GAIN_MAX);
    /* (per magnetometer interval with mag_rate_hz: scaled as the others, 1 on average) */
    k->mag = minf(cf->gain.mag * r, 0.5f * GAIN_MAX);
    k->fast = minf(cf->gain.fast * r, GAIN_MAX);
    /* relative to the tilt gain: (2 / tau_bias) exactly while that gain is not limited (no
     * quotient of two tiny gains: dt may be as short as QIMU_CF_DT_MIN_S) */
    k->bias = ka > GAIN_MAX ? cf->gain.bias * ((1.0f / GAIN_MAX) * ka) : cf->gain.bias;
    k->rest = minf(cf->gain.rest * r, 1.0f);
}

/* Rest detector (docs/filter.md, "Rest"), gyro part: the gyro close to its low-pass; once the
 * bias is known, a slow steady rotation (close to its own low-pass) is not rest either. The
 * accelerometer part and the timer are in at_rest(). */
static INLINE int detect_rest(qimu_cf_f32 *cf, const qimu_cf_gains_f32 *k, float gx, float gy,
                              float gz, float bx, float by, float bz, unsigned bits)
{
    float kd = k->rest;
    float dx = gx - cf->gyro_lp.x, dy = gy - cf->gyro_lp.y, dz = gz - cf->gyro_lp.z;
    cf->gyro_lp.x = MADD(kd, dx, cf->gyro_lp.x);
    cf->gyro_lp.y = MADD(kd, dy, cf->gyro_lp.y);
    cf->gyro_lp.z = MADD(kd, dz, cf->gyro_lp.z);
    int still = NORM2(dx, dy, dz) < cf->rest_gyro2;
    if (still && (bits & QIMU_CF_FLAG_BIAS_VALID)) {
        float ux = gx - bx, uy = gy - by, uz = gz - bz;
        still = NORM2(ux, uy, uz) < REST_BIAS_BAND2 * cf->rest_gyro2;
    }
    return still;
}

/* The bias-corrected gyro u over half the step plus the half correction c: one exact
 * exponential-map step (docs/filter.md, "Propagation"). */
static INLINE void propagate(qimu_cf_f32 *cf, float n2, float ux, float uy, float uz, float hdt,
                             float cx, float cy, float cz)
{
    integrate(&cf->q, n2, MADD(ux, hdt, cx), MADD(uy, hdt, cy), MADD(uz, hdt, cz));
}

/* The start-up phase ends at t >= startup_s = STARTUP_TAUS dt_s / gain.fast (that sample is
 * no longer flagged). Returns the flags. */
static INLINE unsigned advance_startup(qimu_cf_f32 *cf, int fast, float hdt, unsigned bits)
{
    if (fast) {
        float t = cf->t_startup + (hdt + hdt);
        if (!(t * cf->gain.fast < (2.0f * STARTUP_TAUS) * cf->gain.half_dt_s)) {
            t = 0.0f;
            bits &= ~(unsigned)(QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_GYRO_OVERRANGE);
        }
        cf->t_startup = t;
    }
    return bits;
}

/* At rest the rest phase's mean becomes the bias (at_rest()); in motion the rest timer is
 * reset. Then the per-axis clamp to the bias limit: |b|^2 below limit^2 implies every axis is
 * inside (rounding is monotonic), so the clamp itself runs only when it can change b. The bias
 * (*bx, *by, *bz) is written back to the object here. Returns the flags. */
static INLINE unsigned rest_and_bias(qimu_cf_f32 *cf, float ax, float ay, float az, float a2,
                                     const qimu_cf_gains_f32 *k, int still, unsigned prev,
                                     unsigned bits, float *bx, float *by, float *bz)
{
    if (LIKELY(!still)) {
        cf->t_rest = 0.0f;
        /* (at_rest() steps the age of a still sample: one step here before the branch would
         * cost the update 8 bytes of stack on Cortex-M4F) */
        cf->t_bias_age += k->half_dt_s + k->half_dt_s;
    } else {
        bits = at_rest(cf, ax, ay, az, a2, cf->gyro_lp.x, cf->gyro_lp.y, cf->gyro_lp.z, k, prev, bx,
                       by, bz, bits);
    }
    if (NORM2(*bx, *by, *bz) < cf->bias_limit2) {
        cf->bias.x = *bx;
        cf->bias.y = *by;
        cf->bias.z = *bz;
    } else {
        qimu_vec3_f32 b = {*bx, *by, *bz};
        clamp_bias(cf, &b);
        *bx = cf->bias.x;
        *by = cf->bias.y;
        *bz = cf->bias.z;
    }
    return bits;
}

/* R(q_es): rows r1 (east), r2 (north) in sensor axes, the products that make the third row
 * (up) for the heading correction, and n2 = |q|^2 from the same products, for the
 * normalization folded into the propagation. The doubled components make the products 2 x y
 * etc. directly (exact: scaling by 2 does not round). */
typedef struct {
    float r1x, r1y, r1z, r2x, r2y, r2z;
    float xx, yy, xz, yz, wx, wy, n2;
} cf_rows;

static INLINE cf_rows rotation_rows(const qimu_cf_f32 *cf)
{
    cf_rows r;
    float w = cf->q.w, x = cf->q.x, y = cf->q.y, z = cf->q.z;
    float x2 = x + x, y2 = y + y, z2 = z + z;
    float xx = x * x2, yy = y * y2, zz = z * z2, xy = x * y2, xz = x * z2, yz = y * z2;
    float wx = w * x2, wy = w * y2, wz = w * z2;
    float yyzz = yy + zz;
    r.r1x = 1.0f - yyzz;
    r.r1y = xy - wz;
    r.r1z = xz + wy;
    r.r2x = xy + wz;
    r.r2y = 1.0f - (xx + zz);
    r.r2z = yz - wx;
    r.xx = xx;
    r.yy = yy;
    r.xz = xz;
    r.yz = yz;
    r.wx = wx;
    r.wy = wy;
    r.n2 = MADD(w, w, 0.5f * (xx + yyzz));
    return r;
}

/* Tilt correction (docs/filter.md, item 2, eqs. (3)-(5)) with gain k2 (start-up or running):
 * adds half the correction rotation to (*cx, *cy, *cz) and, in motion, moves the bias
 * (*bx, *by, *bz). Returns the flags.
 * - The specific force in the earth frame of the estimate; its horizontal part, low-passed, is
 *   the tilt innovation. Not normalized per sample: averaging raw vectors cancels zero-mean
 *   accelerations, averaging unit vectors does not.
 * - Acceleration disturbance (docs/filter.md, "Acceleration disturbance"): the low-passed
 *   innovation, not a single sample, is compared with the threshold, so the average stays
 *   unbiased; the correction pauses at most accel_recovery_s. Hysteresis: once paused, it
 *   resumes only below half the threshold, so the low-pass has shed most of the disturbance
 *   it averaged before it drives the correction again.
 * - The correction: (f_y, -f_x, 0) / g in the earth frame, rotated into sensor axes, times the
 *   half gain (the gain scales f first).
 * - In motion the bias follows the negative correction rate, low-passed (an integral term as
 *   in Mahony et al. 2008's explicit complementary filter): b' = -(2 / tau_bias) (c / dt),
 *   the gain relative to the correction.
 * - A bad accelerometer sample: still stays the gyro's verdict (at_rest() keeps the rest timer
 *   for it). */
static INLINE unsigned correct_tilt(qimu_cf_f32 *cf, const qimu_cf_gains_f32 *k, const cf_rows *r,
                                    float ax, float ay, float az, float a2, int fast, float k2,
                                    float hdt, unsigned was_rej, unsigned bits, float *cx,
                                    float *cy, float *cz, float *bx, float *by, float *bz)
{
    if (accel_usable(a2)) { /* nonzero, |a| within QIMU_CF_ACCEL_LIMIT_M_S2 */
        float aex = DOT3(r->r1x, r->r1y, r->r1z, ax, ay, az);
        float aey = DOT3(r->r2x, r->r2y, r->r2z, ax, ay, az);
        float ddx = aex - cf->acc_lp_x, ddy = aey - cf->acc_lp_y;
        float k1 = 2.0f * k2;
        float fx = MADD(k1, ddx, cf->acc_lp_x);
        float fy = MADD(k1, ddy, cf->acc_lp_y);
        cf->acc_lp_x = fx;
        cf->acc_lp_y = fy;
        float lim2 = was_rej ? 0.25f * cf->accel_lim2 : cf->accel_lim2;
        int run = fast || MADD(fy, fy, fx * fx) <= lim2;
        if (run) {
            /* the rejection time is a budget, earned back at the rate it is spent */
            if (!LIKELY(float_is_zero(cf->t_accel_rej))) {
                float tr = cf->t_accel_rej - (hdt + hdt);
                cf->t_accel_rej = tr > 0.0f && !fast ? tr : 0.0f; /* (none after start-up) */
            }
        } else {
            cf->t_accel_rej += hdt + hdt;
            run = cf->t_accel_rej > from_b16(cf->accel_recovery_b16);
        }
        if (run) {
            float kc = (0.5f / QIMU_STANDARD_GRAVITY_M_S2) * k2;
            float sx = kc * fx, sy = kc * fy;
            *cx = MADD(sy, r->r1x, -(sx * r->r2x));
            *cy = MADD(sy, r->r1y, -(sx * r->r2y));
            *cz = MADD(sy, r->r1z, -(sx * r->r2z));
            if (!fast) {
                float kb = k->bias;
                *bx = MADD(-kb, *cx, *bx);
                *by = MADD(-kb, *cy, *by);
                *bz = MADD(-kb, *cz, *bz);
            }
        } else {
            bits |= QIMU_CF_FLAG_ACCEL_REJECTED;
        }
    } else {
        bits |= QIMU_CF_FLAG_BAD_ACCEL;
        cf->skipped.accel = sat_inc(cf->skipped.accel);
    }
    return bits;
}

/* Heading correction (docs/filter.md, items 5 and 7): the field in the earth frame; the first
 * usable sample sets the heading, later ones are tested against the learned reference and
 * correct the heading about the vertical only, adding to (*cx, *cy, *cz); the flags in *bitsp.
 * - |m_E| = |m| (|q| = 1 within 1e-5): |m_E|^2 below MAG_FAST2 and a horizontal part well
 *   above zero imply the exact test (mag_usable()) holds; else it is run.
 * - Disturbance test against the learned reference (docs/filter.md, "Magnetic disturbance"):
 *   the earth-frame field (horizontal, vertical) must lie within mag_tol |B| of the reference,
 *   which bounds both the norm and the dip change; rejected longer than mag_reject_max_s, the
 *   field itself has changed and is re-learned.
 * - km is half the heading gain, per magnetometer interval (k->mag; docs/filter.md item 7):
 *   the reference follows with twice tau_mag.
 * - The heading error about the earth vertical (the sine of it, saturated beyond 90 degrees)
 *   is applied about up only: the magnetometer cannot tilt (Valenti et al. 2015;
 *   docs/filter.md item 5). */
static INLINE void correct_heading(qimu_cf_f32 *cf, const qimu_cf_gains_f32 *k, cf_rows r,
                                   const qimu_vec3_f32 *mag_ut, int fast, float k2, float hdt,
                                   unsigned *bitsp, float *cx, float *cy, float *cz)
{
    unsigned bits = *bitsp;
    if (LIKELY(mag_ut != NULL)) { /* (the branch layout measured cheapest in 6D and 9D) */
        bits &= ~(unsigned)QIMU_CF_FLAG_MAG_REJECTED;
        float mx = mag_ut->x, my = mag_ut->y, mz = mag_ut->z;
        float vx = r.xz - r.wy, vy = r.yz + r.wx, vz = 1.0f - (r.xx + r.yy);
        float mex = DOT3(r.r1x, r.r1y, r.r1z, mx, my, mz); /* field in the earth frame */
        float mey = DOT3(r.r2x, r.r2y, r.r2z, mx, my, mz);
        float mez = DOT3(vx, vy, vz, mx, my, mz);
        float h2 = MADD(mey, mey, mex * mex), me2 = MADD(mez, mez, h2);
        if (!(h2 > 2.0f * TINY2 && me2 <= MAG_FAST2) && !mag_usable(mag_ut, h2)) {
            bits |= QIMU_CF_FLAG_BAD_MAG;
            cf->skipped.mag = sat_inc(cf->skipped.mag);
        } else if (!LIKELY(bits & STATE_HEADING)) {
            cf->bits = (uint16_t)bits;
            snap_heading(cf, mex, mey, sqrtf(h2), mag_ut);
            bits = cf->bits;
        } else {
            float h = sqrtf(fabsf(h2)); /* h2 > 0 here; fabsf lets the compiler see it */
            float dmh = h - cf->mag_ref_h, dmz = mez - cf->mag_ref_z;
            int ok = MADD(dmz, dmz, dmh * dmh) <= cf->mag_tol2 * me2;
            float km = fast ? 0.5f * k2 : k->mag; /* (k2: the start-up gain while fast) */
            if (fast) {
                /* times mag_interval() / dt, within GAIN_MAX / 2 (init); 1 exactly (x / x)
                 * without mag_rate_hz */
                if (cf->mag_dt_b16 != 0u) {
                    km *= from_b16(cf->mag_dt_b16) / (hdt + hdt);
                }
                ok = 1;
                cf->mag_ref_h = h;
                cf->mag_ref_z = mez;
            } else if (ok) {
                cf->mag_ref_h = MADD(km, dmh, cf->mag_ref_h);
                cf->mag_ref_z = MADD(km, dmz, cf->mag_ref_z);
            }
            if (ok) {
                cf->t_mag_rej = 0.0f;
            } else {
                cf->t_mag_rej += mag_interval(cf, hdt);
                if (cf->t_mag_rej > from_b16(cf->mag_reject_max_b16)) {
                    cf->mag_ref_h = h;
                    cf->mag_ref_z = mez;
                    cf->t_mag_rej = 0.0f;
                    bits |= QIMU_CF_FLAG_MAG_RELEARNED;
                    ok = 1;
                }
            }
            if (ok) {
                km *= mey > 0.0f ? mex / h : (mex >= 0.0f ? 1.0f : -1.0f); /* the error */
                *cx = MADD(km, vx, *cx);
                *cy = MADD(km, vy, *cy);
                *cz = MADD(km, vz, *cz);
            } else {
                bits |= QIMU_CF_FLAG_MAG_REJECTED;
            }
        }
    }
    *bitsp = bits;
}

/* Until the tilt is known, the first usable accelerometer sample sets it (and a usable
 * magnetometer sample the heading; init_from()); a bad one leaves the filter uninitialized.
 * Returns 0 when the sample ends here. */
static INLINE int first_sample(qimu_cf_f32 *cf, float ax, float ay, float az, float a2, float gx,
                               float gy, float gz, const qimu_vec3_f32 *mag_ut, unsigned *bits)
{
    if (!LIKELY(*bits & STATE_INIT)) {
        if (!(a2 > TINY2 && a2 <= ACCEL_LIM2)) {
            cf->skipped.accel = sat_inc(cf->skipped.accel);
            cf->bits = (uint16_t)(*bits | QIMU_CF_FLAG_BAD_ACCEL | QIMU_CF_FLAG_INITIALIZING);
            return 0;
        }
        const qimu_vec3_f32 *m = NULL;
        if (mag_ut != NULL && mag_usable(mag_ut, 1.0f)) { /* (its horizontal part comes later) */
            m = mag_ut;
        }
        cf->bits = (uint16_t)*bits;
        init_from(cf, ax, ay, az, 1.0f / sqrtf(fabsf(a2)));
        if (m != NULL) {
            init_heading(cf, m);
        }
        /* The rest detector's low-pass starts at the first rate, not at zero: a gyro bias of a
         * few deg/s would otherwise keep it moving through the first rest. */
        cf->gyro_lp.x = gx;
        cf->gyro_lp.y = gy;
        cf->gyro_lp.z = gz;
        *bits = cf->bits;
    }
    return 1;
}

/* The per-sample cost is what the whole design is measured by (docs/filter.md, "Cost"): the
 * common case (valid inputs, filter running) takes one branch-light path, and every rare case
 * (bad dt or gyro, gap, over-range, first sample, saturated bias, bad magnetometer) is decided
 * by one combined test on that path and then handled exactly as specified in a cold helper. */
/* One update with a valid time step and its gains k (the object's own at the configured
 * rate); both entry points share it, out of line, so the code exists once. It checks the
 * inputs, then runs the named steps: first_sample, rotation_rows, detect_rest, correct_tilt,
 * correct_heading, rest_and_bias, propagate, advance_startup. cf_q30.c's update runs
 * rest_and_bias before correct_heading; the two are independent (the heading step neither reads
 * nor writes the bias, the rest timer or the rest detector's state, and the rest step takes the
 * previous AT_REST from the flags the update started with), so the order changes no result, and
 * the rest step last leaves fewer values live across it. The steps are inlined and take and
 * return the update's locals as scalars (so they stay in registers: the instruction budgets of
 * bench/budgets.json hold). */
NOINLINE static void update(qimu_cf_f32 *cf, const qimu_vec3_f32 *gyro_rad_s,
                            const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut,
                            const qimu_cf_gains_f32 *k)
{
    unsigned prev = cf->bits;
    /* MAG_REJECTED is carried: without a new magnetometer sample the last verdict holds. */
    unsigned bits = prev & (FRAME_MASK | STATE_INIT | STATE_HEADING | QIMU_CF_FLAG_BIAS_VALID |
                            QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_MAG_REJECTED |
                            QIMU_CF_FLAG_GYRO_OVERRANGE);
    unsigned was_rej = prev & QIMU_CF_FLAG_ACCEL_REJECTED;
    float hdt = k->half_dt_s;
    float gx = gyro_rad_s->x, gy = gyro_rad_s->y, gz = gyro_rad_s->z;
    float ax = accel_m_s2->x, ay = accel_m_s2->y, az = accel_m_s2->z;
    float a2 = NORM2(ax, ay, az);

    /* Check the inputs: a bad gyro sample skips the whole sample (nothing can be propagated).
     * gyro_range2 is finite (an unknown full scale stands for QIMU_CF_GYRO_LIMIT_RAD_S), so the
     * squared test also catches NaN and Inf; a norm below the threshold implies every axis is
     * below it. */
    float g2 = NORM2(gx, gy, gz);
    if (!(g2 < cf->gyro_range2)) {
        float gs[3];
        bits = check_gyro(cf, gyro_rad_s, (uint16_t)bits, gs, hdt + hdt);
        if (bits & QIMU_CF_FLAG_BAD_GYRO) {
            return;
        }
        gx = gs[0];
        gy = gs[1];
        gz = gs[2];
    }

    if (!first_sample(cf, ax, ay, az, a2, gx, gy, gz, mag_ut, &bits)) {
        return;
    }
    cf_rows r = rotation_rows(cf);

    float bx = cf->bias.x, by = cf->bias.y, bz = cf->bias.z; /* written back once */
    int fast = (bits & QIMU_CF_FLAG_INITIALIZING) != 0;      /* the start-up phase */
    float k2 = fast ? k->fast : k->accel;                    /* second stage: the correction */
    if (fast && (bits & QIMU_CF_FLAG_GYRO_OVERRANGE)) {
        k2 = recovery_gain(cf, k, a2, hdt);
        if (!(k2 > 0.0f)) {
            bits |= QIMU_CF_FLAG_ACCEL_REJECTED; /* no share of gravity alone */
        }
    }
    /* Half the correction rotation (rad) over this step: the exponential map takes half
     * angles, and halving a gain first is exact. */
    float cx = 0.0f, cy = 0.0f, cz = 0.0f;

    int still = detect_rest(cf, k, gx, gy, gz, bx, by, bz, bits);

    bits = correct_tilt(cf, k, &r, ax, ay, az, a2, fast, k2, hdt, was_rej, bits, &cx, &cy, &cz, &bx,
                        &by, &bz);

    correct_heading(cf, k, r, mag_ut, fast, k2, hdt, &bits, &cx, &cy, &cz);

    bits = rest_and_bias(cf, ax, ay, az, a2, k, still, prev, bits, &bx, &by, &bz);

    propagate(cf, r.n2, gx - bx, gy - by, gz - bz, hdt, cx, cy, cz);
    bits = advance_startup(cf, fast, hdt, bits);
    cf->bits = (uint16_t)bits;
}

/* The configured rate: its gains were computed and checked at init; max_gap_s applies to
 * per-sample dt only. */
void qimu_cf_update_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *gyro_rad_s,
                        const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut)
{
    update(cf, gyro_rad_s, accel_m_s2, mag_ut, &cf->gain);
}

void qimu_cf_update_dt_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *gyro_rad_s,
                           const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut, float dt)
{
    if (!(dt >= QIMU_CF_DT_MIN_S && dt <= cf->max_gap_s)) {
        /* In the documented order: a bad dt, then a bad gyro, then a gap. */
        const qimu_vec3_f32 *g = gyro_rad_s;
        uint16_t b = (uint16_t)(cf->bits & (FRAME_MASK | STATE_INIT | STATE_HEADING |
                                            QIMU_CF_FLAG_BIAS_VALID));
        if (!(dt >= QIMU_CF_DT_MIN_S) || !isfinite(dt)) {
            b |= QIMU_CF_FLAG_DT_INVALID;
        } else if (!isfinite(g->x + g->y + g->z)) {
            b |= QIMU_CF_FLAG_BAD_GYRO;
        } else {
            b |= QIMU_CF_FLAG_GAP;
        }
        skip_sample(cf, b, dt);
        return;
    }
    qimu_cf_gains_f32 k;
    gains_for(cf, dt, &k);
    if (dt > LONG_STEP_S && dt > (float)(2u * LONG_STEP_PERIODS) * cf->gain.half_dt_s) {
        long_step(cf);
    }
    update(cf, gyro_rad_s, accel_m_s2, mag_ut, &k);
}

uint16_t qimu_cf_flags_f32(const qimu_cf_f32 *cf)
{
    return (uint16_t)(cf->bits & FLAGS_PUBLIC);
}

qimu_cf_counters qimu_cf_skipped_f32(const qimu_cf_f32 *cf)
{
    return cf->skipped;
}

qimu_quat_f32 qimu_cf_quat_f32(const qimu_cf_f32 *cf)
{
    qimu_quat_f32 q = qimu_quat_mul_f32(qimu_quat_mul_f32(frame_quat(cf->bits), cf->q), cf->align);
    return qimu_quat_canonical_f32(qimu_quat_normalize_f32(q));
}

void qimu_cf_set_quat_f32(qimu_cf_f32 *cf, const qimu_quat_f32 *q_eb)
{
    qimu_quat_f32 q = *q_eb;
    /* Any finite nonzero q is accepted, whatever its norm (1e30, 1e-40): the core's
     * normalization scales by the largest component when |q|^2 would overflow or underflow. */
    if (!isfinite(q.w) || !isfinite(q.x) || !isfinite(q.y) || !isfinite(q.z) ||
        !(fabsf(q.w) + fabsf(q.x) + fabsf(q.y) + fabsf(q.z) > 0.0f)) {
        return;
    }
    q = qimu_quat_normalize_f32(q);
    q = qimu_quat_mul_f32(qimu_quat_mul_f32(qimu_quat_conj_f32(frame_quat(cf->bits)), q),
                          qimu_quat_conj_f32(cf->align));
    cf->q = qimu_quat_normalize_f32(q);
    cf->bits |= STATE_INIT | STATE_HEADING;
}

void qimu_cf_matrix_f32(const qimu_cf_f32 *cf, float m[3][3])
{
    qimu_quat_to_matrix_f32(qimu_cf_quat_f32(cf), m);
}

void qimu_cf_euler_f32(const qimu_cf_f32 *cf, float *yaw, float *pitch, float *roll)
{
    qimu_quat_to_euler_zyx_f32(qimu_cf_quat_f32(cf), yaw, pitch, roll);
}

float qimu_cf_heading_f32(const qimu_cf_f32 *cf)
{
    qimu_vec3_f32 ex = {1.0f, 0.0f, 0.0f};
    qimu_vec3_f32 bx = qimu_quat_rotate_f32(qimu_quat_mul_f32(cf->q, cf->align), ex);
    float h = atan2f(bx.x, bx.y); /* body x in internal ENU, clockwise from north (+y) */
    return h < 0.0f ? h + 6.28318531f : h;
}

void qimu_cf_set_heading_f32(qimu_cf_f32 *cf, float heading_rad)
{
    if (!isfinite(heading_rad)) {
        return;
    }
    /* A counter-clockwise turn about up by alpha lowers the compass heading by alpha. */
    float half = 0.5f * (qimu_cf_heading_f32(cf) - heading_rad);
    qimu_quat_f32 qz = {cosf(half), 0.0f, 0.0f, sinf(half)};
    cf->q = qimu_quat_normalize_f32(qimu_quat_mul_f32(qz, cf->q));
}

qimu_vec3_f32 qimu_cf_gravity_f32(const qimu_cf_f32 *cf)
{
    qimu_vec3_f32 up = {0.0f, 0.0f, QIMU_STANDARD_GRAVITY_M_S2};
    return qimu_quat_rotate_inv_f32(cf->q, up);
}

qimu_vec3_f32 qimu_cf_linear_accel_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *accel_m_s2)
{
    return qimu_vec3_sub_f32(*accel_m_s2, qimu_cf_gravity_f32(cf));
}

qimu_vec3_f32 qimu_cf_earth_accel_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *accel_m_s2)
{
    return qimu_quat_rotate_f32(qimu_quat_mul_f32(frame_quat(cf->bits), cf->q),
                                qimu_cf_linear_accel_f32(cf, accel_m_s2));
}

qimu_vec3_f32 qimu_cf_bias_f32(const qimu_cf_f32 *cf)
{
    return cf->bias;
}

void qimu_cf_set_bias_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *bias_rad_s)
{
    if (!isfinite(bias_rad_s->x) || !isfinite(bias_rad_s->y) || !isfinite(bias_rad_s->z)) {
        return;
    }
    clamp_bias(cf, bias_rad_s);
    cf->t_bias_age = BIAS_AGE_SET_S; /* the next rest may correct it by any amount */
    cf->bits |= QIMU_CF_FLAG_BIAS_VALID;
}

void qimu_cf_get_internals_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *mag_ut,
                               qimu_cf_internals_f32 *out)
{
    int fast = (cf->bits & QIMU_CF_FLAG_INITIALIZING) != 0;
    float dt_s = cf->gain.half_dt_s + cf->gain.half_dt_s;
    /* The per-sample gains at the configured rate over its time step: the tilt gain is
     * dt / tau_accel_s; the heading gain is half of 1 / tau_mag_s per magnetometer interval
     * (1 / mag_rate_hz, or the sample's dt); the start-up gain is 5 dt / startup_s. */
    float mag_dt_s = cf->mag_dt_b16 != 0u ? from_b16(cf->mag_dt_b16) : dt_s;
    float f2 = cf->acc_lp_x * cf->acc_lp_x + cf->acc_lp_y * cf->acc_lp_y;
    out->tilt_innovation_rad = atan2f(sqrtf(f2), QIMU_STANDARD_GRAVITY_M_S2);
    out->heading_innovation_rad = 0.0f;
    out->heading_valid = 0;
    if (mag_ut != NULL && (cf->bits & STATE_HEADING) && mag_in_range(mag_ut)) {
        qimu_vec3_f32 me = qimu_quat_rotate_f32(cf->q, *mag_ut); /* field, internal ENU */
        float h2 = me.x * me.x + me.y * me.y;
        if (h2 > TINY2) {
            out->heading_innovation_rad = atan2f(me.x, me.y); /* from north (+y), to east */
            out->heading_valid = 1;
        }
    }
    out->accel_reject_s = fast ? 0.0f : cf->t_accel_rej;
    out->mag_reject_s = cf->t_mag_rej;
    out->rest_s = cf->t_rest;
    out->rest_gyro_lp_rad_s = cf->gyro_lp;
    out->tilt_gain_per_s = (fast ? cf->gain.fast : cf->gain.accel) / dt_s;
    out->heading_gain_per_s =
        fast ? cf->gain.fast / dt_s : (cf->gain.mag + cf->gain.mag) / mag_dt_s;
    out->mag_ref_h_ut = cf->mag_ref_h;
    out->mag_ref_z_ut = cf->mag_ref_z;
}
