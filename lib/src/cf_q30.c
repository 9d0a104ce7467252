/* SPDX-License-Identifier: MIT */
/*
 * Quaternion complementary filter in fixed point. The algorithm is that of cf_f32.c, step by
 * step (docs/filter.md); only the number formats differ (cf_q30.h). Integers only: no float,
 * no libm, no division.
 *
 * Cost (docs/fixed-point.md, "Cost on Cortex-M0+"): the Cortex-M0+ multiplies 32 x 32 -> 32
 * bits only, so a 64-bit product is a library call. The update therefore works on 16-bit
 * operands wherever a product of two 16-bit numbers carries the precision needed (rotation
 * rows, specific force, tilt innovation), multiplies a 32-bit value by a 16-bit gain with two
 * 16 x 16 products, and keeps 32 bits only where errors would accumulate: the quaternion, the
 * gyro integration, the low-pass and bias states. Rare cases (first sample, large rotation
 * steps, a norm far from 1, the magnetometer's square root) keep the exact 64-bit code.
 */
#include "qimu/cf_q30.h"
#include "qimu/fix.h"
#include "qimu/quat_q30.h"

#include "cf_private.h"
#include "fix_core.h"

#include <stddef.h>

#define FLAGS_PUBLIC  0x0FFFu
#define FRAME_SHIFT   12u
#define FRAME_MASK    0x3000u
#define STATE_INIT    0x4000u
#define STATE_HEADING 0x8000u

#define ONE QIMU_Q30_ONE
/* 1 / (9.80665 * 2^8) = FG_M / 2^FG_S: Q10.22 m/s^2 -> Q2.14 units of g. */
#define FG_M 26732
#define FG_S 26u
/* The tilt innovation f (units of g, Q2.14) is saturated per axis at 1.4, so that
 * |f_y r1 - f_x r2| <= 1.4 sqrt 2 < 2 fits Q2.30. */
#define F_LIM 22938
/* Standard gravity in Q16.16 m/s^2. */
#define G_Q16 642688
/* Input saturation: accel +-256 m/s^2 (Q16.16), mag +-4096 uT (Q16.16). */
#define ACCEL_LIM ((int32_t)1 << 24)
#define MAG_LIM   ((int32_t)1 << 28)
/* Half-angle series range of the exponential map, 0.0625 rad^2 in Q32 (theta in Q16.16). */
#define EXP_SERIES_MAX2 ((int32_t)1 << 28)
/* Fast exponential map: every half-angle component below 2^-4 rad (Q2.30). */
#define FAST_TH_LIM ((int32_t)1 << 26)
/* Tiny steps: every half-angle component below 2^15 LSB of Q2.30 (3e-5 rad). */
#define TINY_TH_LIM ((int32_t)1 << 15)
/* Small steps: every half-angle component below 2^18 LSB of Q2.30 (2.4e-4 rad). */
#define SMALL_TH_LIM ((int32_t)1 << 18)
/* Fast normalization: |1 - |q|^2| at most 2^14 LSB of Q2.30 (1.5e-5). */
#define FAST_NORM_LIM 16384
/* sqrt(1/2) in Q2.30. */
#define SQRT1_2_Q30 759250125
/* 2 pi in Q4.28 (the heading format: 2 pi does not fit Q3.29). */
#define TWO_PI_Q28 QIMU_ANGLE_PI

#define G_ACCEL QIMU_CF_Q30_GAIN_ACCEL
#define G_FAST  QIMU_CF_Q30_GAIN_FAST
#define G_REST  QIMU_CF_Q30_GAIN_REST
#define G_BIAS  QIMU_CF_Q30_GAIN_BIAS
#define G_MAG   QIMU_CF_Q30_GAIN_MAG

#if defined(__GNUC__)
#define COLD     __attribute__((noinline, cold))
#define NOINLINE __attribute__((noinline))
#define INLINE   __attribute__((always_inline)) inline
#else
#define COLD
#define NOINLINE
#define INLINE inline
#endif

/* floor(v / 2^n), 0 <= n <= 31, without shifting a negative value (one arithmetic shift). */
static inline int32_t asr32(int32_t v, unsigned n)
{
    return v < 0 ? ~(~v >> n) : v >> n;
}

/* round(v / 2^n), 1 <= n <= 31, for v <= INT32_MAX - 2^(n-1). */
static inline int32_t rnd32(int32_t v, unsigned n)
{
    return asr32(v + ((int32_t)1 << (n - 1u)), n);
}

/* Signed 16-bit halves: v = hi16(v) 2^16 + lo16(v), lo16 in [-2^15, 2^15), hi16 in
 * [-2^15, 2^15]. */
static inline int32_t lo16(int32_t v)
{
    return asr32((int32_t)((uint32_t)v << 16), 16u);
}

static inline int32_t hi16(int32_t v)
{
    return asr32(v, 16u) + (int32_t)(((uint32_t)v << 16) >> 31);
}

/* round(x m / 2^s) for |m| <= 2^15, 16 <= s <= 46: two 16 x 16 -> 32 products (the low half
 * is truncated at 2^-16 of the result's scale before the final rounding). */
static inline int32_t mul16(int32_t x, int32_t m, unsigned s)
{
    int32_t t = asr32(x, 16u) * m + asr32((int32_t)((uint32_t)x & 0xFFFFu) * m, 16u);
    unsigned r = s - 16u;
    return asr32(t + (((int32_t)1 << r) >> 1), r);
}

/* round(x v / 2^14) for |v| <= 2^15 whose result fits int32. */
static inline int32_t mul_q14(int32_t x, int32_t v)
{
    return asr32(x, 16u) * v * 4 + rnd32((int32_t)((uint32_t)x & 0xFFFFu) * v, 14u);
}

/* a - b saturated to the int32 range (overflow detected on the unsigned difference). */
static inline int32_t sub_sat(int32_t a, int32_t b)
{
    uint32_t r = (uint32_t)a - (uint32_t)b;
    if (((a ^ b) & (a ^ (int32_t)r)) < 0) {
        return a < 0 ? INT32_MIN : INT32_MAX;
    }
    return (int32_t)r;
}

/* round(v / 2^n) clamped to [-2^15, 2^15], for the 16-bit squares of the rest tests. */
static inline int32_t q16(int32_t v, unsigned n)
{
    int32_t lim = ((int32_t)1 << (15u + n)) - 1;
    v = v > lim ? lim : (v < -lim ? -lim : v);
    return rnd32(v, n);
}

static int32_t clamp32(int32_t x, int32_t lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

static int32_t abs32(int32_t x)
{
    return x < 0 ? (x == INT32_MIN ? INT32_MAX : -x) : x;
}

static uint16_t sat_inc(uint16_t n)
{
    return (uint16_t)(n < 0xFFFFu ? n + 1u : n);
}

static uint32_t time_add(uint32_t t, uint32_t dt)
{
    return t > UINT32_MAX - dt ? UINT32_MAX : t + dt;
}

/* A Q8.8 s configuration time as a Q8.24 threshold. */
static uint32_t time24(uint16_t t_q8)
{
    return (uint32_t)t_q8 << 16;
}

static uint64_t sq64(int32_t a)
{
    return (uint64_t)((int64_t)a * a);
}

static qimu_quat_q30 frame_quat(uint16_t bits)
{
    qimu_quat_q30 q = {ONE, 0, 0, 0};
    unsigned frame = (bits & FRAME_MASK) >> FRAME_SHIFT;
    if (frame == (unsigned)QIMU_EARTH_NED) {
        q.w = 0;
        q.x = SQRT1_2_Q30;
        q.y = SQRT1_2_Q30;
    } else if (frame == (unsigned)QIMU_EARTH_NWU) {
        q.w = SQRT1_2_Q30;
        q.z = -SQRT1_2_Q30;
    }
    return q;
}

static qimu_vec3_i32 clamp_vec(const qimu_vec3_i32 *v, int32_t lim)
{
    qimu_vec3_i32 r = {clamp32(v->x, lim), clamp32(v->y, lim), clamp32(v->z, lim)};
    return r;
}

/* A per-step gain for another dt: gain (m / 2^s) times rho = dt / dt_cfg (Q16.16), renormalized
 * to m <= 2^15, s >= 16 and capped at 1/2. */
static void gain_scale(uint16_t m, uint8_t s, uint32_t rho, uint16_t *mo, uint8_t *so)
{
    uint64_t p = (uint64_t)m * rho; /* gain 2^(s + 16) */
    unsigned e = (unsigned)s + 16u;
    while (p > 0x8000u && e > 16u) {
        p = (p + 1u) >> 1;
        e--;
    }
    if (p > 0x8000u) {
        p = 0x8000u;
    }
    while (e > 46u) {
        p = (p + 1u) >> 1;
        e--;
    }
    *mo = (uint16_t)p;
    *so = (uint8_t)e;
}

/* The leading bit of a non-zero x. */
static unsigned lead_bit(uint32_t x)
{
    unsigned lead = 31u;
    while (!(x >> lead)) {
        lead--;
    }
    return lead;
}

/* t / cfg.dt in Q16.16 (saturated) for a time t in Q0.32 s: t inv_dt / 2^(L - 1), L the
 * leading bit of cfg.dt. */
static uint32_t dt_ratio(const qimu_cf_q30 *cf, uint32_t t)
{
    unsigned lead = lead_bit(cf->cfg.dt);
    uint64_t r = ((uint64_t)t * cf->inv_dt + ((uint64_t)1 << (lead - 2u))) >> (lead - 1u);
    return r > UINT32_MAX ? UINT32_MAX : (uint32_t)r;
}

/* round(2^(15 + L) / dt) in (2^14, 2^15], L the leading bit of dt >= 4: restoring division of
 * 2^47 by dt normalized to [2^31, 2^32) (no division helper; at init only). */
static uint16_t q30_inv_dt(uint32_t dt)
{
    uint64_t d = (uint64_t)dt << (31u - lead_bit(dt)), r = (uint64_t)1 << 31;
    uint32_t q = 0u;
    for (unsigned i = 0; i < 17u; i++) {
        q <<= 1;
        if (r >= d) {
            r -= d;
            q |= 1u;
        }
        r <<= 1;
    }
    return (uint16_t)((q + 1u) >> 1); /* floor(2^47 / d) rounded to 2^46 / d */
}

int qimu_cf_config_ok_q30(const qimu_cf_config_q30 *c)
{
    int bad = c->dt < 4u || c->max_gap == 0u || c->rest_gyro == 0u || c->rest_accel2 == 0u ||
              c->mag_tol2 == 0u || c->earth_frame > (uint8_t)QIMU_EARTH_NWU || c->bias_limit < 0 ||
              c->gyro_range > 0x7FFFu;
    for (unsigned i = 0; i < (unsigned)QIMU_CF_Q30_GAINS; i++) {
        bad = bad || c->gain_m[i] > 0x8000u || c->gain_s[i] < 16u || c->gain_s[i] > 46u ||
              (i != (unsigned)G_BIAS && c->gain_m[i] == 0u);
    }
    return !bad;
}

int qimu_cf_init_q30(qimu_cf_q30 *cf, const qimu_cf_config_q30 *c)
{
    if (!qimu_cf_config_ok_q30(c)) {
        return QIMU_CF_BAD_CONFIG;
    }
    cf->cfg = *c;
    cf->inv_dt = q30_inv_dt(c->dt);
    cf->cfg.align = qimu_quat_normalize_q30(c->align);
    cf->bias[0] = cf->bias[1] = cf->bias[2] = 0;
    cf->t_bias_age = 0u;
    cf->bits = (uint16_t)((unsigned)c->earth_frame << FRAME_SHIFT);
    qimu_cf_reset_q30(cf);
    return QIMU_CF_OK;
}

void qimu_cf_reset_q30(qimu_cf_q30 *cf)
{
    cf->q = qimu_quat_identity_q30();
    cf->gyro_lp[0] = cf->gyro_lp[1] = cf->gyro_lp[2] = 0;
    cf->mag_ref_h = cf->mag_ref_z = 0;
    cf->acc_lp_x = cf->acc_lp_y = 0;
    cf->t_phase = cf->t_rest = cf->t_mag_rej = 0u;
    cf->acc_ref[0] = cf->acc_ref[1] = cf->acc_ref[2] = 0;
    cf->skipped.samples = cf->skipped.accel = cf->skipped.mag = 0;
    cf->bits =
        (uint16_t)((cf->bits & (FRAME_MASK | QIMU_CF_FLAG_BIAS_VALID)) | QIMU_CF_FLAG_INITIALIZING);
}

/* v^2 with INT32_MIN counted as -INT32_MAX (as quat_q30.c), so that four squares fit. */
static uint64_t sq64_sym(int32_t v)
{
    int64_t a = v == INT32_MIN ? -(int64_t)INT32_MAX : (int64_t)v;
    return (uint64_t)(a * a);
}

/* c mant 2^-shift rounded and saturated, INT32_MIN counted as -INT32_MAX (quat_q30.c's scale to
 * a unit vector, one component). */
static INLINE int32_t scale_unit(int32_t c, uint32_t mant, unsigned shift)
{
    int64_t v = c == INT32_MIN ? -(int64_t)INT32_MAX : (int64_t)c;
    v *= (int64_t)mant;
    return qimu_sat32(shift == 0u ? v : qimu_rshift_round(v, shift));
}

/* round(a b / 2^30) saturated (qimu_fix_mul_q30). */
static INLINE int32_t mul_q30(int32_t a, int32_t b)
{
    return qimu_sat32(qimu_rshift_round((int64_t)a * b, 30u));
}

/* q <- qimu_quat_normalize_q30(q), the same arithmetic step by step (the scale by the
 * reciprocal square root of the exact |q|^2, then one Newton step), in place: the library call
 * takes q by value and returns it through memory, and its frame with the copies stacks on the
 * caller's (cold: the first sample, a heading snap, a norm far from 1). */
COLD static void normalize_state(qimu_quat_q30 *q)
{
    int32_t c[4] = {q->w, q->x, q->y, q->z};
    uint64_t n2 = sq64_sym(c[0]) + sq64_sym(c[1]) + sq64_sym(c[2]) + sq64_sym(c[3]);
    if (n2 == 0u) {
        q->w = ONE;
        q->x = q->y = q->z = 0;
        return;
    }
    qimu_fix_scaled r = qimu_fix_rsqrt_u64(n2);
    unsigned shift = (unsigned)-r.exp;
    /* per component, not loops: c indexed by a loop variable would be kept in this frame */
    int32_t w = scale_unit(c[0], r.mant, shift), x = scale_unit(c[1], r.mant, shift);
    int32_t y = scale_unit(c[2], r.mant, shift), z = scale_unit(c[3], r.mant, shift);
    n2 = sq64_sym(w) + sq64_sym(x) + sq64_sym(y) + sq64_sym(z);
    const uint64_t one = (uint64_t)1 << 60;
    const uint64_t band = (uint64_t)1 << (60 - QIMU_QUAT_Q30_RENORM_SHIFT);
    if (n2 <= one + band && n2 >= one - band) {
        int32_t f = ONE + (int32_t)qimu_rshift_round((int64_t)one - (int64_t)n2, 31u);
        w = mul_q30(w, f);
        x = mul_q30(x, f);
        y = mul_q30(y, f);
        z = mul_q30(z, f);
    }
    q->w = w;
    q->x = x;
    q->y = y;
    q->z = z;
}

/* q <- qz q: a call of its own, so that the product's copies (quaternions by value, the result
 * through memory) are not in snap_heading()'s frame while it normalizes. */
COLD static void turn_state(qimu_cf_q30 *cf, const qimu_quat_q30 *qz)
{
    cf->q = qimu_quat_mul_q30(*qz, cf->q);
}

/* As cf_f32.c snap_heading: rotate about the vertical so the horizontal field points north. */
COLD static void snap_heading(qimu_cf_q30 *cf, int32_t mx_e, int32_t my_e, int32_t h)
{
    qimu_quat_q30 qz = {h + my_e, 0, 0, mx_e}; /* Q16.16, |h| <= 2^28 * sqrt 3 */
    if (qz.w <= (h >> 20)) { /* field (almost) due south: a half turn, as in cf_f32.c */
        qz.w = 0;
        qz.z = ONE;
    }
    normalize_state(&qz);
    turn_state(cf, &qz);
    normalize_state(&cf->q);
}

COLD static void mag_learn(qimu_cf_q30 *cf, const qimu_vec3_i32 *m)
{
    qimu_vec3_i32 me = qimu_quat_rotate_q30(cf->q, *m);
    cf->mag_ref_h = (int32_t)qimu_fix_isqrt_u64(sq64(me.x) + sq64(me.y));
    cf->mag_ref_z = me.z;
    cf->t_mag_rej = 0u;
}

/* The tilt from the first valid accelerometer sample (as cf_f32.c init_from; a is not
 * normalized here, and neither is the quaternion it leaves in q: first_sample() normalizes
 * it). */
COLD static void init_tilt(qimu_cf_q30 *cf, const qimu_vec3_i32 *a)
{
    uint32_t na = qimu_fix_isqrt_u64(sq64(a->x) + sq64(a->y) + sq64(a->z)); /* Q16.16 */
    qimu_quat_q30 q = {(int32_t)na + a->z, a->y, -a->x, 0};                 /* Q16.16, < 2^26 */
    if (a->z < 0) {
        /* As cf_f32.c: the same rotation from (a.x^2 + a.y^2, a.y s, -a.x s, 0), s = |a| - a.z
         * (Q32.32, below 2^51), shifted into 30 bits; exactly upside down, the half turn about
         * x. */
        int64_t s = (int64_t)na - a->z;
        int64_t c[3] = {(int64_t)(sq64(a->x) + sq64(a->y)), (int64_t)a->y * s, -(int64_t)a->x * s};
        uint64_t big = 0u;
        unsigned n = 0u;
        for (unsigned i = 0; i < 3u; i++) {
            uint64_t mag = c[i] < 0 ? (uint64_t)(-c[i]) : (uint64_t)c[i];
            big = mag > big ? mag : big;
        }
        while (big >= ((uint64_t)1 << 30)) {
            big >>= 1;
            n++;
        }
        q.w = (int32_t)qimu_asr64(c[0], n);
        q.x = (int32_t)qimu_asr64(c[1], n);
        q.y = (int32_t)qimu_asr64(c[2], n);
        if (c[0] == 0) {
            q.w = 0;
            q.x = ONE;
            q.y = 0;
        }
    }
    cf->q = q;
}

/* The first magnetometer sample's field in the earth frame (as cf_f32.c init_from): e the
 * east and north components and the horizontal magnitude (Q16.16); 0 when it has no
 * horizontal part. */
COLD static int first_field(const qimu_cf_q30 *cf, const qimu_vec3_i32 *m, int32_t e[3])
{
    qimu_vec3_i32 me = qimu_quat_rotate_q30(cf->q, *m);
    uint64_t h2 = sq64(me.x) + sq64(me.y);
    if (h2 == 0u) {
        return 0;
    }
    e[0] = me.x;
    e[1] = me.y;
    e[2] = (int32_t)qimu_fix_isqrt_u64(h2);
    return 1;
}

static INLINE int renorm_try(qimu_quat_q30 *q, const int32_t n[4]);
static INLINE void renorm_store(qimu_quat_q30 *q, const int32_t n[4]);

/*
 * q <- q exp(theta) for the steps beyond the fast path within the series range, every
 * |theta_i| <= 2^-2 rad and |theta|^2 <= 0.0625 (docs/fixed-point.md, "Wide steps"): the
 * fourth-order series of cf_f32.c as in integrate_fast(), in 32 bits. t2 from theta in Q16.16
 * (Q32, truncation of the series below 3.4e-7 at |theta| = 0.25, as the 2^n halved steps have);
 * theta (1 + sm1) from the 16-bit halves of theta and sm1 (Q32; the dropped low x low product is
 * below 1 LSB); q (0, v) and q h as in integrate_fast() from the halves of q, which are formed
 * here (q may have changed since the update's rows). Then the first-order normalization;
 * returns 0 when the full one is needed (renorm_try()).
 */
NOINLINE static int integrate_wide(qimu_quat_q30 *q, const int32_t th[3])
{
    /* indexed by constants only, as in integrate_fast(), so that the arrays stay in registers */
    const int32_t qh[4] = {hi16(q->w), hi16(q->x), hi16(q->y), hi16(q->z)};
    const int32_t ql[4] = {lo16(q->w), lo16(q->x), lo16(q->y), lo16(q->z)};
    /* Q16.16, |t16| <= 2^14 */
    const int32_t t16[3] = {rnd32(th[0], 14u), rnd32(th[1], 14u), rnd32(th[2], 14u)};
    int32_t t2 = t16[0] * t16[0] + t16[1] * t16[1] + t16[2] * t16[2]; /* Q32, <= 2^28 */
    int32_t t2h = t2 >> 16;                                           /* Q16 */
    int32_t t4 = (t2h * t2h) >> 8;                                    /* t2^2, Q24 */
    /* t2^2 / 24 and t2^2 / 120 in Q32 (2731 / 2^8 = 256 / 24, 546 / 2^8 = 256 / 120); t2 / 6
     * from both halves of t2. */
    int32_t h = (t2 >> 1) - ((t4 * 2731) >> 8);
    int32_t sm1 = ((t4 * 546) >> 8) - (t2h * 10923 + (((t2 & 0xFFFF) * 10923) >> 16));
    int32_t h16 = rnd32(h, 12u); /* Q20, <= 2^15 */
    int32_t sh = hi16(sm1), sl = lo16(sm1);
    /* v = theta (1 + sm1): theta (Q30) sm1 (Q32) / 2^32 from the halves. */
#define V(i) (th[i] + hi16(th[i]) * sh + rnd32(hi16(th[i]) * sl + lo16(th[i]) * sh, 16u))
    const int32_t v[3] = {V(0), V(1), V(2)};
#undef V
    const int32_t vh[3] = {hi16(v[0]), hi16(v[1]), hi16(v[2])};
    const int32_t vl[3] = {lo16(v[0]), lo16(v[1]), lo16(v[2])};
#define PH(a, b) (qh[a] * vh[b])
#define PM(a, b) (qh[a] * vl[b] + ql[a] * vh[b])
#define QH(i)    rnd32(qh[i] * h16 + asr32(ql[i] * h16 + 0x8000, 16u), 4u)
    const int32_t n[4] = {q->w - (PH(1, 0) + PH(2, 1) + PH(3, 2)) * 4 -
                              rnd32(PM(1, 0) + PM(2, 1) + PM(3, 2), 14u) - QH(0),
                          q->x + (PH(0, 0) + PH(2, 2) - PH(3, 1)) * 4 +
                              rnd32(PM(0, 0) + PM(2, 2) - PM(3, 1), 14u) - QH(1),
                          q->y + (PH(0, 1) - PH(1, 2) + PH(3, 0)) * 4 +
                              rnd32(PM(0, 1) - PM(1, 2) + PM(3, 0), 14u) - QH(2),
                          q->z + (PH(0, 2) + PH(1, 1) - PH(2, 0)) * 4 +
                              rnd32(PM(0, 2) + PM(1, 1) - PM(2, 0), 14u) - QH(3)};
#undef PH
#undef PM
#undef QH
    return renorm_try(q, n);
}

/* Whether theta is in integrate_wide()'s range: every |theta_i| <= 2^28 (Q2.30) and
 * |theta|^2 <= 0.0625 (the series range of the exact path), t2 from theta in Q16.16. */
static int wide_ok(const int32_t th[3])
{
    const int32_t lim = (int32_t)1 << 28;
    if (th[0] > lim || th[0] < -lim || th[1] > lim || th[1] < -lim || th[2] > lim || th[2] < -lim) {
        return 0;
    }
    int32_t t0 = rnd32(th[0], 14u), t1 = rnd32(th[1], 14u), t2 = rnd32(th[2], 14u);
    return t0 * t0 + t1 * t1 + t2 * t2 <= EXP_SERIES_MAX2;
}

/* The exact step's theta = u dt / 2 + corr from the 64-bit products, any size, halved until it
 * is in integrate_wide()'s range: t = theta / 2^n; returns n. Apart from integrate_exact(), so
 * that its 64-bit values are off the stack while the steps run. */
NOINLINE static unsigned exact_theta(const qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                                     uint32_t dt, const int32_t corr[3], int32_t t[3])
{
    const int32_t g[3] = {gyro_q25->x, gyro_q25->y, gyro_q25->z};
    int64_t th[3];
    for (unsigned i = 0; i < 3u; i++) {
        int32_t u = sub_sat(g[i], rnd32(cf->bias[i], 5u)); /* as propagate() */
        th[i] = qimu_rshift_round((int64_t)u * (int64_t)dt, 28u) + corr[i];
    }
    unsigned n = 0;
    for (;;) {
        int64_t lim = (int64_t)1 << 30;
        if (th[0] < lim && th[0] > -lim && th[1] < lim && th[1] > -lim && th[2] < lim &&
            th[2] > -lim) {
            t[0] = (int32_t)th[0];
            t[1] = (int32_t)th[1];
            t[2] = (int32_t)th[2];
            if (wide_ok(t)) {
                break;
            }
        }
        for (unsigned i = 0; i < 3u; i++) {
            th[i] = qimu_rshift_round(th[i], 1u);
        }
        n++;
    }
    return n;
}

/* The exact propagation (cold): theta (exact_theta()) applied as 2^n equal steps within
 * integrate_wide()'s range (no sin/cos, no division). */
COLD static void integrate_exact(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25, uint32_t dt,
                                 const int32_t corr[3])
{
    int32_t t[3];
    unsigned n = exact_theta(cf, gyro_q25, dt, corr, t);
    for (uint32_t i = 0; i < ((uint32_t)1 << n); i++) {
        if (!integrate_wide(&cf->q, t)) {
            normalize_state(&cf->q);
        }
    }
}

/*
 * The fast propagation q <- q exp(theta) (docs/fixed-point.md, "Fast propagation"), for every
 * |theta_i| < 2^-4 rad, theta in Q2.30; qh/ql are the 16-bit halves of q (formed here from q:
 * the rows that have them are gone with correct()'s frame).
 *   exp(theta) = (1 - h, (1 + sm1) theta), h = t2/2 - t2^2/24, sm1 = -t2/6 + t2^2/120, t2 =
 * |theta|^2 (the fourth-order series of cf_f32.c; truncation below 2e-8 here). q (1 - h) + q (0, v)
 * is formed from 16 x 16 products; the rounding of h is a common factor of all four components
 * (a norm change only), and the dropped low x low products are zero-mean, below 1 LSB each.
 * Then one first-order normalization step q <- q (1 + e/2), e = 1 - |q|^2 (exact to
 * 1.5 e^2 / 4; |e| <= 2^-16 here), with |q|^2 from the 16-bit halves.
 */
NOINLINE static void integrate_fast(qimu_quat_q30 *q, int32_t tx, int32_t ty, int32_t tz)
{
    /* No loops over the arrays here: indexed by constants only, they stay in registers (a loop
     * index kept them in memory, in this frame, which is the deepest of an update in motion). */
    const int32_t th[3] = {tx, ty, tz};
    const int32_t qh[4] = {hi16(q->w), hi16(q->x), hi16(q->y), hi16(q->z)};
    const int32_t ql[4] = {lo16(q->w), lo16(q->x), lo16(q->y), lo16(q->z)};
    /* Q14.18, |t18| <= 2^14 */
    const int32_t t18[3] = {rnd32(th[0], 12u), rnd32(th[1], 12u), rnd32(th[2], 12u)};
    int32_t t2 = t18[0] * t18[0] + t18[1] * t18[1] + t18[2] * t18[2]; /* Q36, <= 3 2^28 */
    int32_t t2h = t2 >> 16;                                           /* Q20 */
    int32_t t4 = (t2h * t2h) >> 8;                                    /* t2^2, Q32 */
    /* t2^2 / 24 = t4 2/3 and t2^2 / 120 = t4 2/15 in Q36; t2 / 6 from both halves of t2. */
    int32_t h = (t2 >> 1) - ((t4 * 2731) >> 12);
    int32_t sm1 = ((t4 * 546) >> 12) - (t2h * 10923 + (((t2 & 0xFFFF) * 10923) >> 16));
    int32_t h16 = rnd32(h, 16u); /* Q20 */
    int32_t sh = hi16(sm1), sl = lo16(sm1);
    /* v = theta (1 + sm1): t18 (Q18) sm1 (Q36) / 2^24 -> Q30. */
#define V(i) (th[i] + rnd32(t18[i] * sh + asr32(t18[i] * sl + 0x8000, 16u), 8u))
    const int32_t v[3] = {V(0), V(1), V(2)};
#undef V
    const int32_t vh[3] = {hi16(v[0]), hi16(v[1]), hi16(v[2])};
    const int32_t vl[3] = {lo16(v[0]), lo16(v[1]), lo16(v[2])};
    /* q (0, v): per component sum qh vh * 4 + (qh vl + ql vh) / 2^14 (Q2.30). */
#define PH(a, b) (qh[a] * vh[b])
#define PM(a, b) (qh[a] * vl[b] + ql[a] * vh[b])
    int32_t pw = -(PH(1, 0) + PH(2, 1) + PH(3, 2)) * 4 - rnd32(PM(1, 0) + PM(2, 1) + PM(3, 2), 14u);
    int32_t px = (PH(0, 0) + PH(2, 2) - PH(3, 1)) * 4 + rnd32(PM(0, 0) + PM(2, 2) - PM(3, 1), 14u);
    int32_t py = (PH(0, 1) - PH(1, 2) + PH(3, 0)) * 4 + rnd32(PM(0, 1) - PM(1, 2) + PM(3, 0), 14u);
    int32_t pz = (PH(0, 2) + PH(1, 1) - PH(2, 0)) * 4 + rnd32(PM(0, 2) + PM(1, 1) - PM(2, 0), 14u);
#undef PH
#undef PM
    /* - q h: (qh h16 + ql h16 / 2^16) / 2^4 with h16 in Q20. */
#define QH(i) rnd32(qh[i] * h16 + asr32(ql[i] * h16 + 0x8000, 16u), 4u)
    const int32_t n[4] = {q->w + pw - QH(0), q->x + px - QH(1), q->y + py - QH(2),
                          q->z + pz - QH(3)};
#undef QH
    renorm_store(q, n);
}

/* The first-order normalization of docs/fixed-point.md ("Normalization"): q <- n (1 + e/2),
 * e = 1 - |n|^2 from the 16-bit halves of n; a norm further from 1 takes the full
 * normalization (renorm_try() then stores n and returns 0, so that a caller can run it without
 * its own frame below). */
static INLINE int renorm_try(qimu_quat_q30 *q, const int32_t n[4])
{
    int32_t h0 = hi16(n[0]), h1 = hi16(n[1]), h2 = hi16(n[2]), h3 = hi16(n[3]);
    int32_t s = h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3;
    int32_t cr = h0 * lo16(n[0]) + h1 * lo16(n[1]) + h2 * lo16(n[2]) + h3 * lo16(n[3]);
    /* e = 1 - |n|^2 in LSB of Q2.30: |n|^2 = 4 S + C / 2^13 + (sum of lo^2) / 2^30, the last
     * term 4/3 on average (counted as 1). */
    int32_t e = (((int32_t)1 << 28) - s) * 4 - rnd32(cr, 13u) - 1;
    if (e > FAST_NORM_LIM || e < -FAST_NORM_LIM) {
        q->w = n[0];
        q->x = n[1];
        q->y = n[2];
        q->z = n[3];
        return 0;
    }
    q->w = n[0] + rnd32(h0 * e, 15u);
    q->x = n[1] + rnd32(h1 * e, 15u);
    q->y = n[2] + rnd32(h2 * e, 15u);
    q->z = n[3] + rnd32(h3 * e, 15u);
    return 1;
}

static INLINE void renorm_store(qimu_quat_q30 *q, const int32_t n[4])
{
    if (!renorm_try(q, n)) {
        normalize_state(q);
    }
}

/* q <- q exp(theta) for every |theta_i| < 2^15 LSB of Q2.30 (3e-5 rad: rest and slow motion).
 * exp(theta) = (cos t, sinc(t) theta) differs from (1, theta) by a scale, which the
 * normalization removes, and a rotation by t - atan(t) < t^3/3 < 5e-14 rad. q (0, theta) = per
 * component sum qh theta / 2^14; the dropped ql theta / 2^30 is below 1 LSB and zero-mean.
 * Inlined into the update: at rest (where it runs) that saves 21 instructions on Cortex-M0+, in
 * motion it costs 21 (more spills in the update). */
static INLINE void integrate_tiny(qimu_quat_q30 *q, int32_t tx, int32_t ty, int32_t tz)
{
    const int32_t qh[4] = {hi16(q->w), hi16(q->x), hi16(q->y), hi16(q->z)};
    int32_t n[4] = {q->w - rnd32(qh[1] * tx + qh[2] * ty + qh[3] * tz, 14u),
                    q->x + rnd32(qh[0] * tx + qh[2] * tz - qh[3] * ty, 14u),
                    q->y + rnd32(qh[0] * ty - qh[1] * tz + qh[3] * tx, 14u),
                    q->z + rnd32(qh[0] * tz + qh[1] * ty - qh[2] * tx, 14u)};
    renorm_store(q, n);
}

/* q <- q exp(theta) for every |theta_i| < 2^18 LSB of Q2.30 (2.4e-4 rad: a gyro bias not yet
 * learned, slow motion): as integrate_tiny(), exp(theta) replaced by (1, theta), a rotation
 * error t - atan(t) < t^3/3 < 2.5e-11 rad (t = |theta| < 4.2e-4) and a scale, which the
 * normalization removes (docs/fixed-point.md, "Small steps"). q = qa 2^18 + qb (qa in Q2.12,
 * 0 <= qb < 2^18): q theta / 2^30 = qa theta / 2^12 + qb theta / 2^30, the sums of three
 * qa theta below 2^12 sqrt(3) 2^18 < 2^31; theta >> 7 in the second (the dropped part below
 * 2^-5 LSB). */
NOINLINE static void integrate_small(qimu_quat_q30 *q, int32_t tx, int32_t ty, int32_t tz)
{
    int32_t sx = asr32(tx, 7u), sy = asr32(ty, 7u), sz = asr32(tz, 7u);
    int32_t aw = asr32(q->w, 18u), ax = asr32(q->x, 18u), ay = asr32(q->y, 18u),
            az = asr32(q->z, 18u);
    int32_t bw = (int32_t)((uint32_t)q->w & 0x3FFFFu), bx = (int32_t)((uint32_t)q->x & 0x3FFFFu),
            by = (int32_t)((uint32_t)q->y & 0x3FFFFu), bz = (int32_t)((uint32_t)q->z & 0x3FFFFu);
    int32_t n[4] = {
        q->w - rnd32(ax * tx + ay * ty + az * tz, 12u) - rnd32(bx * sx + by * sy + bz * sz, 23u),
        q->x + rnd32(aw * tx + ay * tz - az * ty, 12u) + rnd32(bw * sx + by * sz - bz * sy, 23u),
        q->y + rnd32(aw * ty - ax * tz + az * tx, 12u) + rnd32(bw * sy - bx * sz + bz * sx, 23u),
        q->z + rnd32(aw * tz + ax * ty - ay * tx, 12u) + rnd32(bw * sz + bx * sy - by * sx, 23u)};
    renorm_store(q, n);
}

/* Earth-frame component r . m of a Q16.16 field, r a rotation row in Q2.14: the field's 16-bit
 * halves times the row, exact but for the rounding (Q16.16). */
static int32_t row_dot_mag(const int32_t r[3], const int32_t mh[3], const int32_t ml[3])
{
    return (r[0] * mh[0] + r[1] * mh[1] + r[2] * mh[2]) * 4 +
           rnd32(r[0] * ml[0] + r[1] * ml[1] + r[2] * ml[2], 14u);
}

/* r . a in Q10.22 m/s^2 for a row r (Q2.14) and a specific force split as a8 (Q8) and the
 * remainder ar (Q16.16, |ar| <= 128): r a = r a8 + r ar / 2^8, exact but for the rounding. */
static int32_t row_dot_accel(const int32_t r[3], const int32_t a8[3], const int32_t ar[3])
{
    return r[0] * a8[0] + r[1] * a8[1] + r[2] * a8[2] +
           rnd32(r[0] * ar[0] + r[1] * ar[1] + r[2] * ar[2], 8u);
}

/* The horizontal field h (Q16.16 uT), the heading error sine e = mex / h (Q2.30) and the
 * disturbance verdict |(h, mez) - (ref_h, ref_z)|^2 <= tol^2 |m|^2 (the current field, as
 * cf_f32.c). */
typedef struct {
    int32_t h, e;
    int ok;
} mag_eval;

/* The exact evaluation in 64 bits (cold: fields whose horizontal part is tiny). */
COLD static void mag_eval_exact(int32_t mex, int32_t mey, int32_t mez, int32_t ref_h, int32_t ref_z,
                                uint16_t tol2, mag_eval *r)
{
    uint64_t h2 = sq64(mex) + sq64(mey);
    qimu_fix_scaled rs = qimu_fix_rsqrt_u64(h2); /* 1/h = mant 2^(exp-30) */
    r->h = (int32_t)qimu_fix_isqrt_u64(h2);
    uint64_t me2 = h2 + sq64(mez);
    int32_t dmh = r->h - ref_h, dmz = mez - ref_z;
    /* Both Q16.16 fields below 2^29 LSB, so no overflow. */
    r->ok = (sq64(dmh) + sq64(dmz)) >> 16 <= ((me2 >> 16) * tol2) >> 14;
    /* mex / h in Q2.30 = mex mant 2^(exp - 30); |mex| <= h so it fits. */
    int64_t p = (int64_t)mex * (int64_t)rs.mant;
    int32_t e = rs.exp >= 0 ? (int32_t)qimu_sat32(p * ((int64_t)1 << rs.exp))
                            : (int32_t)qimu_sat32(qimu_rshift_round(p, (unsigned)-rs.exp));
    r->e = clamp32(e, ONE);
}

/* 1 / sqrt(x / 2^30) in Q2.14 for x in [2^28, 2^30): first guess from the table at the centres
 * of 24 intervals (within 3 %), two Newton steps y (3 - x y^2) / 2 (error 1.5 d^2 each:
 * below 1e-5, then the Q2.14 rounding). */
static int32_t rsqrt_q14(uint32_t x)
{
    static const uint16_t guess[24] = {31790, 30070, 28602, 27330, 26214, 25225, 24339, 23541,
                                       22817, 22155, 21548, 20988, 20470, 19988, 19539, 19119,
                                       18725, 18354, 18004, 17674, 17361, 17064, 16782, 16514};
    int32_t y = guess[(x >> 25) - 8u];
    for (unsigned i = 0; i < 2u; i++) {
        uint32_t p = (x >> 14) * ((uint32_t)(y * y) >> 14); /* x y^2, Q2.30 */
        y = mul16((int32_t)(((uint32_t)3 << 29) - (p >> 1)), y, 30u);
    }
    return y;
}

/* The same from 16-bit values (docs/fixed-point.md, "Magnetometer"): every field is scaled by
 * 2^-k to below 2^14, one reciprocal square root serves h and e. Returns 0 when the horizontal
 * field is below 2^-4 of the largest value (then the exact evaluation runs). */
static int mag_eval_fast(int32_t mex, int32_t mey, int32_t mez, int32_t ref_h, int32_t ref_z,
                         uint16_t tol2, mag_eval *r)
{
    uint32_t mx = (uint32_t)abs32(mex) | (uint32_t)abs32(mey) | (uint32_t)abs32(mez) |
                  (uint32_t)abs32(ref_h) | (uint32_t)abs32(ref_z);
    /* the least k with mx / 2^k below 2^14 (mx < 2^30), by a binary search */
    unsigned k = 0;
    if (mx >= ((uint32_t)1 << 22)) {
        mx >>= 8;
        k = 8u;
    }
    if (mx >= ((uint32_t)1 << 18)) {
        mx >>= 4;
        k += 4u;
    }
    if (mx >= ((uint32_t)1 << 16)) {
        mx >>= 2;
        k += 2u;
    }
    if (mx >= ((uint32_t)1 << 15)) {
        mx >>= 1;
        k++;
    }
    if (mx >= ((uint32_t)1 << 14)) {
        k++;
    }
    int32_t hx = k ? rnd32(mex, k) : mex, hy = k ? rnd32(mey, k) : mey; /* at most 2^14 */
    uint32_t h2 = (uint32_t)(hx * hx) + (uint32_t)(hy * hy);
    if (h2 < ((uint32_t)1 << 20)) {
        return 0;
    }
    /* h2 4^j in [2^28, 2^30), j in 0..4 */
    unsigned j = 0;
    while (h2 < ((uint32_t)1 << 28)) {
        h2 <<= 2;
        j++;
    }
    int32_t y = rsqrt_q14(h2);
    /* h (scaled by 2^-k) = h2 y 2^-(29 + j); e = hx y 2^(1 + j) in Q2.30. */
    int32_t hs = rnd32((int32_t)(h2 >> 15) * y, 14u + j);
    r->e = clamp32(hx * y * ((int32_t)2 << j), ONE);
    int32_t rh = k ? rnd32(ref_h, k) : ref_h, rz = k ? rnd32(ref_z, k) : ref_z;
    int32_t hz = k ? rnd32(mez, k) : mez;
    int32_t dmh = hs - rh, dmz = hz - rz;
    uint32_t me2 = (uint32_t)(hs * hs) + (uint32_t)(hz * hz);
    r->ok = (uint32_t)(dmh * dmh) + (uint32_t)(dmz * dmz) <= (me2 >> 14) * tol2;
    r->h = hs * ((int32_t)1 << k);
    return 1;
}

/* R(q_es) from the 16-bit high halves of q_es (qh, Q2.14): the rows r1 (east) and r2 (north)
 * in sensor axes, Q2.14, from the nine products of the high halves (Q4.28; half of each entry,
 * rounded once); correct_heading() forms the third row (up) from qh (the 6D update does not
 * keep its products). The integrators form the halves they need themselves. */
typedef struct {
    int32_t qh[4];
    int32_t r1[3], r2[3];
} q30_rows;

static INLINE void rotation_rows(const qimu_cf_q30 *cf, q30_rows *rw)
{
    rw->qh[0] = hi16(cf->q.w);
    rw->qh[1] = hi16(cf->q.x);
    rw->qh[2] = hi16(cf->q.y);
    rw->qh[3] = hi16(cf->q.z);
    int32_t w = rw->qh[0], x = rw->qh[1], y = rw->qh[2], z = rw->qh[3];
    int32_t xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;
    int32_t wx = w * x, wy = w * y, wz = w * z;
    const int32_t half28 = (int32_t)1 << 27;
    rw->r1[0] = rnd32(half28 - yy - zz, 13u);
    rw->r1[1] = rnd32(xy - wz, 13u);
    rw->r1[2] = rnd32(xz + wy, 13u);
    rw->r2[0] = rnd32(xy + wz, 13u);
    rw->r2[1] = rnd32(half28 - xx - zz, 13u);
    rw->r2[2] = rnd32(yz - wx, 13u);
}

/* The magnetometer disturbance verdict me (mag_eval_fast / _exact) applied (as cf_f32.c
 * correct_heading): the reference follows an accepted field (half the heading gain), is taken
 * as it is in the start-up phase, and is re-learned after a rejection longer than
 * mag_reject_max_s (the time one magnetometer sample spans: 1 / mag_rate_hz, or this sample's
 * dt). Returns whether the heading correction applies. */
static INLINE int mag_accept(qimu_cf_q30 *cf, const mag_eval *me, int32_t mez, int fast,
                             uint32_t dt24, const uint16_t *gm, const uint8_t *gs, uint16_t *bits)
{
    const qimu_cf_config_q30 *c = &cf->cfg;
    int32_t h = me->h;
    int ok = me->ok;
    int32_t dmh = h - cf->mag_ref_h, dmz = mez - cf->mag_ref_z;
    if (fast) {
        ok = 1;
        cf->mag_ref_h = h;
        cf->mag_ref_z = mez;
    } else if (ok) {
        const int32_t mm = gm[G_MAG];
        const unsigned ms = gs[G_MAG] + 1u; /* a local: gs is a byte pointer */
        cf->mag_ref_h += mul16(dmh, mm, ms);
        cf->mag_ref_z += mul16(dmz, mm, ms);
    }
    if (ok) {
        cf->t_mag_rej = 0u;
    } else {
        uint32_t span = c->mag_dt != 0u ? (uint32_t)c->mag_dt << 8 : dt24; /* Q8.24 s */
        cf->t_mag_rej = time_add(cf->t_mag_rej, span);
        if (cf->t_mag_rej > time24(c->mag_reject_max)) {
            cf->mag_ref_h = h;
            cf->mag_ref_z = mez;
            cf->t_mag_rej = 0u;
            *bits |= QIMU_CF_FLAG_MAG_RELEARNED;
            ok = 1;
        }
    }
    return ok;
}

/* The heading from a first usable magnetometer sample in an update (correct_heading(), cold):
 * the snap and the field's learning, with the field saturated again here, so that the common
 * sample's copy in correct_heading() needs no place in memory. */
COLD static uint16_t heading_first(qimu_cf_q30 *cf, const qimu_vec3_i32 *mag_q16, int32_t mex,
                                   int32_t mey, uint16_t bits)
{
    qimu_vec3_i32 m = clamp_vec(mag_q16, MAG_LIM);
    cf->bits = bits;
    snap_heading(cf, mex, mey, (int32_t)qimu_fix_isqrt_u64(sq64(mex) + sq64(mey)));
    mag_learn(cf, &m);
    return (uint16_t)(cf->bits | STATE_HEADING);
}

/* The heading correction and the magnetic disturbance test (docs/filter.md, items 5 and 6);
 * out of line (cf_f32.c inlines its correct_heading: the Cortex-M0+ keeps this one's registers
 * out of the 6D update). The rows are formed again here from q (unchanged since tilt_step()):
 * kept from there, they would sit in the frame below which the rest phase's at_rest() runs. */
NOINLINE static uint16_t correct_heading(qimu_cf_q30 *cf, const qimu_vec3_i32 *mag_q16, uint32_t w,
                                         uint32_t dt24, const uint16_t *gm, const uint8_t *gs,
                                         int32_t corr[3], uint16_t bits)
{
    q30_rows rows;
    rotation_rows(cf, &rows);
    const q30_rows *rw = &rows;
    const int fast = (bits & QIMU_CF_FLAG_INITIALIZING) != 0;
    const int32_t *r1 = rw->r1, *r2 = rw->r2;
    const int32_t half28 = (int32_t)1 << 27;
    const int32_t *qh = rw->qh; /* the products of rotation_rows() */
    int32_t v[3] = {rnd32(qh[1] * qh[3] - qh[0] * qh[2], 13u),
                    rnd32(qh[2] * qh[3] + qh[0] * qh[1], 13u),
                    rnd32(half28 - qh[1] * qh[1] - qh[2] * qh[2], 13u)};
    const qimu_cf_config_q30 *c = &cf->cfg;
    qimu_vec3_i32 m = clamp_vec(mag_q16, MAG_LIM);
    int32_t mh[3] = {hi16(m.x), hi16(m.y), hi16(m.z)};
    int32_t ml[3] = {lo16(m.x), lo16(m.y), lo16(m.z)};
    int32_t mex = row_dot_mag(r1, mh, ml);
    int32_t mey = row_dot_mag(r2, mh, ml);
    int32_t mez = row_dot_mag(v, mh, ml);
    if ((m.x == 0 && m.y == 0 && m.z == 0) || (mex == 0 && mey == 0)) {
        cf->skipped.mag = sat_inc(cf->skipped.mag);
        return (uint16_t)(bits | QIMU_CF_FLAG_BAD_MAG);
    }
    if (!(bits & STATE_HEADING)) {
        return heading_first(cf, mag_q16, mex, mey, bits);
    }
    mag_eval me;
    if (!mag_eval_fast(mex, mey, mez, cf->mag_ref_h, cf->mag_ref_z, c->mag_tol2, &me)) {
        mag_eval_exact(mex, mey, mez, cf->mag_ref_h, cf->mag_ref_z, c->mag_tol2, &me);
    }
    int ok = mag_accept(cf, &me, mez, fast, dt24, gm, gs, &bits);
    if (!ok) {
        return (uint16_t)(bits | QIMU_CF_FLAG_MAG_REJECTED);
    }
    /* Heading error about the earth vertical only (Valenti et al. 2015): mex / h, saturated
     * beyond 90 degrees. */
    int32_t e = mey > 0 ? me.e : (mex >= 0 ? ONE : -ONE);
    /* per magnetometer interval with mag_rate_hz (docs/filter.md item 7); the start-up gain
     * then spans that interval whatever this sample's dt (as cf_f32.c) */
    unsigned km = fast ? (unsigned)G_FAST : (unsigned)G_MAG;
    uint16_t kmm = gm[km];
    uint8_t kms = gs[km];
    if (fast && c->mag_dt != 0u) {
        gain_scale(c->gain_m[G_FAST], c->gain_s[G_FAST], dt_ratio(cf, (uint32_t)c->mag_dt << 16),
                   &kmm, &kms);
    }
    if (w != 65536u) {
        kmm = (uint16_t)(((uint32_t)kmm * w) >> 16);
    }
    int32_t ke = mul16(e, kmm, kms + 1u); /* km e / 2, Q2.30 */
    /* per axis, not a loop: v indexed by a loop variable would be kept in this frame */
    corr[0] += mul_q14(ke, v[0]);
    corr[1] += mul_q14(ke, v[1]);
    corr[2] += mul_q14(ke, v[2]);
    return bits;
}

/* One step of the restoring division: the next quotient bit of r / den (r < 2^31). */
static inline void div_bit(uint32_t *r, uint32_t *q, uint32_t den)
{
    uint32_t x = *r << 1, y = *q << 1;
    if (x >= den) {
        x -= den;
        y++;
    }
    *r = x;
    *q = y;
}

/* dt / t as a gain m / 2^s (16 <= s <= 46) for dt < t: restoring division to 15 significant
 * bits (16, m up to 2^16 - 1, when t < 2 dt). Cold: the rest-phase mean takes it only when the
 * reciprocal of ratio_gain() does not apply (t < 2 dt, dt24 = 0: irregular time steps). The
 * quotient's leading zero bits are skipped at once (the remainder only doubles there), then its
 * 15 bits follow in 15 steps, unrolled (16 when no leading bit was skipped). */
COLD static void ratio_gain_div(uint32_t num, uint32_t den, uint16_t *m, uint8_t *s)
{
    if (den >= ((uint32_t)1 << 31)) {
        num >>= 1;
        den >>= 1;
    }
    uint32_t r = num, q = 0u;
    unsigned e = 0;
    if (r == 0u) {
        *m = 0u;
        *s = 46u;
        return;
    }
    /* e = the largest shift (at most 31) with num 2^e < den, i.e. num 2^e <= den - 1, found
     * by a binary search */
    uint32_t dm1 = den - 1u;
    if (r <= (dm1 >> 16)) {
        r <<= 16;
        e = 16u;
    }
    if (r <= (dm1 >> 8)) {
        r <<= 8;
        e += 8u;
    }
    if (r <= (dm1 >> 4)) {
        r <<= 4;
        e += 4u;
    }
    if (r <= (dm1 >> 2)) {
        r <<= 2;
        e += 2u;
    }
    if (r <= (dm1 >> 1)) {
        r <<= 1;
        e++;
    }
    if (e == 0u) {
        div_bit(&r, &q, den);
        e++;
    }
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    div_bit(&r, &q, den);
    *m = (uint16_t)q;
    *s = (uint8_t)(e + 15u);
}

/* The leading bit of a non-zero x by a binary search (five steps). */
static unsigned lead_bit5(uint32_t x)
{
    unsigned n = 0u;
    if (x >> 16) {
        x >>= 16;
        n = 16u;
    }
    if (x >> 8) {
        x >>= 8;
        n += 8u;
    }
    if (x >> 4) {
        x >>= 4;
        n += 4u;
    }
    if (x >> 2) {
        x >>= 2;
        n += 2u;
    }
    return n + (unsigned)(x >> 1);
}

/* x (non-zero) with its leading bit L moved to bit 15: x 2^(15 - L), truncated. */
static uint32_t norm16(uint32_t x, unsigned lead)
{
    return lead >= 15u ? x >> (lead - 15u) : x << (15u - lead);
}

/*
 * dt / t as a gain m / 2^s (m <= 2^15, 16 <= s <= 46), the rest-phase mean's gain
 * (docs/fixed-point.md, "Rest tests"): for 2 dt <= t (and dt > 0) from the reciprocal of t,
 * without a division. t and dt are normalized to 16 bits (t16, d16 in [2^15, 2^16), truncated:
 * relative error below 2^-15 each); 2^31 / t16 starts from a 64-entry table at the centres of
 * the intervals of t16's six bits below its leading one (relative error below 2^-7), one Newton
 * step y (2 - t16 y) brings it below 2^-13 (the error 1 - t16 y squares, and stays on the low
 * side); the quotient d16 y is rounded to 15 significant bits. The gain is thus within 2^-12 of
 * dt / t (the division it replaces truncated at 2^-14); a mean over the rest phase stays a
 * weighted mean, its weights within that of equal ones. Otherwise the restoring division
 * (ratio_gain_div()).
 */
static void ratio_gain(uint32_t dt, uint32_t t, uint16_t *m, uint8_t *s)
{
    static const uint16_t inv[64] = {
        65028, 64035, 63072, 62138, 61231, 60350, 59494, 58662, 57852, 57065, 56299, 55554, 54828,
        54120, 53431, 52759, 52103, 51464, 50840, 50231, 49637, 49056, 48489, 47935, 47393, 46864,
        46346, 45839, 45344, 44859, 44384, 43919, 43464, 43019, 42582, 42154, 41734, 41323, 40920,
        40525, 40137, 39756, 39383, 39017, 38657, 38304, 37958, 37617, 37283, 36954, 36631, 36314,
        36003, 35696, 35395, 35099, 34808, 34521, 34239, 33962, 33689, 33421, 33157, 32897};
    if (dt == 0u || t < 2u * dt) { /* dt < 2^24: no wrap */
        ratio_gain_div(dt, t, m, s);
        return;
    }
    unsigned lt = lead_bit5(t), ld = lead_bit5(dt);
    uint32_t t16 = norm16(t, lt), d16 = norm16(dt, ld);
    int32_t y = inv[(t16 >> 9) - 64u]; /* 2^31 / t16 */
    /* Newton: e = 2^31 - t16 y (|e| < 2^24), y += y e / 2^31 (e >> 9 below 2^15: fits) */
    int32_t e = (int32_t)(((uint32_t)1 << 31) - t16 * (uint32_t)y);
    y += asr32(asr32(e, 9u) * y, 22u);
    /* dt / t = d16 y 2^(ld - lt) / 2^31, d16 y below 2^32 */
    uint32_t p = d16 * (uint32_t)y;
    unsigned sh = 15u + lt - ld;
    uint32_t q;
    if (p >= ((uint32_t)1 << 31)) {
        q = (p >> 17) + ((p >> 16) & 1u);
        sh--;
    } else {
        q = (p >> 16) + ((p >> 15) & 1u);
    }
    if (sh < 16u) { /* dt / t at 1/2 (2 dt = t, rounded up) */
        q = 0x8000u;
        sh = 16u;
    }
    *m = (uint16_t)q;
    *s = (uint8_t)sh;
}

/* At rest the gyro reads its bias: the mean of the detector low-pass over the rest phase so
 * far, t_in (gain dt / t_in), over at most the last rest_tau_s (as cf_f32.c rest_mean); the
 * bias b becomes it. BIAS_VALID once the mean spans half of rest_tau_s. Returns the flags. */
static INLINE uint16_t rest_mean(qimu_cf_q30 *cf, const uint16_t *gm, const uint8_t *gs,
                                 uint32_t dt24, uint32_t t_in, int32_t b[3], uint16_t bits)
{
    uint32_t tau = time24(cf->cfg.rest_tau);
    uint16_t km;
    uint8_t ks;
    cf->t_bias_age = 0u;
    bits |= QIMU_CF_FLAG_AT_REST;
    if (t_in > tau) {
        km = gm[G_REST];
        ks = (uint8_t)(gs[G_REST] + 2u); /* dt / rest_tau = gain / 4 */
    } else if (t_in > dt24) {
        ratio_gain(dt24, t_in, &km, &ks);
    } else {
        km = 0u;
        ks = 16u;
    }
    if (km == 0u) {
        for (unsigned i = 0; i < 3u; i++) {
            b[i] = cf->gyro_lp[i] * 32; /* |lp| <= blim < 2^26 at rest (never) */
        }
    } else {
        for (unsigned i = 0; i < 3u; i++) {
            /* with a gain, the low-pass was tested within 2^21 of rnd32(b, 5) (at_rest()), so
             * the difference fits and needs no saturation */
            int32_t d = (int32_t)((uint32_t)cf->gyro_lp[i] * 32u - (uint32_t)b[i]);
            b[i] += mul16(d, km, ks);
        }
    }
    if (t_in >= tau - tau / 2u) {
        bits |= QIMU_CF_FLAG_BIAS_VALID;
    }
    return bits;
}

/* BIAS_DRIFT_RAD_S2 (cf_private.h) in Q7.25 rad/s per Q8.24 s, times 2^32:
 * round(BIAS_DRIFT_RAD_S2 2^33). */
#define BIAS_DRIFT_Q33 2998453u

/* Whether the gyro low-pass lies within how far a valid bias b (Q2.30) may have drifted since
 * the rest-phase mean last ran (as cf_f32.c at_rest): |lp - b|^2 below (rest_gyro / 16)^2 plus
 * (BIAS_DRIFT_RAD_S2 times that time)^2, in Q7.25 rad/s, the squares in 64 bits (|lp| and |b|
 * are within the bias limit, < 2^26). Once per rest. */
COLD static int within_drift(const qimu_cf_q30 *cf, const int32_t b[3])
{
    uint64_t l2 = 0u;
    for (unsigned i = 0; i < 3u; i++) {
        l2 += sq64(cf->gyro_lp[i] - rnd32(b[i], 5u));
    }
    uint32_t dev = (uint32_t)cf->cfg.rest_gyro << 6; /* rest_gyro / 16 */
    uint32_t drift = (uint32_t)(((uint64_t)cf->t_bias_age * BIAS_DRIFT_Q33) >> 32);
    return l2 < (uint64_t)dev * dev + (uint64_t)drift * drift;
}

/* The rest phase, for a sample whose gyro is still (docs/filter.md, "Rest" and "Gyro bias";
 * as cf_f32.c at_rest): the accelerometer close to its sensor-frame low-pass (Q5.11, started at
 * the first still sample), the gyro low-pass close to the rest-phase mean once at rest, no axis
 * beyond 15.5 m/s^2 and no low-passed rate beyond the bias limit; at rest the bias is the mean
 * of the gyro low-pass over the rest phase (gain dt / t_in), over at most the last rest_tau_s
 * (gain dt / rest_tau_s beyond; from the start of the rest when a valid estimate is
 * confirmed). Out of line: in motion it is not reached.
 * - Each range test is one unsigned comparison of the largest (or, for power-of-two bounds, of
 *   the OR of the) per-axis offset values; not still is an axis at 15.5 m/s^2, a low-passed
 *   rate beyond the bias limit, or the accelerometer 2 m/s^2 from its low-pass (far beyond
 *   rest_accel).
 * - The accelerometer's offset from its low-pass squared in Q2.14 m/s^2 (|eq| <= 2^15 when in
 *   range; out of range the square is not used); the low-pass's from the rest-phase mean in
 *   Q13.19 rad/s (used only when the low-pass is in range, so the wrapped difference of an
 *   out-of-range one and its square do not matter); rest_gyro / 16 in Q13.19 is rest_gyro's
 *   Q1.15 value.
 * - Rest declared now: the mean starts with this sample alone (t_in = dt); the timer is set,
 *   not stepped back by dt, so that a step longer than rest_time_s cannot wrap it; a valid
 *   estimate the low-pass confirms counts as a mean over rest_tau_s, which the rest continues
 *   (as cf_f32.c at_rest). */
NOINLINE static uint16_t at_rest(qimu_cf_q30 *cf, const qimu_vec3_i32 *acc, const uint16_t *gm,
                                 const uint8_t *gs, uint32_t dt24, int32_t b[3], uint16_t bits)
{
    const qimu_cf_config_q30 *c = &cf->cfg;
    const int32_t av[3] = {acc->x, acc->y, acc->z};
    const int32_t acc_ref_max = 1015808; /* 15.5 m/s^2, Q16.16 */
    uint32_t t = cf->t_rest, rest_time = time24(c->rest_time);
    int32_t blim = rnd32(c->bias_limit, 5u); /* Q7.25 */
    const int32_t m = gm[G_REST];
    const unsigned sh = gs[G_REST];
    uint32_t d2 = 0u, l2 = 0u, amax = 0u, eor = 0u, lpmax = 0u, lor = 0u;
    /* eq m / 2^(sh + 3) rounded (|eq m| <= 2^30 in range); beyond a shift of 31 it is 0 */
    const uint32_t lp_m = sh + 3u <= 31u ? (uint32_t)m : 0u;
    const unsigned lp_sh = sh + 3u <= 31u ? sh + 3u : 31u;
    const uint32_t lp_half = (uint32_t)1 << (lp_sh - 1u);
    if (av[0] == 0 && av[1] == 0 && av[2] == 0) {
        /* A bad accelerometer sample leaves the rest timer as it is: one glitch neither
         * declares nor ends a rest. */
        return (uint16_t)(bits | (cf->bits & QIMU_CF_FLAG_AT_REST));
    }
    /* two loops (the accelerometer's, the gyro low-pass's): fewer values live at once on
     * Cortex-M0+ */
    for (unsigned i = 0; i < 3u; i++) {
        int32_t r = t > 0u ? cf->acc_ref[i] * 32 : av[i]; /* Q16.16 */
        int32_t e = av[i] - r;
        uint32_t ao = (uint32_t)av[i] + (uint32_t)(acc_ref_max - 1);
        amax = ao > amax ? ao : amax;
        eor |= (uint32_t)e + 0x20000u;
        uint32_t eq = (uint32_t)rnd32(e, 2u);
        d2 += eq * eq;
        /* the low-pass in Q5.11: r / 2^5 (acc_ref itself once started) + eq m / 2^(sh + 3),
         * from eq (Q2.14) in one product. In range (the rest goes on) it lies between r / 2^5
         * and a / 2^5, both below 15.5 m/s^2, so it fits 16 bits; out of range the product
         * wraps, the rest ends and the low-pass restarts with the next still sample, so the
         * value kept does not matter. */
        int32_t v = rnd32(r, 5u) + asr32((int32_t)(eq * lp_m + lp_half), lp_sh);
        cf->acc_ref[i] = (int16_t)v;
    }
    for (unsigned i = 0; i < 3u; i++) {
        uint32_t lpo = (uint32_t)cf->gyro_lp[i] + (uint32_t)blim;
        lpmax = lpo > lpmax ? lpo : lpmax;
        uint32_t l = (uint32_t)cf->gyro_lp[i] - (uint32_t)rnd32(b[i], 5u);
        lor |= l + 0x200000u;
        uint32_t lq = (uint32_t)asr32((int32_t)(l + 32u), 6u);
        l2 += lq * lq;
    }
    int never =
        amax >= (uint32_t)(2 * acc_ref_max - 1) || lpmax > (uint32_t)(2 * blim) || eor >= 0x40000u;
    int lbig = lor >= 0x400000u;
    uint32_t rg2 = (uint32_t)c->rest_gyro * c->rest_gyro;
    if (never || !(d2 < (uint32_t)c->rest_accel2 << 14) ||
        (t >= rest_time && (lbig || !(l2 < rg2)))) {
        cf->t_rest = 0u;
        return bits;
    }
    if (t < rest_time && time_add(t, dt24) >= rest_time) {
        t = rest_time;
        if ((bits & QIMU_CF_FLAG_BIAS_VALID) && (lbig || !(l2 < rg2)) && !within_drift(cf, b)) {
            /* further from a valid bias than it can have drifted: a slow turn (as cf_f32.c) */
            cf->t_rest = 0u;
            return bits;
        }
        if ((bits & QIMU_CF_FLAG_BIAS_VALID) && !lbig && l2 < rg2) {
            t = time_add(t, time24(c->rest_tau));
        }
    } else {
        t = time_add(t, dt24);
    }
    cf->t_rest = t;
    return t >= rest_time ? rest_mean(cf, gm, gs, dt24, t - rest_time + dt24, b, bits) : bits;
}

/* (g - b)^2 in Q1.15 rad/s, each axis saturated at 2^15: the slow-rotation test of the rest
 * detector for rates far from the bias (cold). */
COLD static uint32_t rest_rate2_exact(const qimu_vec3_i32 *gyro_q25, const int32_t b[3])
{
    const int32_t g[3] = {gyro_q25->x, gyro_q25->y, gyro_q25->z};
    uint32_t u2 = 0u;
    for (unsigned i = 0; i < 3u; i++) {
        /* g clamped to +-2^30 first: the difference then fits, and q16 saturates it at
         * 2^25 either way (|b| < 2^26 in Q7.25) */
        int32_t uq = q16(clamp32(g[i], (int32_t)1 << 30) - rnd32(b[i], 5u), 10u);
        u2 += (uint32_t)(uq * uq);
    }
    return u2;
}

/* One axis of the rest detector's gyro low-pass: lp moves by the gain km / 2^ks towards the
 * rate g; returns their difference in Q1.15 rad/s (saturated), for the test. */
static INLINE int32_t lp_step(int32_t *lp, int32_t g, int32_t km, unsigned ks)
{
    int32_t d = sub_sat(g, *lp);
    *lp += mul16(d, km, ks);
    return q16(d, 10u);
}

/* The rest detector's gyro test (docs/filter.md, "Rest"): the rate close to its low-pass
 * (which it updates; deviation in Q1.15 rad/s for the test) and, once the bias is known, close
 * to the bias. Out of line: fewer values live in the update on Cortex-M0+. */
NOINLINE static int detect_rest(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25, const int32_t b[3],
                                const uint16_t *gm, const uint8_t *gs, uint16_t bits)
{
    const int32_t g[3] = {gyro_q25->x, gyro_q25->y, gyro_q25->z};
    const qimu_cf_config_q30 *c = &cf->cfg;
    /* the gain in locals: gs is a byte pointer, which the stores to gyro_lp could alias */
    const int32_t km = gm[G_REST];
    const unsigned ks = gs[G_REST];
    /* per axis, not a loop: g indexed by a loop variable would be kept in this frame */
    int32_t dq0 = lp_step(&cf->gyro_lp[0], g[0], km, ks);
    int32_t dq1 = lp_step(&cf->gyro_lp[1], g[1], km, ks);
    int32_t dq2 = lp_step(&cf->gyro_lp[2], g[2], km, ks);
    uint32_t d2 = (uint32_t)(dq0 * dq0) + (uint32_t)(dq1 * dq1) + (uint32_t)(dq2 * dq2);
    uint32_t rg2 = (uint32_t)c->rest_gyro * c->rest_gyro;
    int still = d2 < rg2;
    if (still && (bits & QIMU_CF_FLAG_BIAS_VALID)) {
        /* Once the bias is known, a slow steady rotation is not rest (as cf_f32.c). */
        /* The rate from the bias (Q7.25) in wrapped differences: below 2^24 in magnitude
         * (as at rest) none has wrapped or needs saturating. */
        uint32_t ux = (uint32_t)g[0] - (uint32_t)rnd32(b[0], 5u);
        uint32_t uy = (uint32_t)g[1] - (uint32_t)rnd32(b[1], 5u);
        uint32_t uz = (uint32_t)g[2] - (uint32_t)rnd32(b[2], 5u);
        const uint32_t half = (uint32_t)1 << 24;
        uint32_t u2;
        if (((ux + half) | (uy + half) | (uz + half)) < 2u * half) {
            int32_t qx = asr32((int32_t)(ux + 512u), 10u), qy = asr32((int32_t)(uy + 512u), 10u);
            int32_t qz = asr32((int32_t)(uz + 512u), 10u);
            u2 = (uint32_t)(qx * qx) + (uint32_t)(qy * qy) + (uint32_t)(qz * qz);
        } else {
            u2 = rest_rate2_exact(gyro_q25, b);
        }
        still = u2 < ((rg2 >> 3) * 3u); /* REST_BIAS_BAND2 (3/8) of rest_gyro^2 */
    }
    return still;
}

/* How far the accelerometer reads gravity alone, Q16 (as cf_f32.c, gravity_weight()): 1 while
 * |a|^2 is within GRAVITY_TOL1 of g^2, falling linearly to 0 at GRAVITY_TOL2; from a in Q16
 * m/s^2 taken to Q8, where an axis beyond 16 m/s^2 (|a|^2 beyond 2.6 g^2) weighs 0 and the
 * squares of the others sum below 2^26 in Q16. */
COLD static uint32_t gravity_weight(const qimu_vec3_i32 *a)
{
    /* g^2, GRAVITY_TOL1 g^2 and GRAVITY_TOL2 g^2 in Q16 (m/s^2)^2; 2^31 / (TOL2 - TOL1) g^2 */
    const int32_t g2 = 6302622, t1 = 315131, t2 = 945393, inv = 3407;
    const int32_t lim = (int32_t)1 << 12; /* 16 m/s^2 in Q8 */
    int32_t x = a->x >> 8, y = a->y >> 8, z = a->z >> 8;
    if (abs32(x) >= lim || abs32(y) >= lim || abs32(z) >= lim) {
        return 0u;
    }
    int32_t e = abs32(x * x + y * y + z * z - g2);
    if (e <= t1) {
        return 65536u;
    }
    return e >= t2 ? 0u : (uint32_t)((t2 - e) * inv) >> 15;
}

/* Tilt correction (docs/filter.md, item 2, eqs. (3)-(5)) with the gain ka (start-up or
 * running): the specific force in the earth frame (Q2.14 rows x Q8 m/s^2 = Q10.22), its
 * low-passed horizontal part the tilt innovation; adds half the correction rotation to corr and,
 * in motion, moves the bias b. Returns the flags. */
static INLINE uint16_t correct_tilt(qimu_cf_q30 *cf, const q30_rows *rw, const qimu_vec3_i32 *a,
                                    int accel_ok, int fast, unsigned ka, uint16_t was_rej,
                                    uint32_t dt24, uint32_t w, const uint16_t *gm,
                                    const uint8_t *gs, int32_t corr[3], int32_t b[3], uint16_t bits)
{
    const qimu_cf_config_q30 *c = &cf->cfg;
    /* (the gain weighted by w, Q16, re-converging after an over-range: as cf_f32.c) */
    int32_t km = w == 65536u ? gm[ka] : (int32_t)(((uint32_t)gm[ka] * w) >> 16);
    /* the shifts and the bias gain in locals (gs is a byte pointer: a store could alias it) */
    const unsigned ks = gs[ka], kbs = gs[G_BIAS];
    const int32_t kbm = gm[G_BIAS];
    if (!accel_ok) {
        /* still stays the gyro's verdict: at_rest() keeps the rest timer for a bad
         * accelerometer sample (as cf_f32.c). */
        cf->skipped.accel = sat_inc(cf->skipped.accel);
        return (uint16_t)(bits | QIMU_CF_FLAG_BAD_ACCEL);
    }
    int32_t a8[3] = {rnd32(a->x, 8u), rnd32(a->y, 8u), rnd32(a->z, 8u)};
    int32_t ar[3] = {a->x - a8[0] * 256, a->y - a8[1] * 256, a->z - a8[2] * 256};
    int32_t aex = row_dot_accel(rw->r1, a8, ar);
    int32_t aey = row_dot_accel(rw->r2, a8, ar);
    int32_t ddx = sub_sat(aex, cf->acc_lp_x), ddy = sub_sat(aey, cf->acc_lp_y);
    /* k1 = 2 k2 */
    cf->acc_lp_x += 2 * mul16(ddx, km, ks);
    cf->acc_lp_y += 2 * mul16(ddy, km, ks);
    /* f = acc_lp / g in Q2.14, saturated at +-1.4. */
    int32_t fx = clamp32(mul16(cf->acc_lp_x, FG_M, FG_S), F_LIM);
    int32_t fy = clamp32(mul16(cf->acc_lp_y, FG_M, FG_S), F_LIM);
    /* Hysteresis (as cf_f32.c): once paused, the correction resumes only below half the
     * threshold. */
    uint32_t lim2 = (uint32_t)c->accel_sin * c->accel_sin;
    int inside = (uint32_t)(fx * fx) + (uint32_t)(fy * fy) <= (was_rej ? lim2 >> 2 : lim2);
    int run = fast || inside;
    if (!fast) {
        /* the rejection time (the start-up time while fast): a budget, earned back at the
         * rate it is spent (as cf_f32.c) */
        uint32_t tr = cf->t_phase;
        cf->t_phase = !inside ? time_add(tr, dt24) : (tr > dt24 ? tr - dt24 : 0u);
        run = run || cf->t_phase > time24(c->accel_recovery);
    }
    if (!run) {
        return (uint16_t)(bits | QIMU_CF_FLAG_ACCEL_REJECTED);
    }
    /* Earth-frame correction (f_y, -f_x, 0) / g in sensor axes, Q2.30; k2 e / 2 into corr.
     * Written out per axis, not as a loop: the rows indexed by a loop variable were kept in
     * memory, in tilt_step()'s frame. */
    const int32_t e[3] = {(fy * rw->r1[0] - fx * rw->r2[0]) * 4,
                          (fy * rw->r1[1] - fx * rw->r2[1]) * 4,
                          (fy * rw->r1[2] - fx * rw->r2[2]) * 4};
    corr[0] = mul16(e[0], km, ks + 1u);
    corr[1] = mul16(e[1], km, ks + 1u);
    corr[2] = mul16(e[2], km, ks + 1u);
    if (!fast) {
        b[0] -= mul16(e[0], kbm, kbs);
        b[1] -= mul16(e[1], kbm, kbs);
        b[2] -= mul16(e[2], kbm, kbs);
    }
    return bits;
}

/* At rest the rest phase's mean becomes the bias (at_rest()); in motion the rest timer is
 * reset. Then the bias b, clamped to the bias limit, is stored. Returns the flags. */
static INLINE uint16_t rest_and_bias(qimu_cf_q30 *cf, const qimu_vec3_i32 *a, int still,
                                     const uint16_t *gm, const uint8_t *gs, uint32_t dt24,
                                     int32_t b[3], uint16_t bits)
{
    cf->t_bias_age = time_add(cf->t_bias_age, dt24); /* the rest-phase mean sets it to 0 */
    if (!still) {
        cf->t_rest = 0u;
    } else {
        bits = at_rest(cf, a, gm, gs, dt24, b, bits);
    }
    int32_t blim = cf->cfg.bias_limit;
    for (unsigned i = 0; i < 3u; i++) {
        cf->bias[i] = clamp32(b[i], blim);
    }
    return bits;
}

/* What remains of the propagation after propagate(). */
enum { STEP_DONE, STEP_SMALL, STEP_FAST, STEP_EXACT };

/* Half rotation vector theta = (w - b) dt / 2 + c / 2, Q2.30: u (Q7.25) dt (Q0.32) / 2^28
 * from four 16 x 16 products. Steps beyond the fast range (or a heading just set: big) take the
 * exact path (docs/filter.md, "Propagation"), which applies integrate_wide() once within its
 * range (a 2000 deg/s gyro at 100 Hz: over-range). The tiny steps are integrated here; for the
 * others theta replaces c in corr_th (the exact path keeps c) and the integrator to run is
 * returned: update() calls it after this frame is gone, so that the integrators' frames (the
 * largest of an update) stack on update()'s alone (Cortex-M0+ code has no tail calls). */
NOINLINE static unsigned propagate(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25, uint32_t dt,
                                   int32_t corr_th[3], int big)
{
    const int32_t *corr = corr_th;
    const int32_t g[3] = {gyro_q25->x, gyro_q25->y, gyro_q25->z};
    int32_t ub[3];
    for (unsigned i = 0; i < 3u; i++) {
        ub[i] = sub_sat(g[i], rnd32(cf->bias[i], 5u));
    }
    int32_t th[3];
    int32_t dh = (int32_t)(dt >> 16), dl = (int32_t)(dt & 0xFFFFu);
    for (unsigned i = 0; i < 3u && !big; i++) {
        int32_t uh = asr32(ub[i], 16u);
        uint32_t ul = (uint32_t)ub[i] & 0xFFFFu;
        int32_t hh = uh * dh;
        if (hh >= ((int32_t)1 << 21) || hh <= -((int32_t)1 << 21)) {
            big = 1;
            break;
        }
        int32_t mid = asr32(uh * dl, 2u) + (int32_t)((ul * (uint32_t)dh) >> 2) +
                      (int32_t)((ul * (uint32_t)dl) >> 18);
        th[i] = hh * 16 + rnd32(mid, 10u) + corr[i];
        big = th[i] >= FAST_TH_LIM || th[i] <= -FAST_TH_LIM;
    }
    if (big) {
        return STEP_EXACT;
    }
    if (th[0] < TINY_TH_LIM && th[0] > -TINY_TH_LIM && th[1] < TINY_TH_LIM &&
        th[1] > -TINY_TH_LIM && th[2] < TINY_TH_LIM && th[2] > -TINY_TH_LIM) {
        integrate_tiny(&cf->q, th[0], th[1], th[2]);
        return STEP_DONE;
    }
    corr_th[0] = th[0];
    corr_th[1] = th[1];
    corr_th[2] = th[2];
    return th[0] < SMALL_TH_LIM && th[0] > -SMALL_TH_LIM && th[1] < SMALL_TH_LIM &&
                   th[1] > -SMALL_TH_LIM && th[2] < SMALL_TH_LIM && th[2] > -SMALL_TH_LIM
               ? STEP_SMALL
               : STEP_FAST;
}

/* The integrator propagate() left to run: theta (or, for the exact path, c) in ct. */
static INLINE void integrate_step(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25, uint32_t dt,
                                  const int32_t ct[3], unsigned step)
{
    if (step == STEP_FAST) {
        integrate_fast(&cf->q, ct[0], ct[1], ct[2]);
    } else if (step == STEP_SMALL) {
        integrate_small(&cf->q, ct[0], ct[1], ct[2]);
    } else if (step == STEP_EXACT) {
        integrate_exact(cf, gyro_q25, dt, ct);
    }
}

/* The start-up phase ends at startup_s (as cf_f32.c). Returns the flags. */
static INLINE uint16_t advance_startup(qimu_cf_q30 *cf, int fast, uint32_t dt24, uint16_t bits)
{
    if (fast) {
        uint32_t t = time_add(cf->t_phase, dt24);
        if (t >= time24(cf->cfg.startup)) {
            t = 0u;
            bits &= (uint16_t) ~(QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_GYRO_OVERRANGE);
        }
        cf->t_phase = t;
    }
    return bits;
}

/* The flags an update starts from: the carried state (INITIALIZING is the start-up phase's
 * state and is carried, as in cf_f32.c) and the gyro's over-range against the full scale. */
static INLINE uint16_t input_bits(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25)
{
    const int32_t g[3] = {gyro_q25->x, gyro_q25->y, gyro_q25->z};
    const qimu_cf_config_q30 *c = &cf->cfg;
    uint16_t bits =
        (uint16_t)(cf->bits & (FRAME_MASK | STATE_INIT | STATE_HEADING | QIMU_CF_FLAG_BIAS_VALID |
                               QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_GYRO_OVERRANGE));
    if (c->gyro_range != 0u) {
        int32_t lim = (int32_t)c->gyro_range * 65536; /* Q7.25 */
        if (abs32(g[0]) >= lim || abs32(g[1]) >= lim || abs32(g[2]) >= lim) {
            /* The rotation beyond the full scale is lost: the start-up phase re-converges,
             * on gravity-only samples (as cf_f32.c, check_gyro()). */
            bits |= QIMU_CF_FLAG_GYRO_OVERRANGE | QIMU_CF_FLAG_INITIALIZING;
            cf->t_phase = 0u;
        }
    }
    return bits;
}

/* The first sample's tilt (first_sample()): the flags, and the tilt from a usable
 * accelerometer sample (not normalized yet); 0 when the sample is zero (the filter stays
 * uninitialized). */
COLD static int first_tilt(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                           const qimu_vec3_i32 *accel_q16)
{
    uint16_t bits = input_bits(cf, gyro_q25);
    qimu_vec3_i32 a = clamp_vec(accel_q16, ACCEL_LIM);
    if (a.x == 0 && a.y == 0 && a.z == 0) {
        cf->skipped.accel = sat_inc(cf->skipped.accel);
        cf->bits = (uint16_t)(bits | QIMU_CF_FLAG_BAD_ACCEL | QIMU_CF_FLAG_INITIALIZING);
        return 0;
    }
    cf->bits = bits;
    init_tilt(cf, &a);
    return 1;
}

/* The first sample's heading (first_sample()): from a magnetometer sample with a horizontal
 * part, the snap and the field's learning. */
COLD static void first_heading(qimu_cf_q30 *cf, const qimu_vec3_i32 *mag_q16)
{
    qimu_vec3_i32 m0 = clamp_vec(mag_q16, MAG_LIM);
    int32_t e[3];
    if (first_field(cf, &m0, e)) {
        snap_heading(cf, e[0], e[1], e[2]);
        cf->bits |= STATE_HEADING;
        mag_learn(cf, &m0);
    }
}

/* Until the tilt is known, the first usable accelerometer sample sets it (and a magnetometer
 * sample the heading); a zero one leaves the filter uninitialized. Returns 0 when the sample
 * ends here; otherwise update() follows with the filter initialized. Run by the entry points
 * before update(), so that the initialization's calls (64-bit square roots, the heading snap)
 * do not stack on the update's frame; as cf_f32.c init_from, in calls one after the other
 * (none inside another: the tilt's 64-bit values, the library calls with their quaternion
 * copies and the normalizations do not stack), from the entry point's frame. */
static INLINE int first_sample(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                               const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16)
{
    if (!first_tilt(cf, gyro_q25, accel_q16)) {
        return 0;
    }
    normalize_state(&cf->q);
    cf->bits |= STATE_INIT;
    cf->t_phase = 0u;
    if (mag_q16 != NULL) {
        first_heading(cf, mag_q16);
    }
    /* The rest detector's low-pass starts at the first rate (as cf_f32.c). */
    cf->gyro_lp[0] = gyro_q25->x;
    cf->gyro_lp[1] = gyro_q25->y;
    cf->gyro_lp[2] = gyro_q25->z;
    return 1;
}

/* The tilt step of one update: the rotation rows (rotation_rows()) and the tilt correction
 * (correct_tilt()), out of correct()'s frame, so that their values are not on the stack when
 * the rest phase's at_rest() and the heading correction run; the bias b is the filter's own
 * (correct() clamps it in rest_and_bias()). */
NOINLINE static uint16_t tilt_step(qimu_cf_q30 *cf, const qimu_vec3_i32 *a, uint32_t dt24,
                                   uint32_t w, const uint16_t *gm, const uint8_t *gs,
                                   int32_t corr[3], uint16_t bits)
{
    q30_rows rw;
    rotation_rows(cf, &rw);
    int accel_ok = a->x != 0 || a->y != 0 || a->z != 0;
    int fast = (bits & QIMU_CF_FLAG_INITIALIZING) != 0;
    unsigned ka = fast ? (unsigned)G_FAST : (unsigned)G_ACCEL;
    uint16_t was_rej = (uint16_t)(cf->bits & QIMU_CF_FLAG_ACCEL_REJECTED);
    return correct_tilt(cf, &rw, a, accel_ok, fast, ka, was_rej, dt24, w, gm, gs, corr, cf->bias,
                        bits);
}

/* A time step other than the configured one, and the per-step gains rescaled to it
 * (qimu_cf_update_dt_q30()); NULL where the update takes the configured ones. */
typedef struct {
    uint32_t dt;
    uint16_t gm[QIMU_CF_Q30_GAINS];
    uint8_t gs[QIMU_CF_Q30_GAINS];
} q30_rate;

/* The corrections of one update (update()): the inputs checked (saturated by their formats;
 * over-range against the full scale), then the named steps in the order cf_f32.c's update runs
 * them: rotation_rows, detect_rest, correct_tilt, rest_and_bias, correct_heading, and
 * advance_startup (which cf_f32.c runs after the propagation; the propagation reads neither
 * the flags nor the start-up time). Writes half the correction rotation to corr; returns
 * whether the heading was just set (the propagation then takes the exact path). */
NOINLINE static int correct(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                            const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                            int32_t corr[3], const q30_rate *rate)
{
    const uint32_t dt = rate != NULL ? rate->dt : cf->cfg.dt;
    const uint16_t *gm = rate != NULL ? rate->gm : cf->cfg.gain_m;
    const uint8_t *gs = rate != NULL ? rate->gs : cf->cfg.gain_s;
    const qimu_vec3_i32 *pa = accel_q16; /* within ACCEL_LIM (correct_clamped()) */
    const qimu_vec3_i32 a = *pa;
    int accel_ok = a.x != 0 || a.y != 0 || a.z != 0;
    uint32_t dt24 = (dt >> 8) + ((dt >> 7) & 1u); /* Q8.24 s */
    uint16_t bits = input_bits(cf, gyro_q25);
    int fast = (bits & QIMU_CF_FLAG_INITIALIZING) != 0;
    corr[0] = corr[1] = corr[2] = 0;
    /* the bias is worked on in place: each step reads it as the previous one left it, and
     * rest_and_bias() clamps it */
    int still = detect_rest(cf, gyro_q25, cf->bias, gm, gs, bits);
    uint32_t w = 65536u, dt_start = dt24; /* the start-up time this sample counts */
    if (fast && (bits & QIMU_CF_FLAG_GYRO_OVERRANGE)) {
        /* re-converging after an over-range: the start-up gains and time weighted by how far
         * the sample reads gravity alone (as cf_f32.c) */
        w = accel_ok ? gravity_weight(pa) : 0u;
        dt_start = (uint32_t)(((uint64_t)dt24 * w) >> 16);
        if (w == 0u) {
            bits |= QIMU_CF_FLAG_ACCEL_REJECTED;
        }
    }
    bits = tilt_step(cf, pa, dt24, w, gm, gs, corr, bits);
    bits = rest_and_bias(cf, pa, still, gm, gs, dt24, cf->bias, bits);
    int resplit = 0;
    if (mag_q16 != NULL) {
        uint16_t before = bits;
        bits = correct_heading(cf, mag_q16, w, dt24, gm, gs, corr, bits);
        resplit = (bits & STATE_HEADING) && !(before & STATE_HEADING);
    } else if (cf->bits & QIMU_CF_FLAG_MAG_REJECTED) {
        bits |= QIMU_CF_FLAG_MAG_REJECTED;
    }
    cf->bits = advance_startup(cf, fast, dt_start, bits);
    return resplit;
}

/* correct() for an accelerometer sample beyond ACCEL_LIM on some axis (cold): with the sample
 * saturated to it, in this frame, so that the common sample needs no copy in correct()'s. */
COLD static int correct_clamped(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                                const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                                int32_t corr[3], const q30_rate *rate)
{
    qimu_vec3_i32 a = clamp_vec(accel_q16, ACCEL_LIM);
    return correct(cf, gyro_q25, &a, mag_q16, corr, rate);
}

/* correct() on an accelerometer sample saturated to ACCEL_LIM per axis. */
static INLINE int correct_any(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                              const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                              int32_t corr[3], const q30_rate *rate)
{
    const qimu_vec3_i32 *a = accel_q16;
    if (a->x > ACCEL_LIM || a->x < -ACCEL_LIM || a->y > ACCEL_LIM || a->y < -ACCEL_LIM ||
        a->z > ACCEL_LIM || a->z < -ACCEL_LIM) {
        return correct_clamped(cf, gyro_q25, accel_q16, mag_q16, corr, rate);
    }
    return correct(cf, gyro_q25, accel_q16, mag_q16, corr, rate);
}

/* One update of an initialized filter (first_sample()) at the configured time step, or at
 * another one with its gains (rate; docs/filter.md, "One update"). The corrections, the
 * propagation's theta and the integrator are three calls side by side, none inside another:
 * only corr, half the correction rotation over this step (Q2.30 rad), then theta, passes
 * between them. Four arguments, all in registers, so that the entry points reach it by a tail
 * call where the target's code has them (their frames are then gone below it). */
NOINLINE static void update(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                            const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16)
{
    int32_t corr[3];
    int big = correct_any(cf, gyro_q25, accel_q16, mag_q16, corr, NULL);
    unsigned step = propagate(cf, gyro_q25, cf->cfg.dt, corr, big);
    integrate_step(cf, gyro_q25, cf->cfg.dt, corr, step);
}

/* The same at another time step (rate). */
NOINLINE static void update_dt(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                               const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                               const q30_rate *rate)
{
    int32_t corr[3];
    int big = correct_any(cf, gyro_q25, accel_q16, mag_q16, corr, rate);
    unsigned step = propagate(cf, gyro_q25, rate->dt, corr, big);
    integrate_step(cf, gyro_q25, rate->dt, corr, step);
}

/* The first sample, then (a tail call) the update; apart, so that the entry point stays a
 * test and a tail call (no registers saved for the first_sample() call). */
COLD static void update_first(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                              const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16)
{
    if (first_sample(cf, gyro_q25, accel_q16, mag_q16)) {
        update(cf, gyro_q25, accel_q16, mag_q16);
    }
}

void qimu_cf_update_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                        const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16)
{
    if (!(cf->bits & STATE_INIT)) {
        update_first(cf, gyro_q25, accel_q16, mag_q16);
        return;
    }
    update(cf, gyro_q25, accel_q16, mag_q16);
}

void qimu_cf_update_dt_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                           const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                           uint32_t dt)
{
    const qimu_cf_config_q30 *c = &cf->cfg;
    if (dt == 0u || dt > ((uint32_t)c->max_gap << 16)) {
        uint16_t bits = (uint16_t)(cf->bits & (FRAME_MASK | STATE_INIT | STATE_HEADING |
                                               QIMU_CF_FLAG_BIAS_VALID));
        cf->skipped.samples = sat_inc(cf->skipped.samples);
        if (dt == 0u) {
            bits |= QIMU_CF_FLAG_DT_INVALID;
            bits |= (uint16_t)(cf->bits & (QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_AT_REST |
                                           QIMU_CF_FLAG_GYRO_OVERRANGE));
        } else {
            bits |= QIMU_CF_FLAG_GAP | QIMU_CF_FLAG_INITIALIZING;
            cf->t_phase = 0u;
            cf->t_rest = 0u;
        }
        cf->bits = bits;
        return;
    }
    if (!(cf->bits & STATE_INIT) && !first_sample(cf, gyro_q25, accel_q16, mag_q16)) {
        return;
    }
    if (dt == c->dt) {
        update(cf, gyro_q25, accel_q16, mag_q16);
        return;
    }
    if (dt > LONG_STEP_Q32 && dt / LONG_STEP_PERIODS > c->dt && (cf->bits & STATE_INIT)) {
        /* a long time step: the start-up phase begins with this sample (as cf_f32.c) */
        cf->t_phase = 0u;
        cf->bits |= QIMU_CF_FLAG_INITIALIZING;
    }
    uint32_t rho = dt_ratio(cf, dt); /* dt / dt_cfg, Q16.16 */
    q30_rate r;
    r.dt = dt;
    for (unsigned i = 0; i < (unsigned)QIMU_CF_Q30_GAINS; i++) {
        gain_scale(c->gain_m[i], c->gain_s[i], rho, &r.gm[i], &r.gs[i]);
    }
    update_dt(cf, gyro_q25, accel_q16, mag_q16, &r);
}

uint16_t qimu_cf_flags_q30(const qimu_cf_q30 *cf)
{
    return (uint16_t)(cf->bits & FLAGS_PUBLIC);
}

qimu_cf_counters qimu_cf_skipped_q30(const qimu_cf_q30 *cf)
{
    return cf->skipped;
}

qimu_quat_q30 qimu_cf_quat_q30(const qimu_cf_q30 *cf)
{
    qimu_quat_q30 q = qimu_quat_normalize_q30(
        qimu_quat_mul_q30(qimu_quat_mul_q30(frame_quat(cf->bits), cf->q), cf->cfg.align));
    if (q.w < 0 || (q.w == 0 && (q.x < 0 || (q.x == 0 && (q.y < 0 || (q.y == 0 && q.z < 0)))))) {
        q.w = -q.w;
        q.x = -q.x;
        q.y = -q.y;
        q.z = -q.z;
    }
    return q;
}

void qimu_cf_set_quat_q30(qimu_cf_q30 *cf, const qimu_quat_q30 *q_eb)
{
    if (q_eb->w == 0 && q_eb->x == 0 && q_eb->y == 0 && q_eb->z == 0) {
        return;
    }
    qimu_quat_q30 q = qimu_quat_normalize_q30(*q_eb);
    q = qimu_quat_mul_q30(qimu_quat_mul_q30(qimu_quat_conj_q30(frame_quat(cf->bits)), q),
                          qimu_quat_conj_q30(cf->cfg.align));
    cf->q = qimu_quat_normalize_q30(q);
    cf->bits |= STATE_INIT | STATE_HEADING;
}

void qimu_cf_matrix_q30(const qimu_cf_q30 *cf, int32_t m[3][3])
{
    qimu_quat_q30 q = qimu_cf_quat_q30(cf);
    static const qimu_vec3_i32 axes[3] = {{ONE, 0, 0}, {0, ONE, 0}, {0, 0, ONE}};
    for (unsigned j = 0; j < 3u; j++) {
        qimu_vec3_i32 col = qimu_quat_rotate_q30(q, axes[j]);
        m[0][j] = col.x;
        m[1][j] = col.y;
        m[2][j] = col.z;
    }
}

void qimu_cf_euler_q30(const qimu_cf_q30 *cf, int32_t *yaw_q29, int32_t *pitch_q29,
                       int32_t *roll_q29)
{
    qimu_quat_to_euler_zyx_q30(qimu_cf_quat_q30(cf), yaw_q29, pitch_q29, roll_q29);
}

int32_t qimu_cf_heading_q30(const qimu_cf_q30 *cf)
{
    qimu_vec3_i32 ex = {ONE, 0, 0};
    qimu_vec3_i32 bx = qimu_quat_rotate_q30(qimu_quat_mul_q30(cf->q, cf->cfg.align), ex);
    int32_t h = (int32_t)qimu_rshift_round(qimu_fix_atan2_q29(bx.x, bx.y), 1u); /* Q4.28 */
    return h < 0 ? h + TWO_PI_Q28 : h;
}

void qimu_cf_set_heading_q30(qimu_cf_q30 *cf, int32_t heading_q28)
{
    /* Angle difference wrapped to (-pi, pi] (Q4.28); a counter-clockwise turn about up by
     * alpha lowers the heading by alpha. */
    int64_t diff = (int64_t)qimu_cf_heading_q30(cf) - heading_q28;
    while (diff > TWO_PI_Q28 / 2) {
        diff -= TWO_PI_Q28;
    }
    while (diff <= -(TWO_PI_Q28 / 2)) {
        diff += TWO_PI_Q28;
    }
    qimu_vec3_i32 up = {0, 0, ONE};
    qimu_quat_q30 qz = qimu_quat_from_axis_angle_q30(up, (int32_t)(diff * 2));
    cf->q = qimu_quat_normalize_q30(qimu_quat_mul_q30(qz, cf->q));
}

qimu_vec3_i32 qimu_cf_gravity_q30(const qimu_cf_q30 *cf)
{
    qimu_vec3_i32 up = {0, 0, G_Q16};
    return qimu_quat_rotate_inv_q30(cf->q, up);
}

qimu_vec3_i32 qimu_cf_linear_accel_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *accel_q16)
{
    qimu_vec3_i32 gr = qimu_cf_gravity_q30(cf);
    qimu_vec3_i32 r = {qimu_fix_sub_sat(accel_q16->x, gr.x), qimu_fix_sub_sat(accel_q16->y, gr.y),
                       qimu_fix_sub_sat(accel_q16->z, gr.z)};
    return r;
}

qimu_vec3_i32 qimu_cf_earth_accel_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *accel_q16)
{
    return qimu_quat_rotate_q30(qimu_quat_mul_q30(frame_quat(cf->bits), cf->q),
                                qimu_cf_linear_accel_q30(cf, accel_q16));
}

qimu_vec3_i32 qimu_cf_bias_q30(const qimu_cf_q30 *cf)
{
    qimu_vec3_i32 b = {(int32_t)qimu_rshift_round(cf->bias[0], 5u),
                       (int32_t)qimu_rshift_round(cf->bias[1], 5u),
                       (int32_t)qimu_rshift_round(cf->bias[2], 5u)};
    return b;
}

void qimu_cf_set_bias_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *bias_q25)
{
    cf->bias[0] = (int32_t)qimu_sat32((int64_t)clamp32(bias_q25->x, INT32_MAX) * 32);
    cf->bias[1] = (int32_t)qimu_sat32((int64_t)clamp32(bias_q25->y, INT32_MAX) * 32);
    cf->bias[2] = (int32_t)qimu_sat32((int64_t)clamp32(bias_q25->z, INT32_MAX) * 32);
    for (unsigned i = 0; i < 3u; i++) {
        cf->bias[i] = clamp32(cf->bias[i], cf->cfg.bias_limit);
    }
    cf->t_bias_age = UINT32_MAX; /* BIAS_AGE_SET_S: the next rest may correct it by any amount */
    cf->bits |= QIMU_CF_FLAG_BIAS_VALID;
}

/* Standard gravity in Q10.22 m/s^2, the format of the accelerometer low-pass (even: halving it
 * is exact). */
#define G_Q22 41132072

/* A per-step gain m / 2^s at the configured dt as a rate, Q16.16 1/s, saturated:
 * (m / 2^s) / (dt / 2^32) with 2^32 / dt = inv_dt 2^(17 - L), L the leading bit of dt
 * (q30_inv_dt()). */
static int32_t gain_rate_q16(const qimu_cf_q30 *cf, uint16_t m, uint8_t s)
{
    uint64_t p = (uint64_t)m * cf->inv_dt;           /* <= 2^30 */
    int e = 33 - (int)lead_bit(cf->cfg.dt) - (int)s; /* in [-44, 15] */
    if (e >= 0) {
        p <<= (unsigned)e;
    } else {
        unsigned n = (unsigned)-e;
        p = (p + ((uint64_t)1 << (n - 1u))) >> n;
    }
    return p > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)p;
}

/* round(num / den) for 0 < den < 2^32 and num < 2^62: restoring division, one quotient bit
 * per step (no division helper; the getter is off the update path). */
static uint64_t udiv_round_u64(uint64_t num, uint32_t den)
{
    uint64_t q = 0u, r = 0u;
    num += den >> 1;
    for (unsigned i = 64u; i-- > 0u;) {
        r = (r << 1) | ((num >> i) & 1u);
        if (r >= den) {
            r -= den;
            q |= (uint64_t)1 << i;
        }
    }
    return q;
}

void qimu_cf_get_internals_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *mag_q16,
                               qimu_cf_internals_q30 *out)
{
    const qimu_cf_config_q30 *c = &cf->cfg;
    int fast = (cf->bits & QIMU_CF_FLAG_INITIALIZING) != 0;
    /* Tilt innovation: atan2(|acc_lp|, g), both Q10.22 (halved when |acc_lp| needs 32 bits). */
    uint32_t f = qimu_fix_isqrt_u64(sq64(cf->acc_lp_x) + sq64(cf->acc_lp_y));
    int32_t g = G_Q22;
    if (f > (uint32_t)INT32_MAX) {
        f = (f >> 1) + (f & 1u);
        g = G_Q22 / 2;
    }
    out->tilt_innovation_rad_q29 = qimu_fix_atan2_q29((int32_t)f, g);
    out->heading_innovation_rad_q29 = 0;
    out->heading_valid = 0;
    if (mag_q16 != NULL && (cf->bits & STATE_HEADING)) {
        qimu_vec3_i32 m = clamp_vec(mag_q16, MAG_LIM);
        qimu_vec3_i32 me = qimu_quat_rotate_q30(cf->q, m); /* field, internal ENU, Q16.16 */
        if (me.x != 0 || me.y != 0) {
            out->heading_innovation_rad_q29 = qimu_fix_atan2_q29(me.x, me.y); /* from north */
            out->heading_valid = 1;
        }
    }
    /* t_phase times the start-up while INITIALIZING (the rejection is held at zero then). */
    out->accel_reject_s_q24 = fast ? 0u : cf->t_phase;
    out->mag_reject_s_q24 = cf->t_mag_rej;
    out->rest_s_q24 = cf->t_rest;
    out->rest_gyro_lp_rad_s_q25.x = cf->gyro_lp[0];
    out->rest_gyro_lp_rad_s_q25.y = cf->gyro_lp[1];
    out->rest_gyro_lp_rad_s_q25.z = cf->gyro_lp[2];
    unsigned kt = fast ? (unsigned)G_FAST : (unsigned)G_ACCEL;
    out->tilt_gain_per_s_q16 = gain_rate_q16(cf, c->gain_m[kt], c->gain_s[kt]);
    if (fast) {
        out->heading_gain_per_s_q16 = out->tilt_gain_per_s_q16;
    } else if (c->mag_dt != 0u) {
        /* per magnetometer interval mag_dt (Q0.16 s): gain 2^32 / mag_dt / 2^s in Q16.16 */
        uint64_t r = udiv_round_u64((uint64_t)c->gain_m[G_MAG] << 32, c->mag_dt);
        r = (r + ((uint64_t)1 << (c->gain_s[G_MAG] - 1u))) >> c->gain_s[G_MAG];
        out->heading_gain_per_s_q16 = r > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)r;
    } else {
        out->heading_gain_per_s_q16 = gain_rate_q16(cf, c->gain_m[G_MAG], c->gain_s[G_MAG]);
    }
    out->mag_ref_h_ut_q16 = cf->mag_ref_h;
    out->mag_ref_z_ut_q16 = cf->mag_ref_z;
}
