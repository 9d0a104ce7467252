/* SPDX-License-Identifier: MIT */
/*
 * Bench cases for qimu itself. Each numeric core is compiled in when its source exists (the
 * Makefile defines BENCH_HAVE_QIMU_F32 / BENCH_HAVE_QIMU_Q30; the float filter with the float
 * core, since lib/src/cf_f32.c is built on it).
 *
 * The filter (cf_f32), defaults at the bench rate, earth frame ENU as the inputs:
 *   6d         qimu_cf_update_f32(gyro, accel, NULL), the whole per-sample update;
 *   9d         qimu_cf_update_f32(gyro, accel, mag), the magnetometer passed when the sample has
 *              a new one (every sample of the main inputs; bench_sample.mag_new).
 * The state is the whole filter object (state, derived coefficients, kept configuration).
 * The fixed-point filter (cf_q30) has the same 6d / 9d cases and, at rest (rest_sample()):
 *   6d-rest, 9d-rest  a still, tilted sensor with a gyro bias, rest declared in the warm-up
 *                     and the rest-phase bias mean past rest_tau_s (gain dt / rest_tau_s);
 *   6d-rest-mean      the same with rest_tau_s = 8 s: the mean still forming (gain dt / t_in).
 *
 * Workloads of the quaternion core:
 *   integrate  one gyro step: q = integrate_gyro(q, omega, dt) (exact exponential map, then the
 *              drift policy), the propagation every filter update starts with;
 *   core6d     a 6D-shaped micro-workload: integrate, rotate the accelerometer sample into the
 *              earth frame with the new q, and fully normalize q. It bounds from below what a
 *              6D update built on the core costs.
 */
#include "bench.h"

#ifdef BENCH_HAVE_QIMU_F32
#include "qimu/cf_f32.h"
#include "qimu/quat_f32.h"
#endif
#ifdef BENCH_HAVE_QIMU_Q30
#include "qimu/quat_q30.h"
#endif

#ifdef BENCH_HAVE_QIMU_F32
typedef struct {
    qimu_quat_f32 q;
    qimu_vec3_f32 accel_earth;
} core_f32;

static void f32_init(void *st)
{
    core_f32 *c = st;
    c->q = qimu_quat_identity_f32();
    c->accel_earth.x = c->accel_earth.y = c->accel_earth.z = 0.0f;
}

static qimu_vec3_f32 vec_f32(const float v[3])
{
    qimu_vec3_f32 r = {v[0], v[1], v[2]};
    return r;
}

static void f32_integrate(void *st, const bench_sample *s)
{
    core_f32 *c = st;
    c->q = qimu_quat_integrate_gyro_f32(c->q, vec_f32(s->gyro_rad_s), BENCH_DT_S);
}

static void f32_core6d(void *st, const bench_sample *s)
{
    core_f32 *c = st;
    c->q = qimu_quat_integrate_gyro_f32(c->q, vec_f32(s->gyro_rad_s), BENCH_DT_S);
    c->accel_earth = qimu_quat_rotate_f32(c->q, vec_f32(s->accel_m_s2));
    c->q = qimu_quat_normalize_f32(c->q);
}

static void quat_f32_bits(qimu_quat_f32 q, uint32_t out[4])
{
    out[0] = bench_f32_bits(q.w);
    out[1] = bench_f32_bits(q.x);
    out[2] = bench_f32_bits(q.y);
    out[3] = bench_f32_bits(q.z);
}

static void f32_quat(const void *st, uint32_t out[4])
{
    quat_f32_bits(((const core_f32 *)st)->q, out);
}

static void cf_init(void *st)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = (float)BENCH_RATE_HZ;
    cfg.earth_frame = QIMU_EARTH_ENU;
    (void)qimu_cf_init_f32(st, &cfg);
}

/* The sample's float[3] members are passed as the filter's vectors (same layout: three floats,
 * checked below), as firmware whose driver fills qimu_vec3_f32 passes its own; no copy. */
typedef char cf_vec_layout_check[sizeof(qimu_vec3_f32) == 3 * sizeof(float) ? 1 : -1];

static const qimu_vec3_f32 *cf_vec(const float v[3])
{
    return (const qimu_vec3_f32 *)(const void *)v;
}

static void cf_6d(void *st, const bench_sample *s)
{
    qimu_cf_update_f32(st, cf_vec(s->gyro_rad_s), cf_vec(s->accel_m_s2), NULL);
}

static void cf_9d(void *st, const bench_sample *s)
{
    qimu_cf_update_f32(st, cf_vec(s->gyro_rad_s), cf_vec(s->accel_m_s2),
                       s->mag_new ? cf_vec(s->mag_ut) : NULL);
}

static void cf_quat(const void *st, uint32_t out[4])
{
    quat_f32_bits(qimu_cf_quat_f32(st), out);
}
#endif

#ifdef BENCH_HAVE_QIMU_Q30
typedef struct {
    qimu_quat_q30 q;
    qimu_vec3_i32 accel_earth_q16;
} core_q30;

static void q30_init(void *st)
{
    core_q30 *c = st;
    c->q = qimu_quat_identity_q30();
    c->accel_earth_q16.x = c->accel_earth_q16.y = c->accel_earth_q16.z = 0;
}

static qimu_vec3_i32 vec_i32(const int32_t v[3])
{
    qimu_vec3_i32 r = {v[0], v[1], v[2]};
    return r;
}

static void q30_integrate(void *st, const bench_sample *s)
{
    core_q30 *c = st;
    c->q = qimu_quat_integrate_gyro_q30(c->q, vec_i32(s->gyro_q25), BENCH_DT_Q32);
}

static void q30_core6d(void *st, const bench_sample *s)
{
    core_q30 *c = st;
    c->q = qimu_quat_integrate_gyro_q30(c->q, vec_i32(s->gyro_q25), BENCH_DT_Q32);
    c->accel_earth_q16 = qimu_quat_rotate_q30(c->q, vec_i32(s->accel_q16));
    c->q = qimu_quat_normalize_q30(c->q);
}

static void q30_quat(const void *st, uint32_t out[4])
{
    const core_q30 *c = st;
    out[0] = (uint32_t)c->q.w;
    out[1] = (uint32_t)c->q.x;
    out[2] = (uint32_t)c->q.y;
    out[3] = (uint32_t)c->q.z;
}
#endif

#ifdef BENCH_HAVE_QIMU_CF_Q30
/* The fixed-point filter (cf_q30.h), default configuration at the bench rate (BENCH_RATE_HZ),
 * converted on the host by `qimu config --q30` (cf_q30_config.h, make config-headers), so that
 * the firmware holds no float code: qimu_cf_config_to_q30() is neither measured nor linked. */
#include "qimu/cf_q30.h"

#include "cf_q30_config.h"

static void cf_q30_init(void *st)
{
    (void)qimu_cf_init_q30(st, &bench_cf_q30_config);
}

static void cf_q30_6d(void *st, const bench_sample *s)
{
    qimu_vec3_i32 g = vec_i32(s->gyro_q25), a = vec_i32(s->accel_q16);
    qimu_cf_update_q30(st, &g, &a, NULL);
}

static void cf_q30_9d(void *st, const bench_sample *s)
{
    qimu_vec3_i32 g = vec_i32(s->gyro_q25), a = vec_i32(s->accel_q16), m = vec_i32(s->mag_q16);
    qimu_cf_update_q30(st, &g, &a, s->mag_new ? &m : NULL);
}

/* At rest: a fixed tilted pose with a constant gyro bias (0.3, -0.2, 0.1 deg/s), and as noise
 * the low 16 bits of the bench sample, scaled to +-0.001 rad/s, +-0.06 m/s^2 and +-0.25 uT:
 * still by the rest thresholds, so that the rest detector declares a rest after rest_time_s
 * (within the warm-up) and every measured update takes the at-rest path. Forming a sample is
 * three instructions per component (mask, shift, subtract) on top of the 6d / 9d cases' copy. */
static int32_t rest_noise(int32_t v, unsigned shift)
{
    return (int32_t)(((uint32_t)v & 0xFFFFu) >> shift) - (int32_t)(0x8000u >> shift);
}

static void rest_sample(const bench_sample *s, qimu_vec3_i32 *g, qimu_vec3_i32 *a)
{
    g->x = 175677 + rest_noise(s->gyro_q25[0], 0u); /* Q7.25 rad/s */
    g->y = -117118 + rest_noise(s->gyro_q25[1], 0u);
    g->z = 58559 + rest_noise(s->gyro_q25[2], 0u);
    a->x = 78643 + rest_noise(s->accel_q16[0], 3u); /* Q16.16 m/s^2, |a| about g */
    a->y = -51773 + rest_noise(s->accel_q16[1], 3u);
    a->z = 636240 + rest_noise(s->accel_q16[2], 3u);
}

static void cf_q30_6d_rest(void *st, const bench_sample *s)
{
    qimu_vec3_i32 g, a;
    rest_sample(s, &g, &a);
    qimu_cf_update_q30(st, &g, &a, NULL);
}

static void cf_q30_9d_rest(void *st, const bench_sample *s)
{
    qimu_vec3_i32 g, a;
    rest_sample(s, &g, &a);
    qimu_vec3_i32 m = {1245184 + rest_noise(s->mag_q16[0], 1u), /* Q16.16 uT */
                       262144 + rest_noise(s->mag_q16[1], 1u),
                       -2883584 + rest_noise(s->mag_q16[2], 1u)};
    qimu_cf_update_q30(st, &g, &a, &m);
}

/* rest_tau_s 8 s instead of 2 s: the measured updates fall in the first rest_tau_s of the rest,
 * while the rest-phase bias mean still forms (gain dt / t_in, a division per update). */
static void cf_q30_init_long_mean(void *st)
{
    (void)qimu_cf_init_q30(st, &bench_cf_q30_config_long_mean);
}

static void cf_q30_quat(const void *st, uint32_t out[4])
{
    qimu_quat_q30 q = qimu_cf_quat_q30(st);
    out[0] = (uint32_t)q.w;
    out[1] = (uint32_t)q.x;
    out[2] = (uint32_t)q.y;
    out[3] = (uint32_t)q.z;
}
#endif

const bench_case bench_cases_qimu_f32[] = {
#ifdef BENCH_HAVE_QIMU_F32
    {"qimu-f32", "6d", "f32", sizeof(qimu_cf_f32), cf_init, cf_6d, cf_quat},
    {"qimu-f32", "9d", "f32", sizeof(qimu_cf_f32), cf_init, cf_9d, cf_quat},
    {"qimu-f32", "integrate", "f32", sizeof(qimu_quat_f32), f32_init, f32_integrate, f32_quat},
    {"qimu-f32", "core6d", "f32", sizeof(core_f32), f32_init, f32_core6d, f32_quat},
#endif
    {0},
};

const bench_case bench_cases_qimu_q30[] = {
#ifdef BENCH_HAVE_QIMU_Q30
    {"qimu-q30", "integrate", "q30", sizeof(qimu_quat_q30), q30_init, q30_integrate, q30_quat},
    {"qimu-q30", "core6d", "q30", sizeof(core_q30), q30_init, q30_core6d, q30_quat},
#endif
    {0},
};

#ifdef BENCH_HAVE_QIMU_CF_Q30
/* Arrays, not literals: each its own data section, so that only the firmware that links this
 * list carries them (literals share one merged-string section with the other lists). */
static const char mode_6d_rest[] = "6d-rest", mode_9d_rest[] = "9d-rest",
                  mode_6d_rest_mean[] = "6d-rest-mean";
#endif

/* The fixed-point filter in a list of its own, so that the quaternion core's linked size stays
 * a figure of its own (the filter's minimal firmware also links the float config converter). */
const bench_case bench_cases_qimu_cf_q30[] = {
#ifdef BENCH_HAVE_QIMU_CF_Q30
    {"qimu-q30", "6d", "q30", sizeof(qimu_cf_q30), cf_q30_init, cf_q30_6d, cf_q30_quat},
    {"qimu-q30", "9d", "q30", sizeof(qimu_cf_q30), cf_q30_init, cf_q30_9d, cf_q30_quat},
    {"qimu-q30", mode_6d_rest, "q30", sizeof(qimu_cf_q30), cf_q30_init, cf_q30_6d_rest,
     cf_q30_quat},
    {"qimu-q30", mode_9d_rest, "q30", sizeof(qimu_cf_q30), cf_q30_init, cf_q30_9d_rest,
     cf_q30_quat},
    {"qimu-q30", mode_6d_rest_mean, "q30", sizeof(qimu_cf_q30), cf_q30_init_long_mean,
     cf_q30_6d_rest, cf_q30_quat},
#endif
    {0},
};
