/* SPDX-License-Identifier: MIT */
/*
 * The float filter on hostile input: finite but absurd samples, tiny time steps, bursts of
 * skipped samples and configurations at the edge of what init accepts. After every update the
 * state must be finite with |q| within 1e-5 of 1 (cf_f32.h), no update may hang (each test has
 * a time limit), and the estimate must come back to the truth of a known motion
 * (cf_truth_f64.h) once good samples resume.
 */
#include <criterion/criterion.h>
#include <math.h>

#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "quat_ref_f64.h"

#define HOST_DEG (3.14159265358979323846 / 180.0)
/* The documented bound on the state quaternion's norm. */
#define HOST_NORM_TOL 1e-5
/* Inclination error allowed once the filter has had this long to recover [s] and [deg]: the
 * motion's steady-state error with clean samples is below 0.1 deg. */
#define HOST_RECOVER_S   10.0
#define HOST_RECOVER_DEG 0.5
/* A burst of skipped gyro samples shorter than max_gap_s loses the rotation it spans; this long
 * after it the inclination error must be below HOST_BURST_DEG (the failure: 6-13 deg). */
#define HOST_BURST_AFTER_S 30.0
#define HOST_BURST_DEG     1.0
/* Largest gyro bias the filter may have learned from a burst [deg/s] (the motion has none). */
#define HOST_BURST_BIAS_DEG_S 0.1

/* A tumbling motion: rates up to about 1 rad/s on every axis, changing over seconds. */
static void host_rates(cft_truth *t, double time_s)
{
    t->w.x = 0.8 * sin(0.7 * time_s);
    t->w.y = 0.6 * cos(0.5 * time_s);
    t->w.z = 1.0 * sin(0.3 * time_s + 0.4);
}

static void host_make(qimu_cf_f32 *cf)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = (float)CFT_RATE_HZ;
    cr_assert_eq(qimu_cf_init_f32(cf, &cfg), QIMU_CF_OK);
}

/* The state is finite and its quaternion a unit one (the header's promise), read from the
 * object itself, not through the getters (which normalize). */
static void host_check_state(const qimu_cf_f32 *cf, const char *what)
{
    const float v[] = {cf->q.w,      cf->q.x,         cf->q.y,       cf->q.z,       cf->bias.x,
                       cf->bias.y,   cf->bias.z,      cf->gyro_lp.x, cf->gyro_lp.y, cf->gyro_lp.z,
                       cf->acc_lp_x, cf->acc_lp_y,    cf->mag_ref_h, cf->mag_ref_z, cf->t_startup,
                       cf->t_rest,   cf->t_accel_rej, cf->t_mag_rej};
    for (unsigned i = 0; i < sizeof v / sizeof v[0]; i++) {
        cr_assert(isfinite(v[i]), "%s: state member %u is %g", what, i, (double)v[i]);
    }
    double n = sqrt((double)cf->q.w * cf->q.w + (double)cf->q.x * cf->q.x +
                    (double)cf->q.y * cf->q.y + (double)cf->q.z * cf->q.z);
    cr_assert(fabs(n - 1.0) <= HOST_NORM_TOL, "%s: |q| = %.9f", what, n);
}

static double host_incl_deg(const qimu_cf_f32 *cf, qref_quat truth)
{
    qref_vec up = {0.0, 0.0, 1.0};
    return qref_vec_angle(qref_vec_from_f32(qimu_cf_gravity_f32(cf)),
                          qref_rotate(qref_conj(truth), up)) /
           HOST_DEG;
}

static double host_bias_deg_s(const qimu_cf_f32 *cf)
{
    qimu_vec3_f32 b = qimu_cf_bias_f32(cf);
    return sqrt((double)b.x * b.x + (double)b.y * b.y + (double)b.z * b.z) / HOST_DEG;
}

/* The motion from *time_s for seconds, clean samples, 6D or 9D; the state checked each time. */
static void host_run(qimu_cf_f32 *cf, cft_truth *t, double *time_s, double seconds, int mag)
{
    int n = (int)(seconds * CFT_RATE_HZ + 0.5);
    for (int i = 0; i < n; i++) {
        qimu_vec3_f32 g, a, m;
        host_rates(t, *time_s);
        cft_sense(t, &g, &a, &m);
        qimu_cf_update_f32(cf, &g, &a, mag ? &m : NULL);
        host_check_state(cf, "clean sample");
        cft_advance(t);
        *time_s += CFT_DT;
    }
}

/* One hostile sample: which input it replaces and with what. */
typedef struct {
    const char *name;
    int input; /* 0 gyro, 1 accel, 2 mag */
    float x, y, z;
} host_sample;

static const host_sample HOST_SAMPLES[] = {
    {"accel 1e18 m/s^2", 1, 1e18f, 0.0f, 0.0f},
    {"accel 1e15 m/s^2", 1, 0.0f, 1e15f, -1e15f},
    {"accel 1e6 m/s^2", 1, 1e6f, 0.0f, 0.0f},
    {"accel 3e38 m/s^2", 1, 3e38f, -3e38f, 3e38f},
    {"accel denormal", 1, 1e-40f, -1e-40f, 1e-41f},
    {"accel NaN", 1, NAN, 0.0f, 9.8f},
    {"accel -Inf", 1, -INFINITY, 0.0f, 9.8f},
    {"gyro 1e10 rad/s", 0, 1e10f, -1e10f, 1e10f},
    {"gyro 3e38 rad/s", 0, 3e38f, 3e38f, 3e38f},
    {"gyro 200 rad/s", 0, 0.0f, 200.0f, 0.0f},
    {"gyro NaN", 0, NAN, 0.0f, 0.0f},
    {"gyro Inf", 0, 0.0f, INFINITY, 0.0f},
    {"mag 1e19 uT", 2, 1e19f, 1e19f, 0.0f},
    {"mag 1.84e19 uT", 2, 1.84e19f, 0.0f, 0.0f},
    {"mag 3e38 uT", 2, 3e38f, 3e38f, 3e38f},
    {"mag NaN", 2, NAN, 20.0f, -40.0f},
};

/* Each hostile sample as the first sample and again once settled, 6D and 9D: no update hangs,
 * the state stays finite, and HOST_RECOVER_S later the inclination is within HOST_RECOVER_DEG. */
Test(cf_hostile, every_hostile_sample_first_and_settled, .timeout = 60.0)
{
    for (unsigned s = 0; s < sizeof HOST_SAMPLES / sizeof HOST_SAMPLES[0]; s++) {
        const host_sample *h = &HOST_SAMPLES[s];
        for (int mag = 0; mag <= 1; mag++) {
            for (int settled = 0; settled <= 1; settled++) {
                qimu_cf_f32 cf;
                host_make(&cf);
                cft_truth t = cft_at(0.3, 0.2, -0.4);
                double time_s = 0.0;
                if (settled) {
                    host_run(&cf, &t, &time_s, 5.0, mag);
                }
                qimu_vec3_f32 g, a, m, bad = {h->x, h->y, h->z};
                host_rates(&t, time_s);
                cft_sense(&t, &g, &a, &m);
                qimu_cf_update_f32(&cf, h->input == 0 ? &bad : &g, h->input == 1 ? &bad : &a,
                                   h->input == 2 ? &bad : (mag ? &m : NULL));
                host_check_state(&cf, h->name);
                cft_advance(&t);
                time_s += CFT_DT;
                host_run(&cf, &t, &time_s, HOST_RECOVER_S, mag);
                double e = host_incl_deg(&cf, t.q);
                cr_expect_leq(e, HOST_RECOVER_DEG, "%s (%s, %s): inclination %.3f deg after %.0f s",
                              h->name, mag ? "9D" : "6D", settled ? "settled" : "first", e,
                              HOST_RECOVER_S);
            }
        }
    }
}

/* The two reproducers, measured: a settled 1e6 m/s^2 sample (65.9 deg of tilt error
 * 10 s later before the bound) and a first (1e18, 0, 0) m/s^2 sample followed by a good one
 * (an endless loop before). Both are bad samples now: counted and flagged. */
Test(cf_hostile, huge_accel_samples_are_skipped_and_counted, .timeout = 10.0)
{
    qimu_cf_f32 cf;
    host_make(&cf);
    qimu_vec3_f32 g = {0.0f, 0.0f, 0.0f}, huge = {1e18f, 0.0f, 0.0f}, a = {0.0f, 0.0f, 9.8f};
    qimu_cf_update_f32(&cf, &g, &huge, NULL);
    cr_expect(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_ACCEL);
    cr_expect(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING);
    qimu_cf_update_f32(&cf, &g, &a, NULL);
    host_check_state(&cf, "good sample after (1e18, 0, 0)");
    cr_expect_eq(qimu_cf_skipped_f32(&cf).accel, 1);
    cr_expect_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_ACCEL, 0);

    /* |a| at the bound is a sample, just beyond it is not. */
    qimu_vec3_f32 at = {0.0f, 0.0f, QIMU_CF_ACCEL_LIMIT_M_S2};
    qimu_vec3_f32 beyond = {0.0f, 0.0f, QIMU_CF_ACCEL_LIMIT_M_S2 * 1.001f};
    qimu_cf_update_f32(&cf, &g, &at, NULL);
    cr_expect_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_ACCEL, 0);
    qimu_cf_update_f32(&cf, &g, &beyond, NULL);
    cr_expect(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_BAD_ACCEL);
    cr_expect_eq(qimu_cf_skipped_f32(&cf).accel, 2);
}

/* A gyro sample beyond QIMU_CF_GYRO_LIMIT_RAD_S with an unknown full scale is over-range and
 * saturated: the start-up gains re-converge the estimate, flagged until the start-up ends. */
Test(cf_hostile, gyro_beyond_the_bound_is_over_range, .timeout = 10.0)
{
    qimu_cf_f32 cf;
    host_make(&cf);
    cft_truth t = cft_at(0.0, 0.1, 0.2);
    double time_s = 0.0;
    host_run(&cf, &t, &time_s, 3.0, 0);
    cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_INITIALIZING, 0);
    qimu_vec3_f32 g = {1e10f, 0.0f, 0.0f}, a, m, gt;
    cft_sense(&t, &gt, &a, &m);
    qimu_cf_update_f32(&cf, &g, &a, NULL);
    uint16_t f = qimu_cf_flags_f32(&cf);
    cr_expect(f & QIMU_CF_FLAG_GYRO_OVERRANGE);
    cr_expect(f & QIMU_CF_FLAG_INITIALIZING, "re-converging from the over-range sample on");
    cr_expect_eq(f & QIMU_CF_FLAG_BAD_GYRO, 0);
    host_check_state(&cf, "gyro 1e10 rad/s");
    /* the hand stops here: the start-up phase ends after startup_s (1 s) */
    for (int i = 0; i < 90; i++) {
        qimu_vec3_f32 still = {0.0f, 0.0f, 0.0f};
        qimu_cf_update_f32(&cf, &still, &a, NULL);
    }
    cr_expect(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GYRO_OVERRANGE, "carried while re-converging");
    for (int i = 0; i < 20; i++) {
        qimu_vec3_f32 still = {0.0f, 0.0f, 0.0f};
        qimu_cf_update_f32(&cf, &still, &a, NULL);
    }
    cr_expect_eq(qimu_cf_flags_f32(&cf) & (QIMU_CF_FLAG_INITIALIZING | QIMU_CF_FLAG_GYRO_OVERRANGE),
                 0);
    /* 98 % of the bound is over-range, just below it is not. */
    qimu_cf_f32 c2;
    host_make(&c2);
    host_run(&c2, &t, &time_s, 3.0, 0);
    qimu_vec3_f32 below = {0.979f * QIMU_CF_GYRO_LIMIT_RAD_S, 0.0f, 0.0f};
    qimu_cf_update_f32(&c2, &below, &a, NULL);
    cr_expect_eq(qimu_cf_flags_f32(&c2) & QIMU_CF_FLAG_GYRO_OVERRANGE, 0);
    qimu_vec3_f32 at = {0.0f, -0.98f * QIMU_CF_GYRO_LIMIT_RAD_S, 0.0f};
    qimu_cf_update_f32(&c2, &at, &a, NULL);
    cr_expect(qimu_cf_flags_f32(&c2) & QIMU_CF_FLAG_GYRO_OVERRANGE);
}

/* Time steps below QIMU_CF_DT_MIN_S are skipped (dt = 1.4e-45 made the gains 0/0 before). */
Test(cf_hostile, tiny_time_steps, .timeout = 10.0)
{
    const float dts[] = {1.4e-45f, 1e-30f, 1e-7f, 0.99e-6f, -0.0f, NAN};
    for (unsigned i = 0; i < sizeof dts / sizeof dts[0]; i++) {
        qimu_cf_f32 cf;
        host_make(&cf);
        cft_truth t = cft_at(0.0, 0.3, 0.0);
        double time_s = 0.0;
        for (int mag = 0; mag <= 1; mag++) {
            host_run(&cf, &t, &time_s, 0.5, mag); /* start-up, then running */
            for (int k = 0; k < 3; k++) {
                qimu_vec3_f32 g, a, m;
                cft_sense(&t, &g, &a, &m);
                qimu_cf_update_dt_f32(&cf, &g, &a, mag ? &m : NULL, dts[i]);
                cr_expect(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_DT_INVALID, "dt %g",
                          (double)dts[i]);
                host_check_state(&cf, "tiny dt");
            }
        }
    }
    /* The shortest accepted step runs, in the start-up phase (the magnetometer interval over
     * the step) and after it. */
    qimu_cf_f32 cf;
    host_make(&cf);
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.mag_rate_hz = 20.0f;
    cr_assert_eq(qimu_cf_init_f32(&cf, &cfg), QIMU_CF_OK);
    cft_truth t = cft_at(0.0, 0.3, 0.0);
    for (int k = 0; k < 300; k++) {
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        qimu_cf_update_dt_f32(&cf, &g, &a, &m, k % 2 ? QIMU_CF_DT_MIN_S : 0.01f);
        cr_assert_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_DT_INVALID, 0);
        host_check_state(&cf, "dt at the minimum");
    }
}

/* Configurations that made the update non-finite, or that no bounded input keeps finite, are
 * refused by init (and so by the fixed-point conversion, which validates through it). */
Test(cf_hostile, configs_beyond_the_bounds_are_refused)
{
    struct {
        const char *name;
        size_t offset;
        float value;
    } bad[] = {
        {"bias_tau_motion_s", offsetof(qimu_cf_config_f32, bias_tau_motion_s), 1.4e-45f},
        {"bias_tau_motion_s", offsetof(qimu_cf_config_f32, bias_tau_motion_s), 0.001f},
        {"max_gap_s", offsetof(qimu_cf_config_f32, max_gap_s), 10.5f},
        {"sample_rate_hz", offsetof(qimu_cf_config_f32, sample_rate_hz), 2e5f},
        {"gyro_range_rad_s", offsetof(qimu_cf_config_f32, gyro_range_rad_s), 129.0f},
        {"bias_limit_rad_s", offsetof(qimu_cf_config_f32, bias_limit_rad_s), 1e30f},
        {"rest_gyro_rad_s", offsetof(qimu_cf_config_f32, rest_gyro_rad_s), 1e30f},
        {"rest_accel_m_s2", offsetof(qimu_cf_config_f32, rest_accel_m_s2), 1e30f},
        {"mag_tol", offsetof(qimu_cf_config_f32, mag_tol), 1e30f},
        {"mag_rate_hz", offsetof(qimu_cf_config_f32, mag_rate_hz), INFINITY},
        {"tau_accel_s", offsetof(qimu_cf_config_f32, tau_accel_s), NAN},
    };
    for (unsigned i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        qimu_cf_config_f32 c;
        qimu_cf_config_default_f32(&c);
        memcpy((char *)&c + bad[i].offset, &bad[i].value, sizeof(float));
        qimu_cf_f32 cf;
        memset(&cf, 0x5A, sizeof cf);
        unsigned char before[sizeof cf];
        memcpy(before, &cf, sizeof cf);
        cr_expect_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_BAD_CONFIG, "%s = %g", bad[i].name,
                     (double)bad[i].value);
        cr_expect_eq(memcmp(before, &cf, sizeof cf), 0, "%s: the object was changed", bad[i].name);
        qimu_cf_config_q30 q;
        cr_expect_eq(qimu_cf_config_to_q30(&c, &q), QIMU_CF_BAD_CONFIG, "%s (q30)", bad[i].name);
    }
    /* Accepted by the float filter, but a limit the fixed-point format rounds to zero: the
     * conversion refuses it (before, qimu_cf_init_q30() refused what the conversion made). */
    struct {
        const char *name;
        size_t offset;
    } tiny[] = {
        {"rest_accel_m_s2", offsetof(qimu_cf_config_f32, rest_accel_m_s2)},
        {"rest_gyro_rad_s", offsetof(qimu_cf_config_f32, rest_gyro_rad_s)},
        {"mag_tol", offsetof(qimu_cf_config_f32, mag_tol)},
        {"max_gap_s", offsetof(qimu_cf_config_f32, max_gap_s)},
    };
    for (unsigned i = 0; i < sizeof tiny / sizeof tiny[0]; i++) {
        qimu_cf_config_f32 c;
        qimu_cf_config_default_f32(&c);
        const float v = 1e-6f;
        memcpy((char *)&c + tiny[i].offset, &v, sizeof v);
        qimu_cf_f32 cf;
        cr_expect_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_OK, "%s (f32)", tiny[i].name);
        qimu_cf_config_q30 q;
        memset(&q, 0x5A, sizeof q);
        unsigned char before[sizeof q];
        memcpy(before, &q, sizeof q);
        cr_expect_eq(qimu_cf_config_to_q30(&c, &q), QIMU_CF_BAD_CONFIG, "%s (q30)", tiny[i].name);
        cr_expect_eq(memcmp(before, &q, sizeof q), 0, "%s: the output was changed", tiny[i].name);
    }
    /* The bounds themselves are accepted. */
    qimu_cf_config_f32 c;
    qimu_cf_config_default_f32(&c);
    c.max_gap_s = QIMU_CF_MAX_GAP_LIMIT_S;
    c.gyro_range_rad_s = QIMU_CF_GYRO_LIMIT_RAD_S;
    c.bias_limit_rad_s = QIMU_CF_GYRO_LIMIT_RAD_S;
    c.bias_tau_motion_s = 0.0f;
    qimu_cf_f32 cf;
    cr_expect_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_OK);
    c.sample_rate_hz = QIMU_CF_RATE_LIMIT_HZ;
    cr_expect_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_OK);
}

/* A first still sample of 2 g (a still sensor on a centrifuge, or a wrong full scale): the rest
 * detector's 16-bit low-pass is saturated, not overflowed (undefined behaviour before, caught
 * by the sanitizer variant's float-cast-overflow check). */
Test(cf_hostile, first_still_sample_of_two_g)
{
    qimu_cf_f32 cf;
    host_make(&cf);
    qimu_vec3_f32 g = {0.0f, 0.0f, 0.0f}, a = {0.0f, 0.0f, 19.6f};
    for (int i = 0; i < 400; i++) {
        qimu_cf_update_f32(&cf, &g, &a, NULL);
        host_check_state(&cf, "2 g at rest");
    }
    for (int i = 0; i < 3; i++) {
        cr_expect_leq(abs(cf.acc_ref[i]), 32767);
    }
    /* 2 g is never rest: an axis beyond 1.58 g is not still. */
    cr_expect_eq(qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_AT_REST, 0);
}

/* Any finite nonzero quaternion sets the orientation, whatever its norm; zero and non-finite
 * ones are ignored. */
Test(cf_hostile, set_quat_of_any_finite_norm)
{
    const float scales[] = {1e30f, 1e-40f, 3e38f, 1.4e-45f, 1.0f};
    qref_quat want = qref_normalize((qref_quat){0.5, -0.5, 0.1, 0.7});
    for (unsigned i = 0; i < sizeof scales / sizeof scales[0]; i++) {
        qimu_cf_f32 cf;
        host_make(&cf);
        float s = scales[i];
        /* at 1.4e-45 only one component survives: set that one alone */
        qimu_quat_f32 q = s < 1e-44f ? (qimu_quat_f32){0.0f, s, 0.0f, 0.0f}
                                     : (qimu_quat_f32){(float)want.w * s, (float)want.x * s,
                                                       (float)want.y * s, (float)want.z * s};
        qref_quat expect = s < 1e-44f ? (qref_quat){0.0, 1.0, 0.0, 0.0} : want;
        qimu_cf_set_quat_f32(&cf, &q);
        double err = qref_angle_between(qref_from_f32(qimu_cf_quat_f32(&cf)), expect);
        cr_expect_lt(err / HOST_DEG, 1e-3, "scale %g: %.6f deg", (double)s, err / HOST_DEG);
        host_check_state(&cf, "set_quat");
    }
    qimu_cf_f32 cf;
    host_make(&cf);
    qimu_quat_f32 id = qimu_cf_quat_f32(&cf);
    const qimu_quat_f32 ignored[] = {
        {0.0f, 0.0f, 0.0f, 0.0f}, {NAN, 0.0f, 0.0f, 1.0f}, {INFINITY, 0.0f, 0.0f, 0.0f}};
    for (unsigned i = 0; i < 3; i++) {
        qimu_cf_set_quat_f32(&cf, &ignored[i]);
        qimu_quat_f32 q = qimu_cf_quat_f32(&cf);
        cr_expect(q.w == id.w && q.x == id.x && q.y == id.y && q.z == id.z, "case %u", i);
    }
}

/* A burst of skipped (NaN) gyro samples during motion, of each length: longer than max_gap_s
 * it is a gap (GAP, start-up re-entered); HOST_BURST_AFTER_S after any burst the inclination is
 * within HOST_BURST_DEG and the learned bias within HOST_BURST_BIAS_DEG_S (the motion has none).
 * Both entry points: NaN gyro samples at the fixed rate and with update_dt (a good dt). */
Test(cf_hostile, bursts_of_skipped_samples, .timeout = 60.0)
{
    const double bursts_s[] = {0.05, 0.3, 0.49, 0.6, 2.0, 20.0};
    for (int via_dt = 0; via_dt <= 1; via_dt++) {
        for (unsigned b = 0; b < sizeof bursts_s / sizeof bursts_s[0]; b++) {
            qimu_cf_f32 cf;
            host_make(&cf);
            cft_truth t = cft_at(0.0, 0.2, 0.1);
            double time_s = 0.0;
            host_run(&cf, &t, &time_s, 20.0, 0);
            int n = (int)(bursts_s[b] * CFT_RATE_HZ + 0.5), gap = 0;
            for (int i = 0; i < n; i++) {
                qimu_vec3_f32 g, a, m, nan_g = {NAN, NAN, NAN};
                host_rates(&t, time_s);
                cft_sense(&t, &g, &a, &m);
                if (via_dt) {
                    qimu_cf_update_dt_f32(&cf, &nan_g, &a, NULL, (float)CFT_DT);
                } else {
                    qimu_cf_update_f32(&cf, &nan_g, &a, NULL);
                }
                gap |= (qimu_cf_flags_f32(&cf) & QIMU_CF_FLAG_GAP) != 0;
                host_check_state(&cf, "burst");
                cft_advance(&t);
                time_s += CFT_DT;
            }
            cr_expect_eq(gap, bursts_s[b] > 0.5 + 1e-9, "%.2f s burst: gap flagged %d", bursts_s[b],
                         gap);
            host_run(&cf, &t, &time_s, HOST_BURST_AFTER_S, 0);
            double e = host_incl_deg(&cf, t.q), bias = host_bias_deg_s(&cf);
            cr_log_info("%.2f s burst (%s): inclination %.3f deg, bias %.4f deg/s %.0f s later",
                        bursts_s[b], via_dt ? "update_dt" : "update", e, bias, HOST_BURST_AFTER_S);
            cr_expect_leq(e, HOST_BURST_DEG, "%.2f s burst: %.3f deg", bursts_s[b], e);
            cr_expect_leq(bias, HOST_BURST_BIAS_DEG_S, "%.2f s burst: bias %.4f deg/s", bursts_s[b],
                          bias);
        }
    }
}

/* The first sample sets the shortest rotation from the measured up to +z in both arithmetics,
 * whichever branch computes it: a sensor on its side (a.z just below or above zero) starts at
 * one orientation, heading included, and the two filters agree on it (before, a.z < 0 took a
 * rotation of another heading, so a.z = -1e-7 m/s^2, 0 in fixed point, split them by up to
 * 180 deg in 6D). Exactly upside down is a half turn. */
#define HOST_INIT_TOL_DEG     1e-3
#define HOST_INIT_Q30_TOL_DEG 0.01

static qref_quat host_first_f32(qimu_vec3_f32 a)
{
    qimu_cf_f32 cf;
    host_make(&cf);
    qimu_vec3_f32 g = {0.0f, 0.0f, 0.0f};
    qimu_cf_update_f32(&cf, &g, &a, NULL);
    return qref_from_f32(qimu_cf_quat_f32(&cf));
}

static qref_quat host_first_q30(qimu_vec3_f32 a)
{
    qimu_cf_config_f32 c;
    qimu_cf_config_q30 q;
    qimu_cf_q30 cf;
    qimu_cf_config_default_f32(&c);
    cr_assert_eq(qimu_cf_config_to_q30(&c, &q), QIMU_CF_OK);
    cr_assert_eq(qimu_cf_init_q30(&cf, &q), QIMU_CF_OK);
    qimu_vec3_i32 g = {0, 0, 0};
    qimu_vec3_i32 ai = {(int32_t)lrintf(a.x * 65536.0f), (int32_t)lrintf(a.y * 65536.0f),
                        (int32_t)lrintf(a.z * 65536.0f)};
    qimu_cf_update_q30(&cf, &g, &ai, NULL);
    qimu_quat_q30 r = qimu_cf_quat_q30(&cf);
    const double s = 1.0 / 1073741824.0;
    return qref_normalize((qref_quat){r.w * s, r.x * s, r.y * s, r.z * s});
}

Test(cf_hostile, first_sample_one_rotation_across_the_branches)
{
    const float tilt_z[] = {-1e-7f, 0.0f, 1e-7f, -0.05f, 0.05f, -3.0f, -9.0f, -9.8f};
    for (unsigned i = 0; i < sizeof tilt_z / sizeof tilt_z[0]; i++) {
        float az = tilt_z[i], h = sqrtf(9.80665f * 9.80665f - az * az);
        qimu_vec3_f32 a = {0.6f * h, -0.8f * h, az};
        /* the shortest rotation taking a to +z, in double precision */
        double n = sqrt((double)a.x * a.x + (double)a.y * a.y + (double)a.z * a.z);
        qref_quat want = qref_normalize((qref_quat){1.0 + a.z / n, a.y / n, -a.x / n, 0.0});
        double ef = qref_angle_between(host_first_f32(a), want) / HOST_DEG;
        double eq = qref_angle_between(host_first_q30(a), want) / HOST_DEG;
        cr_expect_lt(ef, HOST_INIT_TOL_DEG, "a.z %g: f32 %.3g deg from the shortest rotation",
                     (double)az, ef);
        cr_expect_lt(eq, HOST_INIT_Q30_TOL_DEG, "a.z %g: q30 %.3g deg", (double)az, eq);
    }
    qimu_vec3_f32 down = {0.0f, 0.0f, -9.80665f};
    qref_quat half_x = {0.0, 1.0, 0.0, 0.0};
    cr_expect_lt(qref_angle_between(host_first_f32(down), half_x) / HOST_DEG, HOST_INIT_TOL_DEG);
    cr_expect_lt(qref_angle_between(host_first_q30(down), half_x) / HOST_DEG,
                 HOST_INIT_Q30_TOL_DEG);
}
