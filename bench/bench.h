/* SPDX-License-Identifier: MIT */
/**
 * @file bench.h
 * @brief The benchmark's case table: every implementation (ours and the peers) is a list of
 *        cases with the same shape, run by the same loops on every target.
 *
 * A case is one update path of one implementation: `impl` names it ("qimu-f32", "fusion"),
 * `mode` names the workload ("6d", "9d", or a core micro-workload such as "integrate").
 * The target firmware, the host timer, callgrind and the replay comparison all walk the same
 * table (bench_cases, cases/registry.c), so adding an implementation is one list there.
 */
#ifndef QIMU_BENCH_H
#define QIMU_BENCH_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** One input sample, in SI units (conventions.h) and in the units Fusion expects. */
typedef struct {
    float gyro_rad_s[3];
    float accel_m_s2[3];
    float mag_ut[3];
    float gyro_dps[3]; /**< the same rate in deg/s */
    float accel_g[3];  /**< the same specific force in g */
    int32_t gyro_q25[3];  /**< gyro_rad_s in Q7.25 (fix.h), rounded to nearest */
    int32_t accel_q16[3]; /**< accel_m_s2 in Q16.16, rounded to nearest */
    int32_t mag_q16[3];   /**< mag_ut in Q16.16 [uT], rounded to nearest */
    int32_t quat_q30[4];  /**< true orientation (w x y z, sensor to earth) in Q2.30 */
} bench_sample;

/** The seeded input sequence (generated into build/bench/inputs.c by gen_inputs.py). */
extern const bench_sample bench_inputs[];
extern const uint32_t bench_n_inputs;

#define BENCH_RATE_HZ 100
#define BENCH_DT_S    0.01f
/** The same step in unsigned Q0.32: round(0.01 * 2^32). */
#define BENCH_DT_Q32 42949673u
/** Samples run before the measured ones (Fusion's start-up ramp lasts 3 s), never measured. */
#define BENCH_WARMUP 384u
/** Samples in the measured region and in the replay comparison. */
#define BENCH_MEASURED 128u

/** Largest state any case may use; the runner refuses a case that needs more. */
#define BENCH_STATE_MAX 2048u

typedef void (*bench_init_fn)(void *state);
typedef void (*bench_update_fn)(void *state, const bench_sample *s);
/** Write the orientation quaternion (w x y z) as raw 32-bit words: float bits or Q2.30. */
typedef void (*bench_quat_fn)(const void *state, uint32_t out[4]);

typedef struct {
    const char *impl;     /**< "qimu-f32", "qimu-q30", "fusion", ...; NULL ends a list */
    const char *mode;     /**< "6d", "9d", "integrate", ... */
    const char *numeric;  /**< "f32", "q30" or "f64": how the replay is compared */
    uint32_t state_bytes; /**< sizeof the whole object the update needs */
    bench_init_fn init;
    bench_update_fn update;
    bench_quat_fn quat;
} bench_case;

/** All case lists, NULL-terminated; each list ends with an entry whose impl is NULL. */
extern const bench_case *const bench_cases[];

/** A case whose update does nothing: the harness overhead every measurement subtracts. */
extern const bench_case bench_null_case;

/** Copy the bits of a float into a word (for bench_quat_fn). */
static inline uint32_t bench_f32_bits(float x)
{
    union {
        float f;
        uint32_t u;
    } v;
    v.f = x;
    return v.u;
}

#ifdef __cplusplus
}
#endif

#endif /* QIMU_BENCH_H */
