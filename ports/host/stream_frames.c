/* SPDX-License-Identifier: MIT */
#include "stream_frames.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "qimu/cf_f32.h"
#include "qimu/version.h"

int qimu_stream_open(qimu_stream *st, const char *port, unsigned baud, int allow_file, char *err,
                     size_t err_size)
{
    memset(st, 0, sizeof *st);
    qimu_wire_encoder_init(&st->enc);
    return strncmp(port, "pty:", 4) == 0
               ? qimu_out_open_pty(&st->out, port + 4, err, err_size)
               : qimu_out_open(&st->out, port, baud, allow_file, err, err_size);
}

int qimu_stream_send(qimu_stream *st, const uint8_t *frame, size_t n)
{
    if (n == 0) {
        errno = EINVAL;
        st->write_errors++;
        return -1;
    }
    if (qimu_out_write(&st->out, frame, n) != 0) {
        st->write_errors++;
        return -1;
    }
    return 0;
}

uint16_t qimu_stream_wire_flags(unsigned f)
{
    uint16_t w = 0;
    w |= (f & QIMU_CF_FLAG_INITIALIZING) ? QIMU_WIRE_OFLAG_INITIALISING : 0u;
    w |= (f & QIMU_CF_FLAG_ACCEL_REJECTED) ? QIMU_WIRE_OFLAG_ACCEL_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_MAG_REJECTED) ? QIMU_WIRE_OFLAG_MAG_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_AT_REST) ? QIMU_WIRE_OFLAG_REST : 0u;
    w |= (f & (QIMU_CF_FLAG_BAD_GYRO | QIMU_CF_FLAG_BAD_ACCEL | QIMU_CF_FLAG_BAD_MAG))
             ? QIMU_WIRE_OFLAG_INPUT_INVALID
             : 0u;
    w |= (f & QIMU_CF_FLAG_GYRO_OVERRANGE) ? QIMU_WIRE_OFLAG_GYRO_SATURATED : 0u;
    return w;
}

uint16_t qimu_stream_orientation_flags(qimu_stream *st, unsigned cf_flags, int mag_given)
{
    if (mag_given) {
        st->mag_used = (cf_flags & (QIMU_CF_FLAG_MAG_REJECTED | QIMU_CF_FLAG_BAD_MAG)) == 0;
    }
    uint16_t w = qimu_stream_wire_flags(cf_flags);
    return (uint16_t)(w | (st->mag_used ? QIMU_WIRE_OFLAG_MAG_USED : 0u));
}

int16_t qimu_stream_to_lsb(double v, double scale)
{
    double r = floor(v / scale + 0.5);
    return (int16_t)(r > 32767.0 ? 32767.0 : r < -32768.0 ? -32768.0 : r);
}

int qimu_stream_device_info(qimu_stream *st, uint32_t t_us, double rate_hz, qimu_earth_frame frame,
                            uint8_t core, const char *sensor)
{
    uint8_t buf[QIMU_WIRE_MAX_FRAME];
    qimu_wire_device_info info;
    memset(&info, 0, sizeof info);
    info.library_version = qimu_version();
    info.sample_rate_mhz = (uint32_t)lrint(rate_hz * 1000.0);
    info.earth_frame = (uint8_t)frame;
    info.core = core;
    for (size_t i = 0; i < sizeof info.sensor && sensor[i] != '\0'; i++) {
        info.sensor[i] = sensor[i]; /* NUL-padded, not necessarily terminated */
    }
    return qimu_stream_send(st, buf,
                            qimu_wire_encode_device_info(&st->enc, t_us, &info, buf, sizeof buf));
}

int qimu_stream_orientation(qimu_stream *st, uint32_t t_us, qimu_quat_f32 q, unsigned cf_flags,
                            int mag_given)
{
    uint8_t buf[QIMU_WIRE_MAX_FRAME];
    qimu_wire_orientation o;
    o.q.w = (int32_t)lrint((double)q.w * 1073741824.0);
    o.q.x = (int32_t)lrint((double)q.x * 1073741824.0);
    o.q.y = (int32_t)lrint((double)q.y * 1073741824.0);
    o.q.z = (int32_t)lrint((double)q.z * 1073741824.0);
    o.flags = qimu_stream_orientation_flags(st, cf_flags, mag_given);
    return qimu_stream_send(st, buf,
                            qimu_wire_encode_orientation(&st->enc, t_us, &o, buf, sizeof buf));
}

int qimu_stream_raw(qimu_stream *st, uint32_t t_us, const qimu_wire_raw *raw)
{
    uint8_t buf[QIMU_WIRE_MAX_FRAME];
    return qimu_stream_send(st, buf, qimu_wire_encode_raw(&st->enc, t_us, raw, buf, sizeof buf));
}

int qimu_stream_status(qimu_stream *st, uint32_t t_us, qimu_vec3_f32 bias_rad_s,
                       qimu_wire_status *s)
{
    uint8_t buf[QIMU_WIRE_MAX_FRAME];
    s->gyro_bias_urad_s[0] = (int32_t)lrint((double)bias_rad_s.x * 1e6);
    s->gyro_bias_urad_s[1] = (int32_t)lrint((double)bias_rad_s.y * 1e6);
    s->gyro_bias_urad_s[2] = (int32_t)lrint((double)bias_rad_s.z * 1e6);
    return qimu_stream_send(st, buf, qimu_wire_encode_status(&st->enc, t_us, s, buf, sizeof buf));
}

void qimu_stream_set_internals_rate(qimu_stream *st, double sample_rate_hz)
{
    st->internals_count = 0;
    st->internals_every = 0;
    if (sample_rate_hz > 0.0 && isfinite(sample_rate_hz)) {
        double n = ceil(sample_rate_hz / QIMU_STREAM_INTERNALS_MAX_HZ - 1e-9);
        st->internals_every = n < 1.0 ? 1u : n > 1e6 ? 1000000u : (uint32_t)n;
    }
}

int qimu_stream_internals_due(qimu_stream *st)
{
    if (st->internals_every == 0u) {
        return 0;
    }
    int due = st->internals_count == 0u;
    st->internals_count =
        st->internals_count + 1u >= st->internals_every ? 0u : st->internals_count + 1u;
    return due;
}

const qimu_vec3_f32 *qimu_stream_heading_mag(qimu_stream *st, const qimu_vec3_f32 *mag_ut)
{
    if (mag_ut != NULL) {
        st->last_mag = *mag_ut;
        st->have_mag = 1;
    }
    return st->have_mag ? &st->last_mag : NULL;
}

int qimu_stream_internals(qimu_stream *st, uint32_t t_us, const qimu_wire_internals *m)
{
    uint8_t buf[QIMU_WIRE_MAX_FRAME];
    return qimu_stream_send(st, buf,
                            qimu_wire_encode_internals(&st->enc, t_us, m, buf, sizeof buf));
}

void qimu_stream_close(qimu_stream *st, int timeout_ms)
{
    qimu_out_drain(&st->out, timeout_ms);
    qimu_out_close(&st->out);
}
