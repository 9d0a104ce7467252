/* SPDX-License-Identifier: MIT */
/* The orientation flags of the stream (ports/host/stream_frames.h): the filter's flags mapped to
 * the wire's, and MAG_USED from the magnetometer samples given and the filter's verdict. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filter_run.h"
#include "qimu/cf_f32.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30_float.h"
#include "qimu/wire.h"
#include "stream_frames.h"

static qimu_stream stream_frames_new(void)
{
    qimu_stream st;
    memset(&st, 0, sizeof st);
    return st;
}

Test(stream_frames, mag_used_needs_an_applied_magnetometer_sample)
{
    qimu_stream st = stream_frames_new();
    /* 6D or no sample yet: clear, whatever the other flags say. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 0), 0u);
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_INITIALIZING, 0),
                 QIMU_WIRE_OFLAG_INITIALISING);
    /* A sample applied, during start-up and after it. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_INITIALIZING, 1),
                 QIMU_WIRE_OFLAG_INITIALISING | QIMU_WIRE_OFLAG_MAG_USED);
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_AT_REST, 1),
                 QIMU_WIRE_OFLAG_REST | QIMU_WIRE_OFLAG_MAG_USED);
}

Test(stream_frames, mag_used_holds_between_samples_until_one_is_rejected)
{
    qimu_stream st = stream_frames_new();
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 1), QIMU_WIRE_OFLAG_MAG_USED);
    /* Updates without a sample (a slower magnetometer) keep the verdict. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 0), QIMU_WIRE_OFLAG_MAG_USED);
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 0), QIMU_WIRE_OFLAG_MAG_USED);
    /* Rejected as disturbed: MAG_REJECTED instead, carried with the filter's flag. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_MAG_REJECTED, 1),
                 QIMU_WIRE_OFLAG_MAG_REJECTED);
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_MAG_REJECTED, 0),
                 QIMU_WIRE_OFLAG_MAG_REJECTED);
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 1), QIMU_WIRE_OFLAG_MAG_USED);
    /* An invalid sample (zero, NaN) was not applied either. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_BAD_MAG, 1),
                 QIMU_WIRE_OFLAG_INPUT_INVALID);
    cr_assert_eq(qimu_stream_orientation_flags(&st, 0u, 0), 0u);
    /* Re-learned after a long rejection: applied again. */
    cr_assert_eq(qimu_stream_orientation_flags(&st, QIMU_CF_FLAG_MAG_RELEARNED, 1),
                 QIMU_WIRE_OFLAG_MAG_USED);
}

Test(stream_frames, the_other_flags_map_one_to_one)
{
    cr_assert_eq(qimu_stream_wire_flags(QIMU_CF_FLAG_ACCEL_REJECTED),
                 QIMU_WIRE_OFLAG_ACCEL_REJECTED);
    cr_assert_eq(qimu_stream_wire_flags(QIMU_CF_FLAG_GYRO_OVERRANGE),
                 QIMU_WIRE_OFLAG_GYRO_SATURATED);
    cr_assert_eq(qimu_stream_wire_flags(QIMU_CF_FLAG_BAD_GYRO | QIMU_CF_FLAG_BAD_ACCEL),
                 QIMU_WIRE_OFLAG_INPUT_INVALID);
    cr_assert_eq(qimu_stream_wire_flags(QIMU_CF_FLAG_MAG_REJECTED | QIMU_CF_FLAG_BIAS_VALID),
                 QIMU_WIRE_OFLAG_MAG_REJECTED, "no MAG_USED from the flags alone");
}

/* Internals frames with every N-th orientation frame, N = ceil(rate / 25 Hz). */
static int stream_frames_due_of(double rate_hz, int frames, int *first_gap)
{
    qimu_stream st = stream_frames_new();
    int due = 0, last = -1;
    *first_gap = -1;
    qimu_stream_set_internals_rate(&st, rate_hz);
    for (int i = 0; i < frames; i++) {
        if (qimu_stream_internals_due(&st)) {
            if (due == 0) {
                cr_assert_eq(i, 0, "the first orientation frame has one");
            } else if (*first_gap < 0) {
                *first_gap = i - last;
            } else {
                cr_assert_eq(i - last, *first_gap, "at %g Hz, frame %d", rate_hz, i);
            }
            last = i;
            due++;
        }
    }
    return due;
}

Test(stream_frames, internals_at_most_25_hz)
{
    int gap;
    cr_assert_eq(stream_frames_due_of(100.0, 400, &gap), 100);
    cr_assert_eq(gap, 4);
    cr_assert_eq(stream_frames_due_of(1000.0, 4000, &gap), 100);
    cr_assert_eq(gap, 40);
    cr_assert_eq(stream_frames_due_of(25.0, 50, &gap), 50);
    cr_assert_eq(gap, 1);
    cr_assert_eq(stream_frames_due_of(10.0, 50, &gap), 50);
    cr_assert_eq(stream_frames_due_of(26.0, 50, &gap), 25);
    cr_assert_eq(gap, 2);
    /* not set, or no rate: none */
    cr_assert_eq(stream_frames_due_of(0.0, 50, &gap), 0);
    cr_assert_eq(stream_frames_due_of(NAN, 50, &gap), 0);
    qimu_stream st = stream_frames_new();
    cr_assert_eq(qimu_stream_internals_due(&st), 0);
}

/* The wire units of qimu_filter_run_internals() against the getters' own values, both cores. */
Test(stream_frames, filter_internals_in_wire_units)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    for (int use_q30 = 0; use_q30 < 2; use_q30++) {
        static qimu_filter_run f;
        cr_assert_eq(qimu_filter_run_init(&f, &cfg, use_q30), 0);
        qimu_filter_out fo;
        const qimu_vec3_f32 g = {0.01f, -0.02f, 0.03f}, m = {12.0f, 16.0f, -40.0f};
        for (int i = 0; i < 300; i++) {
            /* level, then 4 m/s^2 of horizontal acceleration for 2 s */
            float lean = i >= 100 ? 4.0f : 0.0f;
            qimu_vec3_f32 a = {lean, 0.0f, 9.80665f};
            qimu_filter_run_update(&f, &g, &a, &m, 1, 0.01f, &fo);
        }
        const qimu_vec3_f32 turned = {16.0f, 12.0f, -40.0f}; /* the field turned by 36.9 deg */
        qimu_wire_internals w;
        qimu_filter_run_internals(&f, &turned, &w);
        double tilt, head, t_acc, ref_h, lp_x, k_tilt;
        if (use_q30) {
            qimu_cf_internals_q30 in;
            qimu_vec3_i32 mq = qimu_vec3_i32_from_f32(turned, QIMU_MAG_FRAC_Q30);
            qimu_cf_get_internals_q30(&f.cfq, &mq, &in);
            cr_assert(in.heading_valid);
            tilt = in.tilt_innovation_rad_q29 / 536870912.0;
            head = in.heading_innovation_rad_q29 / 536870912.0;
            t_acc = in.accel_reject_s_q24 / 16777216.0;
            ref_h = in.mag_ref_h_ut_q16 / 65536.0;
            lp_x = in.rest_gyro_lp_rad_s_q25.x / 33554432.0;
            k_tilt = in.tilt_gain_per_s_q16 / 65536.0;
        } else {
            qimu_cf_internals_f32 in;
            qimu_cf_get_internals_f32(&f.cf, &turned, &in);
            cr_assert(in.heading_valid);
            tilt = in.tilt_innovation_rad;
            head = in.heading_innovation_rad;
            t_acc = in.accel_reject_s;
            ref_h = in.mag_ref_h_ut;
            lp_x = in.rest_gyro_lp_rad_s.x;
            k_tilt = in.tilt_gain_per_s;
        }
        /* each within half a unit of the wire's scale */
        cr_assert(fabs(w.tilt_innovation_cdeg - tilt * 18000.0 / M_PI) <= 0.5);
        cr_assert(fabs(w.heading_innovation_cdeg - head * 18000.0 / M_PI) <= 0.5);
        cr_assert(fabs(w.accel_reject_ms - t_acc * 1e3) <= 0.5);
        cr_assert(fabs(w.mag_ref_h_nt - ref_h * 1e3) <= 0.5);
        cr_assert(fabs(w.rest_gyro_lp_urad_s[0] - lp_x * 1e6) <= 0.5);
        cr_assert(fabs(w.tilt_gain_u_per_s - k_tilt * 1e6) <= 0.5);
        cr_assert_eq(w.flags, QIMU_WIRE_IFLAG_HEADING_VALID);
        /* and what they should be: the lean rejected, the field turned 36.9 deg east */
        cr_assert_gt(w.accel_reject_ms, 200u, "%s: %u ms", use_q30 ? "q30" : "f32",
                     w.accel_reject_ms);
        qimu_vec3_f32 me = qimu_quat_rotate_f32(fo.q, turned); /* ENU, identity alignment */
        double want = atan2((double)me.x, (double)me.y) * 18000.0 / M_PI;
        cr_assert(fabs(w.heading_innovation_cdeg - want) <= 2.0, "%d, %g",
                  w.heading_innovation_cdeg, want);
        cr_assert(labs((long)w.tilt_gain_u_per_s - 333333L) <= 40, "%u", w.tilt_gain_u_per_s);
        qimu_filter_run_internals(&f, NULL, &w);
        cr_assert(w.flags == 0 && w.heading_innovation_cdeg == 0);
    }
}

/* The heading innovation's sample: this update's, else the last one given; none before any. */
Test(stream_frames, heading_mag_holds_the_last_sample)
{
    qimu_stream st = stream_frames_new();
    const qimu_vec3_f32 a = {1.0f, 2.0f, 3.0f}, b = {-4.0f, 5.0f, -6.0f};
    cr_assert_null(qimu_stream_heading_mag(&st, NULL));
    const qimu_vec3_f32 *m = qimu_stream_heading_mag(&st, &a);
    cr_assert(m != NULL && m->x == 1.0f && m->z == 3.0f);
    m = qimu_stream_heading_mag(&st, NULL);
    cr_assert(m != NULL && m->x == 1.0f && m->y == 2.0f && m->z == 3.0f);
    m = qimu_stream_heading_mag(&st, &b);
    cr_assert(m != NULL && m->x == -4.0f && m->y == 5.0f && m->z == -6.0f);
}
