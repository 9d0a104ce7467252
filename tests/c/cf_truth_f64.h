/* SPDX-License-Identifier: MIT */
/*
 * The known motion of the complementary-filter tests and its noise-free sensor readings, in
 * double precision (quat_ref_f64.h): orientation sensor -> ENU, body rate, linear acceleration
 * and an added magnetic field in the earth frame; the readings are rounded to float once.
 */
#ifndef QIMU_TEST_CF_TRUTH_F64_H
#define QIMU_TEST_CF_TRUTH_F64_H

#include <string.h>

#include "qimu/types.h"
#include "quat_ref_f64.h"

#define CFT_RATE_HZ 100.0
#define CFT_DT      (1.0 / CFT_RATE_HZ)
#define CFT_G       9.80665
/* Earth field in ENU [uT]: 20 north, 40 down (a mid-latitude dip of 63 deg). */
#define CFT_MAG_N 20.0
#define CFT_MAG_U (-40.0)

typedef struct {
    qref_quat q;    /* truth, sensor -> ENU */
    qref_vec w;     /* body rate [rad/s] */
    qref_vec lin;   /* linear acceleration, ENU [m/s^2] */
    qref_vec mdist; /* added field, ENU [uT] */
} cft_truth;

/* At rest in the pose of Euler ZYX angles yaw, pitch, roll [rad]. */
static inline cft_truth cft_at(double yaw, double pitch, double roll)
{
    cft_truth t;
    memset(&t, 0, sizeof t);
    t.q = qref_from_euler_zyx(yaw, pitch, roll);
    return t;
}

/* What gyro, accelerometer and magnetometer read now, in sensor axes. */
static inline void cft_sense(const cft_truth *t, qimu_vec3_f32 *g, qimu_vec3_f32 *a,
                             qimu_vec3_f32 *m)
{
    qref_quat qc = qref_conj(t->q);
    qref_vec f = {t->lin.x, t->lin.y, CFT_G + t->lin.z};
    qref_vec b = {t->mdist.x, CFT_MAG_N + t->mdist.y, CFT_MAG_U + t->mdist.z};
    qref_vec fs = qref_rotate(qc, f), bs = qref_rotate(qc, b);
    g->x = (float)t->w.x;
    g->y = (float)t->w.y;
    g->z = (float)t->w.z;
    a->x = (float)fs.x;
    a->y = (float)fs.y;
    a->z = (float)fs.z;
    m->x = (float)bs.x;
    m->y = (float)bs.y;
    m->z = (float)bs.z;
}

/* Advance the orientation by one sample period at the body rate (exact exponential map). */
static inline void cft_advance(cft_truth *t)
{
    qref_vec r = {t->w.x * CFT_DT, t->w.y * CFT_DT, t->w.z * CFT_DT};
    t->q = qref_normalize(qref_mul(t->q, qref_exp(r)));
}

#endif /* QIMU_TEST_CF_TRUTH_F64_H */
