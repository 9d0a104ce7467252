/* SPDX-License-Identifier: MIT */
/*
 * Tests of the fixed-point complementary filter that have no float twin: the limits of the
 * fixed-point formats in the configuration, raw extreme inputs, the norm in Q2.30 LSB, and
 * lock-step agreement with the float filter on the same inputs (through cf_adapter.h). The
 * behaviour tests it shares with the float filter are in test_cf_behaviour.c (suite cf_q30 too).
 */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "cf_adapter.h"
#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "quat_ref_f64.h"

#define CQ_RATE_HZ CFT_RATE_HZ
#define CQ_DT      CFT_DT
#define CQ_DEG     CFA_DEG

/* | |q| - 1 | of the state [1]: a few LSB of Q2.30. */
#define CQ_NORM_TOL 1e-8
/* | |q| - 1 | after every update on the fast path (steps below 2^-4 rad) [1]: 4 LSB of Q2.30,
 * docs/fixed-point.md, "Normalization". */
#define CQ_FAST_NORM_TOL (4.0 / 1073741824.0)
/* Fixed vs float filter in lock step on the same inputs: orientation [deg], and the bias
 * estimates as the sum of the three axes' differences [rad/s]. */
#define CQ_AGREE_TOL_DEG        0.01
#define CQ_AGREE_BIAS_TOL_RAD_S 1e-5

Test(cf_q30, bad_config_is_rejected_and_leaves_output)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 out;
    memset(&out, 0x5A, sizeof out);
    unsigned char before[sizeof out];
    memcpy(before, &out, sizeof out);
    /* Limits of the fixed-point formats (a field out of the float range: cf_q30 suite's
     * bad_config_is_rejected_and_leaves_object in test_cf_behaviour.c). */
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

Test(cf_q30, fast_path_norm_stays_within_a_few_lsb)
{
    /* Random rates up to 5 rad/s per axis at 100 Hz: every step takes the fast exponential
     * map and the first-order normalization. */
    cfa_filter cf;
    cfa_make(&cf, CFA_Q30, NULL);
    cft_truth t = cft_at(0.3, -0.2, 0.1);
    qref_rng rng = {29};
    double worst = 0.0;
    for (int i = 0; i < 100000; i++) {
        if (i % 50 == 0) {
            t.w.x = qref_uniform(&rng, -5.0, 5.0);
            t.w.y = qref_uniform(&rng, -5.0, 5.0);
            t.w.z = qref_uniform(&rng, -5.0, 5.0);
        }
        cfa_step(&cf, &t, i % 2);
        double e = cfa_norm_err(&cf);
        worst = e > worst ? e : worst;
    }
    cr_assert_lt(worst, CQ_FAST_NORM_TOL, "worst | |q| - 1 | = %g", worst);
}

Test(cf_q30, norm_stays_bounded_on_random_extreme_inputs)
{
    cfa_filter cf;
    cfa_make(&cf, CFA_Q30, NULL);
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
        qimu_cf_update_dt_q30(&cf.q, &g, &a, i % 2 ? &m : NULL, dt);
        cr_assert_lt(cfa_norm_err(&cf), CQ_NORM_TOL, "step %d: %g", i, cfa_norm_err(&cf));
    }
}

/* Fixed and float filter in lock step over rotation, a rest, a sustained acceleration and a
 * magnetic disturbance; the magnetometer on every mag_every-th sample (NULL between). */
static void cq_lock_step(qimu_cf_config_f32 *cfg, int mag_every, int per_sample_dt)
{
    cfa_filter ff, cf;
    cfa_make(&ff, CFA_F32, cfg);
    cfa_make(&cf, CFA_Q30, cfg);
    cft_truth t = cft_at(0.7, -0.3, 0.4);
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
        qimu_vec3_f32 g, a, m;
        cft_sense(&t, &g, &a, &m);
        g.x += 0.01f; /* a gyro bias, the same in both */
        const qimu_vec3_f32 *mp = i % mag_every == 0 ? &m : NULL;
        if (per_sample_dt) {
            /* dt alternating 0.9 and 1.1 times the configured step */
            float dt = (float)(CQ_DT * (i % 2 ? 1.1 : 0.9));
            cfa_update_dt(&ff, &g, &a, mp, dt);
            cfa_update_dt(&cf, &g, &a, mp, dt);
        } else {
            cfa_update(&ff, &g, &a, mp);
            cfa_update(&cf, &g, &a, mp);
        }
        double e = qref_angle_between(cfa_quat(&ff), cfa_quat(&cf)) / CQ_DEG;
        worst = e > worst ? e : worst;
        sum2 += e * e;
        flag_diffs += cfa_flags(&cf) != cfa_flags(&ff);
        qref_vec bf = cfa_bias(&ff), bq = cfa_bias(&cf);
        double db = fabs(bf.x - bq.x) + fabs(bf.y - bq.y) + fabs(bf.z - bq.z);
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

/* A time step longer than rest_time_s on the samples that declare a rest: the fixed-point rest
 * timer is set, not stepped back by dt (which wrapped), so BIAS_VALID follows the float
 * filter's after rest_tau_s / 2 and not at once. */
Test(cf_q30, long_step_at_rest_declares_as_float)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.rest_time_s = 0.3f;
    cfg.max_gap_s = 0.9f;
    cfa_filter cf, cq;
    cfa_make(&cf, CFA_F32, &cfg);
    cfa_make(&cq, CFA_Q30, &cfg);
    cft_truth t = cft_at(0.3, 0.2, -0.1);
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int i = 0; i < 150; i++) {
        float dt_s = (i == 2 || i == 3) ? 0.4f : 0.01f;
        cfa_update_dt(&cf, &g, &a, NULL, dt_s);
        cfa_update_dt(&cq, &g, &a, NULL, dt_s);
        cr_assert_eq(cfa_flags(&cq), cfa_flags(&cf), "sample %d: 0x%x vs 0x%x", i, cfa_flags(&cq),
                     cfa_flags(&cf));
    }
    cr_assert(cfa_flags(&cq) & QIMU_CF_FLAG_BIAS_VALID);
}
