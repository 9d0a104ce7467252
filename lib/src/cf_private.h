/* SPDX-License-Identifier: MIT */
/**
 * @file cf_private.h
 * @brief Private to lib/src: what the float (cf_f32.c) and fixed-point (cf_q30.c,
 *        cf_q30_config.c) filters share beyond the public cf_config.h: the layout of the
 *        private bits of the flag word, the constants of the algorithm both arithmetics
 *        implement, and the gains per sample that the configuration check limits.
 *
 * The float constants are used by the float code only; the fixed-point object never
 * references them (it keeps its own formats of the same values, derived in cf_q30_config.c).
 */
#ifndef QIMU_CF_PRIVATE_H
#define QIMU_CF_PRIVATE_H

#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"

/* The flag word (uint16_t bits of both filter objects): the public flags, the earth frame,
 * and whether the tilt and the heading have been initialized. */
#define FLAGS_PUBLIC  0x0FFFu
#define FRAME_SHIFT   12u
#define FRAME_MASK    0x3000u
#define STATE_INIT    0x4000u
#define STATE_HEADING 0x8000u

/* Start-up gains have time constant startup_s / STARTUP_TAUS: converged within startup_s. */
#define STARTUP_TAUS 5.0f
/* The rest detector's gyro low-pass is this many times faster than the bias mean at rest
 * (time constant rest_tau_s / 4: VQF's 0.5 s for the default 2 s). */
#define REST_LP_RATIO 4.0f
/* Over-range when an axis reaches this fraction of the full scale. */
#define OVERRANGE_FRACTION 0.98f
/* After an over-range the start-up phase re-converges the orientation with each sample's gains
 * and start-up time weighted by how far the accelerometer reads gravity alone, not a swing's
 * centripetal force (gravity_weight()): 1 while |a|^2 is within GRAVITY_TOL1 of g^2 (|a| within
 * about 2.5 %), falling linearly to 0 at GRAVITY_TOL2 (about 7.5 %). cf_q30.c holds the same
 * bounds as Q16 constants of g^2 derived from these. */
#define GRAVITY_TOL1 0.05f
#define GRAVITY_TOL2 0.15f
/* A time step longer than LONG_STEP_S and LONG_STEP_PERIODS configured periods (within
 * max_gap_s: integrated, not a gap) is followed by the start-up phase: the rotation over it is
 * the zeroth-order hold of one gyro sample, off by about alpha dt^2 / 2 for an angular
 * acceleration alpha (3 deg for 0.1 s of 10 rad/s^2), which the running gains would leave to
 * the acceleration rejection for accel_recovery_s. cf_q30.c uses it in Q0.32 s. */
#define LONG_STEP_S       0.05f
#define LONG_STEP_Q32     214748365u
#define LONG_STEP_PERIODS 4u
/* How fast a gyro bias may drift [rad/s per s] (0.02 deg/s per s): four times the fastest
 * warm-up drift of the bank's parts (LSM6DSOX 0.01 deg/s/K, 30 K with a 60 s time constant), a
 * quarter of the MPU-6050's bound (0.16 deg/s/K). Once the bias is valid, a rest whose gyro
 * low-pass lies further from it than sqrt((rest_gyro / 16)^2 + (this rate times the time since
 * the rest-phase mean last ran)^2) is a slow turn, not a rest (docs/filter.md, "Slow turns
 * taken as rest"). cf_q30.c holds it as BIAS_DRIFT_Q33 (Q7.25 rad/s per Q8.24 s, times 2^32). */
#define BIAS_DRIFT_RAD_S2 3.4906585e-4f
/* The age a bias set by the caller starts with: the next rest may correct it by any amount
 * (BIAS_DRIFT_RAD_S2 times it is 5.1 deg/s, beyond the rest detector's band), and the
 * fixed-point timers' saturation (Q8.24 s). */
#define BIAS_AGE_SET_S 256.0f
/* Largest gain per sample of the tilt, heading and start-up corrections. */
#define GAIN_MAX 0.5f

/* Rare-case helpers stay out of line, so the update's common path keeps its registers; the
 * named steps of an update are inlined into it; LIKELY marks the common case of a test, so that the
 * common path stays the straight one however the steps are written. */
#if defined(__GNUC__)
#define COLD      __attribute__((noinline, cold))
#define NOINLINE  __attribute__((noinline))
#define INLINE    __attribute__((always_inline)) inline
#define LIKELY(c) __builtin_expect(!!(c), 1)
#else
#define COLD
#define NOINLINE
#define INLINE    inline
#define LIKELY(c) (c)
#endif

/*
 * qimu_cf_config_check() with its results (float, cf_config.c): the gains per sample at the
 * configured rate and the magnetometer interval (1 / mag_rate_hz when slower than the gyro,
 * else 0). QIMU_CF_BAD_CONFIG when a field is out of its range or a gain exceeds its limit
 * (GAIN_MAX; the rest low-pass 1: then the fixed-rate update needs no limits, docs/filter.md,
 * "Cost"); *k and *mag_dt_s are written only on QIMU_CF_OK.
 */
int qimu_cf_gains_at_rate_f32(const qimu_cf_config_f32 *cfg, qimu_cf_gains_f32 *k, float *mag_dt_s);

/* Whether the fixed-point filter accepts a converted configuration (cf_q30.c, integer code):
 * what qimu_cf_init_q30() checks, for qimu_cf_config_to_q30() to refuse a configuration whose
 * conversion rounds a limit or a gain to zero. */
int qimu_cf_config_ok_q30(const qimu_cf_config_q30 *cfg);

#endif /* QIMU_CF_PRIVATE_H */
