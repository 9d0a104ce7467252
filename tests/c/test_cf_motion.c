/* SPDX-License-Identifier: MIT */
/*
 * The complementary filter on steady motions that must not be taken for rest (a constant
 * rate is not a gyro bias), and on a magnetometer slower than the gyro (with mag_rate_hz the
 * heading gain is per magnetometer interval, not per gyro sample). Each test body runs on both
 * arithmetics through cf_adapter.h (suites cf_f32_motion and cf_q30_motion). Noise-free readings
 * from a known motion in double precision (cf_truth_f64.h).
 */
#include <criterion/criterion.h>
#include <math.h>

#include "cf_adapter.h"
#include "cf_truth_f64.h"
#include "quat_ref_f64.h"

#define MOT_RATE_HZ CFT_RATE_HZ
#define MOT_DEG     CFA_DEG

/* One test body, registered as cf_f32_motion/name and cf_q30_motion/name. */
#define MOT_BOTH(name) CFA_TEST_BOTH(cf_f32_motion, cf_q30_motion, name)

/* A steady rotation must leave the bias estimate within this of zero [rad/s]: the motion bias
 * estimate alone moves it by far less on noise-free input; a rate taken for bias moves it by
 * the rate (10 deg/s and more here). */
#define MOT_BIAS_TOL_F32_RAD_S (0.2 * MOT_DEG)
#define MOT_BIAS_TOL_Q30_RAD_S (0.2 * MOT_DEG)
#define MOT_BIAS_TOL_RAD_S(k)  CFA_PICK(k, MOT_BIAS_TOL_F32_RAD_S, MOT_BIAS_TOL_Q30_RAD_S)
/* Orientation error after 30 s of noise-free steady rotation [deg]. */
#define MOT_TRACK_TOL_F32_DEG 0.5
#define MOT_TRACK_TOL_Q30_DEG 0.5
#define MOT_TRACK_TOL_DEG(k)  CFA_PICK(k, MOT_TRACK_TOL_F32_DEG, MOT_TRACK_TOL_Q30_DEG)
/* Error at rest after the start-up with the slow magnetometer [deg], and the heading offset
 * set by hand, less a margin for that error [deg]. */
#define MOT_SETTLED_TOL_F32_DEG 0.05
#define MOT_SETTLED_TOL_Q30_DEG 0.05
#define MOT_SETTLED_TOL_DEG(k)  CFA_PICK(k, MOT_SETTLED_TOL_F32_DEG, MOT_SETTLED_TOL_Q30_DEG)
#define MOT_OFFSET_MIN_DEG      9.9
/* Heading left after tau_mag_s = 9 s from a 10 deg offset (e^-1 = 3.7 deg, exponential
 * convergence) with the magnetometer at a tenth of the gyro rate, measured at t = 9 s [deg]:
 * with mag_rate_hz configured, the gain per magnetometer sample spans its interval. Bounds:
 * 2.5 .. 5 deg (a gain per gyro sample would leave 10 e^-0.1 = 9.0 deg). */
#define MOT_HEADING_LEFT_MIN_F32_DEG 2.5
#define MOT_HEADING_LEFT_MIN_Q30_DEG 2.5
#define MOT_HEADING_LEFT_MIN_DEG(k)                                                                \
    CFA_PICK(k, MOT_HEADING_LEFT_MIN_F32_DEG, MOT_HEADING_LEFT_MIN_Q30_DEG)
#define MOT_HEADING_LEFT_MAX_F32_DEG 5.0
#define MOT_HEADING_LEFT_MAX_Q30_DEG 5.0
#define MOT_HEADING_LEFT_MAX_DEG(k)                                                                \
    CFA_PICK(k, MOT_HEADING_LEFT_MAX_F32_DEG, MOT_HEADING_LEFT_MAX_Q30_DEG)

/* The motions here have no linear acceleration and no field disturbance (cft_at zeroes them). */
typedef cft_truth mot_truth;

static void mot_make_mag(cfa_filter *cf, cfa_kind k, float mag_rate_hz)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_rate_hz = mag_rate_hz;
    cfa_make(cf, k, &cfg);
}

static void mot_make(cfa_filter *cf, cfa_kind k)
{
    mot_make_mag(cf, k, 0.0f);
}

/* Run a steady rotation for seconds; assert no sample is at rest and return the largest |bias|
 * seen [rad/s]. */
static double mot_run_steady(cfa_filter *cf, mot_truth *t, double seconds, int use_mag)
{
    double worst = 0.0;
    int n = (int)(seconds * MOT_RATE_HZ);
    for (int i = 0; i < n; i++) {
        cfa_step(cf, t, use_mag);
        cr_assert_eq(cfa_flags(cf) & QIMU_CF_FLAG_AT_REST, 0,
                     "%s: a steady rotation taken for rest at t = %.2f s", cfa_name(cf->kind),
                     (double)i * CFT_DT);
        double bn = qref_vnorm(cfa_bias(cf));
        worst = bn > worst ? bn : worst;
    }
    return worst;
}

/* The case that used to fail: 36 deg/s about a tilted axis from the first sample (rest after
 * about 7 s, the bias taking up the rate). */
MOT_BOTH(constant_rate_from_start_is_not_rest)
{
    for (int mode = 0; mode < 2; mode++) {
        cfa_filter cf;
        mot_make(&cf, k);
        mot_truth t = cft_at(0.0, 0.0, 0.0);
        t.q = qref_normalize((qref_quat){0.8, 0.2, -0.3, 0.45});
        t.w = (qref_vec){0.3, -0.2, 0.5};
        double worst = mot_run_steady(&cf, &t, 30.0, mode);
        cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S(k), "mode %d: |bias| reached %.3f deg/s", mode,
                     worst / MOT_DEG);
        double err = mode ? cfa_err_deg(&cf, t.q) : cfa_incl_deg(&cf, t.q);
        cr_assert_lt(err, MOT_TRACK_TOL_DEG(k), "mode %d: %.3f deg", mode, err);
    }
}

/* A slow turn below the bias limit about a horizontal axis from the first sample: the
 * accelerometer moves in the sensor frame, so it is not rest. */
MOT_BOTH(slow_tumble_from_start_is_not_rest)
{
    cfa_filter cf;
    mot_make(&cf, k);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(0.0, 0.0, 1.0, 0.4);
    t.w = (qref_vec){10.0 * MOT_DEG, 0.0, 0.0};
    double worst = mot_run_steady(&cf, &t, 30.0, 0);
    cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S(k), "|bias| reached %.3f deg/s", worst / MOT_DEG);
}

/* A turntable: after a rest (bias known), a steady 10 deg/s turn about the vertical, where the
 * accelerometer does not move at all; the rate differs from the known bias, so not rest. */
MOT_BOTH(turntable_after_rest_is_not_rest)
{
    cfa_filter cf;
    mot_make(&cf, k);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(1.0, 0.0, 0.0, 0.2);
    t.w = (qref_vec){0.0, 0.0, 0.0};
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int i = 0; i < 500; i++) {
        cfa_update(&cf, &g, &a, NULL);
    }
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    /* 10 deg/s about the earth vertical, in body axes. */
    qref_vec up = qref_rotate(qref_conj(t.q), (qref_vec){0.0, 0.0, 1.0});
    t.w = (qref_vec){10.0 * MOT_DEG * up.x, 10.0 * MOT_DEG * up.y, 10.0 * MOT_DEG * up.z};
    double worst = mot_run_steady(&cf, &t, 30.0, 0);
    cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S(k), "|bias| reached %.3f deg/s", worst / MOT_DEG);
    cr_assert_lt(cfa_incl_deg(&cf, t.q), MOT_TRACK_TOL_DEG(k));
}

/* Magnetometer at 10 Hz (configured), gyro at 100 Hz, at rest, heading 10 deg off after the
 * start-up: the heading converges with tau_mag_s, not ten times slower. */
MOT_BOTH(slow_magnetometer_heading_converges_with_tau_mag)
{
    cfa_filter cf;
    mot_make_mag(&cf, k, 10.0f);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(0.0, 1.0, 0.0, 0.3);
    t.w = (qref_vec){0.0, 0.0, 0.0};
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int i = 0; i < 200; i++) { /* past the 1 s start-up */
        cfa_update(&cf, &g, &a, (i % 10 == 0) ? &m : NULL);
    }
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    cr_assert_lt(cfa_err_deg(&cf, t.q), MOT_SETTLED_TOL_DEG(k));
    /* Turn the estimate 10 deg about the vertical, then let the magnetometer pull it back. */
    cfa_set_heading(&cf, cfa_heading(&cf) + 10.0 * MOT_DEG);
    cr_assert_gt(cfa_err_deg(&cf, t.q), MOT_OFFSET_MIN_DEG);
    for (int i = 0; i < 900; i++) {
        cfa_update(&cf, &g, &a, (i % 10 == 0) ? &m : NULL);
    }
    double left = cfa_err_deg(&cf, t.q);
    cr_assert(left > MOT_HEADING_LEFT_MIN_DEG(k) && left < MOT_HEADING_LEFT_MAX_DEG(k),
              "heading left after tau_mag: %.2f deg", left);
}

/* mag_rate_hz: negative or NaN is refused, as is a rate too slow for the heading gain (below
 * 2 / tau_mag_s); at or above the gyro rate it means one with every sample. (The fixed-point
 * interval's own limits: cf_q30/mag_rate_config_is_checked.) */
MOT_BOTH(mag_rate_config_is_checked)
{
    cfa_filter cf;
    qimu_cf_config_f32 cfg;
    const float bad[3] = {-1.0f, NAN, 0.1f};
    for (int i = 0; i < 3; i++) {
        qimu_cf_config_default_f32(&cfg);
        cfg.mag_rate_hz = bad[i];
        cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_BAD_CONFIG, "mag_rate_hz %g", (double)bad[i]);
    }
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_rate_hz = 400.0f;
    cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_OK);
}
