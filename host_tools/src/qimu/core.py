# SPDX-License-Identifier: MIT
"""The quaternion functions of the C core (lib/include/qimu/quat_f32.h and quat_q30.h), named
as in C without the `qimu_` prefix; their docs, frames and error bounds are those headers'.

Float functions take and return tuples of Python floats (rounded to float on the way in:
quaternions w x y z, vectors x y z, angles in rad). Fixed-point functions take and return raw
integers: Q2.30 quaternions (1.0 = 2**30), vectors in the Q format the header names, angles
Q3.29 (ANGLE_FRAC), rates Q25 (RATE_FRAC), time steps Q0.32 [s].

    from qimu import core
    q = core.quat_from_axis_angle_f32((0, 0, 1), 0.5)
    core.quat_rotate_f32(q, (1, 0, 0))
"""
from qimu._core import (ACCEL_FRAC, ANGLE_FRAC, LIB_VERSION, MAG_FRAC, RATE_FRAC,
                        quat_angle_between_f32, quat_canonical_f32, quat_compose_f32,
                        quat_conj_f32, quat_conj_q30, quat_dot_f32, quat_dot_q30, quat_exp_f32,
                        quat_from_axis_angle_f32, quat_from_axis_angle_q30,
                        quat_from_euler_zyx_f32, quat_from_matrix_f32,
                        quat_from_two_vectors_f32, quat_integrate_gyro_f32,
                        quat_integrate_gyro_q30, quat_inv_f32, quat_log_f32, quat_mul_f32,
                        quat_mul_q30, quat_nlerp_f32, quat_nlerp_q30, quat_norm_f32,
                        quat_norm_q30, quat_normalize_f32, quat_normalize_q30,
                        quat_renormalize_f32, quat_renormalize_q30, quat_rotate_f32,
                        quat_rotate_inv_f32, quat_rotate_inv_q30, quat_rotate_q30,
                        quat_slerp_f32, quat_slerp_q30, quat_to_axis_angle_f32,
                        quat_to_euler_zyx_f32, quat_to_euler_zyx_q30, quat_to_matrix_f32)

Q30_ONE = 1 << 30  # 1.0 in Q2.30

__all__ = [
    "ACCEL_FRAC", "ANGLE_FRAC", "LIB_VERSION", "MAG_FRAC", "RATE_FRAC", "Q30_ONE",
    "quat_angle_between_f32", "quat_canonical_f32", "quat_compose_f32", "quat_conj_f32",
    "quat_conj_q30", "quat_dot_f32", "quat_dot_q30", "quat_exp_f32", "quat_from_axis_angle_f32",
    "quat_from_axis_angle_q30", "quat_from_euler_zyx_f32", "quat_from_matrix_f32",
    "quat_from_two_vectors_f32", "quat_integrate_gyro_f32", "quat_integrate_gyro_q30",
    "quat_inv_f32", "quat_log_f32", "quat_mul_f32", "quat_mul_q30", "quat_nlerp_f32",
    "quat_nlerp_q30", "quat_norm_f32", "quat_norm_q30", "quat_normalize_f32",
    "quat_normalize_q30", "quat_renormalize_f32", "quat_renormalize_q30", "quat_rotate_f32",
    "quat_rotate_inv_f32", "quat_rotate_inv_q30", "quat_rotate_q30", "quat_slerp_f32",
    "quat_slerp_q30", "quat_to_axis_angle_f32", "quat_to_euler_zyx_f32",
    "quat_to_euler_zyx_q30", "quat_to_matrix_f32",
]
