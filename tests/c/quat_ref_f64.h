/* SPDX-License-Identifier: MIT */
/*
 * Double-precision reference for the float quaternion tests, written independently of
 * lib/src/quat_f32.c (straightforward textbook formulas, evaluated in double), plus a seeded
 * random generator. Everything is static inline so several test files may include it.
 */
#ifndef QIMU_TESTS_QUAT_REF_F64_H
#define QIMU_TESTS_QUAT_REF_F64_H

#include <math.h>
#include <stdint.h>

#include "qimu/types.h"

typedef struct {
    double w, x, y, z;
} qref_quat;

typedef struct {
    double x, y, z;
} qref_vec;

static inline qref_quat qref_from_f32(qimu_quat_f32 q)
{
    qref_quat r = {q.w, q.x, q.y, q.z};
    return r;
}

static inline qref_vec qref_vec_from_f32(qimu_vec3_f32 v)
{
    qref_vec r = {v.x, v.y, v.z};
    return r;
}

static inline qref_quat qref_mul(qref_quat a, qref_quat b)
{
    qref_quat r;
    r.w = a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z;
    r.x = a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y;
    r.y = a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x;
    r.z = a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w;
    return r;
}

static inline qref_quat qref_conj(qref_quat q)
{
    qref_quat r = {q.w, -q.x, -q.y, -q.z};
    return r;
}

static inline double qref_norm(qref_quat q)
{
    return sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
}

static inline qref_quat qref_normalize(qref_quat q)
{
    double n = qref_norm(q);
    qref_quat r = {q.w / n, q.x / n, q.y / n, q.z / n};
    return r;
}

static inline double qref_vnorm(qref_vec v)
{
    return sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
}

/* The angle between two nonzero vectors [rad], atan2(|a x b|, a . b) (accurate near 0 and pi). */
static inline double qref_vec_angle(qref_vec a, qref_vec b)
{
    qref_vec c = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return atan2(qref_vnorm(c), a.x * b.x + a.y * b.y + a.z * b.z);
}

/* Rotation vector -> unit quaternion, double. */
static inline qref_quat qref_exp(qref_vec r)
{
    double a = qref_vnorm(r);
    qref_quat q = {1.0, 0.0, 0.0, 0.0};
    if (a > 0.0) {
        double s = sin(0.5 * a) / a;
        q.w = cos(0.5 * a);
        q.x = s * r.x;
        q.y = s * r.y;
        q.z = s * r.z;
    }
    return q;
}

static inline qref_quat qref_axis_angle(double ax, double ay, double az, double angle)
{
    double n = sqrt(ax * ax + ay * ay + az * az);
    qref_quat q = {cos(0.5 * angle), 0.0, 0.0, 0.0};
    double s = sin(0.5 * angle) / n;
    q.x = s * ax;
    q.y = s * ay;
    q.z = s * az;
    return q;
}

/* v' = q v q* with two full products (deliberately not the cheap form). */
static inline qref_vec qref_rotate(qref_quat q, qref_vec v)
{
    qref_quat p = {0.0, v.x, v.y, v.z};
    qref_quat r = qref_mul(qref_mul(q, p), qref_conj(q));
    qref_vec o = {r.x, r.y, r.z};
    return o;
}

/* Rotation angle of a* b in [0, pi], sign-insensitive, accurate for small angles. */
static inline double qref_angle_between(qref_quat a, qref_quat b)
{
    qref_quat d = qref_mul(qref_conj(qref_normalize(a)), qref_normalize(b));
    double s = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    return 2.0 * atan2(s, fabs(d.w));
}

/* qz(yaw) * qy(pitch) * qx(roll) as an explicit product of elementary rotations. */
static inline qref_quat qref_from_euler_zyx(double yaw, double pitch, double roll)
{
    qref_quat qz = {cos(0.5 * yaw), 0.0, 0.0, sin(0.5 * yaw)};
    qref_quat qy = {cos(0.5 * pitch), 0.0, sin(0.5 * pitch), 0.0};
    qref_quat qx = {cos(0.5 * roll), sin(0.5 * roll), 0.0, 0.0};
    return qref_mul(qref_mul(qz, qy), qx);
}

/* Row-major matrix with columns = images of the basis vectors under q. */
static inline void qref_to_matrix(qref_quat q, double m[3][3])
{
    qref_vec e[3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    for (int j = 0; j < 3; j++) {
        qref_vec c = qref_rotate(q, e[j]);
        m[0][j] = c.x;
        m[1][j] = c.y;
        m[2][j] = c.z;
    }
}

/* Wrap an angle to (-pi, pi]. */
static inline double qref_wrap(double a)
{
    while (a > M_PI) {
        a -= 2.0 * M_PI;
    }
    while (a <= -M_PI) {
        a += 2.0 * M_PI;
    }
    return a;
}

/* splitmix64 (Steele, Lea, Flood 2014): small, seedable, good enough for test inputs. */
typedef struct {
    uint64_t s;
} qref_rng;

static inline uint64_t qref_next(qref_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in [lo, hi). */
static inline double qref_uniform(qref_rng *r, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(qref_next(r) >> 11) * 0x1p-53);
}

/* Uniformly distributed random unit quaternion (Shoemake 1992, "Uniform random rotations"). */
static inline qref_quat qref_random_rotation(qref_rng *r)
{
    double u1 = qref_uniform(r, 0.0, 1.0), u2 = qref_uniform(r, 0.0, 2.0 * M_PI);
    double u3 = qref_uniform(r, 0.0, 2.0 * M_PI);
    double a = sqrt(1.0 - u1), b = sqrt(u1);
    qref_quat q = {a * sin(u2), a * cos(u2), b * sin(u3), b * cos(u3)};
    return q;
}

static inline qimu_quat_f32 qref_to_f32(qref_quat q)
{
    qimu_quat_f32 r = {(float)q.w, (float)q.x, (float)q.y, (float)q.z};
    return r;
}

#endif /* QIMU_TESTS_QUAT_REF_F64_H */
