/* SPDX-License-Identifier: MIT */
/* One interface over the float and the fixed-point complementary filter (cf_adapter.h). */
#include "cf_adapter.h"

#include <criterion/criterion.h>
#include <math.h>

#include "q30_test_util.h"
#include "qimu/quat_q30_float.h"

#define Q28_SCALE 268435456.0 /* 2^28: heading, Q4.28 rad */
#define Q16_SCALE 65536.0     /* 2^16: Q16.16 m/s^2 */

static qref_vec cfa_vec_f32(qimu_vec3_f32 v)
{
    qref_vec r = {v.x, v.y, v.z};
    return r;
}

static qref_vec cfa_vec_q(qimu_vec3_i32 v, double scale)
{
    qref_vec r = {v.x / scale, v.y / scale, v.z / scale};
    return r;
}

static qref_quat cfa_quat_q30(qimu_quat_q30 q)
{
    qref_quat r = {q.w / Q30_SCALE, q.x / Q30_SCALE, q.y / Q30_SCALE, q.z / Q30_SCALE};
    return r;
}

/* Input vector for the fixed-point filter with frac fraction bits, or NULL for NULL. */
static const qimu_vec3_i32 *cfa_in(const qimu_vec3_f32 *v, unsigned frac, qimu_vec3_i32 *out)
{
    if (v == NULL) {
        return NULL;
    }
    *out = qimu_vec3_i32_from_f32(*v, frac);
    return out;
}

const char *cfa_name(cfa_kind kind)
{
    return kind == CFA_F32 ? "f32" : "q30";
}

int cfa_init(cfa_filter *cf, cfa_kind kind, const qimu_cf_config_f32 *cfg)
{
    int rc;
    if (kind == CFA_F32) {
        rc = qimu_cf_init_f32(&cf->f, cfg);
    } else {
        rc = qimu_cf_config_to_q30(cfg, &cf->qcfg);
        if (rc == QIMU_CF_OK) {
            rc = qimu_cf_init_q30(&cf->q, &cf->qcfg);
        }
    }
    if (rc == QIMU_CF_OK) {
        cf->kind = kind;
    }
    return rc;
}

void cfa_make(cfa_filter *cf, cfa_kind kind, qimu_cf_config_f32 *cfg)
{
    qimu_cf_config_f32 local;
    if (cfg == NULL) {
        cfg = &local;
        qimu_cf_config_default_f32(cfg);
    }
    cfg->sample_rate_hz = (float)CFT_RATE_HZ;
    cr_assert_eq(cfa_init(cf, kind, cfg), QIMU_CF_OK, "%s init", cfa_name(kind));
}

void cfa_update(cfa_filter *cf, const qimu_vec3_f32 *gyro_rad_s, const qimu_vec3_f32 *accel_m_s2,
                const qimu_vec3_f32 *mag_ut)
{
    if (cf->kind == CFA_F32) {
        qimu_cf_update_f32(&cf->f, gyro_rad_s, accel_m_s2, mag_ut);
    } else {
        qimu_vec3_i32 g, a, m;
        qimu_cf_update_q30(&cf->q, cfa_in(gyro_rad_s, QIMU_RATE_FRAC, &g),
                           cfa_in(accel_m_s2, QIMU_ACCEL_FRAC, &a),
                           cfa_in(mag_ut, QIMU_MAG_FRAC_Q30, &m));
    }
}

void cfa_update_dt(cfa_filter *cf, const qimu_vec3_f32 *gyro_rad_s, const qimu_vec3_f32 *accel_m_s2,
                   const qimu_vec3_f32 *mag_ut, float dt_s)
{
    if (cf->kind == CFA_F32) {
        qimu_cf_update_dt_f32(&cf->f, gyro_rad_s, accel_m_s2, mag_ut, dt_s);
    } else {
        qimu_vec3_i32 g, a, m;
        qimu_cf_update_dt_q30(&cf->q, cfa_in(gyro_rad_s, QIMU_RATE_FRAC, &g),
                              cfa_in(accel_m_s2, QIMU_ACCEL_FRAC, &a),
                              cfa_in(mag_ut, QIMU_MAG_FRAC_Q30, &m), qimu_fix_dt_from_f32(dt_s));
    }
}

void cfa_reset(cfa_filter *cf)
{
    if (cf->kind == CFA_F32) {
        qimu_cf_reset_f32(&cf->f);
    } else {
        qimu_cf_reset_q30(&cf->q);
    }
}

uint16_t cfa_flags(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? qimu_cf_flags_f32(&cf->f) : qimu_cf_flags_q30(&cf->q);
}

qimu_cf_counters cfa_skipped(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? qimu_cf_skipped_f32(&cf->f) : qimu_cf_skipped_q30(&cf->q);
}

qref_quat cfa_quat(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? qref_from_f32(qimu_cf_quat_f32(&cf->f))
                               : cfa_quat_q30(qimu_cf_quat_q30(&cf->q));
}

qref_quat cfa_state_quat(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? qref_from_f32(cf->f.q) : cfa_quat_q30(cf->q.q);
}

void cfa_set_quat(cfa_filter *cf, qref_quat q_eb)
{
    if (cf->kind == CFA_F32) {
        qimu_quat_f32 q = qref_to_f32(q_eb);
        qimu_cf_set_quat_f32(&cf->f, &q);
    } else {
        q30t_qd d = {q_eb.w, q_eb.x, q_eb.y, q_eb.z};
        qimu_quat_q30 q = q30t_from_d(d);
        qimu_cf_set_quat_q30(&cf->q, &q);
    }
}

qref_vec cfa_bias(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? cfa_vec_f32(qimu_cf_bias_f32(&cf->f))
                               : cfa_vec_q(qimu_cf_bias_q30(&cf->q), Q25_SCALE);
}

void cfa_set_bias(cfa_filter *cf, qref_vec bias_rad_s)
{
    qimu_vec3_f32 b = {(float)bias_rad_s.x, (float)bias_rad_s.y, (float)bias_rad_s.z};
    if (cf->kind == CFA_F32) {
        qimu_cf_set_bias_f32(&cf->f, &b);
    } else {
        qimu_vec3_i32 bq = qimu_vec3_i32_from_f32(b, QIMU_RATE_FRAC);
        qimu_cf_set_bias_q30(&cf->q, &bq);
    }
}

qref_vec cfa_gravity(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? cfa_vec_f32(qimu_cf_gravity_f32(&cf->f))
                               : cfa_vec_q(qimu_cf_gravity_q30(&cf->q), Q16_SCALE);
}

qref_vec cfa_linear_accel(const cfa_filter *cf, const qimu_vec3_f32 *accel_m_s2)
{
    if (cf->kind == CFA_F32) {
        return cfa_vec_f32(qimu_cf_linear_accel_f32(&cf->f, accel_m_s2));
    }
    qimu_vec3_i32 a = qimu_vec3_i32_from_f32(*accel_m_s2, QIMU_ACCEL_FRAC);
    return cfa_vec_q(qimu_cf_linear_accel_q30(&cf->q, &a), Q16_SCALE);
}

qref_vec cfa_earth_accel(const cfa_filter *cf, const qimu_vec3_f32 *accel_m_s2)
{
    if (cf->kind == CFA_F32) {
        return cfa_vec_f32(qimu_cf_earth_accel_f32(&cf->f, accel_m_s2));
    }
    qimu_vec3_i32 a = qimu_vec3_i32_from_f32(*accel_m_s2, QIMU_ACCEL_FRAC);
    return cfa_vec_q(qimu_cf_earth_accel_q30(&cf->q, &a), Q16_SCALE);
}

double cfa_heading(const cfa_filter *cf)
{
    return cf->kind == CFA_F32 ? (double)qimu_cf_heading_f32(&cf->f)
                               : qimu_cf_heading_q30(&cf->q) / Q28_SCALE;
}

void cfa_set_heading(cfa_filter *cf, double heading_rad)
{
    if (cf->kind == CFA_F32) {
        qimu_cf_set_heading_f32(&cf->f, (float)heading_rad);
    } else {
        qimu_cf_set_heading_q30(&cf->q, q30t_round_sat(heading_rad * Q28_SCALE));
    }
}

void cfa_euler(const cfa_filter *cf, double *yaw, double *pitch, double *roll)
{
    if (cf->kind == CFA_F32) {
        float y, p, r;
        qimu_cf_euler_f32(&cf->f, &y, &p, &r);
        *yaw = y;
        *pitch = p;
        *roll = r;
    } else {
        int32_t y, p, r;
        qimu_cf_euler_q30(&cf->q, &y, &p, &r);
        *yaw = y / Q29_SCALE;
        *pitch = p / Q29_SCALE;
        *roll = r / Q29_SCALE;
    }
}

void cfa_matrix(const cfa_filter *cf, double m[3][3])
{
    float mf[3][3];
    int32_t mq[3][3];
    if (cf->kind == CFA_F32) {
        qimu_cf_matrix_f32(&cf->f, mf);
    } else {
        qimu_cf_matrix_q30(&cf->q, mq);
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            m[i][j] = cf->kind == CFA_F32 ? (double)mf[i][j] : mq[i][j] / Q30_SCALE;
        }
    }
}

void cfa_step(cfa_filter *cf, cft_truth *t, int use_mag)
{
    qimu_vec3_f32 g, a, m;
    cft_sense(t, &g, &a, &m);
    cfa_update(cf, &g, &a, use_mag ? &m : NULL);
    cft_advance(t);
}

double cfa_err_deg(const cfa_filter *cf, qref_quat truth)
{
    return qref_angle_between(cfa_quat(cf), truth) / CFA_DEG;
}

double cfa_incl_deg(const cfa_filter *cf, qref_quat truth)
{
    qref_vec up = {0.0, 0.0, 1.0};
    return qref_vec_angle(cfa_gravity(cf), qref_rotate(qref_conj(truth), up)) / CFA_DEG;
}

double cfa_norm_err(const cfa_filter *cf)
{
    return fabs(qref_norm(cfa_state_quat(cf)) - 1.0);
}

double cfa_bias_err(const cfa_filter *cf, qref_vec bias)
{
    qref_vec b = cfa_bias(cf);
    qref_vec d = {b.x - bias.x, b.y - bias.y, b.z - bias.z};
    return qref_vnorm(d);
}
