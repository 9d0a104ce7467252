/* SPDX-License-Identifier: MIT */
/* Fixed vs float agreement: every _q30 function against its _f32 counterpart on the same random
 * inputs (each drawn in double, then rounded to float and to the Q format). */
#include <criterion/criterion.h>
#include <math.h>

#include "q30_test_util.h"

/* Both cores are far more accurate than this; float's own error (a few FLT_EPSILON = 1.2e-7
 * relative) dominates. Angles between rotations [rad], relative errors of vectors and scalars
 * [dimensionless]. */
#define AGREE_ANGLE_TOL_RAD 1e-6
#define AGREE_REL_TOL       1e-6
#define AGREE_SAMPLES       100000L

static qimu_quat_f32 to_f32(q30t_qd d)
{
    qimu_quat_f32 q = {(float)d.w, (float)d.x, (float)d.y, (float)d.z};
    return q;
}

static q30t_qd from_f32(qimu_quat_f32 q)
{
    q30t_qd d = {q.w, q.x, q.y, q.z};
    return d;
}

static q30t_qd random_unit_d(q30t_rng *rng)
{
    return q30t_to_d(q30t_random_unit(rng));
}

/* Component-wise difference relative to 1 (quaternions of order 1). */
static double quat_diff(qimu_quat_q30 a, qimu_quat_f32 b)
{
    q30t_qd d = q30t_to_d(a);
    return fmax(fmax(fabs(d.w - b.w), fabs(d.x - b.x)), fmax(fabs(d.y - b.y), fabs(d.z - b.z)));
}

static double wrap_pi(double a)
{
    return atan2(sin(a), cos(a));
}

Test(quat_q30_vs_f32, algebra)
{
    q30t_rng rng = {0xD1310BA698DFB5ACu};
    double max_err = 0.0;
    long i;
    for (i = 0; i < AGREE_SAMPLES; ++i) {
        q30t_qd da = random_unit_d(&rng), db = random_unit_d(&rng);
        qimu_quat_q30 a = q30t_from_d(da), b = q30t_from_d(db);
        qimu_quat_f32 fa = to_f32(da), fb = to_f32(db);
        double s = q30t_uniform(&rng);
        max_err = fmax(max_err, quat_diff(qimu_quat_mul_q30(a, b), qimu_quat_mul_f32(fa, fb)));
        max_err = fmax(max_err, quat_diff(qimu_quat_add_q30(a, b), qimu_quat_add_f32(fa, fb)));
        max_err = fmax(max_err, quat_diff(qimu_quat_sub_q30(a, b), qimu_quat_sub_f32(fa, fb)));
        max_err = fmax(max_err, quat_diff(qimu_quat_scale_q30(a, q30t_round_sat(s * Q30_SCALE)),
                                          qimu_quat_scale_f32(fa, (float)s)));
        max_err = fmax(max_err, quat_diff(qimu_quat_conj_q30(a), qimu_quat_conj_f32(fa)));
        max_err = fmax(
            max_err, fabs(qimu_quat_dot_q30(a, b) / Q30_SCALE - (double)qimu_quat_dot_f32(fa, fb)));
        max_err =
            fmax(max_err, fabs(qimu_quat_norm_q30(a) / Q30_SCALE - (double)qimu_quat_norm_f32(fa)));
        max_err = fmax(max_err, fabs(qimu_quat_norm_sq_q30(a) / Q30_SCALE -
                                     (double)qimu_quat_norm_sq_f32(fa)));
        /* a non-unit input, for normalize and renormalize */
        da.w *= 1.0 + 1e-3 * q30t_uniform(&rng);
        da.x *= 0.5;
        a = q30t_from_d(da);
        fa = to_f32(da);
        max_err = fmax(max_err, quat_diff(qimu_quat_normalize_q30(a), qimu_quat_normalize_f32(fa)));
        max_err =
            fmax(max_err, quat_diff(qimu_quat_renormalize_q30(a), qimu_quat_renormalize_f32(fa)));
    }
    cr_assert_leq(quat_diff(qimu_quat_identity_q30(), qimu_quat_identity_f32()), 0.0);
    cr_log_info("fixed vs float, algebra: max difference %.3e", max_err);
    cr_assert_leq(max_err, AGREE_REL_TOL);
}

Test(quat_q30_vs_f32, rotations_and_axis_angle)
{
    q30t_rng rng = {0x2FFD72DBD01ADFB7u};
    double max_vec = 0.0, max_ang = 0.0;
    long i;
    for (i = 0; i < AGREE_SAMPLES; ++i) {
        q30t_qd dq = random_unit_d(&rng);
        qimu_quat_q30 q = q30t_from_d(dq);
        qimu_quat_f32 fq = to_f32(dq);
        /* an accelerometer-sized vector in Q16.16 [m/s^2] */
        double v[3] = {160.0 * q30t_uniform(&rng), 160.0 * q30t_uniform(&rng),
                       160.0 * q30t_uniform(&rng)};
        qimu_vec3_i32 vq = {q30t_round_sat(v[0] * 65536.0), q30t_round_sat(v[1] * 65536.0),
                            q30t_round_sat(v[2] * 65536.0)};
        /* the float input is the Q16.16 value itself, so both see the same vector; the
         * fixed-point result is rounded to 1 LSB = 1.5e-5 m/s^2, counted relative to |v| */
        qimu_vec3_f32 vf = {(float)(vq.x / 65536.0), (float)(vq.y / 65536.0),
                            (float)(vq.z / 65536.0)};
        double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        const double lsb = 1.0 / 65536.0;
        qimu_vec3_i32 r = qimu_quat_rotate_q30(q, vq);
        qimu_vec3_f32 rf = qimu_quat_rotate_f32(fq, vf);
        qimu_vec3_i32 ri = qimu_quat_rotate_inv_q30(q, vq);
        qimu_vec3_f32 rif = qimu_quat_rotate_inv_f32(fq, vf);
        double angle = 3.9 * q30t_uniform(&rng);
        qimu_quat_q30 aq;
        qimu_quat_f32 af;
        max_vec = fmax(max_vec, (fmax(fabs(r.x * lsb - rf.x),
                                      fmax(fabs(r.y * lsb - rf.y), fabs(r.z * lsb - rf.z))) -
                                 lsb) /
                                    len);
        max_vec = fmax(max_vec, (fmax(fabs(ri.x * lsb - rif.x),
                                      fmax(fabs(ri.y * lsb - rif.y), fabs(ri.z * lsb - rif.z))) -
                                 lsb) /
                                    len);
        /* axis as the same vector, Q2.30-sized */
        {
            qimu_vec3_i32 axq = {q30t_round_sat(v[0] / 160.0 * Q30_SCALE),
                                 q30t_round_sat(v[1] / 160.0 * Q30_SCALE),
                                 q30t_round_sat(v[2] / 160.0 * Q30_SCALE)};
            qimu_vec3_f32 axf = {(float)(v[0] / 160.0), (float)(v[1] / 160.0),
                                 (float)(v[2] / 160.0)};
            aq = qimu_quat_from_axis_angle_q30(axq, q30t_round_sat(angle * Q29_SCALE));
            af = qimu_quat_from_axis_angle_f32(axf, (float)angle);
            max_ang = fmax(max_ang, q30t_angle_d(q30t_to_d(aq), from_f32(af)));
        }
    }
    cr_log_info("fixed vs float: rotate max relative difference %.3e (beyond 1 LSB), axis-angle "
                "%.3e rad",
                max_vec, max_ang);
    cr_assert_leq(max_vec, AGREE_REL_TOL);
    cr_assert_leq(max_ang, AGREE_ANGLE_TOL_RAD);
}

Test(quat_q30_vs_f32, gyro_integration)
{
    q30t_rng rng = {0xBA7C9045F12C7F99u};
    const double fs = 2000.0 * M_PI / 180.0;
    double max_ang = 0.0;
    long i;
    for (i = 0; i < AGREE_SAMPLES; ++i) {
        q30t_qd dq = random_unit_d(&rng);
        double w[3] = {fs * q30t_uniform(&rng), fs * q30t_uniform(&rng), fs * q30t_uniform(&rng)};
        double dt = 0.02 * (0.5 + 0.5 * q30t_uniform(&rng)); /* 0 .. 20 ms */
        qimu_vec3_i32 wq = {q30t_round_sat(w[0] * Q25_SCALE), q30t_round_sat(w[1] * Q25_SCALE),
                            q30t_round_sat(w[2] * Q25_SCALE)};
        qimu_vec3_f32 wf = {(float)w[0], (float)w[1], (float)w[2]};
        qimu_quat_q30 r =
            qimu_quat_integrate_gyro_q30(q30t_from_d(dq), wq, (uint32_t)llround(dt * Q32_SCALE));
        qimu_quat_f32 rf = qimu_quat_integrate_gyro_f32(to_f32(dq), wf, (float)dt);
        max_ang = fmax(max_ang, q30t_angle_d(q30t_to_d(r), from_f32(rf)));
    }
    cr_log_info("fixed vs float, gyro integration: max angle %.3e rad", max_ang);
    cr_assert_leq(max_ang, AGREE_ANGLE_TOL_RAD);
}

Test(quat_q30_vs_f32, euler_and_interpolation)
{
    q30t_rng rng = {0x24A19947B3916CF7u};
    double max_euler = 0.0, max_interp = 0.0;
    long i;
    for (i = 0; i < AGREE_SAMPLES; ++i) {
        q30t_qd da = random_unit_d(&rng), db = random_unit_d(&rng);
        qimu_quat_q30 a = q30t_from_d(da), b = q30t_from_d(db);
        qimu_quat_f32 fa = to_f32(da), fb = to_f32(db);
        double t = 0.5 + 0.5 * q30t_uniform(&rng);
        int32_t tq = q30t_round_sat(t * Q30_SCALE);
        int32_t y, p, r;
        float yf, pf, rf;
        qimu_quat_to_euler_zyx_q30(a, &y, &p, &r);
        qimu_quat_to_euler_zyx_f32(fa, &yf, &pf, &rf);
        /* yaw and roll are defined only to (rounding) / cos(pitch) near the lock, so their
         * differences are weighted by cos(pitch) */
        max_euler = fmax(max_euler, fabs(wrap_pi(y / Q29_SCALE - yf)) * cos(pf));
        max_euler = fmax(max_euler, fabs(p / Q29_SCALE - pf));
        max_euler = fmax(max_euler, fabs(wrap_pi(r / Q29_SCALE - rf)) * cos(pf));
        max_interp =
            fmax(max_interp, q30t_angle_d(q30t_to_d(qimu_quat_slerp_q30(a, b, tq)),
                                          from_f32(qimu_quat_slerp_f32(fa, fb, (float)t))));
        max_interp =
            fmax(max_interp, q30t_angle_d(q30t_to_d(qimu_quat_nlerp_q30(a, b, tq)),
                                          from_f32(qimu_quat_nlerp_f32(fa, fb, (float)t))));
    }
    cr_log_info("fixed vs float: Euler max difference %.3e rad (yaw, roll times cos(pitch)), "
                "slerp/nlerp %.3e rad",
                max_euler, max_interp);
    cr_assert_leq(max_euler, AGREE_ANGLE_TOL_RAD);
    cr_assert_leq(max_interp, AGREE_ANGLE_TOL_RAD);
}

/* The zero quaternion: both cores give the identity's angles (0, 0, 0). */
Test(quat_q30_vs_f32, euler_of_the_zero_quaternion_agrees)
{
    qimu_quat_q30 zq = {0, 0, 0, 0};
    qimu_quat_f32 zf = {0.0f, 0.0f, 0.0f, 0.0f};
    int32_t yq, pq, rq;
    float yf, pf, rf;
    qimu_quat_to_euler_zyx_q30(zq, &yq, &pq, &rq);
    qimu_quat_to_euler_zyx_f32(zf, &yf, &pf, &rf);
    cr_assert(yq == 0 && pq == 0 && rq == 0, "fixed point: (%d, %d, %d)", yq, pq, rq);
    cr_assert(fabs(yf - yq / Q29_SCALE) <= 0.0 && fabs(pf - pq / Q29_SCALE) <= 0.0 &&
                  fabs(rf - rq / Q29_SCALE) <= 0.0,
              "float (%g, %g, %g) vs fixed point (%g, %g, %g)", yf, pf, rf, yq / Q29_SCALE,
              pq / Q29_SCALE, rq / Q29_SCALE);
}
