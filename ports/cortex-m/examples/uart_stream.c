/* SPDX-License-Identifier: MIT */
/*
 * Example firmware: a recorded trace replayed through the fixed-point filter (9D where the
 * trace has the magnetometer), its estimate sent over the UART as binary wire frames
 * (docs/wire-protocol.md), as a device streams to `qimu monitor` or `qimu record`:
 *   device info once (the filter core, the sample rate, the earth frame, the trace's name);
 *   per sample a raw frame (the sample in 16-bit counts at the full scales below) and an
 *   orientation frame (the filter's Q2.30 quaternion as it is, its flags);
 *   a status frame every second of samples (gyro bias, rejection and invalid-sample counts).
 * A sample goes out every nominal period, timed by SysTick on the processor clock (BOARD_CPU_HZ,
 * from the build), as a device streams at its data rate; with STREAM_PACE 0 as fast as the
 * UART takes them. Timestamps are the sample index times the nominal period. The samples come
 * from a trace
 * converted at build time by bench/check/trace_to_c.py and go through the filter exactly as
 * bench/check/trace_check.c (and qimu-replay) put them: the first at the nominal rate, then each
 * with its own dt. Builds for mps2-an386 (uart_cmsdk.c) and microbit (uart_nrf51.c); the end is
 * signalled through semihosting, so qemu needs -semihosting-config enable=on,target=native.
 */
#include <stdint.h>
#include <string.h>

#include <math.h>

#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/quat_q30_float.h"
#include "qimu/version.h"
#include "qimu/wire.h"
#include "semihost.h"
#include "trace_check.h"
#include "uart.h"

#define BAUD 115200u
/* Full scales of the raw frames where the trace names none: qimu-replay's (+-2000 deg/s,
 * +-16 g, +-1600 uT over 16-bit counts). */
#define GYRO_RANGE_RAD_S  34.9066f
#define ACCEL_RANGE_M_S2  156.9064f
#define MAG_RANGE_UT      1600.0f

#ifndef STREAM_PACE
#define STREAM_PACE 1
#endif
/* SysTick (ARMv7-M ARM B3.3, ARMv6-M ARM B3.3): control and status, reload, current value. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_CSR_ENABLE    (1u << 0)
#define SYST_CSR_CLKSOURCE (1u << 2) /* the processor clock */
#define SYST_CSR_COUNTFLAG (1u << 16)

static qimu_cf_q30 filter;
static qimu_wire_encoder encoder;
static uint8_t frame[QIMU_WIRE_MAX_FRAME];

static void send(size_t n)
{
    uart_write(frame, n);
}

/* The filter's flags as the wire protocol names them; MAG_USED says the heading is
 * magnetometer-referenced: set by a magnetometer sample the filter took, kept until one it
 * refused (ports/host/stream_frames.c does the same for qimu-replay). */
static uint16_t wire_flags(uint16_t f, int mag_given)
{
    static int mag_used;
    const uint16_t bad = QIMU_CF_FLAG_BAD_GYRO | QIMU_CF_FLAG_BAD_ACCEL | QIMU_CF_FLAG_BAD_MAG;
    if (mag_given) {
        mag_used = (f & (QIMU_CF_FLAG_MAG_REJECTED | QIMU_CF_FLAG_BAD_MAG)) == 0u;
    }
    uint16_t w = mag_used ? QIMU_WIRE_OFLAG_MAG_USED : 0u;
    w |= (f & QIMU_CF_FLAG_INITIALIZING) != 0u ? QIMU_WIRE_OFLAG_INITIALISING : 0u;
    w |= (f & QIMU_CF_FLAG_ACCEL_REJECTED) != 0u ? QIMU_WIRE_OFLAG_ACCEL_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_MAG_REJECTED) != 0u ? QIMU_WIRE_OFLAG_MAG_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_AT_REST) != 0u ? QIMU_WIRE_OFLAG_REST : 0u;
    w |= (f & bad) != 0u ? QIMU_WIRE_OFLAG_INPUT_INVALID : 0u;
    w |= (f & QIMU_CF_FLAG_GYRO_OVERRANGE) != 0u ? QIMU_WIRE_OFLAG_GYRO_SATURATED : 0u;
    return w;
}

/* A value in counts of scale: rounded to nearest, saturated to 16 bits. */
static int16_t counts(float v, float per_count)
{
    float r = floorf(v / per_count + 0.5f);
    return (int16_t)(r > 32767.0f ? 32767.0f : r < -32768.0f ? -32768.0f : r);
}

static void send_raw(uint32_t t_us, const trace_check_sample *s, float gyro_lsb, int mag)
{
    qimu_wire_raw raw;
    memset(&raw, 0, sizeof raw);
    raw.gyro_scale_rad_s = gyro_lsb;
    raw.accel_scale_m_s2 = ACCEL_RANGE_M_S2 / 32768.0f;
    raw.mag_scale_ut = MAG_RANGE_UT / 32768.0f;
    for (int i = 0; i < 3; i++) {
        raw.gyro[i] = counts(s->gyro_rad_s[i], raw.gyro_scale_rad_s);
        raw.accel[i] = counts(s->accel_m_s2[i], raw.accel_scale_m_s2);
        raw.mag[i] = mag ? counts(s->mag_ut[i], raw.mag_scale_ut) : 0;
    }
    raw.flags = mag ? QIMU_WIRE_RFLAG_MAG_VALID : 0u;
    send(qimu_wire_encode_raw(&encoder, t_us, &raw, frame, sizeof frame));
}

/* Q7.25 rad/s to urad/s, rounded: (b 10^6 + 2^24) >> 25, exact in 64 bits. */
static int32_t urad_s(int32_t b_q25)
{
    return (int32_t)(((int64_t)b_q25 * 1000000 + ((int64_t)1 << 24)) >> 25);
}

static void send_status(uint32_t t_us, uint32_t rate_mhz, uint32_t accel_rej, uint32_t mag_rej)
{
    qimu_wire_status st;
    qimu_vec3_i32 b = qimu_cf_bias_q30(&filter);
    memset(&st, 0, sizeof st);
    st.sample_rate_mhz = rate_mhz;
    st.gyro_bias_urad_s[0] = urad_s(b.x);
    st.gyro_bias_urad_s[1] = urad_s(b.y);
    st.gyro_bias_urad_s[2] = urad_s(b.z);
    st.accel_rejected = accel_rej;
    st.mag_rejected = mag_rej;
    st.invalid_samples = qimu_cf_skipped_q30(&filter).samples;
    send(qimu_wire_encode_status(&encoder, t_us, &st, frame, sizeof frame));
}

/* SysTick wraps once per sample period (the reload is 24 bits: at least 1.5 Hz at 25 MHz). */
static void pace_start(uint32_t period_us)
{
    if (STREAM_PACE) {
        SYST_RVR = (uint32_t)((uint64_t)BOARD_CPU_HZ * period_us / 1000000u) - 1u;
        SYST_CVR = 0u;
        SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_CLKSOURCE;
    }
}

/* Until the next period begins (COUNTFLAG: the counter reached 0 since the last read). */
static void pace_wait(void)
{
    if (STREAM_PACE) {
        while ((SYST_CSR & SYST_CSR_COUNTFLAG) == 0u) {
        }
    }
}

static int start(const trace_check_trace *t, uint32_t rate_mhz)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 cq;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = t->rate_hz;
    cfg.earth_frame = t->earth_frame;
    if (t->gyro_range_rad_s > 0.0f) {
        cfg.gyro_range_rad_s = t->gyro_range_rad_s;
    }
    if (uart_init(BAUD) != 0 || qimu_cf_config_to_q30(&cfg, &cq) != QIMU_CF_OK ||
        qimu_cf_init_q30(&filter, &cq) != QIMU_CF_OK) {
        return -1;
    }
    qimu_wire_device_info info;
    memset(&info, 0, sizeof info);
    info.library_version = qimu_version();
    info.sample_rate_mhz = rate_mhz;
    info.earth_frame = (uint8_t)t->earth_frame;
    info.core = QIMU_WIRE_CORE_Q30;
    for (size_t i = 0; i < sizeof info.sensor && t->name[i] != '\0'; i++) {
        info.sensor[i] = t->name[i]; /* NUL-padded, not necessarily terminated */
    }
    qimu_wire_encoder_init(&encoder);
    send(qimu_wire_encode_device_info(&encoder, 0, &info, frame, sizeof frame));
    return 0;
}

int main(void)
{
    const trace_check_trace *t = &trace_check_traces[0];
    const uint32_t rate_mhz = (uint32_t)(t->rate_hz * 1000.0f + 0.5f);
    const uint32_t period_us = (uint32_t)(1e6f / t->rate_hz + 0.5f);
    const uint32_t per_status = (uint32_t)(t->rate_hz + 0.5f);
    const float gyro_lsb = (t->gyro_range_rad_s > 0.0f ? t->gyro_range_rad_s : GYRO_RANGE_RAD_S) /
                           32768.0f;
    uint32_t accel_rej = 0, mag_rej = 0;
    if (start(t, rate_mhz) != 0) {
        semihost_puts("uart_stream: configuration refused\n");
        semihost_exit(1);
    }
    pace_start(period_us);
    for (uint32_t i = 0; i < t->n; i++) {
        const trace_check_sample *s = &t->samples[i];
        pace_wait();
        qimu_vec3_f32 gf = {s->gyro_rad_s[0], s->gyro_rad_s[1], s->gyro_rad_s[2]};
        qimu_vec3_f32 af = {s->accel_m_s2[0], s->accel_m_s2[1], s->accel_m_s2[2]};
        qimu_vec3_f32 mf = {s->mag_ut[0], s->mag_ut[1], s->mag_ut[2]};
        qimu_vec3_i32 g = qimu_vec3_i32_from_f32(gf, QIMU_RATE_FRAC);
        qimu_vec3_i32 a = qimu_vec3_i32_from_f32(af, QIMU_ACCEL_FRAC);
        qimu_vec3_i32 m = qimu_vec3_i32_from_f32(mf, QIMU_MAG_FRAC_Q30);
        const qimu_vec3_i32 *mp = s->has_mag ? &m : NULL;
        if (i == 0u) {
            qimu_cf_update_q30(&filter, &g, &a, mp);
        } else {
            qimu_cf_update_dt_q30(&filter, &g, &a, mp, qimu_fix_dt_from_f32(s->dt_s));
        }
        uint32_t t_us = i * period_us;
        uint16_t f = qimu_cf_flags_q30(&filter);
        accel_rej += (f & QIMU_CF_FLAG_ACCEL_REJECTED) != 0u;
        mag_rej += (f & QIMU_CF_FLAG_MAG_REJECTED) != 0u;
        send_raw(t_us, s, gyro_lsb, s->has_mag);
        qimu_wire_orientation o;
        o.q = qimu_cf_quat_q30(&filter);
        o.flags = wire_flags(f, s->has_mag);
        send(qimu_wire_encode_orientation(&encoder, t_us, &o, frame, sizeof frame));
        if (i % per_status == 0u) {
            send_status(t_us, rate_mhz, accel_rej, mag_rej);
        }
    }
    semihost_exit(0);
}
