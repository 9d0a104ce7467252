/* SPDX-License-Identifier: MIT */
/*
 * The float and the fixed-point complementary filter side by side, fed the same float sample
 * (converted to the fixed-point input formats with saturation), with the invariants both must
 * keep after every update. Shared by the libFuzzer target (fuzz_cf.c) and the seeded mix
 * (mix.c). Everything is static inline so each program includes it once.
 *
 * Invariants checked after every update (cfp_check_*):
 *   float:  the public quaternion, bias, gravity, Euler angles and heading are finite and
 *           | |q| - 1 | <= CFP_F32_NORM_TOL (cf_f32.h: "|q| stays within 1e-5 of 1"), for the
 *           public quaternion and for the state q_es;
 *   fixed:  the public quaternion and the state q_es have | |q| - 2^30 | <= CFP_Q30_NORM_TOL_LSB.
 */
#ifndef QIMU_FUZZ_CF_PAIR_H
#define QIMU_FUZZ_CF_PAIR_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/quat_q30_float.h"

/* cf_f32.h promises | |q| - 1 | <= 1e-5 after any update. */
#define CFP_F32_NORM_TOL 1e-5
/* Fixed point: the quaternion module renormalizes to within 2 LSB (quat_q30.h); the filter's
 * fast normalization allows the state |1 - |q|^2| up to 2^14 LSB before it renormalizes in
 * full, i.e. | |q| - 1 | up to 2^13 LSB. The check allows that band and nothing beyond. */
#define CFP_Q30_NORM_TOL_LSB 8192.0

/* Failure kinds (bit set). */
#define CFP_NONFINITE 0x01u /* a float output is NaN or Inf */
#define CFP_NORM      0x02u /* | |q| - 1 | beyond the tolerance */
#define CFP_INTERNALS 0x04u /* an internals field non-finite or outside its documented range */

typedef struct {
    qimu_vec3_f32 gyro, accel, mag; /* rad/s, m/s^2, uT; sensor frame */
    float dt;                       /* s, for update_dt */
} cfp_sample;

typedef struct {
    qimu_cf_f32 f;
    qimu_cf_q30 q;
    int nine_d; /* magnetometer passed */
    int use_dt; /* update_dt instead of the fixed-rate update */
} cfp_pair;

static inline int cfp_finite3(qimu_vec3_f32 v)
{
    return isfinite(v.x) && isfinite(v.y) && isfinite(v.z);
}

static inline double cfp_norm4(double w, double x, double y, double z)
{
    return sqrt(w * w + x * x + y * y + z * z);
}

/* The float invariants; what failed, as CFP_* bits. */
static inline unsigned cfp_check_f32(const qimu_cf_f32 *f)
{
    unsigned bad = 0;
    qimu_quat_f32 q = qimu_cf_quat_f32(f);
    qimu_vec3_f32 b = qimu_cf_bias_f32(f), g = qimu_cf_gravity_f32(f);
    float yaw, pitch, roll, heading = qimu_cf_heading_f32(f);
    qimu_cf_euler_f32(f, &yaw, &pitch, &roll);
    if (!isfinite(q.w) || !isfinite(q.x) || !isfinite(q.y) || !isfinite(q.z) || !cfp_finite3(b) ||
        !cfp_finite3(g) || !isfinite(yaw) || !isfinite(pitch) || !isfinite(roll) ||
        !isfinite(heading) || !isfinite(f->q.w) || !isfinite(f->q.x) || !isfinite(f->q.y) ||
        !isfinite(f->q.z)) {
        bad |= CFP_NONFINITE;
    }
    /* NaN compares false: a NaN norm counts as a norm failure too */
    if (!(fabs(cfp_norm4(q.w, q.x, q.y, q.z) - 1.0) <= CFP_F32_NORM_TOL) ||
        !(fabs(cfp_norm4(f->q.w, f->q.x, f->q.y, f->q.z) - 1.0) <= CFP_F32_NORM_TOL)) {
        bad |= CFP_NORM;
    }
    return bad;
}

/* The internals getters on the sample just given (its magnetometer, whether or not the update
 * had it): each field within its documented range (cf_f32.h, cf_q30.h); for the float one also
 * finite. Returns CFP_INTERNALS per failing filter: bit 0 float, bit 1 fixed point. */
static inline unsigned cfp_check_internals(const cfp_pair *p, const cfp_sample *s, int check_f32,
                                           int check_q30)
{
    unsigned bad = 0;
    const double half_pi = 1.5707963267948966, pi = 3.141592653589793;
    if (check_f32) {
        qimu_cf_internals_f32 in;
        qimu_cf_get_internals_f32(&p->f, &s->mag, &in);
        double v[] = {in.tilt_innovation_rad,
                      in.heading_innovation_rad,
                      in.accel_reject_s,
                      in.mag_reject_s,
                      in.rest_s,
                      in.rest_gyro_lp_rad_s.x,
                      in.rest_gyro_lp_rad_s.y,
                      in.rest_gyro_lp_rad_s.z,
                      in.tilt_gain_per_s,
                      in.heading_gain_per_s,
                      in.mag_ref_h_ut,
                      in.mag_ref_z_ut};
        int ok = in.heading_valid <= 1u && (in.heading_valid || v[1] == 0.0);
        for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
            ok = ok && isfinite(v[i]);
        }
        ok = ok && v[0] >= 0.0 && v[0] <= half_pi + 1e-6 && fabs(v[1]) <= pi + 1e-6 &&
             v[2] >= 0.0 && v[3] >= 0.0 && v[4] >= 0.0 && v[8] >= 0.0 && v[9] >= 0.0 &&
             v[10] >= 0.0;
        bad |= ok ? 0u : 1u;
    }
    if (check_q30) {
        qimu_cf_internals_q30 in;
        qimu_vec3_i32 m = qimu_vec3_i32_from_f32(s->mag, QIMU_MAG_FRAC_Q30);
        qimu_cf_get_internals_q30(&p->q, &m, &in);
        int ok = in.heading_valid <= 1u && (in.heading_valid || in.heading_innovation_rad_q29 == 0);
        ok = ok && in.tilt_innovation_rad_q29 >= 0 &&
             in.tilt_innovation_rad_q29 <= QIMU_ANGLE_PI_2 &&
             in.heading_innovation_rad_q29 >= -QIMU_ANGLE_PI &&
             in.heading_innovation_rad_q29 <= QIMU_ANGLE_PI && in.tilt_gain_per_s_q16 >= 0 &&
             in.heading_gain_per_s_q16 >= 0 && in.mag_ref_h_ut_q16 >= 0;
        bad |= ok ? 0u : 2u;
    }
    return bad;
}

static inline double cfp_q30_norm_err_lsb(qimu_quat_q30 q)
{
    return fabs(cfp_norm4(q.w, q.x, q.y, q.z) - 1073741824.0);
}

static inline unsigned cfp_check_q30(const qimu_cf_q30 *c)
{
    if (!(cfp_q30_norm_err_lsb(qimu_cf_quat_q30(c)) <= CFP_Q30_NORM_TOL_LSB) ||
        !(cfp_q30_norm_err_lsb(c->q) <= CFP_Q30_NORM_TOL_LSB)) {
        return CFP_NORM;
    }
    return 0;
}

/* The sample in the fixed-point input formats, saturated (qimu_fix_from_f32: +-Inf and values
 * beyond the range to INT32_MIN / INT32_MAX, NaN to 0): gyro Q7.25 rad/s (|w| < 64), accel and
 * mag Q16.16, dt unsigned Q0.32 s (0 for dt <= 0, NaN or below 2^-33 s; UINT32_MAX from 1 s).
 * A fixed-point caller has no NaN to pass, so a NaN reaches the fixed-point filter as 0. */
static inline void cfp_to_q30(const cfp_sample *s, qimu_vec3_i32 *g, qimu_vec3_i32 *a,
                              qimu_vec3_i32 *m, uint32_t *dt)
{
    *g = qimu_vec3_i32_from_f32(s->gyro, QIMU_RATE_FRAC);
    *a = qimu_vec3_i32_from_f32(s->accel, QIMU_ACCEL_FRAC);
    *m = qimu_vec3_i32_from_f32(s->mag, QIMU_MAG_FRAC_Q30);
    *dt = qimu_fix_dt_from_f32(s->dt);
}

static inline void cfp_update_f32(cfp_pair *p, const cfp_sample *s)
{
    const qimu_vec3_f32 *m = p->nine_d ? &s->mag : NULL;
    if (p->use_dt) {
        qimu_cf_update_dt_f32(&p->f, &s->gyro, &s->accel, m, s->dt);
    } else {
        qimu_cf_update_f32(&p->f, &s->gyro, &s->accel, m);
    }
}

static inline void cfp_update_q30(cfp_pair *p, const cfp_sample *s)
{
    qimu_vec3_i32 g, a, m;
    uint32_t dt;
    cfp_to_q30(s, &g, &a, &m, &dt);
    if (p->use_dt) {
        qimu_cf_update_dt_q30(&p->q, &g, &a, p->nine_d ? &m : NULL, dt);
    } else {
        qimu_cf_update_q30(&p->q, &g, &a, p->nine_d ? &m : NULL);
    }
}

/* Angle between two directions [deg] (double, from float and fixed-point vectors). */
static inline double cfp_angle_deg(double ax, double ay, double az, double bx, double by, double bz)
{
    double cx = ay * bz - az * by, cy = az * bx - ax * bz, cz = ax * by - ay * bx;
    return atan2(sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz) * (180.0 / M_PI);
}

/* Tilt disagreement: angle between the two filters' up directions in sensor axes [deg]. */
static inline double cfp_tilt_diff_deg(const cfp_pair *p)
{
    qimu_vec3_f32 gf = qimu_cf_gravity_f32(&p->f);
    qimu_vec3_i32 gq = qimu_cf_gravity_q30(&p->q);
    return cfp_angle_deg(gf.x, gf.y, gf.z, gq.x, gq.y, gq.z);
}

/* Orientation disagreement: rotation angle between the two public quaternions [deg]. */
static inline double cfp_quat_diff_deg(const cfp_pair *p)
{
    qimu_quat_f32 a = qimu_cf_quat_f32(&p->f);
    qimu_quat_q30 b = qimu_cf_quat_q30(&p->q);
    double bw = b.w / 1073741824.0, bx = b.x / 1073741824.0, by = b.y / 1073741824.0,
           bz = b.z / 1073741824.0;
    /* a* b */
    double w = a.w * bw + a.x * bx + a.y * by + a.z * bz;
    double x = a.w * bx - a.x * bw - a.y * bz + a.z * by;
    double y = a.w * by + a.x * bz - a.y * bw - a.z * bx;
    double z = a.w * bz - a.x * by + a.y * bx - a.z * bw;
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w)) * (180.0 / M_PI);
}

/* |bias_f32 - bias_q30| [rad/s]. */
static inline double cfp_bias_diff(const cfp_pair *p)
{
    qimu_vec3_f32 bf = qimu_cf_bias_f32(&p->f);
    qimu_vec3_i32 bq = qimu_cf_bias_q30(&p->q);
    double dx = bf.x - bq.x / 33554432.0, dy = bf.y - bq.y / 33554432.0,
           dz = bf.z - bq.z / 33554432.0;
    return sqrt(dx * dx + dy * dy + dz * dz);
}

#endif /* QIMU_FUZZ_CF_PAIR_H */
