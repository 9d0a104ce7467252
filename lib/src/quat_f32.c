/* SPDX-License-Identifier: MIT */
/*
 * Float quaternion core. The API and the conventions are documented in qimu/quat_f32.h and
 * qimu/conventions.h; the comments here say why the numerics are done the way they are.
 *
 * References
 *   [Sol17] J. Sola, "Quaternion kinematics for the error-state Kalman filter", 2017,
 *           arXiv:1711.02508: product (sec. 1.2.2), exponential of pure quaternions and its
 *           Taylor series (sec. 1.3.4), logarithm of unit quaternions (sec. 1.3.6), vector
 *           rotation formula (sec. 2.1), slerp (rotation interpolation section), zeroth-order
 *           quaternion integration (integration chapter).
 *   [She78] S. W. Shepperd, "Quaternion from rotation matrix", J. Guidance and Control 1(3),
 *           1978, pp. 223-224: pick the largest of 4w^2, 4x^2, 4y^2, 4z^2.
 *   [Hig02] N. J. Higham, "Accuracy and Stability of Numerical Algorithms", 2nd ed., 2002:
 *           rounding bounds of sums and products (ch. 3).
 */
#include "qimu/quat_f32.h"
#include "quat_f32_core.h"

#include <math.h>

#define PI_F32      3.14159265358979323846f
#define HALF_PI_F32 1.57079632679489661923f

/*
 * |q|^2 at or above this is computed without loss from denormal squares (a square that
 * underflows is then below 2^-24 of the sum), so the fast unscaled path is exact to rounding.
 */
#define NORM_SQ_SAFE_MIN 0x1p-100f

/* h = |r|/2 below which exp uses the series: the first omitted terms h^6/720 < 5.3e-9. */
#define EXP_SERIES_H_SQ_MAX (1.0f / 64.0f)

/*
 * Two directions closer than this (|s|^2 of the half-way sum, or sin of the slerp angle) are
 * inside the rounding noise of unit vectors (a few 2^-24), so their plane is undefined.
 */
#define OPPOSITE_SUM_SQ_MIN 0x1p-40f
#define SLERP_SIN_MIN       0x1p-20f

/* ------------------------------------------------------------------------------------------ */
/* Internal helpers                                                                            */
/* ------------------------------------------------------------------------------------------ */

static int vec_finite(qimu_vec3_f32 v)
{
    return isfinite(v.x) && isfinite(v.y) && isfinite(v.z);
}

static int quat_finite(qimu_quat_f32 q)
{
    return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
}

static float max4_abs(float a, float b, float c, float d)
{
    float m = fabsf(a);
    if (fabsf(b) > m) {
        m = fabsf(b);
    }
    if (fabsf(c) > m) {
        m = fabsf(c);
    }
    if (fabsf(d) > m) {
        m = fabsf(d);
    }
    return m;
}

/*
 * Norm of a 4-vector (z = 0 for 3-vectors) for inputs whose squared sum under- or overflowed:
 * divide by the largest magnitude first (as LAPACK's slapy/snrm2 do), so the sum lies in [1, 4].
 */
static float norm4_scaled(float a, float b, float c, float d, float n2)
{
    float m;
    if (isnan(n2)) {
        return n2;
    }
    m = max4_abs(a, b, c, d);
    if (isinf(m) || !(m > 0.0f)) {
        return m;
    }
    a /= m;
    b /= m;
    c /= m;
    d /= m;
    return m * sqrtf(a * a + b * b + c * c + d * d);
}

static qimu_quat_f32 quat_div(qimu_quat_f32 q, float d)
{
    qimu_quat_f32 r = {q.w / d, q.x / d, q.y / d, q.z / d};
    return r;
}

/*
 * Slow path of normalize and inverse (|q|^2 denormal, zero or overflowed): q = m p with m the
 * largest magnitude, so |p|^2 lies in [1, 4]. Divides by m (1/m may overflow). Returns 0 and
 * leaves q alone for a zero or non-finite q.
 */
static int quat_scale_down(qimu_quat_f32 *q, float *m)
{
    if (!quat_finite(*q)) {
        return 0;
    }
    *m = max4_abs(q->w, q->x, q->y, q->z);
    if (!(*m > 0.0f)) {
        return 0;
    }
    *q = quat_div(*q, *m);
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* 3-vectors                                                                                   */
/* ------------------------------------------------------------------------------------------ */

qimu_vec3_f32 qimu_vec3_add_f32(qimu_vec3_f32 a, qimu_vec3_f32 b)
{
    qimu_vec3_f32 r = {a.x + b.x, a.y + b.y, a.z + b.z};
    return r;
}

qimu_vec3_f32 qimu_vec3_sub_f32(qimu_vec3_f32 a, qimu_vec3_f32 b)
{
    qimu_vec3_f32 r = {a.x - b.x, a.y - b.y, a.z - b.z};
    return r;
}

qimu_vec3_f32 qimu_vec3_scale_f32(qimu_vec3_f32 v, float s)
{
    qimu_vec3_f32 r = {v.x * s, v.y * s, v.z * s};
    return r;
}

float qimu_vec3_dot_f32(qimu_vec3_f32 a, qimu_vec3_f32 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

qimu_vec3_f32 qimu_vec3_cross_f32(qimu_vec3_f32 a, qimu_vec3_f32 b)
{
    qimu_vec3_f32 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}

float qimu_vec3_norm_f32(qimu_vec3_f32 v)
{
    float n2 = qimu_vec3_dot_f32(v, v);
    if (n2 >= NORM_SQ_SAFE_MIN && n2 <= FLT_MAX) {
        return sqrtf(n2);
    }
    return norm4_scaled(v.x, v.y, v.z, 0.0f, n2);
}

qimu_vec3_f32 qimu_vec3_normalize_f32(qimu_vec3_f32 v)
{
    qimu_vec3_f32 zero = {0.0f, 0.0f, 0.0f};
    float n2 = qimu_vec3_dot_f32(v, v);
    float m;
    if (n2 >= NORM_SQ_SAFE_MIN && n2 <= FLT_MAX) {
        return qimu_vec3_scale_f32(v, 1.0f / sqrtf(n2));
    }
    if (!vec_finite(v)) {
        return zero;
    }
    /* Denormal or huge: divide by the largest magnitude (never by 1/m, which may overflow). */
    m = max4_abs(v.x, v.y, v.z, 0.0f);
    if (!(m > 0.0f)) {
        return zero;
    }
    v.x /= m;
    v.y /= m;
    v.z /= m;
    return qimu_vec3_scale_f32(v, 1.0f / sqrtf(qimu_vec3_dot_f32(v, v)));
}

/* ------------------------------------------------------------------------------------------ */
/* Hamilton algebra                                                                            */
/* ------------------------------------------------------------------------------------------ */

qimu_quat_f32 qimu_quat_identity_f32(void)
{
    qimu_quat_f32 q = {1.0f, 0.0f, 0.0f, 0.0f};
    return q;
}

qimu_quat_f32 qimu_quat_add_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    qimu_quat_f32 r = {a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z};
    return r;
}

qimu_quat_f32 qimu_quat_sub_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    qimu_quat_f32 r = {a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z};
    return r;
}

qimu_quat_f32 qimu_quat_scale_f32(qimu_quat_f32 q, float s)
{
    qimu_quat_f32 r = {q.w * s, q.x * s, q.y * s, q.z * s};
    return r;
}

qimu_quat_f32 qimu_quat_mul_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    return quat_mul_core_f32(a, b);
}

qimu_quat_f32 qimu_quat_conj_f32(qimu_quat_f32 q)
{
    qimu_quat_f32 r = {q.w, -q.x, -q.y, -q.z};
    return r;
}

float qimu_quat_norm_sq_f32(qimu_quat_f32 q)
{
    return q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
}

float qimu_quat_norm_f32(qimu_quat_f32 q)
{
    float n2 = qimu_quat_norm_sq_f32(q);
    if (n2 >= NORM_SQ_SAFE_MIN && n2 <= FLT_MAX) {
        return sqrtf(n2);
    }
    return norm4_scaled(q.w, q.x, q.y, q.z, n2);
}

qimu_quat_f32 qimu_quat_inv_f32(qimu_quat_f32 q)
{
    float n2 = qimu_quat_norm_sq_f32(q);
    float m;
    if (n2 >= NORM_SQ_SAFE_MIN && n2 <= FLT_MAX) {
        return qimu_quat_scale_f32(qimu_quat_conj_f32(q), 1.0f / n2);
    }
    if (!quat_scale_down(&q, &m)) {
        return qimu_quat_identity_f32();
    }
    /*
     * q = m p with |p|^2 in [1, 4]: q^-1 = (p* / |p|^2) / m. Dividing by m last (not by
     * |p|^2 m, not multiplying by 1/m) overflows only when the inverse itself is too large.
     */
    return quat_div(qimu_quat_scale_f32(qimu_quat_conj_f32(q), 1.0f / qimu_quat_norm_sq_f32(q)), m);
}

float qimu_quat_dot_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
}

qimu_quat_f32 qimu_quat_normalize_f32(qimu_quat_f32 q)
{
    float n2 = qimu_quat_norm_sq_f32(q);
    float m;
    if (n2 >= NORM_SQ_SAFE_MIN && n2 <= FLT_MAX) {
        return qimu_quat_scale_f32(q, 1.0f / sqrtf(n2));
    }
    if (!quat_scale_down(&q, &m)) {
        return qimu_quat_identity_f32();
    }
    return qimu_quat_scale_f32(q, 1.0f / sqrtf(qimu_quat_norm_sq_f32(q)));
}

qimu_quat_f32 qimu_quat_renormalize_f32(qimu_quat_f32 q)
{
    /*
     * One Newton step for y = 1/sqrt(n2) from y0 = 1: y1 = y0 (3 - n2 y0^2) / 2 = 1 - e/2 with
     * e = n2 - 1. The scaled norm is sqrt(1 + e) (1 - e/2) = 1 - 3 e^2 / 8 + O(e^3), so at
     * |e| <= 2^-11 the residual is <= 0.75 FLT_EPSILON; e = n2 - 1 is exact (Sterbenz).
     */
    float e = qimu_quat_norm_sq_f32(q) - 1.0f;
    if (fabsf(e) <= QIMU_RENORM_NEWTON_LIMIT_F32) {
        return qimu_quat_scale_f32(q, 1.0f - 0.5f * e);
    }
    return qimu_quat_normalize_f32(q);
}

qimu_quat_f32 qimu_quat_canonical_f32(qimu_quat_f32 q)
{
    if (q.w < 0.0f) {
        return qimu_quat_scale_f32(q, -1.0f);
    }
    return q;
}

/* ------------------------------------------------------------------------------------------ */
/* Rotations                                                                                   */
/* ------------------------------------------------------------------------------------------ */

qimu_quat_f32 qimu_quat_from_axis_angle_f32(qimu_vec3_f32 axis, float angle_rad)
{
    qimu_vec3_f32 u = qimu_vec3_normalize_f32(axis);
    qimu_quat_f32 q;
    float s;
    if (!(qimu_vec3_dot_f32(u, u) > 0.0f) || !isfinite(angle_rad)) {
        return qimu_quat_identity_f32();
    }
    s = sinf(0.5f * angle_rad);
    q.w = cosf(0.5f * angle_rad);
    q.x = s * u.x;
    q.y = s * u.y;
    q.z = s * u.z;
    return q;
}

void qimu_quat_to_axis_angle_f32(qimu_quat_f32 q, qimu_vec3_f32 *axis, float *angle_rad)
{
    qimu_vec3_f32 v;
    float s;
    axis->x = 1.0f;
    axis->y = 0.0f;
    axis->z = 0.0f;
    *angle_rad = 0.0f;
    if (!quat_finite(q)) {
        return;
    }
    q = qimu_quat_canonical_f32(q);
    v.x = q.x;
    v.y = q.y;
    v.z = q.z;
    s = qimu_vec3_norm_f32(v);
    if (!(s > 0.0f)) {
        return;
    }
    /* atan2 of (sin, cos) of the half angle is accurate at 0 and pi alike (acos(w) is not). */
    *angle_rad = 2.0f * atan2f(s, q.w);
    *axis = qimu_vec3_normalize_f32(v);
}

qimu_vec3_f32 qimu_quat_rotate_f32(qimu_quat_f32 q, qimu_vec3_f32 v)
{
    /*
     * q v q* expanded for a unit q = w + u ([Sol17] sec. 2.1, rearranged):
     * v' = v + 2w (u x v) + 2 u x (u x v) = v + w t + u x t with t = 2 (u x v).
     */
    qimu_vec3_f32 u = {q.x, q.y, q.z};
    qimu_vec3_f32 t = qimu_vec3_scale_f32(qimu_vec3_cross_f32(u, v), 2.0f);
    return qimu_vec3_add_f32(qimu_vec3_add_f32(v, qimu_vec3_scale_f32(t, q.w)),
                             qimu_vec3_cross_f32(u, t));
}

qimu_vec3_f32 qimu_quat_rotate_inv_f32(qimu_quat_f32 q, qimu_vec3_f32 v)
{
    return qimu_quat_rotate_f32(qimu_quat_conj_f32(q), v);
}

qimu_quat_f32 qimu_quat_compose_f32(qimu_quat_f32 q_ab, qimu_quat_f32 q_bc)
{
    return qimu_quat_mul_f32(q_ab, q_bc);
}

/* ------------------------------------------------------------------------------------------ */
/* Conversions                                                                                 */
/* ------------------------------------------------------------------------------------------ */

void qimu_quat_to_matrix_f32(qimu_quat_f32 q, float m[3][3])
{
    float xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    float xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    float wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    m[0][0] = 1.0f - 2.0f * (yy + zz);
    m[0][1] = 2.0f * (xy - wz);
    m[0][2] = 2.0f * (xz + wy);
    m[1][0] = 2.0f * (xy + wz);
    m[1][1] = 1.0f - 2.0f * (xx + zz);
    m[1][2] = 2.0f * (yz - wx);
    m[2][0] = 2.0f * (xz - wy);
    m[2][1] = 2.0f * (yz + wx);
    m[2][2] = 1.0f - 2.0f * (xx + yy);
}

qimu_quat_f32 qimu_quat_from_matrix_f32(const float m[3][3])
{
    /*
     * [She78]: 4w^2 = 1 + tr, 4x^2 = 1 + m00 - m11 - m22, ... The four add up to 4, so the
     * largest is >= 1 and its square root is well away from zero; the other three components
     * come from the off-diagonal sums/differences divided by it.
     */
    float t[4], r, f;
    int i, j, k = 0;
    qimu_quat_f32 q;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            if (!isfinite(m[i][j])) {
                return qimu_quat_identity_f32();
            }
        }
    }
    t[0] = 1.0f + m[0][0] + m[1][1] + m[2][2];
    t[1] = 1.0f + m[0][0] - m[1][1] - m[2][2];
    t[2] = 1.0f - m[0][0] + m[1][1] - m[2][2];
    t[3] = 1.0f - m[0][0] - m[1][1] + m[2][2];
    for (i = 1; i < 4; i++) {
        if (t[i] > t[k]) {
            k = i;
        }
    }
    r = sqrtf(t[k]);
    f = 0.5f / r;
    switch (k) {
    case 0:
        q.w = 0.5f * r;
        q.x = (m[2][1] - m[1][2]) * f;
        q.y = (m[0][2] - m[2][0]) * f;
        q.z = (m[1][0] - m[0][1]) * f;
        break;
    case 1:
        q.x = 0.5f * r;
        q.w = (m[2][1] - m[1][2]) * f;
        q.y = (m[0][1] + m[1][0]) * f;
        q.z = (m[0][2] + m[2][0]) * f;
        break;
    case 2:
        q.y = 0.5f * r;
        q.w = (m[0][2] - m[2][0]) * f;
        q.x = (m[0][1] + m[1][0]) * f;
        q.z = (m[1][2] + m[2][1]) * f;
        break;
    default:
        q.z = 0.5f * r;
        q.w = (m[1][0] - m[0][1]) * f;
        q.x = (m[0][2] + m[2][0]) * f;
        q.y = (m[1][2] + m[2][1]) * f;
        break;
    }
    /* A slightly non-orthogonal m gives a slightly non-unit q: normalize it. */
    return qimu_quat_canonical_f32(qimu_quat_normalize_f32(q));
}

static float wrap_pi(float a)
{
    if (a > PI_F32) {
        return a - 2.0f * PI_F32;
    }
    if (a < -PI_F32) {
        return a + 2.0f * PI_F32;
    }
    return a;
}

void qimu_quat_to_euler_zyx_f32(qimu_quat_f32 q, float *yaw_rad, float *pitch_rad, float *roll_rad)
{
    /*
     * Multiplying out q = qz(yaw) qy(pitch) qx(roll) with c, s = cos, sin(pitch/2) gives
     *   w + y = (c + s) cos((yaw - roll)/2),   z - x = (c + s) sin((yaw - roll)/2),
     *   w - y = (c - s) cos((yaw + roll)/2),   z + x = (c - s) sin((yaw + roll)/2),
     * and c + s = sqrt(2) sin(pitch/2 + pi/4), c - s = sqrt(2) cos(pitch/2 + pi/4). So
     *   pitch = 2 atan2(|c + s|, |c - s|) - pi/2, and the half sum / half difference of yaw and
     * roll are two atan2. This is scale invariant (no |q| = 1 needed) and each angle comes from
     * a pair of components with the size of its own lever arm: near pitch = +90 deg only
     * (yaw + roll) loses digits, which is exactly the combination that no longer matters.
     * (The matrix route, atan2 of R21/R22 and R10/R00, loses digits of both yaw and roll, and
     * asin(-R20) loses half the digits of pitch.)
     */
    float m = max4_abs(q.w, q.x, q.y, q.z);
    if (m <= 0.0f) {
        /* The zero quaternion has no rotation: the identity's angles, as in the fixed-point
         * version (whose normalization turns it into the identity). NaN goes on below. */
        *yaw_rad = *pitch_rad = *roll_rad = 0.0f;
        return;
    }
    if (isfinite(m) && (m < 0x1p-50f || m > 0x1p50f)) {
        /* tiny or huge: the squares below would underflow or overflow; the angles are scale
         * invariant, so scale the largest component to 1 */
        q = quat_div(q, m);
    }
    float sum_h = atan2f(q.z + q.x, q.w - q.y);
    float dif_h = atan2f(q.z - q.x, q.w + q.y);
    float a = sqrtf((q.w + q.y) * (q.w + q.y) + (q.z - q.x) * (q.z - q.x));
    float b = sqrtf((q.w - q.y) * (q.w - q.y) + (q.z + q.x) * (q.z + q.x));
    /* cos(pitch) = sin(2 atan2(a, b)) = 2ab / (a^2 + b^2). */
    if (2.0f * a * b < QIMU_EULER_GIMBAL_COS_F32 * (a * a + b * b)) {
        /* Gimbal lock: report pitch exactly, roll 0 and the defined combination as yaw. */
        *roll_rad = 0.0f;
        if (b < a) {
            *pitch_rad = HALF_PI_F32;
            *yaw_rad = wrap_pi(2.0f * dif_h);
        } else {
            *pitch_rad = -HALF_PI_F32;
            *yaw_rad = wrap_pi(2.0f * sum_h);
        }
        return;
    }
    *pitch_rad = 2.0f * atan2f(a, b) - HALF_PI_F32;
    *yaw_rad = wrap_pi(sum_h + dif_h);
    *roll_rad = wrap_pi(sum_h - dif_h);
}

qimu_quat_f32 qimu_quat_from_euler_zyx_f32(float yaw_rad, float pitch_rad, float roll_rad)
{
    /* qz(yaw) * qy(pitch) * qx(roll) multiplied out. */
    float cy = cosf(0.5f * yaw_rad), sy = sinf(0.5f * yaw_rad);
    float cp = cosf(0.5f * pitch_rad), sp = sinf(0.5f * pitch_rad);
    float cr = cosf(0.5f * roll_rad), sr = sinf(0.5f * roll_rad);
    qimu_quat_f32 q;
    q.w = cr * cp * cy + sr * sp * sy;
    q.x = sr * cp * cy - cr * sp * sy;
    q.y = cr * sp * cy + sr * cp * sy;
    q.z = cr * cp * sy - sr * sp * cy;
    return q;
}

qimu_quat_f32 qimu_quat_exp_f32(qimu_vec3_f32 rotvec_rad)
{
    /*
     * q = cos(h) + sinc(h) r/2 with h = |r|/2 ([Sol17] sec. 1.3.4). For h^2 < 1/64 the
     * Taylor series to h^4 is used: cos h = 1 - h^2/2 + h^4/24 (next term
     * h^6/720 < 5.3e-9) and sinc h = 1 - h^2/6 + h^4/120 (next term h^6/5040 < 7.6e-10), both
     * below half a float ulp of 1, and no square root or libm call is needed.
     */
    float h2, c, sc;
    qimu_quat_f32 q;
    if (!vec_finite(rotvec_rad)) {
        return qimu_quat_identity_f32();
    }
    /* r / 2 once (exact: a power of two), so that |r / 2| never overflows, even for components
     * near FLT_MAX where |r| would (h2 may still be Inf: then the norm is scaled). */
    qimu_vec3_f32 half = qimu_vec3_scale_f32(rotvec_rad, 0.5f);
    h2 = qimu_vec3_dot_f32(half, half);
    if (h2 < EXP_SERIES_H_SQ_MAX) {
        c = 1.0f - h2 * (0.5f - h2 * (1.0f / 24.0f));
        sc = 1.0f - h2 * ((1.0f / 6.0f) - h2 * (1.0f / 120.0f));
    } else {
        float h = qimu_vec3_norm_f32(half);
        c = cosf(h);
        sc = sinf(h) / h;
    }
    q.w = c;
    q.x = sc * half.x;
    q.y = sc * half.y;
    q.z = sc * half.z;
    return q;
}

qimu_vec3_f32 qimu_quat_log_f32(qimu_quat_f32 q)
{
    /*
     * r = 2 atan2(|u|, w) u / |u| ([Sol17] sec. 1.3.6) on the canonical sign, so |r| <= pi. atan2
     * is scale invariant, so a non-unit q is fine, and atan2(s, w) / s is accurate for tiny s.
     */
    qimu_vec3_f32 u = {q.x, q.y, q.z};
    qimu_vec3_f32 zero = {0.0f, 0.0f, 0.0f};
    float s;
    if (!quat_finite(q)) {
        return zero;
    }
    if (q.w < 0.0f) {
        q.w = -q.w;
        u = qimu_vec3_scale_f32(u, -1.0f);
    }
    s = qimu_vec3_norm_f32(u);
    if (!(s > 0.0f)) {
        return zero;
    }
    return qimu_vec3_scale_f32(qimu_vec3_normalize_f32(u), 2.0f * atan2f(s, q.w));
}

float qimu_quat_angle_between_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    qimu_quat_f32 d = qimu_quat_mul_f32(qimu_quat_conj_f32(a), b);
    qimu_vec3_f32 u = {d.x, d.y, d.z};
    return 2.0f * atan2f(qimu_vec3_norm_f32(u), fabsf(d.w));
}

qimu_quat_f32 qimu_quat_from_two_vectors_f32(qimu_vec3_f32 u, qimu_vec3_f32 v)
{
    /*
     * With unit u, v and s = u + v (the doubled half-way vector), q = (|s|^2 / 2, u x s) is
     * (2 cos(theta/2)) * (cos(theta/2), sin(theta/2) n): the shortest arc up to scale. Unlike
     * (1 + u.v, u x v), |s|^2 is computed without cancellation near theta = pi, and u x s drops
     * the rounding error of s along u.
     */
    qimu_vec3_f32 a = qimu_vec3_normalize_f32(u);
    qimu_vec3_f32 b = qimu_vec3_normalize_f32(v);
    qimu_vec3_f32 s, c;
    float n2;
    qimu_quat_f32 q;
    if (!(qimu_vec3_dot_f32(a, a) > 0.0f) || !(qimu_vec3_dot_f32(b, b) > 0.0f)) {
        return qimu_quat_identity_f32();
    }
    s = qimu_vec3_add_f32(a, b);
    n2 = qimu_vec3_dot_f32(s, s);
    if (n2 < OPPOSITE_SUM_SQ_MIN) {
        /* Opposite: half turn about an axis perpendicular to a,, built from the coordinate axis
         * least along a. */
        qimu_vec3_f32 e = {0.0f, 0.0f, 0.0f};
        float ax = fabsf(a.x), ay = fabsf(a.y), az = fabsf(a.z);
        if (ax <= ay && ax <= az) {
            e.x = 1.0f;
        } else if (ay <= az) {
            e.y = 1.0f;
        } else {
            e.z = 1.0f;
        }
        c = qimu_vec3_normalize_f32(qimu_vec3_cross_f32(a, e));
        q.w = 0.0f;
        q.x = c.x;
        q.y = c.y;
        q.z = c.z;
        return q;
    }
    c = qimu_vec3_cross_f32(a, s);
    q.w = 0.5f * n2;
    q.x = c.x;
    q.y = c.y;
    q.z = c.z;
    return qimu_quat_normalize_f32(q);
}

/* ------------------------------------------------------------------------------------------ */
/* Interpolation                                                                               */
/* ------------------------------------------------------------------------------------------ */

qimu_quat_f32 qimu_quat_slerp_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t)
{
    return qimu_quat_slerp_path_f32(a, b, t, QIMU_SLERP_SHORT);
}

qimu_quat_f32 qimu_quat_slerp_path_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t,
                                       qimu_slerp_path path)
{
    /*
     * slerp = a cos(t W) + p sin(t W), p the unit quaternion in the plane of a and b orthogonal
     * to a ([Sol17], slerp section, Gram-Schmidt form). p = (b - (a.b) a) / sin W and
     * W = atan2(sin W, a.b) avoid acos (inaccurate near 0 and pi).
     */
    float d = qimu_quat_dot_f32(a, b);
    float s, ang, k;
    qimu_quat_f32 e;
    if ((path == QIMU_SLERP_LONG) ? (d > 0.0f) : (d < 0.0f)) {
        b = qimu_quat_scale_f32(b, -1.0f);
        d = -d;
    }
    /*
     * e = b - (a.b) a, computed as c - (a.c) a from the small chord c = b -+ a (exact by
     * Sterbenz where b is close to +-a). Both are the part of b orthogonal to a, but the
     * direct form loses the digits of e that decide the plane when b is near +-a.
     */
    e = d >= 0.0f ? qimu_quat_sub_f32(b, a) : qimu_quat_add_f32(b, a);
    e = qimu_quat_sub_f32(e, qimu_quat_scale_f32(a, qimu_quat_dot_f32(a, e)));
    s = qimu_quat_norm_f32(e);
    if (s >= SLERP_SIN_MIN) {
        ang = t * atan2f(s, d);
        k = sinf(ang) / s;
    } else if (d >= 0.0f) {
        /* Equal to float precision: the chord and the arc differ by O(W^3) < 1e-18. */
        return qimu_quat_normalize_f32(
            qimu_quat_add_f32(qimu_quat_scale_f32(a, 1.0f - t), qimu_quat_scale_f32(b, t)));
    } else {
        /* Long path between equal rotations: W = pi, and any p orthogonal to a; take a * i. */
        qimu_quat_f32 i = {0.0f, 1.0f, 0.0f, 0.0f};
        e = qimu_quat_mul_f32(a, i);
        ang = t * PI_F32;
        k = sinf(ang);
    }
    e = qimu_quat_add_f32(qimu_quat_scale_f32(a, cosf(ang)), qimu_quat_scale_f32(e, k));
    return qimu_quat_renormalize_f32(e);
}

qimu_quat_f32 qimu_quat_nlerp_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t)
{
    /* (1 - t) a + t b, not a + t (b - a): the endpoints t = 0 and t = 1 are then exact. */
    if (qimu_quat_dot_f32(a, b) < 0.0f) {
        b = qimu_quat_scale_f32(b, -1.0f);
    }
    return qimu_quat_normalize_f32(
        qimu_quat_add_f32(qimu_quat_scale_f32(a, 1.0f - t), qimu_quat_scale_f32(b, t)));
}

/* ------------------------------------------------------------------------------------------ */
/* Gyro integration                                                                            */
/* ------------------------------------------------------------------------------------------ */

qimu_quat_f32 qimu_quat_integrate_gyro_f32(qimu_quat_f32 q, qimu_vec3_f32 gyro_rad_s, float dt_s)
{
    /*
     * Zeroth-order integration with the exact exponential map ([Sol17], zeroth-order integration
     * with omega constant over the step): q(t + dt) = q(t) * exp(omega dt). qimu_quat_exp_f32 takes
     * the rotation vector, i.e. it is the quaternion exponential of omega dt / 2.
     */
    qimu_vec3_f32 r = qimu_vec3_scale_f32(gyro_rad_s, dt_s);
    return qimu_quat_renormalize_f32(qimu_quat_mul_f32(q, qimu_quat_exp_f32(r)));
}
