/* SPDX-License-Identifier: MIT */
/*
 * ATmega328P firmware for simavr (simavr_run.c): one filter over the first samples of a
 * recorded trace, as qimu-replay runs them (bench/check/trace_check.c does the same on the
 * Cortex-M targets): the first sample at the nominal rate, then each row's own dt; for the
 * fixed-point filter the float samples converted with quat_q30_float.h. The samples live in
 * flash (TRACE_CHECK_ROM = PROGMEM) and are copied out one at a time.
 *
 * Built once per variant: AVR_IMPL 0 (no filter: the harness's own cost), 1 qimu cf_f32,
 * 2 qimu cf_q30, 3 x-io Fusion (its bench case, bench/cases/fusion.c); AVR_9D 1 with
 * the magnetometer. AVR_FOOTPRINT 1 builds instead the smallest program that initialises the
 * filter and runs one update on a volatile sample (already in the filter's units), whose size
 * against AVR_IMPL 0 is what the filter costs in flash and RAM.
 *
 * Signals (simavr_run.c): GPIOR0 brackets each update (1 before, 2 after); GPIOR1 carries the
 * end of static data, then per update the quaternion words and the flags.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <string.h>

#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/quat_q30_float.h"
#include "trace_check.h"

#define MODE_9D (AVR_9D != 0)
/* The footprint build takes its inputs ready-made and never calls prepare(). */
#define PREPARE_FN static __attribute__((unused))

static void send(const void *p, uint8_t n)
{
    const uint8_t *b = p;
    while (n-- > 0u) {
        GPIOR1 = *b++;
    }
}

static void stop(void)
{
    cli();
    sleep_enable();
    sleep_cpu(); /* with interrupts off simavr ends the run */
    for (;;) {
    }
}

/* One filter behind three verbs: init, update (inputs in SI units, dt 0 for the nominal
 * rate), orientation words. */
#if AVR_IMPL == 1 || AVR_IMPL == 2
/* The configuration qimu-replay gives a trace (trace_check.c's config()). */
static void config(qimu_cf_config_f32 *cfg, float rate_hz, float gyro_range_rad_s,
                   qimu_earth_frame frame)
{
    qimu_cf_config_default_f32(cfg);
    cfg->sample_rate_hz = rate_hz;
    cfg->earth_frame = frame;
    if (gyro_range_rad_s > 0.0f) {
        cfg->gyro_range_rad_s = gyro_range_rad_s;
    }
}
#endif

#if AVR_IMPL == 1
static qimu_cf_f32 filter;

static int filter_init(float rate_hz, float gyro_range_rad_s, qimu_earth_frame frame)
{
    qimu_cf_config_f32 cfg;
    config(&cfg, rate_hz, gyro_range_rad_s, frame);
    return qimu_cf_init_f32(&filter, &cfg) == QIMU_CF_OK ? 0 : -1;
}

typedef struct {
    qimu_vec3_f32 g, a, m;
    float dt_s;
} inputs;

PREPARE_FN void prepare(const trace_check_sample *s, inputs *in)
{
    in->g = (qimu_vec3_f32){s->gyro_rad_s[0], s->gyro_rad_s[1], s->gyro_rad_s[2]};
    in->a = (qimu_vec3_f32){s->accel_m_s2[0], s->accel_m_s2[1], s->accel_m_s2[2]};
    in->m = (qimu_vec3_f32){s->mag_ut[0], s->mag_ut[1], s->mag_ut[2]};
    in->dt_s = s->dt_s;
}

static void update(const inputs *in, int first, int use_mag)
{
    const qimu_vec3_f32 *m = use_mag ? &in->m : NULL;
    if (first) {
        qimu_cf_update_f32(&filter, &in->g, &in->a, m);
    } else {
        qimu_cf_update_dt_f32(&filter, &in->g, &in->a, m, in->dt_s);
    }
}

static uint16_t result(uint32_t w[4])
{
    qimu_quat_f32 q = qimu_cf_quat_f32(&filter);
    memcpy(&w[0], &q.w, 4);
    memcpy(&w[1], &q.x, 4);
    memcpy(&w[2], &q.y, 4);
    memcpy(&w[3], &q.z, 4);
    return qimu_cf_flags_f32(&filter);
}
#elif AVR_IMPL == 2
static qimu_cf_q30 filter;

static int filter_init(float rate_hz, float gyro_range_rad_s, qimu_earth_frame frame)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 cq;
    config(&cfg, rate_hz, gyro_range_rad_s, frame);
    return qimu_cf_config_to_q30(&cfg, &cq) == QIMU_CF_OK &&
                   qimu_cf_init_q30(&filter, &cq) == QIMU_CF_OK
               ? 0
               : -1;
}

typedef struct {
    qimu_vec3_i32 g, a, m;
    uint32_t dt_q32;
} inputs;

static qimu_vec3_i32 to_q(const float v[3], unsigned frac)
{
    qimu_vec3_f32 f = {v[0], v[1], v[2]};
    return qimu_vec3_i32_from_f32(f, frac);
}

PREPARE_FN void prepare(const trace_check_sample *s, inputs *in)
{
    in->g = to_q(s->gyro_rad_s, QIMU_RATE_FRAC);
    in->a = to_q(s->accel_m_s2, QIMU_ACCEL_FRAC);
    in->m = to_q(s->mag_ut, QIMU_MAG_FRAC_Q30);
    in->dt_q32 = qimu_fix_dt_from_f32(s->dt_s);
}

static void update(const inputs *in, int first, int use_mag)
{
    const qimu_vec3_i32 *m = use_mag ? &in->m : NULL;
    if (first) {
        qimu_cf_update_q30(&filter, &in->g, &in->a, m);
    } else {
        qimu_cf_update_dt_q30(&filter, &in->g, &in->a, m, in->dt_q32);
    }
}

static uint16_t result(uint32_t w[4])
{
    qimu_quat_q30 q = qimu_cf_quat_q30(&filter);
    w[0] = (uint32_t)q.w;
    w[1] = (uint32_t)q.x;
    w[2] = (uint32_t)q.y;
    w[3] = (uint32_t)q.z;
    return qimu_cf_flags_q30(&filter);
}
#elif AVR_IMPL == 3
/* x-io Fusion through its bench case, compiled in here so that its state type is known
 * (bench/cases/fusion.c: FusionBias, then FusionAhrs, the README's settings; NWU, z up as ENU).
 * The case runs at the bench's 100 Hz, which must be the trace's rate. */
#include "cases/fusion.c"
static fusion_state state;

static int filter_init(float rate_hz, float gyro_range_rad_s, qimu_earth_frame frame)
{
    (void)gyro_range_rad_s;
    (void)frame;
    if (!(rate_hz == (float)BENCH_RATE_HZ)) {
        return -1;
    }
    bench_cases_fusion[0].init(&state);
    return 0;
}

typedef struct {
    bench_sample s;
} inputs;

/* Fusion takes deg/s and g. */
PREPARE_FN void prepare(const trace_check_sample *s, inputs *in)
{
    memset(&in->s, 0, sizeof in->s);
    for (int i = 0; i < 3; i++) {
        in->s.gyro_dps[i] = s->gyro_rad_s[i] * 57.2957795f;
        in->s.accel_g[i] = s->accel_m_s2[i] / 9.80665f;
        in->s.mag_ut[i] = s->mag_ut[i];
    }
}

static void update(const inputs *in, int first, int use_mag)
{
    (void)first;
    bench_cases_fusion[use_mag ? 1 : 0].update(&state, &in->s);
}

static uint16_t result(uint32_t w[4])
{
    bench_cases_fusion[0].quat(&state, w);
    return 0;
}
#else
static int filter_init(float rate_hz, float gyro_range_rad_s, qimu_earth_frame frame)
{
    (void)rate_hz;
    (void)gyro_range_rad_s;
    (void)frame;
    return 0;
}

typedef struct {
    trace_check_sample s;
} inputs;

PREPARE_FN void prepare(const trace_check_sample *s, inputs *in)
{
    in->s = *s;
}

static void update(const inputs *in, int first, int use_mag)
{
    (void)in;
    (void)first;
    (void)use_mag;
}

static uint16_t result(uint32_t w[4])
{
    memset(w, 0, 16);
    return 0;
}
#endif

#if AVR_FOOTPRINT
/* Volatile, so that the update cannot be folded into constants. */
static volatile inputs sample;

int main(void)
{
    inputs in = sample;
    if (filter_init(100.0f, 0.0f, QIMU_EARTH_ENU) == 0) {
        update(&in, 1, MODE_9D);
    }
    uint32_t w[4];
    uint16_t flags = result(w);
    send(&flags, 2);
    stop();
}
#else
extern char __heap_start;

int main(void)
{
    const trace_check_trace *t = &trace_check_traces[0];
    uint16_t heap = (uint16_t)(uintptr_t)&__heap_start;
    send(&heap, 2);
    GPIOR0 = 1; /* the empty bracket: what the two writes cost */
    GPIOR0 = 2;
    if (filter_init(t->rate_hz, t->gyro_range_rad_s, t->earth_frame) != 0) {
        stop();
    }
    for (uint32_t i = 0; i < t->n; i++) {
        trace_check_sample s;
        inputs in;
        uint32_t w[4];
        memcpy_P(&s, &t->samples[i], sizeof s);
        prepare(&s, &in);
        GPIOR0 = 1;
        update(&in, i == 0u, MODE_9D && s.has_mag);
        GPIOR0 = 2;
        uint16_t flags = result(w);
        send(w, 16);
        send(&flags, 2);
    }
    stop();
}
#endif
