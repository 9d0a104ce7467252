/* SPDX-License-Identifier: MIT */
/*
 * Behaviour tests of the float complementary filter on synthetic, noise-free sensor readings
 * generated in double precision from a known motion (quat_ref_f64.h): initialization, tracking,
 * rest and bias, each disturbance case, each flag, bad input, frames, alignment, outputs.
 * At the end, trace tests on the committed simulated traces (suite cf_f32_trace).
 */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "quat_ref_f64.h"

#define CF_RATE_HZ CFT_RATE_HZ
#define CF_DT      CFT_DT
#define CF_G       CFT_G

#define DEG (M_PI / 180.0)
/* Orientation error after an exact initialization, float rounding only [deg]. */
#define INIT_TOL_DEG 0.01
/* Tracking error on noise-free rotation at up to 90 deg/s [deg]. */
#define TRACK_TOL_DEG 0.05
/* Bias error after a 15 s rest [rad/s] (rest after 1.5 s, then the mean of the rest phase). */
#define BIAS_TOL_RAD_S (0.01 * DEG)
/* Tilt caused by a 0.3 g sustained horizontal acceleration for 4 s [deg]: the correction runs
 * until the low-passed innovation crosses the 10 deg threshold (measured 2.98 deg); without the
 * rejection the estimate follows the apparent vertical towards 16.7 deg. */
#define SUSTAINED_TILT_TOL_DEG            3.5
#define SUSTAINED_TILT_UNREJECTED_MIN_DEG 10.0
/* After a forced recovery the estimate is back within this [deg]. */
#define RECOVER_TOL_DEG 0.5
/* Norm bound of the state quaternion. */
#define NORM_TOL 1e-5

typedef cft_truth cf_truth;

/* One step: feed the sensors of the truth now, then advance the truth by its body rate. */
static void cf_step(qimu_cf_f32 *cf, cf_truth *t, int use_mag)
{
    qimu_vec3_f32 g, a, m;
    cft_sense(t, &g, &a, &m);
    qimu_cf_update_f32(cf, &g, &a, use_mag ? &m : NULL);
    cft_advance(t);
}

static double cf_err_deg(const qimu_cf_f32 *cf, qref_quat truth)
{
    return qref_angle_between(qref_from_f32(qimu_cf_quat_f32(cf)), truth) / DEG;
}

/* Inclination error: angle between the estimated and the true up in sensor axes [deg]. */
static double cf_incl_deg(const qimu_cf_f32 *cf, qref_quat truth)
{
    qimu_vec3_f32 g = qimu_cf_gravity_f32(cf);
    qref_vec up = {0.0, 0.0, 1.0};
    qref_vec u = qref_rotate(qref_conj(truth), up);
    qref_vec gv = {g.x, g.y, g.z};
    qref_vec c = {gv.y * u.z - gv.z * u.y, gv.z * u.x - gv.x * u.z, gv.x * u.y - gv.y * u.x};
    return atan2(qref_vnorm(c), gv.x * u.x + gv.y * u.y + gv.z * u.z) / DEG;
}

static double cf_norm_err(const qimu_cf_f32 *cf)
{
    return fabs(qref_norm(qref_from_f32(cf->q)) - 1.0);
}

static void cf_make(qimu_cf_f32 *cf, qimu_cf_config_f32 *cfg)
{
    qimu_cf_config_f32 local;
    if (cfg == NULL) {
        cfg = &local;
        qimu_cf_config_default_f32(cfg);
    }
    cfg->sample_rate_hz = (float)CF_RATE_HZ;
    cr_assert_eq(qimu_cf_init_f32(cf, cfg), QIMU_CF_OK);
}

Test(cf_f32, object_fits_budget)
{
    cr_assert_leq(sizeof(qimu_cf_f32), 160u, "sizeof = %zu", sizeof(qimu_cf_f32));
}

Test(cf_f32, bad_config_is_rejected_and_leaves_object)
{
    qimu_cf_f32 cf;
    qimu_cf_config_f32 cfg;
    memset(&cf, 0x5A, sizeof cf);
    unsigned char before[sizeof cf];
    memcpy(before, &cf, sizeof cf);
    float *fields[] = {&cfg.sample_rate_hz, &cfg.tau_accel_s, &cfg.tau_mag_s,       &cfg.startup_s,
                       &cfg.rest_tau_s,     &cfg.max_gap_s,   &cfg.bias_limit_rad_s};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        qimu_cf_config_default_f32(&cfg);
        *fields[i] = -1.0f;
        cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_BAD_CONFIG, "field %zu", i);
        *fields[i] = NAN;
        cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_BAD_CONFIG, "field %zu", i);
    }
    qimu_cf_config_default_f32(&cfg);
    cfg.alignment.w = 2.0f;
    cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_BAD_CONFIG);
    qimu_cf_config_default_f32(&cfg);
    cfg.earth_frame = (qimu_earth_frame)7;
    cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_BAD_CONFIG);
    cr_assert(memcmp(before, &cf, sizeof cf) == 0);
}

Test(cf_f32, init_from_first_sample_6d_tilt_and_9d_heading)
{
    qref_rng rng = {7};
    for (int i = 0; i < 50; i++) {
        double yaw = qref_uniform(&rng, -M_PI, M_PI), pitch = qref_uniform(&rng, -1.4, 1.4);
        double roll = qref_uniform(&rng, -M_PI, M_PI);
        cf_truth t = cft_at(yaw, pitch, roll);
        qimu_cf_f32 cf;
        cf_make(&cf, NULL);
        cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        qimu_cf_update_f32(&cf, &g, &a, NULL);
        cr_assert_lt(cf_incl_deg(&cf, t.q), INIT_TOL_DEG, "case %d", i);
        cf_make(&cf, NULL);
        qimu_cf_update_f32(&cf, &g, &a, &m);
        cr_assert_lt(cf_err_deg(&cf, t.q), INIT_TOL_DEG, "case %d: %g deg", i,
                     cf_err_deg(&cf, t.q));
        cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
    }
}

Test(cf_f32, init_upside_down_accel_is_handled)
{
    cf_truth t = cft_at(0.3, 0.0, M_PI);
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    for (int i = 0; i < 10; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_lt(cf_err_deg(&cf, t.q), INIT_TOL_DEG);
}

Test(cf_f32, startup_converges_within_a_second)
{
    /* The first sample is a shock (45 deg off); afterwards the sensor reads the truth. */
    cf_truth t = cft_at(1.0, 0.2, -0.3);
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    qimu_vec3_f32 shock = {a.x + 9.8f, a.y, a.z};
    qimu_cf_update_f32(&cf, &g, &shock, &m);
    cr_assert_gt(cf_err_deg(&cf, t.q), 20.0);
    for (int i = 0; i < (int)(1.1 * CF_RATE_HZ); i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_lt(cf_err_deg(&cf, t.q), 1.0, "%g deg after 1.1 s", cf_err_deg(&cf, t.q));
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
}

Test(cf_f32, tracks_rotation_in_all_axes)
{
    cf_truth t = cft_at(0.2, 0.1, 0.0);
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    double worst = 0.0;
    for (int i = 0; i < 3000; i++) {
        double s = i * CF_DT;
        t.w.x = 1.5 * sin(0.7 * s);
        t.w.y = 1.2 * cos(0.5 * s);
        t.w.z = 0.8 * sin(0.3 * s + 1.0);
        cf_step(&cf, &t, 1);
        double e = cf_err_deg(&cf, t.q);
        worst = e > worst ? e : worst;
    }
    cr_assert_lt(worst, TRACK_TOL_DEG, "worst %g deg", worst);
    cr_assert_lt(cf_norm_err(&cf), NORM_TOL);
}

Test(cf_f32, rest_detected_and_bias_estimated)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.5, 0.3, -0.2);
    const qimu_vec3_f32 bias = {0.02f, -0.015f, 0.01f}; /* about 1 deg/s */
    for (int i = 0; i < 1500; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.x += bias.x;
        g.y += bias.y;
        g.z += bias.z;
        qimu_cf_update_f32(&cf, &g, &a, &m);
        if (i == 100) {
            cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_AT_REST, 0, "rest after 1 s");
        }
    }
    uint16_t f = qimu_cf_flags_f32(&cf);
    cr_assert(f & QIMU_CF_FLAG_AT_REST);
    cr_assert(f & QIMU_CF_FLAG_BIAS_VALID);
    qimu_vec3_f32 b = qimu_cf_bias_f32(&cf);
    cr_assert_lt(fabs(b.x - bias.x), BIAS_TOL_RAD_S, "bx %g", (double)b.x);
    cr_assert_lt(fabs(b.y - bias.y), BIAS_TOL_RAD_S);
    cr_assert_lt(fabs(b.z - bias.z), BIAS_TOL_RAD_S);
    /* Motion ends the rest. */
    t.w.x = 0.5;
    cf_step(&cf, &t, 1);
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_AT_REST, 0);
}

/* Error of the bias estimate [rad/s] (norm). */
static double cf_bias_err(const qimu_cf_f32 *cf, const qimu_vec3_f32 *bias)
{
    qimu_vec3_f32 b = qimu_cf_bias_f32(cf);
    qref_vec d = {(double)b.x - bias->x, (double)b.y - bias->y, (double)b.z - bias->z};
    return qref_vnorm(d);
}

/* A long rest makes the bias valid (then the estimate is moved by offset_x [rad/s] about x);
 * then four smooth turns (rate sin^2 up and down, as a hand stops), each followed by a 2.5 s
 * rest. err[k]: the bias error at the last sample of short rest k [rad/s]. */
static void cf_short_rests(double offset_x, double err[4])
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.2, 0.1, -0.3);
    const qimu_vec3_f32 bias = {0.02f, -0.015f, 0.01f};
    int rests = 0;
    for (int i = 0; i < 1500 + 4 * 550; i++) {
        double s = (i - 1500) % 550 * CF_DT; /* 3 s turn, then 2.5 s still */
        double w = i >= 1500 && s < 3.0 ? 0.5 * pow(sin(M_PI * s / 3.0), 2.0) : 0.0;
        int axis = (i - 1500) / 550 % 3;
        t.w.x = axis == 0 ? w : 0.0;
        t.w.y = axis == 1 ? w : 0.0;
        t.w.z = axis == 2 ? w : 0.0;
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.x += bias.x;
        g.y += bias.y;
        g.z += bias.z;
        qimu_cf_update_f32(&cf, &g, &a, NULL);
        cft_advance(&t);
        if (i == 1499) {
            cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BIAS_VALID);
            cr_assert_lt(cf_bias_err(&cf, &bias), BIAS_TOL_RAD_S);
            qimu_vec3_f32 b = qimu_cf_bias_f32(&cf);
            b.x += (float)offset_x;
            qimu_cf_set_bias_f32(&cf, &b);
        }
        if (i > 1500 && (i - 1500) % 550 == 549) { /* the last sample of a short rest */
            cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_AT_REST, "rest %d declared", rests);
            err[rests++] = cf_bias_err(&cf, &bias);
        }
    }
    cr_assert_eq(rests, 4);
}

Test(cf_f32, short_rest_refines_a_valid_bias)
{
    /* Rest is declared near the end of each short rest, while the detector's low-pass still
     * carries the end of the turn: restarting the mean there would replace a good estimate by
     * half a second of that low-pass (0.068 deg/s after each rest). Continuing the mean keeps
     * the error after each short rest at 0.013-0.025 deg/s (the motion between the rests moves
     * it too). */
    const double SHORT_REST_TOL_RAD_S = 0.034 * DEG; /* half the error of a restarted mean */
    double err[4];
    cf_short_rests(0.0, err);
    for (int k = 0; k < 4; k++) {
        cr_assert_lt(err[k], SHORT_REST_TOL_RAD_S, "after short rest %d: %g deg/s", k,
                     err[k] / DEG);
    }
}

Test(cf_f32, short_rest_moves_an_offset_bias_towards_the_truth)
{
    /* The same, from an estimate 0.05 deg/s off (inside the window in which the low-pass
     * confirms it, rest_gyro / 16 = 0.125 deg/s): the short rests pull it towards the true
     * bias rather than hold it (an estimate held at rest stays 0.05 deg/s off, and the turns
     * move it too), and it stays better than a restarted mean's 0.068 deg/s. Measured after
     * the four rests: 0.051, 0.043, 0.034, 0.038 deg/s. */
    const double OFFSET_RAD_S = 0.05 * DEG;
    const double RESTARTED_RAD_S = 0.068 * DEG;
    double err[4];
    cf_short_rests(OFFSET_RAD_S, err);
    cr_assert_lt(err[3], 0.9 * OFFSET_RAD_S, "after the last rest: %g deg/s", err[3] / DEG);
    for (int k = 0; k < 4; k++) {
        cr_assert_lt(err[k], RESTARTED_RAD_S, "after short rest %d: %g deg/s", k, err[k] / DEG);
    }
}

Test(cf_f32, bias_in_motion_reduces_drift)
{
    /* Slow rotation about the vertical with a horizontal gyro bias: the tilt correction's
     * integral learns it without any rest. */
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 60000; i++) {
        t.w.z = 0.3 * sin(i * CF_DT * 0.2);
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.x += 0.01f;
        qimu_cf_update_f32(&cf, &g, &a, NULL);
        cft_advance(&t);
    }
    qimu_vec3_f32 b = qimu_cf_bias_f32(&cf);
    cr_assert_lt(fabs(b.x - 0.01), 0.002, "bx %g", (double)b.x);
}

Test(cf_f32, bias_is_readable_writable_and_limited)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.bias_limit_rad_s = 0.05f;
    qimu_cf_f32 cf;
    cf_make(&cf, &cfg);
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BIAS_VALID, 0);
    qimu_vec3_f32 b = {0.01f, -0.2f, 0.03f}, nan_b = {NAN, 0.0f, 0.0f};
    qimu_cf_set_bias_f32(&cf, &b);
    qimu_vec3_f32 r = qimu_cf_bias_f32(&cf);
    cr_assert_float_eq(r.x, 0.01f, 1e-9f);
    cr_assert_float_eq(r.y, -0.05f, 1e-9f);
    cr_assert_float_eq(r.z, 0.03f, 1e-9f);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    qimu_cf_set_bias_f32(&cf, &nan_b);
    cr_assert_float_eq(qimu_cf_bias_f32(&cf).x, 0.01f, 1e-9f);
    /* A huge constant gyro offset at "rest" cannot push the estimate beyond the limit. */
    cf_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 2000; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.z = 0.2f;
        qimu_cf_update_f32(&cf, &g, &a, NULL);
        cr_assert_leq(fabsf(qimu_cf_bias_f32(&cf).z), 0.05f);
    }
}

Test(cf_f32, sustained_acceleration_without_rejection_tilts)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.accel_reject_rad = 2.0f;
    qimu_cf_f32 cf;
    cf_make(&cf, &cfg);
    cf_truth t = cft_at(0.4, 0.0, 0.0);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    t.lin.y = 0.3 * CF_G;
    for (int i = 0; i < 400; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_gt(cf_incl_deg(&cf, t.q), SUSTAINED_TILT_UNREJECTED_MIN_DEG, "%g deg",
                 cf_incl_deg(&cf, t.q));
}

Test(cf_f32, sustained_acceleration_tilt_bounded_and_never_locks_out)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.4, 0.0, 0.0);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    /* 0.3 g forward for 4 s (a braking car): rejected, tilt held. */
    t.lin.y = 0.3 * CF_G;
    int rejected = 0;
    for (int i = 0; i < 400; i++) {
        cf_step(&cf, &t, 1);
        rejected |= (qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    }
    cr_assert(rejected);
    cr_assert_lt(cf_incl_deg(&cf, t.q), SUSTAINED_TILT_TOL_DEG, "%g deg", cf_incl_deg(&cf, t.q));
    t.lin.y = 0.0;
    for (int i = 0; i < 1000; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED, 0);
    cr_assert_lt(cf_incl_deg(&cf, t.q), RECOVER_TOL_DEG);

    /* A genuine 30 deg tilt error (set by hand) is corrected after accel_recovery_s. */
    qimu_quat_f32 wrong = qref_to_f32(qref_mul(qref_axis_angle(1, 0, 0, 30 * DEG), t.q));
    qimu_cf_set_quat_f32(&cf, &wrong);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED);
    for (int i = 0; i < 3000; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_lt(cf_incl_deg(&cf, t.q), RECOVER_TOL_DEG, "%g deg", cf_incl_deg(&cf, t.q));
}

Test(cf_f32, shocks_do_not_tilt)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.0, 0.2, 0.1);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    /* Taps: +5 g then -5 g horizontal over 20 ms, once a second (zero net velocity). */
    for (int i = 0; i < 1000; i++) {
        int ph = i % 100;
        t.lin.x = ph < 1 ? 5.0 * CF_G : (ph < 2 ? -5.0 * CF_G : 0.0);
        cf_step(&cf, &t, 1);
    }
    cr_assert_lt(cf_incl_deg(&cf, t.q), 0.5, "%g deg", cf_incl_deg(&cf, t.q));
}

Test(cf_f32, magnetic_disturbance_rejected_then_relearned)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_reject_max_s = 10.0f;
    qimu_cf_f32 cf;
    cf_make(&cf, &cfg);
    cf_truth t = cft_at(1.0, 0.1, 0.0);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    /* A magnet: +30 uT east. Heading must hold. */
    cr_assert_lt(cf_err_deg(&cf, t.q), 0.01, "before: %g deg", cf_err_deg(&cf, t.q));
    t.mdist.x = 30.0;
    for (int i = 0; i < 500; i++) {
        t.w.z = 0.2 * cos(i * CF_DT);
        cf_step(&cf, &t, 1);
        cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_MAG_REJECTED, "sample %d", i);
    }
    t.w.z = 0.0;
    cr_assert_lt(cf_err_deg(&cf, t.q), 0.2, "%g deg", cf_err_deg(&cf, t.q));
    /* It stays: after mag_reject_max_s the new field is the reference. */
    int relearned = 0;
    for (int i = 0; i < 600; i++) {
        cf_step(&cf, &t, 1);
        relearned |= (qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_MAG_RELEARNED) != 0;
    }
    cr_assert(relearned);
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_MAG_REJECTED, 0);
}

Test(cf_f32, magnetometer_cannot_tilt)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_tol = 100.0f; /* accept anything */
    qimu_cf_f32 cf;
    cf_make(&cf, &cfg);
    cf_truth t = cft_at(0.0, 0.3, 0.2);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    t.mdist.x = 25.0;
    t.mdist.z = 60.0;
    for (int i = 0; i < 3000; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_lt(cf_incl_deg(&cf, t.q), 0.01, "%g deg", cf_incl_deg(&cf, t.q));
    cr_assert_gt(cf_err_deg(&cf, t.q), 10.0, "the heading did follow the field");
}

Test(cf_f32, mag_dropout_holds_heading_on_gyro)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(-2.0, 0.0, 0.3);
    for (int i = 0; i < 2000; i++) {
        t.w.z = 0.5 * sin(i * CF_DT);
        cf_step(&cf, &t, (i % 10) == 0 && i < 500); /* mag at 10 Hz, then gone */
    }
    cr_assert_lt(cf_err_deg(&cf, t.q), TRACK_TOL_DEG, "%g deg", cf_err_deg(&cf, t.q));
}

Test(cf_f32, gyro_overrange_flagged_and_recovers_fast)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.gyro_range_rad_s = 4.0f;
    qimu_cf_f32 cf;
    cf_make(&cf, &cfg);
    cf_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    /* 0.5 s spin at 8 rad/s that the gyro clips to 4 rad/s. */
    for (int i = 0; i < 50; i++) {
        qimu_vec3_f32 g, a, m;
        t.w.x = 8.0;
        cft_sense(&t, &g, &a, &m);
        g.x = 4.0f;
        qimu_cf_update_f32(&cf, &g, &a, &m);
        cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GYRO_OVERRANGE);
        qref_vec r = {t.w.x * CF_DT, 0.0, 0.0};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(r)));
    }
    t.w.x = 0.0;
    cr_assert_gt(cf_err_deg(&cf, t.q), 30.0);
    for (int i = 0; i < 150; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GYRO_OVERRANGE, 0);
    cr_assert_lt(cf_err_deg(&cf, t.q), 2.0, "%g deg 1.5 s after", cf_err_deg(&cf, t.q));
}

Test(cf_f32, bad_inputs_never_reach_the_state)
{
    const float bad[] = {NAN, INFINITY, -INFINITY, 0.0f};
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.7, -0.2, 0.4);
    for (int i = 0; i < 200; i++) {
        cf_step(&cf, &t, 1);
    }
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int k = 0; k < 4; k++) {
        for (int axis = 0; axis < 3; axis++) {
            qimu_vec3_f32 gb = g, ab = a, mb = m;
            float *pg = axis == 0 ? &gb.x : (axis == 1 ? &gb.y : &gb.z);
            float *pa = axis == 0 ? &ab.x : (axis == 1 ? &ab.y : &ab.z);
            float *pm = axis == 0 ? &mb.x : (axis == 1 ? &mb.y : &mb.z);
            qimu_cf_counters c0 = qimu_cf_skipped_f32(&cf);
            if (k < 3) {
                *pg = bad[k];
                qimu_cf_update_f32(&cf, &gb, &a, &m);
                cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_GYRO);
                cr_assert_eq(qimu_cf_skipped_f32(&cf).samples, c0.samples + 1);
                *pa = bad[k];
                *pm = bad[k];
            } else {
                ab.x = ab.y = ab.z = 0.0f;
                mb.x = mb.y = mb.z = 0.0f;
            }
            qimu_cf_update_f32(&cf, &g, &ab, &mb);
            uint16_t f = qimu_cf_flags_f32(&cf);
            cr_assert(f & QIMU_CF_FLAG_BAD_ACCEL);
            cr_assert(f & QIMU_CF_FLAG_BAD_MAG);
            cr_assert_eq(qimu_cf_skipped_f32(&cf).accel, c0.accel + 1);
            cr_assert_eq(qimu_cf_skipped_f32(&cf).mag, c0.mag + 1);
            qimu_cf_update_dt_f32(&cf, &g, &a, &m, bad[k] > 0.0f ? -1.0f : bad[k]);
            cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_DT_INVALID);
            qimu_quat_f32 q = qimu_cf_quat_f32(&cf);
            cr_assert(isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z));
            qimu_vec3_f32 b = qimu_cf_bias_f32(&cf);
            cr_assert(isfinite(b.x) && isfinite(b.y) && isfinite(b.z));
        }
    }
    cr_assert_lt(cf_err_deg(&cf, t.q), 0.1, "%g deg", cf_err_deg(&cf, t.q));
    /* Uninitialized filter fed a zero accel stays uninitialized. */
    qimu_vec3_f32 zero = {0.0f, 0.0f, 0.0f};
    cf_make(&cf, NULL);
    qimu_cf_update_f32(&cf, &g, &zero, NULL);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_ACCEL);
}

Test(cf_f32, gap_restarts_startup_and_is_flagged)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 300; i++) {
        cf_step(&cf, &t, 1);
    }
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    qimu_cf_update_dt_f32(&cf, &g, &a, &m, 2.0f);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GAP);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert_eq(qimu_cf_skipped_f32(&cf).samples, 1);
    qimu_cf_update_dt_f32(&cf, &g, &a, &m, 0.01f);
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GAP, 0);
    cr_assert_lt(cf_err_deg(&cf, t.q), 0.01);
}

Test(cf_f32, per_sample_dt_matches_fixed_rate)
{
    qimu_cf_f32 a, b;
    cf_make(&a, NULL);
    cf_make(&b, NULL);
    cf_truth t = cft_at(0.1, 0.2, 0.3);
    for (int i = 0; i < 500; i++) {
        t.w.y = 0.7;
        qimu_vec3_f32 g, ac, m;
        cft_sense(&t, &g, &ac, &m);
        qimu_cf_update_f32(&a, &g, &ac, &m);
        qimu_cf_update_dt_f32(&b, &g, &ac, &m, (float)CF_DT);
        qref_vec r = {0.0, 0.7 * CF_DT, 0.0};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(r)));
    }
    qimu_quat_f32 qa = qimu_cf_quat_f32(&a), qb = qimu_cf_quat_f32(&b);
    cr_assert(memcmp(&qa, &qb, sizeof qa) == 0);
}

Test(cf_f32, norm_stays_bounded_on_random_finite_inputs)
{
    qref_rng rng = {42};
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    for (int i = 0; i < 200000; i++) {
        qimu_vec3_f32 g = {(float)qref_uniform(&rng, -30, 30), (float)qref_uniform(&rng, -30, 30),
                           (float)qref_uniform(&rng, -30, 30)};
        qimu_vec3_f32 a = {(float)qref_uniform(&rng, -100, 100),
                           (float)qref_uniform(&rng, -100, 100),
                           (float)qref_uniform(&rng, -100, 100)};
        qimu_vec3_f32 m = {(float)qref_uniform(&rng, -500, 500),
                           (float)qref_uniform(&rng, -500, 500),
                           (float)qref_uniform(&rng, -500, 500)};
        float dt = (float)qref_uniform(&rng, 1e-5, 0.6);
        qimu_cf_update_dt_f32(&cf, &g, &a, (i & 1) ? &m : NULL, dt);
        if (i % 1000 == 0) {
            cr_assert_lt(cf_norm_err(&cf), NORM_TOL, "step %d: %g", i, cf_norm_err(&cf));
        }
    }
    cr_assert_lt(cf_norm_err(&cf), NORM_TOL);
}

Test(cf_f32, earth_frames_relate_by_fixed_rotations)
{
    cf_truth t = cft_at(0.8, -0.4, 1.1);
    qimu_cf_config_f32 cfg;
    qimu_cf_f32 cf[3];
    for (int f = 0; f < 3; f++) {
        qimu_cf_config_default_f32(&cfg);
        cfg.earth_frame = (qimu_earth_frame)f;
        cf_make(&cf[f], &cfg);
        cf_truth tt = t;
        cf_step(&cf[f], &tt, 1);
    }
    /* ENU -> NED: x_n = y_e, y_e = x_e, z_d = -z_u; ENU -> NWU: x_n = y_e, y_w = -x_e. */
    const double s = sqrt(0.5);
    qref_quat ned = {0.0, s, s, 0.0}, nwu = {s, 0.0, 0.0, -s};
    cr_assert_lt(cf_err_deg(&cf[QIMU_EARTH_ENU], t.q), INIT_TOL_DEG);
    cr_assert_lt(cf_err_deg(&cf[QIMU_EARTH_NED], qref_mul(ned, t.q)), INIT_TOL_DEG);
    cr_assert_lt(cf_err_deg(&cf[QIMU_EARTH_NWU], qref_mul(nwu, t.q)), INIT_TOL_DEG);
    /* Heading is the compass heading in every frame. */
    for (int f = 1; f < 3; f++) {
        cr_assert_float_eq(qimu_cf_heading_f32(&cf[f]), qimu_cf_heading_f32(&cf[0]), 1e-4f);
    }
    /* In NED, yaw equals the compass heading. */
    float yaw, pitch, roll;
    qimu_cf_euler_f32(&cf[QIMU_EARTH_NED], &yaw, &pitch, &roll);
    double h = qimu_cf_heading_f32(&cf[QIMU_EARTH_NED]);
    cr_assert_lt(fabs(qref_wrap(yaw - h)), 1e-4);
}

Test(cf_f32, alignment_24_permutations)
{
    int valid = 0;
    for (int x = 0; x < 6; x++) {
        for (int y = 0; y < 6; y++) {
            qimu_quat_f32 q;
            int rc = qimu_cf_alignment_from_axes_f32((qimu_axis)x, (qimu_axis)y, &q);
            if (x / 2 == y / 2) {
                cr_assert_eq(rc, QIMU_CF_BAD_CONFIG);
                continue;
            }
            cr_assert_eq(rc, QIMU_CF_OK);
            valid++;
            /* q_sb maps the body x axis onto the named sensor axis. */
            qref_vec ex = {1, 0, 0}, ey = {0, 1, 0};
            qref_vec bx = qref_rotate(qref_from_f32(q), ex), by = qref_rotate(qref_from_f32(q), ey);
            double sx[3] = {bx.x, bx.y, bx.z}, sy[3] = {by.x, by.y, by.z};
            cr_assert_float_eq(sx[x / 2], (x & 1) ? -1.0 : 1.0, 1e-6);
            cr_assert_float_eq(sy[y / 2], (y & 1) ? -1.0 : 1.0, 1e-6);
            /* The filter reports the body: q_eb = q_es * q_sb. */
            qimu_cf_config_f32 cfg;
            qimu_cf_config_default_f32(&cfg);
            cfg.alignment = q;
            qimu_cf_f32 cf;
            cf_make(&cf, &cfg);
            cf_truth t = cft_at(0.3, 0.2, 0.1);
            cf_step(&cf, &t, 1);
            qref_quat t0 = qref_mul(qref_from_euler_zyx(0.3, 0.2, 0.1), qref_from_f32(q));
            cr_assert_lt(cf_err_deg(&cf, t0), INIT_TOL_DEG);
        }
    }
    cr_assert_eq(valid, 24);
}

Test(cf_f32, outputs_set_get_heading_reset)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    qimu_quat_f32 q = qref_to_f32(qref_from_euler_zyx(0.5, 0.2, -0.1));
    qimu_cf_set_quat_f32(&cf, &q);
    cr_assert_lt(cf_err_deg(&cf, qref_from_f32(q)), INIT_TOL_DEG);
    float yaw, pitch, roll, m[3][3];
    qimu_cf_euler_f32(&cf, &yaw, &pitch, &roll);
    cr_assert_float_eq(yaw, 0.5f, 1e-5f);
    cr_assert_float_eq(pitch, 0.2f, 1e-5f);
    cr_assert_float_eq(roll, -0.1f, 1e-5f);
    /* ENU yaw 0.5 rad from east = compass heading pi/2 - 0.5. */
    cr_assert_float_eq(qimu_cf_heading_f32(&cf), (float)(M_PI / 2 - 0.5), 1e-5f);
    qimu_cf_set_heading_f32(&cf, 1.0f);
    cr_assert_float_eq(qimu_cf_heading_f32(&cf), 1.0f, 1e-5f);
    qimu_cf_euler_f32(&cf, &yaw, &pitch, &roll);
    cr_assert_float_eq(pitch, 0.2f, 1e-5f);
    qimu_cf_matrix_f32(&cf, m);
    double ref[3][3];
    qref_to_matrix(qref_from_f32(qimu_cf_quat_f32(&cf)), ref);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            cr_assert_float_eq(m[i][j], ref[i][j], 1e-6);
        }
    }
    /* Gravity and linear acceleration. */
    qref_quat qt = qref_from_f32(qimu_cf_quat_f32(&cf));
    qref_vec up = {0, 0, CF_G}, lin_e = {1.0, -2.0, 0.5};
    qref_vec ups = qref_rotate(qref_conj(qt), up), lins = qref_rotate(qref_conj(qt), lin_e);
    qimu_vec3_f32 g = qimu_cf_gravity_f32(&cf);
    cr_assert_float_eq(g.x, ups.x, 1e-5);
    cr_assert_float_eq(g.y, ups.y, 1e-5);
    cr_assert_float_eq(g.z, ups.z, 1e-5);
    qimu_vec3_f32 acc = {(float)(ups.x + lins.x), (float)(ups.y + lins.y), (float)(ups.z + lins.z)};
    qimu_vec3_f32 ls = qimu_cf_linear_accel_f32(&cf, &acc), le = qimu_cf_earth_accel_f32(&cf, &acc);
    cr_assert_float_eq(ls.x, lins.x, 1e-5);
    cr_assert_float_eq(ls.z, lins.z, 1e-5);
    cr_assert_float_eq(le.x, 1.0, 1e-5);
    cr_assert_float_eq(le.y, -2.0, 1e-5);
    cr_assert_float_eq(le.z, 0.5, 1e-5);
    /* Bad setters are ignored; reset forgets the orientation but keeps the bias. */
    qimu_quat_f32 zero = {0, 0, 0, 0};
    qimu_quat_f32 before = qimu_cf_quat_f32(&cf);
    qimu_cf_set_quat_f32(&cf, &zero);
    qimu_cf_set_heading_f32(&cf, NAN);
    qimu_quat_f32 after = qimu_cf_quat_f32(&cf);
    cr_assert(memcmp(&before, &after, sizeof before) == 0);
    qimu_vec3_f32 b = {0.01f, 0.0f, 0.0f};
    qimu_cf_set_bias_f32(&cf, &b);
    qimu_cf_reset_f32(&cf);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    cr_assert_float_eq(qimu_cf_bias_f32(&cf).x, 0.01f, 1e-9f);
}

Test(cf_f32, euler_gimbal_lock_puts_angle_in_yaw)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    qimu_quat_f32 q = qref_to_f32(qref_from_euler_zyx(0.7, M_PI / 2, 0.2));
    qimu_cf_set_quat_f32(&cf, &q);
    float yaw, pitch, roll;
    qimu_cf_euler_f32(&cf, &yaw, &pitch, &roll);
    cr_assert_float_eq(pitch, (float)(M_PI / 2), 1e-3f);
    cr_assert_float_eq(roll, 0.0f, 1e-6f);
    cr_assert_float_eq(yaw, 0.5f, 1e-3f);
}

/* ---------------------------------------------------------------------------------------------
 * Trace tests: the committed simulated traces (tests/data, docs/simulator.md) through the C
 * trace reader, per-sample dt as qimu-replay runs them, errors against the trace's truth.
 * ------------------------------------------------------------------------------------------- */
#include <stdio.h>
#include <stdlib.h>

#include "trace_csv.h"

/* Rest phases of rotations-rests are 5 s; rest is declared after rest_time_s (1.5 s) plus the
 * decay of the detector low-pass after the turn: measured 2.0 s flagged per 5 s rest. */
#define TRACE_REST_MIN_FLAGGED_S 1.5
/* AT_REST may outlast the true rest by the detector's reaction to a slow start [s]
 * (measured 0.1 s). */
#define TRACE_REST_OVERRUN_S 0.3
/* rotations-rests, 6D: total RMS error over the evaluated rows [deg] (measured 0.63; VQF 0.60). */
#define TRACE_ROTREST_6D_RMS_DEG 0.7
/* magnetic-disturbance: share of the steel region's plateau (70-86 s) flagged MAG_REJECTED
 * (measured 1.0), and the largest 9D heading error from 60 s to the end [deg] (measured 5.7;
 * VQF's RMS alone is 13.6). */
#define TRACE_MAG_REJ_SHARE       0.9
#define TRACE_MAG_HEADING_MAX_DEG 6.5
/* vehicle: inclination error at the end of the 8 s acceleration (t = 11 s, about 0.19 g) [deg]:
 * with the rejection (measured 4.30) and how much larger it is without (measured 10.2 more). */
#define TRACE_VEHICLE_INCL_DEG      5.0
#define TRACE_VEHICLE_INCL_GAIN_DEG 8.0

typedef struct {
    long n;
    double *t, *incl_deg, *head_deg, *total_deg;
    double (*qe)[4]; /* earth-frame error quaternion q_est conj(q_ref), w >= 0 */
    uint16_t *flags;
    unsigned char *rest, *eval;
    qimu_cf_counters skipped; /* at the end */
} cf_trace_run;

/* Changes a trace row before it reaches the filter (the sample in sensor units; *has_mag as
 * the row has it); returns 0 to drop the row (the next kept row gets the whole time step). */
typedef int (*cf_trace_mutator)(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m,
                                int *has_mag);

/* Error quaternion of q_est against q_ref (both sensor -> ENU), canonical sign. */
static void cf_trace_qe(qimu_quat_f32 est, const double *ref, double qe[4])
{
    qref_quat r = {ref[0], ref[1], ref[2], ref[3]};
    qref_quat e = qref_mul(qref_normalize(qref_from_f32(est)), qref_conj(qref_normalize(r)));
    double sg = e.w < 0.0 ? -1.0 : 1.0;
    qe[0] = sg * e.w;
    qe[1] = sg * e.x;
    qe[2] = sg * e.y;
    qe[3] = sg * e.z;
}

/* Total, heading and inclination errors as in docs/evaluation.md; six_d first removes the
 * constant heading offset (circular mean of the signed heading error over the evaluated rows). */
static void cf_trace_angles(cf_trace_run *r, int six_d)
{
    double sn = 0.0, cs = 0.0;
    for (long i = 0; i < r->n; i++) {
        if (r->eval[i]) {
            double psi = 2.0 * atan2(r->qe[i][3], r->qe[i][0]);
            sn += sin(psi);
            cs += cos(psi);
        }
    }
    double off = six_d ? atan2(sn, cs) : 0.0;
    qref_quat qz = {cos(-0.5 * off), 0.0, 0.0, sin(-0.5 * off)};
    for (long i = 0; i < r->n; i++) {
        qref_quat e = {r->qe[i][0], r->qe[i][1], r->qe[i][2], r->qe[i][3]};
        e = qref_mul(qz, e);
        double w = fabs(e.w) > 1.0 ? 1.0 : fabs(e.w);
        double wz = sqrt(e.w * e.w + e.z * e.z);
        r->total_deg[i] = 2.0 * acos(w) / DEG;
        r->head_deg[i] = 2.0 * atan2(fabs(e.z), w) / DEG;
        r->incl_deg[i] = 2.0 * acos(wz > 1.0 ? 1.0 : wz) / DEG;
    }
}

/* Run the filter over tests/data/NAME.csv.gz (6D or 9D); cfg NULL: defaults (gyro range from
 * the header unless cfg sets one); mutate NULL: the rows as they are. */
static cf_trace_run cf_trace_mut(const char *name, int use_mag, const qimu_cf_config_f32 *cfg,
                                 cf_trace_mutator mutate)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "gzip -dc tests/data/%s.csv.gz", name);
    FILE *f = popen(cmd, "r");
    cr_assert_not_null(f);
    qimu_trace_reader rd;
    cr_assert_eq(qimu_trace_open(&rd, f, name), 0, "%s", qimu_trace_error(&rd));
    qimu_cf_config_f32 c;
    if (cfg != NULL) {
        c = *cfg;
    } else {
        qimu_cf_config_default_f32(&c);
    }
    c.sample_rate_hz = (float)atof(qimu_trace_meta(&rd, "rate_hz"));
    const char *range = qimu_trace_meta(&rd, "gyr_range_rad_s");
    if (cfg == NULL || !(cfg->gyro_range_rad_s > 0.0f)) {
        c.gyro_range_rad_s = range != NULL ? (float)atof(range) : 0.0f;
    }
    cr_assert_eq(strcmp(qimu_trace_meta(&rd, "earth_frame"), "ENU"), 0);
    qimu_cf_f32 cf;
    cr_assert_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_OK);
    cf_trace_run run;
    long cap = 1L << 16;
    memset(&run, 0, sizeof run);
    qimu_trace_row row;
    int rc;
    double t_prev = 0.0;
    while ((rc = qimu_trace_next(&rd, &row)) == 1) {
        if (run.n == 0 || run.n == cap) {
            cap = run.n == 0 ? cap : 2 * cap;
            run.t = realloc(run.t, (size_t)cap * sizeof *run.t);
            run.incl_deg = realloc(run.incl_deg, (size_t)cap * sizeof *run.incl_deg);
            run.head_deg = realloc(run.head_deg, (size_t)cap * sizeof *run.head_deg);
            run.total_deg = realloc(run.total_deg, (size_t)cap * sizeof *run.total_deg);
            run.flags = realloc(run.flags, (size_t)cap * sizeof *run.flags);
            run.qe = realloc(run.qe, (size_t)cap * sizeof *run.qe);
            run.rest = realloc(run.rest, (size_t)cap);
            run.eval = realloc(run.eval, (size_t)cap);
            cr_assert(run.t && run.incl_deg && run.head_deg && run.total_deg && run.flags &&
                      run.qe && run.rest && run.eval);
        }
        qimu_vec3_f32 g = {(float)row.gyr_rad_s[0], (float)row.gyr_rad_s[1],
                           (float)row.gyr_rad_s[2]};
        qimu_vec3_f32 a = {(float)row.acc_m_s2[0], (float)row.acc_m_s2[1], (float)row.acc_m_s2[2]};
        qimu_vec3_f32 m = {(float)row.mag_ut[0], (float)row.mag_ut[1], (float)row.mag_ut[2]};
        int has_mag = row.has_mag;
        if (mutate != NULL && !mutate(row.t_s, &g, &a, &m, &has_mag)) {
            continue;
        }
        const qimu_vec3_f32 *mp = use_mag && has_mag ? &m : NULL;
        if (run.n == 0) {
            qimu_cf_update_f32(&cf, &g, &a, mp);
        } else {
            qimu_cf_update_dt_f32(&cf, &g, &a, mp, (float)(row.t_s - t_prev));
        }
        t_prev = row.t_s;
        long i = run.n++;
        run.t[i] = row.t_s;
        run.flags[i] = qimu_cf_flags_f32(&cf);
        run.rest[i] = (unsigned char)row.rest;
        run.eval[i] = (unsigned char)(row.eval && row.has_quat);
        run.qe[i][0] = run.qe[i][1] = run.qe[i][2] = run.qe[i][3] = NAN;
        if (row.has_quat) {
            cf_trace_qe(qimu_cf_quat_f32(&cf), row.quat, run.qe[i]);
        }
    }
    cr_assert_eq(rc, 0, "%s", qimu_trace_error(&rd));
    cr_assert_eq(pclose(f), 0);
    cf_trace_angles(&run, !use_mag);
    run.skipped = qimu_cf_skipped_f32(&cf);
    return run;
}

static cf_trace_run cf_trace(const char *name, int use_mag, const qimu_cf_config_f32 *cfg)
{
    return cf_trace_mut(name, use_mag, cfg, NULL);
}

static void cf_trace_free(cf_trace_run *r)
{
    free(r->t);
    free(r->incl_deg);
    free(r->head_deg);
    free(r->total_deg);
    free(r->flags);
    free(r->qe);
    free(r->rest);
    free(r->eval);
}

static double cf_trace_rms(const cf_trace_run *r, const double *x)
{
    double s = 0.0;
    long n = 0;
    for (long i = 0; i < r->n; i++) {
        if (r->eval[i]) {
            s += x[i] * x[i];
            n++;
        }
    }
    cr_assert_gt(n, 0);
    return sqrt(s / (double)n);
}

/* Time [s] flagged with `flag` between t0 and t1. */
static double cf_trace_flag_s(const cf_trace_run *r, uint16_t flag, double t0, double t1)
{
    double s = 0.0;
    for (long i = 1; i < r->n; i++) {
        if (r->t[i] >= t0 && r->t[i] < t1 && (r->flags[i] & flag)) {
            s += r->t[i] - r->t[i - 1];
        }
    }
    return s;
}

static double cf_trace_at(const cf_trace_run *r, const double *x, double t)
{
    long i = 0;
    while (i + 1 < r->n && r->t[i] < t) {
        i++;
    }
    return x[i];
}

Test(cf_f32_trace, rest_found_in_every_rest_of_rotations_rests)
{
    cf_trace_run r = cf_trace("rotations-rests", 0, NULL);
    int rests = 0;
    double last_rest_end = -1.0;
    for (long i = 0; i < r.n;) {
        long j = i;
        while (j < r.n && r.rest[j] == r.rest[i]) {
            j++;
        }
        double t0 = r.t[i], t1 = r.t[j - 1];
        if (r.rest[i] && t1 - t0 >= 4.0) {
            double flagged = cf_trace_flag_s(&r, QIMU_CF_FLAG_AT_REST, t0, t1 + 1e-9);
            cr_log_info("rest %.1f-%.1f s: %.2f s flagged", t0, t1, flagged);
            cr_expect_geq(flagged, TRACE_REST_MIN_FLAGGED_S, "rest %.1f-%.1f s: %.2f s flagged", t0,
                          t1, flagged);
            rests++;
        }
        if (r.rest[i]) {
            last_rest_end = t1;
        }
        for (long k = i; k < j; k++) {
            if (!r.rest[k] && (r.flags[k] & QIMU_CF_FLAG_AT_REST)) {
                cr_expect_leq(r.t[k] - last_rest_end, TRACE_REST_OVERRUN_S, "AT_REST at %.2f s",
                              r.t[k]);
            }
        }
        i = j;
    }
    cr_expect_geq(rests, 12);
    cr_expect(r.flags[r.n - 1] & QIMU_CF_FLAG_BIAS_VALID);
    double rms = cf_trace_rms(&r, r.total_deg);
    cr_log_info("rotations-rests 6D: RMS %.3f deg, %d rests", rms, rests);
    cr_expect_leq(rms, TRACE_ROTREST_6D_RMS_DEG, "6D RMS %.3f deg", rms);
    cf_trace_free(&r);
}

Test(cf_f32_trace, mag_rejected_beside_the_steel_structure)
{
    cf_trace_run r = cf_trace("magnetic-disturbance", 1, NULL);
    double share = cf_trace_flag_s(&r, QIMU_CF_FLAG_MAG_REJECTED, 70.0, 86.0) / 16.0;
    cr_expect_geq(share, TRACE_MAG_REJ_SHARE, "rejected %.2f of the plateau", share);
    double worst = 0.0;
    for (long i = 0; i < r.n; i++) {
        if (r.t[i] >= 60.0 && r.eval[i] && r.head_deg[i] > worst) {
            worst = r.head_deg[i];
        }
    }
    cr_log_info("magnetic-disturbance: %.2f of the plateau rejected, heading up to %.2f deg", share,
                worst);
    cr_expect_leq(worst, TRACE_MAG_HEADING_MAX_DEG, "heading error up to %.2f deg", worst);
    /* The disturbance never tilts: no accel rejection, inclination as in 6D. */
    cr_expect_eq(cf_trace_flag_s(&r, QIMU_CF_FLAG_ACCEL_REJECTED, 0.0, 1e9), 0.0);
    cf_trace_free(&r);
}

Test(cf_f32_trace, accel_rejected_while_the_vehicle_accelerates)
{
    cf_trace_run r = cf_trace("vehicle", 0, NULL);
    qimu_cf_config_f32 off;
    qimu_cf_config_default_f32(&off);
    off.accel_reject_rad = 2.0f; /* >= pi/2: rejection disabled */
    cf_trace_run u = cf_trace("vehicle", 0, &off);
    cr_expect_gt(cf_trace_flag_s(&r, QIMU_CF_FLAG_ACCEL_REJECTED, 3.0, 11.0), 1.0);
    cr_expect_eq(cf_trace_flag_s(&u, QIMU_CF_FLAG_ACCEL_REJECTED, 0.0, 1e9), 0.0);
    double with = cf_trace_at(&r, r.incl_deg, 11.0), without = cf_trace_at(&u, u.incl_deg, 11.0);
    cr_log_info("vehicle at 11 s: inclination %.2f deg, %.2f without rejection", with, without);
    cr_expect_leq(with, TRACE_VEHICLE_INCL_DEG, "%.2f deg", with);
    cr_expect_geq(without - with, TRACE_VEHICLE_INCL_GAIN_DEG, "%.2f vs %.2f deg", with, without);
    cf_trace_free(&r);
    cf_trace_free(&u);
}

/* bias-drift-30min (MPU-6050, gyro bias about 5-6 deg/s per axis, drifting): rest is found in
 * every long rest and the bias follows; errors over the 30 minutes [deg] (measured 6D 1.92,
 * 9D 2.62; VQF 104.6 / 115.3, the best peer 102.0 / 2.34). */
#define TRACE_DRIFT_6D_RMS_DEG 2.2
#define TRACE_DRIFT_9D_RMS_DEG 3.0
/* Each 100 s rest (after the first) is flagged AT_REST for at least this share (measured 0.98). */
#define TRACE_DRIFT_REST_SHARE 0.95

Test(cf_f32_trace, rest_and_bias_follow_a_drifting_bias)
{
    cf_trace_run r = cf_trace("bias-drift-30min", 0, NULL);
    int long_rests = 0;
    for (long i = 0; i < r.n;) {
        long j = i;
        while (j < r.n && r.rest[j] == r.rest[i]) {
            j++;
        }
        double t0 = r.t[i], t1 = r.t[j - 1];
        if (r.rest[i] && t1 - t0 >= 90.0 && t0 > 1.0) {
            double share = cf_trace_flag_s(&r, QIMU_CF_FLAG_AT_REST, t0, t1) / (t1 - t0);
            cr_expect_geq(share, TRACE_DRIFT_REST_SHARE, "rest %.0f-%.0f s: %.3f flagged", t0, t1,
                          share);
            long_rests++;
        }
        i = j;
    }
    cr_expect_geq(long_rests, 13);
    /* The first rest already gives a valid bias (within 5 s). */
    cr_expect_gt(cf_trace_flag_s(&r, QIMU_CF_FLAG_BIAS_VALID, 0.0, 5.0), 0.0);
    double rms6 = cf_trace_rms(&r, r.total_deg);
    cf_trace_run m = cf_trace("bias-drift-30min", 1, NULL);
    double rms9 = cf_trace_rms(&m, m.total_deg);
    cr_log_info("bias-drift-30min: 6D %.3f deg, 9D %.3f deg", rms6, rms9);
    cr_expect_leq(rms6, TRACE_DRIFT_6D_RMS_DEG, "6D %.3f deg", rms6);
    cr_expect_leq(rms9, TRACE_DRIFT_9D_RMS_DEG, "9D %.3f deg", rms9);
    cf_trace_free(&r);
    cf_trace_free(&m);
}

/* A time step far beyond the series range (half-angle 1.5 rad: gaps below max_gap_s at high
 * rates) is integrated by halving and doubling the series; per step the error stays far below
 * this [deg] (truncation 1e-8 rad times 2^3, plus float rounding). */
#define LARGE_STEP_TOL_DEG 0.001

Test(cf_f32, large_time_step_integrates_exactly)
{
    qimu_cf_f32 cf;
    cf_make(&cf, NULL);
    cf_truth t = cft_at(0.0, 0.0, 0.0);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    qimu_cf_update_f32(&cf, &g, &a, NULL); /* level, heading 0 */
    t.w.z = 10.0;
    const double dt = 0.3;
    for (int i = 0; i < 20; i++) {
        cft_sense(&t, &g, &a, &m);
        qimu_cf_update_dt_f32(&cf, &g, &a, NULL, (float)dt);
        qref_vec r = {0.0, 0.0, t.w.z * dt};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(r)));
        cr_assert_lt(cf_err_deg(&cf, t.q), LARGE_STEP_TOL_DEG * (i + 1), "step %d: %g deg", i,
                     cf_err_deg(&cf, t.q));
    }
    cr_assert_lt(cf_norm_err(&cf), NORM_TOL);
}

/* ---- disturbance cases made from traces: a gap, a clipping gyro, bad samples ---- */

/* rotations-rests (9D) with 0.7 s of samples missing during the turn at 43 s (longer than
 * max_gap_s): the gap is flagged, start-up re-entered, and 3 s later the inclination error is
 * back below this [deg] (measured 0.26; 72 deg just after the gap). The heading returns to what
 * the magnetometer gives there (measured 6.5 deg off: the trace's hard-iron residual). */
#define TRACE_GAP_AFTER_DEG 1.0

static int cf_mut_gap(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)g, (void)a, (void)m, (void)has_mag;
    return !(t >= 42.3 && t < 43.0);
}

Test(cf_f32_trace, gap_is_flagged_and_recovered)
{
    cf_trace_run r = cf_trace_mut("rotations-rests", 1, NULL, cf_mut_gap);
    long k = 0;
    while (k < r.n && r.t[k] < 43.0) {
        k++;
    }
    cr_assert(r.flags[k] & QIMU_CF_FLAG_GAP, "flags 0x%x at %.2f s", r.flags[k], r.t[k]);
    cr_expect(r.flags[k] & QIMU_CF_FLAG_INITIALIZING);
    cr_expect_eq(cf_trace_flag_s(&r, QIMU_CF_FLAG_GAP, 0.0, 42.9), 0.0);
    cr_expect_geq(r.skipped.samples, 1);
    double after = cf_trace_at(&r, r.incl_deg, 46.0);
    cr_log_info("gap: inclination error %.2f deg just after, %.3f deg 3 s later", r.incl_deg[k],
                after);
    cr_expect_leq(after, TRACE_GAP_AFTER_DEG, "%.3f deg", after);
    cf_trace_free(&r);
}

/* fast-rotations (9D) with the gyro clipping at 8 rad/s (the spins reach 17 rad/s): over-range
 * is flagged on the spins, start-up re-entered, and the inclination error 2 s after each
 * clipped spin stays below this [deg] (measured 1.81 at the worst); without the over-range
 * check it stays large (measured 43 deg at the least). The heading is not restored within the
 * start-up phase: the 25 Hz magnetometer gets the 400 Hz per-sample gain (docs/filter.md,
 * "Known limits"). */
#define TRACE_CLIP_RAD_S             8.0f
#define TRACE_CLIP_AFTER_DEG         3.0
#define TRACE_CLIP_UNCHECKED_MIN_DEG 20.0

static int cf_mut_clip(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)t, (void)a, (void)m, (void)has_mag;
    g->x = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->x));
    g->y = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->y));
    g->z = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->z));
    return 1;
}

/* Smallest and largest inclination error [deg] 2 s after the end of each over-range stretch of
 * c, in the run r. */
static void cf_trace_after_overrange(const cf_trace_run *r, const cf_trace_run *c, int *episodes,
                                     double *least, double *worst)
{
    *episodes = 0;
    *least = HUGE_VAL;
    *worst = 0.0;
    for (long i = 1; i < c->n; i++) {
        if ((c->flags[i - 1] & QIMU_CF_FLAG_GYRO_OVERRANGE) &&
            !(c->flags[i] & QIMU_CF_FLAG_GYRO_OVERRANGE)) {
            double e = cf_trace_at(r, r->incl_deg, c->t[i] + 2.0);
            *worst = e > *worst ? e : *worst;
            *least = e < *least ? e : *least;
            (*episodes)++;
        }
    }
}

Test(cf_f32_trace, clipping_gyro_is_flagged_and_recovered)
{
    qimu_cf_config_f32 c;
    qimu_cf_config_default_f32(&c);
    c.gyro_range_rad_s = TRACE_CLIP_RAD_S;
    cf_trace_run r = cf_trace_mut("fast-rotations", 1, &c, cf_mut_clip);
    qimu_cf_config_f32 u = c;
    u.gyro_range_rad_s = QIMU_CF_GYRO_LIMIT_RAD_S; /* no over-range below the input bound */
    cf_trace_run n = cf_trace_mut("fast-rotations", 1, &u, cf_mut_clip);
    int episodes = 0, same = 0;
    double least, worst, least_unchecked, worst_unchecked;
    cf_trace_after_overrange(&r, &r, &episodes, &least, &worst);
    cf_trace_after_overrange(&n, &r, &same, &least_unchecked, &worst_unchecked);
    cr_log_info("clipping gyro: %d over-range stretches, inclination 2 s after them up to %.2f "
                "deg, at least %.2f deg without the check",
                episodes, worst, least_unchecked);
    cr_expect_geq(episodes, 3);
    cr_expect_eq(cf_trace_flag_s(&n, QIMU_CF_FLAG_GYRO_OVERRANGE, 0.0, 1e9), 0.0);
    cr_expect_leq(worst, TRACE_CLIP_AFTER_DEG, "%.2f deg", worst);
    cr_expect_geq(least_unchecked, TRACE_CLIP_UNCHECKED_MIN_DEG, "%.2f deg", least_unchecked);
    cf_trace_free(&r);
    cf_trace_free(&n);
}

/* magnetic-disturbance, 9D, with bad samples: every 50th row a NaN gyro, every 37th a zero
 * accelerometer, every 23rd an infinite magnetometer sample. Each is counted and flagged, the
 * state stays finite and the estimate stays within this of the clean run [deg RMS] (measured
 * 0.81, nearly all from the rotation of the skipped gyro samples: the zero accelerometer samples
 * alone 0.01, the magnetometer samples alone 0.03). */
#define TRACE_BAD_DIFF_DEG 1.0

static long cf_bad_row;

static int cf_mut_bad(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)t;
    long i = cf_bad_row++;
    if (i % 50 == 49) {
        g->y = NAN;
    }
    if (i % 37 == 36) {
        a->x = a->y = a->z = 0.0f;
    }
    if (i % 23 == 22 && *has_mag) {
        m->z = INFINITY;
    }
    return 1;
}

Test(cf_f32_trace, bad_samples_are_counted_and_never_reach_the_state)
{
    cf_bad_row = 0;
    cf_trace_run b = cf_trace_mut("magnetic-disturbance", 1, NULL, cf_mut_bad);
    cf_trace_run c = cf_trace("magnetic-disturbance", 1, NULL);
    long n_gyro = b.n / 50, n_acc = 0, n_mag_flag = 0;
    for (long i = 0; i < b.n; i++) {
        n_acc += (i % 37 == 36) && !(i % 50 == 49); /* a bad gyro skips the whole sample */
        n_mag_flag += (b.flags[i] & QIMU_CF_FLAG_BAD_MAG) != 0;
        cr_assert(isfinite(b.total_deg[i]), "row %ld", i);
    }
    double s = 0.0;
    long n = 0;
    for (long i = 0; i < b.n; i++) {
        if (b.eval[i]) {
            qref_quat x = {b.qe[i][0], b.qe[i][1], b.qe[i][2], b.qe[i][3]};
            qref_quat y = {c.qe[i][0], c.qe[i][1], c.qe[i][2], c.qe[i][3]};
            double d = qref_angle_between(x, y) / DEG;
            s += d * d;
            n++;
        }
    }
    double diff = sqrt(s / (double)n);
    cr_log_info("bad samples: skipped %u / %u / %u (samples / accel / mag), %.4f deg RMS from "
                "the clean run; error %.3f deg RMS (clean %.3f)",
                b.skipped.samples, b.skipped.accel, b.skipped.mag, diff,
                cf_trace_rms(&b, b.total_deg), cf_trace_rms(&c, c.total_deg));
    cr_expect_eq(b.skipped.samples, (unsigned)n_gyro);
    cr_expect_eq(b.skipped.accel, (unsigned)n_acc);
    cr_expect_gt(b.skipped.mag, 0);
    cr_expect_eq(b.skipped.mag, (unsigned)n_mag_flag);
    cr_expect_eq(c.skipped.samples + c.skipped.accel + c.skipped.mag, 0);
    cr_expect_leq(diff, TRACE_BAD_DIFF_DEG, "%.4f deg", diff);
    cf_trace_free(&b);
    cf_trace_free(&c);
}
