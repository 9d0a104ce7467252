/* SPDX-License-Identifier: MIT */
/*
 * qimud: the Linux daemon. Reads an I2C IMU through i2c-dev, times each sample by the kernel
 * timestamp of its data-ready edge (libgpiod) or polls the part's data-ready status, runs the
 * filter and streams wire frames (docs/wire-protocol.md) to a serial device, a pty or stdout.
 * Survives bus errors (retried and counted), a data-ready line that stops toggling (falls back
 * to polling) and a sensor that goes away (re-probed and re-configured when it answers again).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli_common.h"
#include "drdy.h"
#include "filter_run.h"
#include "i2c_dev.h"
#include "qimu/cf_f32.h"
#include "qimu/version.h"
#include "qimu/wire.h"
#include "sensor.h"
#include "stream_frames.h"

#define die qimu_cli_die

#ifndef QIMUD_PROG
#define QIMUD_PROG "qimud"
#endif

static void usage(FILE *f)
{
    fprintf(f, "usage: " QIMUD_PROG " [options]\n"
               "\n"
               "Read an I2C IMU through /dev/i2c-N, run the qimu complementary filter on every\n"
               "sample and stream the orientation as wire frames (docs/wire-protocol.md): device\n"
               "info at start, a raw and an orientation frame per sample, a status frame and a\n"
               "log line on stderr every --status-interval. Stops cleanly on SIGINT/SIGTERM.\n"
               "\n"
               "sensor:\n"
               "  -b, --bus BUS        i2c-dev adapter, /dev/i2c-N or N (default: 1)\n"
               "  -a, --address ADDR   7-bit I2C address, e.g. 0x68 (default: the addresses\n"
               "                       the part answers at, 0x68 first)\n"
               "  -s, --sensor NAME    auto, or a driver name:");
    size_t col = 46; /* after "  -s, --sensor NAME    auto, or a driver name:" */
    for (size_t i = 0; qimu_sensor_drivers[i] != NULL; i++) {
        size_t n = strlen(qimu_sensor_drivers[i]->name) + 1;
        if (col + n > 79) {
            fprintf(f, "\n                      ");
            col = 22;
        }
        fprintf(f, " %s", qimu_sensor_drivers[i]->name);
        col += n;
    }
    fprintf(f, "\n"
               "                       (default: auto: detected by WHO_AM_I)\n"
               "  -r, --rate HZ        output data rate (default: 100)\n"
               "  --gyro-range DPS     gyro full scale [deg/s] (default: 2000)\n"
               "  --accel-range G      accelerometer full scale [g] (default: 16)\n"
               "  --smbus              SMBus block reads even if the adapter has plain I2C\n"
               "  --retries N          retries of a failed transfer, with back-off (default: 3)\n"
               "data ready:\n"
               "  --gpio-chip CHIP     GPIO chip of the data-ready line: gpiochipN, N or a\n"
               "                       path (default: none: poll the sensor's status)\n"
               "  --gpio-line N        line offset on that chip (needs --gpio-chip)\n"
               "  --drdy-timeout N     the line counts as stuck after N sample periods\n"
               "                       without an edge; then poll until it toggles again\n"
               "                       (default: 5)\n"
               "filter:\n");
    qimu_cli_filter_help(f, "sensor", "enu", "the --gyro-range");
    fprintf(f, "                       (mag_rate_hz default: the magnetometer's configured\n"
               "                       rate when it is slower than the part's data rate,\n"
               "                       e.g. 80 for the LIS3MDL at 104 Hz; else 0)\n");
    fprintf(f, "  --fixed-dt           dt = 1 / (the part's data rate) for every sample\n"
               "                       (default: from the sample times)\n");
    fprintf(f, "output:\n"
               "  -o, --output PORT    serial device, pty:LINK (a new pseudo-terminal, LINK\n"
               "                       a symlink to it), - for stdout (default: -) or a file\n"
               "                       (never one created in /dev: a device must exist)\n"
               "  --baud BAUD          baud rate of a serial device (default: 921600)\n"
               "  --no-raw             send no raw frames, orientation only\n"
               "  --raw-trace FILE     also write every sample read as a trace\n"
               "                       (docs/trace-format.md), replayable with qimu-replay\n"
               "  --status-interval S  seconds between status frames and log lines\n"
               "                       (default: 1)\n"
               "  --samples N          stop after N samples (default: 0: run until stopped)\n"
               "  --wait-stdin         start sampling after a line on stdin (so that a reader\n"
               "                       can open the port first)\n"
               "  -q, --quiet          no start and status lines (events are still logged)\n"
               "  --version            print the version and exit\n"
               "  -h, --help           show this help and exit\n"
               "\n"
               "examples:\n"
               "  " QIMUD_PROG " -b 1 -r 200 -o /dev/ttyUSB0    (stream to a serial port)\n"
               "  " QIMUD_PROG " -b /dev/i2c-1 -o pty:ttyQIMU --raw-trace rec.csv   (then:\n"
               "                       qimu monitor ttyQIMU)\n");
}

/* ---- options ------------------------------------------------------------------------------ */

typedef struct {
    const char *bus, *sensor, *gpio_chip, *output, *raw_trace;
    long gpio_line;
    uint8_t addr;
    float rate_hz, gyro_dps, accel_g, status_s;
    unsigned baud, retries, drdy_periods;
    unsigned long samples;
    int smbus, no_raw, quiet, wait_stdin, fixed_dt, addr_given;
    qimu_cli_filter fopt;
    qimu_cf_config_f32 cfg;
} options;

static const char *const VALUED[] = {"-b",
                                     "--bus",
                                     "-a",
                                     "--address",
                                     "-s",
                                     "--sensor",
                                     "-r",
                                     "--rate",
                                     "--gyro-range",
                                     "--accel-range",
                                     "--retries",
                                     "--gpio-chip",
                                     "--gpio-line",
                                     "--drdy-timeout",
                                     "-o",
                                     "--output",
                                     "--baud",
                                     "--raw-trace",
                                     "--status-interval",
                                     "--samples",
                                     "--filter",
                                     "--mode",
                                     "--frame",
                                     "--set",
                                     NULL};

static void parse_options(options *o, int argc, char **argv)
{
    memset(o, 0, sizeof *o);
    o->bus = "1";
    o->sensor = "auto";
    o->output = "-";
    o->gpio_line = -1;
    o->addr = 0x68;
    o->rate_hz = 100.0f;
    o->gyro_dps = 2000.0f;
    o->accel_g = 16.0f;
    o->status_s = 1.0f;
    o->baud = 921600;
    o->retries = 3;
    o->drdy_periods = 5;
    qimu_cli_filter_init(&o->fopt);
    qimu_cf_config_default_f32(&o->cfg);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
#define OPT(s, l) ((strcmp(a, s) == 0 || strcmp(a, l) == 0) && has_val)
#define LOPT(l)   (strcmp(a, l) == 0 && has_val)
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            qimu_cli_check_stdout();
            exit(0);
        } else if (strcmp(a, "--version") == 0) {
            printf(QIMUD_PROG " %s (%s)\n", QIMU_VERSION_STRING, qimu_drdy_library());
            qimu_cli_check_stdout();
            exit(0);
        } else if (qimu_cli_filter_option(&o->fopt, &o->cfg, argc, argv, &i)) {
            continue;
        } else if (OPT("-b", "--bus")) {
            o->bus = argv[++i];
        } else if (OPT("-a", "--address")) {
            o->addr = (uint8_t)qimu_cli_ulong(argv[++i], 0x03, 0x77, "--address");
            o->addr_given = 1;
        } else if (OPT("-s", "--sensor")) {
            o->sensor = argv[++i];
            if (strcmp(o->sensor, "auto") != 0 && qimu_sensor_driver_find(o->sensor) == NULL) {
                die("unknown sensor '%s' (see --help for the drivers)", o->sensor);
            }
        } else if (OPT("-r", "--rate")) {
            o->rate_hz = qimu_cli_float(argv[++i], "--rate");
            if (!(o->rate_hz >= 1.0f && o->rate_hz <= 8000.0f)) {
                die("--rate must be between 1 and 8000 Hz, got '%s'", argv[i]);
            }
        } else if (LOPT("--gyro-range")) {
            o->gyro_dps = qimu_cli_float(argv[++i], "--gyro-range");
            if (!(o->gyro_dps > 0.0f)) {
                die("--gyro-range must be positive, got '%s'", argv[i]);
            }
        } else if (LOPT("--accel-range")) {
            o->accel_g = qimu_cli_float(argv[++i], "--accel-range");
            if (!(o->accel_g > 0.0f)) {
                die("--accel-range must be positive, got '%s'", argv[i]);
            }
        } else if (strcmp(a, "--smbus") == 0) {
            o->smbus = 1;
        } else if (LOPT("--retries")) {
            o->retries = (unsigned)qimu_cli_ulong(argv[++i], 0, 100, "--retries");
        } else if (LOPT("--gpio-chip")) {
            o->gpio_chip = argv[++i];
        } else if (LOPT("--gpio-line")) {
            o->gpio_line = (long)qimu_cli_ulong(argv[++i], 0, 65535, "--gpio-line");
        } else if (LOPT("--drdy-timeout")) {
            o->drdy_periods = (unsigned)qimu_cli_ulong(argv[++i], 2, 100000, "--drdy-timeout");
        } else if (OPT("-o", "--output")) {
            o->output = argv[++i];
        } else if (LOPT("--baud")) {
            o->baud = (unsigned)qimu_cli_ulong(argv[++i], 1, 4000000, "--baud");
        } else if (strcmp(a, "--no-raw") == 0) {
            o->no_raw = 1;
        } else if (LOPT("--raw-trace")) {
            o->raw_trace = argv[++i];
        } else if (LOPT("--status-interval")) {
            o->status_s = qimu_cli_float(argv[++i], "--status-interval");
            if (!(o->status_s >= 0.01f && o->status_s <= 3600.0f)) {
                die("--status-interval must be between 0.01 and 3600 s, got '%s'", argv[i]);
            }
        } else if (LOPT("--samples")) {
            o->samples = qimu_cli_ulong(argv[++i], 0, 4000000000ul, "--samples");
        } else if (strcmp(a, "--fixed-dt") == 0) {
            o->fixed_dt = 1;
        } else if (strcmp(a, "--wait-stdin") == 0) {
            o->wait_stdin = 1;
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
        } else if (a[0] == '-') {
            qimu_cli_bad_option(a, has_val, VALUED);
        } else {
            die("unexpected argument '%s' (see --help)", a);
        }
#undef OPT
#undef LOPT
    }
    if ((o->gpio_chip == NULL) != (o->gpio_line < 0)) {
        die("%s", "--gpio-chip and --gpio-line go together");
    }
}

/* ---- time and signals ---------------------------------------------------------------------- */

static volatile sig_atomic_t stop_signal;
/* Written by the handler: a write blocked on a full output wakes up on it (serial_out.h). */
static int wake_pipe[2] = {-1, -1};

static void on_signal(int sig)
{
    int e = errno;
    stop_signal = sig;
    if (wake_pipe[1] >= 0) {
        (void)!write(wake_pipe[1], "", 1);
    }
    errno = e;
}

static uint64_t now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

/* Sleep until the absolute CLOCK_MONOTONIC time t_ns; 0, or -1 when a signal came. */
static int sleep_until(uint64_t t_ns)
{
    struct timespec t = {(time_t)(t_ns / 1000000000u), (long)(t_ns % 1000000000u)};
    return clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL) == 0 ? 0 : -1;
}

/* ---- the daemon ---------------------------------------------------------------------------- */

typedef struct {
    options o;
    qimu_i2c_dev i2c;
    qimu_bus bus;
    qimu_sensor dev;
    qimu_sensor_config scfg;
    qimu_drdy drdy;
    int have_line;    /* a data-ready line is configured and open */
    int line_stuck;   /* the line missed --drdy-timeout periods: polling meanwhile */
    int status_stuck; /* polling: no data ready for --drdy-timeout periods */
    char tried[64];   /* the addresses probed, for the error message */
    int resync;       /* the part was re-configured: the next gap is the outage, not loss */
    uint64_t last_ready_ns;
    int sensor_ok;    /* probed and configured */
    int fails_in_row; /* consecutive failed sample reads */
    uint64_t period_ns;
    uint64_t next_poll_ns;
    qimu_stream st;
    FILE *trace;
    qimu_filter_run filt;
    qimu_filter_out fo;
    /* sample bookkeeping */
    uint64_t t0_ns, t_prev_ns;
    unsigned long samples;
    uint32_t lost, read_errors, sensor_lost, reconfigured, drdy_stuck, not_ready, stale_edges;
    uint32_t accel_rejected, mag_rejected;
    unsigned long samples_at_status;
    uint64_t t_at_status_ns;
    double rate_measured_hz;
    char fatal[300]; /* why the daemon stops with an error (an output it cannot write), or "" */
} daemon_state;

/* Record the first fatal error; the main loop then stops. */
static void fatal_errno(daemon_state *d, const char *what, const char *name, int e)
{
    if (d->fatal[0] == '\0') {
        snprintf(d->fatal, sizeof d->fatal, "cannot write %s%s: %s", what, name, strerror(e));
    }
}

/* After a frame was sent (rc of qimu_stream_*): a full serial output drops the frame (counted
 * in write_errors, the status frame's dropped_frames), SIGINT/SIGTERM end a wait for room;
 * any other failure (a full disk, a closed pipe, a device gone) is fatal. */
static void frame_sent(daemon_state *d, int rc)
{
    int e = errno;
    if (rc != 0 && e != EAGAIN && e != EWOULDBLOCK && !(e == EINTR && stop_signal)) {
        fatal_errno(d, "to ", strcmp(d->o.output, "-") == 0 ? "stdout" : d->o.output, e);
    }
}

/* After writing to the --raw-trace file. */
static void trace_written(daemon_state *d)
{
    if (ferror(d->trace)) {
        fatal_errno(d, "the raw trace ", d->o.raw_trace, errno != 0 ? errno : EIO);
    }
}

/* A log line on stderr: events always, the start and status lines (routine) not with -q. */
static void logf_(const daemon_state *d, int routine, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void logf_(const daemon_state *d, int routine, const char *fmt, ...)
{
    if (routine && d->o.quiet) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, QIMUD_PROG ": ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* Probe the part at one address and apply the configuration: QIMU_SENSOR_OK or the error. */
static int sensor_setup_at(daemon_state *d, uint8_t addr)
{
    const qimu_sensor_driver *drv =
        strcmp(d->o.sensor, "auto") == 0 ? NULL : qimu_sensor_driver_find(d->o.sensor);
    int rc = qimu_sensor_init(&d->dev, &d->bus, addr, drv);
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_probe(&d->dev);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = qimu_sensor_configure(&d->dev, &d->scfg);
    }
    d->sensor_ok = rc == QIMU_SENSOR_OK;
    return rc;
}

/* Without --address, the addresses the chosen part (or any part) answers at, in driver order;
 * once found, the part is only ever looked for at its address. */
static int sensor_setup(daemon_state *d)
{
    if (d->o.addr_given) {
        return sensor_setup_at(d, d->o.addr);
    }
    uint8_t tried[16];
    size_t n = 0;
    int rc = QIMU_BUS_ERR_NACK;
    for (size_t i = 0; qimu_sensor_drivers[i] != NULL; i++) {
        const qimu_sensor_driver *drv = qimu_sensor_drivers[i];
        if (strcmp(d->o.sensor, "auto") != 0 && drv != qimu_sensor_driver_find(d->o.sensor)) {
            continue;
        }
        for (size_t k = 0; k < 2; k++) {
            int seen = 0;
            for (size_t j = 0; j < n; j++) {
                seen |= tried[j] == drv->addr[k];
            }
            if (seen || n == sizeof tried) {
                continue;
            }
            tried[n++] = drv->addr[k];
            size_t len = strlen(d->tried);
            snprintf(d->tried + len, sizeof d->tried - len, "%s0x%02x", len > 0 ? ", " : "",
                     drv->addr[k]);
            rc = sensor_setup_at(d, drv->addr[k]);
            /* Another answer than "nobody there" is this address's part: keep its error. */
            if (rc != QIMU_BUS_ERR_NACK) {
                d->o.addr = drv->addr[k];
                d->o.addr_given = rc == QIMU_SENSOR_OK;
                return rc;
            }
        }
    }
    return rc;
}

static void write_trace_header(daemon_state *d)
{
    fprintf(d->trace,
            "# qimu-trace 1\n"
            "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth\n"
            "# earth_frame: %s\n"
            "# sensor_frame: axes of the %s as marked on the package\n"
            "# rate_hz: %.6g\n"
            "# gyr_range_rad_s: %.9g\n"
            "# acc_range_m_s2: %.9g\n"
            "# source: recorded\n"
            "# device: %s address 0x%02x\n"
            "# sensor: %s\n",
            d->o.cfg.earth_frame == QIMU_EARTH_NED   ? "NED"
            : d->o.cfg.earth_frame == QIMU_EARTH_NWU ? "NWU"
                                                     : "ENU",
            d->dev.drv->description, (double)d->dev.config.odr_hz,
            (double)d->o.cfg.gyro_range_rad_s, (double)d->o.accel_g * 9.80665, d->i2c.path,
            d->o.addr, d->dev.drv->name);
    if (d->o.cfg.mag_rate_hz > 0.0f) {
        /* The rate the filter was given, so that qimu-replay gives it the same. */
        fprintf(d->trace, "# mag_rate_hz: %.9g\n", (double)d->o.cfg.mag_rate_hz);
    }
    fputs("t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n", d->trace);
}

/* The trace holds the floats exactly as the filter got them (%.9g round-trips a float). */
static void write_trace_row(daemon_state *d, double t_s, const qimu_sensor_sample *s)
{
    fprintf(d->trace, "%.9f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", t_s, (double)s->gyro_rad_s[0],
            (double)s->gyro_rad_s[1], (double)s->gyro_rad_s[2], (double)s->accel_m_s2[0],
            (double)s->accel_m_s2[1], (double)s->accel_m_s2[2]);
    if (s->has_mag) {
        fprintf(d->trace, ",%.9g,%.9g,%.9g", (double)s->mag_ut[0], (double)s->mag_ut[1],
                (double)s->mag_ut[2]);
    } else {
        fputs(",,,", d->trace);
    }
    fputs(",,,,,0,0,0\n", d->trace);
}

static void status_report(daemon_state *d, uint64_t t_ns)
{
    double span_s = (double)(t_ns - d->t_at_status_ns) * 1e-9;
    if (span_s > 0.0) {
        d->rate_measured_hz = (double)(d->samples - d->samples_at_status) / span_s;
    }
    d->samples_at_status = d->samples;
    d->t_at_status_ns = t_ns;
    const qimu_i2c_counters *c = &d->i2c.c;
    qimu_wire_status s;
    memset(&s, 0, sizeof s);
    s.sample_rate_mhz = (uint32_t)lrint(d->rate_measured_hz * 1000.0);
    s.accel_rejected = d->accel_rejected;
    s.mag_rejected = d->mag_rejected;
    s.invalid_samples = d->fo.skipped.samples;
    s.bus_errors = qimu_i2c_errors(c);
    s.dropped_frames = d->st.write_errors;
    uint32_t t_us = d->samples > 0 && t_ns > d->t0_ns ? (uint32_t)((t_ns - d->t0_ns) / 1000u) : 0u;
    frame_sent(d, qimu_stream_status(&d->st, t_us, d->fo.bias_rad_s, &s));
    const char *drdy = d->status_stuck ? "no-data"
                       : !d->have_line ? "polled"
                       : d->line_stuck ? "stuck(polling)"
                                       : "line";
    logf_(d, 1,
          "status: samples %lu rate %.1f Hz lost %u | i2c ok %u failed %u retries %u eio %u "
          "nack %u timeout %u again %u short %u other %u | sensor %s lost %u reconfigured %u "
          "read-errors %u | "
          "drdy %s edges %u stale %u stuck %u not-ready %u | frames dropped %u",
          d->samples, d->rate_measured_hz, d->lost, c->transfers, c->failed, c->retries, c->eio,
          c->nack, c->timeout, c->again, c->short_reads, c->other, d->sensor_ok ? "ok" : "absent",
          d->sensor_lost, d->reconfigured, d->read_errors, drdy, d->drdy.edges, d->stale_edges,
          d->drdy_stuck, d->not_ready, d->st.write_errors);
}

/* One sample read at kernel time ts_ns: filter, frames, trace. */
static void handle_sample(daemon_state *d, uint64_t ts_ns, const qimu_sensor_sample *s)
{
    int first = d->samples == 0;
    if (first) {
        d->t0_ns = ts_ns;
        d->t_at_status_ns = ts_ns;
    } else if (d->resync) {
        d->resync = 0;
    } else if (ts_ns > d->t_prev_ns) {
        /* Samples missed between two reads: the gap in whole sample periods, less one. */
        double periods = (double)(ts_ns - d->t_prev_ns) / (double)d->period_ns;
        long missing = lround(periods) - 1;
        d->lost += missing > 0 ? (uint32_t)missing : 0u;
    }
    double t_s = (double)(ts_ns - d->t0_ns) * 1e-9;
    double t_prev_s = first ? 0.0 : (double)(d->t_prev_ns - d->t0_ns) * 1e-9;
    d->t_prev_ns = ts_ns;
    d->samples++;

    qimu_vec3_f32 g = {s->gyro_rad_s[0], s->gyro_rad_s[1], s->gyro_rad_s[2]};
    qimu_vec3_f32 a = {s->accel_m_s2[0], s->accel_m_s2[1], s->accel_m_s2[2]};
    qimu_vec3_f32 m = {s->mag_ut[0], s->mag_ut[1], s->mag_ut[2]};
    const qimu_vec3_f32 *mp = d->o.fopt.use_mag && s->has_mag ? &m : NULL;
    /* The same dt as qimu-replay computes from the column t of the trace written below. */
    qimu_filter_run_update(&d->filt, &g, &a, mp, first || d->o.fixed_dt, (float)(t_s - t_prev_s),
                           &d->fo);
    d->accel_rejected += (d->fo.flags & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    d->mag_rejected += (d->fo.flags & QIMU_CF_FLAG_MAG_REJECTED) != 0;

    uint32_t t_us = (uint32_t)((ts_ns - d->t0_ns) / 1000u);
    if (!d->o.no_raw) {
        qimu_wire_raw raw;
        memset(&raw, 0, sizeof raw);
        double gs = (double)d->dev.gyro_rad_s_per_lsb, as = (double)d->dev.accel_m_s2_per_lsb;
        for (int i = 0; i < 3; i++) {
            raw.gyro[i] = qimu_stream_to_lsb((double)s->gyro_rad_s[i], gs);
            raw.accel[i] = qimu_stream_to_lsb((double)s->accel_m_s2[i], as);
        }
        raw.gyro_scale_rad_s = (float)gs;
        raw.accel_scale_m_s2 = (float)as;
        raw.flags = 0;
        if (s->has_mag && d->dev.mag_ut_per_lsb > 0.0f) {
            double ms = (double)d->dev.mag_ut_per_lsb;
            for (int i = 0; i < 3; i++) {
                raw.mag[i] = qimu_stream_to_lsb((double)s->mag_ut[i], ms);
            }
            raw.mag_scale_ut = (float)ms;
            raw.flags = QIMU_WIRE_RFLAG_MAG_VALID;
        }
        frame_sent(d, qimu_stream_raw(&d->st, t_us, &raw));
    }
    frame_sent(d, qimu_stream_orientation(&d->st, t_us, d->fo.q, d->fo.flags, mp != NULL));
    if (d->trace != NULL) {
        write_trace_row(d, t_s, s);
        trace_written(d);
    }
}

/* Read one sample after data-ready; count failures; after a few in a row the sensor is lost. */
static void read_sample(daemon_state *d, uint64_t ts_ns)
{
    qimu_sensor_sample s;
    int rc = qimu_sensor_read(&d->dev, &s);
    if (rc == QIMU_SENSOR_OK) {
        d->fails_in_row = 0;
        handle_sample(d, ts_ns, &s);
        return;
    }
    d->read_errors++;
    if (++d->fails_in_row >= 3) {
        d->sensor_ok = 0;
        d->sensor_lost++;
        logf_(d, 0, "sensor lost at 0x%02x on %s: %s; re-probing", d->o.addr, d->i2c.path,
              qimu_sensor_strerror(rc));
    }
}

/* Sensor absent: try again every 100 ms (or at once after a signal). */
static void recover_sensor(daemon_state *d)
{
    uint64_t t = now_ns();
    if (sleep_until(t + 100000000u) != 0 || stop_signal) {
        return;
    }
    if (d->i2c.last_errno == ENODEV || d->i2c.last_errno == EBADF || d->i2c.fd < 0) {
        char err[256];
        if (qimu_i2c_reopen(&d->i2c, err, sizeof err) != 0) {
            return;
        }
    }
    if (sensor_setup(d) == QIMU_SENSOR_OK) {
        d->fails_in_row = 0;
        d->reconfigured++;
        d->resync = 1;
        d->last_ready_ns = now_ns();
        d->next_poll_ns = now_ns();
        logf_(d, 0, "sensor %s back at 0x%02x: re-configured (%.6g Hz)", d->dev.drv->name,
              d->o.addr, (double)d->dev.config.odr_hz);
    }
}

/* The sample of an edge; an edge no newer than the last sample (it came while polling, which
 * already read that sample) is dropped. */
static void edge_sample(daemon_state *d, uint64_t ts)
{
    uint64_t newer;
    while (qimu_drdy_wait(&d->drdy, 0, &newer) == 1) {
        ts = newer; /* queued edges: we are late; the registers hold the newest sample */
    }
    if (d->samples > 0 && ts <= d->t_prev_ns) {
        d->stale_edges++;
        return;
    }
    read_sample(d, ts);
}

/* The line's chip went away (or another error): poll the sensor from now on. */
static void line_failed(daemon_state *d)
{
    logf_(d, 0, "data-ready line %s:%u failed: %s; polling the sensor from now on",
          d->drdy.chip_name, d->drdy.offset, strerror(errno));
    qimu_drdy_close(&d->drdy);
    d->have_line = 0;
    d->line_stuck = 0;
    d->next_poll_ns = now_ns();
}

/* Polling: ask the status register at the data rate, then a few times more within a period. */
static void poll_once(daemon_state *d)
{
    if (d->have_line) {
        /* Meanwhile listen to the stuck line: an edge means it toggles again. */
        uint64_t t = now_ns();
        int64_t left = d->next_poll_ns > t ? (int64_t)(d->next_poll_ns - t) : 0;
        uint64_t ts;
        int rc = qimu_drdy_wait(&d->drdy, left, &ts);
        if (rc == 1) {
            d->line_stuck = 0;
            d->status_stuck = 0;
            d->last_ready_ns = ts;
            logf_(d, 0, "data-ready line %s:%u toggles again: edge timing", d->drdy.chip_name,
                  d->drdy.offset);
            edge_sample(d, ts);
            return;
        }
        if (rc < 0) {
            if (errno != EINTR) {
                line_failed(d);
            }
            return;
        }
    } else if (sleep_until(d->next_poll_ns) != 0) {
        return;
    }
    int rc = qimu_sensor_data_ready(&d->dev);
    if (rc == QIMU_SENSOR_OK) {
        uint64_t ts = now_ns();
        d->last_ready_ns = ts;
        if (d->status_stuck) {
            d->status_stuck = 0;
            logf_(d, 0, "%s", "data ready again");
        }
        /* Look again a little before the next sample is due, then every 1/8 period until it
         * is there: the polls lock to the sensor's own clock instead of drifting behind it. */
        d->next_poll_ns = ts + d->period_ns - d->period_ns / 8u;
        read_sample(d, ts);
    } else if (rc == QIMU_SENSOR_ERR_NO_DATA) {
        uint64_t t = now_ns();
        d->not_ready++;
        d->next_poll_ns = t + d->period_ns / 8u;
        if (!d->status_stuck && t - d->last_ready_ns > d->period_ns * d->o.drdy_periods) {
            d->status_stuck = 1;
            d->drdy_stuck++;
            logf_(d, 0,
                  "no data ready for %u sample periods: the sensor's data-ready status is "
                  "stuck; still polling",
                  d->o.drdy_periods);
        }
    } else {
        d->read_errors++;
        d->next_poll_ns = now_ns() + d->period_ns / 8u;
        if (++d->fails_in_row >= 3) {
            d->sensor_ok = 0;
            d->sensor_lost++;
            logf_(d, 0, "sensor lost at 0x%02x on %s: %s; re-probing", d->o.addr, d->i2c.path,
                  qimu_sensor_strerror(rc));
        }
    }
}

/* Edge timing: wait for the next rising edge for at most --drdy-timeout periods. */
static void wait_edge(daemon_state *d)
{
    uint64_t ts;
    int rc = qimu_drdy_wait(&d->drdy, (int64_t)(d->period_ns * d->o.drdy_periods), &ts);
    if (rc == 1) {
        d->last_ready_ns = ts;
        edge_sample(d, ts);
    } else if (rc == 0) {
        d->line_stuck = 1;
        d->drdy_stuck++;
        d->next_poll_ns = now_ns();
        logf_(d, 0, "data-ready line %s:%u: no edge for %u sample periods; polling the sensor",
              d->drdy.chip_name, d->drdy.offset, d->o.drdy_periods);
    } else if (errno != EINTR) {
        line_failed(d);
    }
}

int main(int argc, char **argv)
{
    static daemon_state d;
    qimu_cli_set_prog(QIMUD_PROG);
    parse_options(&d.o, argc, argv);
    options *o = &d.o;

    if (pipe2(wake_pipe, O_CLOEXEC | O_NONBLOCK) != 0) {
        die("cannot create a pipe: %s", strerror(errno));
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: blocking waits return at once */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    o->cfg.sample_rate_hz = o->rate_hz;
    if (!o->fopt.range_given) {
        o->cfg.gyro_range_rad_s = o->gyro_dps * 0.017453292519943295f;
    }
    if (qimu_filter_run_init(&d.filt, &o->cfg, o->fopt.use_q30) != 0) {
        die("%s", "the filter configuration is out of range (see qimu/cf_f32.h)");
    }
    char err[256];
    if (qimu_i2c_open(&d.i2c, o->bus, o->smbus, err, sizeof err) != 0) {
        if (access(d.i2c.path, F_OK) != 0 && errno == ENOENT) {
            /* The default bus, or a wrong one: say how to choose. */
            size_t n = strlen(err);
            snprintf(err + n, sizeof err - n,
                     " (choose the adapter with --bus; the i2c-dev module makes /dev/i2c-N)");
        }
        die("%s", err);
    }
    d.i2c.max_retries = o->retries;
    d.bus = qimu_i2c_bus(&d.i2c);
    qimu_sensor_config_default(&d.scfg);
    d.scfg.odr_hz = o->rate_hz;
    d.scfg.gyro_fs_dps = o->gyro_dps;
    d.scfg.accel_fs_g = o->accel_g;
    d.scfg.drdy_int = o->gpio_chip != NULL;
    if (o->gpio_chip != NULL) {
        if (qimu_drdy_open(&d.drdy, o->gpio_chip, (unsigned)o->gpio_line, err, sizeof err) != 0) {
            die("%s", err);
        }
        d.have_line = 1;
    }
    int rc = sensor_setup(&d);
    if (rc != QIMU_SENSOR_OK) {
        char msg[200];
        if (d.dev.probed) {
            snprintf(msg, sizeof msg,
                     "cannot configure the %s at 0x%02x on %s for %g Hz, %g deg/s, %g g: %s",
                     d.dev.drv->name, o->addr, d.i2c.path, (double)o->rate_hz, (double)o->gyro_dps,
                     (double)o->accel_g, qimu_sensor_strerror(rc));
        } else {
            char at[80];
            snprintf(at, sizeof at, "0x%02x", o->addr);
            snprintf(msg, sizeof msg, "no %s sensor at %s on %s: %s",
                     strcmp(o->sensor, "auto") == 0 ? "supported" : o->sensor,
                     o->addr_given || d.tried[0] == '\0' ? at : d.tried, d.i2c.path,
                     qimu_sensor_strerror(rc));
        }
        die("%s", msg);
    }
    d.period_ns = (uint64_t)llround(1e9 / (double)d.dev.config.odr_hz);

    o->cfg.sample_rate_hz = d.dev.config.odr_hz; /* the rate the part runs at */
    if (!o->fopt.mag_rate_given) {
        /* A magnetometer slower than the gyro: each reading's heading correction spans its
         * own interval (qimu/cf_f32.h mag_rate_hz), not one gyro sample's. */
        o->cfg.mag_rate_hz = d.dev.mag_rate_hz;
    }
    if (qimu_filter_run_init(&d.filt, &o->cfg, o->fopt.use_q30) != 0) {
        die("%s", "the filter configuration is out of range (see qimu/cf_f32.h)");
    }
    if (qimu_stream_open(&d.st, o->output, o->baud, 1, err, sizeof err) != 0) {
        die("%s", err);
    }
    /* A serial reader that stalls costs frames (counted), never samples. A pipe or a file gets
     * every frame, waiting for room, but never past SIGINT/SIGTERM. */
    int drop_when_full = isatty(d.st.out.fd) || d.st.out.pty_slave >= 0;
    if (qimu_out_nonblocking(&d.st.out, drop_when_full ? -1 : wake_pipe[0]) != 0) {
        die("cannot set up the output: %s", strerror(errno));
    }
    if (o->raw_trace != NULL) {
        d.trace = fopen(o->raw_trace, "w");
        if (d.trace == NULL) {
            char msg[160];
            snprintf(msg, sizeof msg, "cannot write '%%s': %s", strerror(errno));
            die(msg, o->raw_trace);
        }
        write_trace_header(&d);
        trace_written(&d);
    }
    if (o->wait_stdin) {
        char line[16];
        if (fgets(line, sizeof line, stdin) == NULL && !stop_signal) {
            die("%s", "--wait-stdin: stdin closed before the start line");
        }
    }
    frame_sent(&d, qimu_stream_device_info(
                       &d.st, 0, (double)d.dev.config.odr_hz, o->cfg.earth_frame,
                       o->fopt.use_q30 ? QIMU_WIRE_CORE_Q30 : QIMU_WIRE_CORE_F32, d.dev.drv->name));
    char mag_rate[48] = "";
    if (o->cfg.mag_rate_hz > 0.0f) {
        snprintf(mag_rate, sizeof mag_rate, ", mag_rate_hz %.6g", (double)o->cfg.mag_rate_hz);
    }
    logf_(&d, 1,
          "%s at 0x%02x on %s (%s), %.6g Hz, gyro %.6g deg/s, accel %.6g g, data ready: %s%s%s",
          d.dev.drv->description, o->addr, d.i2c.path, qimu_i2c_mode_name(d.i2c.mode),
          (double)d.dev.config.odr_hz, (double)o->gyro_dps, (double)o->accel_g,
          d.have_line ? "edges on " : "polled", d.have_line ? d.drdy.chip_name : "", mag_rate);

    d.next_poll_ns = now_ns();
    d.last_ready_ns = d.next_poll_ns;
    uint64_t status_ns = (uint64_t)llround((double)o->status_s * 1e9);
    uint64_t next_status_ns = now_ns() + status_ns;
    d.t_at_status_ns = now_ns();
    while (!stop_signal && d.fatal[0] == '\0' && (o->samples == 0 || d.samples < o->samples)) {
        if (!d.sensor_ok) {
            recover_sensor(&d);
        } else if (d.have_line && !d.line_stuck) {
            wait_edge(&d);
        } else {
            poll_once(&d);
        }
        uint64_t t = now_ns();
        if (t >= next_status_ns) {
            status_report(&d, t);
            next_status_ns += status_ns;
            if (next_status_ns <= t) {
                next_status_ns = t + status_ns;
            }
        }
    }
    if (d.fatal[0] == '\0') {
        status_report(&d, now_ns());
    }
    if (stop_signal) {
        logf_(&d, 0, "stopped by %s after %lu samples",
              stop_signal == SIGINT ? "SIGINT" : "SIGTERM", d.samples);
    }
    if (d.trace != NULL && fclose(d.trace) != 0) {
        fatal_errno(&d, "the raw trace ", o->raw_trace, errno);
    }
    int bad = d.fatal[0] != '\0';
    if (bad) {
        fprintf(stderr, QIMUD_PROG ": error: %s\n", d.fatal);
    }
    qimu_stream_close(&d.st, 1000);
    if (d.have_line) {
        qimu_drdy_close(&d.drdy);
    }
    qimu_i2c_close(&d.i2c);
    return bad;
}
