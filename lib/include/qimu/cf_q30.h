/* SPDX-License-Identifier: MIT */
/**
 * @file cf_q30.h
 * @brief Quaternion complementary filter in fixed point: the algorithm of cf_f32.h (same
 *        behaviour, flags and API shape, suffix _q30) with no floating point at all, no
 *        division and no libm. Design: docs/filter.md; formats: docs/fixed-point.md.
 *
 * Input formats (see fix.h):
 *   - angular rate: Q7.25 rad/s (|w| < 64 rad/s)
 *   - specific force: Q16.16 m/s^2, saturated internally at +-256 m/s^2 per axis
 *   - magnetic field: Q16.16 uT, saturated internally at +-4096 uT per axis (only the
 *     direction and the ratio to the learned reference matter)
 *   - time step: unsigned Q0.32 s (so dt < 1 s; max_gap_s must be below 1 s)
 * Outputs: quaternions Q2.30, gyro bias Q7.25 rad/s, gravity and linear acceleration
 * Q16.16 m/s^2, Euler angles Q3.29 rad, heading Q4.28 rad, matrix Q2.30.
 *
 * Configuration: fill a qimu_cf_config_f32 (cf_config.h) and convert it once with
 * qimu_cf_config_to_q30() (a float function, lib/src/cf_q30_config.c, not part of the fixed-point
 * object), then qimu_cf_init_q30(). The update path itself uses integers only. With no float on
 * the target, `qimu config --q30` (host tools) writes the same qimu_cf_config_q30 as a C
 * initializer to compile in instead (docs/fixed-point.md).
 *
 * Internal formats: the quaternion Q2.30, the bias Q2.30 rad/s (so bias_limit_rad_s < 2), the
 * gyro low-pass Q7.25, the earth-frame accelerometer low-pass Q10.22 m/s^2, the magnetic
 * reference Q16.16 uT, timers unsigned Q8.24 s (saturating at 256 s, so every time parameter
 * must be below 256 s), per-step gains as a 16-bit mantissa and a shift. The corrections work
 * on 16-bit operands (rotation rows Q2.14); the gyro integration keeps 32 bits
 * (docs/fixed-point.md, "Cost on Cortex-M0+").
 */
#ifndef QIMU_CF_Q30_H
#define QIMU_CF_Q30_H

#include <stdint.h>

#include "qimu/cf_config.h"
#include "qimu/fix.h"
#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Fraction bits of the magnetic-field input format Q16.16 [uT]. */
#define QIMU_MAG_FRAC_Q30 16

/** Per-step gains of qimu_cf_config_q30 (index into gain_m / gain_s). */
enum {
    QIMU_CF_Q30_GAIN_ACCEL, /* dt / tau_accel_s */
    QIMU_CF_Q30_GAIN_FAST,  /* 5 dt / startup_s */
    QIMU_CF_Q30_GAIN_REST,  /* 4 dt / rest_tau_s: the rest detector's gyro low-pass */
    QIMU_CF_Q30_GAIN_BIAS,  /* dt / (tau_accel_s bias_tau_motion_s) */
    QIMU_CF_Q30_GAIN_MAG,   /* dt / tau_mag_s, per magnetometer interval with mag_rate_hz */
    QIMU_CF_Q30_GAINS
};

/**
 * @brief The configuration in fixed point, derived from a qimu_cf_config_f32 by
 *        qimu_cf_config_to_q30(). Fields are private (their meaning is that of the float field
 *        of the same stem, in the unit and format given). It is kept whole in the filter object,
 *        so it holds only what the filter reads, in the narrowest format that serves.
 */
typedef struct {
    qimu_quat_q30 align;  /* q_sb, Q2.30 */
    uint32_t dt;          /* 1 / sample_rate_hz, Q0.32 s */
    int32_t bias_limit;   /* Q2.30 rad/s (the bias may sit at the limit for long: exact) */
    uint16_t max_gap;     /* Q0.16 s */
    uint16_t gyro_range;  /* 0.98 full scale, Q7.9 rad/s; 0 = no check */
    uint16_t rest_gyro;   /* Q1.15 rad/s */
    uint16_t rest_accel2; /* rest_accel_m_s2^2 to 8 significant bits, Q2.14 m^2/s^4 */
    uint16_t mag_dt;      /* 1 / mag_rate_hz to 8 significant bits, Q0.16 s; 0: per sample */
    uint16_t accel_sin;   /* sin(accel_reject_rad), Q2.14; 0xFFFF disables the rejection */
    uint16_t mag_tol2;    /* mag_tol^2, Q2.14 */
    uint16_t startup, rest_time, rest_tau, accel_recovery, mag_reject_max; /* Q8.8 s */
    uint16_t gain_m[QIMU_CF_Q30_GAINS]; /* per-step gain at dt: gain_m / 2^gain_s, */
    uint8_t gain_s[QIMU_CF_Q30_GAINS];  /* gain_m <= 2^15, gain_s >= 16 (gain <= 1/2) */
    uint8_t earth_frame;                /* qimu_earth_frame */
} qimu_cf_config_q30;

/** The filter object. Members are private: use the functions below. */
typedef struct {
    qimu_cf_config_q30 cfg;
    qimu_quat_q30 q;              /* q_es, Q2.30 */
    int32_t bias[3];              /* Q2.30 rad/s */
    int32_t gyro_lp[3];           /* Q7.25 rad/s */
    int32_t acc_lp_x, acc_lp_y;   /* Q10.22 m/s^2 */
    int32_t mag_ref_h, mag_ref_z; /* Q16.16 uT */
    /* Q8.24 s; t_phase is the start-up time while INITIALIZING, then the acceleration
     * rejection time (which the start-up phase holds at zero) */
    uint32_t t_phase, t_rest, t_mag_rej;
    uint32_t t_bias_age; /* Q8.24 s since the rest-phase mean last moved the bias */
    qimu_cf_counters skipped;
    uint16_t bits;
    int16_t acc_ref[3]; /* rest detector: accel low-pass, sensor frame, Q5.11 m/s^2 */
    uint16_t inv_dt;    /* 2^(15 + L) / cfg.dt, L the leading bit of cfg.dt (scales the gains) */
} qimu_cf_q30;

/**
 * @brief Convert a float configuration (checked by qimu_cf_config_check()) to fixed point.
 *        Float code: call it once, at start-up or offline (the result may be stored as a
 *        constant). Extra limits of the fixed-point filter: max_gap_s < 1, bias_limit_rad_s < 2,
 *        every time parameter < 256 s (kept to 1/256 s), 1 < sample_rate_hz < 65536,
 *        mag_tol < 2, rates <= 127 1/s, rest_gyro_rad_s < 1, rest_accel_m_s2 < 2, mag_rate_hz
 *        above 1 where it is used (below sample_rate_hz). Every
 *        per-step gain (rate times dt) is capped at 1/2 for a per-sample dt (the float filter
 *        caps the rest detector's low-pass gain, 4 dt / rest_tau_s, at 1 instead; the
 *        difference shows only when dt exceeds rest_tau_s / 8).
 * @return QIMU_CF_OK, or QIMU_CF_BAD_CONFIG (out untouched).
 */
int qimu_cf_config_to_q30(const qimu_cf_config_f32 *cfg, qimu_cf_config_q30 *out);

/** @brief Initialize as qimu_cf_init_f32() from a converted configuration. */
int qimu_cf_init_q30(qimu_cf_q30 *cf, const qimu_cf_config_q30 *cfg);

/** @brief As qimu_cf_reset_f32(). */
void qimu_cf_reset_q30(qimu_cf_q30 *cf);

/**
 * @brief One sample at the configured fixed rate (as qimu_cf_update_f32()).
 * @param[in] gyro_q25 angular rate, Q7.25 rad/s, sensor frame
 * @param[in] accel_q16 specific force, Q16.16 m/s^2, sensor frame
 * @param[in] mag_q16 magnetic field, Q16.16 uT, sensor frame, or NULL
 */
void qimu_cf_update_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                        const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16);

/**
 * @brief One sample with its own time step dt_q32 (unsigned Q0.32 s), as
 *        qimu_cf_update_dt_f32(): dt = 0 skips the sample (DT_INVALID), dt > max_gap_s is a
 *        GAP. A caller with a longer gap than 1 s passes UINT32_MAX.
 */
void qimu_cf_update_dt_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *gyro_q25,
                           const qimu_vec3_i32 *accel_q16, const qimu_vec3_i32 *mag_q16,
                           uint32_t dt_q32);

/* The getters and setters below do what their float twins in cf_f32.h do (documented there,
 * frames included); each says only its fixed-point format. */

/** @brief As qimu_cf_flags_f32(). */
uint16_t qimu_cf_flags_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_skipped_f32(). */
qimu_cf_counters qimu_cf_skipped_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_quat_f32(): Q2.30, w >= 0. */
qimu_quat_q30 qimu_cf_quat_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_set_quat_f32(), Q2.30 (zero is ignored). */
void qimu_cf_set_quat_q30(qimu_cf_q30 *cf, const qimu_quat_q30 *q_eb);

/** @brief As qimu_cf_matrix_f32(): Q2.30. */
void qimu_cf_matrix_q30(const qimu_cf_q30 *cf, int32_t m[3][3]);

/** @brief As qimu_cf_euler_f32(): Q3.29 rad. */
void qimu_cf_euler_q30(const qimu_cf_q30 *cf, int32_t *yaw_q29, int32_t *pitch_q29,
                       int32_t *roll_q29);

/** @brief As qimu_cf_heading_f32(): Q4.28 rad (2 pi does not fit Q3.29). */
int32_t qimu_cf_heading_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_set_heading_f32(), heading_q28 in Q4.28 rad. */
void qimu_cf_set_heading_q30(qimu_cf_q30 *cf, int32_t heading_q28);

/** @brief As qimu_cf_gravity_f32(): Q16.16 m/s^2. */
qimu_vec3_i32 qimu_cf_gravity_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_linear_accel_f32(): Q16.16 m/s^2. */
qimu_vec3_i32 qimu_cf_linear_accel_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *accel_q16);

/** @brief As qimu_cf_earth_accel_f32(): Q16.16 m/s^2. */
qimu_vec3_i32 qimu_cf_earth_accel_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *accel_q16);

/** @brief As qimu_cf_bias_f32(): Q7.25 rad/s. */
qimu_vec3_i32 qimu_cf_bias_q30(const qimu_cf_q30 *cf);

/** @brief As qimu_cf_set_bias_f32(), Q7.25 rad/s. */
void qimu_cf_set_bias_q30(qimu_cf_q30 *cf, const qimu_vec3_i32 *bias_q25);

/**
 * @brief Internal state of the fixed-point filter (qimu_cf_get_internals_q30()): the
 *        quantities of qimu_cf_internals_f32 (same meaning, documented there), each in the
 *        fixed-point format its name ends with.
 */
typedef struct {
    int32_t tilt_innovation_rad_q29;      /**< tilt innovation, Q3.29 rad, [0, pi/2) */
    int32_t heading_innovation_rad_q29;   /**< heading innovation, Q3.29 rad, (-pi, pi]; 0 when
                                               heading_valid is 0 */
    uint32_t accel_reject_s_q24;          /**< acceleration rejection timer, unsigned Q8.24 s */
    uint32_t mag_reject_s_q24;            /**< magnetic rejection timer, unsigned Q8.24 s */
    uint32_t rest_s_q24;                  /**< rest timer, unsigned Q8.24 s (saturates at 256 s) */
    qimu_vec3_i32 rest_gyro_lp_rad_s_q25; /**< rest detector's gyro low-pass, Q7.25 rad/s */
    int32_t tilt_gain_per_s_q16;          /**< tilt correction gain in use, Q16.16 1/s */
    int32_t heading_gain_per_s_q16;       /**< heading correction gain in use, Q16.16 1/s (a gain
                                               below 2^-17 1/s, tau_mag_s above 36 h, reads 0) */
    int32_t mag_ref_h_ut_q16, mag_ref_z_ut_q16; /**< learned field reference, Q16.16 uT */
    /** As in qimu_cf_internals_f32; the sample is saturated per axis at +-4096 uT as the
     *  update does, so it is invalid only when zero or without a horizontal part (or NULL, or
     *  the heading not referenced). */
    uint8_t heading_valid;
} qimu_cf_internals_q30;

/**
 * @brief Read the filter's internal state, as qimu_cf_get_internals_f32(), with integer code
 *        only and no division helper: the gains come from the stored per-step gains and the
 *        stored reciprocal of dt (with mag_rate_hz, a bitwise division by the magnetometer
 *        interval).
 * @param[in]  mag_q16 magnetometer sample, Q16.16 uT, sensor frame, or NULL
 */
void qimu_cf_get_internals_q30(const qimu_cf_q30 *cf, const qimu_vec3_i32 *mag_q16,
                               qimu_cf_internals_q30 *out);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_CF_Q30_H */
