/* SPDX-License-Identifier: MIT */
/*
 * `qimu config` against the library, for one configuration (tests/integration/config_q30_test.py
 * writes the files and the expectations):
 *   CASE_CONFIG  defines case_config(): qimu_cf_config_default_f32() and the case's options as
 *                field assignments, so every field not named keeps the C default;
 *   CASE_F32     (when EXPECT_F32_OK) what `qimu config` emitted: emitted_f32;
 *   CASE_Q30     (when EXPECT_Q30_OK) what `qimu config --q30` emitted: emitted_q30.
 * The program requires qimu_cf_config_check() and qimu_cf_config_to_q30() to accept exactly when
 * the tool did, and every field of both emitted initializers to equal the C configuration and
 * its conversion (floats bit for bit). Prints each differing field; exit status 1 if any.
 */
#include "qimu/cf_q30.h"

#include <stdio.h>
#include <string.h>

#include CASE_CONFIG
#if EXPECT_F32_OK
#include CASE_F32
#endif
#if EXPECT_Q30_OK
#include CASE_Q30
#endif

static int bad;

#if EXPECT_F32_OK || EXPECT_Q30_OK
static void same(const char *field, const void *emitted, const void *c, size_t size, long e, long v)
{
    if (memcmp(emitted, c, size) != 0) {
        printf("%s: emitted %ld, the library %ld\n", field, e, v);
        bad = 1;
    }
}
#endif

/* A float field compared bit for bit, printed as its bits. */
#define SAME_F(a, b, f)                                                                            \
    do {                                                                                           \
        unsigned long ua = 0, ub = 0;                                                             \
        memcpy(&ua, &(a).f, 4);                                                                    \
        memcpy(&ub, &(b).f, 4);                                                                    \
        same(#f, &(a).f, &(b).f, sizeof(a).f, (long)ua, (long)ub);                                \
    } while (0)
#define SAME_I(a, b, f) same(#f, &(a).f, &(b).f, sizeof(a).f, (long)(a).f, (long)(b).f)

int main(void)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 q;
    case_config(&cfg);
    int f32_ok = qimu_cf_config_check(&cfg) == QIMU_CF_OK;
    int q30_ok = qimu_cf_config_to_q30(&cfg, &q) == QIMU_CF_OK;
    if (f32_ok != EXPECT_F32_OK || q30_ok != EXPECT_Q30_OK) {
        printf("qimu_cf_config_check %s, qimu_cf_config_to_q30 %s; qimu config %s, --q30 %s\n",
               f32_ok ? "accepts" : "refuses", q30_ok ? "accepts" : "refuses",
               EXPECT_F32_OK ? "accepted" : "refused", EXPECT_Q30_OK ? "accepted" : "refused");
        return 1;
    }
#if EXPECT_F32_OK
    SAME_F(emitted_f32, cfg, sample_rate_hz);
    SAME_I(emitted_f32, cfg, earth_frame);
    SAME_F(emitted_f32, cfg, alignment.w);
    SAME_F(emitted_f32, cfg, alignment.x);
    SAME_F(emitted_f32, cfg, alignment.y);
    SAME_F(emitted_f32, cfg, alignment.z);
    SAME_F(emitted_f32, cfg, tau_accel_s);
    SAME_F(emitted_f32, cfg, tau_mag_s);
    SAME_F(emitted_f32, cfg, startup_s);
    SAME_F(emitted_f32, cfg, bias_tau_motion_s);
    SAME_F(emitted_f32, cfg, rest_tau_s);
    SAME_F(emitted_f32, cfg, bias_limit_rad_s);
    SAME_F(emitted_f32, cfg, rest_gyro_rad_s);
    SAME_F(emitted_f32, cfg, rest_accel_m_s2);
    SAME_F(emitted_f32, cfg, rest_time_s);
    SAME_F(emitted_f32, cfg, accel_reject_rad);
    SAME_F(emitted_f32, cfg, accel_recovery_s);
    SAME_F(emitted_f32, cfg, mag_tol);
    SAME_F(emitted_f32, cfg, mag_reject_max_s);
    SAME_F(emitted_f32, cfg, gyro_range_rad_s);
    SAME_F(emitted_f32, cfg, max_gap_s);
    SAME_F(emitted_f32, cfg, mag_rate_hz);
#endif
#if EXPECT_Q30_OK
    SAME_I(emitted_q30, q, align.w);
    SAME_I(emitted_q30, q, align.x);
    SAME_I(emitted_q30, q, align.y);
    SAME_I(emitted_q30, q, align.z);
    SAME_I(emitted_q30, q, dt);
    SAME_I(emitted_q30, q, bias_limit);
    SAME_I(emitted_q30, q, max_gap);
    SAME_I(emitted_q30, q, gyro_range);
    SAME_I(emitted_q30, q, rest_gyro);
    SAME_I(emitted_q30, q, rest_accel2);
    SAME_I(emitted_q30, q, mag_dt);
    SAME_I(emitted_q30, q, accel_sin);
    SAME_I(emitted_q30, q, mag_tol2);
    SAME_I(emitted_q30, q, startup);
    SAME_I(emitted_q30, q, rest_time);
    SAME_I(emitted_q30, q, rest_tau);
    SAME_I(emitted_q30, q, accel_recovery);
    SAME_I(emitted_q30, q, mag_reject_max);
    for (unsigned i = 0; i < (unsigned)QIMU_CF_Q30_GAINS; i++) {
        SAME_I(emitted_q30, q, gain_m[i]);
        SAME_I(emitted_q30, q, gain_s[i]);
    }
    SAME_I(emitted_q30, q, earth_frame);
#endif
    return bad;
}
