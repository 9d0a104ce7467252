/* SPDX-License-Identifier: MIT */
/**
 * @file quat_f32.h
 * @brief Quaternion and 3-vector math in single precision (float core).
 *
 * Every function follows conventions.h: Hamilton product, components w x y z, a unit quaternion
 * q_ab maps frame b to frame a (v_a = q_ab v_b q_ab*), composition q_ac = q_ab * q_bc, angles in
 * rad, rates in rad/s, time in s. All values are small structs passed and returned by value;
 * nothing here keeps state, allocates or fails. docs/conventions.md explains the same in prose.
 *
 * Input hygiene: functions that build a rotation or a unit value (normalize, renormalize, inv,
 * from_*, exp, log, to_axis_angle, slerp, nlerp, integrate) return a documented, finite fallback
 * (normally the identity or the zero vector) for a zero, NaN or Inf input, so a filter state is
 * never poisoned. Pure algebra (add, mul, scale, dot, ...) and functions that apply a given unit
 * rotation (rotate, to_matrix, to_euler, angle_between) follow IEEE arithmetic: NaN in, NaN out.
 *
 * Normalization drift (policy, see docs/conventions.md "Normalization drift"):
 *   A quaternion kept as state (filter attitude, integrated gyro) is passed through
 *   qimu_quat_renormalize_f32() after every product or integration step. With
 *   e = |q|^2 - 1 computed in float:
 *     - |e| <= QIMU_RENORM_NEWTON_LIMIT_F32 (2^-11): one Newton step of 1/sqrt(|q|^2) from the
 *       starting guess 1, i.e. q *= (3 - |q|^2) / 2 (two multiplies and an add per call);
 *     - otherwise: full normalization q / sqrt(|q|^2) (scaled so zero, denormal and huge inputs
 *       are safe; zero and non-finite inputs give the identity).
 *   Bound: for every finite non-zero input the result satisfies
 *     | |q| - 1 | <= QIMU_NORM_BOUND_F32 = 4 FLT_EPSILON (4.77e-7),
 *   so a state that is renormalized after every step never drifts: the error does not grow with
 *   the number of steps. (Newton residual 3 e^2 / 8 <= 0.75 FLT_EPSILON at the limit, plus at
 *   most about 3 units of rounding, 1 unit = FLT_EPSILON / 2.)
 */
#ifndef QIMU_QUAT_F32_H
#define QIMU_QUAT_F32_H

#include <float.h>

#include "qimu/conventions.h"
#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** |q|^2 - 1 up to which qimu_quat_renormalize_f32() uses one Newton step (2^-11). */
#define QIMU_RENORM_NEWTON_LIMIT_F32 (1.0f / 2048.0f)

/** Largest | |q| - 1 | a result of qimu_quat_renormalize_f32() can have (4 FLT_EPSILON). */
#define QIMU_NORM_BOUND_F32 (4.0f * FLT_EPSILON)

/**
 * cos(pitch) below which qimu_quat_to_euler_zyx_f32() treats the attitude as gimbal locked
 * (2^-17, i.e. |pitch| within 4.4e-4 deg of 90 deg).
 */
#define QIMU_EULER_GIMBAL_COS_F32 (1.0f / 131072.0f)

/* ------------------------------------------------------------------------------------------ */
/* 3-vectors                                                                                   */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief Vector sum a + b.
 * @param[in] a first vector (any unit and frame)
 * @param[in] b second vector, same unit and frame as a
 * @return a + b, same unit and frame
 */
qimu_vec3_f32 qimu_vec3_add_f32(qimu_vec3_f32 a, qimu_vec3_f32 b);

/**
 * @brief Vector difference a - b.
 * @param[in] a first vector (any unit and frame)
 * @param[in] b second vector, same unit and frame as a
 * @return a - b, same unit and frame
 */
qimu_vec3_f32 qimu_vec3_sub_f32(qimu_vec3_f32 a, qimu_vec3_f32 b);

/**
 * @brief Vector times scalar.
 * @param[in] v vector (any unit and frame)
 * @param[in] s scale factor (dimensionless)
 * @return s v, unit and frame of v
 */
qimu_vec3_f32 qimu_vec3_scale_f32(qimu_vec3_f32 v, float s);

/**
 * @brief Dot product.
 * @param[in] a first vector
 * @param[in] b second vector, same frame as a
 * @return a . b (product of the units of a and b)
 */
float qimu_vec3_dot_f32(qimu_vec3_f32 a, qimu_vec3_f32 b);

/**
 * @brief Cross product, right-handed.
 * @param[in] a first vector
 * @param[in] b second vector, same frame as a
 * @return a x b, in the frame of a and b
 */
qimu_vec3_f32 qimu_vec3_cross_f32(qimu_vec3_f32 a, qimu_vec3_f32 b);

/**
 * @brief Euclidean length, without overflow or underflow in the intermediate squares.
 * @param[in] v vector (any unit)
 * @return |v| in the unit of v; NaN if a component is NaN, +Inf if one is infinite
 */
float qimu_vec3_norm_f32(qimu_vec3_f32 v);

/**
 * @brief Unit vector in the direction of v.
 * @param[in] v vector (any unit and frame); denormal and huge components are handled
 * @return v / |v| (dimensionless, frame of v); the zero vector if v is zero or has a NaN or Inf
 *         component
 */
qimu_vec3_f32 qimu_vec3_normalize_f32(qimu_vec3_f32 v);

/* ------------------------------------------------------------------------------------------ */
/* Hamilton algebra                                                                            */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief The identity rotation 1 + 0i + 0j + 0k.
 * @return {1, 0, 0, 0}
 */
qimu_quat_f32 qimu_quat_identity_f32(void);

/**
 * @brief Component-wise sum a + b (not a rotation operation).
 * @param[in] a first quaternion
 * @param[in] b second quaternion
 * @return a + b
 */
qimu_quat_f32 qimu_quat_add_f32(qimu_quat_f32 a, qimu_quat_f32 b);

/**
 * @brief Component-wise difference a - b.
 * @param[in] a first quaternion
 * @param[in] b second quaternion
 * @return a - b
 */
qimu_quat_f32 qimu_quat_sub_f32(qimu_quat_f32 a, qimu_quat_f32 b);

/**
 * @brief Quaternion times scalar.
 * @param[in] q quaternion
 * @param[in] s scale factor (dimensionless)
 * @return s q
 */
qimu_quat_f32 qimu_quat_scale_f32(qimu_quat_f32 q, float s);

/**
 * @brief Hamilton product a * b (conventions.h).
 *
 * For rotations a = q_ab and b = q_bc the product is q_ac: b is applied first. The result is not
 * renormalized; see qimu_quat_renormalize_f32() for state kept over many products.
 * @param[in] a left factor
 * @param[in] b right factor
 * @return a * b
 */
qimu_quat_f32 qimu_quat_mul_f32(qimu_quat_f32 a, qimu_quat_f32 b);

/**
 * @brief Conjugate q* = w - xi - yj - zk; for a unit q_ab this is q_ba, the inverse rotation.
 * @param[in] q quaternion
 * @return q*
 */
qimu_quat_f32 qimu_quat_conj_f32(qimu_quat_f32 q);

/**
 * @brief Squared norm w^2 + x^2 + y^2 + z^2 (may underflow or overflow for extreme inputs).
 * @param[in] q quaternion
 * @return |q|^2
 */
float qimu_quat_norm_sq_f32(qimu_quat_f32 q);

/**
 * @brief Norm |q|, computed with scaling so that denormal or huge components do not underflow
 *        or overflow in the squares.
 * @param[in] q quaternion
 * @return |q|; NaN if a component is NaN, +Inf if one is infinite
 */
float qimu_quat_norm_f32(qimu_quat_f32 q);

/**
 * @brief Multiplicative inverse q^-1 = q* / |q|^2, so that q * q^-1 = 1.
 *
 * Computed with scaling, so denormal and huge quaternions invert correctly as long as the
 * result is representable (for |q| < 1 / FLT_MAX the components overflow to +-Inf, IEEE style).
 * Zero-norm guard: a zero quaternion, or one with a NaN or Inf component, has no usable inverse and
 * the identity is returned (the "do nothing" rotation).
 * @param[in] q quaternion (need not be unit)
 * @return q^-1, or the identity for zero / non-finite q
 */
qimu_quat_f32 qimu_quat_inv_f32(qimu_quat_f32 q);

/**
 * @brief 4-D dot product a.w b.w + a.x b.x + a.y b.y + a.z b.z.
 *
 * For unit quaternions this is cos(theta / 2) of the rotation between them, with the sign of
 * the double cover (negative: b is closer to -a).
 * @param[in] a first quaternion
 * @param[in] b second quaternion
 * @return a . b
 */
float qimu_quat_dot_f32(qimu_quat_f32 a, qimu_quat_f32 b);

/**
 * @brief Unit quaternion q / |q| (full normalization with scaling).
 *
 * Zero guard: a zero quaternion, or one with a NaN or Inf component, gives the identity. Denormal
 * and huge components are scaled first, so they normalize correctly.
 * @param[in] q quaternion
 * @return q / |q| with | |q| - 1 | <= QIMU_NORM_BOUND_F32, or the identity
 */
qimu_quat_f32 qimu_quat_normalize_f32(qimu_quat_f32 q);

/**
 * @brief Drift control for a quaternion kept as state: the policy in the file comment.
 *
 * One Newton step of 1/sqrt(|q|^2) when | |q|^2 - 1 | <= QIMU_RENORM_NEWTON_LIMIT_F32, else
 * qimu_quat_normalize_f32(). Call it after every product or integration step of a state.
 * @param[in] q quaternion, normally close to unit
 * @return q rescaled so that | |q| - 1 | <= QIMU_NORM_BOUND_F32; the identity for zero or
 *         non-finite q
 */
qimu_quat_f32 qimu_quat_renormalize_f32(qimu_quat_f32 q);

/**
 * @brief Canonical sign of the double cover: q if w >= 0, else -q (same rotation).
 * @param[in] q quaternion
 * @return +-q with w >= 0 (q is returned unchanged when w is +-0 or NaN)
 */
qimu_quat_f32 qimu_quat_canonical_f32(qimu_quat_f32 q);

/* ------------------------------------------------------------------------------------------ */
/* Rotations                                                                                   */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief Rotation by angle_rad about axis: q = cos(angle / 2) + sin(angle / 2) u, u = axis /
 * |axis|.
 * @param[in] axis rotation axis in the frame the rotation acts in; need not be unit
 * @param[in] angle_rad rotation angle [rad], right-hand rule about axis
 * @return unit quaternion; the identity if axis is zero or any input is NaN or Inf
 */
qimu_quat_f32 qimu_quat_from_axis_angle_f32(qimu_vec3_f32 axis, float angle_rad);

/**
 * @brief Axis and angle of the rotation q (sign-insensitive: q and -q give the same result).
 * @param[in] q rotation (need not be exactly unit; its direction is used)
 * @param[out] axis unit rotation axis; {1, 0, 0} when the angle is 0 (any axis would do)
 * @param[out] angle_rad rotation angle in [0, pi] [rad]
 * @note A zero or non-finite q is treated as the identity (axis {1,0,0}, angle 0).
 */
void qimu_quat_to_axis_angle_f32(qimu_quat_f32 q, qimu_vec3_f32 *axis, float *angle_rad);

/**
 * @brief Rotate a vector: v' = q v q* for a unit quaternion q_ab mapping frame b to frame a.
 *
 * Cheap form (15 multiplies): t = 2 (u x v), v' = v + w t + u x t, with q = w + u.
 * @param[in] q unit quaternion q_ab
 * @param[in] v vector in frame b (any unit)
 * @return the same vector expressed in frame a, unit of v
 */
qimu_vec3_f32 qimu_quat_rotate_f32(qimu_quat_f32 q, qimu_vec3_f32 v);

/**
 * @brief Inverse rotation: v' = q* v q, mapping frame a back to frame b for q = q_ab.
 * @param[in] q unit quaternion q_ab
 * @param[in] v vector in frame a (any unit)
 * @return the same vector expressed in frame b, unit of v
 */
qimu_vec3_f32 qimu_quat_rotate_inv_f32(qimu_quat_f32 q, qimu_vec3_f32 v);

/**
 * @brief Compose rotations: q_ac = q_ab * q_bc (q_bc is applied first, then q_ab).
 *
 * Example: q_es (sensor -> earth) = q_eb (body -> earth) * q_bs (sensor mounting in the body).
 * Equal to qimu_quat_mul_f32(q_ab, q_bc); not renormalized.
 * @param[in] q_ab rotation mapping frame b to frame a
 * @param[in] q_bc rotation mapping frame c to frame b
 * @return q_ac mapping frame c to frame a
 */
qimu_quat_f32 qimu_quat_compose_f32(qimu_quat_f32 q_ab, qimu_quat_f32 q_bc);

/* ------------------------------------------------------------------------------------------ */
/* Conversions                                                                                 */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief Rotation matrix of a unit quaternion q_ab, row-major: v_a = m v_b.
 * @param[in] q unit quaternion q_ab
 * @param[out] m 3x3 rotation matrix, m[row][column], maps b-frame column vectors to frame a
 */
void qimu_quat_to_matrix_f32(qimu_quat_f32 q, float m[3][3]);

/**
 * @brief Unit quaternion of a rotation matrix (Shepperd's method, robust for every rotation
 *        including 180 deg turns).
 * @param[in] m row-major rotation matrix with v_a = m v_b (small non-orthogonality is tolerated)
 * @return canonical (w >= 0) unit quaternion q_ab; the identity if m contains NaN or Inf
 */
qimu_quat_f32 qimu_quat_from_matrix_f32(const float m[3][3]);

/**
 * @brief Euler ZYX angles of q = qz(yaw) * qy(pitch) * qx(roll) (conventions.h).
 *
 * Computed from sums and differences of the components (scale invariant, so q need not be
 * exactly unit), which keeps pitch and the rotation accurate right up to +-90 deg. Near the
 * lock yaw and roll individually are only defined to about FLT_EPSILON / cos(pitch), while their
 * defined combination stays accurate. Gimbal lock: when cos(pitch) < QIMU_EULER_GIMBAL_COS_F32,
 * pitch is returned as exactly +-pi/2 (the float nearest), roll as 0 and the combined angle
 * (yaw - roll at +90 deg, yaw + roll at -90 deg, wrapped) as yaw; the rotation these angles
 * describe is then within about QIMU_EULER_GIMBAL_COS_F32 rad of q. Scale: any non-zero q
 * (tiny and huge ones are scaled first); the zero quaternion gives (0, 0, 0), the identity's
 * angles, as qimu_quat_to_euler_zyx_q30() does. A NaN component gives NaN angles.
 * @param[in] q unit quaternion q_es (sensor -> earth)
 * @param[out] yaw_rad yaw about earth z [rad], in [-pi, pi]
 * @param[out] pitch_rad pitch about the once-rotated y [rad], in [-pi/2, pi/2]
 * @param[out] roll_rad roll about the sensor x [rad], in [-pi, pi]
 */
void qimu_quat_to_euler_zyx_f32(qimu_quat_f32 q, float *yaw_rad, float *pitch_rad, float *roll_rad);

/**
 * @brief Quaternion of Euler ZYX angles: q = qz(yaw) * qy(pitch) * qx(roll).
 * @param[in] yaw_rad yaw about z [rad] (any value)
 * @param[in] pitch_rad pitch about the new y [rad] (any value)
 * @param[in] roll_rad roll about the newest x [rad] (any value)
 * @return unit quaternion q_es (sensor -> earth)
 */
qimu_quat_f32 qimu_quat_from_euler_zyx_f32(float yaw_rad, float pitch_rad, float roll_rad);

/**
 * @brief Exponential map: rotation vector r = angle * axis -> q = cos(|r|/2) + sin(|r|/2) r/|r|.
 *
 * For |r| < 0.25 rad a Taylor series is used (no libm call, truncation error < 1e-8). Any
 * finite r works, up to components of FLT_MAX (|r| itself may then exceed FLT_MAX: |r| / 2 is
 * formed without overflow); for |r| far beyond 2 pi the angle carries no accurate digits, but
 * the result is still a unit quaternion about the axis of r.
 * @param[in] rotvec_rad rotation vector [rad] in the frame the rotation acts in
 * @return unit quaternion; the identity if a component is NaN or Inf
 */
qimu_quat_f32 qimu_quat_exp_f32(qimu_vec3_f32 rotvec_rad);

/**
 * @brief Logarithm map: q -> rotation vector r with |r| in [0, pi] (sign-insensitive).
 *
 * Inverse of qimu_quat_exp_f32() for |r| <= pi. Uses atan2, so it is accurate for tiny angles.
 * @param[in] q rotation (need not be exactly unit; its direction is used)
 * @return rotation vector [rad]; zero for zero or non-finite q
 */
qimu_vec3_f32 qimu_quat_log_f32(qimu_quat_f32 q);

/**
 * @brief Angle of the rotation a* b between two orientations, sign-insensitive.
 *
 * Computed as 2 atan2(|vec(a* b)|, |w(a* b)|), which stays accurate for tiny angles (acos of the
 * dot product would not).
 * @param[in] a orientation q_xa (any common frame x)
 * @param[in] b orientation q_xb
 * @return angle [rad] in [0, pi]; 0 if either input is zero, NaN if either has a NaN
 */
float qimu_quat_angle_between_f32(qimu_quat_f32 a, qimu_quat_f32 b);

/**
 * @brief Shortest-arc rotation q with q u q* parallel to v (both in the same frame).
 *
 * Uses the half-way vector (q = (|s|/2, u x s / |s|), s = u/|u| + v/|v|), accurate for every
 * angle. Exactly or numerically opposite vectors (|s| < 2^-20) give the 180 deg rotation about an
 * axis perpendicular to u (built from the coordinate axis least aligned with u).
 * @param[in] u from-vector (any length, any unit)
 * @param[in] v to-vector (any length, same frame as u)
 * @return unit quaternion; the identity if u or v is zero or non-finite
 */
qimu_quat_f32 qimu_quat_from_two_vectors_f32(qimu_vec3_f32 u, qimu_vec3_f32 v);

/* ------------------------------------------------------------------------------------------ */
/* Interpolation                                                                               */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief Spherical linear interpolation along the short path (the double cover is resolved by
 *        flipping b when a . b < 0). Same as qimu_quat_slerp_path_f32(a, b, t, QIMU_SLERP_SHORT).
 * @param[in] a unit quaternion at t = 0 (frames as b)
 * @param[in] b unit quaternion at t = 1
 * @param[in] t interpolation parameter (dimensionless), normally in [0, 1]
 * @return unit quaternion rotating at constant angular speed from a (t = 0) to +-b (t = 1)
 */
qimu_quat_f32 qimu_quat_slerp_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t);

/**
 * @brief Slerp with an explicit choice of path.
 *
 * QIMU_SLERP_SHORT turns through the rotation angle theta <= pi; QIMU_SLERP_LONG turns the
 * other way round, through 2 pi - theta. Nearly equal inputs use a sinc series (no division by
 * a tiny sin). On the long path, rotations that are equal to float precision have no defined
 * plane: the path then is the full turn about the body x axis, a * (cos(pi t) + sin(pi t) i).
 * @param[in] a unit quaternion at t = 0
 * @param[in] b unit quaternion at t = 1
 * @param[in] t interpolation parameter (dimensionless), normally in [0, 1]
 * @param[in] path QIMU_SLERP_SHORT or QIMU_SLERP_LONG
 * @return unit quaternion (renormalized)
 */
qimu_quat_f32 qimu_quat_slerp_path_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t,
                                       qimu_slerp_path path);

/**
 * @brief Normalized linear interpolation on the short path: normalize((1-t) a + t b'), with
 *        b' = +-b chosen so that a . b' >= 0. Not constant speed, but cheap and safe.
 * @param[in] a unit quaternion at t = 0
 * @param[in] b unit quaternion at t = 1
 * @param[in] t interpolation parameter (dimensionless), normally in [0, 1]
 * @return unit quaternion; the identity if the sum is zero (possible only for t outside [0, 1])
 */
qimu_quat_f32 qimu_quat_nlerp_f32(qimu_quat_f32 a, qimu_quat_f32 b, float t);

/* ------------------------------------------------------------------------------------------ */
/* Gyro integration                                                                            */
/* ------------------------------------------------------------------------------------------ */

/**
 * @brief One gyro step with the exact exponential map: q' = q * exp(omega dt / 2), then the
 *        drift policy (qimu_quat_renormalize_f32()).
 *
 * omega dt is a body (sensor-frame) rotation, applied on the right (conventions.h). For
 * |omega| dt < 0.25 rad (e.g. 2000 deg/s at 100 Hz) the Taylor path of qimu_quat_exp_f32() is
 * used, so no libm call is made. A NaN or Inf rate or dt skips the rotation (the renormalized q
 * is returned).
 * @param[in] q orientation q_es (sensor -> earth), unit
 * @param[in] gyro_rad_s angular rate of the sensor, in the sensor frame [rad/s]
 * @param[in] dt_s time step [s]
 * @return q_es at t + dt, | |q| - 1 | <= QIMU_NORM_BOUND_F32
 */
qimu_quat_f32 qimu_quat_integrate_gyro_f32(qimu_quat_f32 q, qimu_vec3_f32 gyro_rad_s, float dt_s);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_QUAT_F32_H */
