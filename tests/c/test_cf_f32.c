/* SPDX-License-Identifier: MIT */
/*
 * Tests of the float complementary filter that have no fixed-point twin: its object size, NaN
 * and infinite inputs and setters, and the trace tests on the committed simulated traces (suite
 * cf_f32_trace). The behaviour tests it shares with the fixed-point filter (initialization,
 * tracking, rest and bias, disturbances, flags, frames, outputs) are in test_cf_behaviour.c.
 */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "cf_adapter.h"
#include "cf_truth_f64.h"
#include "qimu/cf_f32.h"
#include "quat_ref_f64.h"

#define DEG CFA_DEG
/* Orientation error after the bad samples of bad_inputs_never_reach_the_state [deg]. */
#define BAD_INPUT_TOL_DEG 0.1
/* A bias set by the caller reads back within this [rad/s] (float). */
#define BIAS_SET_TOL_RAD_S 1e-9f

/* The object's budget (bench/budgets.json): 160 bytes, 164 since the bias age of issue 12
 * (docs/filter.md, "Slow turns taken as rest"). */
Test(cf_f32, object_fits_budget)
{
    cr_assert_leq(sizeof(qimu_cf_f32), 164u, "sizeof = %zu", sizeof(qimu_cf_f32));
}

Test(cf_f32, bad_inputs_never_reach_the_state)
{
    const float bad[] = {NAN, INFINITY, -INFINITY, 0.0f};
    cfa_filter fw;
    cfa_make(&fw, CFA_F32, NULL);
    qimu_cf_f32 *cf = &fw.f;
    cft_truth t = cft_at(0.7, -0.2, 0.4);
    for (int i = 0; i < 200; i++) {
        cfa_step(&fw, &t, 1);
    }
    qimu_vec3_f32 g, a, m;
    cft_sense(&t, &g, &a, &m);
    for (int k = 0; k < 4; k++) {
        for (int axis = 0; axis < 3; axis++) {
            qimu_vec3_f32 gb = g, ab = a, mb = m;
            float *pg = axis == 0 ? &gb.x : (axis == 1 ? &gb.y : &gb.z);
            float *pa = axis == 0 ? &ab.x : (axis == 1 ? &ab.y : &ab.z);
            float *pm = axis == 0 ? &mb.x : (axis == 1 ? &mb.y : &mb.z);
            qimu_cf_counters c0 = qimu_cf_skipped_f32(cf);
            if (k < 3) {
                *pg = bad[k];
                qimu_cf_update_f32(cf, &gb, &a, &m);
                cr_assert(qimu_cf_flags_f32(cf) & QIMU_CF_FLAG_BAD_GYRO);
                cr_assert_eq(qimu_cf_skipped_f32(cf).samples, c0.samples + 1);
                *pa = bad[k];
                *pm = bad[k];
            } else {
                ab.x = ab.y = ab.z = 0.0f;
                mb.x = mb.y = mb.z = 0.0f;
            }
            qimu_cf_update_f32(cf, &g, &ab, &mb);
            uint16_t f = qimu_cf_flags_f32(cf);
            cr_assert(f & QIMU_CF_FLAG_BAD_ACCEL);
            cr_assert(f & QIMU_CF_FLAG_BAD_MAG);
            cr_assert_eq(qimu_cf_skipped_f32(cf).accel, c0.accel + 1);
            cr_assert_eq(qimu_cf_skipped_f32(cf).mag, c0.mag + 1);
            qimu_cf_update_dt_f32(cf, &g, &a, &m, bad[k] > 0.0f ? -1.0f : bad[k]);
            cr_assert(qimu_cf_flags_f32(cf) & QIMU_CF_FLAG_DT_INVALID);
            qimu_quat_f32 q = qimu_cf_quat_f32(cf);
            cr_assert(isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z));
            qimu_vec3_f32 b = qimu_cf_bias_f32(cf);
            cr_assert(isfinite(b.x) && isfinite(b.y) && isfinite(b.z));
        }
    }
    cr_assert_lt(cfa_err_deg(&fw, t.q), BAD_INPUT_TOL_DEG, "%g deg", cfa_err_deg(&fw, t.q));
    /* Uninitialized filter fed a zero accel stays uninitialized. */
    qimu_vec3_f32 zero = {0.0f, 0.0f, 0.0f};
    cfa_make(&fw, CFA_F32, NULL);
    qimu_cf_update_f32(cf, &g, &zero, NULL);
    cr_assert(qimu_cf_flags_f32(cf) & QIMU_CF_FLAG_INITIALIZING);
    cr_assert(qimu_cf_flags_f32(cf) & QIMU_CF_FLAG_BAD_ACCEL);
}

/* Non-finite values given to the setters are ignored (the fixed-point setters take integers). */
Test(cf_f32, non_finite_bias_and_heading_are_ignored)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.bias_limit_rad_s = 0.05f;
    cfa_filter fw;
    cfa_make(&fw, CFA_F32, &cfg);
    qimu_cf_f32 *cf = &fw.f;
    qimu_vec3_f32 b = {0.01f, -0.2f, 0.03f}, nan_b = {NAN, 0.0f, 0.0f};
    qimu_cf_set_bias_f32(cf, &b);
    qimu_cf_set_bias_f32(cf, &nan_b);
    cr_assert_float_eq(qimu_cf_bias_f32(cf).x, 0.01f, BIAS_SET_TOL_RAD_S);
    qimu_quat_f32 q = qref_to_f32(qref_from_euler_zyx(0.5, 0.2, -0.1));
    qimu_cf_set_quat_f32(cf, &q);
    qimu_quat_f32 before = qimu_cf_quat_f32(cf);
    qimu_cf_set_heading_f32(cf, NAN);
    qimu_quat_f32 after = qimu_cf_quat_f32(cf);
    cr_assert(memcmp(&before, &after, sizeof before) == 0);
}

/* ---------------------------------------------------------------------------------------------
 * Trace tests: the committed simulated traces (tests/data, docs/simulator.md) through the C
 * trace reader, per-sample dt as qimu-replay runs them, errors against the trace's truth.
 * ------------------------------------------------------------------------------------------- */
#include <stdio.h>
#include <stdlib.h>

#include "trace_csv.h"

/* Rest phases of rotations-rests are 5 s; rest is declared after rest_time_s (1.5 s) plus the
 * decay of the detector low-pass after the turn: measured 2.0 s flagged per 5 s rest. */
#define TRACE_REST_MIN_FLAGGED_S 1.5
/* AT_REST may outlast the true rest by the detector's reaction to a slow start [s]
 * (measured 0.1 s). */
#define TRACE_REST_OVERRUN_S 0.3
/* rotations-rests, 6D: total RMS error over the evaluated rows [deg] (measured 0.63; VQF 0.60). */
#define TRACE_ROTREST_6D_RMS_DEG 0.7
/* magnetic-disturbance: share of the steel region's plateau (70-86 s) flagged MAG_REJECTED
 * (measured 1.0), and the largest 9D heading error from 60 s to the end [deg] (measured 5.7;
 * VQF's RMS alone is 13.6). */
#define TRACE_MAG_REJ_SHARE       0.9
#define TRACE_MAG_HEADING_MAX_DEG 6.5
/* vehicle: inclination error at the end of the 8 s acceleration (t = 11 s, about 0.19 g) [deg]:
 * with the rejection (measured 4.30) and how much larger it is without (measured 10.2 more). */
#define TRACE_VEHICLE_INCL_DEG      5.0
#define TRACE_VEHICLE_INCL_GAIN_DEG 8.0

typedef struct {
    long n;
    double *t, *incl_deg, *head_deg, *total_deg;
    double (*qe)[4]; /* earth-frame error quaternion q_est conj(q_ref), w >= 0 */
    uint16_t *flags;
    unsigned char *rest, *eval;
    qimu_cf_counters skipped; /* at the end */
} cf_trace_run;

/* Changes a trace row before it reaches the filter (the sample in sensor units; *has_mag as
 * the row has it); returns 0 to drop the row (the next kept row gets the whole time step). */
typedef int (*cf_trace_mutator)(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m,
                                int *has_mag);

/* Error quaternion of q_est against q_ref (both sensor -> ENU), canonical sign. */
static void cf_trace_qe(qimu_quat_f32 est, const double *ref, double qe[4])
{
    qref_quat r = {ref[0], ref[1], ref[2], ref[3]};
    qref_quat e = qref_mul(qref_normalize(qref_from_f32(est)), qref_conj(qref_normalize(r)));
    double sg = e.w < 0.0 ? -1.0 : 1.0;
    qe[0] = sg * e.w;
    qe[1] = sg * e.x;
    qe[2] = sg * e.y;
    qe[3] = sg * e.z;
}

/* Total, heading and inclination errors as in docs/evaluation.md; six_d first removes the
 * constant heading offset (circular mean of the signed heading error over the evaluated rows). */
static void cf_trace_angles(cf_trace_run *r, int six_d)
{
    double sn = 0.0, cs = 0.0;
    for (long i = 0; i < r->n; i++) {
        if (r->eval[i]) {
            double psi = 2.0 * atan2(r->qe[i][3], r->qe[i][0]);
            sn += sin(psi);
            cs += cos(psi);
        }
    }
    double off = six_d ? atan2(sn, cs) : 0.0;
    qref_quat qz = {cos(-0.5 * off), 0.0, 0.0, sin(-0.5 * off)};
    for (long i = 0; i < r->n; i++) {
        qref_quat e = {r->qe[i][0], r->qe[i][1], r->qe[i][2], r->qe[i][3]};
        e = qref_mul(qz, e);
        double w = fabs(e.w) > 1.0 ? 1.0 : fabs(e.w);
        double wz = sqrt(e.w * e.w + e.z * e.z);
        r->total_deg[i] = 2.0 * acos(w) / DEG;
        r->head_deg[i] = 2.0 * atan2(fabs(e.z), w) / DEG;
        r->incl_deg[i] = 2.0 * acos(wz > 1.0 ? 1.0 : wz) / DEG;
    }
}

/* Run the filter over tests/data/NAME.csv.gz (6D or 9D); cfg NULL: defaults (gyro range from
 * the header unless cfg sets one); mutate NULL: the rows as they are. */
static cf_trace_run cf_trace_mut(const char *name, int use_mag, const qimu_cf_config_f32 *cfg,
                                 cf_trace_mutator mutate)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "gzip -dc tests/data/%s.csv.gz", name);
    FILE *f = popen(cmd, "r");
    cr_assert_not_null(f);
    qimu_trace_reader rd;
    cr_assert_eq(qimu_trace_open(&rd, f, name), 0, "%s", qimu_trace_error(&rd));
    qimu_cf_config_f32 c;
    if (cfg != NULL) {
        c = *cfg;
    } else {
        qimu_cf_config_default_f32(&c);
    }
    c.sample_rate_hz = (float)atof(qimu_trace_meta(&rd, "rate_hz"));
    const char *range = qimu_trace_meta(&rd, "gyr_range_rad_s");
    if (cfg == NULL || !(cfg->gyro_range_rad_s > 0.0f)) {
        c.gyro_range_rad_s = range != NULL ? (float)atof(range) : 0.0f;
    }
    cr_assert_eq(strcmp(qimu_trace_meta(&rd, "earth_frame"), "ENU"), 0);
    qimu_cf_f32 cf;
    cr_assert_eq(qimu_cf_init_f32(&cf, &c), QIMU_CF_OK);
    cf_trace_run run;
    long cap = 1L << 16;
    memset(&run, 0, sizeof run);
    qimu_trace_row row;
    int rc;
    double t_prev = 0.0;
    while ((rc = qimu_trace_next(&rd, &row)) == 1) {
        if (run.n == 0 || run.n == cap) {
            cap = run.n == 0 ? cap : 2 * cap;
            run.t = realloc(run.t, (size_t)cap * sizeof *run.t);
            run.incl_deg = realloc(run.incl_deg, (size_t)cap * sizeof *run.incl_deg);
            run.head_deg = realloc(run.head_deg, (size_t)cap * sizeof *run.head_deg);
            run.total_deg = realloc(run.total_deg, (size_t)cap * sizeof *run.total_deg);
            run.flags = realloc(run.flags, (size_t)cap * sizeof *run.flags);
            run.qe = realloc(run.qe, (size_t)cap * sizeof *run.qe);
            run.rest = realloc(run.rest, (size_t)cap);
            run.eval = realloc(run.eval, (size_t)cap);
            cr_assert(run.t && run.incl_deg && run.head_deg && run.total_deg && run.flags &&
                      run.qe && run.rest && run.eval);
        }
        qimu_vec3_f32 g = {(float)row.gyr_rad_s[0], (float)row.gyr_rad_s[1],
                           (float)row.gyr_rad_s[2]};
        qimu_vec3_f32 a = {(float)row.acc_m_s2[0], (float)row.acc_m_s2[1], (float)row.acc_m_s2[2]};
        qimu_vec3_f32 m = {(float)row.mag_ut[0], (float)row.mag_ut[1], (float)row.mag_ut[2]};
        int has_mag = row.has_mag;
        if (mutate != NULL && !mutate(row.t_s, &g, &a, &m, &has_mag)) {
            continue;
        }
        const qimu_vec3_f32 *mp = use_mag && has_mag ? &m : NULL;
        if (run.n == 0) {
            qimu_cf_update_f32(&cf, &g, &a, mp);
        } else {
            qimu_cf_update_dt_f32(&cf, &g, &a, mp, (float)(row.t_s - t_prev));
        }
        t_prev = row.t_s;
        long i = run.n++;
        run.t[i] = row.t_s;
        run.flags[i] = qimu_cf_flags_f32(&cf);
        run.rest[i] = (unsigned char)row.rest;
        run.eval[i] = (unsigned char)(row.eval && row.has_quat);
        run.qe[i][0] = run.qe[i][1] = run.qe[i][2] = run.qe[i][3] = NAN;
        if (row.has_quat) {
            cf_trace_qe(qimu_cf_quat_f32(&cf), row.quat, run.qe[i]);
        }
    }
    cr_assert_eq(rc, 0, "%s", qimu_trace_error(&rd));
    cr_assert_eq(pclose(f), 0);
    cf_trace_angles(&run, !use_mag);
    run.skipped = qimu_cf_skipped_f32(&cf);
    return run;
}

static cf_trace_run cf_trace(const char *name, int use_mag, const qimu_cf_config_f32 *cfg)
{
    return cf_trace_mut(name, use_mag, cfg, NULL);
}

static void cf_trace_free(cf_trace_run *r)
{
    free(r->t);
    free(r->incl_deg);
    free(r->head_deg);
    free(r->total_deg);
    free(r->flags);
    free(r->qe);
    free(r->rest);
    free(r->eval);
}

static double cf_trace_rms(const cf_trace_run *r, const double *x)
{
    double s = 0.0;
    long n = 0;
    for (long i = 0; i < r->n; i++) {
        if (r->eval[i]) {
            s += x[i] * x[i];
            n++;
        }
    }
    cr_assert_gt(n, 0);
    return sqrt(s / (double)n);
}

/* Time [s] flagged with `flag` between t0 and t1. */
static double cf_trace_flag_s(const cf_trace_run *r, uint16_t flag, double t0, double t1)
{
    double s = 0.0;
    for (long i = 1; i < r->n; i++) {
        if (r->t[i] >= t0 && r->t[i] < t1 && (r->flags[i] & flag)) {
            s += r->t[i] - r->t[i - 1];
        }
    }
    return s;
}

/* The first sample of r at or after t (the last one if none). */
static long cf_trace_index(const cf_trace_run *r, double t)
{
    long i = 0;
    while (i + 1 < r->n && r->t[i] < t) {
        i++;
    }
    return i;
}

static double cf_trace_at(const cf_trace_run *r, const double *x, double t)
{
    return x[cf_trace_index(r, t)];
}

Test(cf_f32_trace, rest_found_in_every_rest_of_rotations_rests)
{
    cf_trace_run r = cf_trace("rotations-rests", 0, NULL);
    int rests = 0;
    double last_rest_end = -1.0;
    for (long i = 0; i < r.n;) {
        long j = i;
        while (j < r.n && r.rest[j] == r.rest[i]) {
            j++;
        }
        double t0 = r.t[i], t1 = r.t[j - 1];
        if (r.rest[i] && t1 - t0 >= 4.0) {
            double flagged = cf_trace_flag_s(&r, QIMU_CF_FLAG_AT_REST, t0, t1 + 1e-9);
            cr_log_info("rest %.1f-%.1f s: %.2f s flagged", t0, t1, flagged);
            cr_expect_geq(flagged, TRACE_REST_MIN_FLAGGED_S, "rest %.1f-%.1f s: %.2f s flagged", t0,
                          t1, flagged);
            rests++;
        }
        if (r.rest[i]) {
            last_rest_end = t1;
        }
        for (long k = i; k < j; k++) {
            if (!r.rest[k] && (r.flags[k] & QIMU_CF_FLAG_AT_REST)) {
                cr_expect_leq(r.t[k] - last_rest_end, TRACE_REST_OVERRUN_S, "AT_REST at %.2f s",
                              r.t[k]);
            }
        }
        i = j;
    }
    cr_expect_geq(rests, 12);
    cr_expect(r.flags[r.n - 1] & QIMU_CF_FLAG_BIAS_VALID);
    double rms = cf_trace_rms(&r, r.total_deg);
    cr_log_info("rotations-rests 6D: RMS %.3f deg, %d rests", rms, rests);
    cr_expect_leq(rms, TRACE_ROTREST_6D_RMS_DEG, "6D RMS %.3f deg", rms);
    cf_trace_free(&r);
}

Test(cf_f32_trace, mag_rejected_beside_the_steel_structure)
{
    cf_trace_run r = cf_trace("magnetic-disturbance", 1, NULL);
    double share = cf_trace_flag_s(&r, QIMU_CF_FLAG_MAG_REJECTED, 70.0, 86.0) / 16.0;
    cr_expect_geq(share, TRACE_MAG_REJ_SHARE, "rejected %.2f of the plateau", share);
    double worst = 0.0;
    for (long i = 0; i < r.n; i++) {
        if (r.t[i] >= 60.0 && r.eval[i] && r.head_deg[i] > worst) {
            worst = r.head_deg[i];
        }
    }
    cr_log_info("magnetic-disturbance: %.2f of the plateau rejected, heading up to %.2f deg", share,
                worst);
    cr_expect_leq(worst, TRACE_MAG_HEADING_MAX_DEG, "heading error up to %.2f deg", worst);
    /* The disturbance never tilts: no accel rejection, inclination as in 6D. */
    cr_expect_eq(cf_trace_flag_s(&r, QIMU_CF_FLAG_ACCEL_REJECTED, 0.0, 1e9), 0.0);
    cf_trace_free(&r);
}

Test(cf_f32_trace, accel_rejected_while_the_vehicle_accelerates)
{
    cf_trace_run r = cf_trace("vehicle", 0, NULL);
    qimu_cf_config_f32 off;
    qimu_cf_config_default_f32(&off);
    off.accel_reject_rad = 2.0f; /* >= pi/2: rejection disabled */
    cf_trace_run u = cf_trace("vehicle", 0, &off);
    cr_expect_gt(cf_trace_flag_s(&r, QIMU_CF_FLAG_ACCEL_REJECTED, 3.0, 11.0), 1.0);
    cr_expect_eq(cf_trace_flag_s(&u, QIMU_CF_FLAG_ACCEL_REJECTED, 0.0, 1e9), 0.0);
    double with = cf_trace_at(&r, r.incl_deg, 11.0), without = cf_trace_at(&u, u.incl_deg, 11.0);
    cr_log_info("vehicle at 11 s: inclination %.2f deg, %.2f without rejection", with, without);
    cr_expect_leq(with, TRACE_VEHICLE_INCL_DEG, "%.2f deg", with);
    cr_expect_geq(without - with, TRACE_VEHICLE_INCL_GAIN_DEG, "%.2f vs %.2f deg", with, without);
    cf_trace_free(&r);
    cf_trace_free(&u);
}

/* bias-drift-30min (MPU-6050, gyro bias about 5-6 deg/s per axis, drifting): rest is found in
 * every long rest and the bias follows; errors over the 30 minutes [deg] (measured 6D 1.92,
 * 9D 2.62; VQF 104.6 / 115.3, the best peer 102.0 / 2.34). */
#define TRACE_DRIFT_6D_RMS_DEG 2.2
#define TRACE_DRIFT_9D_RMS_DEG 3.0
/* Each 100 s rest (after the first) is flagged AT_REST for at least this share (measured 0.98). */
#define TRACE_DRIFT_REST_SHARE 0.95

Test(cf_f32_trace, rest_and_bias_follow_a_drifting_bias)
{
    cf_trace_run r = cf_trace("bias-drift-30min", 0, NULL);
    int long_rests = 0;
    for (long i = 0; i < r.n;) {
        long j = i;
        while (j < r.n && r.rest[j] == r.rest[i]) {
            j++;
        }
        double t0 = r.t[i], t1 = r.t[j - 1];
        if (r.rest[i] && t1 - t0 >= 90.0 && t0 > 1.0) {
            double share = cf_trace_flag_s(&r, QIMU_CF_FLAG_AT_REST, t0, t1) / (t1 - t0);
            cr_expect_geq(share, TRACE_DRIFT_REST_SHARE, "rest %.0f-%.0f s: %.3f flagged", t0, t1,
                          share);
            long_rests++;
        }
        i = j;
    }
    cr_expect_geq(long_rests, 13);
    /* The first rest already gives a valid bias (within 5 s). */
    cr_expect_gt(cf_trace_flag_s(&r, QIMU_CF_FLAG_BIAS_VALID, 0.0, 5.0), 0.0);
    double rms6 = cf_trace_rms(&r, r.total_deg);
    cf_trace_run m = cf_trace("bias-drift-30min", 1, NULL);
    double rms9 = cf_trace_rms(&m, m.total_deg);
    cr_log_info("bias-drift-30min: 6D %.3f deg, 9D %.3f deg", rms6, rms9);
    cr_expect_leq(rms6, TRACE_DRIFT_6D_RMS_DEG, "6D %.3f deg", rms6);
    cr_expect_leq(rms9, TRACE_DRIFT_9D_RMS_DEG, "9D %.3f deg", rms9);
    cf_trace_free(&r);
    cf_trace_free(&m);
}

/* static-long (6D, 5 minutes still, tilted) with slow turns about the vertical added to the
 * gyro: TRACE_TURN_N turns of TRACE_TURN_DEG_S [deg/s] (alternating in sign, the first starting
 * TRACE_TURN_T0_S s in, after the first rest has made the bias valid), each ramped up and down
 * over TRACE_TURN_RAMP_S [s] (smoothstep) around a hold of TRACE_TURN_HOLD_S [s], with
 * TRACE_TURN_GAP_S [s] of rest between them. Gravity lies on the turn's axis, so the
 * accelerometer reads as before; the estimate must turn with the added rotation. A turn below
 * the rest detector's slow-rotation band (0.61 rest_gyro, 1.22 deg/s by default) would
 * otherwise be declared a rest and learned as bias (the slow-turns family of the bank). Each
 * turn is to be followed to within TRACE_TURN_HEADING_DEG [deg] of its angle (measured 0.09;
 * 25.9 before the rest test bounded the bias drift), and not flagged AT_REST for more than
 * TRACE_TURN_REST_S [s] of its hold (measured 0; 26.7 s before). */
#define TRACE_TURN_N           3
#define TRACE_TURN_DEG_S       1.1
#define TRACE_TURN_T0_S        20.0
#define TRACE_TURN_RAMP_S      2.0
#define TRACE_TURN_HOLD_S      30.0
#define TRACE_TURN_GAP_S       20.0
#define TRACE_TURN_HEADING_DEG 1.0
#define TRACE_TURN_REST_S      1.0
#define TRACE_TURN_PERIOD_S    (2.0 * TRACE_TURN_RAMP_S + TRACE_TURN_HOLD_S + TRACE_TURN_GAP_S)

/* Rate of the added turns at t [rad/s] and their angle so far [rad]. */
static double cf_turn_rate(double t, double *angle)
{
    double rate = 0.0, sum = 0.0, r = TRACE_TURN_DEG_S * DEG;
    for (int k = 0; k < TRACE_TURN_N; k++) {
        double t0 = TRACE_TURN_T0_S + k * TRACE_TURN_PERIOD_S, rk = k % 2 ? -r : r;
        double t1 = t0 + TRACE_TURN_RAMP_S, t2 = t1 + TRACE_TURN_HOLD_S;
        double t3 = t2 + TRACE_TURN_RAMP_S;
        if (t < t0) {
            break;
        }
        /* smoothstep S(u) = 3u^2 - 2u^3 and its integral u^3 - u^4 / 2 over a ramp */
        double u = t < t1 ? (t - t0) / TRACE_TURN_RAMP_S : 1.0;
        double v = t > t2 ? (t < t3 ? (t - t2) / TRACE_TURN_RAMP_S : 1.0) : 0.0;
        double up = u * u * (3.0 - 2.0 * u), down = 1.0 - v * v * (3.0 - 2.0 * v);
        double hold = t < t1 ? 0.0 : (t < t2 ? t - t1 : TRACE_TURN_HOLD_S);
        double ramps = (u * u * u - 0.5 * u * u * u * u) +
                       (v - (v * v * v - 0.5 * v * v * v * v)); /* in ramp lengths */
        rate += t < t2 ? rk * up : rk * down;
        sum += rk * (hold + ramps * TRACE_TURN_RAMP_S);
    }
    *angle = sum;
    return rate;
}

static int cf_mut_turns(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m,
                        int *has_mag)
{
    (void)m, (void)has_mag;
    double angle, w = cf_turn_rate(t, &angle);
    double n = sqrt((double)a->x * a->x + (double)a->y * a->y + (double)a->z * a->z);
    /* a turn about the vertical: the body rate along the measured up direction */
    g->x += (float)(w * a->x / n);
    g->y += (float)(w * a->y / n);
    g->z += (float)(w * a->z / n);
    return 1;
}

/* Signed heading error [rad] of row i: the estimate's turn about the vertical beyond the truth. */
static double cf_trace_yaw_err(const cf_trace_run *r, long i)
{
    return 2.0 * atan2(r->qe[i][3], r->qe[i][0]);
}

Test(cf_f32_trace, slow_turns_are_not_learned_as_bias)
{
    cf_trace_run r = cf_trace_mut("static-long", 0, NULL, cf_mut_turns);
    cr_assert_gt(cf_trace_flag_s(&r, QIMU_CF_FLAG_BIAS_VALID, 0.0, TRACE_TURN_T0_S), 0.0);
    for (int k = 0; k < TRACE_TURN_N; k++) {
        double t0 = TRACE_TURN_T0_S + k * TRACE_TURN_PERIOD_S;
        double t3 = t0 + 2.0 * TRACE_TURN_RAMP_S + TRACE_TURN_HOLD_S, a0, a3;
        cf_turn_rate(t0, &a0);
        cf_turn_rate(t3, &a3);
        long i0 = cf_trace_index(&r, t0), i3 = cf_trace_index(&r, t3);
        double turned = cf_trace_yaw_err(&r, i3) - cf_trace_yaw_err(&r, i0);
        double miss = fabs(turned - (a3 - a0)) / DEG;
        double rest = cf_trace_flag_s(&r, QIMU_CF_FLAG_AT_REST, t0 + TRACE_TURN_RAMP_S,
                                      t3 - TRACE_TURN_RAMP_S);
        cr_log_info("turn %d (%.1f deg): followed to %.2f deg, %.1f s flagged at rest", k,
                    (a3 - a0) / DEG, miss, rest);
        cr_expect_leq(miss, TRACE_TURN_HEADING_DEG, "turn %d: %.2f deg", k, miss);
        cr_expect_leq(rest, TRACE_TURN_REST_S, "turn %d: %.1f s at rest", k, rest);
    }
    cf_trace_free(&r);
}

/* ---- disturbance cases made from traces: a gap, a clipping gyro, bad samples ---- */

/* rotations-rests (9D) with 0.7 s of samples missing during the turn at 43 s (longer than
 * max_gap_s): the gap is flagged, start-up re-entered, and 3 s later the inclination error is
 * back below this [deg] (measured 0.26; 72 deg just after the gap). The heading returns to what
 * the magnetometer gives there (measured 6.5 deg off: the trace's hard-iron residual). */
#define TRACE_GAP_AFTER_DEG 1.0

static int cf_mut_gap(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)g, (void)a, (void)m, (void)has_mag;
    return !(t >= 42.3 && t < 43.0);
}

Test(cf_f32_trace, gap_is_flagged_and_recovered)
{
    cf_trace_run r = cf_trace_mut("rotations-rests", 1, NULL, cf_mut_gap);
    long k = cf_trace_index(&r, 43.0);
    cr_assert(r.flags[k] & QIMU_CF_FLAG_GAP, "flags 0x%x at %.2f s", r.flags[k], r.t[k]);
    cr_expect(r.flags[k] & QIMU_CF_FLAG_INITIALIZING);
    cr_expect_eq(cf_trace_flag_s(&r, QIMU_CF_FLAG_GAP, 0.0, 42.9), 0.0);
    cr_expect_geq(r.skipped.samples, 1);
    double after = cf_trace_at(&r, r.incl_deg, 46.0);
    cr_log_info("gap: inclination error %.2f deg just after, %.3f deg 3 s later", r.incl_deg[k],
                after);
    cr_expect_leq(after, TRACE_GAP_AFTER_DEG, "%.3f deg", after);
    cf_trace_free(&r);
}

/* rotations-rests (9D) with 0.35 s of samples missing during the turn at 43 s (within
 * max_gap_s: one long time step, integrated with the rate at its end held): the start-up phase
 * follows, and 2 s later the inclination error is back below this [deg] (measured 0.82; 9.0
 * just after the step; 4.1 2 s later with the running gains instead). */
#define TRACE_LONG_STEP_AFTER_DEG 1.0

static int cf_mut_long_step(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m,
                            int *has_mag)
{
    (void)g, (void)a, (void)m, (void)has_mag;
    return !(t >= 42.65 && t < 43.0);
}

Test(cf_f32_trace, long_time_step_is_recovered)
{
    cf_trace_run r = cf_trace_mut("rotations-rests", 1, NULL, cf_mut_long_step);
    long k = cf_trace_index(&r, 43.0);
    cr_assert_eq(r.flags[k] & QIMU_CF_FLAG_GAP, 0, "flags 0x%x at %.2f s", r.flags[k], r.t[k]);
    cr_expect(r.flags[k] & QIMU_CF_FLAG_INITIALIZING, "flags 0x%x at %.2f s", r.flags[k], r.t[k]);
    double after = cf_trace_at(&r, r.incl_deg, 45.0);
    cr_log_info("long step: inclination error %.2f deg just after, %.3f deg 2 s later",
                r.incl_deg[k], after);
    cr_expect_leq(after, TRACE_LONG_STEP_AFTER_DEG, "%.3f deg", after);
    cf_trace_free(&r);
}

/* fast-rotations (9D) with the gyro clipping at 8 rad/s (the spins reach 17 rad/s): over-range
 * is flagged on the spins and start-up re-entered; without the over-range check the
 * inclination error stays large (at least TRACE_CLIP_UNCHECKED_MIN_DEG [deg]). */
#define TRACE_CLIP_RAD_S 8.0f
/* From the first clipped sample on the start-up gains re-converge the estimate, and the flag is
 * held until the start-up phase ends (1 s after the last clipped sample here, the accelerometer
 * reading gravity alone): TRACE_CLIP_AFTER_S [s] after the flag clears the inclination is
 * within TRACE_CLIP_AFTER_DEG [deg] (measured up to 2.38; the next spin starts 1.5 s later). */
#define TRACE_CLIP_AFTER_S           0.0
#define TRACE_CLIP_AFTER_DEG         3.0
#define TRACE_CLIP_UNCHECKED_MIN_DEG 20.0

static int cf_mut_clip(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)t, (void)a, (void)m, (void)has_mag;
    g->x = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->x));
    g->y = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->y));
    g->z = fmaxf(-TRACE_CLIP_RAD_S, fminf(TRACE_CLIP_RAD_S, g->z));
    return 1;
}

/* Smallest and largest inclination error [deg] TRACE_CLIP_AFTER_S after the end of each
 * over-range stretch of c (its flag), in the run r. */
static void cf_trace_after_overrange(const cf_trace_run *r, const cf_trace_run *c, int *episodes,
                                     double *least, double *worst)
{
    *episodes = 0;
    *least = HUGE_VAL;
    *worst = 0.0;
    for (long i = 1; i < c->n; i++) {
        if ((c->flags[i - 1] & QIMU_CF_FLAG_GYRO_OVERRANGE) &&
            !(c->flags[i] & QIMU_CF_FLAG_GYRO_OVERRANGE)) {
            double e = cf_trace_at(r, r->incl_deg, c->t[i] + TRACE_CLIP_AFTER_S);
            *worst = e > *worst ? e : *worst;
            *least = e < *least ? e : *least;
            (*episodes)++;
        }
    }
}

Test(cf_f32_trace, clipping_gyro_is_flagged_and_recovered)
{
    qimu_cf_config_f32 c;
    qimu_cf_config_default_f32(&c);
    c.gyro_range_rad_s = TRACE_CLIP_RAD_S;
    cf_trace_run r = cf_trace_mut("fast-rotations", 1, &c, cf_mut_clip);
    qimu_cf_config_f32 u = c;
    u.gyro_range_rad_s = QIMU_CF_GYRO_LIMIT_RAD_S; /* no over-range below the input bound */
    cf_trace_run n = cf_trace_mut("fast-rotations", 1, &u, cf_mut_clip);
    int episodes = 0, same = 0;
    double least, worst, least_unchecked, worst_unchecked;
    cf_trace_after_overrange(&r, &r, &episodes, &least, &worst);
    cf_trace_after_overrange(&n, &r, &same, &least_unchecked, &worst_unchecked);
    cr_log_info("clipping gyro: %d over-range stretches, inclination %.1f s after them up to %.2f "
                "deg, at least %.2f deg without the check",
                episodes, TRACE_CLIP_AFTER_S, worst, least_unchecked);
    cr_expect_geq(episodes, 3);
    cr_expect_eq(cf_trace_flag_s(&n, QIMU_CF_FLAG_GYRO_OVERRANGE, 0.0, 1e9), 0.0);
    cr_expect_leq(worst, TRACE_CLIP_AFTER_DEG, "%.2f deg", worst);
    cr_expect_geq(least_unchecked, TRACE_CLIP_UNCHECKED_MIN_DEG, "%.2f deg", least_unchecked);
    cf_trace_free(&r);
    cf_trace_free(&n);
}

/* magnetic-disturbance, 9D, with bad samples: every 50th row a NaN gyro, every 37th a zero
 * accelerometer, every 23rd an infinite magnetometer sample. Each is counted and flagged, the
 * state stays finite and the estimate stays within this of the clean run [deg RMS] (measured
 * 0.81, nearly all from the rotation of the skipped gyro samples: the zero accelerometer samples
 * alone 0.01, the magnetometer samples alone 0.03). */
#define TRACE_BAD_DIFF_DEG 1.0

static long cf_bad_row;

static int cf_mut_bad(double t, qimu_vec3_f32 *g, qimu_vec3_f32 *a, qimu_vec3_f32 *m, int *has_mag)
{
    (void)t;
    long i = cf_bad_row++;
    if (i % 50 == 49) {
        g->y = NAN;
    }
    if (i % 37 == 36) {
        a->x = a->y = a->z = 0.0f;
    }
    if (i % 23 == 22 && *has_mag) {
        m->z = INFINITY;
    }
    return 1;
}

Test(cf_f32_trace, bad_samples_are_counted_and_never_reach_the_state)
{
    cf_bad_row = 0;
    cf_trace_run b = cf_trace_mut("magnetic-disturbance", 1, NULL, cf_mut_bad);
    cf_trace_run c = cf_trace("magnetic-disturbance", 1, NULL);
    long n_gyro = b.n / 50, n_acc = 0, n_mag_flag = 0;
    for (long i = 0; i < b.n; i++) {
        n_acc += (i % 37 == 36) && !(i % 50 == 49); /* a bad gyro skips the whole sample */
        n_mag_flag += (b.flags[i] & QIMU_CF_FLAG_BAD_MAG) != 0;
        cr_assert(isfinite(b.total_deg[i]), "row %ld", i);
    }
    double s = 0.0;
    long n = 0;
    for (long i = 0; i < b.n; i++) {
        if (b.eval[i]) {
            qref_quat x = {b.qe[i][0], b.qe[i][1], b.qe[i][2], b.qe[i][3]};
            qref_quat y = {c.qe[i][0], c.qe[i][1], c.qe[i][2], c.qe[i][3]};
            double d = qref_angle_between(x, y) / DEG;
            s += d * d;
            n++;
        }
    }
    double diff = sqrt(s / (double)n);
    cr_log_info("bad samples: skipped %u / %u / %u (samples / accel / mag), %.4f deg RMS from "
                "the clean run; error %.3f deg RMS (clean %.3f)",
                b.skipped.samples, b.skipped.accel, b.skipped.mag, diff,
                cf_trace_rms(&b, b.total_deg), cf_trace_rms(&c, c.total_deg));
    cr_expect_eq(b.skipped.samples, (unsigned)n_gyro);
    cr_expect_eq(b.skipped.accel, (unsigned)n_acc);
    cr_expect_gt(b.skipped.mag, 0);
    cr_expect_eq(b.skipped.mag, (unsigned)n_mag_flag);
    cr_expect_eq(c.skipped.samples + c.skipped.accel + c.skipped.mag, 0);
    cr_expect_leq(diff, TRACE_BAD_DIFF_DEG, "%.4f deg", diff);
    cf_trace_free(&b);
    cf_trace_free(&c);
}
