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
