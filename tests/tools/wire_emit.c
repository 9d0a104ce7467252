/* SPDX-License-Identifier: MIT */
/*
 * qimu-wire-emit: send N frames of the orientation stream to a serial device, a pty or a file,
 * paced in real time or as fast as the output takes them. The content is deterministic (a seeded
 * xorshift32), so a test can regenerate every frame it should receive; see tests/python/
 * wire_model.py for the same generator in Python.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qimu/version.h"
#include "qimu/wire.h"
#include "serial_out.h"

#define EMIT_BATCH 4096

static volatile sig_atomic_t emit_stop;

static void on_signal(int sig)
{
    (void)sig;
    emit_stop = 1;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: qimu-wire-emit [options] OUTPUT\n"
            "       qimu-wire-emit [options] --pty LINK\n"
            "Send frames of the qimu wire protocol to OUTPUT (a serial device, a file, or - for\n"
            "stdout) or to a new pseudo-terminal whose slave LINK points to.\n\n"
            "  -n, --count N      frames to send (default: 1000)\n"
            "  -r, --rate HZ      frames per second, 0 for as fast as possible (default: 1000)\n"
            "  -b, --baud BAUD    baud rate when OUTPUT is a serial device (default: 921600)\n"
            "      --pty LINK     create a pty and symlink LINK to its slave\n"
            "      --mix          device info first, then status and raw frames between\n"
            "                     orientations (default: orientation only)\n"
            "      --raw          each sample is a raw frame and an orientation frame with the\n"
            "                     same timestamp (what `qimu record` turns into trace rows)\n"
            "      --spin         a physical rotation (yaw 90 deg/s, pitch and roll wobble)\n"
            "                     instead of seeded random values\n"
            "      --seed S       xorshift32 seed of the random content (default: 1)\n"
            "      --dt-us US     timestamp step (default: 1e6 / rate, or 1000 when unpaced)\n"
            "      --wait-stdin   start sending when a line (or end of file) arrives on stdin,\n"
            "                     e.g. after the reader has opened the port (opening a port\n"
            "                     discards what was queued before)\n"
            "      --linger-ms MS with --pty, wait up to MS for the reader to take every byte\n"
            "                     before closing (default: 5000)\n"
            "  -h, --help         this help\n");
}

static uint32_t xorshift32(uint32_t *s)
{
    /* Marsaglia, "Xorshift RNGs", J. Stat. Softw. 8(14), 2003: the (13, 17, 5) triple. */
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

static int32_t as_i32(uint32_t u)
{
    return u < 0x80000000u ? (int32_t)u : (int32_t)(u - 0x80000000u) - INT32_MAX - 1;
}

/* The upper 16 bits as a signed value. */
static int16_t as_i16(uint32_t u)
{
    int32_t v = (int32_t)(u >> 16);
    return (int16_t)(v >= 32768 ? v - 65536 : v);
}

static int32_t to_q30(double v)
{
    return (int32_t)lround(v * 1073741824.0);
}

/* Yaw 90 deg/s with a slow pitch and roll wobble, q = qz(yaw) qy(pitch) qx(roll). */
static void spin(double t, qimu_wire_orientation *m)
{
    double yaw = fmod(t * M_PI / 2.0 + M_PI, 2.0 * M_PI) - M_PI;
    double pitch = 0.3 * sin(2.0 * M_PI * 0.2 * t), roll = 0.5 * sin(2.0 * M_PI * 0.13 * t);
    double cy = cos(yaw / 2), sy = sin(yaw / 2), cp = cos(pitch / 2), sp = sin(pitch / 2);
    double cr = cos(roll / 2), sr = sin(roll / 2);
    m->q.w = to_q30(cy * cp * cr + sy * sp * sr);
    m->q.x = to_q30(cy * cp * sr - sy * sp * cr);
    m->q.y = to_q30(cy * sp * cr + sy * cp * sr);
    m->q.z = to_q30(sy * cp * cr - cy * sp * sr);
    m->flags = t < 1.0 ? QIMU_WIRE_OFLAG_INITIALISING : QIMU_WIRE_OFLAG_MAG_USED;
}

/* Frame k of the --mix schedule: 0 device info, k % 100 == 50 status, k % 10 == 3 raw. */
static uint8_t mix_type(long k)
{
    if (k == 0) {
        return QIMU_WIRE_TYPE_DEVICE_INFO;
    }
    if (k % 100 == 50) {
        return QIMU_WIRE_TYPE_STATUS;
    }
    return k % 10 == 3 ? QIMU_WIRE_TYPE_RAW : QIMU_WIRE_TYPE_ORIENTATION;
}

static size_t make_frame(qimu_wire_encoder *enc, uint8_t type, long k, uint32_t t_us, int do_spin,
                         uint32_t *rng, uint8_t *out, size_t cap)
{
    switch (type) {
    case QIMU_WIRE_TYPE_DEVICE_INFO: {
        qimu_wire_device_info d;
        memset(&d, 0, sizeof d);
        d.library_version = qimu_version();
        d.sample_rate_mhz = 1000000u;
        d.earth_frame = 0;
        d.core = QIMU_WIRE_CORE_NONE;
        memcpy(d.sensor, "emulated", 8);
        return qimu_wire_encode_device_info(enc, t_us, &d, out, cap);
    }
    case QIMU_WIRE_TYPE_STATUS: {
        qimu_wire_status s;
        uint32_t c = (uint32_t)k;
        memset(&s, 0, sizeof s);
        s.sample_rate_mhz = 1000000u;
        s.gyro_bias_urad_s[0] = -(int32_t)c;
        s.gyro_bias_urad_s[2] = (int32_t)c;
        s.accel_rejected = c / 7u;
        s.mag_rejected = c / 11u;
        return qimu_wire_encode_status(enc, t_us, &s, out, cap);
    }
    case QIMU_WIRE_TYPE_RAW: {
        qimu_wire_raw r;
        for (int i = 0; i < 3; i++) {
            r.gyro[i] = as_i16(xorshift32(rng));
            r.accel[i] = as_i16(xorshift32(rng));
            r.mag[i] = as_i16(xorshift32(rng));
        }
        r.gyro_scale_rad_s = 0.00106526f;
        r.accel_scale_m_s2 = 0.00059855f;
        r.mag_scale_ut = 0.15f;
        r.flags = QIMU_WIRE_RFLAG_MAG_VALID;
        return qimu_wire_encode_raw(enc, t_us, &r, out, cap);
    }
    default: {
        qimu_wire_orientation m;
        if (do_spin) {
            spin((double)t_us * 1e-6, &m);
        } else {
            m.q.w = as_i32(xorshift32(rng));
            m.q.x = as_i32(xorshift32(rng));
            m.q.y = as_i32(xorshift32(rng));
            m.q.z = as_i32(xorshift32(rng));
            m.flags = (uint16_t)(xorshift32(rng) & 0x7Fu);
        }
        return qimu_wire_encode_orientation(enc, t_us, &m, out, cap);
    }
    }
}

int main(int argc, char **argv)
{
    long count = 1000;
    double rate = 1000.0;
    unsigned baud = 921600;
    const char *pty_link = NULL;
    int mix = 0, do_spin = 0, raw = 0, wait_stdin = 0;
    uint32_t seed = 1;
    double dt_us = -1.0;
    int linger_ms = 5000;
    static const struct option longopts[] = {{"count", required_argument, NULL, 'n'},
                                             {"rate", required_argument, NULL, 'r'},
                                             {"baud", required_argument, NULL, 'b'},
                                             {"pty", required_argument, NULL, 'p'},
                                             {"mix", no_argument, NULL, 'm'},
                                             {"raw", no_argument, NULL, 'R'},
                                             {"wait-stdin", no_argument, NULL, 'W'},
                                             {"spin", no_argument, NULL, 's'},
                                             {"seed", required_argument, NULL, 'S'},
                                             {"dt-us", required_argument, NULL, 'd'},
                                             {"linger-ms", required_argument, NULL, 'l'},
                                             {"help", no_argument, NULL, 'h'},
                                             {NULL, 0, NULL, 0}};
    int c;
    char *end;
    while ((c = getopt_long(argc, argv, "n:r:b:h", longopts, NULL)) != -1) {
        errno = 0;
        end = NULL;
        switch (c) {
        case 'n':
            count = strtol(optarg, &end, 10);
            break;
        case 'r':
            rate = strtod(optarg, &end);
            break;
        case 'b':
            baud = (unsigned)strtoul(optarg, &end, 10);
            break;
        case 'p':
            pty_link = optarg;
            break;
        case 'm':
            mix = 1;
            break;
        case 'R':
            raw = 1;
            break;
        case 'W':
            wait_stdin = 1;
            break;
        case 's':
            do_spin = 1;
            break;
        case 'S':
            seed = (uint32_t)strtoul(optarg, &end, 0);
            break;
        case 'd':
            dt_us = strtod(optarg, &end);
            break;
        case 'l':
            linger_ms = (int)strtol(optarg, &end, 10);
            break;
        case 'h':
            usage(stdout);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
        if (end != NULL && (*end != '\0' || errno != 0 || end == optarg)) {
            fprintf(stderr, "qimu-wire-emit: error: bad value '%s' for -%c\n", optarg, c);
            return 2;
        }
    }
    if (count < 0 || !(rate >= 0.0) || seed == 0u || linger_ms < 0) {
        fprintf(stderr, "qimu-wire-emit: error: count >= 0, rate >= 0, seed != 0 required\n");
        return 2;
    }
    if ((pty_link == NULL) == (optind >= argc) || optind + (pty_link == NULL) < argc) {
        fprintf(stderr, "qimu-wire-emit: error: give exactly one of OUTPUT or --pty LINK\n");
        return 2;
    }
    if (dt_us < 0.0) {
        dt_us = rate > 0.0 ? 1e6 / rate : 1000.0;
    }

    qimu_out out;
    char err[256];
    int rc = pty_link ? qimu_out_open_pty(&out, pty_link, err, sizeof err)
                      : qimu_out_open(&out, argv[optind], baud, 1, err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "qimu-wire-emit: error: %s\n", err);
        return 1;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    static uint8_t batch[EMIT_BATCH + QIMU_WIRE_MAX_FRAME];
    size_t used = 0;
    qimu_wire_encoder enc;
    qimu_pacer pacer;
    uint32_t rng = seed;
    int status = 0;
    if (wait_stdin) {
        int ch;
        while ((ch = getchar()) != EOF && ch != '\n' && !emit_stop) {
        }
    }
    qimu_wire_encoder_init(&enc);
    batch[used++] = QIMU_WIRE_DELIMITER; /* flush whatever partial frame the receiver holds */
    if (rate > 0.0) {
        qimu_pacer_init(&pacer, rate);
    }
    for (long k = 0; k < count && !emit_stop; k++) {
        uint32_t t_us = (uint32_t)(uint64_t)llround((double)k * dt_us);
        uint8_t type = mix ? mix_type(k) : QIMU_WIRE_TYPE_ORIENTATION;
        if (raw) {
            used += make_frame(&enc, QIMU_WIRE_TYPE_RAW, k, t_us, do_spin, &rng, &batch[used],
                               sizeof batch - used);
        }
        used += make_frame(&enc, type, k, t_us, do_spin, &rng, &batch[used], sizeof batch - used);
        if (rate > 0.0 || used >= EMIT_BATCH || k + 1 == count) {
            if (rate > 0.0) {
                qimu_pacer_wait(&pacer);
            }
            if (qimu_out_write(&out, batch, used) != 0) {
                fprintf(stderr, "qimu-wire-emit: error: write: %s\n", strerror(errno));
                status = 1;
                break;
            }
            used = 0;
        }
    }
    if (used > 0 && status == 0 && qimu_out_write(&out, batch, used) != 0) {
        status = 1;
    }
    if (pty_link != NULL && !emit_stop && !qimu_out_drain(&out, linger_ms)) {
        fprintf(stderr, "qimu-wire-emit: warning: the reader did not take every byte\n");
    }
    qimu_out_close(&out);
    return status;
}
