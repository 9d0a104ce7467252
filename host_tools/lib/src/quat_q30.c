/* SPDX-License-Identifier: MIT */
#include "qimu/quat_q30.h"

#include "fix_core.h"

/* ---------------------------------------------------------------------------------------------
 * Helpers
 * ------------------------------------------------------------------------------------------- */

/* A sum of four products of two int32 (each |p| <= 2^62) in Q6.58 (value * 2^58): each product
 * is pre-shifted by 2 so that four full-scale products cannot overflow. */
static int64_t sum4_q58(int64_t p0, int64_t p1, int64_t p2, int64_t p3)
{
    return qimu_asr64(p0, 2u) + qimu_asr64(p1, 2u) + qimu_asr64(p2, 2u) + qimu_asr64(p3, 2u);
}

/* round(sum / 2^30) of the same, saturated; the floor of the pre-shift changes the sum by less
 * than 2^-28 LSB of the result. */
static int32_t sum4_q30(int64_t p0, int64_t p1, int64_t p2, int64_t p3)
{
    int64_t s = sum4_q58(p0, p1, p2, p3);
    return qimu_sat32(qimu_rshift_round(s, 28u));
}

/* v^2 with INT32_MIN counted as -INT32_MAX, so that four squares add up below 2^64. */
static uint64_t square_u64(int32_t v)
{
    int64_t a = (v == INT32_MIN) ? -(int64_t)INT32_MAX : (int64_t)v;
    return (uint64_t)(a * a);
}

/* Scale n components by 1/sqrt(n2) (n2 = their exact sum of squares, non-zero) so that they
 * form a unit vector in Q2.30: c * 2^30 / sqrt(n2) = c * mant * 2^exp, exp in [-32, 0]. */
static void scale_to_unit(int32_t *c, int n, uint64_t n2)
{
    qimu_fix_scaled r = qimu_fix_rsqrt_u64(n2);
    unsigned shift = (unsigned)(-r.exp);
    int i;
    for (i = 0; i < n; ++i) {
        int64_t v = (c[i] == INT32_MIN) ? -(int64_t)INT32_MAX : (int64_t)c[i];
        v *= (int64_t)r.mant; /* |v| < 2^62 + 2^32 */
        c[i] = qimu_sat32(shift == 0u ? v : qimu_rshift_round(v, shift));
    }
}

static qimu_quat_q30 quat(int32_t w, int32_t x, int32_t y, int32_t z)
{
    qimu_quat_q30 q;
    q.w = w;
    q.x = x;
    q.y = y;
    q.z = z;
    return q;
}

static uint64_t norm_sq_u64(qimu_quat_q30 q)
{
    return square_u64(q.w) + square_u64(q.x) + square_u64(q.y) + square_u64(q.z);
}

/* ---------------------------------------------------------------------------------------------
 * Algebra
 * ------------------------------------------------------------------------------------------- */

qimu_quat_q30 qimu_quat_identity_q30(void)
{
    return quat(QIMU_Q30_ONE, 0, 0, 0);
}

qimu_quat_q30 qimu_quat_add_q30(qimu_quat_q30 a, qimu_quat_q30 b)
{
    return quat(qimu_fix_add_sat(a.w, b.w), qimu_fix_add_sat(a.x, b.x), qimu_fix_add_sat(a.y, b.y),
                qimu_fix_add_sat(a.z, b.z));
}

qimu_quat_q30 qimu_quat_sub_q30(qimu_quat_q30 a, qimu_quat_q30 b)
{
    return quat(qimu_fix_sub_sat(a.w, b.w), qimu_fix_sub_sat(a.x, b.x), qimu_fix_sub_sat(a.y, b.y),
                qimu_fix_sub_sat(a.z, b.z));
}

qimu_quat_q30 qimu_quat_scale_q30(qimu_quat_q30 q, int32_t s)
{
    return quat(qimu_fix_mul_q30(q.w, s), qimu_fix_mul_q30(q.x, s), qimu_fix_mul_q30(q.y, s),
                qimu_fix_mul_q30(q.z, s));
}

qimu_quat_q30 qimu_quat_mul_q30(qimu_quat_q30 a, qimu_quat_q30 b)
{
    /* Hamilton product (conventions.h). */
    int64_t aw = a.w, ax = a.x, ay = a.y, az = a.z;
    return quat(sum4_q30(aw * b.w, -(ax * b.x), -(ay * b.y), -(az * b.z)),
                sum4_q30(aw * b.x, ax * b.w, ay * b.z, -(az * b.y)),
                sum4_q30(aw * b.y, -(ax * b.z), ay * b.w, az * b.x),
                sum4_q30(aw * b.z, ax * b.y, -(ay * b.x), az * b.w));
}

qimu_quat_q30 qimu_quat_conj_q30(qimu_quat_q30 q)
{
    return quat(q.w, qimu_fix_neg_sat(q.x), qimu_fix_neg_sat(q.y), qimu_fix_neg_sat(q.z));
}

int32_t qimu_quat_norm_sq_q30(qimu_quat_q30 q)
{
    int64_t aw = q.w, ax = q.x, ay = q.y, az = q.z;
    return sum4_q30(aw * aw, ax * ax, ay * ay, az * az);
}

int32_t qimu_quat_norm_q30(qimu_quat_q30 q)
{
    /* sqrt(n2 * 2^-60) * 2^30 = sqrt(n2): the integer square root of the exact sum. */
    uint32_t n = qimu_fix_isqrt_u64(norm_sq_u64(q));
    return (n > (uint32_t)INT32_MAX) ? INT32_MAX : (int32_t)n;
}

int32_t qimu_quat_dot_q30(qimu_quat_q30 a, qimu_quat_q30 b)
{
    int64_t aw = a.w, ax = a.x, ay = a.y, az = a.z;
    return sum4_q30(aw * b.w, ax * b.x, ay * b.y, az * b.z);
}

/* ---------------------------------------------------------------------------------------------
 * Normalization drift control
 * ------------------------------------------------------------------------------------------- */

/* One Newton step of 1/sqrt(n2) started at 1: f = (3 - n2) / 2 = 1 + e/2 with e = 1 - n2;
 * valid when |e| <= 2^-15 (n2 within 2^45 of 2^60). Returns 0 when the step does not apply. */
static int newton_renorm(qimu_quat_q30 *q, uint64_t n2)
{
    const uint64_t one = (uint64_t)1 << 60;
    const uint64_t band = (uint64_t)1 << (60 - QIMU_QUAT_Q30_RENORM_SHIFT);
    int64_t e;
    int32_t f;
    if (n2 > one + band || n2 < one - band) {
        return 0;
    }
    e = (int64_t)one - (int64_t)n2;
    f = QIMU_Q30_ONE + (int32_t)qimu_rshift_round(e, 31u); /* e/2 in Q2.30 */
    *q = qimu_quat_scale_q30(*q, f);
    return 1;
}

qimu_quat_q30 qimu_quat_normalize_q30(qimu_quat_q30 q)
{
    uint64_t n2 = norm_sq_u64(q);
    int32_t c[4];
    if (n2 == 0u) {
        return qimu_quat_identity_q30();
    }
    c[0] = q.w;
    c[1] = q.x;
    c[2] = q.y;
    c[3] = q.z;
    scale_to_unit(c, 4, n2);
    q = quat(c[0], c[1], c[2], c[3]);
    /* The reciprocal square root is good to about 2^-31; one Newton step on the result takes
     * the norm error down to the rounding of the components. */
    (void)newton_renorm(&q, norm_sq_u64(q));
    return q;
}

qimu_quat_q30 qimu_quat_renormalize_q30(qimu_quat_q30 q)
{
    if (newton_renorm(&q, norm_sq_u64(q))) {
        return q;
    }
    return qimu_quat_normalize_q30(q);
}

/* ---------------------------------------------------------------------------------------------
 * Rotations
 * ------------------------------------------------------------------------------------------- */

qimu_quat_q30 qimu_quat_from_axis_angle_q30(qimu_vec3_i32 axis, int32_t angle_q29)
{
    uint64_t n2 = square_u64(axis.x) + square_u64(axis.y) + square_u64(axis.z);
    int32_t u[3];
    qimu_sincos_q30 sc;
    if (n2 == 0u) {
        return qimu_quat_identity_q30();
    }
    u[0] = axis.x;
    u[1] = axis.y;
    u[2] = axis.z;
    scale_to_unit(u, 3, n2);
    /* Half the angle, exactly: angle_q29 * 2^31 / 2 in units of 2^-60 rad. */
    sc = qimu_fix_core_sincos((int64_t)angle_q29 * ((int64_t)1 << 30));
    return qimu_quat_renormalize_q30(quat(sc.c, qimu_fix_mul_q30(sc.s, u[0]),
                                          qimu_fix_mul_q30(sc.s, u[1]),
                                          qimu_fix_mul_q30(sc.s, u[2])));
}

/* h = u x v in v's format with two extra fraction bits, split as h = h_int + frac / 4 with
 * frac in 0..3 so that the products with h_int stay below 2^63 for any int32 quaternion. */
typedef struct {
    int64_t i;    /* floor(h), clamped to |h_int| < 2^32 */
    int32_t frac; /* 4 (h - h_int) */
} split_h;

static split_h cross_term(int32_t a1, int32_t b2, int32_t a2, int32_t b1)
{
    const int64_t lim = ((int64_t)1 << 32) - 1;
    split_h h;
    /* each product is below 2^62 in magnitude, the difference below 2^63 */
    int64_t h4 = qimu_rshift_round((int64_t)a1 * b2 - (int64_t)a2 * b1, 28u);
    h.i = qimu_asr64(h4, 2u);
    h.frac = (int32_t)(h4 - h.i * 4);
    if (h.i > lim || h.i < -lim) {
        h.i = (h.i > 0) ? lim : -lim; /* only for a non-unit q */
        h.frac = 0;
    }
    return h;
}

/* Sum s0 a0 h0 + s1 a1 h1 + s2 a2 h2 (signs s = +-1) in units of 2^-28 LSB of v * 2^30:
 * integer parts pre-shifted by 2 (each product < 2^63), fractional parts (a * frac / 4) added
 * at the same scale. */
static int64_t sum3_h(int32_t a0, split_h h0, int32_t a1, split_h h1, int32_t a2, split_h h2)
{
    int64_t s = qimu_asr64((int64_t)a0 * h0.i, 2u) + qimu_asr64((int64_t)a1 * h1.i, 2u) -
                qimu_asr64((int64_t)a2 * h2.i, 2u);
    int64_t f = (int64_t)a0 * h0.frac + (int64_t)a1 * h1.frac - (int64_t)a2 * h2.frac;
    return s + qimu_asr64(f, 4u);
}

qimu_vec3_i32 qimu_quat_rotate_q30(qimu_quat_q30 q, qimu_vec3_i32 v)
{
    /* v' = v + w t + u x t, t = 2 u x v (the form without two full products; e.g. Diebel 2006,
     * "Representing attitude", eq. 90 expanded). h = t / 2 = u x v is kept in v's format with
     * two extra bits; for a unit q, |h| <= |v| < 2^32, so its clamp only guards non-unit q. */
    split_h hx = cross_term(q.y, v.z, q.z, v.y);
    split_h hy = cross_term(q.z, v.x, q.x, v.z);
    split_h hz = cross_term(q.x, v.y, q.y, v.x);
    qimu_vec3_i32 r;
    /* v' = v + 2 (w h + u x h) / 2^30: the sums are in units of 2^-28 of 2^30 LSB, so the
     * factor 2 / 2^30 becomes a rounding shift by 27. */
    r.x = qimu_sat32((int64_t)v.x + qimu_rshift_round(sum3_h(q.w, hx, q.y, hz, q.z, hy), 27u));
    r.y = qimu_sat32((int64_t)v.y + qimu_rshift_round(sum3_h(q.w, hy, q.z, hx, q.x, hz), 27u));
    r.z = qimu_sat32((int64_t)v.z + qimu_rshift_round(sum3_h(q.w, hz, q.x, hy, q.y, hx), 27u));
    return r;
}

qimu_vec3_i32 qimu_quat_rotate_inv_q30(qimu_quat_q30 q, qimu_vec3_i32 v)
{
    return qimu_quat_rotate_q30(qimu_quat_conj_q30(q), v);
}

/* ---------------------------------------------------------------------------------------------
 * Gyro integration
 * ------------------------------------------------------------------------------------------- */

/* exp of a pure quaternion h (Q1.31 components, |h|^2 <= ~1/2): cos|h| + sinc|h| h in Q2.30. */
static qimu_quat_q30 exp_small(const int32_t h31[3])
{
    uint64_t a2 = (uint64_t)((int64_t)h31[0] * h31[0]) + (uint64_t)((int64_t)h31[1] * h31[1]) +
                  (uint64_t)((int64_t)h31[2] * h31[2]);
    int32_t z = (int32_t)((a2 + ((uint64_t)1 << 30)) >> 31); /* |h|^2 in Q1.31, <= 0.51 */
    qimu_cos_sinc_m1 p = qimu_fix_core_cos_sinc_m1(z);
    qimu_quat_q30 e;
    int32_t v[3];
    int i;
    for (i = 0; i < 3; ++i) {
        /* h (1 + (sinc - 1)) in Q2.62, then to Q2.30 with one rounding */
        int64_t v62 =
            (int64_t)h31[i] * ((int64_t)1 << 31) + qimu_fix_core_mul_q62(h31[i], p.sinc_m1);
        v[i] = (int32_t)qimu_rshift_round(v62, 32u);
    }
    e.w = (int32_t)qimu_rshift_round(((int64_t)1 << 62) + p.cos_m1, 32u);
    e.x = v[0];
    e.y = v[1];
    e.z = v[2];
    return e;
}

/* q^2 for q = (w, v): (w^2 - |v|^2, 2 w v); the double-angle step of scaling and squaring. */
static qimu_quat_q30 square_rotation(qimu_quat_q30 q)
{
    int64_t w = q.w, x = q.x, y = q.y, z = q.z;
    return quat(
        sum4_q30(w * w, -(x * x), -(y * y), -(z * z)), qimu_sat32(qimu_rshift_round(w * x, 29u)),
        qimu_sat32(qimu_rshift_round(w * y, 29u)), qimu_sat32(qimu_rshift_round(w * z, 29u)));
}

qimu_quat_q30 qimu_quat_integrate_gyro_q30(qimu_quat_q30 q, qimu_vec3_i32 omega_q25,
                                           uint32_t dt_q32)
{
    /* h = omega dt / 2. omega * dt is in units of 2^-57 rad, so h in Q2.30 is that product
     * shifted by 28 and h in Q1.31 by 27. The product of an int32 and a uint32 is below 2^63. */
    const int64_t hmax = (int64_t)1 << 59; /* |h_i| < 2 rad, in units of 2^-58 */
    int64_t p[3];
    uint64_t a2 = 0u;
    unsigned k = 0u;
    int32_t h31[3];
    qimu_quat_q30 e;
    int i;
    p[0] = (int64_t)omega_q25.x * (int64_t)dt_q32;
    p[1] = (int64_t)omega_q25.y * (int64_t)dt_q32;
    p[2] = (int64_t)omega_q25.z * (int64_t)dt_q32;
    for (i = 0; i < 3; ++i) {
        int32_t h30;
        p[i] = (p[i] > hmax - 1) ? hmax - 1 : ((p[i] < -hmax) ? -hmax : p[i]);
        h30 = qimu_sat32(qimu_rshift_round(p[i], 28u));
        a2 += square_u64(h30); /* |h|^2 in Q4.60, <= 12 * 2^60 */
    }
    /* Scaling and squaring (Higham 2005, "The scaling and squaring method for the matrix
     * exponential revisited", sec. 1): exp(h) = exp(h / 2^k)^(2^k) with |h / 2^k|^2 <= 1/2. */
    while (a2 > ((uint64_t)1 << 59)) {
        a2 >>= 2;
        k += 1u;
    }
    for (i = 0; i < 3; ++i) {
        h31[i] = (int32_t)qimu_rshift_round(p[i], 27u + k);
    }
    e = exp_small(h31);
    while (k > 0u) {
        e = square_rotation(e);
        k -= 1u;
    }
    return qimu_quat_renormalize_q30(qimu_quat_mul_q30(q, e));
}

/* ---------------------------------------------------------------------------------------------
 * Euler angles
 * ------------------------------------------------------------------------------------------- */

/* Wrap an angle in units of 2^-60 rad to [-pi, pi] and round it to Q3.29. */
static int32_t wrap_q60_to_q29(int64_t a)
{
    const int64_t pi = INT64_C(3622009729038561421);
    if (a > pi) {
        a -= 2 * pi;
    } else if (a < -pi) {
        a += 2 * pi;
    }
    return (int32_t)qimu_rshift_round(a, 31u);
}

void qimu_quat_to_euler_zyx_q30(qimu_quat_q30 qin, int32_t *yaw_q29, int32_t *pitch_q29,
                                int32_t *roll_q29)
{
    /* Rotation matrix entries of a unit q (Diebel 2006, eq. 125) in Q6.58, then the ZYX angles
     * (Diebel eq. 290): roll = atan2(r21, r22), pitch = -asin(r20), yaw = atan2(r10, r00), with
     * pitch taken as atan2(-r20, sqrt(r00^2 + r10^2)), which stays accurate near +-90 deg. */
    qimu_quat_q30 q = qimu_quat_normalize_q30(qin);
    int64_t w = q.w, x = q.x, y = q.y, z = q.z;
    int64_t r00 = sum4_q58(w * w, x * x, -(y * y), -(z * z));
    int64_t r10 = 2 * sum4_q58(x * y, w * z, 0, 0);
    int64_t r20 = 2 * sum4_q58(x * z, -(w * y), 0, 0);
    int64_t r21 = 2 * sum4_q58(y * z, w * x, 0, 0);
    int64_t r22 = sum4_q58(w * w, -(x * x), -(y * y), z * z);
    int64_t c00 = qimu_rshift_round(r00, 27u); /* Q1.31, |.| <= 1 + 2^-28 */
    int64_t c10 = qimu_rshift_round(r10, 27u);
    uint32_t cp = qimu_fix_isqrt_u64((uint64_t)(c00 * c00) + (uint64_t)(c10 * c10)); /* Q1.31 */
    int64_t sp = -qimu_rshift_round(r20, 27u);

    if (cp < 2u * (uint32_t)QIMU_QUAT_Q30_GIMBAL_COS_RAW) {
        /* Gimbal lock. With roll = 0, q = qz(psi) qy(+-pi/2): for pitch = +pi/2,
         * (z - x, w + y) is proportional to (sin, cos) of (yaw - roll) / 2, for pitch = -pi/2
         * (z + x, w - y) to those of (yaw + roll) / 2. Twice the Q61 angle is the angle in
         * Q60. */
        int64_t half =
            (sp > 0) ? qimu_fix_core_atan2(z - x, w + y) : qimu_fix_core_atan2(z + x, w - y);
        *pitch_q29 = (sp > 0) ? QIMU_ANGLE_PI_2 : -QIMU_ANGLE_PI_2;
        *roll_q29 = 0;
        *yaw_q29 = wrap_q60_to_q29(half);
    } else {
        *pitch_q29 = (int32_t)qimu_rshift_round(qimu_fix_core_atan2(sp, (int64_t)cp), 32u);
        *roll_q29 = (int32_t)qimu_rshift_round(qimu_fix_core_atan2(r21, r22), 32u);
        *yaw_q29 = (int32_t)qimu_rshift_round(qimu_fix_core_atan2(r10, r00), 32u);
    }
}

/* ---------------------------------------------------------------------------------------------
 * Interpolation
 * ------------------------------------------------------------------------------------------- */

static int32_t clamp_t(int32_t t)
{
    return (t < 0) ? 0 : ((t > QIMU_Q30_ONE) ? QIMU_Q30_ONE : t);
}

/* b or -b, whichever is on a's side of the double cover (a . b >= 0). */
static qimu_quat_q30 short_path(qimu_quat_q30 a, qimu_quat_q30 b)
{
    int64_t aw = a.w, ax = a.x, ay = a.y, az = a.z;
    if (sum4_q58(aw * b.w, ax * b.x, ay * b.y, az * b.z) < 0) {
        return quat(qimu_fix_neg_sat(b.w), qimu_fix_neg_sat(b.x), qimu_fix_neg_sat(b.y),
                    qimu_fix_neg_sat(b.z));
    }
    return b;
}

static int32_t lerp1(int32_t a, int32_t b, int32_t t)
{
    return qimu_sat32((int64_t)a + qimu_rshift_round(((int64_t)b - a) * t, 30u));
}

qimu_quat_q30 qimu_quat_nlerp_q30(qimu_quat_q30 a, qimu_quat_q30 b, int32_t t_q30)
{
    int32_t t = clamp_t(t_q30);
    b = short_path(a, b);
    return qimu_quat_normalize_q30(
        quat(lerp1(a.w, b.w, t), lerp1(a.x, b.x, t), lerp1(a.y, b.y, t), lerp1(a.z, b.z, t)));
}

qimu_quat_q30 qimu_quat_slerp_q30(qimu_quat_q30 a, qimu_quat_q30 b, int32_t t_q30)
{
    /* slerp(a, b; t) = a (a* b)^t (Shoemake 1985, "Animating rotation with quaternion curves",
     * sec. 3.3; Dam, Koch, Lillholm 1998, eq. 4.5), short path by the sign of a . b. */
    int32_t t = clamp_t(t_q30);
    qimu_quat_q30 r = qimu_quat_mul_q30(qimu_quat_conj_q30(a), short_path(a, b));
    uint64_t v2 = square_u64(r.x) + square_u64(r.y) + square_u64(r.z);
    int32_t u[3];
    int64_t half, ht;
    qimu_sincos_q30 sc;
    if (v2 == 0u || v2 >= ((uint64_t)1 << 62)) {
        return qimu_quat_renormalize_q30(a); /* equal inputs (or not unit ones) */
    }
    /* Half angle of r from atan2(|r_v|, r_w) with |r_v| at 2^-31 (v2 < 2^62: 4 v2 fits). */
    half = qimu_fix_core_atan2((int64_t)qimu_fix_isqrt_u64(v2 << 2), (int64_t)r.w * 2);
    if (half < 0) {
        half = -half; /* r_w < 0 cannot happen after short_path except by rounding */
    }
    /* t * half in units of 2^-60 rad: half (Q61, <= pi/2) >> 29 keeps 2^-32 rad. */
    ht = qimu_asr64(qimu_asr64(half, 29u) * t, 2u);
    sc = qimu_fix_core_sincos(ht);
    u[0] = r.x;
    u[1] = r.y;
    u[2] = r.z;
    scale_to_unit(u, 3, v2);
    r = quat(sc.c, qimu_fix_mul_q30(sc.s, u[0]), qimu_fix_mul_q30(sc.s, u[1]),
             qimu_fix_mul_q30(sc.s, u[2]));
    return qimu_quat_renormalize_q30(qimu_quat_mul_q30(a, r));
}
