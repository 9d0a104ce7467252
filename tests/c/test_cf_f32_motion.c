/* SPDX-License-Identifier: MIT */
/*
 * Float complementary filter on steady motions that must not be taken for rest (a constant
 * rate is not a gyro bias), and on a magnetometer slower than the gyro (with mag_rate_hz the
 * heading gain is per magnetometer interval, not per gyro sample). Noise-free readings from a known
 * motion in double precision (quat_ref_f64.h).
 */
#include <criterion/criterion.h>
#include <math.h>

#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "quat_ref_f64.h"

#define MOT_RATE_HZ CFT_RATE_HZ
#define MOT_DEG     (M_PI / 180.0)
/* A steady rotation must leave the bias estimate within this of zero [rad/s]: the motion bias
 * estimate alone moves it by far less on noise-free input; a rate taken for bias moves it by
 * the rate (10 deg/s and more here). */
#define MOT_BIAS_TOL_RAD_S (0.2 * MOT_DEG)
/* Orientation error after 30 s of noise-free steady rotation [deg]. */
#define MOT_TRACK_TOL_DEG 0.5
/* Heading left after tau_mag_s = 9 s from a 10 deg offset (e^-1 = 3.7 deg, exponential
 * convergence) with the magnetometer at a tenth of the gyro rate, measured at t = 9 s [deg]:
 * with mag_rate_hz configured, the gain per magnetometer sample spans its interval. Bounds:
 * 2.5 .. 5 deg (a gain per gyro sample would leave 10 e^-0.1 = 9.0 deg). */
#define MOT_HEADING_LEFT_MIN_DEG 2.5
#define MOT_HEADING_LEFT_MAX_DEG 5.0

/* The motions here have no linear acceleration and no field disturbance (cft_at zeroes them). */
typedef cft_truth mot_truth;

static void mot_make_mag(qimu_cf_f32 *cf, float mag_rate_hz)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = (float)MOT_RATE_HZ;
    cfg.mag_rate_hz = mag_rate_hz;
    cr_assert_eq(qimu_cf_init_f32(cf, &cfg), QIMU_CF_OK);
}

static void mot_make(qimu_cf_f32 *cf)
{
    mot_make_mag(cf, 0.0f);
}

static double mot_err_deg(const qimu_cf_f32 *cf, qref_quat truth)
{
    return qref_angle_between(qref_from_f32(qimu_cf_quat_f32(cf)), truth) / MOT_DEG;
}

/* Inclination error: angle between the estimated and the true up in sensor axes [deg] (6D has
 * no heading reference). */
static double mot_incl_deg(const qimu_cf_f32 *cf, qref_quat truth)
{
    qimu_vec3_f32 g = qimu_cf_gravity_f32(cf);
    qref_vec u = qref_rotate(qref_conj(truth), (qref_vec){0.0, 0.0, 1.0});
    qref_vec c = {g.y * u.z - g.z * u.y, g.z * u.x - g.x * u.z, g.x * u.y - g.y * u.x};
    return atan2(qref_vnorm(c), g.x * u.x + g.y * u.y + g.z * u.z) / MOT_DEG;
}

/* Run a steady rotation for seconds; assert no sample after skip_s is at rest and return the
 * largest |bias| seen [rad/s]. */
static double mot_run_steady(qimu_cf_f32 *cf, mot_truth *t, double seconds, int use_mag)
{
    double worst = 0.0;
    int n = (int)(seconds * MOT_RATE_HZ);
    for (int i = 0; i < n; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(t, &g, &a, &m);
        qimu_cf_update_f32(cf, &g, &a, use_mag ? &m : NULL);
        cft_advance(t);
        cr_assert_eq(qimu_cf_flags_f32(cf) & QIMU_CF_FLAG_AT_REST, 0,
                     "a steady rotation taken for rest at t = %.2f s", (double)i * CFT_DT);
        qimu_vec3_f32 b = qimu_cf_bias_f32(cf);
        double bn = sqrt((double)b.x * b.x + (double)b.y * b.y + (double)b.z * b.z);
        worst = bn > worst ? bn : worst;
    }
    return worst;
}

/* The case that used to fail: 36 deg/s about a tilted axis from the first sample (rest after
 * about 7 s, the bias taking up the rate). */
Test(cf_f32_motion, constant_rate_from_start_is_not_rest)
{
    for (int mode = 0; mode < 2; mode++) {
        qimu_cf_f32 cf;
        mot_make(&cf);
        mot_truth t = cft_at(0.0, 0.0, 0.0);
        t.q = qref_normalize((qref_quat){0.8, 0.2, -0.3, 0.45});
        t.w = (qref_vec){0.3, -0.2, 0.5};
        double worst = mot_run_steady(&cf, &t, 30.0, mode);
        cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S, "mode %d: |bias| reached %.3f deg/s", mode,
                     worst / MOT_DEG);
        double err = mode ? mot_err_deg(&cf, t.q) : mot_incl_deg(&cf, t.q);
        cr_assert_lt(err, MOT_TRACK_TOL_DEG, "mode %d: %.3f deg", mode, err);
    }
}

/* A slow turn below the bias limit about a horizontal axis from the first sample: the
 * accelerometer moves in the sensor frame, so it is not rest. */
Test(cf_f32_motion, slow_tumble_from_start_is_not_rest)
{
    qimu_cf_f32 cf;
    mot_make(&cf);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(0.0, 0.0, 1.0, 0.4);
    t.w = (qref_vec){10.0 * MOT_DEG, 0.0, 0.0};
    double worst = mot_run_steady(&cf, &t, 30.0, 0);
    cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S, "|bias| reached %.3f deg/s", worst / MOT_DEG);
}

/* A turntable: after a rest (bias known), a steady 10 deg/s turn about the vertical, where the
 * accelerometer does not move at all; the rate differs from the known bias, so not rest. */
Test(cf_f32_motion, turntable_after_rest_is_not_rest)
{
    qimu_cf_f32 cf;
    mot_make(&cf);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(1.0, 0.0, 0.0, 0.2);
    t.w = (qref_vec){0.0, 0.0, 0.0};
    for (int i = 0; i < 500; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        qimu_cf_update_f32(&cf, &g, &a, NULL);
    }
    cr_assert(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    /* 10 deg/s about the earth vertical, in body axes. */
    qref_vec up = qref_rotate(qref_conj(t.q), (qref_vec){0.0, 0.0, 1.0});
    t.w = (qref_vec){10.0 * MOT_DEG * up.x, 10.0 * MOT_DEG * up.y, 10.0 * MOT_DEG * up.z};
    double worst = mot_run_steady(&cf, &t, 30.0, 0);
    cr_assert_lt(worst, MOT_BIAS_TOL_RAD_S, "|bias| reached %.3f deg/s", worst / MOT_DEG);
    cr_assert_lt(mot_incl_deg(&cf, t.q), MOT_TRACK_TOL_DEG);
}

/* Magnetometer at 10 Hz (configured), gyro at 100 Hz, at rest, heading 10 deg off after the
 * start-up: the heading converges with tau_mag_s, not ten times slower. */
Test(cf_f32_motion, slow_magnetometer_heading_converges_with_tau_mag)
{
    qimu_cf_f32 cf;
    mot_make_mag(&cf, 10.0f);
    mot_truth t = cft_at(0.0, 0.0, 0.0);
    t.q = qref_axis_angle(0.0, 1.0, 0.0, 0.3);
    t.w = (qref_vec){0.0, 0.0, 0.0};
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int i = 0; i < 200; i++) { /* past the 1 s start-up */
        qimu_cf_update_f32(&cf, &g, &a, (i % 10 == 0) ? &m : NULL);
    }
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    cr_assert_lt(mot_err_deg(&cf, t.q), 0.05);
    /* Turn the estimate 10 deg about the vertical, then let the magnetometer pull it back. */
    qimu_cf_set_heading_f32(&cf, qimu_cf_heading_f32(&cf) + (float)(10.0 * MOT_DEG));
    cr_assert_gt(mot_err_deg(&cf, t.q), 9.9);
    for (int i = 0; i < 900; i++) {
        qimu_cf_update_f32(&cf, &g, &a, (i % 10 == 0) ? &m : NULL);
    }
    double left = mot_err_deg(&cf, t.q);
    cr_assert(left > MOT_HEADING_LEFT_MIN_DEG && left < MOT_HEADING_LEFT_MAX_DEG,
              "heading left after tau_mag: %.2f deg", left);
}

/* mag_rate_hz: negative or NaN is rejected, as is a rate too slow for the heading gain
 * (below 2 / tau_mag_s); at or above the gyro rate it means one with every sample. */
Test(cf_f32_motion, mag_rate_config_is_checked)
{
    qimu_cf_f32 cf;
    qimu_cf_config_f32 cfg;
    const float bad[3] = {-1.0f, NAN, 0.1f};
    for (int i = 0; i < 3; i++) {
        qimu_cf_config_default_f32(&cfg);
        cfg.mag_rate_hz = bad[i];
        cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_BAD_CONFIG, "mag_rate_hz %g",
                     (double)bad[i]);
    }
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_rate_hz = 400.0f;
    cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_OK);
}
