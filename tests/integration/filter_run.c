/* SPDX-License-Identifier: MIT */
/*
 * One program, valid C99 and C++11: both filters (cf_f32 and cf_q30) over a deterministic
 * synthetic 9D input, every quaternion printed. tests/integration/integration.mk builds it with
 * gcc as C and with g++ and clang++ as C++ (-std=c++11 -Wall -Wextra -pedantic -Werror), each
 * linked with the C build of libqimu.a through qimu/qimu.h alone, and compare_runs.py requires
 * the C++ runs to print what the C run prints (fixed point exactly, float within
 * QUAT_TOL, compare_runs.py).
 *
 * The inputs are integers in the fixed-point input formats, and the float inputs the same
 * values scaled by a power of two, so both filters see the same numbers.
 */
#include <qimu/qimu.h>

#include <stdio.h>

#define SAMPLES 2000
#define RATE_HZ 200

/* A bounded, non-periodic-looking input: a triangle wave per axis, in Q7.25 rad/s, Q16.16
 * m/s^2 and Q16.16 uT. */
static int32_t tri(int32_t i, int32_t period, int32_t amp)
{
    int32_t p = i % period;
    int32_t half = period / 2;
    return (p < half ? p : period - p) * (2 * amp / period) - amp / 2;
}

static float scaled(int32_t raw, float lsb)
{
    return (float)raw * lsb;
}

int main(void)
{
    const float q25 = 1.0f / 33554432.0f, q16 = 1.0f / 65536.0f;
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 cq;
    qimu_cf_f32 ff;
    qimu_cf_q30 fq;
    int32_t i;

    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = (float)RATE_HZ;
    if (qimu_cf_init_f32(&ff, &cfg) != QIMU_CF_OK || qimu_cf_config_to_q30(&cfg, &cq) != QIMU_CF_OK ||
        qimu_cf_init_q30(&fq, &cq) != QIMU_CF_OK) {
        fprintf(stderr, "filter_run: configuration refused\n");
        return 1;
    }
    printf("version %lu\n", (unsigned long)qimu_version());
    for (i = 0; i < SAMPLES; i++) {
        qimu_vec3_i32 g, a, m;
        qimu_vec3_f32 gf, af, mf;
        qimu_quat_f32 qf;
        qimu_quat_q30 qq;
        g.x = tri(i, 400, 1 << 25);
        g.y = tri(i + 50, 300, 1 << 24);
        g.z = tri(i + 10, 500, 3 << 24);
        a.x = tri(i, 120, 2 << 16);
        a.y = tri(i + 7, 90, 1 << 16);
        a.z = 642689 + tri(i, 70, 1 << 15);
        m.x = 20 << 16;
        m.y = tri(i, 250, 10 << 16);
        m.z = -(40 << 16);
        gf.x = scaled(g.x, q25);
        gf.y = scaled(g.y, q25);
        gf.z = scaled(g.z, q25);
        af.x = scaled(a.x, q16);
        af.y = scaled(a.y, q16);
        af.z = scaled(a.z, q16);
        mf.x = scaled(m.x, q16);
        mf.y = scaled(m.y, q16);
        mf.z = scaled(m.z, q16);
        qimu_cf_update_f32(&ff, &gf, &af, &mf);
        qimu_cf_update_q30(&fq, &g, &a, &m);
        qf = qimu_cf_quat_f32(&ff);
        qq = qimu_cf_quat_q30(&fq);
        printf("%ld f32 %.9g %.9g %.9g %.9g flags %u q30 %ld %ld %ld %ld flags %u\n", (long)i,
               (double)qf.w, (double)qf.x, (double)qf.y, (double)qf.z,
               (unsigned)qimu_cf_flags_f32(&ff), (long)qq.w, (long)qq.x, (long)qq.y, (long)qq.z,
               (unsigned)qimu_cf_flags_q30(&fq));
    }
    return 0;
}
