/* SPDX-License-Identifier: MIT */
/**
 * @file cf_config.h
 * @brief What the float (cf_f32.h) and fixed-point (cf_q30.h) complementary filters share: the
 *        configuration (float SI values, converted once for the fixed-point filter), its
 *        check, the flags, the skip counters and the input bounds. Design: docs/filter.md.
 *
 * Input range: every finite input is accepted and bounded before any arithmetic that could
 * overflow, as the fixed-point filter's input formats bound theirs:
 *   - accelerometer: a sample with |a| beyond QIMU_CF_ACCEL_LIMIT_M_S2 is a bad sample
 *     (BAD_ACCEL, counted: a 16 g part saturated on every axis reads 27 g); the fixed-point
 *     filter saturates each axis at that bound (its input format);
 *   - magnetometer: a sample with an axis beyond QIMU_CF_MAG_LIMIT_UT is a bad sample
 *     (BAD_MAG); the fixed-point filter saturates each axis there;
 *   - gyro: an axis at 98 % of QIMU_CF_GYRO_LIMIT_RAD_S or beyond is over-range (as one at
 *     98 % of gyro_range_rad_s), saturated at QIMU_CF_GYRO_LIMIT_RAD_S, and the start-up
 *     gains re-converge the estimate afterwards;
 *   - time step: below QIMU_CF_DT_MIN_S the sample is skipped (DT_INVALID);
 *   - samples skipped for a bad gyro reading (float filter; the fixed-point filter's integer
 *     input cannot be bad): the estimate is carried over each at the rest detector's gyro
 *     low-pass less the bias, and such samples in a row spanning more than max_gap_s are a
 *     gap (flag GAP): the start-up phase re-converges the estimate instead of the in-motion
 *     bias estimate absorbing the lost rotation. A sample skipped for a bad time step spans
 *     no time (the caller's next time step covers what elapsed), in both filters.
 */
#ifndef QIMU_CF_CONFIG_H
#define QIMU_CF_CONFIG_H

#include <stdint.h>

#include "qimu/conventions.h"
#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Status of qimu_cf_init_f32() and the other configuration calls. */
#define QIMU_CF_OK         0  /**< accepted */
#define QIMU_CF_BAD_CONFIG -1 /**< a parameter is out of range (nothing was changed) */

/** @name Flags returned by qimu_cf_flags_f32() (a bit set; the state after the last update). */
/**@{*/
#define QIMU_CF_FLAG_INITIALIZING                                                                  \
    0x0001u /**< not yet initialized, or in the fast start-up phase                                \
             */
#define QIMU_CF_FLAG_AT_REST        0x0002u /**< gyro and accel have been still for rest_time_s */
#define QIMU_CF_FLAG_ACCEL_REJECTED 0x0004u /**< accel correction skipped: disturbance */
#define QIMU_CF_FLAG_MAG_REJECTED   0x0008u /**< mag correction skipped: field disturbed */
#define QIMU_CF_FLAG_BIAS_VALID     0x0010u /**< bias estimated at rest, or set by the caller */
#define QIMU_CF_FLAG_GYRO_OVERRANGE                                                                \
    0x0020u /**< a gyro axis reached gyro_range_rad_s: held until the start-up phase that follows  \
             *   has re-converged the estimate */
#define QIMU_CF_FLAG_DT_INVALID                                                                    \
    0x0040u /**< dt < QIMU_CF_DT_MIN_S or NaN: the sample was skipped                              \
             */
#define QIMU_CF_FLAG_GAP                                                                           \
    0x0080u /**< dt > max_gap_s, or skipped samples spanning more: start-up re-entered */
#define QIMU_CF_FLAG_BAD_GYRO      0x0100u /**< gyro NaN/Inf: the sample was skipped */
#define QIMU_CF_FLAG_BAD_ACCEL     0x0200u /**< accel zero/NaN/Inf: tilt correction skipped */
#define QIMU_CF_FLAG_BAD_MAG       0x0400u /**< mag zero/NaN/Inf: heading correction skipped */
#define QIMU_CF_FLAG_MAG_RELEARNED 0x0800u /**< mag reference re-learned after a long rejection */
/**@}*/

/** @name Input and configuration bounds (see "Input range" above) */
/**@{*/
#define QIMU_CF_ACCEL_LIMIT_M_S2 256.0f  /**< accelerometer axis saturation [m/s^2] (26 g) */
#define QIMU_CF_MAG_LIMIT_UT     4096.0f /**< magnetometer axis saturation [uT] */
#define QIMU_CF_GYRO_LIMIT_RAD_S 128.0f  /**< gyro axis saturation [rad/s] (7334 deg/s) */
#define QIMU_CF_DT_MIN_S         1e-6f   /**< shortest time step of qimu_cf_update_dt_f32() [s] */
#define QIMU_CF_MAX_GAP_LIMIT_S  10.0f   /**< largest max_gap_s accepted [s] */
#define QIMU_CF_RATE_LIMIT_HZ    1e5f    /**< largest sample_rate_hz accepted [Hz] */
/**@}*/

/**
 * @brief User-tunable parameters. All are rate independent; every field has a default
 *        (qimu_cf_config_default_f32()) chosen for physics, not for a particular recording.
 */
typedef struct {
    /** Sample rate of qimu_cf_update_f32() [Hz]; at least 10 / startup_s, 4 / rest_tau_s,
     *  2 / tau_accel_s and 2 / tau_mag_s, so that no gain per sample needs a limit, and at
     *  most QIMU_CF_RATE_LIMIT_HZ. Default: 100. */
    float sample_rate_hz;
    /** Earth frame of the outputs. Default: QIMU_EARTH_ENU. */
    qimu_earth_frame earth_frame;
    /** Sensor-to-body alignment q_sb (body -> sensor), unit. Default: identity.
     *  qimu_cf_alignment_from_axes_f32() builds it for the 24 axis permutations. */
    qimu_quat_f32 alignment;
    /** Time constant of the tilt (accelerometer) correction [s]. Default: 3. */
    float tau_accel_s;
    /** Time constant of the heading (magnetometer) correction [s]. Default: 9. */
    float tau_mag_s;
    /** Length of the fast start-up phase [s]; its gains have time constant startup_s / 5, so
     *  the estimate converges within startup_s. Also used after a gap or gyro over-range.
     *  Default: 1. */
    float startup_s;
    /** Time constant of the gyro bias estimation in motion [s] (integral of the tilt
     *  correction; 0 disables it). Otherwise at least tau_accel_s (the tilt loop then has a
     *  damping of at least 0.5, docs/filter.md, "Gyro bias"), and its gain per sample,
     *  1 / (sample_rate_hz tau_accel_s bias_tau_motion_s), at most 1/2. Default: 100. */
    float bias_tau_motion_s;
    /** Rest [s]: the rest detector's gyro low-pass has time constant rest_tau_s / 4; at rest
     *  the bias is the mean of that low-pass over the rest phase so far, over at most the last
     *  rest_tau_s (exponential beyond). Default: 2. */
    float rest_tau_s;
    /** Bias estimate limit per axis [rad/s], at most QIMU_CF_GYRO_LIMIT_RAD_S; the default covers
     * the zero-rate tolerance of common MEMS gyros (MPU-6050: +-20 deg/s). Default: 0.349 (20
     * deg/s). */
    float bias_limit_rad_s;
    /** Rest: largest deviation of the gyro from its low-pass [rad/s]. Default: 0.0349 (2 deg/s). */
    float rest_gyro_rad_s;
    /** Rest: largest deviation of the accelerometer from its low-pass in the sensor frame
     *  (time constant rest_tau_s / 4, over the samples the gyro is still) [m/s^2]; its
     *  square is kept to 8 significant bits. Default: 0.5. */
    float rest_accel_m_s2;
    /** Rest: how long both must hold before rest is declared [s] (kept to 8 significant
     *  bits, 0.4 %, as are accel_recovery_s and mag_reject_max_s). Default: 1.5. */
    float rest_time_s;
    /** Acceleration rejection: the tilt correction pauses while the low-passed specific force
     *  (earth frame) leans more than this from the vertical [rad]; >= pi/2 disables.
     *  Default: 0.1745 (10 deg). */
    float accel_reject_rad;
    /** Acceleration rejection lasts at most this long [s]; then the correction applies again
     *  until the estimate is back within accel_reject_rad. Default: 5. */
    float accel_recovery_s;
    /** Magnetic rejection: the field in the earth frame (horizontal and vertical parts) may
     *  differ from the learned reference by at most this fraction of the reference norm; this
     *  bounds the norm change (+-10 %) and the dip change (+-5.7 deg) together. The reference
     *  follows an accepted field with time constant 2 tau_mag_s. Default: 0.1. */
    float mag_tol;
    /** Magnetic rejection lasts at most this long [s]; then the current field becomes the
     *  reference. Default: 60. */
    float mag_reject_max_s;
    /** Gyro full scale [rad/s], at most QIMU_CF_GYRO_LIMIT_RAD_S; a sample with an axis at
     *  >= 98 % of it counts as over-range. 0 = unknown: QIMU_CF_GYRO_LIMIT_RAD_S, beyond any
     *  MEMS gyro's full scale, is used. Default: 0. */
    float gyro_range_rad_s;
    /** Longest dt accepted by qimu_cf_update_dt_f32() [s], at most QIMU_CF_MAX_GAP_LIMIT_S;
     *  a longer gap is not integrated and restarts the fast start-up phase, as does a run of
     *  skipped samples spanning more than max_gap_s. Default: 0.5. */
    float max_gap_s;
    /** Rate of the magnetometer samples passed to the updates [Hz], when slower than the gyro
     *  (NULL between them): each one then applies the heading correction and advances the
     *  magnetic rejection timer for the interval 1 / mag_rate_hz, as VQF's magnetometer update
     *  does at its own sample time. 0 (or a rate at or above
     *  sample_rate_hz): one with every gyro sample, the interval is that sample's dt.
     *  The interval is kept to 8 significant bits (0.4 %) for the rejection timer.
     *  At least 2 / tau_mag_s and 10 / startup_s (as sample_rate_hz). Default: 0. */
    float mag_rate_hz;
} qimu_cf_config_f32;

/** Skipped-sample counters (saturating at 65535). */
typedef struct {
    uint16_t samples; /**< whole samples skipped: bad dt, bad gyro, or a gap */
    uint16_t accel;   /**< tilt corrections skipped for a bad accelerometer sample */
    uint16_t mag;     /**< heading corrections skipped for a bad magnetometer sample */
} qimu_cf_counters;

/** Body axis given as a signed sensor axis, for qimu_cf_alignment_from_axes_f32(). */
typedef enum {
    QIMU_AXIS_PX = 0, /**< +x of the sensor */
    QIMU_AXIS_NX,     /**< -x */
    QIMU_AXIS_PY,     /**< +y */
    QIMU_AXIS_NY,     /**< -y */
    QIMU_AXIS_PZ,     /**< +z */
    QIMU_AXIS_NZ      /**< -z */
} qimu_axis;

/** @brief Fill a config with the defaults documented on each field. */
void qimu_cf_config_default_f32(qimu_cf_config_f32 *cfg);

/**
 * @brief Check a configuration against the ranges documented on its fields (what
 *        qimu_cf_init_f32() and qimu_cf_config_to_q30() accept; the latter has further
 *        limits). Besides those ranges, rest_gyro_rad_s may be at most QIMU_CF_GYRO_LIMIT_RAD_S,
 *        rest_accel_m_s2 at most QIMU_CF_ACCEL_LIMIT_M_S2 and mag_tol at most 1000 (their
 *        squares are kept).
 * @return QIMU_CF_OK, or QIMU_CF_BAD_CONFIG.
 */
int qimu_cf_config_check(const qimu_cf_config_f32 *cfg);

/**
 * @brief Sensor-to-body alignment for one of the 24 axis permutations: the body x and y axes
 *        named as signed sensor axes (body z = x cross y).
 * @param[out] q_sb body -> sensor quaternion, for qimu_cf_config_f32.alignment
 * @return QIMU_CF_OK, or QIMU_CF_BAD_CONFIG if x and y are not perpendicular.
 */
int qimu_cf_alignment_from_axes_f32(qimu_axis body_x, qimu_axis body_y, qimu_quat_f32 *q_sb);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_CF_CONFIG_H */
