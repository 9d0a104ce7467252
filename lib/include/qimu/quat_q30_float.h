/* SPDX-License-Identifier: MIT */
/**
 * @file quat_q30_float.h
 * @brief Host and test helpers: conversions between float and the fixed-point formats of fix.h.
 *
 * These are static inline functions on purpose: they use floating point, so they live in no
 * library object and the fixed-point objects stay free of float helpers on Cortex-M0+. Use them
 * in tests, host tools and at the edges of an application, not in a fixed-point inner loop.
 * A float carries 24 significant bits, so a round trip through float is exact only to about
 * 2^-24 relative.
 */
#ifndef QIMU_QUAT_Q30_FLOAT_H
#define QIMU_QUAT_Q30_FLOAT_H

#include <stdint.h>

#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/**
 * @brief Float to a signed raw fixed-point value with frac_bits fraction bits (0..31).
 * @return round(x * 2^frac_bits), saturated to the int32 range; NaN gives 0.
 */
static inline int32_t qimu_fix_from_f32(float x, unsigned frac_bits)
{
    float scaled = x;
    unsigned i;
    for (i = 0; i < frac_bits && i < 31u; ++i) {
        scaled *= 2.0f;
    }
    /* cppcheck-suppress incorrectLogicOperator ; true exactly for NaN */
    if (!(scaled <= 0.0f) && !(scaled > 0.0f)) { /* NaN */
        return 0;
    }
    if (scaled >= 2147483648.0f) {
        return INT32_MAX;
    }
    if (scaled <= -2147483648.0f) {
        return INT32_MIN;
    }
    scaled += (scaled >= 0.0f) ? 0.5f : -0.5f;
    return (int32_t)scaled; /* truncation after adding 1/2: round half away from zero */
}

/** @brief Signed raw fixed-point value with frac_bits fraction bits (0..31) to float. */
static inline float qimu_fix_to_f32(int32_t raw, unsigned frac_bits)
{
    float x = (float)raw;
    unsigned i;
    for (i = 0; i < frac_bits && i < 31u; ++i) {
        x *= 0.5f;
    }
    return x;
}

/** @brief Time step [s] as float to unsigned Q0.32; clamped to [0, 1 - 2^-32]. */
static inline uint32_t qimu_fix_dt_from_f32(float dt_s)
{
    float scaled = dt_s * 4294967296.0f;
    if (!(scaled > 0.0f)) { /* negative, zero or NaN */
        return 0;
    }
    if (scaled >= 4294967296.0f) {
        return UINT32_MAX;
    }
    return (uint32_t)(scaled + 0.5f);
}

/** @brief Float quaternion to Q2.30 (components rounded and saturated to [-2, 2)). */
static inline qimu_quat_q30 qimu_quat_q30_from_f32(qimu_quat_f32 q)
{
    qimu_quat_q30 r;
    r.w = qimu_fix_from_f32(q.w, 30u);
    r.x = qimu_fix_from_f32(q.x, 30u);
    r.y = qimu_fix_from_f32(q.y, 30u);
    r.z = qimu_fix_from_f32(q.z, 30u);
    return r;
}

/** @brief Q2.30 quaternion to float. */
static inline qimu_quat_f32 qimu_quat_q30_to_f32(qimu_quat_q30 q)
{
    qimu_quat_f32 r;
    r.w = qimu_fix_to_f32(q.w, 30u);
    r.x = qimu_fix_to_f32(q.x, 30u);
    r.y = qimu_fix_to_f32(q.y, 30u);
    r.z = qimu_fix_to_f32(q.z, 30u);
    return r;
}

/** @brief Float vector to raw fixed point with frac_bits fraction bits (e.g. 25 for Q7.25). */
static inline qimu_vec3_i32 qimu_vec3_i32_from_f32(qimu_vec3_f32 v, unsigned frac_bits)
{
    qimu_vec3_i32 r;
    r.x = qimu_fix_from_f32(v.x, frac_bits);
    r.y = qimu_fix_from_f32(v.y, frac_bits);
    r.z = qimu_fix_from_f32(v.z, frac_bits);
    return r;
}

/** @brief Raw fixed-point vector with frac_bits fraction bits to float. */
static inline qimu_vec3_f32 qimu_vec3_i32_to_f32(qimu_vec3_i32 v, unsigned frac_bits)
{
    qimu_vec3_f32 r;
    r.x = qimu_fix_to_f32(v.x, frac_bits);
    r.y = qimu_fix_to_f32(v.y, frac_bits);
    r.z = qimu_fix_to_f32(v.z, frac_bits);
    return r;
}

#ifdef __cplusplus
}
#endif

#endif /* QIMU_QUAT_Q30_FLOAT_H */
