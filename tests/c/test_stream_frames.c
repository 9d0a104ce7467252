/* SPDX-License-Identifier: MIT */
/* The orientation flags of the stream (ports/host/stream_frames.h): the filter's flags mapped to
 * the wire's, and MAG_USED from the magnetometer samples given and the filter's verdict. */
#include <criterion/criterion.h>
#include <string.h>

#include "qimu/cf_f32.h"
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
