/* SPDX-License-Identifier: MIT */
/*
 * Behaviour tests of the fixed-point complementary filter, mirroring the key cf_f32 tests on
 * the same synthetic, noise-free readings (double-precision truth, quat_ref_f64.h) converted to
 * the documented Q formats; plus lock-step agreement with the float filter.
 */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30_float.h"
#include "quat_ref_f64.h"

#define CQ_RATE_HZ CFT_RATE_HZ
#define CQ_DT      CFT_DT
#define CQ_G       CFT_G
#define CQ_DEG     (M_PI / 180.0)

/* Orientation error after an exact initialization [deg] (Q2.30 and input rounding). */
#define CQ_INIT_TOL_DEG 0.01
/* Tracking error on noise-free rotation at up to 90 deg/s [deg] (as for cf_f32). */
#define CQ_TRACK_TOL_DEG 0.05
/* Bias error after a 15 s rest [rad/s] (as for cf_f32). */
#define CQ_BIAS_TOL_RAD_S (0.01 * CQ_DEG)
/* Sustained 0.3 g for 4 s: tilt held below this [deg] (cf_f32: 3.5). */
#define CQ_SUSTAINED_TILT_TOL_DEG 3.5
/* Back within this after the disturbance or a forced recovery [deg]. */
#define CQ_RECOVER_TOL_DEG 0.5
/* | |q| - 1 | of the state [1]: a few LSB of Q2.30. */
#define CQ_NORM_TOL 1e-8
/* | |q| - 1 | after every update on the fast path (steps below 2^-4 rad) [1]: 4 LSB of Q2.30,
 * docs/fixed-point.md, "Normalization". */
#define CQ_FAST_NORM_TOL (4.0 / 1073741824.0)
/* Per-sample dt at 3/4 of the configured rate vs a filter configured at that rate, after 20 s
 * of rotation [deg]: the rescaled gains differ only in their 15-bit rounding. */
#define CQ_DT_SCALE_TOL_DEG 0.01
/* Fixed vs float filter in lock step on the same inputs: orientation [deg], and the bias
 * estimates as the sum of the three axes' differences [rad/s]. */
#define CQ_AGREE_TOL_DEG        0.01
#define CQ_AGREE_BIAS_TOL_RAD_S 1e-5

typedef cft_truth cq_truth;

typedef struct {
    qimu_vec3_f32 g, a, m;    /* float readings */
    qimu_vec3_i32 gq, aq, mq; /* Q7.25 rad/s, Q16.16 m/s^2, Q16.16 uT */
} cq_reading;

static cq_reading cq_sense(const cq_truth *t)
{
    cq_reading r;
    cft_sense(t, &r.g, &r.a, &r.m);
    r.gq = qimu_vec3_i32_from_f32(r.g, QIMU_RATE_FRAC);
    r.aq = qimu_vec3_i32_from_f32(r.a, QIMU_ACCEL_FRAC);
    r.mq = qimu_vec3_i32_from_f32(r.m, QIMU_MAG_FRAC_Q30);
    return r;
}

static void cq_step(qimu_cf_q30 *cf, cq_truth *t, int use_mag)
{
    cq_reading r = cq_sense(t);
    qimu_cf_update_q30(cf, &r.gq, &r.aq, use_mag ? &r.mq : NULL);
    cft_advance(t);
}

static qref_quat cq_quat(const qimu_cf_q30 *cf)
{
    return qref_from_f32(qimu_quat_q30_to_f32(qimu_cf_quat_q30(cf)));
}

static double cq_err_deg(const qimu_cf_q30 *cf, qref_quat truth)
{
    return qref_angle_between(cq_quat(cf), truth) / CQ_DEG;
}

static double cq_incl_deg(const qimu_cf_q30 *cf, qref_quat truth)
{
    qimu_vec3_f32 g = qimu_vec3_i32_to_f32(qimu_cf_gravity_q30(cf), QIMU_ACCEL_FRAC);
    qref_vec up = {0.0, 0.0, 1.0};
    qref_vec u = qref_rotate(qref_conj(truth), up);
    qref_vec gv = {g.x, g.y, g.z};
    qref_vec c = {gv.y * u.z - gv.z * u.y, gv.z * u.x - gv.x * u.z, gv.x * u.y - gv.y * u.x};
    return atan2(qref_vnorm(c), gv.x * u.x + gv.y * u.y + gv.z * u.z) / CQ_DEG;
}

static double cq_norm_err(const qimu_cf_q30 *cf)
{
    qref_quat q = {cf->q.w / 1073741824.0, cf->q.x / 1073741824.0, cf->q.y / 1073741824.0,
                   cf->q.z / 1073741824.0};
    return fabs(qref_norm(q) - 1.0);
}

static void cq_make(qimu_cf_q30 *cf, qimu_cf_config_f32 *cfg)
{
    qimu_cf_config_f32 local;
    qimu_cf_config_q30 cq;
    if (cfg == NULL) {
        cfg = &local;
        qimu_cf_config_default_f32(cfg);
    }
    cfg->sample_rate_hz = (float)CQ_RATE_HZ;
    cr_assert_eq(qimu_cf_config_to_q30(cfg, &cq), QIMU_CF_OK);
    cr_assert_eq(qimu_cf_init_q30(cf, &cq), QIMU_CF_OK);
}

Test(cf_q30, bad_config_is_rejected_and_leaves_output)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 out;
    memset(&out, 0x5A, sizeof out);
    unsigned char before[sizeof out];
    memcpy(before, &out, sizeof out);
    float *fields[] = {&cfg.sample_rate_hz, &cfg.tau_accel_s, &cfg.startup_s, &cfg.max_gap_s,
                       &cfg.bias_limit_rad_s};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        qimu_cf_config_default_f32(&cfg);
        *fields[i] = -1.0f;
        cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_BAD_CONFIG, "field %zu", i);
        *fields[i] = NAN;
        cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_BAD_CONFIG, "field %zu", i);
    }
    /* Limits of the fixed-point formats. */
    qimu_cf_config_default_f32(&cfg);
    cfg.max_gap_s = 1.5f;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_BAD_CONFIG);
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_reject_max_s = 300.0f;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_BAD_CONFIG);
    qimu_cf_config_default_f32(&cfg);
    cfg.bias_limit_rad_s = 3.0f;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_BAD_CONFIG);
    cr_assert(memcmp(before, &out, sizeof out) == 0);
    /* A converted config with a zero time step is refused by init. */
    qimu_cf_config_default_f32(&cfg);
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &out), QIMU_CF_OK);
    out.dt = 0u;
    qimu_cf_q30 cf;
    cr_assert_eq(qimu_cf_init_q30(&cf, &out), QIMU_CF_BAD_CONFIG);
}

Test(cf_q30, init_from_first_sample_6d_tilt_and_9d_heading)
{
    qref_rng rng = {7};
    for (int i = 0; i < 50; i++) {
        double yaw = qref_uniform(&rng, -M_PI, M_PI), pitch = qref_uniform(&rng, -1.4, 1.4);
        double roll = qref_uniform(&rng, -M_PI, M_PI);
        cq_truth t = cft_at(yaw, pitch, roll);
        qimu_cf_q30 cf;
        cq_make(&cf, NULL);
        cr_assert(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_INITIALIZING);
        cq_reading r = cq_sense(&t);
        qimu_cf_update_q30(&cf, &r.gq, &r.aq, NULL);
        cr_assert_lt(cq_incl_deg(&cf, t.q), CQ_INIT_TOL_DEG, "case %d", i);
        cq_make(&cf, NULL);
        qimu_cf_update_q30(&cf, &r.gq, &r.aq, &r.mq);
        cr_assert_lt(cq_err_deg(&cf, t.q), CQ_INIT_TOL_DEG, "case %d: %g deg", i,
                     cq_err_deg(&cf, t.q));
    }
}

Test(cf_q30, init_upside_down_accel_is_handled)
{
    cq_truth t = cft_at(0.3, 0.0, M_PI);
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    for (int i = 0; i < 10; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_lt(cq_err_deg(&cf, t.q), CQ_INIT_TOL_DEG, "%g deg", cq_err_deg(&cf, t.q));
}

Test(cf_q30, startup_converges_within_a_second)
{
    cq_truth t = cft_at(1.0, 0.2, -0.3);
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    cq_reading r = cq_sense(&t);
    qimu_vec3_i32 shock = r.aq;
    shock.x += (int32_t)(9.8 * 65536.0);
    qimu_cf_update_q30(&cf, &r.gq, &shock, &r.mq);
    cr_assert_gt(cq_err_deg(&cf, t.q), 20.0);
    for (int i = 0; i < (int)(1.1 * CQ_RATE_HZ); i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_lt(cq_err_deg(&cf, t.q), 1.0, "%g deg after 1.1 s", cq_err_deg(&cf, t.q));
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
}

Test(cf_q30, tracks_rotation_in_all_axes)
{
    cq_truth t = cft_at(0.2, 0.1, 0.0);
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    double worst = 0.0;
    for (int i = 0; i < 3000; i++) {
        double s = i * CQ_DT;
        t.w.x = 1.5 * sin(0.7 * s);
        t.w.y = 1.2 * cos(0.5 * s);
        t.w.z = 0.8 * sin(0.3 * s + 1.0);
        cq_step(&cf, &t, 1);
        double e = cq_err_deg(&cf, t.q);
        worst = e > worst ? e : worst;
    }
    cr_assert_lt(worst, CQ_TRACK_TOL_DEG, "worst %g deg", worst);
    cr_assert_lt(cq_norm_err(&cf), CQ_NORM_TOL, "%g", cq_norm_err(&cf));
}

Test(cf_q30, rest_detected_and_bias_estimated)
{
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    cq_truth t = cft_at(0.5, 0.3, -0.2);
    const double bias[3] = {0.02, -0.015, 0.01};
    for (int i = 0; i < 1500; i++) {
        cq_reading r = cq_sense(&t);
        r.gq.x += (int32_t)(bias[0] * 33554432.0);
        r.gq.y += (int32_t)(bias[1] * 33554432.0);
        r.gq.z += (int32_t)(bias[2] * 33554432.0);
        qimu_cf_update_q30(&cf, &r.gq, &r.aq, &r.mq);
        if (i == 100) {
            cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_AT_REST, 0, "rest after 1 s");
        }
    }
    uint16_t f = qimu_cf_flags_q30(&cf);
    cr_assert(f & QIMU_CF_FLAG_AT_REST);
    cr_assert(f & QIMU_CF_FLAG_BIAS_VALID);
    qimu_vec3_f32 b = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&cf), QIMU_RATE_FRAC);
    cr_assert_lt(fabs(b.x - bias[0]), CQ_BIAS_TOL_RAD_S, "bx %g", (double)b.x);
    cr_assert_lt(fabs(b.y - bias[1]), CQ_BIAS_TOL_RAD_S, "by %g", (double)b.y);
    cr_assert_lt(fabs(b.z - bias[2]), CQ_BIAS_TOL_RAD_S, "bz %g", (double)b.z);
    t.w.x = 0.5;
    cq_step(&cf, &t, 1);
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_AT_REST, 0);
}

Test(cf_q30, bias_in_motion_reduces_drift)
{
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    cq_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 60000; i++) {
        t.w.z = 0.3 * sin(i * CQ_DT * 0.2);
        cq_reading r = cq_sense(&t);
        r.gq.x += (int32_t)(0.01 * 33554432.0);
        qimu_cf_update_q30(&cf, &r.gq, &r.aq, NULL);
        cft_advance(&t);
    }
    qimu_vec3_f32 b = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&cf), QIMU_RATE_FRAC);
    cr_assert_lt(fabs(b.x - 0.01), 0.002, "bx %g", (double)b.x);
}

Test(cf_q30, sustained_acceleration_rejected_and_never_locks_out)
{
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    cq_truth t = cft_at(0.4, 0.0, 0.0);
    for (int i = 0; i < 300; i++) {
        cq_step(&cf, &t, 1);
    }
    t.lin.y = 0.3 * CQ_G;
    int rejected = 0;
    for (int i = 0; i < 400; i++) {
        cq_step(&cf, &t, 1);
        rejected |= (qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    }
    cr_assert(rejected);
    cr_assert_lt(cq_incl_deg(&cf, t.q), CQ_SUSTAINED_TILT_TOL_DEG, "%g deg", cq_incl_deg(&cf, t.q));
    t.lin.y = 0.0;
    for (int i = 0; i < 1000; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED, 0);
    cr_assert_lt(cq_incl_deg(&cf, t.q), CQ_RECOVER_TOL_DEG);
    /* A genuine 30 deg tilt error is corrected after accel_recovery_s. */
    qimu_quat_q30 wrong =
        qimu_quat_q30_from_f32(qref_to_f32(qref_mul(qref_axis_angle(1, 0, 0, 30 * CQ_DEG), t.q)));
    qimu_cf_set_quat_q30(&cf, &wrong);
    for (int i = 0; i < 300; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED);
    for (int i = 0; i < 3000; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_lt(cq_incl_deg(&cf, t.q), CQ_RECOVER_TOL_DEG, "%g deg", cq_incl_deg(&cf, t.q));
}

Test(cf_q30, magnetic_disturbance_rejected_then_relearned)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_reject_max_s = 10.0f;
    qimu_cf_q30 cf;
    cq_make(&cf, &cfg);
    cq_truth t = cft_at(1.0, 0.1, 0.0);
    for (int i = 0; i < 300; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_lt(cq_err_deg(&cf, t.q), 0.01, "before: %g deg", cq_err_deg(&cf, t.q));
    t.mdist.x = 30.0;
    for (int i = 0; i < 500; i++) {
        t.w.z = 0.2 * cos(i * CQ_DT);
        cq_step(&cf, &t, 1);
        cr_assert(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_MAG_REJECTED, "sample %d", i);
    }
    t.w.z = 0.0;
    cr_assert_lt(cq_err_deg(&cf, t.q), 0.2, "%g deg", cq_err_deg(&cf, t.q));
    int relearned = 0;
    for (int i = 0; i < 600; i++) {
        cq_step(&cf, &t, 1);
        relearned |= (qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_MAG_RELEARNED) != 0;
    }
    cr_assert(relearned);
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_MAG_REJECTED, 0);
}

Test(cf_q30, magnetometer_cannot_tilt)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_tol = 1.9f; /* accept (almost) anything */
    qimu_cf_q30 cf;
    cq_make(&cf, &cfg);
    cq_truth t = cft_at(0.0, 0.3, 0.2);
    for (int i = 0; i < 300; i++) {
        cq_step(&cf, &t, 1);
    }
    t.mdist.x = 25.0;
    t.mdist.z = 30.0;
    for (int i = 0; i < 3000; i++) {
        cq_step(&cf, &t, 1);
        cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_MAG_REJECTED, 0);
    }
    cr_assert_lt(cq_incl_deg(&cf, t.q), 0.01, "%g deg", cq_incl_deg(&cf, t.q));
    cr_assert_gt(cq_err_deg(&cf, t.q), 10.0, "the heading did follow the field");
}

Test(cf_q30, overrange_gap_and_bad_inputs_are_flagged_and_skipped)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.gyro_range_rad_s = 10.0f;
    qimu_cf_q30 cf;
    cq_make(&cf, &cfg);
    cq_truth t = cft_at(0.3, -0.2, 0.1);
    for (int i = 0; i < 300; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    cq_reading r = cq_sense(&t);
    qimu_vec3_i32 big = {(int32_t)(9.9 * 33554432.0), 0, 0};
    qimu_cf_update_q30(&cf, &big, &r.aq, &r.mq);
    uint16_t f = qimu_cf_flags_q30(&cf);
    cr_assert(f & QIMU_CF_FLAG_GYRO_OVERRANGE);
    cr_assert(f & QIMU_CF_FLAG_INITIALIZING, "fast gains after over-range");
    /* The real orientation moved by 9.9 rad/s over 10 ms; it is re-acquired fast. */
    t.q = qref_normalize(qref_mul(t.q, qref_axis_angle(1, 0, 0, 9.9 * CQ_DT)));
    for (int i = 0; i < 150; i++) {
        cq_step(&cf, &t, 1);
    }
    cr_assert_lt(cq_err_deg(&cf, t.q), 1.0, "%g deg", cq_err_deg(&cf, t.q));

    qimu_quat_q30 q0 = cf.q;
    qimu_vec3_i32 zero = {0, 0, 0};
    r = cq_sense(&t);
    qimu_cf_update_dt_q30(&cf, &r.gq, &r.aq, &r.mq, 0u);
    cr_assert(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_DT_INVALID);
    cr_assert(memcmp(&q0, &cf.q, sizeof q0) == 0);
    qimu_cf_update_q30(&cf, &r.gq, &zero, &zero);
    f = qimu_cf_flags_q30(&cf);
    cr_assert(f & QIMU_CF_FLAG_BAD_ACCEL);
    cr_assert(f & QIMU_CF_FLAG_BAD_MAG);
    qimu_cf_counters k = qimu_cf_skipped_q30(&cf);
    cr_assert_eq(k.samples, 1);
    cr_assert_eq(k.accel, 1);
    cr_assert_eq(k.mag, 1);
    qimu_cf_update_dt_q30(&cf, &r.gq, &r.aq, &r.mq, UINT32_MAX);
    f = qimu_cf_flags_q30(&cf);
    cr_assert(f & QIMU_CF_FLAG_GAP);
    cr_assert(f & QIMU_CF_FLAG_INITIALIZING);
    cr_assert_eq(qimu_cf_skipped_q30(&cf).samples, 2);
    qimu_cf_update_dt_q30(&cf, &r.gq, &r.aq, &r.mq, qimu_fix_dt_from_f32((float)CQ_DT));
    cr_assert_eq(qimu_cf_flags_q30(&cf) & QIMU_CF_FLAG_GAP, 0);
    cr_assert_lt(cq_err_deg(&cf, t.q), 1.0);
}

Test(cf_q30, fast_path_norm_stays_within_a_few_lsb)
{
    /* Random rates up to 5 rad/s per axis at 100 Hz: every step takes the fast exponential
     * map and the first-order normalization. */
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    cq_truth t = cft_at(0.3, -0.2, 0.1);
    qref_rng rng = {29};
    double worst = 0.0;
    for (int i = 0; i < 100000; i++) {
        if (i % 50 == 0) {
            t.w.x = qref_uniform(&rng, -5.0, 5.0);
            t.w.y = qref_uniform(&rng, -5.0, 5.0);
            t.w.z = qref_uniform(&rng, -5.0, 5.0);
        }
        cq_step(&cf, &t, i % 2);
        double e = cq_norm_err(&cf);
        worst = e > worst ? e : worst;
    }
    cr_assert_lt(worst, CQ_FAST_NORM_TOL, "worst | |q| - 1 | = %g", worst);
}

Test(cf_q30, per_sample_dt_rescales_the_gains)
{
    /* A filter at 100 Hz fed 75 Hz samples with their dt behaves as one configured at 75 Hz. */
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = 75.0f;
    qimu_cf_config_q30 cq;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &cq), QIMU_CF_OK);
    qimu_cf_q30 a, b;
    cr_assert_eq(qimu_cf_init_q30(&a, &cq), QIMU_CF_OK);
    cq_make(&b, NULL);
    cq_truth t = cft_at(0.1, 0.2, 0.3);
    const double dts = 1.0 / 75.0;
    uint32_t dt = qimu_fix_dt_from_f32((float)dts);
    for (int i = 0; i < 1500; i++) {
        double s = i * dts;
        t.w.x = 0.8 * sin(0.9 * s);
        t.w.y = 0.6 * cos(0.4 * s);
        t.w.z = 0.5;
        cq_reading r = cq_sense(&t);
        qimu_cf_update_q30(&a, &r.gq, &r.aq, &r.mq);
        qimu_cf_update_dt_q30(&b, &r.gq, &r.aq, &r.mq, dt);
        qref_vec rv = {t.w.x * dts, t.w.y * dts, t.w.z * dts};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(rv)));
    }
    double d = qref_angle_between(cq_quat(&a), cq_quat(&b)) / CQ_DEG;
    cr_assert_lt(d, CQ_DT_SCALE_TOL_DEG, "%g deg apart", d);
    cr_assert_eq(qimu_cf_flags_q30(&a), qimu_cf_flags_q30(&b));
}

Test(cf_q30, per_sample_dt_matches_fixed_rate)
{
    qimu_cf_q30 a, b;
    cq_make(&a, NULL);
    cq_make(&b, NULL);
    cq_truth t = cft_at(0.1, 0.2, 0.3);
    for (int i = 0; i < 500; i++) {
        t.w.y = 0.7;
        cq_reading r = cq_sense(&t);
        qimu_cf_update_q30(&a, &r.gq, &r.aq, &r.mq);
        qimu_cf_update_dt_q30(&b, &r.gq, &r.aq, &r.mq, qimu_fix_dt_from_f32((float)CQ_DT));
        cft_advance(&t);
    }
    qimu_quat_q30 qa = qimu_cf_quat_q30(&a), qb = qimu_cf_quat_q30(&b);
    cr_assert(memcmp(&qa, &qb, sizeof qa) == 0);
}

Test(cf_q30, norm_stays_bounded_on_random_extreme_inputs)
{
    qimu_cf_q30 cf;
    cq_make(&cf, NULL);
    qref_rng rng = {11};
    for (int i = 0; i < 20000; i++) {
        int32_t v[9];
        for (int j = 0; j < 9; j++) {
            double u = qref_uniform(&rng, -1.0, 1.0);
            v[j] = (i % 3 == 0) ? (u > 0 ? INT32_MAX : INT32_MIN)
                                : (int32_t)(u * 2147483647.0 * (i % 2 ? 1e-3 : 1.0));
        }
        qimu_vec3_i32 g = {v[0], v[1], v[2]}, a = {v[3], v[4], v[5]}, m = {v[6], v[7], v[8]};
        uint32_t dt = (uint32_t)(qref_uniform(&rng, 0.0, 0.6) * 4294967296.0);
        qimu_cf_update_dt_q30(&cf, &g, &a, i % 2 ? &m : NULL, dt);
        cr_assert_lt(cq_norm_err(&cf), CQ_NORM_TOL, "step %d: %g", i, cq_norm_err(&cf));
    }
}

/* Fixed and float filter in lock step over rotation, a rest, a sustained acceleration and a
 * magnetic disturbance; the magnetometer on every mag_every-th sample (NULL between). */
static void cq_lock_step(qimu_cf_config_f32 *cfg, int mag_every, int per_sample_dt)
{
    cfg->sample_rate_hz = (float)CQ_RATE_HZ;
    qimu_cf_f32 ff;
    cr_assert_eq(qimu_cf_init_f32(&ff, cfg), QIMU_CF_OK);
    qimu_cf_q30 cf;
    cq_make(&cf, cfg);
    cq_truth t = cft_at(0.7, -0.3, 0.4);
    double worst = 0.0, sum2 = 0.0, worst_bias = 0.0;
    int n = 6000, flag_diffs = 0;
    for (int i = 0; i < n; i++) {
        double s = i * CQ_DT;
        int moving = (i / 1000) % 2 == 0;
        t.w.x = moving ? 1.1 * sin(0.9 * s) : 0.0;
        t.w.y = moving ? 0.8 * cos(0.4 * s) : 0.0;
        t.w.z = moving ? 0.6 * sin(0.2 * s + 1.0) : 0.0;
        t.lin.x = (i >= 3000 && i < 3400) ? 2.5 : 0.0;
        t.mdist.y = (i >= 4000 && i < 4600) ? 15.0 : 0.0;
        cq_reading r = cq_sense(&t);
        r.g.x += 0.01f; /* a gyro bias, the same in both */
        r.gq.x += (int32_t)(0.01 * 33554432.0);
        int has_mag = i % mag_every == 0;
        const qimu_vec3_f32 *mf = has_mag ? &r.m : NULL;
        const qimu_vec3_i32 *mq = has_mag ? &r.mq : NULL;
        if (per_sample_dt) {
            /* dt alternating 0.9 and 1.1 times the configured step */
            float dt = (float)(CQ_DT * (i % 2 ? 1.1 : 0.9));
            qimu_cf_update_dt_f32(&ff, &r.g, &r.a, mf, dt);
            qimu_cf_update_dt_q30(&cf, &r.gq, &r.aq, mq, qimu_fix_dt_from_f32(dt));
        } else {
            qimu_cf_update_f32(&ff, &r.g, &r.a, mf);
            qimu_cf_update_q30(&cf, &r.gq, &r.aq, mq);
        }
        double e = qref_angle_between(qref_from_f32(qimu_cf_quat_f32(&ff)), cq_quat(&cf)) / CQ_DEG;
        worst = e > worst ? e : worst;
        sum2 += e * e;
        flag_diffs += qimu_cf_flags_q30(&cf) != qimu_cf_flags_f32(&ff);
        qimu_vec3_f32 bf = qimu_cf_bias_f32(&ff);
        qimu_vec3_f32 bq = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&cf), QIMU_RATE_FRAC);
        double db =
            fabs((double)(bf.x - bq.x)) + fabs((double)(bf.y - bq.y)) + fabs((double)(bf.z - bq.z));
        worst_bias = db > worst_bias ? db : worst_bias;
        cft_advance(&t);
    }
    cr_assert_lt(worst, CQ_AGREE_TOL_DEG, "worst %g deg, rms %g deg", worst, sqrt(sum2 / n));
    cr_assert_eq(flag_diffs, 0, "flags differ on %d samples", flag_diffs);
    cr_assert_lt(worst_bias, CQ_AGREE_BIAS_TOL_RAD_S, "bias apart by %g rad/s", worst_bias);
}

Test(cf_q30, agrees_with_float_filter_in_lock_step)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cq_lock_step(&cfg, 1, 0);
}

/* A magnetometer at a fifth of the gyro rate with mag_rate_hz: the heading gains and the
 * rejection timer per magnetometer interval; a rejection limit shorter than the disturbance,
 * so the reference is re-learned on the way; fixed rate and per-sample dt. */
Test(cf_q30, agrees_with_float_filter_with_a_slow_magnetometer)
{
    for (int per_sample_dt = 0; per_sample_dt < 2; per_sample_dt++) {
        qimu_cf_config_f32 cfg;
        qimu_cf_config_default_f32(&cfg);
        cfg.mag_rate_hz = (float)(CQ_RATE_HZ / 5.0);
        cfg.mag_reject_max_s = 2.5f;
        cq_lock_step(&cfg, 5, per_sample_dt);
    }
}

/* mag_rate_hz: what the float filter rejects, and a used rate of 1 Hz or less (the interval
 * is kept in Q0.16 s); a rate at or above the gyro's is per sample, as in cf_f32. */
Test(cf_q30, mag_rate_config_is_checked)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 cq;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = (float)CQ_RATE_HZ;
    cfg.startup_s = 20.0f;
    cfg.tau_mag_s = 50.0f;
    const float bad[] = {-1.0f, NAN, 1.0f, 0.5f};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        cfg.mag_rate_hz = bad[i];
        cr_assert_eq(qimu_cf_config_to_q30(&cfg, &cq), QIMU_CF_BAD_CONFIG, "mag_rate_hz %g",
                     (double)bad[i]);
    }
    cfg.mag_rate_hz = 1.5f;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &cq), QIMU_CF_OK);
    cr_assert_gt(cq.mag_dt, 0u);
    cfg.mag_rate_hz = (float)CQ_RATE_HZ;
    cr_assert_eq(qimu_cf_config_to_q30(&cfg, &cq), QIMU_CF_OK);
    cr_assert_eq(cq.mag_dt, 0u);
}

Test(cf_q30, outputs_frames_heading_bias)
{
    cq_truth t = cft_at(0.8, 0.2, -0.1);
    cq_reading r = cq_sense(&t);
    qimu_cf_config_f32 cfg;
    qimu_cf_q30 enu, ned;
    qimu_cf_config_default_f32(&cfg);
    cq_make(&enu, &cfg);
    cfg.earth_frame = QIMU_EARTH_NED;
    cq_make(&ned, &cfg);
    qimu_cf_update_q30(&enu, &r.gq, &r.aq, &r.mq);
    qimu_cf_update_q30(&ned, &r.gq, &r.aq, &r.mq);
    /* NED = half turn about (1,1,0)/sqrt2 of ENU. */
    qref_quat q_ne = {0.0, M_SQRT1_2, M_SQRT1_2, 0.0};
    double e = qref_angle_between(qref_mul(q_ne, cq_quat(&enu)), cq_quat(&ned)) / CQ_DEG;
    cr_assert_lt(e, CQ_INIT_TOL_DEG, "%g deg", e);
    /* Heading: ENU body x heading; set it to 1 rad and read it back. */
    qimu_cf_set_heading_q30(&enu, (int32_t)(1.0 * 268435456.0));
    double h = qimu_cf_heading_q30(&enu) / 268435456.0;
    cr_assert_lt(fabs(h - 1.0), 1e-6, "heading %g", h);
    qimu_cf_set_heading_q30(&enu, (int32_t)(6.0 * 268435456.0));
    h = qimu_cf_heading_q30(&enu) / 268435456.0;
    cr_assert_lt(fabs(h - 6.0), 1e-6, "heading %g", h);
    /* Gravity and linear acceleration: at rest the reading is gravity. */
    qimu_vec3_i32 lin = qimu_cf_linear_accel_q30(&ned, &r.aq);
    cr_assert_lt(fabs(lin.x / 65536.0) + fabs(lin.y / 65536.0) + fabs(lin.z / 65536.0), 0.01);
    /* Bias set/get and limit. */
    qimu_vec3_i32 b = {(int32_t)(0.01 * 33554432.0), (int32_t)(-1.0 * 33554432.0), 0};
    qimu_cf_set_bias_q30(&enu, &b);
    qimu_vec3_f32 bf = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&enu), QIMU_RATE_FRAC);
    cr_assert_lt(fabs(bf.x - 0.01), 1e-7);
    cr_assert_lt(fabs(bf.y + cfg.bias_limit_rad_s), 1e-7, "limited: %g", (double)bf.y);
    cr_assert(qimu_cf_flags_q30(&enu) & QIMU_CF_FLAG_BIAS_VALID);
    /* Reset forgets the orientation, keeps the bias. */
    qimu_cf_reset_q30(&enu);
    cr_assert(qimu_cf_flags_q30(&enu) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert(qimu_cf_flags_q30(&enu) & QIMU_CF_FLAG_BIAS_VALID);
    /* Euler angles of the NED filter match the float conversion of its quaternion. */
    int32_t y, p, rl;
    qimu_cf_euler_q30(&ned, &y, &p, &rl);
    float yf, pf, rf;
    qimu_quat_to_euler_zyx_f32(qimu_quat_q30_to_f32(qimu_cf_quat_q30(&ned)), &yf, &pf, &rf);
    cr_assert_lt(fabs(y / 536870912.0 - yf) + fabs(p / 536870912.0 - pf) +
                     fabs(rl / 536870912.0 - rf),
                 1e-5);
}

/* A time step longer than rest_time_s on the samples that declare a rest: the fixed-point rest
 * timer is set, not stepped back by dt (which wrapped), so BIAS_VALID follows the float
 * filter's after rest_tau_s / 2 and not at once. */
Test(cf_q30, long_step_at_rest_declares_as_float)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.rest_time_s = 0.3f;
    cfg.max_gap_s = 0.9f;
    qimu_cf_f32 cf;
    qimu_cf_q30 cq;
    cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_OK);
    cq_make(&cq, &cfg);
    cq_truth t = cft_at(0.3, 0.2, -0.1);
    cq_reading r = cq_sense(&t);
    for (int i = 0; i < 150; i++) {
        float dt_s = (i == 2 || i == 3) ? 0.4f : 0.01f;
        qimu_cf_update_dt_f32(&cf, &r.g, &r.a, NULL, dt_s);
        qimu_cf_update_dt_q30(&cq, &r.gq, &r.aq, NULL, (uint32_t)(dt_s * 4294967296.0));
        cr_assert_eq(qimu_cf_flags_q30(&cq), qimu_cf_flags_f32(&cf), "sample %d: 0x%x vs 0x%x", i,
                     qimu_cf_flags_q30(&cq), qimu_cf_flags_f32(&cf));
    }
    cr_assert(qimu_cf_flags_q30(&cq) & QIMU_CF_FLAG_BIAS_VALID);
}
