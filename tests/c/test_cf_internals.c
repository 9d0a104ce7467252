/* SPDX-License-Identifier: MIT */
/*
 * The internal-state getters (qimu_cf_get_internals_f32(), qimu_cf_get_internals_q30()) on the
 * known motion of cf_truth_f64.h, each quantity against an independent computation in double
 * precision: the tilt innovation against the low-pass of the specific force rotated by the
 * filter's own estimate (and against the ideal filter's closed form), the timers against the
 * sample count, the heading innovation against the field rotated by the estimate and against
 * the disturbance applied, the gains against the configuration. Each body runs on both
 * arithmetics (cf_adapter.h); a last test compares the two sample by sample.
 */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cf_adapter.h"
#include "cf_truth_f64.h"
#include "qimu/quat_q30_float.h"
#include "quat_ref_f64.h"

#define DEG CFA_DEG

/* One test body, registered as cf_internals_f32/name and cf_internals_q30/name. */
#define CI_BOTH(name) CFA_TEST_BOTH(cf_internals_f32, cf_internals_q30, name)

/* ---- tolerances, per arithmetic ---- */

/* Tilt innovation against the double low-pass of the specific force in the estimate's earth
 * frame [rad]: float rounding (f32); the 16-bit rotation rows and gains of the fixed-point
 * update (q30, about 1e-3 m/s^2 on the earth-frame force). */
#define CI_TILT_TOL_F32_RAD 1e-5
#define CI_TILT_TOL_Q30_RAD 2e-4
#define CI_TILT_TOL_RAD(k)  CFA_PICK(k, CI_TILT_TOL_F32_RAD, CI_TILT_TOL_Q30_RAD)
/* The same against the closed form of an ideal filter whose estimate does not move, f (1 -
 * (1 - k1)^n): the estimate tilts towards the acceleration for the 0.8 s before the rejection
 * starts, which lowers the horizontal force it sees (measured 1.11 deg on both). */
#define CI_TILT_IDEAL_TOL_RAD (1.5 * DEG)
/* A timer against n dt [s]: float sums of 0.01 (f32); Q8.24 steps of dt rounded to 2^-24 s
 * (q30: 6e-8 s per step). */
#define CI_TIMER_TOL_F32_S 2e-5
#define CI_TIMER_TOL_Q30_S 5e-5
#define CI_TIMER_TOL_S(k)  CFA_PICK(k, CI_TIMER_TOL_F32_S, CI_TIMER_TOL_Q30_S)
/* Heading innovation against the sample rotated by the estimate in double [rad]: float
 * rotation (f32); Q16.16 input and Q2.30 rotation, atan2 to 1 LSB of Q3.29 (q30). */
#define CI_HEAD_TOL_F32_RAD 2e-6
#define CI_HEAD_TOL_Q30_RAD 2e-5
#define CI_HEAD_TOL_RAD(k)  CFA_PICK(k, CI_HEAD_TOL_F32_RAD, CI_HEAD_TOL_Q30_RAD)
/* Heading innovation against the disturbance applied to the true field: the converged
 * estimate's heading error on noise-free readings [rad]. */
#define CI_HEAD_TRUTH_TOL_RAD (0.05 * DEG)
/* Gains against the configuration [1/s]: float rounding (f32); Q16.16 (q30: 1.5e-5) and the
 * 15-bit gain mantissa and reciprocal of dt. */
#define CI_GAIN_TOL_F32 1e-6
#define CI_GAIN_TOL_Q30 1e-4
#define CI_GAIN_TOL(k)  CFA_PICK(k, CI_GAIN_TOL_F32, CI_GAIN_TOL_Q30)
/* With mag_rate_hz the magnetometer interval is kept to 8 significant bits (0.4 %). */
#define CI_GAIN_MAG_RATE_REL 0.004
/* Rest detector's gyro low-pass against its closed form [rad/s]. */
#define CI_LP_TOL_F32_RAD_S 1e-6
#define CI_LP_TOL_Q30_RAD_S 1e-5
#define CI_LP_TOL_RAD_S(k)  CFA_PICK(k, CI_LP_TOL_F32_RAD_S, CI_LP_TOL_Q30_RAD_S)
/* Learned field reference against the true field (20 north, 40 down) [uT]. */
#define CI_REF_TOL_UT 0.02

/* The internal state of either arithmetic, in double and SI units. */
typedef struct {
    double tilt, heading;          /* rad */
    double t_accel, t_mag, t_rest; /* s */
    qref_vec lp;                   /* rad/s */
    double k_tilt, k_heading;      /* 1/s */
    double ref_h, ref_z;           /* uT */
    int valid;
} ci_state;

static ci_state ci_get(const cfa_filter *cf, const qimu_vec3_f32 *mag_ut)
{
    ci_state s;
    memset(&s, 0, sizeof s);
    if (cf->kind == CFA_F32) {
        qimu_cf_internals_f32 in;
        memset(&in, 0x5A, sizeof in); /* every field must be written */
        qimu_cf_get_internals_f32(&cf->f, mag_ut, &in);
        s.tilt = in.tilt_innovation_rad;
        s.heading = in.heading_innovation_rad;
        s.t_accel = in.accel_reject_s;
        s.t_mag = in.mag_reject_s;
        s.t_rest = in.rest_s;
        s.lp = qref_vec_from_f32(in.rest_gyro_lp_rad_s);
        s.k_tilt = in.tilt_gain_per_s;
        s.k_heading = in.heading_gain_per_s;
        s.ref_h = in.mag_ref_h_ut;
        s.ref_z = in.mag_ref_z_ut;
        s.valid = in.heading_valid;
    } else {
        qimu_cf_internals_q30 in;
        qimu_vec3_i32 m;
        if (mag_ut != NULL) {
            m = qimu_vec3_i32_from_f32(*mag_ut, QIMU_MAG_FRAC_Q30);
        }
        memset(&in, 0x5A, sizeof in);
        qimu_cf_get_internals_q30(&cf->q, mag_ut != NULL ? &m : NULL, &in);
        s.tilt = in.tilt_innovation_rad_q29 / 536870912.0;
        s.heading = in.heading_innovation_rad_q29 / 536870912.0;
        s.t_accel = in.accel_reject_s_q24 / 16777216.0;
        s.t_mag = in.mag_reject_s_q24 / 16777216.0;
        s.t_rest = in.rest_s_q24 / 16777216.0;
        s.lp.x = in.rest_gyro_lp_rad_s_q25.x / 33554432.0;
        s.lp.y = in.rest_gyro_lp_rad_s_q25.y / 33554432.0;
        s.lp.z = in.rest_gyro_lp_rad_s_q25.z / 33554432.0;
        s.k_tilt = in.tilt_gain_per_s_q16 / 65536.0;
        s.k_heading = in.heading_gain_per_s_q16 / 65536.0;
        s.ref_h = in.mag_ref_h_ut_q16 / 65536.0;
        s.ref_z = in.mag_ref_z_ut_q16 / 65536.0;
        s.valid = in.heading_valid;
    }
    cr_assert(s.valid == 0 || s.valid == 1);
    cr_assert(isfinite(s.tilt) && isfinite(s.heading) && isfinite(s.t_accel) && isfinite(s.t_mag) &&
              isfinite(s.t_rest) && isfinite(s.k_tilt) && isfinite(s.k_heading) &&
              isfinite(s.ref_h) && isfinite(s.ref_z));
    return s;
}

/* The heading innovation by definition: the sample rotated into the earth frame by the
 * estimate (ENU, identity alignment: the getter's quaternion is q_es), from north to east. */
static double ci_heading_of(const cfa_filter *cf, const qimu_vec3_f32 *m)
{
    qref_vec me = qref_rotate(cfa_quat(cf), qref_vec_from_f32(*m));
    return atan2(me.x, me.y);
}

/* Converge at rest in a pose, 9D, for n samples. */
static void ci_settle(cfa_filter *cf, cft_truth *t, int n, int use_mag)
{
    for (int i = 0; i < n; i++) {
        cfa_step(cf, t, use_mag);
    }
}

/* ---- tilt innovation and the acceleration rejection timer ---- */

CI_BOTH(sustained_acceleration_raises_tilt_innovation_and_rejection_timer)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.4, 0.15, -0.1);
    const double tau = 3.0, k1 = 2.0 * CFT_DT / tau; /* the low-pass: twice the tilt gain */
    const double lim = CFT_G * sin(10.0 * DEG);      /* default accel_reject_rad */
    double lp[2] = {0.0, 0.0};
    /* at rest, then 4 m/s^2 east and 1 north for 3 s (below accel_recovery_s = 5 s) */
    ci_settle(&cf, &t, 300, 1);
    ci_state s = ci_get(&cf, NULL);
    cr_assert_lt(s.tilt, 1e-4, "%s: at rest %g rad", cfa_name(k), s.tilt);
    cr_assert_eq(s.t_accel, 0.0);
    lp[0] = lp[1] = 0.0;
    t.lin.x = 4.0;
    t.lin.y = 1.0;
    const double f = sqrt(17.0);
    int rejected = 0, first_rej = -1;
    double t_prev = 0.0, worst = 0.0, worst_ideal = 0.0;
    for (int n = 1; n <= 300; n++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        /* the specific force in the earth frame of the estimate this update starts from */
        qref_vec ae = qref_rotate(cfa_quat(&cf), qref_vec_from_f32(a));
        lp[0] += k1 * (ae.x - lp[0]);
        lp[1] += k1 * (ae.y - lp[1]);
        cfa_update(&cf, &g, &a, &m);
        cft_advance(&t);
        s = ci_get(&cf, &m);
        double want = atan2(hypot(lp[0], lp[1]), CFT_G);
        double ideal = atan2(f * (1.0 - pow(1.0 - k1, n)), CFT_G);
        worst = fmax(worst, fabs(s.tilt - want));
        worst_ideal = fmax(worst_ideal, fabs(s.tilt - ideal));
        int rej = (cfa_flags(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
        if (rej) {
            if (first_rej < 0) {
                first_rej = n;
                /* it starts where the low-pass crosses g sin(accel_reject_rad) */
                cr_assert_gt(hypot(lp[0], lp[1]), lim * 0.999, "%s n %d", cfa_name(k), n);
                cr_assert_lt(s.t_accel, 1.5 * CFT_DT, "%s: first %g s", cfa_name(k), s.t_accel);
            } else {
                /* ... and counts dt per sample */
                cr_assert(fabs(s.t_accel - t_prev - CFT_DT) < 1e-6, "%s n %d: %g after %g",
                          cfa_name(k), n, s.t_accel, t_prev);
            }
            rejected++;
        } else {
            cr_assert_eq(first_rej, -1, "%s: rejection ended at n %d", cfa_name(k), n);
            cr_assert_eq(s.t_accel, 0.0);
        }
        t_prev = s.t_accel;
    }
    cr_assert_lt(worst, CI_TILT_TOL_RAD(k), "%s: tilt innovation off by %g rad", cfa_name(k),
                 worst);
    cr_assert_lt(worst_ideal, CI_TILT_IDEAL_TOL_RAD, "%s: %g deg from the ideal filter",
                 cfa_name(k), worst_ideal / DEG);
    cr_assert_gt(rejected, 200, "%s: %d samples rejected", cfa_name(k), rejected);
    cr_assert(fabs(s.t_accel - rejected * CFT_DT) < CI_TIMER_TOL_S(k), "%s: %g s for %d samples",
              cfa_name(k), s.t_accel, rejected);
    /* 3 s of 4.12 m/s^2 through a low-pass of time constant 1.5 s: 19.5 deg */
    cr_assert(fabs(s.tilt - atan2(f * (1.0 - pow(1.0 - k1, 300)), CFT_G)) < CI_TILT_IDEAL_TOL_RAD);
    cr_assert_gt(s.tilt, 18.0 * DEG);
}

/* Past accel_recovery_s (5 s) the correction runs again (ACCEL_REJECTED clear) while the
 * timer goes on counting; once the innovation is back within the threshold the timer counts
 * down at the rate it counted up (the rejection time is a budget earned back), to 0. */
CI_BOTH(rejection_timer_goes_on_past_the_recovery_time)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(-0.3, 0.1, 0.2);
    ci_settle(&cf, &t, 300, 1);
    t.lin.x = -5.0;
    double prev = 0.0;
    int recovered = 0, back = 0, done = 0;
    for (int n = 1; n <= 3000 && !done; n++) {
        cfa_step(&cf, &t, 1);
        ci_state s = ci_get(&cf, NULL);
        int rej = (cfa_flags(&cf) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
        double d = s.t_accel - prev;
        int up = fabs(d - CFT_DT) < 1e-6;
        int down = fabs(d + CFT_DT) < 1e-6 || (s.t_accel == 0.0 && prev < CFT_DT + 1e-6);
        cr_assert(up || down, "%s n %d: %g after %g", cfa_name(k), n, s.t_accel, prev);
        if (up) {
            /* paused up to 5 s, running past it */
            cr_assert_eq(rej, s.t_accel <= 5.0, "%s n %d: %g s", cfa_name(k), n, s.t_accel);
            cr_assert_not(back, "%s n %d: counting up again", cfa_name(k), n);
            recovered |= s.t_accel > 5.0;
        } else {
            cr_assert_not(rej, "%s n %d", cfa_name(k), n);
            back |= recovered; /* after the recovery: the estimate leaned back within */
            done = back && s.t_accel == 0.0;
        }
        prev = s.t_accel;
    }
    cr_assert(recovered && back && done, "%s: recovered %d, back %d, done %d", cfa_name(k),
              recovered, back, done);
}

/* ---- the rest timer and the rest detector's low-pass ---- */

CI_BOTH(rest_timer_counts_while_still_and_lowpass_follows_the_rate)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(-0.7, 0.05, 0.3);
    /* From the first sample at rest (the filter's bias is not valid yet: no jump), the rest
     * timer is n dt; the sample that reaches rest_time_s = 1.5 s declares the rest (AT_REST)
     * and sets the timer to 1.5 s exactly (with 0.01 s steps rounded, the 150th or the 151st),
     * then it counts on. */
    int declared = 0;
    for (int n = 1; n <= 250; n++) {
        cfa_step(&cf, &t, 1);
        ci_state s = ci_get(&cf, NULL);
        int at_rest = (cfa_flags(&cf) & QIMU_CF_FLAG_AT_REST) != 0;
        if (at_rest && declared == 0) {
            declared = n;
            cr_assert(n == 150 || n == 151, "%s: rest at n %d", cfa_name(k), n);
        }
        cr_assert(at_rest == (declared != 0), "%s n %d", cfa_name(k), n);
        double want = declared ? 1.5 + (n - declared) * CFT_DT : n * CFT_DT;
        if (!declared && n == 150) {
            want = s.t_rest; /* 1.5 s less a rounding step, or 1.5 s next sample */
            cr_assert(fabs(s.t_rest - 1.5) < CI_TIMER_TOL_S(k));
        }
        cr_assert(fabs(s.t_rest - want) < CI_TIMER_TOL_S(k), "%s n %d: %g s", cfa_name(k), n,
                  s.t_rest);
        cr_assert(qref_vnorm(s.lp) < CI_LP_TOL_RAD_S(k));
    }
    cr_assert_neq(declared, 0);
    /* A steady rotation: motion, so the timer is 0 at once; the low-pass (gain 4 dt /
     * rest_tau_s = 0.02) approaches the rate as w (1 - (1 - 0.02)^n). */
    t.w.x = 0.2;
    t.w.z = -0.5;
    const double kr = 4.0 * CFT_DT / 2.0;
    for (int n = 1; n <= 100; n++) {
        cfa_step(&cf, &t, 1);
        ci_state s = ci_get(&cf, NULL);
        double r = 1.0 - pow(1.0 - kr, n);
        cr_assert_eq(s.t_rest, 0.0, "%s n %d", cfa_name(k), n);
        cr_assert(fabs(s.lp.x - 0.2 * r) < CI_LP_TOL_RAD_S(k) &&
                      fabs(s.lp.z + 0.5 * r) < CI_LP_TOL_RAD_S(k) &&
                      fabs(s.lp.y) < CI_LP_TOL_RAD_S(k),
                  "%s n %d: (%g %g %g)", cfa_name(k), n, s.lp.x, s.lp.y, s.lp.z);
    }
}

/* ---- heading innovation, the magnetic rejection timer, the learned reference ---- */

CI_BOTH(disturbed_magnetometer_gives_the_expected_heading_innovation)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(0.5, -0.2, 0.1);
    ci_settle(&cf, &t, 500, 1);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    ci_state s = ci_get(&cf, &m);
    cr_assert_eq(s.valid, 1);
    cr_assert_lt(fabs(s.heading), CI_HEAD_TRUTH_TOL_RAD, "%s: %g deg", cfa_name(k),
                 s.heading / DEG);
    cr_assert(fabs(s.ref_h - CFT_MAG_N) < CI_REF_TOL_UT &&
                  fabs(s.ref_z - CFT_MAG_U) < CI_REF_TOL_UT,
              "%s: reference %g %g uT", cfa_name(k), s.ref_h, s.ref_z);
    /* The horizontal field turned by a known angle about the vertical (east of north
     * positive), the dip kept: a sample only, not given to the update. */
    const double turns_deg[] = {30.0, -75.0, 120.0, -150.0, 179.0};
    for (size_t i = 0; i < sizeof turns_deg / sizeof turns_deg[0]; i++) {
        double d = turns_deg[i] * DEG;
        cft_truth u = t;
        u.mdist.x = CFT_MAG_N * sin(d);
        u.mdist.y = CFT_MAG_N * (cos(d) - 1.0);
        cft_sense(&u, &g, &a, &m);
        s = ci_get(&cf, &m);
        cr_assert_eq(s.valid, 1);
        cr_assert(fabs(s.heading - ci_heading_of(&cf, &m)) < CI_HEAD_TOL_RAD(k), "%s %g: %g deg",
                  cfa_name(k), turns_deg[i], s.heading / DEG);
        cr_assert(fabs(qref_wrap(s.heading - d)) < CI_HEAD_TRUTH_TOL_RAD, "%s %g: %g deg",
                  cfa_name(k), turns_deg[i], s.heading / DEG);
    }
    /* Given to the updates: a field 40 % stronger, turned 20 deg, is rejected, and the magnetic
     * rejection timer counts dt per sample; the reference stays. */
    t.mdist.x = 1.4 * CFT_MAG_N * sin(20.0 * DEG);
    t.mdist.y = 1.4 * CFT_MAG_N * cos(20.0 * DEG) - CFT_MAG_N;
    t.mdist.z = 0.4 * CFT_MAG_U;
    for (int n = 1; n <= 200; n++) {
        cft_sense(&t, &g, &a, &m);
        cfa_update(&cf, &g, &a, &m);
        cft_advance(&t);
        s = ci_get(&cf, &m);
        cr_assert(cfa_flags(&cf) & QIMU_CF_FLAG_MAG_REJECTED, "%s n %d", cfa_name(k), n);
        cr_assert(fabs(s.t_mag - n * CFT_DT) < CI_TIMER_TOL_S(k), "%s n %d: %g s", cfa_name(k), n,
                  s.t_mag);
        cr_assert(fabs(s.heading - 20.0 * DEG) < CI_HEAD_TRUTH_TOL_RAD, "%s n %d: %g deg",
                  cfa_name(k), n, s.heading / DEG);
    }
    cr_assert(fabs(s.ref_h - CFT_MAG_N) < CI_REF_TOL_UT &&
              fabs(s.ref_z - CFT_MAG_U) < CI_REF_TOL_UT);
    /* The field back: accepted, the timer back to 0. */
    memset(&t.mdist, 0, sizeof t.mdist);
    cfa_step(&cf, &t, 1);
    cr_assert_eq(ci_get(&cf, NULL).t_mag, 0.0);
}

CI_BOTH(no_usable_magnetometer_sample_gives_no_heading_innovation)
{
    cfa_filter cf;
    cfa_make(&cf, k, NULL);
    cft_truth t = cft_at(1.0, 0.1, 0.2);
    qimu_vec3_f32 g, a, m, zero = {0.0f, 0.0f, 0.0f};
    cft_sense(&t, &g, &a, &m);
    /* Before any update, and in 6D (the heading never referenced): not valid, 0. */
    ci_state s = ci_get(&cf, &m);
    cr_assert(s.valid == 0 && s.heading == 0.0 && s.tilt == 0.0 && s.t_rest == 0.0);
    cr_assert(s.ref_h == 0.0 && s.ref_z == 0.0);
    ci_settle(&cf, &t, 200, 0);
    s = ci_get(&cf, &m);
    cr_assert(s.valid == 0 && s.heading == 0.0);
    /* 9D: valid for a sample, not for NULL or a zero field. */
    ci_settle(&cf, &t, 200, 1);
    cr_assert_eq(ci_get(&cf, &m).valid, 1);
    s = ci_get(&cf, NULL);
    cr_assert(s.valid == 0 && s.heading == 0.0);
    s = ci_get(&cf, &zero);
    cr_assert(s.valid == 0 && s.heading == 0.0);
    if (k == CFA_F32) {
        /* the float filter's bad samples: NaN, Inf, beyond QIMU_CF_MAG_LIMIT_UT */
        const float bad[] = {NAN, INFINITY, 2.0f * QIMU_CF_MAG_LIMIT_UT};
        for (size_t i = 0; i < 3; i++) {
            qimu_vec3_f32 b = m;
            b.y = bad[i];
            s = ci_get(&cf, &b);
            cr_assert(s.valid == 0 && s.heading == 0.0, "bad %zu", i);
        }
    }
    /* A reset forgets the reference: not valid again. */
    cfa_reset(&cf);
    s = ci_get(&cf, &m);
    cr_assert(s.valid == 0 && s.heading == 0.0 && s.ref_h == 0.0);
}

/* ---- the gains in use ---- */

CI_BOTH(gains_are_the_startup_gain_then_one_over_tau)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.tau_accel_s = 2.5f;
    cfg.tau_mag_s = 7.0f;
    cfg.startup_s = 0.8f;
    cfa_filter cf;
    cfa_make(&cf, k, &cfg);
    cft_truth t = cft_at(0.2, 0.0, 0.0);
    ci_state s = ci_get(&cf, NULL);
    cr_assert(fabs(s.k_tilt - 5.0 / 0.8) < CI_GAIN_TOL(k) * 6.25, "%s: %g", cfa_name(k), s.k_tilt);
    cr_assert(fabs(s.k_heading - 5.0 / 0.8) < CI_GAIN_TOL(k) * 6.25);
    int n = 0;
    while (cfa_flags(&cf) & QIMU_CF_FLAG_INITIALIZING) {
        cfa_step(&cf, &t, 1);
        cr_assert_lt(++n, 100);
    }
    s = ci_get(&cf, NULL);
    cr_assert(fabs(s.k_tilt - 1.0 / 2.5) < CI_GAIN_TOL(k), "%s: %.9g", cfa_name(k), s.k_tilt);
    cr_assert(fabs(s.k_heading - 1.0 / 7.0) < CI_GAIN_TOL(k), "%s: %.9g", cfa_name(k), s.k_heading);
    /* A magnetometer at 30 Hz (of 100): the heading gain per second stays 1 / tau_mag_s. */
    cfg.mag_rate_hz = 30.0f;
    cfa_make(&cf, k, &cfg);
    ci_settle(&cf, &t, 100, 1);
    s = ci_get(&cf, NULL);
    cr_assert(fabs(s.k_heading * 7.0 - 1.0) < CI_GAIN_MAG_RATE_REL, "%s: %.9g", cfa_name(k),
              s.k_heading);
    cr_assert(fabs(s.k_tilt - 1.0 / 2.5) < CI_GAIN_TOL(k));
}

/* ---- the two arithmetics agree ---- */

/* q30 against f32 on the same readings, sample by sample (measured: tilt 2.7e-5 rad, heading
 * 1.8e-5 rad, gains 3e-5 relative, reference 3.1e-3 uT, low-pass 5.1e-6 rad/s, timers 1.6e-4 s:
 * both make every decision on the same sample here): the tilt within the two arithmetics'
 * tolerances against the low-pass above, the heading within the q30 tolerance against its own
 * estimate plus the estimates' heading difference, the timers within 5e-4 s (a decision one
 * sample apart would be 0.01 s). */
#define CI_AGREE_TILT_RAD (CI_TILT_TOL_F32_RAD + CI_TILT_TOL_Q30_RAD)
#define CI_AGREE_HEAD_RAD 1e-4
#define CI_AGREE_GAIN_REL 1e-4
#define CI_AGREE_REF_UT   0.01
#define CI_AGREE_TIMER_S  5e-4
#define CI_AGREE_LP_RAD_S (CI_LP_TOL_F32_RAD_S + CI_LP_TOL_Q30_RAD_S)

Test(cf_internals, q30_agrees_with_f32)
{
    cfa_filter *f = malloc(sizeof *f), *q = malloc(sizeof *q);
    cr_assert(f != NULL && q != NULL);
    cfa_make(f, CFA_F32, NULL);
    cfa_make(q, CFA_Q30, NULL);
    cft_truth t = cft_at(2.0, 0.3, -0.25);
    double worst[6] = {0}, reached[3] = {0};
    for (int n = 0; n < 2000; n++) {
        /* rest, an acceleration, a turn, a disturbed field, rest */
        t.lin.x = n >= 300 && n < 700 ? 3.0 : 0.0;
        t.w.z = n >= 800 && n < 1000 ? 0.6 : 0.0;
        t.mdist.z = n >= 1100 && n < 1400 ? -15.0 : 0.0;
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        cfa_update(f, &g, &a, &m);
        cfa_update(q, &g, &a, &m);
        cft_advance(&t);
        ci_state sf = ci_get(f, &m), sq = ci_get(q, &m);
        qref_vec dl = {sf.lp.x - sq.lp.x, sf.lp.y - sq.lp.y, sf.lp.z - sq.lp.z};
        double d[6] = {
            fabs(sf.tilt - sq.tilt),
            fabs(qref_wrap(sf.heading - sq.heading)),
            fmax(fabs(sf.k_tilt / sq.k_tilt - 1.0), fabs(sf.k_heading / sq.k_heading - 1.0)),
            fmax(fabs(sf.ref_h - sq.ref_h), fabs(sf.ref_z - sq.ref_z)),
            qref_vnorm(dl),
            fmax(fabs(sf.t_accel - sq.t_accel),
                 fmax(fabs(sf.t_mag - sq.t_mag), fabs(sf.t_rest - sq.t_rest)))};
        for (int i = 0; i < 6; i++) {
            worst[i] = fmax(worst[i], d[i]);
        }
        reached[0] = fmax(reached[0], sf.t_accel);
        reached[1] = fmax(reached[1], sf.t_mag);
        reached[2] = fmax(reached[2], sf.t_rest);
        cr_assert_eq(sf.valid, sq.valid, "n %d", n);
        cr_assert_eq(cfa_flags(f) & QIMU_CF_FLAG_ACCEL_REJECTED,
                     cfa_flags(q) & QIMU_CF_FLAG_ACCEL_REJECTED, "n %d", n);
    }
    /* the scenario runs every timer for seconds */
    cr_assert(reached[0] > 3.0 && reached[1] > 2.5 && reached[2] > 5.0, "%g %g %g", reached[0],
              reached[1], reached[2]);
    cr_assert_lt(worst[0], CI_AGREE_TILT_RAD, "tilt %g rad", worst[0]);
    cr_assert_lt(worst[1], CI_AGREE_HEAD_RAD, "heading %g rad", worst[1]);
    cr_assert_lt(worst[2], CI_AGREE_GAIN_REL, "gains %g relative", worst[2]);
    cr_assert_lt(worst[3], CI_AGREE_REF_UT, "reference %g uT", worst[3]);
    cr_assert_lt(worst[4], CI_AGREE_LP_RAD_S, "low-pass %g rad/s", worst[4]);
    cr_assert_lt(worst[5], CI_AGREE_TIMER_S, "timers %g s apart", worst[5]);
    free(f);
    free(q);
}
