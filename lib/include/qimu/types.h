/* SPDX-License-Identifier: MIT */
/**
 * @file types.h
 * @brief The value types shared by the float and fixed-point modules (see conventions.h).
 */
#ifndef QIMU_TYPES_H
#define QIMU_TYPES_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Quaternion w + x i + y j + z k, float, Hamilton convention, scalar first. */
typedef struct {
    float w, x, y, z;
} qimu_quat_f32;

/** 3-vector, float. Its frame and unit are those named by the function using it. */
typedef struct {
    float x, y, z;
} qimu_vec3_f32;

/** Quaternion with Q2.30 components: value = raw / 2^30, so +1.0 is 0x40000000. */
typedef struct {
    int32_t w, x, y, z;
} qimu_quat_q30;

/** 3-vector of raw 32-bit fixed-point values; the Q format is the one named by its function. */
typedef struct {
    int32_t x, y, z;
} qimu_vec3_i32;

/** Which way slerp turns between two rotations (q and -q are the same rotation). */
typedef enum {
    QIMU_SLERP_SHORT = 0, /**< through the rotation angle theta <= pi (the usual choice) */
    QIMU_SLERP_LONG = 1   /**< the other way round, through 2 pi - theta */
} qimu_slerp_path;

#ifdef __cplusplus
}
#endif

#endif /* QIMU_TYPES_H */
