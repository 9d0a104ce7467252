/* SPDX-License-Identifier: MIT */
/* Vector helpers shared by the in-tree peer filters (madgwick.c, mahony.c). */
#ifndef BENCH_PEER_VEC_H
#define BENCH_PEER_VEC_H

#include <math.h>

/* u = v / |v|; returns 0 (u untouched) when v is zero or not a number. */
static inline int peer_unit3(const float v[3], float u[3])
{
    float n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (!(n2 > 0.0f)) {
        return 0;
    }
    float r = 1.0f / sqrtf(n2);
    u[0] = v[0] * r;
    u[1] = v[1] * r;
    u[2] = v[2] * r;
    return 1;
}

#endif /* BENCH_PEER_VEC_H */
