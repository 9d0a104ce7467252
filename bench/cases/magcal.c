/* SPDX-License-Identifier: MIT */
/*
 * Bench cases for the magnetometer calibrator (magcal.h), defaults, fed the bench's
 * magnetometer samples plus a hard-iron offset (so that the centre is not the origin):
 *   update  qimu_magcal_update_f32() as firmware calls it once per magnetometer sample: the
 *           average over the measured samples, which include one or two ends of a sweep
 *           (a sweep is QIMU_MAGCAL_BINS + 1 updates);
 *   update-accel  qimu_magcal_update_accel_f32() with the bench's accelerometer sample (the
 *           alignment's sums, its step at the end of a sweep), averaged the same way;
 *   bin     the same as update with the end of the sweep skipped: the cost of every other update
 *           (store the sample, visit one bin);
 *   solve   an update that ends a sweep (evaluate the candidate, Cholesky 9x9, Jacobi 3x3),
 *           from a snapshot taken at init, copied back before each update: minus the case
 *           copy (the copy alone), the worst update;
 *   apply   qimu_magcal_apply_f32() with a published fit: what the filter's input costs.
 * The replay "quaternion" is the published offset and field (float bits).
 */
#include <string.h>

#include "bench.h"

#ifdef BENCH_HAVE_QIMU_MAGCAL
#include "qimu/magcal.h"

static const float OFFSET_UT[3] = {21.0f, -34.0f, 12.0f};

static qimu_vec3_f32 raw_mag(const bench_sample *s)
{
    qimu_vec3_f32 m = {s->mag_ut[0] + OFFSET_UT[0], s->mag_ut[1] + OFFSET_UT[1],
                       s->mag_ut[2] + OFFSET_UT[2]};
    return m;
}

static void magcal_init(void *st)
{
    qimu_magcal_config_f32 cfg;
    qimu_magcal_config_default_f32(&cfg);
    qimu_magcal_init_f32(st, &cfg);
}

static void magcal_update(void *st, const bench_sample *s)
{
    qimu_vec3_f32 m = raw_mag(s);
    qimu_magcal_update_f32(st, &m);
}

static void magcal_update_accel(void *st, const bench_sample *s)
{
    qimu_vec3_f32 m = raw_mag(s), a = {s->accel_m_s2[0], s->accel_m_s2[1], s->accel_m_s2[2]};
    qimu_magcal_update_accel_f32(st, &m, &a);
}

static void magcal_bin(void *st, const bench_sample *s)
{
    qimu_magcal_f32 *mc = st;
    qimu_vec3_f32 m = raw_mag(s);
    if (mc->cursor >= QIMU_MAGCAL_BINS) { /* private member: skip the end of the sweep */
        mc->cursor = 0;
    }
    qimu_magcal_update_f32(mc, &m);
}

/* The state just before the end of a sweep with bins filled, and a fit to evaluate. */
static qimu_magcal_f32 snapshot;

/* Fed the 26 directions of a cube's faces, edges and corners (no inputs table: the minimal
 * firmware links none) until a sweep is about to end after a few solved ones. */
static void solve_init(void *st)
{
    magcal_init(&snapshot);
    for (uint32_t i = 0; i < 40u * QIMU_MAGCAL_BINS; ++i) {
        int d = (int)(i % 27u), x = d % 3 - 1, y = (d / 3) % 3 - 1, z = d / 9 - 1;
        float len = (x * x + y * y + z * z == 3)   ? 0.57735f
                    : (x * x + y * y + z * z == 2) ? 0.70711f
                                                   : 1.0f;
        float j = 0.01f * (float)(i % 7u);
        qimu_vec3_f32 m = {OFFSET_UT[0] + 50.0f * len * (float)x + j,
                           OFFSET_UT[1] + 50.0f * len * (float)y,
                           OFFSET_UT[2] + 50.0f * len * (float)z - j};
        if (d != 13) { /* the centre itself has no direction */
            qimu_magcal_update_f32(&snapshot, &m);
        }
        if (snapshot.fits >= 3u && snapshot.cursor == QIMU_MAGCAL_BINS) {
            break;
        }
    }
    memcpy(st, &snapshot, sizeof snapshot);
}

static void magcal_solve(void *st, const bench_sample *s)
{
    memcpy(st, &snapshot, sizeof snapshot);
    magcal_update(st, s);
}

static void magcal_copy(void *st, const bench_sample *s)
{
    (void)s;
    memcpy(st, &snapshot, sizeof snapshot);
}

/* A published fit for apply: the offset, identity soft iron (set as a restore would). */
static void apply_init(void *st)
{
    qimu_magcal_f32 *mc = st;
    magcal_init(mc);
    memset(&mc->published, 0, sizeof mc->published);
    memcpy(mc->published.hard_iron_ut, OFFSET_UT, sizeof OFFSET_UT);
    mc->published.soft_iron[0][0] = mc->published.soft_iron[1][1] = 1.0f;
    mc->published.soft_iron[2][2] = 1.0f;
    mc->published.field_ut = 50.0f;
    mc->have_published = 1;
}

static volatile float apply_sink; /* keeps the result live */

static void magcal_apply(void *st, const bench_sample *s)
{
    qimu_vec3_f32 m = raw_mag(s), out;
    qimu_magcal_apply_f32(st, &m, &out);
    apply_sink = out.x + out.y + out.z;
}

static void magcal_result(const void *st, uint32_t out[4])
{
    qimu_magcal_fit_f32 f;
    memset(&f, 0, sizeof f);
    qimu_magcal_get_f32(st, &f);
    out[0] = bench_f32_bits(f.hard_iron_ut[0]);
    out[1] = bench_f32_bits(f.hard_iron_ut[1]);
    out[2] = bench_f32_bits(f.hard_iron_ut[2]);
    out[3] = bench_f32_bits(f.field_ut);
}
#endif

const bench_case bench_cases_qimu_magcal[] = {
#ifdef BENCH_HAVE_QIMU_MAGCAL
    {"qimu-magcal", "update", "f32", sizeof(qimu_magcal_f32), magcal_init, magcal_update,
     magcal_result},
    {"qimu-magcal", "update-accel", "f32", sizeof(qimu_magcal_f32), magcal_init,
     magcal_update_accel, magcal_result},
    {"qimu-magcal", "bin", "f32", sizeof(qimu_magcal_f32), magcal_init, magcal_bin, magcal_result},
    {"qimu-magcal", "solve", "f32", sizeof(qimu_magcal_f32), solve_init, magcal_solve,
     magcal_result},
    {"qimu-magcal", "copy", "f32", sizeof(qimu_magcal_f32), solve_init, magcal_copy, magcal_result},
    {"qimu-magcal", "apply", "f32", sizeof(qimu_magcal_f32), apply_init, magcal_apply,
     magcal_result},
#endif
    {0},
};
