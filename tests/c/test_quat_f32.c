/* SPDX-License-Identifier: MIT */
/*
 * Float quaternion core against a double-precision reference (quat_ref_f64.h).
 * Tolerances are named with their unit; "eps" means FLT_EPSILON = 2^-23 (dimensionless).
 */
#include <criterion/criterion.h>
#include <float.h>
#include <math.h>

#include "qimu/qimu.h"
#include "quat_ref_f64.h"

/* Component error of one product / rotation of unit values: a few roundings (dimensionless). */
#define F32_ALGEBRA_TOL (8.0 * FLT_EPSILON)
/* Angle error of one conversion or rotation built from float inputs [rad]. */
#define F32_ANGLE_TOL_RAD (8.0 * FLT_EPSILON)
/* Length error of a rotated vector, relative to its length (dimensionless). */
#define F32_LENGTH_TOL (8.0 * FLT_EPSILON)
/* Angular speed deviation of slerp between samples, relative to the mean speed. */
#define F32_SLERP_SPEED_TOL 1e-4
#define DEG                 (M_PI / 180.0)

static double f32_norm_err(qimu_quat_f32 q)
{
    return fabs(qref_norm(qref_from_f32(q)) - 1.0);
}

static double f32_angle(qimu_quat_f32 a, qref_quat b)
{
    return qref_angle_between(qref_from_f32(a), b);
}

static qimu_vec3_f32 f32_vec(double x, double y, double z)
{
    qimu_vec3_f32 v = {(float)x, (float)y, (float)z};
    return v;
}

static qimu_vec3_f32 f32_random_vec(qref_rng *r, double lim)
{
    return f32_vec(qref_uniform(r, -lim, lim), qref_uniform(r, -lim, lim),
                   qref_uniform(r, -lim, lim));
}

static qimu_quat_f32 f32_random_rotation(qref_rng *r)
{
    return qimu_quat_normalize_f32(qref_to_f32(qref_random_rotation(r)));
}

static int f32_finite(qimu_quat_f32 q)
{
    return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
}

static int f32_is_identity(qimu_quat_f32 q)
{
    return q.w >= 1.0f && q.w <= 1.0f && !(fabsf(q.x) > 0.0f) && !(fabsf(q.y) > 0.0f) &&
           !(fabsf(q.z) > 0.0f);
}

/* ------------------------------------------------------------------------------------------ */
/* Algebra                                                                                     */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, hamilton_units)
{
    qimu_quat_f32 i = {0, 1, 0, 0}, j = {0, 0, 1, 0}, k = {0, 0, 0, 1};
    qimu_quat_f32 ij = qimu_quat_mul_f32(i, j), ji = qimu_quat_mul_f32(j, i);
    qimu_quat_f32 ijk = qimu_quat_mul_f32(ij, k), kk = qimu_quat_mul_f32(k, k);
    cr_assert(ij.z >= 1.0f && ij.z <= 1.0f, "i j = k");
    cr_assert(ji.z <= -1.0f && ji.z >= -1.0f, "j i = -k");
    cr_assert(ijk.w <= -1.0f && ijk.w >= -1.0f, "i j k = -1");
    cr_assert(kk.w <= -1.0f && kk.w >= -1.0f, "k k = -1");
}

Test(quat_f32, mul_matches_reference)
{
    qref_rng r = {1};
    for (int n = 0; n < 10000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r), b = f32_random_rotation(&r);
        qimu_quat_f32 p = qimu_quat_mul_f32(a, b);
        qref_quat pr = qref_mul(qref_from_f32(a), qref_from_f32(b));
        cr_assert(fabs(p.w - pr.w) < F32_ALGEBRA_TOL && fabs(p.x - pr.x) < F32_ALGEBRA_TOL &&
                      fabs(p.y - pr.y) < F32_ALGEBRA_TOL && fabs(p.z - pr.z) < F32_ALGEBRA_TOL,
                  "product differs from double at sample %d", n);
    }
}

Test(quat_f32, q_times_inverse_is_identity)
{
    qref_rng r = {2};
    const float scales[] = {1.0f, 1e-3f, 7.5f, 1e-18f, 1e-30f, 5e-39f, 1e18f, 1e38f};
    for (unsigned s = 0; s < sizeof scales / sizeof scales[0]; s++) {
        for (int n = 0; n < 2000; n++) {
            qimu_quat_f32 q = qimu_quat_scale_f32(f32_random_rotation(&r), scales[s]);
            qimu_quat_f32 inv = qimu_quat_inv_f32(q);
            qref_quat p = qref_mul(qref_from_f32(q), qref_from_f32(inv));
            /* Denormal components (5e-39) or inverses (1e-38) keep only ~21 significant bits. */
            double tol = (scales[s] < 1e-38f || scales[s] > 1e37f) ? 1e-5 : F32_ALGEBRA_TOL;
            cr_assert(fabs(p.w - 1.0) < tol && fabs(p.x) < tol && fabs(p.y) < tol &&
                          fabs(p.z) < tol,
                      "q q^-1 != 1 at scale %g sample %d: %g %g %g %g", (double)scales[s], n, p.w,
                      p.x, p.y, p.z);
            p = qref_mul(qref_from_f32(inv), qref_from_f32(q));
            cr_assert(fabs(p.w - 1.0) < tol, "q^-1 q != 1 at scale %g", (double)scales[s]);
        }
    }
}

Test(quat_f32, conj_norm_dot_add_sub)
{
    qimu_quat_f32 a = {1, 2, 3, 4}, b = {-0.5f, 0.25f, 2, -1};
    qimu_quat_f32 c = qimu_quat_conj_f32(a), s = qimu_quat_add_f32(a, b);
    qimu_quat_f32 d = qimu_quat_sub_f32(s, b), h = qimu_quat_scale_f32(a, 0.5f);
    cr_assert(c.w >= 1 && c.w <= 1 && c.x <= -2 && c.x >= -2 && c.z <= -4 && c.z >= -4);
    cr_assert(fabsf(qimu_quat_norm_sq_f32(a) - 30.0f) <= 30.0f * FLT_EPSILON);
    cr_assert(fabs(qimu_quat_norm_f32(a) - sqrt(30.0)) <= sqrt(30.0) * F32_ALGEBRA_TOL);
    cr_assert(fabsf(qimu_quat_dot_f32(a, b) - 2.0f) <= 2 * FLT_EPSILON); /* -0.5+0.5+6-4 */
    cr_assert(d.w >= 1 && d.w <= 1 && d.y >= 3 && d.y <= 3, "(a + b) - b = a exactly here");
    cr_assert(h.z >= 2 && h.z <= 2);
    /* Norm without overflow or underflow of the squares. */
    qimu_quat_f32 big = {3e37f, 4e37f, 0, 0}, tiny = {3e-42f, 4e-42f, 0, 0};
    cr_assert(fabs(qimu_quat_norm_f32(big) / 5e37 - 1.0) < F32_ALGEBRA_TOL);
    cr_assert(fabs(qimu_quat_norm_f32(tiny) / 5e-42 - 1.0) < 1e-3, "denormal: 3 ulp inputs");
}

Test(quat_f32, canonical_sign)
{
    qimu_quat_f32 q = {-0.5f, 0.5f, -0.5f, 0.5f};
    qimu_quat_f32 c = qimu_quat_canonical_f32(q);
    cr_assert(c.w >= 0.5f && c.x <= -0.5f && c.y >= 0.5f && c.z <= -0.5f);
    c = qimu_quat_canonical_f32(c);
    cr_assert(c.w >= 0.5f && c.x <= -0.5f, "canonical is idempotent");
}

/* ------------------------------------------------------------------------------------------ */
/* Rotations                                                                                   */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, rotate_matches_full_product_and_preserves_length)
{
    qref_rng r = {3};
    for (int n = 0; n < 20000; n++) {
        qimu_quat_f32 q = f32_random_rotation(&r);
        qimu_vec3_f32 v = f32_random_vec(&r, 100.0);
        qimu_vec3_f32 o = qimu_quat_rotate_f32(q, v);
        qref_vec ref = qref_rotate(qref_from_f32(q), qref_vec_from_f32(v));
        double len = qref_vnorm(qref_vec_from_f32(v));
        double err = sqrt((o.x - ref.x) * (o.x - ref.x) + (o.y - ref.y) * (o.y - ref.y) +
                          (o.z - ref.z) * (o.z - ref.z));
        cr_assert(err <= len * F32_LENGTH_TOL, "rotate differs from q v q* at %d", n);
        cr_assert(fabs(qref_vnorm(qref_vec_from_f32(o)) - len) <= len * F32_LENGTH_TOL,
                  "rotation changed the length at %d", n);
        qimu_vec3_f32 back = qimu_quat_rotate_inv_f32(q, o);
        cr_assert(fabsf(back.x - v.x) <= (float)(2 * len * F32_LENGTH_TOL) &&
                      fabsf(back.y - v.y) <= (float)(2 * len * F32_LENGTH_TOL) &&
                      fabsf(back.z - v.z) <= (float)(2 * len * F32_LENGTH_TOL),
                  "rotate_inv does not undo rotate at %d", n);
    }
}

Test(quat_f32, rotate_worked_example)
{
    /* 90 deg about z maps x to y (right-hand rule). */
    qimu_quat_f32 q = qimu_quat_from_axis_angle_f32(f32_vec(0, 0, 2), (float)(M_PI / 2));
    qimu_vec3_f32 v = qimu_quat_rotate_f32(q, f32_vec(1, 0, 0));
    cr_assert(fabsf(v.x) < 1e-6f && fabsf(v.y - 1.0f) < 1e-6f && fabsf(v.z) < 1e-6f);
}

Test(quat_f32, composition_order)
{
    /* q_ab = 90 deg about z, q_bc = 90 deg about x. x_c -> (q_bc) x_b -> (q_ab) y_a. */
    qimu_quat_f32 q_ab = qimu_quat_from_axis_angle_f32(f32_vec(0, 0, 1), (float)(M_PI / 2));
    qimu_quat_f32 q_bc = qimu_quat_from_axis_angle_f32(f32_vec(1, 0, 0), (float)(M_PI / 2));
    qimu_quat_f32 q_ac = qimu_quat_compose_f32(q_ab, q_bc);
    qimu_vec3_f32 v = qimu_quat_rotate_f32(q_ac, f32_vec(0, 1, 0)); /* y_c -> z_b -> z_a */
    cr_assert(fabsf(v.z - 1.0f) < 1e-6f, "q_bc applied first: y_c -> z");
    v = qimu_quat_rotate_f32(q_ac, f32_vec(0, 0, 1)); /* z_c -> -y_b -> x_a */
    cr_assert(fabsf(v.x - 1.0f) < 1e-6f, "then q_ab: -y -> x");
    qref_rng r = {4};
    for (int n = 0; n < 5000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r), b = f32_random_rotation(&r);
        qimu_vec3_f32 x = f32_random_vec(&r, 1.0);
        qimu_vec3_f32 o1 = qimu_quat_rotate_f32(qimu_quat_compose_f32(a, b), x);
        qimu_vec3_f32 o2 = qimu_quat_rotate_f32(a, qimu_quat_rotate_f32(b, x));
        float tol = (float)(4 * F32_LENGTH_TOL);
        cr_assert(fabsf(o1.x - o2.x) < tol && fabsf(o1.y - o2.y) < tol && fabsf(o1.z - o2.z) < tol,
                  "compose(a, b) != a after b at %d", n);
    }
}

Test(quat_f32, axis_angle_round_trip_grid)
{
    /* Dense grid of axes (incl. coordinate axes) and angles incl. 0 and pi. */
    for (int ia = 0; ia < 26; ia++) {
        double ax = ia % 3 - 1, ay = (ia / 3) % 3 - 1, az = (ia / 9) % 3 - 1;
        if (ia == 13) {
            continue; /* (0, 0, 0) */
        }
        for (int k = 0; k <= 72; k++) {
            double ang = k * 2.5 * DEG;
            qimu_quat_f32 q = qimu_quat_from_axis_angle_f32(f32_vec(ax, ay, az), (float)ang);
            qref_quat ref = qref_axis_angle(ax, ay, az, (float)ang);
            cr_assert(f32_angle(q, ref) < F32_ANGLE_TOL_RAD, "from_axis_angle %d %d", ia, k);
            cr_assert(f32_norm_err(q) <= QIMU_NORM_BOUND_F32);
            qimu_vec3_f32 axis;
            float a2;
            qimu_quat_to_axis_angle_f32(q, &axis, &a2);
            cr_assert(a2 >= 0.0f && a2 <= (float)M_PI, "angle range");
            qimu_quat_f32 q2 = qimu_quat_from_axis_angle_f32(axis, a2);
            cr_assert(f32_angle(q2, ref) < 2 * F32_ANGLE_TOL_RAD, "round trip %d %d", ia, k);
            if (k > 0 && k < 72) {
                cr_assert(fabs(a2 - (float)ang) < F32_ANGLE_TOL_RAD, "angle %d %d", ia, k);
            }
            if (k == 0) {
                cr_assert(axis.x >= 1.0f && a2 <= 0.0f, "angle 0: axis x, angle 0");
            }
        }
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Matrices                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void f32_check_matrix_round_trip(qimu_quat_f32 q, const char *what, int n)
{
    float m[3][3];
    double mr[3][3];
    qimu_quat_to_matrix_f32(q, m);
    qref_to_matrix(qref_from_f32(q), mr);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            cr_assert(fabs(m[i][j] - mr[i][j]) < F32_ALGEBRA_TOL, "%s %d: m[%d][%d]", what, n, i,
                      j);
        }
    }
    qimu_quat_f32 back = qimu_quat_from_matrix_f32((const float(*)[3])m);
    cr_assert(back.w >= 0.0f, "canonical");
    cr_assert(f32_norm_err(back) <= QIMU_NORM_BOUND_F32);
    cr_assert(f32_angle(back, qref_from_f32(q)) < F32_ANGLE_TOL_RAD, "%s %d: from_matrix", what, n);
}

Test(quat_f32, matrix_round_trip_grid_and_half_turns)
{
    int n = 0;
    for (int ia = 0; ia < 27; ia++) {
        double ax = ia % 3 - 1, ay = (ia / 3) % 3 - 1, az = (ia / 9) % 3 - 1;
        if (ia == 13) {
            continue;
        }
        for (int k = 0; k <= 72; k++) {
            /* k = 72 is pi, the case where the trace-only formula breaks down. */
            qimu_quat_f32 q =
                qimu_quat_from_axis_angle_f32(f32_vec(ax, ay, az), (float)(k * 2.5 * DEG));
            f32_check_matrix_round_trip(q, "grid", n++);
        }
    }
    qref_rng r = {5};
    for (int k = 0; k < 20000; k++) {
        f32_check_matrix_round_trip(f32_random_rotation(&r), "random", k);
    }
    /* Exact half turns: w = 0, each diagonal element in turn largest. */
    qimu_quat_f32 half[] = {{0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}, {0, 0.6f, 0.8f, 0}};
    for (int k = 0; k < 4; k++) {
        f32_check_matrix_round_trip(half[k], "half", k);
    }
}

Test(quat_f32, from_matrix_non_finite)
{
    float m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, NAN}};
    cr_assert(f32_is_identity(qimu_quat_from_matrix_f32((const float(*)[3])m)));
    m[2][2] = INFINITY;
    cr_assert(f32_is_identity(qimu_quat_from_matrix_f32((const float(*)[3])m)));
}

/* ------------------------------------------------------------------------------------------ */
/* Euler ZYX                                                                                   */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, euler_matches_reference_and_round_trips_grid)
{
    for (int iy = -12; iy <= 12; iy++) {
        for (int ip = -12; ip <= 12; ip++) {
            for (int ir = -12; ir <= 12; ir++) {
                /* Pitch grid: -90..90 in 7.5 deg steps, so +-90 (gimbal lock) is included. */
                float yaw = (float)(iy * 15 * DEG), pitch = (float)(ip * 7.5 * DEG);
                float roll = (float)(ir * 15 * DEG);
                qimu_quat_f32 q = qimu_quat_from_euler_zyx_f32(yaw, pitch, roll);
                qref_quat ref = qref_from_euler_zyx(yaw, pitch, roll);
                cr_assert(f32_angle(q, ref) < F32_ANGLE_TOL_RAD, "from_euler %d %d %d", iy, ip, ir);
                float y2, p2, r2;
                qimu_quat_to_euler_zyx_f32(q, &y2, &p2, &r2);
                cr_assert(f32_angle(qimu_quat_from_euler_zyx_f32(y2, p2, r2), ref) <
                              2 * F32_ANGLE_TOL_RAD,
                          "euler round trip %d %d %d", iy, ip, ir);
                cr_assert(y2 >= -(float)M_PI && y2 <= (float)M_PI && r2 >= -(float)M_PI &&
                          r2 <= (float)M_PI && p2 >= -(float)(M_PI / 2) && p2 <= (float)(M_PI / 2));
                if (ip == 12 || ip == -12) {
                    cr_assert(p2 >= (float)(ip / 12 * M_PI / 2) &&
                                  p2 <= (float)(ip / 12 * M_PI / 2),
                              "gimbal lock: pitch is exactly +-pi/2");
                    cr_assert(!(fabsf(r2) > 0.0f), "gimbal lock: roll is 0");
                    double comb = ip > 0 ? yaw - roll : yaw + roll;
                    cr_assert(fabs(qref_wrap(y2 - comb)) < 4 * F32_ANGLE_TOL_RAD,
                              "gimbal lock: yaw is the combined angle %d %d %d", iy, ip, ir);
                } else if (abs(iy) < 12 && abs(ir) < 12) {
                    /* Away from the lock and from the +-180 deg wrap the angles are unique. */
                    double tol = F32_ANGLE_TOL_RAD / cos(pitch);
                    cr_assert(fabs(y2 - yaw) < tol && fabs(p2 - pitch) < F32_ANGLE_TOL_RAD &&
                                  fabs(r2 - roll) < tol,
                              "euler angles %d %d %d: %g %g %g", iy, ip, ir, y2, p2, r2);
                }
            }
        }
    }
}

Test(quat_f32, euler_near_gimbal_lock)
{
    /* Pitch approaching 90 deg from below: the rotation still round-trips, pitch is accurate. */
    const double off_rad[] = {1e-2, 1e-3, 1e-4, 1e-5, 2e-6, 1e-6, 1e-7, 0.0};
    qref_rng r = {6};
    for (unsigned k = 0; k < sizeof off_rad / sizeof off_rad[0]; k++) {
        for (int n = 0; n < 500; n++) {
            double sgn = n % 2 ? 1.0 : -1.0;
            double yaw = qref_uniform(&r, -M_PI, M_PI), roll = qref_uniform(&r, -M_PI, M_PI);
            double pitch = sgn * (M_PI / 2 - off_rad[k]);
            qref_quat ref = qref_from_euler_zyx(yaw, pitch, roll);
            qimu_quat_f32 q = qimu_quat_normalize_f32(qref_to_f32(ref));
            float y2, p2, r2;
            qimu_quat_to_euler_zyx_f32(q, &y2, &p2, &r2);
            /* Folding into yaw moves the rotation by at most the distance to the lock. */
            double tol = 4 * F32_ANGLE_TOL_RAD + QIMU_EULER_GIMBAL_COS_F32;
            cr_assert(f32_angle(qimu_quat_from_euler_zyx_f32(y2, p2, r2), ref) < tol,
                      "round trip at %g rad from the lock", off_rad[k]);
            cr_assert(fabs(p2 - pitch) < tol, "pitch at %g rad from the lock: %g vs %g", off_rad[k],
                      (double)p2, pitch);
        }
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Exp / log / angle between / two vectors                                                     */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, exp_log_round_trip_incl_tiny_angles)
{
    /* Angles spanning the series threshold (0.25 rad), tiny and near pi. */
    const double ang[] = {0.0,    1e-30, 1e-20,  1e-10, 1e-5, 1e-3, 0.1,
                          0.2499, 0.25,  0.2501, 1.0,   2.0,  3.0,  M_PI - 1e-3};
    qref_rng r = {7};
    for (unsigned k = 0; k < sizeof ang / sizeof ang[0]; k++) {
        for (int n = 0; n < 500; n++) {
            qref_vec ax = {qref_uniform(&r, -1, 1), qref_uniform(&r, -1, 1),
                           qref_uniform(&r, -1, 1)};
            double s = ang[k] / qref_vnorm(ax);
            qimu_vec3_f32 rv = f32_vec(ax.x * s, ax.y * s, ax.z * s);
            qimu_quat_f32 q = qimu_quat_exp_f32(rv);
            qref_quat ref = qref_exp(qref_vec_from_f32(rv));
            cr_assert(fabs(q.w - ref.w) < F32_ALGEBRA_TOL && fabs(q.x - ref.x) < F32_ALGEBRA_TOL &&
                          fabs(q.y - ref.y) < F32_ALGEBRA_TOL &&
                          fabs(q.z - ref.z) < F32_ALGEBRA_TOL,
                      "exp at angle %g", ang[k]);
            cr_assert(f32_norm_err(q) <= QIMU_NORM_BOUND_F32, "exp is unit at %g", ang[k]);
            qimu_vec3_f32 back = qimu_quat_log_f32(q);
            /* Relative for tiny vectors: log(exp(r)) = r to a few ulps, even at 1e-30 rad. */
            double tol = F32_ANGLE_TOL_RAD * (ang[k] < 1.0 ? ang[k] : 1.0) + 1e-45;
            cr_assert(fabsf(back.x - rv.x) <= tol && fabsf(back.y - rv.y) <= tol &&
                          fabsf(back.z - rv.z) <= tol,
                      "log(exp(r)) != r at angle %g: %g vs %g", ang[k], (double)back.x,
                      (double)rv.x);
        }
    }
}

Test(quat_f32, log_takes_short_rotation)
{
    /* -q is the same rotation: the log has |r| <= pi and the same value. */
    qimu_quat_f32 q = qimu_quat_exp_f32(f32_vec(0.3, -0.2, 0.1));
    qimu_vec3_f32 a = qimu_quat_log_f32(q), b = qimu_quat_log_f32(qimu_quat_scale_f32(q, -1));
    cr_assert(fabsf(a.x - b.x) < 1e-7f && fabsf(a.y - b.y) < 1e-7f && fabsf(a.z - b.z) < 1e-7f);
    cr_assert(fabsf(a.x - 0.3f) < 1e-6f);
}

Test(quat_f32, angle_between)
{
    qref_rng r = {8};
    for (int n = 0; n < 10000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r);
        double ang = n < 5000 ? qref_uniform(&r, 0, M_PI) : pow(10.0, qref_uniform(&r, -7, 0));
        qimu_quat_f32 d = qimu_quat_exp_f32(f32_vec(0, ang, 0));
        qimu_quat_f32 b = qimu_quat_mul_f32(a, d);
        double ref = qref_angle_between(qref_from_f32(a), qref_from_f32(b));
        float got = qimu_quat_angle_between_f32(a, b);
        cr_assert(fabs(got - ref) < 2 * F32_ANGLE_TOL_RAD, "angle %g: %g vs %g", ang, got, ref);
        cr_assert(fabsf(qimu_quat_angle_between_f32(a, qimu_quat_scale_f32(b, -1)) - got) <
                      FLT_EPSILON,
                  "sign-insensitive");
        cr_assert(got >= 0.0f && got <= (float)M_PI);
    }
    qimu_quat_f32 z = {0, 0, 0, 0};
    cr_assert(!(qimu_quat_angle_between_f32(z, qimu_quat_identity_f32()) > 0.0f));
}

static void f32_check_two_vectors(qimu_vec3_f32 u, qimu_vec3_f32 v, const char *what, int n)
{
    qimu_quat_f32 q = qimu_quat_from_two_vectors_f32(u, v);
    qref_vec ud = qref_vec_from_f32(u), vd = qref_vec_from_f32(v);
    double nu = qref_vnorm(ud), nv = qref_vnorm(vd);
    qref_vec o = qref_rotate(qref_from_f32(q), ud);
    double err = sqrt(pow(o.x / nu - vd.x / nv, 2) + pow(o.y / nu - vd.y / nv, 2) +
                      pow(o.z / nu - vd.z / nv, 2));
    cr_assert(f32_norm_err(q) <= QIMU_NORM_BOUND_F32, "%s %d: unit", what, n);
    cr_assert(err < 2 * F32_ANGLE_TOL_RAD, "%s %d: q u q* not along v (%g)", what, n, err);
    /* Shortest arc: the rotation angle equals the angle between u and v. */
    double c = (ud.x * vd.x + ud.y * vd.y + ud.z * vd.z) / (nu * nv);
    qref_vec x = {ud.y * vd.z - ud.z * vd.y, ud.z * vd.x - ud.x * vd.z, ud.x * vd.y - ud.y * vd.x};
    double ang = atan2(qref_vnorm(x) / (nu * nv), c);
    cr_assert(fabs(qref_angle_between(qref_from_f32(q), (qref_quat){1, 0, 0, 0}) - ang) <
                  2 * F32_ANGLE_TOL_RAD,
              "%s %d: not the shortest arc", what, n);
}

Test(quat_f32, from_two_vectors)
{
    qref_rng r = {9};
    for (int n = 0; n < 20000; n++) {
        f32_check_two_vectors(f32_random_vec(&r, 10), f32_random_vec(&r, 1e-3), "random", n);
    }
    for (int n = 0; n < 2000; n++) {
        qimu_vec3_f32 u = f32_random_vec(&r, 1);
        float s = (float)qref_uniform(&r, 0.1, 10);
        f32_check_two_vectors(u, qimu_vec3_scale_f32(u, s), "parallel", n);
        f32_check_two_vectors(u, qimu_vec3_scale_f32(u, -s), "opposite", n);
        /* Nearly opposite: v = -u turned by a small angle about an axis perpendicular to u. */
        qimu_vec3_f32 p = qimu_vec3_normalize_f32(qimu_vec3_cross_f32(u, f32_random_vec(&r, 1)));
        float ang = (float)pow(10.0, qref_uniform(&r, -6, -1));
        qimu_vec3_f32 v =
            qimu_quat_rotate_f32(qimu_quat_from_axis_angle_f32(p, ang), qimu_vec3_scale_f32(u, -1));
        f32_check_two_vectors(u, v, "nearly opposite", n);
    }
    const qimu_vec3_f32 axes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int k = 0; k < 4; k++) {
        f32_check_two_vectors(axes[k], qimu_vec3_scale_f32(axes[k], -1), "axis opposite", k);
        f32_check_two_vectors(axes[k], axes[k], "axis equal", k);
    }
    qimu_vec3_f32 zero = {0, 0, 0}, nan = {NAN, 0, 0};
    cr_assert(f32_is_identity(qimu_quat_from_two_vectors_f32(zero, axes[0])), "zero u");
    cr_assert(f32_is_identity(qimu_quat_from_two_vectors_f32(axes[0], zero)), "zero v");
    cr_assert(f32_is_identity(qimu_quat_from_two_vectors_f32(nan, axes[0])), "NaN u");
}

/* ------------------------------------------------------------------------------------------ */
/* Interpolation                                                                               */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, slerp_endpoints_speed_and_reference)
{
    qref_rng r = {10};
    for (int n = 0; n < 2000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r), b = f32_random_rotation(&r);
        double theta = qref_angle_between(qref_from_f32(a), qref_from_f32(b));
        qimu_quat_f32 s0 = qimu_quat_slerp_f32(a, b, 0.0f), s1 = qimu_quat_slerp_f32(a, b, 1.0f);
        cr_assert(f32_angle(s0, qref_from_f32(a)) < F32_ANGLE_TOL_RAD, "t = 0 gives a");
        cr_assert(f32_angle(s1, qref_from_f32(b)) < F32_ANGLE_TOL_RAD, "t = 1 gives b");
        /* Constant angular speed: equal steps in t are equal angles theta / steps. */
        const int steps = 16;
        qimu_quat_f32 prev = s0;
        for (int k = 1; k <= steps; k++) {
            qimu_quat_f32 cur = qimu_quat_slerp_f32(a, b, (float)k / steps);
            double step = qref_angle_between(qref_from_f32(prev), qref_from_f32(cur));
            double from_a = f32_angle(cur, qref_from_f32(a));
            cr_assert(fabs(step - theta / steps) < theta * F32_SLERP_SPEED_TOL + 1e-6,
                      "speed at %d/%d: %g vs %g", k, steps, step, theta / steps);
            cr_assert(fabs(from_a - theta * k / steps) < 4 * F32_ANGLE_TOL_RAD,
                      "angle from a at %d/%d", k, steps);
            cr_assert(f32_norm_err(cur) <= QIMU_NORM_BOUND_F32);
            prev = cur;
        }
    }
}

Test(quat_f32, slerp_short_and_long_path)
{
    qref_rng r = {11};
    for (int n = 0; n < 2000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r), b = f32_random_rotation(&r);
        double theta = qref_angle_between(qref_from_f32(a), qref_from_f32(b));
        /* -b is the same rotation: the short path ignores the sign. */
        qimu_quat_f32 m1 = qimu_quat_slerp_f32(a, b, 0.5f);
        qimu_quat_f32 m2 = qimu_quat_slerp_f32(a, qimu_quat_scale_f32(b, -1), 0.5f);
        cr_assert(f32_angle(m1, qref_from_f32(m2)) < 2 * F32_ANGLE_TOL_RAD, "sign of b");
        cr_assert(fabs(f32_angle(m1, qref_from_f32(a)) - theta / 2) < 4 * F32_ANGLE_TOL_RAD);
        /* Long path: at t the rotation from a is t (2 pi - theta), the other way round. */
        for (int k = 0; k <= 8; k++) {
            float t = (float)k / 8;
            qimu_quat_f32 l = qimu_quat_slerp_path_f32(a, b, t, QIMU_SLERP_LONG);
            double want = t * (2 * M_PI - theta);
            want = want > M_PI ? 2 * M_PI - want : want;
            cr_assert(fabs(f32_angle(l, qref_from_f32(a)) - want) < 8 * F32_ANGLE_TOL_RAD,
                      "long path at t = %g: %g vs %g", t, f32_angle(l, qref_from_f32(a)), want);
            /* The long midpoint is the short midpoint turned by a half turn. */
            if (k == 4 && theta > 1e-3) {
                cr_assert(fabs(f32_angle(l, qref_from_f32(m1)) - M_PI) < 1e-5);
            }
        }
    }
}

Test(quat_f32, slerp_nearly_equal_and_equal)
{
    qref_rng r = {12};
    for (int n = 0; n < 3000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r);
        double ang = n == 0 ? 0.0 : pow(10.0, qref_uniform(&r, -8, -2));
        qimu_quat_f32 b =
            qimu_quat_normalize_f32(qimu_quat_mul_f32(a, qimu_quat_exp_f32(f32_vec(ang, 0, 0))));
        float t = (float)qref_uniform(&r, 0, 1);
        qimu_quat_f32 s = qimu_quat_slerp_f32(a, b, t);
        cr_assert(f32_finite(s), "finite");
        cr_assert(f32_norm_err(s) <= QIMU_NORM_BOUND_F32);
        double theta = qref_angle_between(qref_from_f32(a), qref_from_f32(b));
        cr_assert(fabs(f32_angle(s, qref_from_f32(a)) - t * theta) < 2 * F32_ANGLE_TOL_RAD,
                  "nearly equal, angle %g", ang);
        /* Long path between nearly equal rotations: at t = 0.5 it is pi - theta/2 from a. */
        qimu_quat_f32 l = qimu_quat_slerp_path_f32(a, b, 0.5f, QIMU_SLERP_LONG);
        cr_assert(fabs(f32_angle(l, qref_from_f32(a)) - (M_PI - theta / 2)) < 1e-5,
                  "long between nearly equal, angle %g: %.9g", ang, f32_angle(l, qref_from_f32(a)));
        l = qimu_quat_slerp_path_f32(a, b, 1.0f, QIMU_SLERP_LONG);
        cr_assert(f32_angle(l, qref_from_f32(b)) < 4 * F32_ANGLE_TOL_RAD, "long ends at b");
    }
}

Test(quat_f32, nlerp)
{
    qref_rng r = {13};
    for (int n = 0; n < 5000; n++) {
        qimu_quat_f32 a = f32_random_rotation(&r), b = f32_random_rotation(&r);
        if (n % 2) {
            /* Nearly opposite 4-vectors: the same rotation up to a tiny turn. */
            b = qimu_quat_scale_f32(qimu_quat_mul_f32(a, qimu_quat_exp_f32(f32_vec(0, 0, 1e-6))),
                                    -1);
        }
        cr_assert(f32_angle(qimu_quat_nlerp_f32(a, b, 0), qref_from_f32(a)) < F32_ANGLE_TOL_RAD);
        cr_assert(f32_angle(qimu_quat_nlerp_f32(a, b, 1), qref_from_f32(b)) < F32_ANGLE_TOL_RAD);
        qimu_quat_f32 m = qimu_quat_nlerp_f32(a, b, 0.5f);
        double theta = qref_angle_between(qref_from_f32(a), qref_from_f32(b));
        /* At t = 0.5 nlerp and slerp agree: the chord midpoint is the arc midpoint. */
        cr_assert(fabs(f32_angle(m, qref_from_f32(a)) - theta / 2) < 4 * F32_ANGLE_TOL_RAD,
                  "nlerp midpoint on the short path");
        cr_assert(f32_norm_err(m) <= QIMU_NORM_BOUND_F32);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Normalization and drift                                                                     */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, renormalize_bound_over_newton_range_and_beyond)
{
    /* Every | |q|^2 - 1 | up to the Newton limit and past it, random directions. */
    qref_rng r = {14};
    double worst = 0.0;
    for (int n = 0; n < 200000; n++) {
        qref_quat d = qref_random_rotation(&r);
        double e = n < 150000 ? qref_uniform(&r, -1.0, 1.0) * QIMU_RENORM_NEWTON_LIMIT_F32
                              : qref_uniform(&r, -0.9, 3.0);
        double s = sqrt(1.0 + e);
        qimu_quat_f32 q = {(float)(d.w * s), (float)(d.x * s), (float)(d.y * s), (float)(d.z * s)};
        qimu_quat_f32 o = qimu_quat_renormalize_f32(q);
        double err = f32_norm_err(o);
        worst = err > worst ? err : worst;
        cr_assert(err <= QIMU_NORM_BOUND_F32, "renormalize: | |q| - 1 | = %g at e = %g", err, e);
        cr_assert(f32_angle(o, qref_from_f32(q)) < F32_ANGLE_TOL_RAD, "direction kept");
    }
    cr_log_info("renormalize: max | |q| - 1 | = %.3g (bound %.3g)", worst,
                (double)QIMU_NORM_BOUND_F32);
}

/*
 * The drift test: 1e7 seeded random gyro integrations and products. Each step integrates
 * a random rate (|omega| <= 2000 deg/s, dt = 1 ms, every 64th step dt = 50 ms, beyond the
 * series path); every 16th step also multiplies by a random rotation from the left and every
 * 16th (offset) from the right. The same float inputs drive a double reference (exact exp, exact
 * normalization). Asserted: | |q| - 1 | <= QIMU_NORM_BOUND_F32 after every step, and the float
 * orientation stays within F32_DRIFT_ANGLE_TOL_RAD of the double one.
 *
 * The angle bound: each step adds a rounding error of a few units (u = 2^-24) in independent
 * directions, so the difference is a random walk of about c u sqrt(N) rad (c ~ 4: 4e-4 rad at
 * N = 1e7). F32_DRIFT_ANGLE_TOL_RAD = 2e-3 rad (0.11 deg) allows for 5x that; a systematic bias
 * of even 0.1 u per step would grow as N and break it (0.06 rad).
 *
 * The host -O2 build runs the full 1e7 steps. Only under AddressSanitizer (10x slower) the count
 * is cut to 1e6 so the asan variant stays at a few seconds; the bound is unchanged there.
 */
#define F32_DRIFT_ANGLE_TOL_RAD 2e-3
#if defined(__SANITIZE_ADDRESS__)
#define F32_DRIFT_STEPS 1000000L
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define F32_DRIFT_STEPS 1000000L
#endif
#endif
#ifndef F32_DRIFT_STEPS
#define F32_DRIFT_STEPS 10000000L
#endif

Test(quat_f32, drift_1e7_integrations_and_products, .timeout = 120)
{
    qref_rng r = {20240601};
    const double max_rate = 2000.0 * DEG;
    qimu_quat_f32 q = qimu_quat_identity_f32();
    qref_quat qd = {1, 0, 0, 0};
    double worst_norm = 0.0, worst_angle = 0.0;
    for (long n = 0; n < F32_DRIFT_STEPS; n++) {
        qimu_vec3_f32 w = f32_random_vec(&r, max_rate);
        float dt = (n % 64 == 63) ? 0.05f : 0.001f;
        q = qimu_quat_integrate_gyro_f32(q, w, dt);
        qref_vec rv = {(double)w.x * dt, (double)w.y * dt, (double)w.z * dt};
        qd = qref_normalize(qref_mul(qd, qref_exp(rv)));
        if (n % 16 == 5) {
            qimu_quat_f32 p = f32_random_rotation(&r);
            q = qimu_quat_renormalize_f32(qimu_quat_mul_f32(p, q));
            qd = qref_normalize(qref_mul(qref_from_f32(p), qd));
        } else if (n % 16 == 13) {
            qimu_quat_f32 p = f32_random_rotation(&r);
            q = qimu_quat_renormalize_f32(qimu_quat_mul_f32(q, p));
            qd = qref_normalize(qref_mul(qd, qref_from_f32(p)));
        }
        double ne = f32_norm_err(q);
        if (ne > worst_norm) {
            worst_norm = ne;
            cr_assert(ne <= QIMU_NORM_BOUND_F32, "step %ld: | |q| - 1 | = %g", n, ne);
        }
        if (n % 1024 == 0 || n == F32_DRIFT_STEPS - 1) {
            double a = qref_angle_between(qref_from_f32(q), qd);
            worst_angle = a > worst_angle ? a : worst_angle;
            cr_assert(a < F32_DRIFT_ANGLE_TOL_RAD, "step %ld: %g rad from double", n, a);
        }
    }
    cr_log_info("drift over %ld steps: max | |q| - 1 | = %.3g (bound %.3g), max angle vs double "
                "= %.3g rad (%.3g deg, bound %.3g rad)",
                (long)F32_DRIFT_STEPS, worst_norm, (double)QIMU_NORM_BOUND_F32, worst_angle,
                worst_angle / DEG, F32_DRIFT_ANGLE_TOL_RAD);
}

Test(quat_f32, integrate_matches_exact_rotation)
{
    /* Constant rate about a fixed axis: 1000 steps of 1 ms equal one exp of the total angle. */
    qimu_vec3_f32 w = {0.3f, -1.2f, 2.0f};
    qimu_quat_f32 q = qimu_quat_identity_f32();
    for (int n = 0; n < 1000; n++) {
        q = qimu_quat_integrate_gyro_f32(q, w, 0.001f);
    }
    qref_vec total = {w.x * (double)(0.001f) * 1000, w.y * (double)(0.001f) * 1000,
                      w.z * (double)(0.001f) * 1000};
    cr_assert(f32_angle(q, qref_exp(total)) < 1000 * 2 * FLT_EPSILON, "%g",
              f32_angle(q, qref_exp(total)));
    /* Body rates act on the right: q * exp(omega dt), not exp(omega dt) * q. */
    qimu_quat_f32 q0 = qimu_quat_from_axis_angle_f32(f32_vec(0, 0, 1), (float)(M_PI / 2));
    qimu_quat_f32 q1 = qimu_quat_integrate_gyro_f32(q0, f32_vec(1, 0, 0), 0.1f);
    qref_quat want = qref_mul(qref_from_f32(q0), qref_exp((qref_vec){0.1, 0, 0}));
    cr_assert(f32_angle(q1, want) < F32_ANGLE_TOL_RAD);
}

/* ------------------------------------------------------------------------------------------ */
/* Edge cases: zero, NaN, Inf, denormals                                                       */
/* ------------------------------------------------------------------------------------------ */

Test(quat_f32, zero_quaternion)
{
    qimu_quat_f32 z = {0, 0, 0, 0};
    cr_assert(f32_is_identity(qimu_quat_normalize_f32(z)), "normalize(0) = 1");
    cr_assert(f32_is_identity(qimu_quat_renormalize_f32(z)), "renormalize(0) = 1");
    cr_assert(f32_is_identity(qimu_quat_inv_f32(z)), "inv(0) = 1");
    qimu_vec3_f32 l = qimu_quat_log_f32(z), axis;
    cr_assert(!(fabsf(l.x) > 0 || fabsf(l.y) > 0 || fabsf(l.z) > 0), "log(0) = 0");
    float ang;
    qimu_quat_to_axis_angle_f32(z, &axis, &ang);
    cr_assert(axis.x >= 1.0f && !(ang > 0.0f), "axis-angle of 0 is the identity's");
    cr_assert(f32_is_identity(qimu_quat_from_axis_angle_f32(f32_vec(0, 0, 0), 1.0f)), "zero axis");
    qimu_vec3_f32 nz = qimu_vec3_normalize_f32(f32_vec(0, 0, 0));
    cr_assert(!(fabsf(nz.x) > 0 || fabsf(nz.y) > 0 || fabsf(nz.z) > 0), "normalize(0 vec) = 0");
    cr_assert(!(qimu_vec3_norm_f32(nz) > 0));
}

Test(quat_f32, nan_and_inf_inputs)
{
    const float bad[] = {NAN, INFINITY, -INFINITY};
    for (int k = 0; k < 3; k++) {
        qimu_quat_f32 q = {0.5f, bad[k], 0.5f, 0.5f};
        qimu_vec3_f32 v = {0.1f, bad[k], 0.0f};
        cr_assert(f32_is_identity(qimu_quat_normalize_f32(q)), "normalize %d", k);
        cr_assert(f32_is_identity(qimu_quat_renormalize_f32(q)), "renormalize %d", k);
        cr_assert(f32_is_identity(qimu_quat_inv_f32(q)), "inv %d", k);
        cr_assert(f32_is_identity(qimu_quat_exp_f32(v)), "exp %d", k);
        cr_assert(f32_is_identity(qimu_quat_from_axis_angle_f32(v, 1.0f)), "axis %d", k);
        cr_assert(f32_is_identity(qimu_quat_from_axis_angle_f32(f32_vec(1, 0, 0), bad[k])));
        qimu_vec3_f32 l = qimu_quat_log_f32(q), nv = qimu_vec3_normalize_f32(v);
        cr_assert(!(fabsf(l.x) > 0 || fabsf(l.y) > 0 || fabsf(l.z) > 0), "log %d", k);
        cr_assert(!(fabsf(nv.x) > 0 || fabsf(nv.y) > 0 || fabsf(nv.z) > 0), "vnormalize %d", k);
        /* A bad gyro sample skips the step instead of poisoning the state. */
        qimu_quat_f32 s = qimu_quat_from_axis_angle_f32(f32_vec(1, 2, 3), 0.7f);
        qimu_quat_f32 s2 = qimu_quat_integrate_gyro_f32(s, v, 0.01f);
        cr_assert(f32_angle(s2, qref_from_f32(s)) < F32_ANGLE_TOL_RAD, "gyro %d", k);
        s2 = qimu_quat_integrate_gyro_f32(s, f32_vec(1, 0, 0), bad[k]);
        cr_assert(f32_angle(s2, qref_from_f32(s)) < F32_ANGLE_TOL_RAD, "dt %d", k);
        qimu_quat_f32 sl = qimu_quat_slerp_f32(q, s, 0.5f);
        cr_assert(f32_finite(sl), "slerp with bad input stays finite %d", k);
        cr_assert(f32_finite(qimu_quat_nlerp_f32(q, s, 0.5f)), "nlerp %d", k);
    }
    /* NaN propagates through the pure algebra (documented). */
    qimu_quat_f32 n = {NAN, 0, 0, 0};
    cr_assert(isnan(qimu_quat_mul_f32(n, qimu_quat_identity_f32()).w));
    cr_assert(isnan(qimu_quat_norm_f32(n)));
    qimu_quat_f32 inf = {INFINITY, 0, 0, 0};
    cr_assert(isinf(qimu_quat_norm_f32(inf)));
}

Test(quat_f32, denormal_and_huge_inputs)
{
    /* A denormal quaternion still has a direction: normalize and inv find it. */
    qimu_quat_f32 d = {3e-40f, -4e-40f, 0.0f, 1.2e-39f};
    qref_quat dd = qref_from_f32(d);
    qimu_quat_f32 n = qimu_quat_normalize_f32(d);
    cr_assert(f32_norm_err(n) <= QIMU_NORM_BOUND_F32);
    cr_assert(f32_angle(n, dd) < F32_ANGLE_TOL_RAD, "denormal direction kept");
    qimu_quat_f32 big = {3e38f, -3e38f, 1e38f, 2e38f};
    n = qimu_quat_normalize_f32(big);
    cr_assert(f32_norm_err(n) <= QIMU_NORM_BOUND_F32, "|q|^2 overflows, normalize does not");
    cr_assert(f32_angle(n, qref_from_f32(big)) < F32_ANGLE_TOL_RAD);
    qimu_quat_f32 ib = qimu_quat_inv_f32(big);
    qref_quat p = qref_mul(qref_from_f32(big), qref_from_f32(ib));
    cr_assert(fabs(p.w - 1.0) < 1e-5, "inverse of a huge quaternion (result near denormal)");
    qimu_vec3_f32 vd = qimu_vec3_normalize_f32(f32_vec(1e-42, -1e-42, 0));
    cr_assert(fabsf(vd.x - (float)M_SQRT1_2) < 1e-6f && fabsf(vd.y + (float)M_SQRT1_2) < 1e-6f);
    qimu_vec3_f32 vb = qimu_vec3_normalize_f32(f32_vec(3e38, 3e38, 0));
    cr_assert(fabsf(vb.x - (float)M_SQRT1_2) < 1e-6f);
    cr_assert(fabs(qimu_vec3_norm_f32(f32_vec(1.5e38, 2e38, 0)) / 2.5e38 - 1.0) < F32_LENGTH_TOL);
    /* Denormal rotation vector: exp is the identity to float precision, log gives it back. */
    qimu_vec3_f32 rv = {1e-40f, 0, 0};
    qimu_vec3_f32 l = qimu_quat_log_f32(qimu_quat_exp_f32(rv));
    cr_assert(fabsf(l.x - rv.x) <= 2e-45f, "log(exp(1e-40))");
    /* A denormal axis is still an axis. */
    qimu_quat_f32 qa = qimu_quat_from_axis_angle_f32(f32_vec(0, 1e-41, 0), (float)(M_PI / 2));
    cr_assert(f32_angle(qa, qref_axis_angle(0, 1, 0, M_PI / 2)) < F32_ANGLE_TOL_RAD);
    /* Denormal vectors in from_two_vectors. */
    f32_check_two_vectors(f32_vec(1e-41, 0, 0), f32_vec(0, 2e-41, 0), "denormal", 0);
}

/* Finite rotation vectors whose length overflows float: exp still gives a unit quaternion about
 * the axis of r (the header's promise of a finite result for every finite input). */
Test(quat_f32, exp_of_huge_finite_rotation_vectors)
{
    const qimu_vec3_f32 rs[] = {{3e38f, 3e38f, 0.0f},   {FLT_MAX, FLT_MAX, FLT_MAX},
                                {-FLT_MAX, 0.0f, 0.0f}, {2e38f, -2e38f, 2e38f},
                                {1e30f, 0.0f, -1e30f},  {0.0f, 5e19f, 0.0f}};
    for (unsigned k = 0; k < sizeof rs / sizeof rs[0]; k++) {
        qimu_vec3_f32 r = rs[k];
        qimu_quat_f32 q = qimu_quat_exp_f32(r);
        cr_assert(f32_finite(q), "exp(r %u) = (%g %g %g %g) is not finite", k, q.w, q.x, q.y, q.z);
        cr_assert_leq(f32_norm_err(q), 4.0 * QIMU_NORM_BOUND_F32, "exp(r %u): | |q| - 1 | = %g", k,
                      f32_norm_err(q));
        /* the vector part is parallel to r: (q.x, q.y, q.z) x r / (|q_v| |r|) ~ 0 */
        qref_vec u = {q.x, q.y, q.z}, v = {r.x, r.y, r.z};
        double un = qref_vnorm(u), vn = qref_vnorm(v);
        if (un > 1e-3) {
            qref_vec c = {u.y * v.z - u.z * v.y, u.z * v.x - u.x * v.z, u.x * v.y - u.y * v.x};
            cr_assert_leq(qref_vnorm(c) / (un * vn), F32_ANGLE_TOL_RAD, "exp(r %u): axis", k);
        }
    }
    qimu_quat_f32 q = qimu_quat_exp_f32(rs[0]);
    cr_assert(q.x >= q.y && q.x <= q.y && !(fabsf(q.z) > 0.0f), "symmetric input, symmetric q");
}

/* The zero quaternion has no rotation: Euler angles (0, 0, 0), as in fixed point; tiny and
 * huge quaternions give the angles of their direction. */
Test(quat_f32, euler_of_zero_tiny_and_huge_quaternions)
{
    float y, p, r;
    qimu_quat_f32 z = {0.0f, 0.0f, 0.0f, 0.0f}, mz = {-0.0f, 0.0f, -0.0f, 0.0f};
    qimu_quat_to_euler_zyx_f32(z, &y, &p, &r);
    cr_assert(!(fabsf(y) > 0.0f) && !(fabsf(p) > 0.0f) && !(fabsf(r) > 0.0f),
              "euler(0) = (%g, %g, %g), not (0, 0, 0)", y, p, r);
    qimu_quat_to_euler_zyx_f32(mz, &y, &p, &r);
    cr_assert(!(fabsf(y) > 0.0f) && !(fabsf(p) > 0.0f) && !(fabsf(r) > 0.0f), "euler(-0)");
    qimu_quat_f32 n = qimu_quat_from_euler_zyx_f32(0.3f, -0.4f, 1.1f);
    const float scales[] = {1e-41f, 1e-30f, 1e-20f, 1e20f, 1e30f, 1e38f};
    for (unsigned k = 0; k < sizeof scales / sizeof scales[0]; k++) {
        qimu_quat_f32 q = qimu_quat_scale_f32(n, scales[k]);
        qimu_quat_to_euler_zyx_f32(q, &y, &p, &r);
        /* a denormal scale keeps only a few digits of each component */
        double tol = scales[k] < 1e-38f ? 1e-3 : 1e-6;
        cr_assert(fabs(y - 0.3) < tol && fabs(p + 0.4) < tol && fabs(r - 1.1) < tol,
                  "scale %g: (%g, %g, %g)", scales[k], y, p, r);
    }
    qimu_quat_f32 nq = {NAN, 0.0f, 0.0f, 0.0f};
    qimu_quat_to_euler_zyx_f32(nq, &y, &p, &r);
    cr_assert(isnan(p), "NaN in, NaN out");
}

Test(quat_f32, vector_helpers)
{
    qimu_vec3_f32 a = {1, 2, 3}, b = {-2, 0.5f, 4};
    qimu_vec3_f32 s = qimu_vec3_add_f32(a, b), d = qimu_vec3_sub_f32(a, b);
    qimu_vec3_f32 c = qimu_vec3_cross_f32(a, b), k = qimu_vec3_scale_f32(a, -2);
    cr_assert(s.x >= -1 && s.x <= -1 && d.z >= -1 && d.z <= -1 && k.y >= -4 && k.y <= -4);
    /* (2*4 - 3*0.5, 3*-2 - 1*4, 1*0.5 - 2*-2) */
    cr_assert(c.x >= 6.5f && c.x <= 6.5f && c.y >= -10 && c.y <= -10 && c.z >= 4.5f && c.z <= 4.5f);
    cr_assert(fabsf(qimu_vec3_dot_f32(a, b) - 11.0f) <= 0.0f + FLT_EPSILON * 11);
    cr_assert(fabsf(qimu_vec3_norm_f32(a) - sqrtf(14.0f)) <= FLT_EPSILON * 4);
    qimu_vec3_f32 u = qimu_vec3_normalize_f32(a);
    cr_assert(fabs(qref_vnorm(qref_vec_from_f32(u)) - 1.0) < F32_LENGTH_TOL);
}
