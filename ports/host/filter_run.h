/* SPDX-License-Identifier: MIT */
/**
 * @file filter_run.h
 * @brief One sample step of the float (cf_f32) or fixed-point (cf_q30) filter from float
 *        samples, as the host programs run it; outputs converted back to float.
 */
#ifndef QIMU_PORTS_HOST_FILTER_RUN_H
#define QIMU_PORTS_HOST_FILTER_RUN_H

#include <stdint.h>

#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/wire.h"

/** Either filter. Members are private. */
typedef struct {
    int use_q30;
    qimu_cf_f32 cf;
    qimu_cf_q30 cfq;
} qimu_filter_run;

/** What one step produced. */
typedef struct {
    qimu_quat_f32 q;          /**< sensor -> earth (the config's earth frame) */
    qimu_vec3_f32 bias_rad_s; /**< gyro bias estimate, sensor frame [rad/s] */
    unsigned flags;           /**< QIMU_CF_FLAG_* */
    qimu_cf_counters skipped; /**< skipped-sample counters */
} qimu_filter_out;

/**
 * @brief Initialise the chosen filter from the float config.
 * @return 0, or -1 when the config is out of range (for q30: out of its range too)
 */
int qimu_filter_run_init(qimu_filter_run *f, const qimu_cf_config_f32 *cfg, int use_q30);

/**
 * @brief Whether qimu_filter_run_init() would accept cfg (it is tried on a filter of its own),
 *        for a program that checks its options before it opens anything.
 * @return 0, or -1 when the config is out of range
 */
int qimu_filter_run_check(const qimu_cf_config_f32 *cfg, int use_q30);

/**
 * @brief One sample. mag_ut may be NULL (6D). With fixed_rate the config's sample rate is the
 *        step, otherwise dt_s. For q30 the samples go to the documented Q formats (cf_q30.h); a
 *        non-finite vector becomes zero, which the filter flags as a bad sample.
 */
void qimu_filter_run_update(qimu_filter_run *f, const qimu_vec3_f32 *gyro_rad_s,
                            const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut,
                            int fixed_rate, float dt_s, qimu_filter_out *out);

/**
 * @brief The filter's internal state after the last step (qimu_cf_get_internals_f32() or
 *        qimu_cf_get_internals_q30()) in the units of the wire's internals frame, rounded to
 *        nearest and saturated. mag_ut: the sample given to that step (the heading innovation),
 *        or NULL; for q30 converted to Q16.16 as the step converts it.
 */
void qimu_filter_run_internals(const qimu_filter_run *f, const qimu_vec3_f32 *mag_ut,
                               qimu_wire_internals *out);

#endif /* QIMU_PORTS_HOST_FILTER_RUN_H */
