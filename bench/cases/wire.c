/* SPDX-License-Identifier: MIT */
/*
 * Bench cases for the wire encoder (wire.h): one update = one frame encoded into a buffer by
 * qimu_wire_encode_<type>() (header, body, CRC-32C, COBS, delimiter), with the message filled
 * from the bench sample first (a few loads and stores, so that the bytes, and with them COBS's
 * work, change from frame to frame as real data does; the orientation frame sends the sample's
 * true orientation in Q2.30). The figures are instructions per
 * frame. The replay "quaternion" is (frame length, CRC-32C of the frame bytes, first 4 bytes,
 * next sequence number), compared bit for bit with the host.
 */
#include <string.h>

#include "bench.h"

#ifdef BENCH_HAVE_QIMU_WIRE
#include "qimu/wire.h"

typedef struct {
    qimu_wire_encoder enc;
    uint32_t timestamp_us;
    size_t len;
    uint8_t out[QIMU_WIRE_MAX_FRAME];
} wire_state;

static void wire_init(void *st)
{
    wire_state *w = st;
    memset(w, 0, sizeof *w);
    qimu_wire_encoder_init(&w->enc);
}

/* The sample's true orientation, as a filter's would be sent, flags as in 9D motion. */
static void wire_orientation(void *st, const bench_sample *s)
{
    wire_state *w = st;
    qimu_wire_orientation m;
    m.q.w = s->quat_q30[0];
    m.q.x = s->quat_q30[1];
    m.q.y = s->quat_q30[2];
    m.q.z = s->quat_q30[3];
    m.flags = QIMU_WIRE_OFLAG_MAG_USED;
    w->timestamp_us += 10000u;
    w->len = qimu_wire_encode_orientation(&w->enc, w->timestamp_us, &m, w->out, sizeof w->out);
}

/* Shifts, not divisions: ARMv6-M has no divide instruction and the adapter should stay cheap
 * (GCC shifts signed values arithmetically). */
static int16_t lsb(int32_t v, unsigned shift)
{
    return (int16_t)(v >> shift);
}

static void wire_raw(void *st, const bench_sample *s)
{
    wire_state *w = st;
    qimu_wire_raw m;
    for (int k = 0; k < 3; k++) {
        m.gyro[k] = lsb(s->gyro_q25[k], 12);  /* 2^-13 rad/s per LSB */
        m.accel[k] = lsb(s->accel_q16[k], 5); /* 2^-11 m/s^2 per LSB */
        m.mag[k] = lsb(s->mag_q16[k], 12);    /* 2^-4 uT per LSB */
    }
    m.gyro_scale_rad_s = 1.0f / 8192.0f;
    m.accel_scale_m_s2 = 1.0f / 2048.0f;
    m.mag_scale_ut = 1.0f / 16.0f;
    m.flags = QIMU_WIRE_RFLAG_MAG_VALID;
    w->timestamp_us += 10000u;
    w->len = qimu_wire_encode_raw(&w->enc, w->timestamp_us, &m, w->out, sizeof w->out);
}

static void wire_status(void *st, const bench_sample *s)
{
    wire_state *w = st;
    qimu_wire_status m;
    m.sample_rate_mhz = 100000u;
    for (int k = 0; k < 3; k++) {
        m.gyro_bias_urad_s[k] = s->gyro_q25[k] >> 5;
    }
    m.accel_rejected = (uint32_t)s->accel_q16[0] & 0xffu;
    m.mag_rejected = (uint32_t)s->mag_q16[0] & 0xffu;
    m.invalid_samples = 0u;
    m.bus_errors = 0u;
    m.dropped_frames = w->timestamp_us >> 20;
    w->timestamp_us += 10000u;
    w->len = qimu_wire_encode_status(&w->enc, w->timestamp_us, &m, w->out, sizeof w->out);
}

static void wire_info(void *st, const bench_sample *s)
{
    wire_state *w = st;
    qimu_wire_device_info m;
    static const char name[QIMU_WIRE_SENSOR_NAME_SIZE] = "lsm6dsox+lis3mdl";
    (void)s;
    m.library_version = 0x000100u;
    m.sample_rate_mhz = 100000u;
    m.earth_frame = 0u;
    m.core = QIMU_WIRE_CORE_F32;
    memcpy(m.sensor, name, sizeof m.sensor);
    w->timestamp_us += 10000u;
    w->len = qimu_wire_encode_device_info(&w->enc, w->timestamp_us, &m, w->out, sizeof w->out);
}

static void wire_result(const void *st, uint32_t out[4])
{
    const wire_state *w = st;
    uint32_t crc = qimu_wire_crc32c_update(QIMU_WIRE_CRC_INIT, w->out, w->len);
    out[0] = (uint32_t)w->len;
    out[1] = crc ^ QIMU_WIRE_CRC_XOROUT;
    out[2] = (uint32_t)w->out[0] | (uint32_t)w->out[1] << 8 | (uint32_t)w->out[2] << 16 |
             (uint32_t)w->out[3] << 24;
    out[3] = w->timestamp_us;
}
#endif

const bench_case bench_cases_qimu_wire[] = {
#ifdef BENCH_HAVE_QIMU_WIRE
    {"qimu-wire", "orientation", "u32", sizeof(wire_state), wire_init, wire_orientation,
     wire_result},
    {"qimu-wire", "raw", "u32", sizeof(wire_state), wire_init, wire_raw, wire_result},
    {"qimu-wire", "status", "u32", sizeof(wire_state), wire_init, wire_status, wire_result},
    {"qimu-wire", "info", "u32", sizeof(wire_state), wire_init, wire_info, wire_result},
#endif
    {0},
};
