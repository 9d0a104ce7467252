/* SPDX-License-Identifier: MIT */
/**
 * @file cf_f32.h
 * @brief Quaternion complementary filter, float: orientation from gyro + accel (6D) and
 *        optionally magnetometer (9D), with gyro bias estimation, rest detection and
 *        disturbance rejection. Design and tuning: docs/filter.md.
 *
 * Frames (see conventions.h): the filter tracks q_es, sensor -> earth. The getters report the
 * orientation of the body, q_fb = q_fe * q_es * q_sb, where q_sb is the configured sensor-to-body
 * alignment (body -> sensor) and q_fe maps the internal ENU frame to the configured earth frame.
 * Gyro bias, gravity and linear acceleration in "the sensor frame" are in sensor axes.
 *
 * Usage: qimu_cf_config_default_f32(), change what you need, qimu_cf_init_f32(), then one
 * qimu_cf_update_f32() (fixed rate) or qimu_cf_update_dt_f32() (per-sample dt) per sample.
 * The object is caller-owned; its members are private. No heap, no globals: reentrant.
 *
 * Updates never fail: a NaN, Inf or zero input skips the part of the update that needs it,
 * sets a flag and counts the skip; the state stays finite and |q| stays within 1e-5 of 1.
 * Finite but absurd inputs are bounded (cf_config.h, "Input range").
 *
 * The configuration, flags, counters and input bounds are shared with the fixed-point filter
 * (cf_q30.h) and documented once, in cf_config.h.
 */
#ifndef QIMU_CF_F32_H
#define QIMU_CF_F32_H

#include <stdint.h>

#include "qimu/cf_config.h"
#include "qimu/conventions.h"
#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Per-sample gains of the filter at one time step (private, part of qimu_cf_f32). */
typedef struct {
    float half_dt_s;                    /* half the time step [s] */
    float accel, mag, fast, bias, rest; /* tilt, heading, start-up, motion bias, rest */
} qimu_cf_gains_f32;

/** The filter object. Members are private: use the functions below. */
typedef struct {
    qimu_quat_f32 q;            /* q_es, sensor -> internal ENU */
    qimu_quat_f32 align;        /* q_sb */
    qimu_vec3_f32 bias;         /* rad/s, sensor frame */
    qimu_vec3_f32 gyro_lp;      /* rad/s, rest detector low-pass */
    float acc_lp_x, acc_lp_y;   /* low-passed horizontal specific force, earth frame [m/s^2] */
    float mag_ref_h, mag_ref_z; /* learned field: horizontal and up components [uT] */
    float t_startup, t_rest, t_accel_rej, t_mag_rej; /* timers [s] */
    float t_bias_age; /* time since the rest-phase mean last moved the bias [s] */
    /* derived coefficients: the gains per sample at the configured rate (docs/filter.md,
     * "Cost"); qimu_cf_update_dt_f32() scales them by dt / dt_s */
    qimu_cf_gains_f32 gain;
    float rest_gyro2, bias_limit2, accel_lim2, mag_tol2, gyro_range2, max_gap_s;
    int16_t acc_ref[3]; /* rest detector: accel low-pass, sensor frame [1/2048 m/s^2] */
    /* rest_time_s, accel_recovery_s, mag_reject_max_s, rest_accel_m_s2^2 and the magnetometer
     * interval [s] (0: one with every gyro sample) as the upper 16 bits of the float */
    uint16_t rest_time_b16, accel_recovery_b16, mag_reject_max_b16, rest_accel2_b16, mag_dt_b16;
    qimu_cf_counters skipped;
    uint16_t bits; /* public flags (low 12 bits), earth frame (12-13), init state (14-15) */
} qimu_cf_f32;

/**
 * @brief Initialize the filter from a config; the filter starts uninitialized and takes its
 *        orientation from the first valid accelerometer (+ magnetometer) sample. Bias is zero.
 * @return QIMU_CF_OK, or QIMU_CF_BAD_CONFIG (cf untouched) if qimu_cf_config_check() refuses
 *         the configuration.
 */
int qimu_cf_init_f32(qimu_cf_f32 *cf, const qimu_cf_config_f32 *cfg);

/** @brief Forget the orientation and restart from the next valid sample (keeps the config and
 *         the bias estimate; the flags and counters are cleared except BIAS_VALID). */
void qimu_cf_reset_f32(qimu_cf_f32 *cf);

/**
 * @brief One sample at the configured fixed rate.
 * @param[in] gyro_rad_s  angular rate [rad/s], sensor frame
 * @param[in] accel_m_s2  specific force [m/s^2], sensor frame
 * @param[in] mag_ut      magnetic field [uT], sensor frame, or NULL (6D, or no new mag sample)
 */
void qimu_cf_update_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *gyro_rad_s,
                        const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut);

/**
 * @brief One sample with its own time step.
 * @param[in] dt_s time since the previous sample [s]. dt < QIMU_CF_DT_MIN_S (or NaN): the
 *                 sample is skipped (flag DT_INVALID); dt > max_gap_s: the gyro is not
 *                 integrated, the corrections run with the start-up gains again (flag GAP).
 */
void qimu_cf_update_dt_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *gyro_rad_s,
                           const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut,
                           float dt_s);

/** @brief Flags (QIMU_CF_FLAG_*) after the last update. */
uint16_t qimu_cf_flags_f32(const qimu_cf_f32 *cf);

/** @brief Skipped-sample counters since init or reset. */
qimu_cf_counters qimu_cf_skipped_f32(const qimu_cf_f32 *cf);

/** @brief Orientation of the body relative to the configured earth frame (body -> earth). */
qimu_quat_f32 qimu_cf_quat_f32(const qimu_cf_f32 *cf);

/**
 * @brief Set the orientation of the body relative to the configured earth frame
 *        (normalized here, whatever its finite norm; a zero or non-finite q is ignored).
 *        Marks the filter initialized.
 */
void qimu_cf_set_quat_f32(qimu_cf_f32 *cf, const qimu_quat_f32 *q_eb);

/** @brief Rotation matrix body -> earth, m[row][column]: v_earth = m v_body. */
void qimu_cf_matrix_f32(const qimu_cf_f32 *cf, float m[3][3]);

/** @brief Euler ZYX angles of the body in the earth frame [rad] (see conventions.h). */
void qimu_cf_euler_f32(const qimu_cf_f32 *cf, float *yaw, float *pitch, float *roll);

/** @brief Compass heading of the body x axis: clockwise from north, [0, 2 pi) [rad]. */
float qimu_cf_heading_f32(const qimu_cf_f32 *cf);

/** @brief Rotate the estimate about the vertical so the compass heading becomes heading_rad. */
void qimu_cf_set_heading_f32(qimu_cf_f32 *cf, float heading_rad);

/** @brief What the accelerometer reads at rest (gravity reaction, pointing up), sensor frame
 *         [m/s^2]: standard gravity times the estimated up direction. */
qimu_vec3_f32 qimu_cf_gravity_f32(const qimu_cf_f32 *cf);

/** @brief Linear acceleration (accel minus qimu_cf_gravity_f32()) in the sensor frame [m/s^2]. */
qimu_vec3_f32 qimu_cf_linear_accel_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *accel_m_s2);

/** @brief Linear acceleration in the configured earth frame [m/s^2]. */
qimu_vec3_f32 qimu_cf_earth_accel_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *accel_m_s2);

/** @brief Gyro bias estimate [rad/s], sensor frame. */
qimu_vec3_f32 qimu_cf_bias_f32(const qimu_cf_f32 *cf);

/**
 * @brief Set the gyro bias estimate (e.g. from non-volatile memory), sensor frame [rad/s];
 *        clamped to the bias limit, sets BIAS_VALID. A non-finite bias is ignored. The next
 *        rest may correct it by any amount (a bias the filter learned itself may move at a
 *        rest only as far as a bias drifts in the time since the last rest: docs/filter.md,
 *        "Slow turns taken as rest").
 */
void qimu_cf_set_bias_f32(qimu_cf_f32 *cf, const qimu_vec3_f32 *bias_rad_s);

/**
 * @brief Internal state of the float filter, for plotting and debugging
 *        (qimu_cf_get_internals_f32()). A copy: reading it changes nothing.
 */
typedef struct {
    /** Tilt innovation [rad], in [0, pi/2): the angle from the vertical of the low-passed
     *  specific force whose horizontal part the tilt correction uses, atan2(|f_h|, g), f_h the
     *  horizontal specific force in the estimate's earth frame, low-passed at twice the tilt
     *  gain, g standard gravity. Acceleration rejection pauses the correction once |f_h|
     *  exceeds g sin(accel_reject_rad), i.e. at atan(sin(accel_reject_rad)) here (9.85 deg for
     *  the default 10 deg); 0 before the first accelerometer sample. */
    float tilt_innovation_rad;
    /** Heading innovation of the magnetometer sample given to the getter [rad], in (-pi, pi]:
     *  the direction of its horizontal part in the estimate's earth frame, from north,
     *  positive towards east (clockwise seen from above); the heading correction turns the
     *  estimate by the sine of it (saturated beyond 90 deg). 0 when heading_valid is 0. */
    float heading_innovation_rad;
    /** Acceleration rejection timer [s]: how long the tilt innovation has been beyond the
     *  rejection threshold (with its hysteresis). The tilt correction is paused
     *  (ACCEL_REJECTED) for the first accel_recovery_s of it, then runs again while the timer
     *  goes on; back within the threshold it counts down at the rate it counted up (a budget:
     *  a disturbance soon after a long one is paused for what is left), to 0; 0 while
     *  INITIALIZING. */
    float accel_reject_s;
    /** Magnetic rejection timer [s]: how long magnetometer samples have been rejected as
     *  disturbed (the reference is re-learned after mag_reject_max_s); 0 while accepted. */
    float mag_reject_s;
    /** Rest timer [s]: how long gyro and accelerometer have been still; AT_REST from
     *  rest_time_s on (a rest that continues a valid bias estimate jumps by rest_tau_s when it
     *  is declared, docs/filter.md, "Rest"); 0 in motion. */
    float rest_s;
    /** The rest detector's gyro low-pass (time constant rest_tau_s / 4) [rad/s], sensor frame,
     *  bias included: at rest it reads the gyro bias. */
    qimu_vec3_f32 rest_gyro_lp_rad_s;
    /** Gain of the tilt correction in use [1/s]: 5 / startup_s while INITIALIZING, else
     *  1 / tau_accel_s (the nominal rate; a per-sample dt may cap a step's gain at 1/2). */
    float tilt_gain_per_s;
    /** Gain of the heading correction in use [1/s]: 5 / startup_s while INITIALIZING, else
     *  1 / tau_mag_s (with mag_rate_hz, to the 0.4 % the magnetometer interval is kept to). */
    float heading_gain_per_s;
    /** Learned magnetic reference [uT]: horizontal and vertical (up) components of the earth
     *  field in the earth frame; 0 until the first usable magnetometer sample. */
    float mag_ref_h_ut, mag_ref_z_ut;
    /** 1 when heading_innovation_rad is that of the given sample: it was not NULL, finite,
     *  within QIMU_CF_MAG_LIMIT_UT per axis, with a horizontal part, and the filter's heading is
     *  referenced (a magnetometer sample was applied or the orientation was set); else 0. */
    uint8_t heading_valid;
} qimu_cf_internals_f32;

/**
 * @brief Read the filter's internal state (qimu_cf_internals_f32), e.g. after each update.
 * @param[in]  mag_ut magnetometer sample [uT], sensor frame, for the heading innovation (the
 *                    one just given to the update, or any other), or NULL
 * @param[out] out    the state; every field finite
 */
void qimu_cf_get_internals_f32(const qimu_cf_f32 *cf, const qimu_vec3_f32 *mag_ut,
                               qimu_cf_internals_f32 *out);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_CF_F32_H */
