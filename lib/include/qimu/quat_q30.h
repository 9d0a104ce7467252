/* SPDX-License-Identifier: MIT */
/**
 * @file quat_q30.h
 * @brief Quaternion algebra and rotations in fixed point: Q2.30 components.
 *
 * The same API shape as quat_f32.h, with the _q30 suffix. Conventions (Hamilton product, w x y z,
 * q_es maps sensor -> earth, q_ac = q_ab * q_bc) are those of conventions.h; the Q formats of
 * angles (Q3.29 rad), rates (Q7.25 rad/s) and time steps (unsigned Q0.32 s) those of fix.h.
 * Small structs are passed and returned by value. No floating point, no division.
 *
 * Normalization drift control
 *   Every function that returns a rotation built from products (qimu_quat_integrate_gyro_q30,
 *   qimu_quat_slerp_q30) finishes with qimu_quat_renormalize_q30; qimu_quat_mul_q30 is the plain
 *   product, and a caller chaining products applies qimu_quat_renormalize_q30 to the result.
 *   qimu_quat_renormalize_q30 policy: compute e = 1 - |q|^2 exactly in 64 bits;
 *     - |e| <= 2^-QIMU_QUAT_Q30_RENORM_SHIFT (2^-15): one Newton step of 1/sqrt(|q|^2) from
 *       1, q <- q (1 + e/2). For |q| = 1 + d this leaves 1 - 3 d^2 / 2, under 0.4 LSB for
 *       |d| <= 2^-16, so the result is dominated by the rounding of the four components.
 *     - otherwise a full renormalization (qimu_quat_normalize_q30).
 *   Bound: every quaternion returned by qimu_quat_renormalize_q30, qimu_quat_normalize_q30 (for a
 *   non-zero input), qimu_quat_integrate_gyro_q30 and qimu_quat_slerp_q30 has
 *   | |q| - 1 | <= QIMU_QUAT_Q30_NORM_MAX_ERR_LSB * 2^-30. The tests check this over 1e7
 *   successive random gyro integrations and products.
 */
#ifndef QIMU_QUAT_Q30_H
#define QIMU_QUAT_Q30_H

#include <stdint.h>

#include "qimu/fix.h"
#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** qimu_quat_renormalize_q30 uses one Newton step when | 1 - |q|^2 | <=
 * 2^-QIMU_QUAT_Q30_RENORM_SHIFT. */
#define QIMU_QUAT_Q30_RENORM_SHIFT 15
/** Largest | |q| - 1 | after renormalization [LSB of Q2.30, 2^-30 = 9.3e-10]: the rounding of
 *  four components (at most 0.5 LSB * sum |q_i| <= 1 LSB), of the Newton factor (0.5 LSB) and the
 *  Newton residual 3 d^2 / 2 (<= 0.375 LSB). Measured over the 1e7-step test: 1.23 LSB. */
#define QIMU_QUAT_Q30_NORM_MAX_ERR_LSB 2.0

/** Below this cos(pitch) [Q2.30 raw, 2^-20 = 9.5e-7] qimu_quat_to_euler_zyx_q30 reports gimbal
 *  lock: |pitch| is within 9.5e-7 rad (5.5e-5 deg) of 90 deg. Folding roll into yaw there changes
 *  the rotation by at most about 2 cos(pitch) |roll|, under 6e-6 rad. */
#define QIMU_QUAT_Q30_GIMBAL_COS_RAW ((int32_t)(1 << 10))

/** @brief The identity rotation (1, 0, 0, 0). */
qimu_quat_q30 qimu_quat_identity_q30(void);

/**
 * @brief Component-wise sum a + b.
 *
 * Scaling and overflow: Q2.30 in and out; each component is exact or saturates.
 */
qimu_quat_q30 qimu_quat_add_q30(qimu_quat_q30 a, qimu_quat_q30 b);

/**
 * @brief Component-wise difference a - b.
 *
 * Scaling and overflow: Q2.30 in and out; each component is exact or saturates.
 */
qimu_quat_q30 qimu_quat_sub_q30(qimu_quat_q30 a, qimu_quat_q30 b);

/**
 * @brief Scale every component: q * s.
 * @param[in] s scale factor, Q2.30.
 *
 * Scaling and overflow: each component is rounded to nearest (0.5 LSB) and saturates.
 */
qimu_quat_q30 qimu_quat_scale_q30(qimu_quat_q30 q, int32_t s);

/**
 * @brief Hamilton product a * b (apply b first, then a: q_ac = q_ab * q_bc).
 *
 * Scaling and overflow: each component is a sum of four 64-bit products, rounded once to
 * nearest (error at most 0.5 LSB plus 2^-28 LSB from a pre-shift that keeps four full-scale
 * products from overflowing) and saturated. The product of two unit quaternions has norm within
 * about 2 LSB of 1; it is not renormalized (see qimu_quat_renormalize_q30).
 * Cost: sixteen 32x32->64 multiplies.
 */
qimu_quat_q30 qimu_quat_mul_q30(qimu_quat_q30 a, qimu_quat_q30 b);

/**
 * @brief Conjugate (w, -x, -y, -z): the inverse rotation of a unit quaternion.
 *
 * Scaling and overflow: exact, except that INT32_MIN components saturate to INT32_MAX.
 */
qimu_quat_q30 qimu_quat_conj_q30(qimu_quat_q30 q);

/**
 * @brief Squared norm |q|^2 = w^2 + x^2 + y^2 + z^2.
 * @return Q2.30.
 *
 * Scaling and overflow: computed exactly in 64 bits and rounded once (0.5 LSB); saturates to
 * INT32_MAX when |q|^2 >= 2.
 */
int32_t qimu_quat_norm_sq_q30(qimu_quat_q30 q);

/**
 * @brief Norm |q|.
 * @return Q2.30.
 *
 * Scaling and overflow: exact 64-bit |q|^2, integer square root rounded to nearest (0.5 LSB);
 * saturates to INT32_MAX when |q| >= 2.
 */
int32_t qimu_quat_norm_q30(qimu_quat_q30 q);

/**
 * @brief Dot product a . b = aw bw + ax bx + ay by + az bz (the cosine of half the angle between
 *        two unit quaternions, up to sign).
 * @return Q2.30.
 *
 * Scaling and overflow: one rounding (0.5 LSB); saturates outside [-2, 2).
 */
int32_t qimu_quat_dot_q30(qimu_quat_q30 a, qimu_quat_q30 b);

/**
 * @brief Unit quaternion q / |q|.
 *
 * Scaling and overflow: any non-zero input (any magnitude, INT32_MIN components counted as
 * -INT32_MAX) gives | |q| - 1 | <= QIMU_QUAT_Q30_NORM_MAX_ERR_LSB LSB. The zero quaternion gives
 * the identity. Cost: twelve 32x32->64 multiplies.
 */
qimu_quat_q30 qimu_quat_normalize_q30(qimu_quat_q30 q);

/**
 * @brief Normalization drift control: bring a nearly unit quaternion back to unit norm cheaply.
 *
 * Policy and bound: see the file comment (one Newton step when | 1 - |q|^2 | <= 2^-15, else a
 * full qimu_quat_normalize_q30). The zero quaternion gives the identity.
 */
qimu_quat_q30 qimu_quat_renormalize_q30(qimu_quat_q30 q);

/**
 * @brief Rotation by an angle about an axis: q = cos(angle/2) + sin(angle/2) u.
 * @param[in] axis rotation axis, Q2.30; normalized here, so any non-zero length works.
 * @param[in] angle_q29 rotation angle [rad], Q3.29 (right-hand rule about axis).
 * @return unit quaternion; the identity for a zero axis.
 *
 * Scaling and overflow: the half angle is exact (computed at 2^-60 rad); result components are
 * within 3 LSB of the exact ones (measured 1.7 LSB), | |q| - 1 | within the drift bound.
 */
qimu_quat_q30 qimu_quat_from_axis_angle_q30(qimu_vec3_i32 axis, int32_t angle_q29);

/**
 * @brief Rotate a vector: v' = q v q* (for q_es: sensor frame -> earth frame).
 * @param[in] q unit quaternion.
 * @param[in] v vector in any Q format; the result has the same format.
 *
 * Computed in the cheap form t = 2 u x v, v' = v + w t + u x t (u the vector part of q), with
 * 64-bit intermediates. Scaling and overflow: for a unit q the error is at most
 * QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB LSB of v's format per component (the rotation preserves |v|,
 * so a component saturates only when |v| >= 2^31 LSB). No undefined behaviour for any input.
 * A non-unit q (|q|^2 = n) is not normalized: the cheap form then gives
 * R v + (n - 1) (R v - v), R the rotation of q / |q|, so the error against R v grows by up to
 * QIMU_QUAT_Q30_ROTATE_NORM_FACTOR |v| |n - 1| per component (|R v - v| <= 2 |v|, reached for
 * a half turn; it is not |v| |n - 1|, the length change of q v q*).
 * Cost: eighteen 32x64-bit multiplies.
 */
qimu_vec3_i32 qimu_quat_rotate_q30(qimu_quat_q30 q, qimu_vec3_i32 v);

/** Maximum error of qimu_quat_rotate_q30 for a unit q [LSB of the vector's format]; a non-unit
 *  q adds QIMU_QUAT_Q30_ROTATE_NORM_FACTOR * |v| * | |q|^2 - 1 | (see above). */
#define QIMU_QUAT_Q30_ROTATE_MAX_ERR_LSB 1.0 /* measured 0.87 */
/** Factor of |v| | |q|^2 - 1 | in the error of qimu_quat_rotate_q30 for a non-unit q. */
#define QIMU_QUAT_Q30_ROTATE_NORM_FACTOR 2.0

/**
 * @brief Inverse rotation: v' = q* v q (for q_es: earth frame -> sensor frame).
 *
 * Scaling and overflow: as qimu_quat_rotate_q30.
 */
qimu_vec3_i32 qimu_quat_rotate_inv_q30(qimu_quat_q30 q, qimu_vec3_i32 v);

/**
 * @brief Integrate body rates over one step: q * exp(omega dt / 2), then qimu_quat_renormalize_q30.
 * @param[in] q orientation q_es before the step.
 * @param[in] omega_q25 body angular rate [rad/s] in the sensor frame, Q7.25.
 * @param[in] dt_q32 time step [s], unsigned Q0.32.
 * @return orientation after the step, | |q| - 1 | within the drift bound.
 *
 * The exponential is exact (not a first-order approximation): with h = omega dt / 2 and
 * a = |h|, exp(h) = cos(a) + sinc(a) h from Taylor polynomials in a^2, valid to 2^-35 for
 * a^2 <= 1/2; larger steps are halved k times and squared back (scaling and squaring).
 * Scaling and overflow: h is formed at 2^-30 rad from the 64-bit product omega * dt; each
 * component of h saturates at +-2 rad, so a step is exact while every |omega_i| dt < 4 rad
 * (for a +-2000 deg/s gyro: any dt below 114 ms). Result components are within 3 LSB of the
 * exact step for |h| <= 0.7 rad (no squaring; measured 2.0 LSB) and within 6 LSB for larger
 * steps (measured 4.2 LSB). Cost: about 60 32x32->64 multiplies (more with squarings).
 */
qimu_quat_q30 qimu_quat_integrate_gyro_q30(qimu_quat_q30 q, qimu_vec3_i32 omega_q25,
                                           uint32_t dt_q32);

/**
 * @brief Euler ZYX angles of q = qz(yaw) * qy(pitch) * qx(roll) (conventions.h).
 *
 * The rotation-matrix entries are formed exactly in 64 bits from the normalized q; pitch is
 * atan2(-r20, sqrt(r00^2 + r10^2)), which stays accurate right up to +-90 deg. Gimbal lock: when
 * cos(pitch) < QIMU_QUAT_Q30_GIMBAL_COS_RAW * 2^-30, pitch is returned as +-QIMU_ANGLE_PI_2,
 * roll as 0 and the combined angle (yaw - roll at +90 deg, yaw + roll at -90 deg, wrapped to
 * [-pi, pi]) as yaw. Scaling and overflow: any q (it is normalized first); the zero quaternion
 * gives (0, 0, 0). Away from the lock every angle is within a few LSB of the angles of the
 * rotation q stands for; near it yaw and roll individually are defined only to about
 * 2^-30 / cos(pitch), their defined combination stays accurate.
 * @param[in] q orientation q_es (sensor -> earth)
 * @param[out] yaw_q29 yaw about earth z [rad], Q3.29, in [-pi, pi]
 * @param[out] pitch_q29 pitch about the once-rotated y [rad], Q3.29, in [-pi/2, pi/2]
 * @param[out] roll_q29 roll about the sensor x [rad], Q3.29, in [-pi, pi]
 */
void qimu_quat_to_euler_zyx_q30(qimu_quat_q30 q, int32_t *yaw_q29, int32_t *pitch_q29,
                                int32_t *roll_q29);

/**
 * @brief Normalized linear interpolation on the short path: normalize(a + t (b' - a)), with
 *        b' = b or -b, whichever is closer to a.
 * @param[in] t_q30 interpolation parameter, Q2.30, clamped to [0, 1].
 *
 * Scaling and overflow: the result is unit within the drift bound; t = 0 gives a (normalized),
 * t = 1 gives b' (normalized).
 */
qimu_quat_q30 qimu_quat_nlerp_q30(qimu_quat_q30 a, qimu_quat_q30 b, int32_t t_q30);

/**
 * @brief Spherical linear interpolation on the short path: a * (a* b')^t, constant angular speed.
 * @param[in] a, b unit quaternions; b' = b or -b, whichever is closer to a.
 * @param[in] t_q30 interpolation parameter, Q2.30, clamped to [0, 1].
 *
 * Computed without division: the relative rotation r = a* b' is split into angle
 * (atan2(|r_v|, r_w)) and unit axis (r_v / |r_v| by reciprocal square root), so it is safe for
 * nearly equal inputs (r_v = 0 returns a) and nearly opposite ones. Scaling and overflow: the
 * result is renormalized (qimu_quat_renormalize_q30).
 */
qimu_quat_q30 qimu_quat_slerp_q30(qimu_quat_q30 a, qimu_quat_q30 b, int32_t t_q30);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_QUAT_Q30_H */
