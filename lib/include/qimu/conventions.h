/* SPDX-License-Identifier: MIT */
/**
 * @file conventions.h
 * @brief The conventions every qimu module follows, stated once.
 *
 * Quaternions
 *   - Hamilton product: i^2 = j^2 = k^2 = ijk = -1.
 *   - Component order w x y z (scalar first), in memory and in every API.
 *   - A unit quaternion q rotates a vector v by v' = q v q*  (active rotation).
 *   - A filter quaternion q_es maps the sensor frame to the earth frame:
 *         v_earth = q_es v_sensor q_es*
 *     so q_es is "the orientation of the sensor relative to the earth frame".
 *   - Composition: q_ac = q_ab * q_bc (the frame subscripts cancel from the inside).
 *     Applying q_bc first and then q_ab is q_ab * q_bc.
 *   - Gyro integration uses body rates: q(t+dt) = q(t) * exp(omega_sensor * dt / 2).
 *   - q and -q are the same rotation; the "canonical" sign has w >= 0.
 *
 * Euler angles
 *   - ZYX (Tait-Bryan) intrinsic: yaw psi about z, then pitch theta about the new y, then roll
 *     phi about the new x:  q = qz(psi) * qy(theta) * qx(phi).
 *   - Ranges: yaw and roll in [-pi, pi], pitch in [-pi/2, pi/2].
 *   - At gimbal lock (|pitch| = pi/2) only yaw - roll (pitch = +pi/2) or yaw + roll
 *     (pitch = -pi/2) is defined; qimu returns pitch exactly, roll = 0 and puts the whole
 *     combined angle into yaw.
 *
 * Earth frames offered (z is always the third axis of the frame named)
 *   - ENU: x east, y north, z up.     Gravity points along -z, an accelerometer at rest reads +g z.
 *   - NED: x north, y east, z down.   Gravity along +z, an accelerometer at rest reads -g z.
 *   - NWU: x north, y west, z up.     Gravity along -z, an accelerometer at rest reads +g z.
 *
 * Units (SI, and in the names where a reader could doubt)
 *   - angles in rad, angular rate in rad/s (`gyro_rad_s`), time in s (`dt_s`),
 *   - acceleration in m/s^2 (`accel_m_s2`); an accelerometer measures specific force, so at rest
 *     it reads +1 g pointing away from the earth,
 *   - magnetic field in uT (`mag_ut`).
 *
 * Fixed point
 *   - Qm.n means a signed 32-bit integer with m integer bits (sign included) and n fraction
 *     bits, m + n = 32, value = raw / 2^n. Quaternion components are Q2.30, so +1.0 is exact
 *     (0x40000000) and the range is [-2, 2).
 *   - Every fixed-point function documents its scaling, rounding and saturation.
 */
#ifndef QIMU_CONVENTIONS_H
#define QIMU_CONVENTIONS_H

#ifdef __cplusplus
extern "C" {
#endif

/** Earth frames a filter can report in. */
typedef enum {
    QIMU_EARTH_ENU = 0, /**< x east, y north, z up */
    QIMU_EARTH_NED = 1, /**< x north, y east, z down */
    QIMU_EARTH_NWU = 2  /**< x north, y west, z up */
} qimu_earth_frame;

/** Standard gravity [m/s^2] (CGPM 1901). */
#define QIMU_STANDARD_GRAVITY_M_S2 9.80665f

#ifdef __cplusplus
}
#endif

#endif /* QIMU_CONVENTIONS_H */
