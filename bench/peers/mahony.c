/* SPDX-License-Identifier: MIT */
/* Mahony, Hamel, Pflimlin 2008 (see mahony.h). */
#include <math.h>

#include "mahony.h"
#include "peer_vec.h"

void mahony_init_f32(mahony_f32 *f, float kp, float ki, float dt_s)
{
    f->q.w = 1.0f;
    f->q.x = f->q.y = f->q.z = 0.0f;
    f->bias.x = f->bias.y = f->bias.z = 0.0f;
    f->kp = kp;
    f->ki = ki;
    f->dt_s = dt_s;
}

/* Correction term of eq. (32c), w_mes = -vex(sum_i k_i/2 (v_i vhat_i^T - vhat_i v_i^T)): with
 * a b^T - b a^T = [b x a]_x this is a sum of cross products v_i x vhat_i of the measured and the
 * estimated directions. The weights k_i are 1 here (their scale is absorbed in k_P and k_I). */
static void add_cross(float w[3], const float v[3], const float vh[3])
{
    w[0] += v[1] * vh[2] - v[2] * vh[1];
    w[1] += v[2] * vh[0] - v[0] * vh[2];
    w[2] += v[0] * vh[1] - v[1] * vh[0];
}

/* Estimated direction of the earth's z axis in the sensor frame: vhat = R^T e_z. */
static void up_in_sensor(const qimu_quat_f32 *q, float vh[3])
{
    vh[0] = 2.0f * (q->x * q->z - q->w * q->y);
    vh[1] = 2.0f * (q->w * q->x + q->y * q->z);
    vh[2] = q->w * q->w - q->x * q->x - q->y * q->y + q->z * q->z;
}

/* Bias and attitude update, eqs. (32a)-(32b) in quaternion form, eq. (47):
 * b' = -k_I w_mes, qdot = 1/2 q (x) p(w_y - b + k_P w_mes). */
static void step(mahony_f32 *f, const float gyro[3], const float wmes[3])
{
    f->bias.x -= f->ki * wmes[0] * f->dt_s;
    f->bias.y -= f->ki * wmes[1] * f->dt_s;
    f->bias.z -= f->ki * wmes[2] * f->dt_s;
    float wx = gyro[0] - f->bias.x + f->kp * wmes[0];
    float wy = gyro[1] - f->bias.y + f->kp * wmes[1];
    float wz = gyro[2] - f->bias.z + f->kp * wmes[2];
    qimu_quat_f32 *q = &f->q;
    float h = 0.5f * f->dt_s;
    float qw = q->w + h * (-q->x * wx - q->y * wy - q->z * wz);
    float qx = q->x + h * (q->w * wx + q->y * wz - q->z * wy);
    float qy = q->y + h * (q->w * wy - q->x * wz + q->z * wx);
    float qz = q->z + h * (q->w * wz + q->x * wy - q->y * wx);
    float r = 1.0f / sqrtf(qw * qw + qx * qx + qy * qy + qz * qz);
    q->w = qw * r;
    q->x = qx * r;
    q->y = qy * r;
    q->z = qz * r;
}

void mahony_update_imu_f32(mahony_f32 *f, const float gyro_rad_s[3], const float accel[3])
{
    float wmes[3] = {0.0f, 0.0f, 0.0f}, a[3], vh[3];
    if (peer_unit3(accel, a)) {
        up_in_sensor(&f->q, vh);
        add_cross(wmes, a, vh);
    }
    step(f, gyro_rad_s, wmes);
}

void mahony_update_marg_f32(mahony_f32 *f, const float gyro_rad_s[3], const float accel[3],
                            const float mag[3])
{
    float wmes[3] = {0.0f, 0.0f, 0.0f}, a[3], m[3], vh[3];
    const qimu_quat_f32 *q = &f->q;
    if (peer_unit3(accel, a)) {
        up_in_sensor(q, vh);
        add_cross(wmes, a, vh);
    }
    if (peer_unit3(mag, m)) {
        /* The paper assumes a known reference direction v0; as is usual for a magnetometer the
         * reference is taken from the measurement itself, rotated to the earth frame and
         * stripped of its east component (the same construction as Madgwick 2010, eq. (46)),
         * so the field only corrects heading in the north-up plane. */
        float w = q->w, x = q->x, y = q->y, z = q->z;
        float hx = m[0] * (1.0f - 2.0f * (y * y + z * z)) + m[1] * 2.0f * (x * y - w * z) +
                   m[2] * 2.0f * (x * z + w * y);
        float hy = m[0] * 2.0f * (x * y + w * z) + m[1] * (1.0f - 2.0f * (x * x + z * z)) +
                   m[2] * 2.0f * (y * z - w * x);
        float hz = m[0] * 2.0f * (x * z - w * y) + m[1] * 2.0f * (y * z + w * x) +
                   m[2] * (1.0f - 2.0f * (x * x + y * y));
        float bx = sqrtf(hx * hx + hy * hy), bz = hz;
        /* vhat = R^T [bx 0 bz] */
        vh[0] = bx * (1.0f - 2.0f * (y * y + z * z)) + bz * 2.0f * (x * z - w * y);
        vh[1] = bx * 2.0f * (x * y - w * z) + bz * 2.0f * (w * x + y * z);
        vh[2] = bx * 2.0f * (w * y + x * z) + bz * (1.0f - 2.0f * (x * x + y * y));
        add_cross(wmes, m, vh);
    }
    step(f, gyro_rad_s, wmes);
}
