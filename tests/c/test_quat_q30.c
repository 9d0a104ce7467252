/* SPDX-License-Identifier: MIT */
/* Q2.30 quaternion core (quat_q30.h) against double-precision references: algebra, rotations,
 * gyro integration, Euler angles, interpolation, saturation at the int32 limits, and the
 * normalization drift bound over 1e7 successive integrations and products. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>

#include "q30_test_util.h"

/* Rounded once, plus the pre-shift's < 2^-28 LSB. */
#define Q30T_MUL_MAX_ERR_LSB (0.5 + 1e-6)
/* Random draws per property test. */
#define Q30T_SAMPLES 200000L
/* Component error of qimu_quat_normalize_q30 against q / |q| [LSB]. */
#define Q30T_NORMALIZE_MAX_ERR_LSB 2.0
/* Component error of qimu_quat_from_axis_angle_q30 [LSB]. */
#define Q30T_AXIS_ANGLE_MAX_ERR_LSB 3.0
/* Component error of qimu_quat_integrate_gyro_q30 [LSB]: steps with |omega dt / 2| <= 0.7 rad
 * use the polynomial directly, larger ones add up to three squarings. */
#define Q30T_INTEGRATE_SMALL_MAX_ERR_LSB 3.0
#define Q30T_INTEGRATE_LARGE_MAX_ERR_LSB 6.0
/* Rotation-angle error of a Euler round trip (q -> angles -> double q) [rad]. */
#define Q30T_EULER_ROUNDTRIP_TOL_RAD 1e-8
/* Pitch error against the exact pitch of the exact input quaternion [rad] (about 4 Q3.29 LSB). */
#define Q30T_EULER_PITCH_TOL_RAD 8e-9
/* slerp / nlerp angle errors [rad] (a few Q2.30 LSB of a quaternion). */
#define Q30T_INTERP_TOL_RAD 1e-8
/* Drift run: number of steps (each one gyro integration and one product) and the largest angle
 * between the fixed-point and the double-precision orientation over the run [rad]. The errors
 * of about 2 LSB per step add up as a random walk: sqrt(2e7) * 4e-9 rad = 1.8e-5 rad. */
#define Q30T_DRIFT_STEPS         10000000L
#define Q30T_DRIFT_ANGLE_TOL_RAD 5e-5

static qimu_quat_q30 qq(int32_t w, int32_t x, int32_t y, int32_t z)
{
    qimu_quat_q30 q = {w, x, y, z};
    return q;
}

static qimu_vec3_i32 vv(int32_t x, int32_t y, int32_t z)
{
    qimu_vec3_i32 v = {x, y, z};
    return v;
}

static void assert_quat_eq(qimu_quat_q30 a, qimu_quat_q30 b)
{
    cr_assert(a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z,
              "(%d %d %d %d) != (%d %d %d %d)", a.w, a.x, a.y, a.z, b.w, b.x, b.y, b.z);
}

/* ---------------------------------------------------------------------------------------------
 * Algebra
 * ------------------------------------------------------------------------------------------- */

Test(quat_q30, identity_add_sub_scale_conj)
{
    qimu_quat_q30 a = qq(1, -2, 3, INT32_MAX);
    assert_quat_eq(qimu_quat_identity_q30(), qq(QIMU_Q30_ONE, 0, 0, 0));
    assert_quat_eq(qimu_quat_add_q30(a, qq(1, INT32_MIN, -3, 1)), qq(2, INT32_MIN, 0, INT32_MAX));
    assert_quat_eq(qimu_quat_sub_q30(a, qq(INT32_MIN, INT32_MAX, 3, -1)),
                   qq(INT32_MAX, INT32_MIN, 0, INT32_MAX));
    assert_quat_eq(qimu_quat_scale_q30(qq(QIMU_Q30_ONE, -QIMU_Q30_ONE, INT32_MIN, 7), INT32_MIN),
                   qq(INT32_MIN, INT32_MAX, INT32_MAX, -14));
    assert_quat_eq(qimu_quat_conj_q30(qq(INT32_MIN, INT32_MIN, INT32_MAX, 0)),
                   qq(INT32_MIN, INT32_MAX, -INT32_MAX, 0));
}

Test(quat_q30, mul_matches_double_and_is_hamilton)
{
    q30t_rng rng = {0xC0AC29B7C97C50DDu};
    double max_err = 0.0;
    long i;
    /* i j = k, j k = i, k i = j (Hamilton) */
    assert_quat_eq(qimu_quat_mul_q30(qq(0, QIMU_Q30_ONE, 0, 0), qq(0, 0, QIMU_Q30_ONE, 0)),
                   qq(0, 0, 0, QIMU_Q30_ONE));
    assert_quat_eq(qimu_quat_mul_q30(qq(0, 0, QIMU_Q30_ONE, 0), qq(0, 0, 0, QIMU_Q30_ONE)),
                   qq(0, QIMU_Q30_ONE, 0, 0));
    assert_quat_eq(qimu_quat_mul_q30(qq(0, 0, 0, QIMU_Q30_ONE), qq(0, QIMU_Q30_ONE, 0, 0)),
                   qq(0, 0, QIMU_Q30_ONE, 0));
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 a = q30t_random_unit(&rng);
        qimu_quat_q30 b = q30t_random_unit(&rng);
        q30t_qd ref = q30t_mul_d(q30t_to_d(a), q30t_to_d(b));
        max_err = fmax(max_err, q30t_max_lsb_signed(qimu_quat_mul_q30(a, b), ref, 0));
        assert_quat_eq(qimu_quat_mul_q30(qimu_quat_identity_q30(), a), a);
        assert_quat_eq(qimu_quat_mul_q30(a, qimu_quat_identity_q30()), a);
    }
    cr_log_info("qimu_quat_mul_q30: max error %.4f LSB", max_err);
    cr_assert_leq(max_err, Q30T_MUL_MAX_ERR_LSB);
}

/* Products, dot and norms at the int32 limits: the exact result clamped to the int32 range. */
Test(quat_q30, extreme_components_saturate_exactly)
{
    static const int32_t vals[] = {INT32_MIN, INT32_MAX, 0, 1, -1, QIMU_Q30_ONE, -QIMU_Q30_ONE};
    q30t_rng rng = {0x0123456789ABCDEFu};
    long i;
    for (i = 0; i < 50000; ++i) {
        qimu_quat_q30 a = qq(vals[q30t_next(&rng) % 7u], vals[q30t_next(&rng) % 7u],
                             vals[q30t_next(&rng) % 7u], vals[q30t_next(&rng) % 7u]);
        qimu_quat_q30 b = qq(vals[q30t_next(&rng) % 7u], vals[q30t_next(&rng) % 7u],
                             vals[q30t_next(&rng) % 7u], vals[q30t_next(&rng) % 7u]);
        q30t_qd da = q30t_to_d(a), db = q30t_to_d(b);
        q30t_qd p = q30t_mul_d(da, db); /* exact in double: sums of products of 31-bit values */
        qimu_quat_q30 m = qimu_quat_mul_q30(a, b);
        qimu_quat_q30 want = q30t_from_d(p);
        double dot = da.w * db.w + da.x * db.x + da.y * db.y + da.z * db.z;
        double n2 = da.w * da.w + da.x * da.x + da.y * da.y + da.z * da.z;
        cr_assert(fabs((double)m.w - (double)want.w) <= 1.0 && fabs((double)m.x - want.x) <= 1.0 &&
                      fabs((double)m.y - want.y) <= 1.0 && fabs((double)m.z - want.z) <= 1.0,
                  "mul at the limits");
        if (fabs(p.w) >= 2.0) {
            cr_assert_eq(m.w, p.w > 0 ? INT32_MAX : INT32_MIN);
        }
        if (fabs(dot) >= 2.0) {
            cr_assert_eq(qimu_quat_dot_q30(a, b), dot > 0 ? INT32_MAX : INT32_MIN);
        } else {
            cr_assert_leq(fabs(qimu_quat_dot_q30(a, b) - dot * Q30_SCALE), Q30T_MUL_MAX_ERR_LSB);
        }
        if (n2 >= 2.0) {
            cr_assert_eq(qimu_quat_norm_sq_q30(a), INT32_MAX);
        } else {
            cr_assert_leq(fabs(qimu_quat_norm_sq_q30(a) - n2 * Q30_SCALE), Q30T_MUL_MAX_ERR_LSB);
        }
        if (sqrt(n2) * Q30_SCALE >= 2147483647.5) {
            cr_assert_eq(qimu_quat_norm_q30(a), INT32_MAX);
        } else {
            cr_assert_leq(fabs(qimu_quat_norm_q30(a) - sqrt(n2) * Q30_SCALE), 0.5);
        }
    }
    assert_quat_eq(qimu_quat_mul_q30(qq(INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN),
                                     qq(INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN)),
                   qq(INT32_MIN, INT32_MAX, INT32_MAX, INT32_MAX)); /* (-8, 8, 8, 8) */
    cr_assert_eq(qimu_quat_norm_q30(qq(INT32_MAX, 0, 0, 0)), INT32_MAX);
    cr_assert_eq(qimu_quat_norm_q30(qq(INT32_MIN, 0, 0, 0)), INT32_MAX);
    cr_assert_eq(qimu_quat_norm_sq_q30(qq(INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN)), INT32_MAX);
}

Test(quat_q30, zero_quaternion)
{
    qimu_quat_q30 z = qq(0, 0, 0, 0);
    int32_t yaw = 1, pitch = 1, roll = 1;
    cr_assert_eq(qimu_quat_norm_q30(z), 0);
    cr_assert_eq(qimu_quat_norm_sq_q30(z), 0);
    assert_quat_eq(qimu_quat_normalize_q30(z), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_renormalize_q30(z), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_from_axis_angle_q30(vv(0, 0, 0), QIMU_ANGLE_PI_2),
                   qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_integrate_gyro_q30(z, vv(1 << 25, 0, 0), 4294967u),
                   qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_nlerp_q30(z, z, QIMU_Q30_ONE / 2), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_slerp_q30(z, z, QIMU_Q30_ONE / 2), qimu_quat_identity_q30());
    qimu_quat_to_euler_zyx_q30(z, &yaw, &pitch, &roll);
    cr_assert(yaw == 0 && pitch == 0 && roll == 0);
}

/* ---------------------------------------------------------------------------------------------
 * Normalization
 * ------------------------------------------------------------------------------------------- */

Test(quat_q30, normalize_any_magnitude)
{
    q30t_rng rng = {0x3F84D5B5B5470917u};
    double max_err = 0.0, max_norm = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 q = qq((int32_t)q30t_next(&rng), (int32_t)q30t_next(&rng),
                             (int32_t)q30t_next(&rng), (int32_t)q30t_next(&rng));
        qimu_quat_q30 n;
        if (i & 1) { /* down to a few LSB */
            q.w >>= q30t_next(&rng) % 31u;
            q.x >>= q30t_next(&rng) % 31u;
            q.y >>= q30t_next(&rng) % 31u;
            q.z >>= q30t_next(&rng) % 31u;
        }
        n = qimu_quat_normalize_q30(q);
        max_err = fmax(max_err, q30t_max_lsb_signed(n, q30t_normalize_d(q30t_to_d(q)), 0));
        max_norm = fmax(max_norm, q30t_norm_err_lsb(n));
        n = qimu_quat_renormalize_q30(q);
        max_norm = fmax(max_norm, q30t_norm_err_lsb(n));
    }
    cr_log_info("qimu_quat_normalize_q30: max component error %.4f LSB, max | |q|-1 | %.4f LSB",
                max_err, max_norm);
    cr_assert_leq(max_err, Q30T_NORMALIZE_MAX_ERR_LSB);
    cr_assert_leq(max_norm, QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
    assert_quat_eq(qimu_quat_normalize_q30(qq(INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN)),
                   qq(-(1 << 29), -(1 << 29), -(1 << 29), -(1 << 29)));
    assert_quat_eq(qimu_quat_normalize_q30(qq(INT32_MAX, 0, 0, 0)), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_normalize_q30(qq(1, 0, 0, 0)), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_normalize_q30(qq(0, 0, 0, -1)), qq(0, 0, 0, -QIMU_Q30_ONE));
    assert_quat_eq(qimu_quat_normalize_q30(qq(1, 1, 1, 1)), qq(1 << 29, 1 << 29, 1 << 29, 1 << 29));
}

Test(quat_q30, renorm_newton_band_and_fallback)
{
    q30t_rng rng = {0xBE5466CF34E90C6Cu};
    double max_norm = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 u = q30t_random_unit(&rng);
        /* scale by 1 + d with d up to 2^-14: half inside the Newton band, half outside */
        double d = q30t_uniform(&rng) * 6.103515625e-05;
        q30t_qd s = q30t_to_d(u);
        qimu_quat_q30 q, r;
        s.w *= 1.0 + d;
        s.x *= 1.0 + d;
        s.y *= 1.0 + d;
        s.z *= 1.0 + d;
        q = q30t_from_d(s);
        r = qimu_quat_renormalize_q30(q);
        max_norm = fmax(max_norm, q30t_norm_err_lsb(r));
        /* the rotation is unchanged */
        cr_assert_leq(q30t_angle_d(q30t_to_d(r), q30t_to_d(q)), Q30T_INTERP_TOL_RAD);
    }
    cr_log_info("qimu_quat_renormalize_q30: max | |q|-1 | %.4f LSB", max_norm);
    cr_assert_leq(max_norm, QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
}

/* ---------------------------------------------------------------------------------------------
 * Rotations
 * ------------------------------------------------------------------------------------------- */

/* v + 2 w (u x v) + 2 u x (u x v) in long double: the function's formula, exact arithmetic. */
static void rotate_ref(q30t_qd q, const double v[3], long double out[3])
{
    long double ux = q.x, uy = q.y, uz = q.z, w = q.w;
    long double tx = 2 * (uy * v[2] - uz * v[1]);
    long double ty = 2 * (uz * v[0] - ux * v[2]);
    long double tz = 2 * (ux * v[1] - uy * v[0]);
    out[0] = v[0] + w * tx + (uy * tz - uz * ty);
    out[1] = v[1] + w * ty + (uz * tx - ux * tz);
    out[2] = v[2] + w * tz + (ux * ty - uy * tx);
}

Test(quat_q30, rotate_matches_double_preserves_length_and_inverts)
{
    q30t_rng rng = {0x6A09E667F3BCC908u};
    double max_err = 0.0, max_len = 0.0, max_inv = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 q = q30t_random_unit(&rng);
        /* |v| < 2^31: components up to 2^30 (any Q format; e.g. Q16.16 accelerations) */
        qimu_vec3_i32 v = vv((int32_t)q30t_next(&rng) >> 2, (int32_t)q30t_next(&rng) >> 2,
                             (int32_t)q30t_next(&rng) >> 2);
        double vd[3] = {v.x, v.y, v.z};
        long double ref[3];
        qimu_vec3_i32 r = qimu_quat_rotate_q30(q, v);
        qimu_vec3_i32 back = qimu_quat_rotate_inv_q30(q, r);
        double len_in = sqrt(vd[0] * vd[0] + vd[1] * vd[1] + vd[2] * vd[2]);
        double len_out = sqrt((double)r.x * r.x + (double)r.y * r.y + (double)r.z * r.z);
        /* the unit-norm error of q scales the length by |q|^2 */
        double n2err = fabs(q30t_norm_d(q30t_to_d(q)) * q30t_norm_d(q30t_to_d(q)) - 1.0);
        rotate_ref(q30t_to_d(q), vd, ref);
        max_err = fmax(max_err, (double)fmaxl(fabsl(r.x - ref[0]),
                                              fmaxl(fabsl(r.y - ref[1]), fabsl(r.z - ref[2]))));
        max_len = fmax(max_len, fabs(len_out - len_in) - len_in * n2err);
        max_inv = fmax(max_inv, fmax(fabs((double)back.x - v.x),
                                     fmax(fabs((double)back.y - v.y), fabs((double)back.z - v.z))) -
                                    2.0 * len_in * n2err);
    }
    cr_log_info("qimu_quat_rotate_q30: max error %.4f LSB, length change %.4f LSB, "
                "round trip %.4f LSB",
                max_err, max_len, max_inv);
    cr_assert_leq(max_err, QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB);
    cr_assert_leq(max_len, sqrt(3.0) * QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB);
    /* the error of the first rotation, rotated back, plus that of the second */
    cr_assert_leq(max_inv, (1.0 + sqrt(3.0)) * QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB);
}

Test(quat_q30, rotate_extremes_and_composition)
{
    qimu_quat_q30 zpi = qq(0, 0, 0, QIMU_Q30_ONE); /* 180 deg about z */
    qimu_vec3_i32 m = vv(INT32_MIN, INT32_MIN, INT32_MIN);
    qimu_vec3_i32 r = qimu_quat_rotate_q30(qimu_quat_identity_q30(), m);
    cr_assert(r.x == INT32_MIN && r.y == INT32_MIN && r.z == INT32_MIN);
    r = qimu_quat_rotate_q30(zpi, m); /* (-x, -y, z): +2^31 saturates */
    cr_assert(r.x == INT32_MAX && r.y == INT32_MAX && r.z == INT32_MIN);
    r = qimu_quat_rotate_q30(zpi, vv(INT32_MAX, INT32_MAX, INT32_MAX));
    cr_assert(r.x == -INT32_MAX && r.y == -INT32_MAX && r.z == INT32_MAX);
    /* a non-unit, saturated quaternion: no undefined behaviour (checked by UBSan) */
    r = qimu_quat_rotate_q30(qq(INT32_MIN, INT32_MIN, INT32_MAX, INT32_MIN), m);
    (void)r;
    {
        /* composition: rotating by a * b is rotating by b, then by a */
        q30t_rng rng = {0x510E527FADE682D1u};
        long i;
        for (i = 0; i < 10000; ++i) {
            qimu_quat_q30 a = q30t_random_unit(&rng), b = q30t_random_unit(&rng);
            qimu_vec3_i32 v = vv((int32_t)q30t_next(&rng) >> 4, (int32_t)q30t_next(&rng) >> 4,
                                 (int32_t)q30t_next(&rng) >> 4);
            qimu_vec3_i32 r1 = qimu_quat_rotate_q30(qimu_quat_mul_q30(a, b), v);
            qimu_vec3_i32 r2 = qimu_quat_rotate_q30(a, qimu_quat_rotate_q30(b, v));
            double len = sqrt((double)v.x * v.x + (double)v.y * v.y + (double)v.z * v.z);
            /* a few Q2.30 LSB of quaternion error, relative to |v|, plus rounding */
            double tol = 3.0 * QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB + 16.0 * len / Q30_SCALE;
            cr_assert_leq(fabs((double)r1.x - r2.x), tol);
            cr_assert_leq(fabs((double)r1.y - r2.y), tol);
            cr_assert_leq(fabs((double)r1.z - r2.z), tol);
        }
    }
}

/* A non-unit q (|q|^2 = n): the rotation of q / |q| plus an error of at most
 * QIMU_QUAT_Q30_ROTATE_NORM_FACTOR |v| |n - 1| per component; the factor 2 is reached (a half
 * turn doubles the error), so a smaller documented factor would not hold. */
Test(quat_q30, rotate_non_unit_q_error_bound)
{
    q30t_rng rng = {0x9B05688C2B3E6C1Fu};
    double worst_excess = 0.0, worst_ratio = 0.0;
    for (long i = 0; i < Q30T_SAMPLES; ++i) {
        /* |q| = 1 + d with |d| from 2^-20 to 2^-5; every fourth q near a half turn */
        q30t_qd u = q30t_to_d(q30t_random_unit(&rng));
        if (i % 4 == 0) {
            u.w *= 1e-3;
            u = q30t_normalize_d(u);
        }
        double d = ldexp(q30t_uniform(&rng) < 0.0 ? -1.0 : 1.0, -5 - (int)(q30t_next(&rng) % 16u));
        q30t_qd s = {u.w * (1.0 + d), u.x * (1.0 + d), u.y * (1.0 + d), u.z * (1.0 + d)};
        qimu_quat_q30 q = q30t_from_d(s);
        qimu_vec3_i32 v = vv((int32_t)q30t_next(&rng) >> 3, (int32_t)q30t_next(&rng) >> 3,
                             (int32_t)q30t_next(&rng) >> 3);
        q30t_qd qd = q30t_to_d(q);
        double n = qd.w * qd.w + qd.x * qd.x + qd.y * qd.y + qd.z * qd.z;
        q30t_qd e = q30t_normalize_d(qd);
        /* R v of the normalized q, from its matrix */
        double vd[3] = {v.x, v.y, v.z};
        double m[3][3] = {{1 - 2 * (e.y * e.y + e.z * e.z), 2 * (e.x * e.y - e.w * e.z),
                           2 * (e.x * e.z + e.w * e.y)},
                          {2 * (e.x * e.y + e.w * e.z), 1 - 2 * (e.x * e.x + e.z * e.z),
                           2 * (e.y * e.z - e.w * e.x)},
                          {2 * (e.x * e.z - e.w * e.y), 2 * (e.y * e.z + e.w * e.x),
                           1 - 2 * (e.x * e.x + e.y * e.y)}};
        qimu_vec3_i32 r = qimu_quat_rotate_q30(q, v);
        double got[3] = {r.x, r.y, r.z};
        double len = sqrt(vd[0] * vd[0] + vd[1] * vd[1] + vd[2] * vd[2]);
        double scale = len * fabs(n - 1.0);
        for (int k = 0; k < 3; ++k) {
            double ref = m[k][0] * vd[0] + m[k][1] * vd[1] + m[k][2] * vd[2];
            double err = fabs(got[k] - ref);
            double bound =
                QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB + QIMU_QUAT_Q30_ROTATE_NORM_FACTOR * scale;
            cr_assert_leq(err, bound,
                          "q (%d %d %d %d), v (%d %d %d): component %d off by %.1f LSB, "
                          "bound %.1f",
                          q.w, q.x, q.y, q.z, v.x, v.y, v.z, k, err, bound);
            worst_excess = fmax(worst_excess, err - bound);
            if (scale > 1e4) {
                worst_ratio = fmax(worst_ratio, (err - QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB) / scale);
            }
        }
    }
    cr_log_info("qimu_quat_rotate_q30, non-unit q: error up to %.3f |v| | |q|^2 - 1 |",
                worst_ratio);
    /* the factor is needed: errors near 2 |v| | |q|^2 - 1 | occur */
    cr_assert_geq(worst_ratio, 1.9);
    cr_assert_leq(worst_excess, 0.0);
}

Test(quat_q30, from_axis_angle_matches_double)
{
    q30t_rng rng = {0x9B05688C2B3E6C1Fu};
    double max_err = 0.0, max_norm = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_vec3_i32 ax = vv((int32_t)q30t_next(&rng) >> 1, (int32_t)q30t_next(&rng) >> 1,
                              (int32_t)q30t_next(&rng) >> 1);
        int32_t ang = (int32_t)q30t_next(&rng); /* the whole Q3.29 range, [-4, 4) rad */
        double n, h;
        q30t_qd ref;
        qimu_quat_q30 q;
        if (i & 1) {
            ax.x >>= q30t_next(&rng) % 30u;
            ax.y >>= q30t_next(&rng) % 30u;
            ax.z >>= q30t_next(&rng) % 30u;
        }
        n = sqrt((double)ax.x * ax.x + (double)ax.y * ax.y + (double)ax.z * ax.z);
        if (n == 0.0) {
            continue;
        }
        h = ang / Q29_SCALE / 2.0;
        ref.w = cos(h);
        ref.x = sin(h) * ax.x / n;
        ref.y = sin(h) * ax.y / n;
        ref.z = sin(h) * ax.z / n;
        q = qimu_quat_from_axis_angle_q30(ax, ang);
        max_err = fmax(max_err, q30t_max_lsb_signed(q, ref, 0));
        max_norm = fmax(max_norm, q30t_norm_err_lsb(q));
    }
    cr_log_info("qimu_quat_from_axis_angle_q30: max error %.4f LSB", max_err);
    cr_assert_leq(max_err, Q30T_AXIS_ANGLE_MAX_ERR_LSB);
    cr_assert_leq(max_norm, QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
    assert_quat_eq(qimu_quat_from_axis_angle_q30(vv(0, 0, 5), 0), qimu_quat_identity_q30());
    assert_quat_eq(qimu_quat_from_axis_angle_q30(vv(0, 0, INT32_MIN), QIMU_ANGLE_PI),
                   qq(0, 0, 0, -QIMU_Q30_ONE));
}

/* ---------------------------------------------------------------------------------------------
 * Gyro integration
 * ------------------------------------------------------------------------------------------- */

/* The exact step: normalize(q) * exp(omega dt / 2) with the exact inputs, h saturated at 2 rad. */
static q30t_qd integrate_ref(qimu_quat_q30 q, qimu_vec3_i32 w, uint32_t dt)
{
    double k = (double)dt / Q32_SCALE / 2.0 / Q25_SCALE;
    double h[3] = {w.x * k, w.y * k, w.z * k};
    int i;
    for (i = 0; i < 3; ++i) {
        h[i] = fmax(-2.0, fmin(2.0, h[i]));
    }
    return q30t_normalize_d(
        q30t_mul_d(q30t_normalize_d(q30t_to_d(q)), q30t_exp_d(h[0], h[1], h[2])));
}

Test(quat_q30, integrate_gyro_matches_exact_exponential)
{
    q30t_rng rng = {0x1F83D9ABFB41BD6Bu};
    double max_small = 0.0, max_large = 0.0, max_norm = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 q = q30t_random_unit(&rng);
        /* rates over the whole Q7.25 range (+-64 rad/s), dt from 2^-32 s to 62 ms, so that
         * every |omega_i dt| < 4 rad */
        qimu_vec3_i32 w =
            vv((int32_t)q30t_next(&rng), (int32_t)q30t_next(&rng), (int32_t)q30t_next(&rng));
        uint32_t dt = (uint32_t)(q30t_next(&rng) >> (36u + q30t_next(&rng) % 28u));
        double k = (double)dt / Q32_SCALE / 2.0 / Q25_SCALE;
        double a = sqrt((w.x * k) * (w.x * k) + (w.y * k) * (w.y * k) + (w.z * k) * (w.z * k));
        qimu_quat_q30 r = qimu_quat_integrate_gyro_q30(q, w, dt);
        double err = q30t_max_lsb_signed(r, integrate_ref(q, w, dt), 1);
        if (a <= 0.7) {
            max_small = fmax(max_small, err);
        } else {
            max_large = fmax(max_large, err);
        }
        max_norm = fmax(max_norm, q30t_norm_err_lsb(r));
    }
    cr_log_info("qimu_quat_integrate_gyro_q30: max error %.4f LSB (|h| <= 0.7 rad), %.4f LSB "
                "(larger steps), max | |q|-1 | %.4f LSB",
                max_small, max_large, max_norm);
    cr_assert_leq(max_small, Q30T_INTEGRATE_SMALL_MAX_ERR_LSB);
    cr_assert_leq(max_large, Q30T_INTEGRATE_LARGE_MAX_ERR_LSB);
    cr_assert_leq(max_norm, QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
    /* zero rate or zero dt: the (renormalized) input */
    assert_quat_eq(qimu_quat_integrate_gyro_q30(qimu_quat_identity_q30(), vv(0, 0, 0), 4294967u),
                   qimu_quat_identity_q30());
    assert_quat_eq(
        qimu_quat_integrate_gyro_q30(qimu_quat_identity_q30(), vv(INT32_MAX, INT32_MIN, 1), 0u),
        qimu_quat_identity_q30());
}

Test(quat_q30, integrate_gyro_full_scale)
{
    /* +-2000 deg/s on every axis at 100 Hz, the extreme Q7.25 rates at 30 ms (|h| = 1.7 rad,
     * two squarings), and saturation: INT32_MAX rates over dt = 1 s give h = 2 rad per axis. */
    const int32_t fs = (int32_t)lround(2000.0 * M_PI / 180.0 * Q25_SCALE);
    const int32_t rates[][3] = {{fs, fs, fs},
                                {-fs, -fs, -fs},
                                {fs, -fs, fs},
                                {INT32_MAX, INT32_MAX, INT32_MAX},
                                {INT32_MIN, INT32_MIN, INT32_MIN},
                                {INT32_MIN, INT32_MAX, 0}};
    const uint32_t dts[] = {42949673u /* 10 ms */, 128849019u /* 30 ms */, 4294967295u};
    size_t i, j;
    for (i = 0; i < sizeof rates / sizeof rates[0]; ++i) {
        for (j = 0; j < sizeof dts / sizeof dts[0]; ++j) {
            qimu_vec3_i32 w = vv(rates[i][0], rates[i][1], rates[i][2]);
            qimu_quat_q30 q0 = qq(759250125, 0, 759250125, 0); /* 90 deg about y */
            qimu_quat_q30 r = qimu_quat_integrate_gyro_q30(q0, w, dts[j]);
            double err = q30t_max_lsb_signed(r, integrate_ref(q0, w, dts[j]), 1);
            cr_assert_leq(err, Q30T_INTEGRATE_LARGE_MAX_ERR_LSB, "rate %zu dt %zu: %.3f LSB", i, j,
                          err);
            cr_assert_leq(q30t_norm_err_lsb(r), QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
        }
    }
}

/* ---------------------------------------------------------------------------------------------
 * Euler angles
 * ------------------------------------------------------------------------------------------- */

static q30t_qd euler_to_quat_d(double yaw, double pitch, double roll)
{
    q30t_qd qz = {cos(yaw / 2), 0, 0, sin(yaw / 2)};
    q30t_qd qy = {cos(pitch / 2), 0, sin(pitch / 2), 0};
    q30t_qd qx = {cos(roll / 2), sin(roll / 2), 0, 0};
    return q30t_mul_d(q30t_mul_d(qz, qy), qx);
}

Test(quat_q30, euler_zyx_grid_with_singularities)
{
    /* +-89.99999 deg is inside the lock band (cos = 1.7e-7), +-89.9999 deg just outside */
    static const double pitches_deg[] = {-90.0, -89.99999, -89.9999, -89.0,    -60.0,
                                         -30.0, 0.0,       0.001,    30.0,     45.0,
                                         60.0,  89.0,      89.9999,  89.99999, 90.0};
    double max_rt = 0.0, max_pitch = 0.0;
    size_t p;
    int iy, ir;
    for (p = 0; p < sizeof pitches_deg / sizeof pitches_deg[0]; ++p) {
        for (iy = -12; iy <= 12; ++iy) {
            for (ir = -12; ir <= 12; ++ir) {
                double yaw = iy * M_PI / 12.0, pitch = pitches_deg[p] * M_PI / 180.0;
                double roll = ir * M_PI / 12.0;
                qimu_quat_q30 q = q30t_from_d(euler_to_quat_d(yaw, pitch, roll));
                q30t_qd qd = q30t_to_d(q);
                int32_t ey, ep, er;
                double r, pi, y;
                q30t_qd nq = q30t_normalize_d(qd);
                double sp = 2.0 * (nq.w * nq.y - nq.x * nq.z);
                double cp = hypot(nq.w * nq.w + nq.x * nq.x - nq.y * nq.y - nq.z * nq.z,
                                  2.0 * (nq.x * nq.y + nq.w * nq.z));
                int lock;
                qimu_quat_to_euler_zyx_q30(q, &ey, &ep, &er);
                r = er / Q29_SCALE;
                pi = ep / Q29_SCALE;
                y = ey / Q29_SCALE;
                cr_assert(fabs(r) <= M_PI + 1e-9 && fabs(y) <= M_PI + 1e-9 &&
                          fabs(pi) <= M_PI / 2 + 1e-9);
                /* in the lock band pitch is +-pi/2 and roll is folded into yaw, an
                 * approximation of size cos(pitch) (2 |roll| + 1) (QIMU_QUAT_Q30_GIMBAL_COS_RAW) */
                lock = cp * Q30_SCALE < QIMU_QUAT_Q30_GIMBAL_COS_RAW;
                max_rt = fmax(max_rt, q30t_angle_d(euler_to_quat_d(y, pi, r), qd) -
                                          (lock ? cp * (2.0 * fabs(roll) + 1.0) : 0.0));
                max_pitch = fmax(max_pitch, fabs(pi - atan2(sp, cp)) - (lock ? cp : 0.0));
                if (cp * Q30_SCALE < 0.5 * QIMU_QUAT_Q30_GIMBAL_COS_RAW) {
                    cr_assert_eq(er, 0, "gimbal lock: roll is 0");
                    cr_assert_eq(abs(ep), QIMU_ANGLE_PI_2, "gimbal lock: pitch is +-pi/2");
                }
            }
        }
    }
    cr_log_info("qimu_quat_to_euler_zyx_q30: round trip %.3e rad, pitch error %.3e rad", max_rt,
                max_pitch);
    cr_assert_leq(max_rt, Q30T_EULER_ROUNDTRIP_TOL_RAD);
    cr_assert_leq(max_pitch, Q30T_EULER_PITCH_TOL_RAD);
}

Test(quat_q30, euler_zyx_random_and_lock_convention)
{
    q30t_rng rng = {0x5BE0CD19137E2179u};
    long i;
    for (i = 0; i < 20000; ++i) {
        qimu_quat_q30 q = q30t_random_unit(&rng);
        int32_t ey, ep, er;
        q30t_qd back;
        qimu_quat_to_euler_zyx_q30(q, &ey, &ep, &er);
        back = euler_to_quat_d(ey / Q29_SCALE, ep / Q29_SCALE, er / Q29_SCALE);
        cr_assert_leq(q30t_angle_d(back, q30t_to_d(q)), Q30T_EULER_ROUNDTRIP_TOL_RAD);
    }
    {
        /* pitch = +90: yaw 40, roll 10 deg -> yaw - roll = 30 deg; pitch = -90 -> yaw + roll */
        int32_t ey, ep, er;
        qimu_quat_to_euler_zyx_q30(
            q30t_from_d(euler_to_quat_d(40.0 * M_PI / 180, M_PI / 2, 10.0 * M_PI / 180)), &ey, &ep,
            &er);
        cr_assert_eq(er, 0);
        cr_assert_eq(ep, QIMU_ANGLE_PI_2);
        cr_assert_leq(fabs(ey / Q29_SCALE - 30.0 * M_PI / 180), Q30T_EULER_ROUNDTRIP_TOL_RAD);
        qimu_quat_to_euler_zyx_q30(
            q30t_from_d(euler_to_quat_d(170.0 * M_PI / 180, -M_PI / 2, 20.0 * M_PI / 180)), &ey,
            &ep, &er);
        cr_assert_eq(er, 0);
        cr_assert_eq(ep, -QIMU_ANGLE_PI_2);
        cr_assert_leq(fabs(ey / Q29_SCALE + 170.0 * M_PI / 180), Q30T_EULER_ROUNDTRIP_TOL_RAD,
                      "190 deg wraps to -170 deg");
    }
}

/* ---------------------------------------------------------------------------------------------
 * Interpolation
 * ------------------------------------------------------------------------------------------- */

static qimu_quat_q30 negq(qimu_quat_q30 q)
{
    return qq(-q.w, -q.x, -q.y, -q.z);
}

Test(quat_q30, slerp_endpoints_constant_speed_short_path)
{
    q30t_rng rng = {0xCBBB9D5DC1059ED8u};
    double max_err = 0.0;
    long i;
    for (i = 0; i < 20000; ++i) {
        qimu_quat_q30 a = q30t_random_unit(&rng), b = q30t_random_unit(&rng);
        q30t_qd da = q30t_to_d(a), db = q30t_to_d(b);
        double theta = q30t_angle_d(da, db); /* short-path angle */
        int k;
        max_err = fmax(max_err, q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, b, 0)), da));
        max_err =
            fmax(max_err, q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, b, QIMU_Q30_ONE)), db));
        for (k = 1; k < 8; ++k) {
            int32_t t = QIMU_Q30_ONE / 8 * k;
            qimu_quat_q30 s = qimu_quat_slerp_q30(a, b, t);
            qimu_quat_q30 sn = qimu_quat_slerp_q30(a, negq(b), t);
            q30t_qd ds = q30t_to_d(s);
            max_err = fmax(max_err, fabs(q30t_angle_d(da, ds) - theta * k / 8.0));
            max_err = fmax(max_err, fabs(q30t_angle_d(ds, db) - theta * (8 - k) / 8.0));
            max_err = fmax(max_err, q30t_angle_d(q30t_to_d(sn), ds)); /* same rotation */
            cr_assert_leq(q30t_norm_err_lsb(s), QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
        }
    }
    cr_log_info("qimu_quat_slerp_q30: max angle error %.3e rad", max_err);
    cr_assert_leq(max_err, Q30T_INTERP_TOL_RAD);
}

Test(quat_q30, slerp_nlerp_nearly_equal_and_nearly_opposite)
{
    q30t_rng rng = {0x629A292A367CD507u};
    long i;
    for (i = 0; i < 20000; ++i) {
        qimu_quat_q30 a = q30t_random_unit(&rng);
        qimu_quat_q30 b = qq(a.w + 1, a.x - 1, a.y, a.z + 1); /* a few LSB apart */
        qimu_quat_q30 c = negq(b);                            /* nearly opposite = same rotation */
        int32_t t = (int32_t)(q30t_next(&rng) >> 34);         /* [0, 1) */
        q30t_qd da = q30t_to_d(a);
        cr_assert_leq(q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, b, t)), da),
                      Q30T_INTERP_TOL_RAD);
        cr_assert_leq(q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, c, t)), da),
                      Q30T_INTERP_TOL_RAD);
        cr_assert_leq(q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, a, t)), da),
                      Q30T_INTERP_TOL_RAD);
        cr_assert_leq(q30t_angle_d(q30t_to_d(qimu_quat_nlerp_q30(a, c, t)), da),
                      Q30T_INTERP_TOL_RAD);
    }
}

Test(quat_q30, nlerp_endpoints_short_path_unit)
{
    q30t_rng rng = {0x9159015A3070DD17u};
    double max_err = 0.0;
    long i;
    for (i = 0; i < 20000; ++i) {
        qimu_quat_q30 a = q30t_random_unit(&rng), b = q30t_random_unit(&rng);
        q30t_qd da = q30t_to_d(a), db = q30t_to_d(b);
        int32_t t = (int32_t)(q30t_next(&rng) >> 34);
        qimu_quat_q30 n = qimu_quat_nlerp_q30(a, b, t);
        /* reference: normalize(a + t (b' - a)) in double */
        double dot = da.w * db.w + da.x * db.x + da.y * db.y + da.z * db.z;
        double sg = dot < 0 ? -1.0 : 1.0, td = t / Q30_SCALE;
        q30t_qd r = {da.w + td * (sg * db.w - da.w), da.x + td * (sg * db.x - da.x),
                     da.y + td * (sg * db.y - da.y), da.z + td * (sg * db.z - da.z)};
        max_err = fmax(max_err, q30t_angle_d(q30t_to_d(n), r));
        max_err = fmax(max_err, q30t_angle_d(q30t_to_d(qimu_quat_nlerp_q30(a, b, 0)), da));
        max_err =
            fmax(max_err, q30t_angle_d(q30t_to_d(qimu_quat_nlerp_q30(a, b, QIMU_Q30_ONE)), db));
        max_err = fmax(max_err,
                       q30t_angle_d(q30t_to_d(qimu_quat_nlerp_q30(a, negq(b), t)), q30t_to_d(n)));
        cr_assert_leq(q30t_norm_err_lsb(n), QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
    }
    /* t is clamped to [0, 1] */
    {
        qimu_quat_q30 a = q30t_random_unit(&rng), b = q30t_random_unit(&rng);
        assert_quat_eq(qimu_quat_nlerp_q30(a, b, INT32_MIN), qimu_quat_nlerp_q30(a, b, 0));
        assert_quat_eq(qimu_quat_nlerp_q30(a, b, INT32_MAX),
                       qimu_quat_nlerp_q30(a, b, QIMU_Q30_ONE));
        assert_quat_eq(qimu_quat_slerp_q30(a, b, INT32_MAX),
                       qimu_quat_slerp_q30(a, b, QIMU_Q30_ONE));
    }
    cr_log_info("qimu_quat_nlerp_q30: max angle error %.3e rad", max_err);
    cr_assert_leq(max_err, Q30T_INTERP_TOL_RAD);
}

Test(quat_q30, q_times_conj_is_identity)
{
    q30t_rng rng = {0x67332667FFC00B31u};
    double max_err = 0.0;
    long i;
    for (i = 0; i < Q30T_SAMPLES; ++i) {
        qimu_quat_q30 q = q30t_random_unit(&rng);
        q30t_qd id = {1, 0, 0, 0};
        max_err =
            fmax(max_err, q30t_max_lsb_signed(qimu_quat_mul_q30(q, qimu_quat_conj_q30(q)), id, 0));
    }
    /* |q|^2 - 1 of a rounded unit quaternion (<= 2 LSB) plus one rounding */
    cr_assert_leq(max_err, 2.5);
}

/* ---------------------------------------------------------------------------------------------
 * Normalization drift over 1e7 steps
 * ------------------------------------------------------------------------------------------- */

Test(quat_q30, drift_1e7_integrations_and_products, .timeout = 120)
{
    q30t_rng rng = {0x9E3779B97F4A7C15u};
    const double fs_rad_s = 2000.0 * M_PI / 180.0; /* a +-2000 deg/s gyro */
    qimu_quat_q30 table[64];
    q30t_qd table_d[64];
    qimu_quat_q30 q = qimu_quat_identity_q30();
    q30t_qd d = {1.0, 0.0, 0.0, 0.0};
    double max_norm = 0.0, max_angle = 0.0;
    long i;
    int j;
    for (j = 0; j < 64; ++j) {
        table[j] = q30t_random_unit(&rng);
        table_d[j] = q30t_normalize_d(q30t_to_d(table[j])); /* the rotation table[j] stands for */
    }
    for (i = 0; i < Q30T_DRIFT_STEPS; ++i) {
        /* a random body rate over the full gyro range, dt 0.5 .. 1 ms */
        qimu_vec3_i32 w = vv(q30t_round_sat(q30t_uniform(&rng) * fs_rad_s * Q25_SCALE),
                             q30t_round_sat(q30t_uniform(&rng) * fs_rad_s * Q25_SCALE),
                             q30t_round_sat(q30t_uniform(&rng) * fs_rad_s * Q25_SCALE));
        uint32_t dt = 2147484u + (uint32_t)(q30t_next(&rng) >> 43);
        double k = (double)dt / Q32_SCALE / 2.0 / Q25_SCALE;
        unsigned r = (unsigned)(q30t_next(&rng) & 63u);
        q = qimu_quat_integrate_gyro_q30(q, w, dt);
        d = q30t_mul_d(d, q30t_exp_d(w.x * k, w.y * k, w.z * k));
        /* and a product with a random rotation, alternately on either side */
        if (i & 1) {
            q = qimu_quat_renormalize_q30(qimu_quat_mul_q30(q, table[r]));
            d = q30t_mul_d(d, table_d[r]);
        } else {
            q = qimu_quat_renormalize_q30(qimu_quat_mul_q30(table[r], q));
            d = q30t_mul_d(table_d[r], d);
        }
        max_norm = fmax(max_norm, q30t_norm_err_lsb(q));
        if ((i & 63) == 0) {
            d = q30t_normalize_d(d);
            max_angle = fmax(max_angle, q30t_angle_d(q30t_to_d(q), d));
        }
    }
    max_angle = fmax(max_angle, q30t_angle_d(q30t_to_d(q), d));
    cr_log_info("drift over %ld steps: max | |q|-1 | %.4f LSB (%.3e), max angle to double %.3e rad",
                Q30T_DRIFT_STEPS, max_norm, max_norm / Q30_SCALE, max_angle);
    cr_assert_leq(max_norm, QIMU_QUAT_Q30_NORM_MAX_ERR_LSB);
    cr_assert_leq(max_angle, Q30T_DRIFT_ANGLE_TOL_RAD);
}
