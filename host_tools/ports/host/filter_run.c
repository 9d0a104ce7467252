/* SPDX-License-Identifier: MIT */
#include "filter_run.h"

#include <math.h>
#include <stddef.h>

#include "qimu/fix.h"
#include "qimu/quat_q30_float.h"

int qimu_filter_run_init(qimu_filter_run *f, const qimu_cf_config_f32 *cfg, int use_q30)
{
    f->use_q30 = use_q30;
    if (qimu_cf_init_f32(&f->cf, cfg) != QIMU_CF_OK) {
        return -1;
    }
    qimu_cf_config_q30 cfg_q30;
    if (use_q30 && (qimu_cf_config_to_q30(cfg, &cfg_q30) != QIMU_CF_OK ||
                    qimu_cf_init_q30(&f->cfq, &cfg_q30) != QIMU_CF_OK)) {
        return -1;
    }
    return 0;
}

int qimu_filter_run_check(const qimu_cf_config_f32 *cfg, int use_q30)
{
    static qimu_filter_run scratch;
    return qimu_filter_run_init(&scratch, cfg, use_q30);
}

static int finite3(const qimu_vec3_f32 *v)
{
    return isfinite(v->x) && isfinite(v->y) && isfinite(v->z);
}

static qimu_vec3_i32 to_q(const qimu_vec3_f32 *v, unsigned frac)
{
    qimu_vec3_i32 z = {0, 0, 0};
    return finite3(v) ? qimu_vec3_i32_from_f32(*v, frac) : z;
}

void qimu_filter_run_update(qimu_filter_run *f, const qimu_vec3_f32 *gyro_rad_s,
                            const qimu_vec3_f32 *accel_m_s2, const qimu_vec3_f32 *mag_ut,
                            int fixed_rate, float dt_s, qimu_filter_out *out)
{
    if (f->use_q30) {
        qimu_vec3_i32 gq = to_q(gyro_rad_s, QIMU_RATE_FRAC);
        qimu_vec3_i32 aq = to_q(accel_m_s2, QIMU_ACCEL_FRAC);
        qimu_vec3_i32 mq = mag_ut != NULL ? to_q(mag_ut, QIMU_MAG_FRAC_Q30) : gq;
        const qimu_vec3_i32 *mqp = mag_ut != NULL ? &mq : NULL;
        if (fixed_rate) {
            qimu_cf_update_q30(&f->cfq, &gq, &aq, mqp);
        } else {
            qimu_cf_update_dt_q30(&f->cfq, &gq, &aq, mqp, qimu_fix_dt_from_f32(dt_s));
        }
        out->q = qimu_quat_q30_to_f32(qimu_cf_quat_q30(&f->cfq));
        out->bias_rad_s = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&f->cfq), QIMU_RATE_FRAC);
        out->flags = qimu_cf_flags_q30(&f->cfq);
        out->skipped = qimu_cf_skipped_q30(&f->cfq);
    } else {
        if (fixed_rate) {
            qimu_cf_update_f32(&f->cf, gyro_rad_s, accel_m_s2, mag_ut);
        } else {
            qimu_cf_update_dt_f32(&f->cf, gyro_rad_s, accel_m_s2, mag_ut, dt_s);
        }
        out->q = qimu_cf_quat_f32(&f->cf);
        out->bias_rad_s = qimu_cf_bias_f32(&f->cf);
        out->flags = qimu_cf_flags_f32(&f->cf);
        out->skipped = qimu_cf_skipped_f32(&f->cf);
    }
}

static double round_sat(double v, double lo, double hi)
{
    v = floor(v + 0.5);
    return v < lo ? lo : (v > hi ? hi : v);
}

static int16_t cdeg(double rad)
{
    return (int16_t)round_sat(rad * (18000.0 / 3.14159265358979323846), -32768.0, 32767.0);
}

static uint32_t micro_u(double v)
{
    return (uint32_t)round_sat(v * 1e6, 0.0, 4294967295.0);
}

static uint32_t milli_u(double v)
{
    return (uint32_t)round_sat(v * 1e3, 0.0, 4294967295.0);
}

static int32_t scaled_i(double v, double scale)
{
    return (int32_t)round_sat(v * scale, -2147483648.0, 2147483647.0);
}

void qimu_filter_run_internals(const qimu_filter_run *f, const qimu_vec3_f32 *mag_ut,
                               qimu_wire_internals *out)
{
    double tilt, head, t_acc, t_mag, t_rest, lp[3], k_tilt, k_head, ref_h, ref_z;
    int valid;
    if (f->use_q30) {
        qimu_cf_internals_q30 in;
        qimu_vec3_i32 mq = {0, 0, 0};
        if (mag_ut != NULL) {
            mq = to_q(mag_ut, QIMU_MAG_FRAC_Q30);
        }
        qimu_cf_get_internals_q30(&f->cfq, mag_ut != NULL ? &mq : NULL, &in);
        tilt = ldexp(in.tilt_innovation_rad_q29, -QIMU_ANGLE_FRAC);
        head = ldexp(in.heading_innovation_rad_q29, -QIMU_ANGLE_FRAC);
        t_acc = ldexp(in.accel_reject_s_q24, -24);
        t_mag = ldexp(in.mag_reject_s_q24, -24);
        t_rest = ldexp(in.rest_s_q24, -24);
        lp[0] = ldexp(in.rest_gyro_lp_rad_s_q25.x, -QIMU_RATE_FRAC);
        lp[1] = ldexp(in.rest_gyro_lp_rad_s_q25.y, -QIMU_RATE_FRAC);
        lp[2] = ldexp(in.rest_gyro_lp_rad_s_q25.z, -QIMU_RATE_FRAC);
        k_tilt = ldexp(in.tilt_gain_per_s_q16, -16);
        k_head = ldexp(in.heading_gain_per_s_q16, -16);
        ref_h = ldexp(in.mag_ref_h_ut_q16, -QIMU_MAG_FRAC_Q30);
        ref_z = ldexp(in.mag_ref_z_ut_q16, -QIMU_MAG_FRAC_Q30);
        valid = in.heading_valid;
    } else {
        qimu_cf_internals_f32 in;
        qimu_cf_get_internals_f32(&f->cf, mag_ut, &in);
        tilt = (double)in.tilt_innovation_rad;
        head = (double)in.heading_innovation_rad;
        t_acc = (double)in.accel_reject_s;
        t_mag = (double)in.mag_reject_s;
        t_rest = (double)in.rest_s;
        lp[0] = (double)in.rest_gyro_lp_rad_s.x;
        lp[1] = (double)in.rest_gyro_lp_rad_s.y;
        lp[2] = (double)in.rest_gyro_lp_rad_s.z;
        k_tilt = (double)in.tilt_gain_per_s;
        k_head = (double)in.heading_gain_per_s;
        ref_h = (double)in.mag_ref_h_ut;
        ref_z = (double)in.mag_ref_z_ut;
        valid = in.heading_valid;
    }
    out->tilt_innovation_cdeg = cdeg(tilt);
    out->heading_innovation_cdeg = cdeg(head);
    out->accel_reject_ms = milli_u(t_acc);
    out->mag_reject_ms = milli_u(t_mag);
    out->rest_ms = milli_u(t_rest);
    for (int i = 0; i < 3; i++) {
        out->rest_gyro_lp_urad_s[i] = scaled_i(lp[i], 1e6);
    }
    out->tilt_gain_u_per_s = micro_u(k_tilt);
    out->heading_gain_u_per_s = micro_u(k_head);
    out->mag_ref_h_nt = scaled_i(ref_h, 1e3);
    out->mag_ref_z_nt = scaled_i(ref_z, 1e3);
    out->flags = valid ? QIMU_WIRE_IFLAG_HEADING_VALID : 0u;
}
