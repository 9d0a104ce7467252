/* SPDX-License-Identifier: MIT */
/*
 * One interface over both complementary filters, so that a behaviour test is written once and
 * run on the float filter (cf_f32.h) and on the fixed-point one (cf_q30.h). Everything goes in
 * and out in SI units as float (inputs) or double (outputs):
 *   - the configuration is the float one; the fixed-point filter gets it through
 *     qimu_cf_config_to_q30();
 *   - gyro, accelerometer and magnetometer samples [rad/s, m/s^2, uT] are passed to the float
 *     filter as they are and converted for the fixed-point one to Q7.25, Q16.16 and Q16.16,
 *     rounded and saturated (quat_q30_float.h; a NaN becomes 0 there, so the bad-input tests of
 *     NaN and Inf stay float tests);
 *   - the time step [s] goes to Q0.32, rounded and clamped to [0, 1 - 2^-32];
 *   - quaternions, bias [rad/s], gravity and accelerations [m/s^2] and angles [rad] come back as
 *     double, converted exactly from the fixed-point formats.
 */
#ifndef QIMU_TESTS_CF_ADAPTER_H
#define QIMU_TESTS_CF_ADAPTER_H

#include <stdint.h>

#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "quat_ref_f64.h"

#define CFA_DEG (M_PI / 180.0)

typedef enum { CFA_F32, CFA_Q30 } cfa_kind;

/* Pick the value of one arithmetic, e.g. a tolerance: CFA_PICK(k, X_F32_DEG, X_Q30_DEG). */
#define CFA_PICK(k, f32, q30) ((k) == CFA_F32 ? (f32) : (q30))

/* One test body run on both arithmetics: registers suite_f32/name and suite_q30/name, each
 * calling the body that follows with its kind k. (Criterion must be included first.) */
#define CFA_TEST_BOTH(suite_f32, suite_q30, name)                                                  \
    static void name##_on(cfa_kind k);                                                             \
    Test(suite_f32, name)                                                                          \
    {                                                                                              \
        name##_on(CFA_F32);                                                                        \
    }                                                                                              \
    Test(suite_q30, name)                                                                          \
    {                                                                                              \
        name##_on(CFA_Q30);                                                                        \
    }                                                                                              \
    static void name##_on(cfa_kind k)

/* One filter of either arithmetic; only the member of `kind` is used. */
typedef struct {
    cfa_kind kind;
    qimu_cf_f32 f;
    qimu_cf_q30 q;
    qimu_cf_config_q30 qcfg; /* the converted configuration of a fixed-point filter */
} cfa_filter;

/* "f32" or "q30", for messages. */
const char *cfa_name(cfa_kind kind);

/* qimu_cf_init_f32(), or qimu_cf_config_to_q30() into cf->qcfg then qimu_cf_init_q30(): the
 * first status that is not QIMU_CF_OK, or QIMU_CF_OK. kind is set on success only, so a config
 * that init (f32) or the conversion (q30) refuses leaves *cf as it was. */
int cfa_init(cfa_filter *cf, cfa_kind kind, const qimu_cf_config_f32 *cfg);

/* Init with the defaults (cfg NULL) or cfg, at the test motion's rate CFT_RATE_HZ (written into
 * *cfg when given); asserts that init accepts it. */
void cfa_make(cfa_filter *cf, cfa_kind kind, qimu_cf_config_f32 *cfg);

void cfa_update(cfa_filter *cf, const qimu_vec3_f32 *gyro_rad_s, const qimu_vec3_f32 *accel_m_s2,
                const qimu_vec3_f32 *mag_ut);
void cfa_update_dt(cfa_filter *cf, const qimu_vec3_f32 *gyro_rad_s, const qimu_vec3_f32 *accel_m_s2,
                   const qimu_vec3_f32 *mag_ut, float dt_s);
void cfa_reset(cfa_filter *cf);

uint16_t cfa_flags(const cfa_filter *cf);
qimu_cf_counters cfa_skipped(const cfa_filter *cf);

/* Orientation of the body in the configured earth frame, as the getter reports it. */
qref_quat cfa_quat(const cfa_filter *cf);
/* The state quaternion q_es itself (not normalized), to check its norm. */
qref_quat cfa_state_quat(const cfa_filter *cf);
void cfa_set_quat(cfa_filter *cf, qref_quat q_eb);

/* Gyro bias estimate [rad/s], sensor frame. */
qref_vec cfa_bias(const cfa_filter *cf);
void cfa_set_bias(cfa_filter *cf, qref_vec bias_rad_s);

/* Gravity reaction, linear acceleration (sensor frame) and earth-frame acceleration [m/s^2]. */
qref_vec cfa_gravity(const cfa_filter *cf);
qref_vec cfa_linear_accel(const cfa_filter *cf, const qimu_vec3_f32 *accel_m_s2);
qref_vec cfa_earth_accel(const cfa_filter *cf, const qimu_vec3_f32 *accel_m_s2);

/* Compass heading [rad] in [0, 2 pi), and setting it; Euler ZYX angles [rad]; matrix. */
double cfa_heading(const cfa_filter *cf);
void cfa_set_heading(cfa_filter *cf, double heading_rad);
void cfa_euler(const cfa_filter *cf, double *yaw, double *pitch, double *roll);
void cfa_matrix(const cfa_filter *cf, double m[3][3]);

/* ---- on the known motion of cf_truth_f64.h ---- */

/* Feed the sensors of the truth now (magnetometer or NULL), then advance the truth. */
void cfa_step(cfa_filter *cf, cft_truth *t, int use_mag);
/* Orientation error against the truth (sensor -> ENU, or what the test names) [deg]. */
double cfa_err_deg(const cfa_filter *cf, qref_quat truth);
/* Inclination error: angle between the estimated and the true up in sensor axes [deg]. */
double cfa_incl_deg(const cfa_filter *cf, qref_quat truth);
/* | |q_es| - 1 | of the state [1]. */
double cfa_norm_err(const cfa_filter *cf);
/* Norm of the bias estimate's error against bias [rad/s]. */
double cfa_bias_err(const cfa_filter *cf, qref_vec bias);

#endif /* QIMU_TESTS_CF_ADAPTER_H */
