/* SPDX-License-Identifier: MIT */
/**
 * @file quat_f32_core.h
 * @brief Private to lib/src: the float quaternion core's Hamilton product as an inline
 *        function, written once for qimu_quat_mul_f32() (quat_f32.c) and for the filter's
 *        first update (cf_f32.c), which inlines it to keep the call and its frame off the
 *        update's stack (docs/filter.md, "Cost"); both give the same result bit for bit.
 */
#ifndef QIMU_QUAT_F32_CORE_H
#define QIMU_QUAT_F32_CORE_H

#include "qimu/quat_f32.h"

#if defined(__GNUC__)
#define QUAT_CORE_INLINE __attribute__((always_inline)) inline
#else
#define QUAT_CORE_INLINE inline
#endif

/* a b, Hamilton convention (ij = k) ([Sol17] sec. 1.2.2). */
static QUAT_CORE_INLINE qimu_quat_f32 quat_mul_core_f32(qimu_quat_f32 a, qimu_quat_f32 b)
{
    qimu_quat_f32 r;
    r.w = a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z;
    r.x = a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y;
    r.y = a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x;
    r.z = a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w;
    return r;
}

#endif /* QIMU_QUAT_F32_CORE_H */
