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
    uint32_t mag_new;     /**< 1: mag_* hold a new magnetometer sample (9D cases pass it) */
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

/** A sample of a phase sequence as a sensor delivers it: counts at fixed scales, gyro
 *  BENCH_GYRO_LSB_Q25 (2000 deg/s full scale), accelerometer BENCH_ACCEL_LSB_Q16 (16 g),
 *  magnetometer BENCH_MAG_LSB_Q16 (bench/gen_inputs.py writes them, phases.c expands them). */
typedef struct {
    int16_t gyro[3];
    int16_t accel[3];
    int16_t mag[3];
} bench_raw_sample;

#define BENCH_GYRO_LSB_Q25  35745 /**< rad/s per count in Q7.25 (1.0653e-3 rad/s) */
#define BENCH_ACCEL_LSB_Q16 314   /**< m/s^2 per count in Q16.16 (4.791e-3 m/s^2) */
#define BENCH_MAG_LSB_Q16   4096  /**< uT per count in Q16.16 (1/16 uT) */

/** One phase sequence: bench_phase_samples[first ... first + n - 1], the magnetometer new in
 *  every mag_every-th sample (the first included). The list ends with name NULL. */
typedef struct {
    const char *name;
    uint32_t first;
    uint32_t n;
    uint32_t mag_every;
} bench_sequence;

extern const bench_raw_sample bench_phase_samples[];
extern const bench_sequence bench_sequences[];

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
