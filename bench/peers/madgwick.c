/* SPDX-License-Identifier: MIT */
/* Madgwick 2010 (see madgwick.h). Quaternion components: q0 = w, q1 = x, q2 = y, q3 = z. */
#include <math.h>

#include "madgwick.h"
#include "peer_vec.h"

void madgwick_init_f32(madgwick_f32 *f, float beta, float dt_s)
{
    f->q.w = 1.0f;
    f->q.x = f->q.y = f->q.z = 0.0f;
    f->beta = beta;
    f->dt_s = dt_s;
}

/* Rate of change from the gyro, eq. (11)/(12): qdot = 1/2 q (x) [0 w]. */
static void gyro_rate(const qimu_quat_f32 *q, const float w[3], float qd[4])
{
    qd[0] = 0.5f * (-q->x * w[0] - q->y * w[1] - q->z * w[2]);
    qd[1] = 0.5f * (q->w * w[0] + q->y * w[2] - q->z * w[1]);
    qd[2] = 0.5f * (q->w * w[1] - q->x * w[2] + q->z * w[0]);
    qd[3] = 0.5f * (q->w * w[2] + q->x * w[1] - q->y * w[0]);
}

/* Fused step, eqs. (42)-(44): qdot_est = qdot_w - beta grad/|grad|, q += qdot_est dt, then
 * normalise. A zero gradient (estimate already optimal) leaves only the gyro term. */
static void integrate(madgwick_f32 *f, float qd[4], const float grad[4])
{
    float n2 = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2] + grad[3] * grad[3];
    if (n2 > 0.0f) {
        float k = f->beta / sqrtf(n2);
        for (int i = 0; i < 4; i++) {
            qd[i] -= k * grad[i];
        }
    }
    qimu_quat_f32 *q = &f->q;
    q->w += qd[0] * f->dt_s;
    q->x += qd[1] * f->dt_s;
    q->y += qd[2] * f->dt_s;
    q->z += qd[3] * f->dt_s;
    float r = 1.0f / sqrtf(q->w * q->w + q->x * q->x + q->y * q->y + q->z * q->z);
    q->w *= r;
    q->x *= r;
    q->y *= r;
    q->z *= r;
}

/* Gravity part: objective f_g, eq. (25), Jacobian J_g, eq. (26); grad += J_g^T f_g, eq. (20). */
static void gravity_gradient(const qimu_quat_f32 *q, const float a[3], float grad[4])
{
    float q0 = q->w, q1 = q->x, q2 = q->y, q3 = q->z;
    float f1 = 2.0f * (q1 * q3 - q0 * q2) - a[0];
    float f2 = 2.0f * (q0 * q1 + q2 * q3) - a[1];
    float f3 = 2.0f * (0.5f - q1 * q1 - q2 * q2) - a[2];
    grad[0] += -2.0f * q2 * f1 + 2.0f * q1 * f2;
    grad[1] += 2.0f * q3 * f1 + 2.0f * q0 * f2 - 4.0f * q1 * f3;
    grad[2] += -2.0f * q0 * f1 + 2.0f * q3 * f2 - 4.0f * q2 * f3;
    grad[3] += 2.0f * q1 * f1 + 2.0f * q2 * f2;
}

void madgwick_update_imu_f32(madgwick_f32 *f, const float gyro_rad_s[3], const float accel[3])
{
    float qd[4], grad[4] = {0.0f, 0.0f, 0.0f, 0.0f}, a[3];
    gyro_rate(&f->q, gyro_rad_s, qd);
    if (peer_unit3(accel, a)) {
        gravity_gradient(&f->q, a, grad);
    }
    integrate(f, qd, grad);
}

void madgwick_update_marg_f32(madgwick_f32 *f, const float gyro_rad_s[3], const float accel[3],
                              const float mag[3])
{
    float qd[4], grad[4] = {0.0f, 0.0f, 0.0f, 0.0f}, a[3], m[3];
    if (!peer_unit3(mag, m)) {
        madgwick_update_imu_f32(f, gyro_rad_s, accel);
        return;
    }
    const qimu_quat_f32 *q = &f->q;
    float q0 = q->w, q1 = q->x, q2 = q->y, q3 = q->z;
    gyro_rate(q, gyro_rad_s, qd);
    if (peer_unit3(accel, a)) {
        gravity_gradient(q, a, grad);
        /* Earth field direction, eqs. (45)-(46): h = q (x) m (x) q*, b = [0 |h_xy| 0 h_z]. */
        float hx = m[0] * (1.0f - 2.0f * (q2 * q2 + q3 * q3)) + m[1] * 2.0f * (q1 * q2 - q0 * q3) +
                   m[2] * 2.0f * (q1 * q3 + q0 * q2);
        float hy = m[0] * 2.0f * (q1 * q2 + q0 * q3) + m[1] * (1.0f - 2.0f * (q1 * q1 + q3 * q3)) +
                   m[2] * 2.0f * (q2 * q3 - q0 * q1);
        float hz = m[0] * 2.0f * (q1 * q3 - q0 * q2) + m[1] * 2.0f * (q2 * q3 + q0 * q1) +
                   m[2] * (1.0f - 2.0f * (q1 * q1 + q2 * q2));
        float bx = sqrtf(hx * hx + hy * hy), bz = hz;
        /* Field objective f_b, eq. (29) with b_y = 0, and its Jacobian J_b, eq. (30). */
        float f4 = 2.0f * bx * (0.5f - q2 * q2 - q3 * q3) + 2.0f * bz * (q1 * q3 - q0 * q2) - m[0];
        float f5 = 2.0f * bx * (q1 * q2 - q0 * q3) + 2.0f * bz * (q0 * q1 + q2 * q3) - m[1];
        float f6 = 2.0f * bx * (q0 * q2 + q1 * q3) + 2.0f * bz * (0.5f - q1 * q1 - q2 * q2) - m[2];
        grad[0] += -2.0f * bz * q2 * f4 + (-2.0f * bx * q3 + 2.0f * bz * q1) * f5 +
                   2.0f * bx * q2 * f6;
        grad[1] += 2.0f * bz * q3 * f4 + (2.0f * bx * q2 + 2.0f * bz * q0) * f5 +
                   (2.0f * bx * q3 - 4.0f * bz * q1) * f6;
        grad[2] += (-4.0f * bx * q2 - 2.0f * bz * q0) * f4 +
                   (2.0f * bx * q1 + 2.0f * bz * q3) * f5 + (2.0f * bx * q0 - 4.0f * bz * q2) * f6;
        grad[3] += (-4.0f * bx * q3 + 2.0f * bz * q1) * f4 +
                   (-2.0f * bx * q0 + 2.0f * bz * q2) * f5 + 2.0f * bx * q1 * f6;
    }
    integrate(f, qd, grad);
}
