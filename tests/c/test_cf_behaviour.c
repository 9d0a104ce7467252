/* SPDX-License-Identifier: MIT */
/*
 * Behaviour tests of the complementary filter, written once and run on both arithmetics
 * through cf_adapter.h: each CF_BOTH(name) body is the test cf_f32/name on the float filter and
 * cf_q30/name on the fixed-point one, on the same synthetic, noise-free readings of a known
 * motion in double precision (cf_truth_f64.h): initialization, tracking, rest and bias, each
 * disturbance case, each flag, skipped samples, time steps, frames, alignment, outputs.
 * Each tolerance is a pair of named constants, one per arithmetic, picked by the *_TOL(k) macro
 * beside it. What only one arithmetic has (float NaN inputs, the fixed-point formats' limits,
 * the trace tests) is in test_cf_f32.c and test_cf_q30.c.
 */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "cf_adapter.h"
#include "cf_truth_f64.h"
#include "qimu/quat_f32.h"
#include "quat_ref_f64.h"

#define DEG   CFA_DEG
#define CF_G  CFT_G
#define CF_DT CFT_DT

/* One test body, registered as cf_f32/name and cf_q30/name; k is the arithmetic. */
#define CF_BOTH(name) CFA_TEST_BOTH(cf_f32, cf_q30, name)

/* ---- tolerances, per arithmetic ---- */

/* Orientation error after an exact initialization [deg]: float rounding only (f32), Q2.30 and
 * input rounding (q30). */
#define CF_INIT_TOL_F32_DEG 0.01
#define CF_INIT_TOL_Q30_DEG 0.01
#define CF_INIT_TOL_DEG(k)  CFA_PICK(k, CF_INIT_TOL_F32_DEG, CF_INIT_TOL_Q30_DEG)
/* Tracking error on noise-free rotation at up to 90 deg/s [deg]. */
#define CF_TRACK_TOL_F32_DEG 0.05
#define CF_TRACK_TOL_Q30_DEG 0.05
#define CF_TRACK_TOL_DEG(k)  CFA_PICK(k, CF_TRACK_TOL_F32_DEG, CF_TRACK_TOL_Q30_DEG)
/* | |q| - 1 | of the state [1]: the documented 1e-5 (f32); a few LSB of Q2.30 (q30). */
#define CF_NORM_TOL_F32 1e-5
#define CF_NORM_TOL_Q30 1e-8
#define CF_NORM_TOL(k)  CFA_PICK(k, CF_NORM_TOL_F32, CF_NORM_TOL_Q30)
/* A shock of 1 g on the first sample puts the estimate at least this far off [deg], and the
 * start-up phase brings it back within CF_STARTUP_TOL after 1.1 s [deg]. */
#define CF_SHOCK_FIRST_MIN_DEG 20.0
#define CF_STARTUP_TOL_F32_DEG 1.0
#define CF_STARTUP_TOL_Q30_DEG 1.0
#define CF_STARTUP_TOL_DEG(k)  CFA_PICK(k, CF_STARTUP_TOL_F32_DEG, CF_STARTUP_TOL_Q30_DEG)
/* Bias error after a 15 s rest [rad/s] (rest after 1.5 s, then the mean of the rest phase). */
#define CF_BIAS_TOL_F32_RAD_S (0.01 * DEG)
#define CF_BIAS_TOL_Q30_RAD_S (0.01 * DEG)
#define CF_BIAS_TOL_RAD_S(k)  CFA_PICK(k, CF_BIAS_TOL_F32_RAD_S, CF_BIAS_TOL_Q30_RAD_S)
/* Short rests after turns: the bias error after each (measured 0.013-0.025 deg/s on f32) stays
 * below half the error of a mean restarted at each rest (0.068 deg/s). */
#define CF_SHORT_REST_TOL_F32_RAD_S (0.034 * DEG)
#define CF_SHORT_REST_TOL_Q30_RAD_S (0.034 * DEG)
#define CF_SHORT_REST_TOL_RAD_S(k)                                                                 \
    CFA_PICK(k, CF_SHORT_REST_TOL_F32_RAD_S, CF_SHORT_REST_TOL_Q30_RAD_S)
/* The error of a mean restarted at each short rest [rad/s], and the offset the estimate starts
 * from in the second short-rest test [rad/s]: after the last rest the error is below
 * CF_SHORT_REST_PULL of it. */
#define CF_SHORT_REST_RESTARTED_RAD_S (0.068 * DEG)
#define CF_SHORT_REST_OFFSET_RAD_S    (0.05 * DEG)
#define CF_SHORT_REST_PULL_F32        0.9
#define CF_SHORT_REST_PULL_Q30        0.9
#define CF_SHORT_REST_PULL(k)         CFA_PICK(k, CF_SHORT_REST_PULL_F32, CF_SHORT_REST_PULL_Q30)
/* Horizontal gyro bias of 0.01 rad/s learned in motion within this after 600 s [rad/s]. */
#define CF_MOTION_BIAS_TOL_F32_RAD_S 0.002
#define CF_MOTION_BIAS_TOL_Q30_RAD_S 0.002
#define CF_MOTION_BIAS_TOL_RAD_S(k)                                                                \
    CFA_PICK(k, CF_MOTION_BIAS_TOL_F32_RAD_S, CF_MOTION_BIAS_TOL_Q30_RAD_S)
/* A bias set by the caller reads back within this [rad/s]: float (f32); the Q2.30 state read
 * out in Q7.25, an LSB of 3e-8 (q30). */
#define CF_BIAS_SET_TOL_F32_RAD_S 1e-9
#define CF_BIAS_SET_TOL_Q30_RAD_S 1e-7
#define CF_BIAS_SET_TOL_RAD_S(k)  CFA_PICK(k, CF_BIAS_SET_TOL_F32_RAD_S, CF_BIAS_SET_TOL_Q30_RAD_S)
/* Tilt caused by a 0.3 g sustained horizontal acceleration for 4 s [deg]: the correction runs
 * until the low-passed innovation crosses the 10 deg threshold (measured 2.98 deg on f32);
 * without the rejection the estimate follows the apparent vertical towards 16.7 deg, beyond
 * CF_SUSTAINED_TILT_UNREJECTED_MIN. */
#define CF_SUSTAINED_TILT_TOL_F32_DEG 3.5
#define CF_SUSTAINED_TILT_TOL_Q30_DEG 3.5
#define CF_SUSTAINED_TILT_TOL_DEG(k)                                                               \
    CFA_PICK(k, CF_SUSTAINED_TILT_TOL_F32_DEG, CF_SUSTAINED_TILT_TOL_Q30_DEG)
#define CF_SUSTAINED_TILT_UNREJECTED_MIN_DEG 10.0
/* After the disturbance or a forced recovery the estimate is back within this [deg]. */
#define CF_RECOVER_TOL_F32_DEG 0.5
#define CF_RECOVER_TOL_Q30_DEG 0.5
#define CF_RECOVER_TOL_DEG(k)  CFA_PICK(k, CF_RECOVER_TOL_F32_DEG, CF_RECOVER_TOL_Q30_DEG)
/* Inclination after 10 s of +-5 g taps [deg]. */
#define CF_TAP_TILT_TOL_F32_DEG 0.5
#define CF_TAP_TILT_TOL_Q30_DEG 0.5
#define CF_TAP_TILT_TOL_DEG(k)  CFA_PICK(k, CF_TAP_TILT_TOL_F32_DEG, CF_TAP_TILT_TOL_Q30_DEG)
/* Magnetic disturbance: the error before it [deg] and the heading held through 5 s of it
 * [deg]. */
#define CF_MAG_BEFORE_TOL_F32_DEG 0.01
#define CF_MAG_BEFORE_TOL_Q30_DEG 0.01
#define CF_MAG_BEFORE_TOL_DEG(k)  CFA_PICK(k, CF_MAG_BEFORE_TOL_F32_DEG, CF_MAG_BEFORE_TOL_Q30_DEG)
#define CF_MAG_HOLD_TOL_F32_DEG   0.2
#define CF_MAG_HOLD_TOL_Q30_DEG   0.2
#define CF_MAG_HOLD_TOL_DEG(k)    CFA_PICK(k, CF_MAG_HOLD_TOL_F32_DEG, CF_MAG_HOLD_TOL_Q30_DEG)
/* An accepted disturbed field turns the heading (by more than CF_MAG_FOLLOWED_MIN [deg]) but
 * leaves the inclination within this [deg]. */
#define CF_MAG_TILT_TOL_F32_DEG 0.01
#define CF_MAG_TILT_TOL_Q30_DEG 0.01
#define CF_MAG_TILT_TOL_DEG(k)  CFA_PICK(k, CF_MAG_TILT_TOL_F32_DEG, CF_MAG_TILT_TOL_Q30_DEG)
#define CF_MAG_FOLLOWED_MIN_DEG 10.0
/* A clipped 0.5 s spin leaves the estimate at least CF_CLIPPED_SPIN_MIN off [deg] without the
 * re-convergence; the start-up gains, on from the first clipped sample, bring it within
 * CF_OVERRANGE_RECOVER_TOL 0.9 s after the spin while the hand still turns [deg]. */
#define CF_CLIPPED_SPIN_MIN_DEG          30.0
#define CF_OVERRANGE_RECOVER_TOL_F32_DEG 4.0
#define CF_OVERRANGE_RECOVER_TOL_Q30_DEG 4.0
#define CF_OVERRANGE_RECOVER_TOL_DEG(k)                                                            \
    CFA_PICK(k, CF_OVERRANGE_RECOVER_TOL_F32_DEG, CF_OVERRANGE_RECOVER_TOL_Q30_DEG)
/* One over-range sample (10 ms at 9.9 rad/s), a gap, skipped samples: back within this [deg]. */
#define CF_SKIP_RECOVER_TOL_F32_DEG 1.0
#define CF_SKIP_RECOVER_TOL_Q30_DEG 1.0
#define CF_SKIP_RECOVER_TOL_DEG(k)                                                                 \
    CFA_PICK(k, CF_SKIP_RECOVER_TOL_F32_DEG, CF_SKIP_RECOVER_TOL_Q30_DEG)
/* A long time step (0.4 s of a fast tumble as one step) leaves the inclination at least
 * CF_LONG_STEP_OFF_MIN off [deg]; 1 s of the start-up phase after it brings it within
 * CF_LONG_STEP_RECOVER_TOL [deg]. */
#define CF_LONG_STEP_OFF_MIN_DEG         5.0
#define CF_LONG_STEP_RECOVER_TOL_F32_DEG 1.0
#define CF_LONG_STEP_RECOVER_TOL_Q30_DEG 1.0
#define CF_LONG_STEP_RECOVER_TOL_DEG(k)                                                            \
    CFA_PICK(k, CF_LONG_STEP_RECOVER_TOL_F32_DEG, CF_LONG_STEP_RECOVER_TOL_Q30_DEG)
/* After a gap the first sample re-initializes the estimate to within this [deg]. */
#define CF_GAP_INIT_TOL_F32_DEG 0.01
#define CF_GAP_INIT_TOL_Q30_DEG 0.01
#define CF_GAP_INIT_TOL_DEG(k)  CFA_PICK(k, CF_GAP_INIT_TOL_F32_DEG, CF_GAP_INIT_TOL_Q30_DEG)
/* Per-sample dt at 3/4 of the configured rate vs a filter configured at that rate, after 20 s
 * of rotation [deg]: the rescaled gains differ only in their rounding (15 bits on q30). */
#define CF_DT_SCALE_TOL_F32_DEG 0.01
#define CF_DT_SCALE_TOL_Q30_DEG 0.01
#define CF_DT_SCALE_TOL_DEG(k)  CFA_PICK(k, CF_DT_SCALE_TOL_F32_DEG, CF_DT_SCALE_TOL_Q30_DEG)
/* A time step far beyond the series range (half-angle 1.5 rad) is integrated by halving and
 * doubling the series; per step the error stays far below this [deg] (truncation 1e-8 rad
 * times 2^3, plus rounding). */
#define CF_LARGE_STEP_TOL_F32_DEG 0.001
#define CF_LARGE_STEP_TOL_Q30_DEG 0.001
#define CF_LARGE_STEP_TOL_DEG(k)  CFA_PICK(k, CF_LARGE_STEP_TOL_F32_DEG, CF_LARGE_STEP_TOL_Q30_DEG)
/* Heading the same in every earth frame, and NED yaw equal to it [rad]. */
#define CF_FRAME_HEADING_TOL_F32_RAD 1e-4
#define CF_FRAME_HEADING_TOL_Q30_RAD 1e-4
#define CF_FRAME_HEADING_TOL_RAD(k)                                                                \
    CFA_PICK(k, CF_FRAME_HEADING_TOL_F32_RAD, CF_FRAME_HEADING_TOL_Q30_RAD)
/* At rest the linear acceleration of the reading is zero, |x| + |y| + |z| [m/s^2]. */
#define CF_REST_LIN_TOL_F32_M_S2 0.01
#define CF_REST_LIN_TOL_Q30_M_S2 0.01
#define CF_REST_LIN_TOL_M_S2(k)  CFA_PICK(k, CF_REST_LIN_TOL_F32_M_S2, CF_REST_LIN_TOL_Q30_M_S2)
/* The filter's Euler angles vs qimu_quat_to_euler_zyx_f32() of its quaternion, summed [rad]. */
#define CF_EULER_CONV_TOL_F32_RAD 1e-5
#define CF_EULER_CONV_TOL_Q30_RAD 1e-5
#define CF_EULER_CONV_TOL_RAD(k)  CFA_PICK(k, CF_EULER_CONV_TOL_F32_RAD, CF_EULER_CONV_TOL_Q30_RAD)
/* The body axes mapped by an alignment quaternion [1]. */
#define CF_ALIGN_AXIS_TOL 1e-6
/* Outputs of a set orientation: Euler angles and heading [rad], heading set and read back
 * [rad], the matrix [1], gravity, linear and earth-frame acceleration [m/s^2]. */
#define CF_EULER_TOL_F32_RAD       1e-5
#define CF_EULER_TOL_Q30_RAD       1e-5
#define CF_EULER_TOL_RAD(k)        CFA_PICK(k, CF_EULER_TOL_F32_RAD, CF_EULER_TOL_Q30_RAD)
#define CF_HEADING_SET_TOL_F32_RAD 1e-5
#define CF_HEADING_SET_TOL_Q30_RAD 1e-6
#define CF_HEADING_SET_TOL_RAD(k)                                                                  \
    CFA_PICK(k, CF_HEADING_SET_TOL_F32_RAD, CF_HEADING_SET_TOL_Q30_RAD)
#define CF_MATRIX_TOL_F32 1e-6
#define CF_MATRIX_TOL_Q30 1e-6
#define CF_MATRIX_TOL(k)  CFA_PICK(k, CF_MATRIX_TOL_F32, CF_MATRIX_TOL_Q30)
/* The accelerations are Q16.16 on q30, an LSB of 1.5e-5 m/s^2, more than the float filter's
 * 1e-5: two LSB there (measured up to one: 1.32e-5 for gravity z, 1.53e-5 for earth z). */
#define CF_ACCEL_OUT_TOL_F32_M_S2 1e-5
#define CF_ACCEL_OUT_TOL_Q30_M_S2 (2.0 / 65536.0)
#define CF_ACCEL_OUT_TOL_M_S2(k)  CFA_PICK(k, CF_ACCEL_OUT_TOL_F32_M_S2, CF_ACCEL_OUT_TOL_Q30_M_S2)
/* Gimbal lock: pitch and yaw [rad] (the angle moves into yaw), roll [rad]. */
#define CF_LOCK_TOL_F32_RAD      1e-3
#define CF_LOCK_TOL_Q30_RAD      1e-3
#define CF_LOCK_TOL_RAD(k)       CFA_PICK(k, CF_LOCK_TOL_F32_RAD, CF_LOCK_TOL_Q30_RAD)
#define CF_LOCK_ROLL_TOL_F32_RAD 1e-6
#define CF_LOCK_ROLL_TOL_Q30_RAD 1e-6
#define CF_LOCK_ROLL_TOL_RAD(k)  CFA_PICK(k, CF_LOCK_ROLL_TOL_F32_RAD, CF_LOCK_ROLL_TOL_Q30_RAD)

/* The default configuration. */
static qimu_cf_config_f32 cf_defaults(void)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    return cfg;
}

/* n samples of the truth t, 9D (cfa_step). */
static void cf_run(cfa_filter *cf, cft_truth *t, int n)
{
    for (int i = 0; i < n; i++) {
        cfa_step(cf, t, 1);
    }
}

/* A filter of arithmetic k (cfg, or the defaults for NULL) settled for 3 s, 9D, at rest in the
 * pose of Euler ZYX angles yaw, pitch, roll [rad]; returns that truth. */
static cft_truth cf_settled(cfa_filter *cf, cfa_kind k, qimu_cf_config_f32 *cfg, double yaw,
                            double pitch, double roll)
{
    cft_truth t = cft_at(yaw, pitch, roll);
    cfa_make(cf, k, cfg);
    cf_run(cf, &t, 300);
    return t;
}

/* ---- configuration ---- */

CF_BOTH(bad_config_is_rejected_and_leaves_object)
{
    /* The whole wrapper is compared: the filter object and, for q30, the output of
     * qimu_cf_config_to_q30(), which refuses each of these configs itself. */
    cfa_filter cf;
    qimu_cf_config_f32 cfg;
    memset(&cf, 0x5A, sizeof cf);
    unsigned char before[sizeof cf];
    memcpy(before, &cf, sizeof cf);
    float *fields[] = {&cfg.sample_rate_hz, &cfg.tau_accel_s, &cfg.tau_mag_s,       &cfg.startup_s,
                       &cfg.rest_tau_s,     &cfg.max_gap_s,   &cfg.bias_limit_rad_s};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        qimu_cf_config_default_f32(&cfg);
        *fields[i] = -1.0f;
        cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_BAD_CONFIG, "field %zu", i);
        *fields[i] = NAN;
        cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_BAD_CONFIG, "field %zu", i);
    }
    qimu_cf_config_default_f32(&cfg);
    cfg.alignment.w = 2.0f;
    cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_BAD_CONFIG);
    qimu_cf_config_default_f32(&cfg);
    cfg.earth_frame = (qimu_earth_frame)7;
    cr_assert_eq(cfa_init(&cf, k, &cfg), QIMU_CF_BAD_CONFIG);
    cr_assert(memcmp(before, &cf, sizeof cf) == 0);
}

/* ---- initialization and tracking ---- */

CF_BOTH(init_from_first_sample_6d_tilt_and_9d_heading)
{
    qref_rng rng = {7};
    for (int i = 0; i < 50; i++) {
        double yaw = qref_uniform(&rng, -M_PI, M_PI), pitch = qref_uniform(&rng, -1.4, 1.4);
        double roll = qref_uniform(&rng, -M_PI, M_PI);
        cft_truth t = cft_at(yaw, pitch, roll);
        cfa_filter cf;
        cfa_make(&cf, k, NULL);
        cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING);
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        cfa_update(&cf, &g, &a, NULL);
        cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_INIT_TOL_DEG(k), "case %d", i);
        cfa_make(&cf, k, NULL);
        cfa_update(&cf, &g, &a, &m);
        cr_assert_lt(cfa_err_deg(&cf, t.q), CF_INIT_TOL_DEG(k), "case %d: %g deg", i,
                     cfa_err_deg(&cf, t.q));
        cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING);
    }
}

CF_BOTH(init_upside_down_accel_is_handled)
{
    cft_truth t = cft_at(0.3, 0.0, M_PI);
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cf_run(&cf, &t, 10);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_INIT_TOL_DEG(k), "%g deg", cfa_err_deg(&cf, t.q));
}

CF_BOTH(startup_converges_within_a_second)
{
    /* The first sample is a shock (45 deg off); afterwards the sensor reads the truth. */
    cft_truth t = cft_at(1.0, 0.2, -0.3);
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    qimu_vec3_f32 shock = {a.x + 9.8f, a.y, a.z};
    cfa_update(&cf, &g, &shock, &m);
    cr_assert_gt(cfa_err_deg(&cf, t.q), CF_SHOCK_FIRST_MIN_DEG);
    cf_run(&cf, &t, (int)(1.1 * CFT_RATE_HZ));
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_STARTUP_TOL_DEG(k), "%g deg after 1.1 s",
                 cfa_err_deg(&cf, t.q));
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
}

CF_BOTH(tracks_rotation_in_all_axes)
{
    cft_truth t = cft_at(0.2, 0.1, 0.0);
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    double worst = 0.0;
    for (int i = 0; i < 3000; i++) {
        double s = i * CF_DT;
        t.w.x = 1.5 * sin(0.7 * s);
        t.w.y = 1.2 * cos(0.5 * s);
        t.w.z = 0.8 * sin(0.3 * s + 1.0);
        cfa_step(&cf, &t, 1);
        double e = cfa_err_deg(&cf, t.q);
        worst = e > worst ? e : worst;
    }
    cr_assert_lt(worst, CF_TRACK_TOL_DEG(k), "worst %g deg", worst);
    cr_assert_lt(cfa_norm_err(&cf), CF_NORM_TOL(k), "%g", cfa_norm_err(&cf));
}

/* ---- rest and gyro bias ---- */

/* The sensor at rest in the pose of truth t, its gyro reading off by bias; n samples, 9D or
 * 6D. */
static void cf_rest_biased(cfa_filter *cf, cft_truth *t, qimu_vec3_f32 bias, int n, int use_mag)
{
    for (int i = 0; i < n; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(t, &g, &a, &m);
        g.x += bias.x;
        g.y += bias.y;
        g.z += bias.z;
        cfa_update(cf, &g, &a, use_mag ? &m : NULL);
    }
}

CF_BOTH(rest_detected_and_bias_estimated)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.5, 0.3, -0.2);
    const qimu_vec3_f32 bias = {0.02f, -0.015f, 0.01f}; /* about 1 deg/s */
    cf_rest_biased(&cf, &t, bias, 101, 1);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST, 0, "rest after 1 s");
    cf_rest_biased(&cf, &t, bias, 1500 - 101, 1);
    uint16_t f = cfa_flags(&cf);
    cr_assert(f & QIMU_CF_FLAG_AT_REST);
    cr_assert(f & QIMU_CF_FLAG_BIAS_VALID);
    qref_vec b = cfa_bias(&cf);
    cr_assert_lt(fabs(b.x - bias.x), CF_BIAS_TOL_RAD_S(k), "bx %g", b.x);
    cr_assert_lt(fabs(b.y - bias.y), CF_BIAS_TOL_RAD_S(k), "by %g", b.y);
    cr_assert_lt(fabs(b.z - bias.z), CF_BIAS_TOL_RAD_S(k), "bz %g", b.z);
    /* Motion ends the rest. */
    t.w.x = 0.5;
    cfa_step(&cf, &t, 1);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST, 0);
}

/* 10 s at rest with a gyro bias of 0.3 deg/s (the bias becomes valid), then a 30 s turn about
 * the vertical at rate_deg_s, 6D; returns the samples of the turn flagged AT_REST after its
 * first second, and the yaw bias at its end [rad/s] in *bz. */
static int cf_slow_turn(cfa_kind k, double rate_deg_s, double *bz)
{
    const double deg = M_PI / 180.0;
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.3, 0.1, -0.1);
    const qimu_vec3_f32 bias = {0.0f, 0.0f, (float)(0.3 * deg)};
    cf_rest_biased(&cf, &t, bias, 1000, 0);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    int rest_samples = 0;
    for (int i = 0; i < 3000; i++) {
        qimu_vec3_f32 g, a, m;
        /* a turn about earth up: the body rate is up in sensor axes times the rate */
        qref_vec up = qref_rotate(qref_conj(t.q), (qref_vec){0.0, 0.0, 1.0});
        t.w.x = rate_deg_s * deg * up.x;
        t.w.y = rate_deg_s * deg * up.y;
        t.w.z = rate_deg_s * deg * up.z;
        cft_sense(&t, &g, &a, &m);
        g.z += bias.z;
        cfa_update(&cf, &g, &a, NULL);
        rest_samples += (cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST) != 0 && i >= 100;
        cft_advance(&t);
    }
    *bz = cfa_bias(&cf).z - bias.z;
    return rest_samples;
}

/* Once the bias is valid, a steady slow turn is not rest. At 1.5 deg/s, beyond the rest
 * detector's band around a valid bias (0.61 rest_gyro, 1.22 deg/s): before that band the turn
 * was declared rest after 1.5 s and learned as bias (the yaw bias went to 1.8 deg/s). */
CF_BOTH(slow_turn_is_not_rest_once_the_bias_is_known)
{
    double bz;
    int rest_samples = cf_slow_turn(k, 1.5, &bz);
    cr_assert_eq(rest_samples, 0, "%d samples of the turn at rest", rest_samples);
    cr_assert_lt(fabs(bz), 0.1 * M_PI / 180.0, "yaw bias off by %g deg/s", bz * 180.0 / M_PI);
}

/* At 1.0 deg/s, within that band: further from the valid bias than a bias can drift in the time
 * since the last rest (docs/filter.md, "Slow turns"), so still not rest. Before that test, rest
 * was declared 1.5 s into the turn and the turn learned as bias (1.0 deg/s of yaw bias). */
CF_BOTH(slower_turn_is_not_rest_either)
{
    double bz;
    int rest_samples = cf_slow_turn(k, 1.0, &bz);
    cr_assert_eq(rest_samples, 0, "%d samples of the turn at rest", rest_samples);
    cr_assert_lt(fabs(bz), 0.1 * M_PI / 180.0, "yaw bias off by %g deg/s", bz * 180.0 / M_PI);
}

/* A real change of the bias between two rests is still learned: 10 s at rest (valid bias), 40 s
 * of turns during which the yaw bias steps by 0.5 deg/s (a warm-up, say), then 10 s at rest: in
 * 40 s a bias may drift by 0.8 deg/s (BIAS_DRIFT_RAD_S2), so the rest takes the new one. */
#define CF_BIAS_STEP_DEG_S 0.5
CF_BOTH(bias_change_between_rests_is_learned)
{
    const double deg = M_PI / 180.0;
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.3, 0.1, -0.1);
    qimu_vec3_f32 bias = {0.01f, -0.005f, (float)(0.3 * deg)};
    cf_rest_biased(&cf, &t, bias, 1000, 0);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    bias.z += (float)(CF_BIAS_STEP_DEG_S * deg);
    for (int i = 0; i < 4000; i++) {
        double s = i * CF_DT; /* 4 s turns about x, y, z in turn, sin^2 rate, 0.5 rad/s */
        double w = 0.5 * pow(sin(M_PI * fmod(s, 4.0) / 4.0), 2.0);
        int axis = (int)(s / 4.0) % 3;
        t.w.x = axis == 0 ? w : 0.0;
        t.w.y = axis == 1 ? w : 0.0;
        t.w.z = axis == 2 ? w : 0.0;
        cf_rest_biased(&cf, &t, bias, 1, 0);
        cft_advance(&t);
    }
    t.w.x = t.w.y = t.w.z = 0.0;
    cf_rest_biased(&cf, &t, bias, 1000, 0);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST);
    qref_vec b = cfa_bias(&cf);
    cr_assert_lt(fabs(b.z - bias.z), 0.05 * deg, "yaw bias off by %g deg/s", (b.z - bias.z) / deg);
}

/* A long rest makes the bias valid (then the estimate is moved by offset_x [rad/s] about x);
 * then four smooth turns (rate sin^2 up and down, as a hand stops), each followed by a 2.5 s
 * rest. err[k]: the bias error at the last sample of short rest k [rad/s]. */
static void cf_short_rests(cfa_kind k, double offset_x, double err[4])
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.2, 0.1, -0.3);
    const qimu_vec3_f32 bias = {0.02f, -0.015f, 0.01f};
    const qref_vec bias_d = qref_vec_from_f32(bias);
    int rests = 0;
    for (int i = 0; i < 1500 + 4 * 550; i++) {
        double s = (i - 1500) % 550 * CF_DT; /* 3 s turn, then 2.5 s still */
        double w = i >= 1500 && s < 3.0 ? 0.5 * pow(sin(M_PI * s / 3.0), 2.0) : 0.0;
        int axis = (i - 1500) / 550 % 3;
        t.w.x = axis == 0 ? w : 0.0;
        t.w.y = axis == 1 ? w : 0.0;
        t.w.z = axis == 2 ? w : 0.0;
        cf_rest_biased(&cf, &t, bias, 1, 0);
        cft_advance(&t);
        if (i == 1499) {
            cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
            cr_assert_lt(cfa_bias_err(&cf, bias_d), CF_BIAS_TOL_RAD_S(k));
            qref_vec b = cfa_bias(&cf);
            b.x += offset_x;
            cfa_set_bias(&cf, b);
        }
        if (i > 1500 && (i - 1500) % 550 == 549) { /* the last sample of a short rest */
            cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST, "rest %d declared", rests);
            err[rests++] = cfa_bias_err(&cf, bias_d);
        }
    }
    cr_assert_eq(rests, 4);
}

CF_BOTH(short_rest_refines_a_valid_bias)
{
    /* Rest is declared near the end of each short rest, while the detector's low-pass still
     * carries the end of the turn: restarting the mean there would replace a good estimate by
     * half a second of that low-pass (0.068 deg/s after each rest). Continuing the mean keeps
     * the error after each short rest at 0.013-0.025 deg/s on f32 (the motion between the
     * rests moves it too). */
    double err[4];
    cf_short_rests(k, 0.0, err);
    for (int r = 0; r < 4; r++) {
        cr_assert_lt(err[r], CF_SHORT_REST_TOL_RAD_S(k), "after short rest %d: %g deg/s", r,
                     err[r] / DEG);
    }
}

CF_BOTH(short_rest_moves_an_offset_bias_towards_the_truth)
{
    /* The same, from an estimate 0.05 deg/s off (inside the window in which the low-pass
     * confirms it, rest_gyro / 16 = 0.125 deg/s): the short rests pull it towards the true
     * bias rather than hold it (an estimate held at rest stays 0.05 deg/s off, and the turns
     * move it too), and it stays better than a restarted mean's 0.068 deg/s. Measured on f32
     * after the four rests: 0.051, 0.043, 0.034, 0.038 deg/s. */
    double err[4];
    cf_short_rests(k, CF_SHORT_REST_OFFSET_RAD_S, err);
    cr_assert_lt(err[3], CF_SHORT_REST_PULL(k) * CF_SHORT_REST_OFFSET_RAD_S,
                 "after the last rest: %g deg/s", err[3] / DEG);
    for (int r = 0; r < 4; r++) {
        cr_assert_lt(err[r], CF_SHORT_REST_RESTARTED_RAD_S, "after short rest %d: %g deg/s", r,
                     err[r] / DEG);
    }
}

CF_BOTH(bias_in_motion_reduces_drift)
{
    /* Slow rotation about the vertical with a horizontal gyro bias: the tilt correction's
     * integral learns it without any rest. */
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.0, 0.0, 0.0);
    const qimu_vec3_f32 bias = {0.01f, 0.0f, 0.0f};
    for (int i = 0; i < 60000; i++) {
        t.w.z = 0.3 * sin(i * CF_DT * 0.2);
        cf_rest_biased(&cf, &t, bias, 1, 0);
        cft_advance(&t);
    }
    qref_vec b = cfa_bias(&cf);
    cr_assert_lt(fabs(b.x - 0.01), CF_MOTION_BIAS_TOL_RAD_S(k), "bx %g", b.x);
}

CF_BOTH(bias_is_readable_writable_and_limited)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.bias_limit_rad_s = 0.05f;
    cfa_filter cf;
    cfa_make(&cf, k, &cfg);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID, 0);
    qref_vec b = {0.01, -0.2, 0.03};
    cfa_set_bias(&cf, b);
    qref_vec r = cfa_bias(&cf);
    cr_assert_lt(fabs(r.x - 0.01f), CF_BIAS_SET_TOL_RAD_S(k), "%.10g", r.x);
    cr_assert_lt(fabs(r.y + 0.05f), CF_BIAS_SET_TOL_RAD_S(k), "limited: %.10g", r.y);
    cr_assert_lt(fabs(r.z - 0.03f), CF_BIAS_SET_TOL_RAD_S(k), "%.10g", r.z);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    /* A huge constant gyro offset at "rest" cannot push the estimate beyond the limit. */
    cft_truth t = cft_at(0.0, 0.0, 0.0);
    for (int i = 0; i < 2000; i++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.z = 0.2f;
        cfa_update(&cf, &g, &a, NULL);
        cr_assert_leq(fabs(cfa_bias(&cf).z), 0.05f);
    }
    /* The default limit (bias_limit_rad_s 0.349) holds a set bias of 1 rad/s. */
    cfa_make(&cf, k, NULL);
    qref_vec big = {0.01, -1.0, 0.0};
    qimu_cf_config_default_f32(&cfg);
    cfa_set_bias(&cf, big);
    r = cfa_bias(&cf);
    cr_assert_lt(fabs(r.x - 0.01f), CF_BIAS_SET_TOL_RAD_S(k), "%.10g", r.x);
    cr_assert_lt(fabs(r.y + cfg.bias_limit_rad_s), CF_BIAS_SET_TOL_RAD_S(k), "limited: %.10g", r.y);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
}

/* ---- acceleration and magnetic disturbances ---- */

CF_BOTH(sustained_acceleration_without_rejection_tilts)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.accel_reject_rad = 2.0f;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 0.4, 0.0, 0.0);
    t.lin.y = 0.3 * CF_G;
    cf_run(&cf, &t, 400);
    cr_assert_gt(cfa_incl_deg(&cf, t.q), CF_SUSTAINED_TILT_UNREJECTED_MIN_DEG, "%g deg",
                 cfa_incl_deg(&cf, t.q));
}

CF_BOTH(sustained_acceleration_tilt_bounded_and_never_locks_out)
{
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, NULL, 0.4, 0.0, 0.0);
    /* 0.3 g forward for 4 s (a braking car): rejected, tilt held. */
    t.lin.y = 0.3 * CF_G;
    int rejected = 0;
    for (int i = 0; i < 400; i++) {
        cfa_step(&cf, &t, 1);
        rejected |= (cfa_flags(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    }
    cr_assert(rejected);
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_SUSTAINED_TILT_TOL_DEG(k), "%g deg",
                 cfa_incl_deg(&cf, t.q));
    t.lin.y = 0.0;
    cf_run(&cf, &t, 1000);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED, 0);
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_RECOVER_TOL_DEG(k));

    /* A genuine 30 deg tilt error (set by hand) is corrected after accel_recovery_s. */
    cfa_set_quat(&cf, qref_mul(qref_axis_angle(1, 0, 0, 30 * DEG), t.q));
    cf_run(&cf, &t, 450);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED);
    cf_run(&cf, &t, 3000);
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_RECOVER_TOL_DEG(k), "%g deg", cfa_incl_deg(&cf, t.q));
}

CF_BOTH(shocks_do_not_tilt)
{
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, NULL, 0.0, 0.2, 0.1);
    /* Taps: +5 g then -5 g horizontal over 20 ms, once a second (zero net velocity). */
    for (int i = 0; i < 1000; i++) {
        int ph = i % 100;
        t.lin.x = ph < 1 ? 5.0 * CF_G : (ph < 2 ? -5.0 * CF_G : 0.0);
        cfa_step(&cf, &t, 1);
    }
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_TAP_TILT_TOL_DEG(k), "%g deg", cfa_incl_deg(&cf, t.q));
}

CF_BOTH(magnetic_disturbance_rejected_then_relearned)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.mag_reject_max_s = 10.0f;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 1.0, 0.1, 0.0);
    /* A magnet: +30 uT east. Heading must hold. */
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_MAG_BEFORE_TOL_DEG(k), "before: %g deg",
                 cfa_err_deg(&cf, t.q));
    t.mdist.x = 30.0;
    for (int i = 0; i < 500; i++) {
        t.w.z = 0.2 * cos(i * CF_DT);
        cfa_step(&cf, &t, 1);
        cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_MAG_REJECTED, "sample %d", i);
    }
    t.w.z = 0.0;
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_MAG_HOLD_TOL_DEG(k), "%g deg", cfa_err_deg(&cf, t.q));
    /* It stays: after mag_reject_max_s the new field is the reference. */
    int relearned = 0;
    for (int i = 0; i < 600; i++) {
        cfa_step(&cf, &t, 1);
        relearned |= (cfa_flags(&cf) & QIMU_CF_FLAG_MAG_RELEARNED) != 0;
    }
    cr_assert(relearned);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_MAG_REJECTED, 0);
}

/* A disturbed field that mag_tol accepts (never rejected) turns the heading, never the tilt. */
static void cf_mag_cannot_tilt(cfa_kind k, float mag_tol, double dist_up_ut)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.mag_tol = mag_tol;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 0.0, 0.3, 0.2);
    t.mdist.x = 25.0;
    t.mdist.z = dist_up_ut;
    for (int i = 0; i < 3000; i++) {
        cfa_step(&cf, &t, 1);
        cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_MAG_REJECTED, 0, "mag_tol %g, sample %d",
                     (double)mag_tol, i);
    }
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_MAG_TILT_TOL_DEG(k), "mag_tol %g: %g deg",
                 (double)mag_tol, cfa_incl_deg(&cf, t.q));
    cr_assert_gt(cfa_err_deg(&cf, t.q), CF_MAG_FOLLOWED_MIN_DEG,
                 "mag_tol %g: the heading did follow the field", (double)mag_tol);
}

CF_BOTH(magnetometer_cannot_tilt)
{
    /* mag_tol 1.9 accepts (almost) anything and is within the fixed-point limit (mag_tol < 2);
     * the float filter also takes mag_tol 100 and a larger field. */
    cf_mag_cannot_tilt(k, 1.9f, 30.0);
    if (k == CFA_F32) {
        cf_mag_cannot_tilt(k, 100.0f, 60.0);
    }
}

CF_BOTH(mag_dropout_holds_heading_on_gyro)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(-2.0, 0.0, 0.3);
    for (int i = 0; i < 2000; i++) {
        t.w.z = 0.5 * sin(i * CF_DT);
        cfa_step(&cf, &t, (i % 10) == 0 && i < 500); /* mag at 10 Hz, then gone */
    }
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_TRACK_TOL_DEG(k), "%g deg", cfa_err_deg(&cf, t.q));
}

/* ---- over-range, skipped samples, gaps, time steps ---- */

/* One sample of a turn about sensor x at rate_x [rad/s], the gyro reading at most clip_x of it
 * [rad/s]; returns the flags. */
static uint16_t cf_clipped_step(cfa_filter *cf, cft_truth *t, double rate_x, double clip_x)
{
    qimu_vec3_f32 g, a, m;
    t->w.x = rate_x;
    cft_sense(t, &g, &a, &m);
    g.x = (float)fmin(rate_x, clip_x);
    cfa_update(cf, &g, &a, &m);
    cft_advance(t);
    return cfa_flags(cf);
}

CF_BOTH(gyro_overrange_flagged_and_recovers_fast)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.gyro_range_rad_s = 4.0f;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 0.0, 0.0, 0.0);
    /* 0.5 s spin at 8 rad/s that the gyro clips to 4 rad/s, about the sensor itself: the
     * accelerometer reads gravity alone, and the start-up phase re-converges from the first
     * clipped sample on. */
    for (int i = 0; i < 50; i++) {
        uint16_t f = cf_clipped_step(&cf, &t, 8.0, 4.0);
        cr_assert(f & QIMU_CF_FLAG_GYRO_OVERRANGE);
        cr_assert(f & QIMU_CF_FLAG_INITIALIZING, "re-converging at once");
    }
    /* The hand still turns, within the range: the estimate is back long before it stops. */
    t.w.x = 2.0;
    cf_run(&cf, &t, 90);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_GYRO_OVERRANGE, "carried through the start-up");
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_OVERRANGE_RECOVER_TOL_DEG(k), "%g deg 0.9 s after",
                 cfa_err_deg(&cf, t.q));
    t.w.x = 0.0;
    cf_run(&cf, &t, 100);
    cr_assert_eq(cfa_flags(&cf) & (QIMU_CF_FLAG_GYRO_OVERRANGE | QIMU_CF_FLAG_INITIALIZING), 0);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_SKIP_RECOVER_TOL_DEG(k), "%g deg 1.7 s after",
                 cfa_err_deg(&cf, t.q));
}

/* A swing at a lever arm: the accelerometer reads a centripetal force beside gravity through
 * the clipped spin and after it. The re-convergence skips those samples (flagged
 * ACCEL_REJECTED; they do not count towards startup_s), so the tilt is not pulled towards the
 * force, and converges once the accelerometer reads gravity alone. */
CF_BOTH(overrange_recovery_skips_a_centripetal_force)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.gyro_range_rad_s = 4.0f;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 0.0, 0.0, 0.0);
    double lost_deg = 0.0;
    t.lin.y = 15.0; /* 1.5 g horizontal */
    for (int i = 0; i < 200; i++) {
        /* clipped for 0.5 s, then in range */
        uint16_t f = cf_clipped_step(&cf, &t, i < 50 ? 6.0 : 2.0, 4.0);
        cr_assert(f & QIMU_CF_FLAG_INITIALIZING, "sample %d", i);
        cr_assert(f & QIMU_CF_FLAG_ACCEL_REJECTED, "sample %d", i);
        if (i == 49) {
            lost_deg = cfa_err_deg(&cf, t.q);
        }
    }
    /* The error is the rotation lost in the clip, carried by the gyro: not pulled away. */
    cr_assert_lt(fabs(cfa_err_deg(&cf, t.q) - lost_deg), 1.0, "%g deg, %g lost",
                 cfa_err_deg(&cf, t.q), lost_deg);
    t.w.x = 0.0;
    t.lin.y = 0.0;
    cf_run(&cf, &t, 300);
    cr_assert_eq(cfa_flags(&cf) & (QIMU_CF_FLAG_GYRO_OVERRANGE | QIMU_CF_FLAG_INITIALIZING), 0);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_OVERRANGE_RECOVER_TOL_DEG(k), "%g deg 3 s after",
                 cfa_err_deg(&cf, t.q));
}

CF_BOTH(overrange_gap_and_bad_inputs_are_flagged_and_skipped)
{
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.gyro_range_rad_s = 10.0f;
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, &cfg, 0.3, -0.2, 0.1);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    qimu_vec3_f32 big = {9.9f, 0.0f, 0.0f};
    cfa_update(&cf, &big, &a, &m);
    uint16_t f = cfa_flags(&cf);
    cr_assert(f & QIMU_CF_FLAG_GYRO_OVERRANGE);
    cr_assert(f & QIMU_CF_FLAG_INITIALIZING, "fast gains from the over-range sample on");
    /* The real orientation moved by 9.9 rad/s over 10 ms: the start-up gains re-acquire it. */
    t.q = qref_normalize(qref_mul(t.q, qref_axis_angle(1, 0, 0, 9.9 * CF_DT)));
    cf_run(&cf, &t, 149);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_SKIP_RECOVER_TOL_DEG(k), "%g deg",
                 cfa_err_deg(&cf, t.q));

    /* A zero time step is skipped and leaves the state as it was: it spans no time. */
    qref_quat q0 = cfa_state_quat(&cf);
    qimu_vec3_f32 zero = {0.0f, 0.0f, 0.0f};
    cft_sense(&t, &g, &a, &m);
    cfa_update_dt(&cf, &g, &a, &m, 0.0f);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_DT_INVALID);
    qref_quat q1 = cfa_state_quat(&cf);
    cr_assert(memcmp(&q0, &q1, sizeof q0) == 0);
    cfa_update(&cf, &g, &zero, &zero);
    f = cfa_flags(&cf);
    cr_assert(f & QIMU_CF_FLAG_BAD_ACCEL);
    cr_assert(f & QIMU_CF_FLAG_BAD_MAG);
    qimu_cf_counters c = cfa_skipped(&cf);
    cr_assert_eq(c.samples, 1);
    cr_assert_eq(c.accel, 1);
    cr_assert_eq(c.mag, 1);
    /* A step of 2 s (for q30 the largest Q0.32 step) is a gap. */
    cfa_update_dt(&cf, &g, &a, &m, 2.0f);
    f = cfa_flags(&cf);
    cr_assert(f & QIMU_CF_FLAG_GAP);
    cr_assert(f & QIMU_CF_FLAG_INITIALIZING);
    cr_assert_eq(cfa_skipped(&cf).samples, 2);
    cfa_update_dt(&cf, &g, &a, &m, (float)CF_DT);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_GAP, 0);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_SKIP_RECOVER_TOL_DEG(k));
}

/* The tumbling motion of the burst test: rates up to about 1 rad/s on every axis. */
static void cf_tumble(cfa_filter *cf, cft_truth *t, double *time_s, double seconds, float dt_s)
{
    int n = (int)(seconds * CFT_RATE_HZ + 0.5);
    for (int i = 0; i < n; i++) {
        qimu_vec3_f32 g, a, m;
        t->w.x = 0.8 * sin(0.7 * *time_s);
        t->w.y = 0.6 * cos(0.5 * *time_s);
        t->w.z = 1.0 * sin(0.3 * *time_s + 0.4);
        cft_sense(t, &g, &a, &m);
        cfa_update_dt(cf, &g, &a, NULL, dt_s);
        cft_advance(t);
        *time_s += CFT_DT;
    }
}

/* A long time step within max_gap_s (rows lost in transfer, a stalled driver): the rotation
 * over it is one gyro sample held, off by the change of the rate meanwhile, so the start-up
 * phase re-converges after it (the running gains would leave the error to the acceleration
 * rejection); a dropped sample or two are no long step. */
CF_BOTH(long_time_step_restarts_startup)
{
    cfa_filter cf;
    cft_truth t = cft_at(0.0, 0.2, 0.1);
    double time_s = 0.0;
    cfa_make(&cf, k, NULL);
    cf_tumble(&cf, &t, &time_s, 20.0, (float)CF_DT);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    /* Two periods (one dropped row): the running gains. */
    cf_tumble(&cf, &t, &time_s, 0.01, (float)(2.0 * CF_DT));
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0, "a dropped row");
    /* 0.4 s of the tumble reaches the filter as one step, the rate at its end held. */
    for (int i = 0; i < 40; i++) {
        t.w.x = 2.4 * sin(2.1 * time_s);
        t.w.y = 1.8 * cos(1.5 * time_s);
        t.w.z = 1.0 * sin(0.3 * time_s + 0.4);
        cft_advance(&t);
        time_s += CFT_DT;
    }
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    cfa_update_dt(&cf, &g, &a, NULL, 0.4f);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, "a long step");
    double off = cfa_incl_deg(&cf, t.q);
    cf_tumble(&cf, &t, &time_s, 1.0, (float)CF_DT);
    cr_log_info("long step: %.2f deg inclination after it, %.2f deg 1 s later", off,
                cfa_incl_deg(&cf, t.q));
    cr_assert_gt(off, CF_LONG_STEP_OFF_MIN_DEG, "%g deg", off);
    cr_assert_lt(cfa_incl_deg(&cf, t.q), CF_LONG_STEP_RECOVER_TOL_DEG(k), "%g deg 1 s after",
                 cfa_incl_deg(&cf, t.q));
}

/* A run of zero time steps spans no time, however long: nothing is carried, the state stays
 * as it was, and it is not a gap (the caller's next time step covers what elapsed). */
CF_BOTH(zero_time_steps_take_no_time)
{
    cfa_filter cf;
    cft_truth t = cft_at(0.0, 0.2, 0.1);
    double time_s = 0.0;
    cfa_make(&cf, k, NULL);
    cf_tumble(&cf, &t, &time_s, 20.0, (float)CF_DT);
    qref_quat q0 = cfa_state_quat(&cf);
    qref_vec b0 = cfa_bias(&cf);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int i = 0; i < 2000; i++) { /* 20 s worth of samples */
        cfa_update_dt(&cf, &g, &a, NULL, 0.0f);
        cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_DT_INVALID);
        cr_assert_eq(cfa_flags(&cf) & (QIMU_CF_FLAG_GAP | QIMU_CF_FLAG_INITIALIZING), 0);
    }
    qref_quat q1 = cfa_state_quat(&cf);
    qref_vec b1 = cfa_bias(&cf);
    cr_assert(memcmp(&q0, &q1, sizeof q0) == 0);
    cr_assert(memcmp(&b0, &b1, sizeof b0) == 0);
    cr_assert_eq(cfa_skipped(&cf).samples, 2000);
}

CF_BOTH(gap_restarts_startup_and_is_flagged)
{
    cfa_filter cf;
    cft_truth t = cf_settled(&cf, k, NULL, 0.0, 0.0, 0.0);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    cfa_update_dt(&cf, &g, &a, &m, 2.0f);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_GAP);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert_eq(cfa_skipped(&cf).samples, 1);
    cfa_update_dt(&cf, &g, &a, &m, 0.01f);
    cr_assert_eq(cfa_flags(&cf) & QIMU_CF_FLAG_GAP, 0);
    cr_assert_lt(cfa_err_deg(&cf, t.q), CF_GAP_INIT_TOL_DEG(k), "%g deg", cfa_err_deg(&cf, t.q));
}

CF_BOTH(per_sample_dt_matches_fixed_rate)
{
    cfa_filter a, b;
    cfa_make(&a, k, NULL);
    cfa_make(&b, k, NULL);
    cft_truth t = cft_at(0.1, 0.2, 0.3);
    for (int i = 0; i < 500; i++) {
        t.w.y = 0.7;
        qimu_vec3_f32 g, ac, m;
        cft_sense(&t, &g, &ac, &m);
        cfa_update(&a, &g, &ac, &m);
        cfa_update_dt(&b, &g, &ac, &m, (float)CF_DT);
        cft_advance(&t);
    }
    qref_quat qa = cfa_quat(&a), qb = cfa_quat(&b);
    cr_assert(memcmp(&qa, &qb, sizeof qa) == 0);
}

CF_BOTH(per_sample_dt_rescales_the_gains)
{
    /* A filter at 100 Hz fed 75 Hz samples with their dt behaves as one configured at 75 Hz. */
    qimu_cf_config_f32 cfg = cf_defaults();
    cfg.sample_rate_hz = 75.0f;
    cfa_filter a, b;
    cr_assert_eq(cfa_init(&a, k, &cfg), QIMU_CF_OK);
    cfa_make(&b, k, NULL);
    cft_truth t = cft_at(0.1, 0.2, 0.3);
    const double dts = 1.0 / 75.0;
    for (int i = 0; i < 1500; i++) {
        double s = i * dts;
        t.w.x = 0.8 * sin(0.9 * s);
        t.w.y = 0.6 * cos(0.4 * s);
        t.w.z = 0.5;
        qimu_vec3_f32 g, ac, m;
        cft_sense(&t, &g, &ac, &m);
        cfa_update(&a, &g, &ac, &m);
        cfa_update_dt(&b, &g, &ac, &m, (float)dts);
        qref_vec rv = {t.w.x * dts, t.w.y * dts, t.w.z * dts};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(rv)));
    }
    double d = qref_angle_between(cfa_quat(&a), cfa_quat(&b)) / DEG;
    cr_assert_lt(d, CF_DT_SCALE_TOL_DEG(k), "%g deg apart", d);
    cr_assert_eq(cfa_flags(&a), cfa_flags(&b));
}

CF_BOTH(large_time_step_integrates_exactly)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.0, 0.0, 0.0);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    cfa_update(&cf, &g, &a, NULL); /* level, heading 0 */
    t.w.z = 10.0;
    const double dt = 0.3;
    for (int i = 0; i < 20; i++) {
        cft_sense(&t, &g, &a, &m);
        cfa_update_dt(&cf, &g, &a, NULL, (float)dt);
        qref_vec r = {0.0, 0.0, t.w.z * dt};
        t.q = qref_normalize(qref_mul(t.q, qref_exp(r)));
        cr_assert_lt(cfa_err_deg(&cf, t.q), CF_LARGE_STEP_TOL_DEG(k) * (i + 1), "step %d: %g deg",
                     i, cfa_err_deg(&cf, t.q));
    }
    cr_assert_lt(cfa_norm_err(&cf), CF_NORM_TOL(k));
}

CF_BOTH(norm_stays_bounded_on_random_finite_inputs)
{
    qref_rng rng = {42};
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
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
        cfa_update_dt(&cf, &g, &a, (i & 1) ? &m : NULL, dt);
        if (i % 1000 == 0) {
            cr_assert_lt(cfa_norm_err(&cf), CF_NORM_TOL(k), "step %d: %g", i, cfa_norm_err(&cf));
        }
    }
    cr_assert_lt(cfa_norm_err(&cf), CF_NORM_TOL(k));
}

/* ---- frames, alignment, outputs ---- */

/* The three earth frames, each filter initialized from one 9D sample at rest in the pose of
 * Euler ZYX angles yaw, pitch, roll [rad]. */
static void cf_frames_at(cfa_kind k, double yaw, double pitch, double roll)
{
    cft_truth t = cft_at(yaw, pitch, roll);
    qimu_cf_config_f32 cfg;
    cfa_filter cf[3];
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int f = 0; f < 3; f++) {
        qimu_cf_config_default_f32(&cfg);
        cfg.earth_frame = (qimu_earth_frame)f;
        cfa_make(&cf[f], k, &cfg);
        cfa_update(&cf[f], &g, &a, &m);
    }
    /* ENU -> NED: x_n = y_e, y_e = x_e, z_d = -z_u (a half turn about (1,1,0)/sqrt2);
     * ENU -> NWU: x_n = y_e, y_w = -x_e. */
    const double s = sqrt(0.5);
    qref_quat ned = {0.0, s, s, 0.0}, nwu = {s, 0.0, 0.0, -s};
    cr_assert_lt(cfa_err_deg(&cf[QIMU_EARTH_ENU], t.q), CF_INIT_TOL_DEG(k));
    cr_assert_lt(cfa_err_deg(&cf[QIMU_EARTH_NED], qref_mul(ned, t.q)), CF_INIT_TOL_DEG(k));
    cr_assert_lt(cfa_err_deg(&cf[QIMU_EARTH_NWU], qref_mul(nwu, t.q)), CF_INIT_TOL_DEG(k));
    double e = qref_angle_between(qref_mul(ned, cfa_quat(&cf[QIMU_EARTH_ENU])),
                                  cfa_quat(&cf[QIMU_EARTH_NED])) /
               DEG;
    cr_assert_lt(e, CF_INIT_TOL_DEG(k), "NED vs ENU filter: %g deg", e);
    /* Heading is the compass heading in every frame. */
    for (int f = 1; f < 3; f++) {
        cr_assert_lt(fabs(cfa_heading(&cf[f]) - cfa_heading(&cf[0])), CF_FRAME_HEADING_TOL_RAD(k),
                     "frame %d", f);
    }
    /* In NED, yaw equals the compass heading. */
    double ye, pe, re;
    cfa_euler(&cf[QIMU_EARTH_NED], &ye, &pe, &re);
    double h = cfa_heading(&cf[QIMU_EARTH_NED]);
    cr_assert_lt(fabs(qref_wrap(ye - h)), CF_FRAME_HEADING_TOL_RAD(k));
    /* The Euler angles match the float conversion of the filter's quaternion. */
    float yf, pf, rf;
    qimu_quat_to_euler_zyx_f32(qref_to_f32(cfa_quat(&cf[QIMU_EARTH_NED])), &yf, &pf, &rf);
    cr_assert_lt(fabs(ye - yf) + fabs(pe - pf) + fabs(re - rf), CF_EULER_CONV_TOL_RAD(k));
    /* At rest the reading is gravity: no linear acceleration, in every frame. */
    for (int f = 0; f < 3; f++) {
        qref_vec lin = cfa_linear_accel(&cf[f], &a);
        cr_assert_lt(fabs(lin.x) + fabs(lin.y) + fabs(lin.z), CF_REST_LIN_TOL_M_S2(k), "frame %d",
                     f);
    }
}

CF_BOTH(earth_frames_relate_by_fixed_rotations)
{
    cf_frames_at(k, 0.8, -0.4, 1.1);
    cf_frames_at(k, 0.8, 0.2, -0.1);
}

CF_BOTH(alignment_24_permutations)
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
            cr_assert_lt(fabs(sx[x / 2] - ((x & 1) ? -1.0 : 1.0)), CF_ALIGN_AXIS_TOL);
            cr_assert_lt(fabs(sy[y / 2] - ((y & 1) ? -1.0 : 1.0)), CF_ALIGN_AXIS_TOL);
            /* The filter reports the body: q_eb = q_es * q_sb. */
            qimu_cf_config_f32 cfg;
            qimu_cf_config_default_f32(&cfg);
            cfg.alignment = q;
            cfa_filter cf;
            cfa_make(&cf, k, &cfg);
            cft_truth t = cft_at(0.3, 0.2, 0.1);
            cfa_step(&cf, &t, 1);
            qref_quat t0 = qref_mul(qref_from_euler_zyx(0.3, 0.2, 0.1), qref_from_f32(q));
            cr_assert_lt(cfa_err_deg(&cf, t0), CF_INIT_TOL_DEG(k), "x %d y %d: %g deg", x, y,
                         cfa_err_deg(&cf, t0));
        }
    }
    cr_assert_eq(valid, 24);
}

CF_BOTH(outputs_set_get_heading_reset)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    qref_quat q = qref_from_euler_zyx(0.5, 0.2, -0.1);
    cfa_set_quat(&cf, q);
    cr_assert_lt(cfa_err_deg(&cf, q), CF_INIT_TOL_DEG(k));
    double yaw, pitch, roll, m[3][3];
    cfa_euler(&cf, &yaw, &pitch, &roll);
    cr_assert_lt(fabs(yaw - 0.5), CF_EULER_TOL_RAD(k), "yaw %.9f", yaw);
    cr_assert_lt(fabs(pitch - 0.2), CF_EULER_TOL_RAD(k), "pitch %.9f", pitch);
    cr_assert_lt(fabs(roll + 0.1), CF_EULER_TOL_RAD(k), "roll %.9f", roll);
    /* ENU yaw 0.5 rad from east = compass heading pi/2 - 0.5. */
    cr_assert_lt(fabs(cfa_heading(&cf) - (M_PI / 2 - 0.5)), CF_EULER_TOL_RAD(k));
    /* Heading set and read back, also beyond pi (as [0, 2 pi)). */
    cfa_set_heading(&cf, 6.0);
    cr_assert_lt(fabs(cfa_heading(&cf) - 6.0), CF_HEADING_SET_TOL_RAD(k), "heading %.9f",
                 cfa_heading(&cf));
    cfa_set_heading(&cf, 1.0);
    cr_assert_lt(fabs(cfa_heading(&cf) - 1.0), CF_HEADING_SET_TOL_RAD(k), "heading %.9f",
                 cfa_heading(&cf));
    cfa_euler(&cf, &yaw, &pitch, &roll);
    cr_assert_lt(fabs(pitch - 0.2), CF_EULER_TOL_RAD(k), "pitch %.9f", pitch);
    cfa_matrix(&cf, m);
    double ref[3][3];
    qref_to_matrix(cfa_quat(&cf), ref);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            cr_assert_lt(fabs(m[i][j] - ref[i][j]), CF_MATRIX_TOL(k), "m[%d][%d]", i, j);
        }
    }
    /* Gravity and linear acceleration. */
    qref_quat qt = cfa_quat(&cf);
    qref_vec up = {0, 0, CF_G}, lin_e = {1.0, -2.0, 0.5};
    qref_vec ups = qref_rotate(qref_conj(qt), up), lins = qref_rotate(qref_conj(qt), lin_e);
    qref_vec g = cfa_gravity(&cf);
    const double tol_a = CF_ACCEL_OUT_TOL_M_S2(k);
    cr_assert_lt(fabs(g.x - ups.x), tol_a, "gx %.9f vs %.9f", g.x, ups.x);
    cr_assert_lt(fabs(g.y - ups.y), tol_a, "gy %.9f vs %.9f", g.y, ups.y);
    cr_assert_lt(fabs(g.z - ups.z), tol_a, "gz %.9f vs %.9f", g.z, ups.z);
    qimu_vec3_f32 acc = {(float)(ups.x + lins.x), (float)(ups.y + lins.y), (float)(ups.z + lins.z)};
    qref_vec ls = cfa_linear_accel(&cf, &acc), le = cfa_earth_accel(&cf, &acc);
    cr_assert_lt(fabs(ls.x - lins.x), tol_a, "lx %.9f vs %.9f", ls.x, lins.x);
    cr_assert_lt(fabs(ls.z - lins.z), tol_a, "lz %.9f vs %.9f", ls.z, lins.z);
    cr_assert_lt(fabs(le.x - 1.0), tol_a, "ex %.9f", le.x);
    cr_assert_lt(fabs(le.y + 2.0), tol_a, "ey %.9f", le.y);
    cr_assert_lt(fabs(le.z - 0.5), tol_a, "ez %.9f", le.z);
    /* A zero quaternion is ignored; reset forgets the orientation but keeps the bias. */
    qref_quat zero = {0, 0, 0, 0};
    qref_quat before = cfa_quat(&cf);
    cfa_set_quat(&cf, zero);
    qref_quat after = cfa_quat(&cf);
    cr_assert(memcmp(&before, &after, sizeof before) == 0);
    qref_vec b = {0.01, 0.0, 0.0};
    cfa_set_bias(&cf, b);
    cfa_reset(&cf);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_BIAS_VALID);
    cr_assert_lt(fabs(cfa_bias(&cf).x - 0.01f), CF_BIAS_SET_TOL_RAD_S(k));
}

CF_BOTH(euler_gimbal_lock_puts_angle_in_yaw)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cfa_set_quat(&cf, qref_from_euler_zyx(0.7, M_PI / 2, 0.2));
    double yaw, pitch, roll;
    cfa_euler(&cf, &yaw, &pitch, &roll);
    cr_assert_lt(fabs(pitch - M_PI / 2), CF_LOCK_TOL_RAD(k), "pitch %.9f", pitch);
    cr_assert_lt(fabs(roll), CF_LOCK_ROLL_TOL_RAD(k), "roll %.9f", roll);
    cr_assert_lt(fabs(yaw - 0.5), CF_LOCK_TOL_RAD(k), "yaw %.9f", yaw);
}
