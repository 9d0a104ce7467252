/* SPDX-License-Identifier: MIT */
/*
 * qimud: the Linux daemon. Reads an I2C IMU through i2c-dev, times each sample by the kernel
 * timestamp of its data-ready edge (libgpiod) or polls the part's data-ready status, runs the
 * filter and streams wire frames (docs/wire-protocol.md) to a serial device, a pty or stdout.
 * Survives bus errors (retried and counted), a data-ready line that stops toggling (falls back
 * to polling) and a sensor that goes away (re-probed and re-configured when it answers again).
 *
 * This file starts and stops the daemon: the options are qimud_options.c, the sensor loop is
 * qimud_loop.c, the --raw-trace format is written by ports/host/trace_csv.c.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "qimu/wire.h"
#include "qimud_loop.h"
#include "trace_csv.h"

#define die qimu_cli_die

/* ---- signals -------------------------------------------------------------------------------- */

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

static void catch_signals(void)
{
    if (pipe2(wake_pipe, O_CLOEXEC | O_NONBLOCK) != 0) {
        die("cannot create a pipe: %s", strerror(errno));
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: blocking waits return at once */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
}

/* ---- start ---------------------------------------------------------------------------------- */

static void open_bus(qimud_state *d)
{
    char err[256];
    if (qimu_i2c_open(&d->i2c, d->o.bus, d->o.smbus, err, sizeof err) != 0) {
        if (access(d->i2c.path, F_OK) != 0 && errno == ENOENT) {
            /* The default bus, or a wrong one: say how to choose. */
            size_t n = strlen(err);
            snprintf(err + n, sizeof err - n,
                     " (choose the adapter with --bus; the i2c-dev module makes /dev/i2c-N)");
        }
        die("%s", err);
    }
    d->i2c.max_retries = d->o.retries;
    d->bus = qimu_i2c_bus(&d->i2c);
}

/* Why the part could not be set up (rc), with what was asked of it. */
static void sensor_failed(const qimud_state *d, int rc) __attribute__((noreturn));
static void sensor_failed(const qimud_state *d, int rc)
{
    const qimud_options *o = &d->o;
    char msg[200];
    if (d->dev.probed) {
        snprintf(msg, sizeof msg,
                 "cannot configure the %s at 0x%02x on %s for %g Hz, %g deg/s, %g g: %s",
                 d->dev.drv->name, o->addr, d->i2c.path, (double)o->rate_hz,
                 (double)o->gyro_range_dps, (double)o->accel_range_g, qimu_sensor_strerror(rc));
    } else {
        char at[80];
        snprintf(at, sizeof at, "0x%02x", o->addr);
        snprintf(msg, sizeof msg, "no %s sensor at %s on %s: %s",
                 strcmp(o->sensor, "auto") == 0 ? "supported" : o->sensor,
                 o->addr_given || d->tried[0] == '\0' ? at : d->tried, d->i2c.path,
                 qimu_sensor_strerror(rc));
    }
    die("%s", msg);
}

/* The data-ready line (with --gpio-chip), then the part: probed and configured. */
static void start_sensor(qimud_state *d)
{
    const qimud_options *o = &d->o;
    qimu_sensor_config_default(&d->scfg);
    d->scfg.odr_hz = o->rate_hz;
    d->scfg.gyro_range_dps = o->gyro_range_dps;
    d->scfg.accel_range_g = o->accel_range_g;
    d->scfg.drdy_int = o->gpio_chip != NULL;
    if (o->gpio_chip != NULL) {
        char err[256];
        if (qimu_drdy_open(&d->drdy, o->gpio_chip, (unsigned)o->gpio_line, err, sizeof err) != 0) {
            die("%s", err);
        }
        d->have_line = 1;
    }
    int rc = qimud_sensor_setup(d);
    if (rc != QIMU_SENSOR_OK) {
        sensor_failed(d, rc);
    }
    d->period_ns = (uint64_t)llround(1e9 / (double)d->dev.config.odr_hz);
}

/* The filter, once: at the rate the part runs at, its gyro range and magnetometer rate. */
static void start_filter(qimud_state *d)
{
    const qimu_sensor_config *c = &d->dev.config;
    qimud_filter_config(&d->o, c->odr_hz, c->gyro_range_dps, d->dev.mag_rate_hz, &d->cfg);
    if (qimu_filter_run_init(&d->filt, &d->cfg, d->o.fopt.use_q30) != 0) {
        die("%s", "the filter configuration is out of range (see qimu/cf_f32.h)");
    }
}

static void open_output(qimud_state *d)
{
    char err[256];
    if (qimu_stream_open(&d->st, d->o.output, d->o.baud, 1, err, sizeof err) != 0) {
        die("%s", err);
    }
    /* A serial reader that stalls costs frames (counted), never samples. A pipe or a file gets
     * every frame, waiting for room, but never past SIGINT/SIGTERM. */
    int drop_when_full = isatty(d->st.out.fd) || d->st.out.pty_slave >= 0;
    if (qimu_out_nonblocking(&d->st.out, drop_when_full ? -1 : wake_pipe[0]) != 0) {
        die("cannot set up the output: %s", strerror(errno));
    }
}

static const char *frame_name(qimu_earth_frame frame)
{
    return frame == QIMU_EARTH_NED ? "NED" : frame == QIMU_EARTH_NWU ? "NWU" : "ENU";
}

/* --raw-trace: the header of a recorded trace of this part. */
static void open_raw_trace(qimud_state *d)
{
    const qimud_options *o = &d->o;
    d->trace = fopen(o->raw_trace, "w");
    if (d->trace == NULL) {
        char msg[160];
        snprintf(msg, sizeof msg, "cannot write '%%s': %s", strerror(errno));
        die(msg, o->raw_trace);
    }
    FILE *f = d->trace;
    double accel_range_m_s2 = (double)d->dev.config.accel_range_g * QIMUD_M_S2_PER_G;
    int rc = qimu_trace_write_start(f);
    rc |= qimu_trace_write_meta(f, "earth_frame", "%s", frame_name(d->cfg.earth_frame));
    rc |= qimu_trace_write_meta(f, "sensor_frame", "axes of the %s as marked on the package",
                                d->dev.drv->description);
    rc |= qimu_trace_write_meta(f, "rate_hz", "%.6g", (double)d->dev.config.odr_hz);
    /* The range the filter was given (--set gyro_range_rad_s too), so that qimu-replay gives
     * it the same. */
    rc |= qimu_trace_write_meta(f, "gyr_range_rad_s", "%.9g", (double)d->cfg.gyro_range_rad_s);
    rc |= qimu_trace_write_meta(f, "acc_range_m_s2", "%.9g", accel_range_m_s2);
    rc |= qimu_trace_write_meta(f, "source", "%s", "recorded");
    rc |= qimu_trace_write_meta(f, "device", "%s address 0x%02x", d->i2c.path, o->addr);
    rc |= qimu_trace_write_meta(f, "sensor", "%s", d->dev.drv->name);
    if (d->cfg.mag_rate_hz > 0.0f) {
        /* The rate the filter was given, so that qimu-replay gives it the same. */
        rc |= qimu_trace_write_meta(f, "mag_rate_hz", "%.9g", (double)d->cfg.mag_rate_hz);
    }
    rc |= qimu_trace_write_columns(f);
    qimud_trace_written(d, rc);
}

/* The device info frame and the start line. */
static void announce(qimud_state *d)
{
    const qimud_options *o = &d->o;
    const qimu_sensor_config *c = &d->dev.config;
    qimu_stream_set_internals_rate(&d->st, (double)c->odr_hz);
    qimud_frame_sent(
        d, qimu_stream_device_info(&d->st, 0, (double)c->odr_hz, d->cfg.earth_frame,
                                   o->fopt.use_q30 ? QIMU_WIRE_CORE_Q30 : QIMU_WIRE_CORE_F32,
                                   d->dev.drv->name));
    char mag_rate[48] = "";
    if (d->cfg.mag_rate_hz > 0.0f) {
        snprintf(mag_rate, sizeof mag_rate, ", mag_rate_hz %.6g", (double)d->cfg.mag_rate_hz);
    }
    qimud_log(d, 1,
              "%s at 0x%02x on %s (%s), %.6g Hz, gyro %.6g deg/s, accel %.6g g, data ready: "
              "%s%s%s",
              d->dev.drv->description, o->addr, d->i2c.path, qimu_i2c_mode_name(d->i2c.mode),
              (double)c->odr_hz, (double)c->gyro_range_dps, (double)c->accel_range_g,
              d->have_line ? "edges on " : "polled", d->have_line ? d->drdy.chip_name : "",
              mag_rate);
}

/* ---- stop ----------------------------------------------------------------------------------- */

/* Close everything; 1 when the daemon stopped with an error, else 0. */
static int finish(qimud_state *d)
{
    if (stop_signal) {
        qimud_log(d, 0, "stopped by %s after %lu samples",
                  stop_signal == SIGINT ? "SIGINT" : "SIGTERM", d->samples);
    }
    if (d->trace != NULL && fclose(d->trace) != 0) {
        qimud_fatal_errno(d, "the raw trace ", d->o.raw_trace, errno);
    }
    int bad = d->fatal[0] != '\0';
    if (bad) {
        fprintf(stderr, QIMUD_PROG ": error: %s\n", d->fatal);
    }
    qimu_stream_close(&d->st, 1000);
    if (d->have_line) {
        qimu_drdy_close(&d->drdy);
    }
    qimu_i2c_close(&d->i2c);
    return bad;
}

int main(int argc, char **argv)
{
    static qimud_state d;
    qimu_cli_set_prog(QIMUD_PROG);
    qimud_parse_options(&d.o, argc, argv);
    d.stop = &stop_signal;
    catch_signals();
    open_bus(&d);
    start_sensor(&d);
    start_filter(&d);
    open_output(&d);
    if (d.o.raw_trace != NULL) {
        open_raw_trace(&d);
    }
    if (d.o.wait_stdin) {
        char line[16];
        if (fgets(line, sizeof line, stdin) == NULL && !stop_signal) {
            die("%s", "--wait-stdin: stdin closed before the start line");
        }
    }
    announce(&d);
    qimud_run(&d);
    return finish(&d);
}
