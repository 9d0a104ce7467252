/* SPDX-License-Identifier: MIT */
/* qimud's sensor loop: qimud_loop.h. */
#define _GNU_SOURCE
#include "qimud_loop.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <string.h>
#include <time.h>

#include "qimu/wire.h"
#include "trace_csv.h"

/* ---- time, log, errors ---------------------------------------------------------------------- */

uint64_t qimud_now_ns(void)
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

void qimud_log(const qimud_state *d, int routine, const char *fmt, ...)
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

void qimud_fatal_errno(qimud_state *d, const char *what, const char *name, int e)
{
    if (d->fatal[0] == '\0') {
        snprintf(d->fatal, sizeof d->fatal, "cannot write %s%s: %s", what, name, strerror(e));
    }
}

/* The frame counts in write_errors (the status frame's dropped_frames) when it was dropped;
 * any other failure (a full disk, a closed pipe, a device gone) is fatal. */
void qimud_frame_sent(qimud_state *d, int rc)
{
    int e = errno;
    if (rc != 0 && e != EAGAIN && e != EWOULDBLOCK && !(e == EINTR && *d->stop)) {
        qimud_fatal_errno(d, "to ", strcmp(d->o.output, "-") == 0 ? "stdout" : d->o.output, e);
    }
}

void qimud_trace_written(qimud_state *d, int rc)
{
    if (rc != 0) {
        qimud_fatal_errno(d, "the raw trace ", d->o.raw_trace, errno != 0 ? errno : EIO);
    }
}

/* ---- the part ------------------------------------------------------------------------------- */

/* Probe the part at one address and apply the configuration: QIMU_SENSOR_OK or the error. */
static int sensor_setup_at(qimud_state *d, uint8_t addr)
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

/* Whether addr is new to tried[0 .. *n - 1]; then it is added (to d->tried too, for the
 * message). */
static int first_try(qimud_state *d, uint8_t tried[16], size_t *n, uint8_t addr)
{
    for (size_t j = 0; j < *n; j++) {
        if (tried[j] == addr) {
            return 0;
        }
    }
    if (*n == 16) {
        return 0;
    }
    tried[(*n)++] = addr;
    size_t len = strlen(d->tried);
    snprintf(d->tried + len, sizeof d->tried - len, "%s0x%02x", len > 0 ? ", " : "", addr);
    return 1;
}

/* Without --address, the addresses the chosen part (or any part) answers at, in driver order;
 * once found, the part is only ever looked for at its address. */
int qimud_sensor_setup(qimud_state *d)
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
            if (!first_try(d, tried, &n, drv->addr[k])) {
                continue;
            }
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

/* A failed read of the part: counted; after three in a row the part is lost. */
static void read_failed(qimud_state *d, int rc)
{
    d->read_errors++;
    if (++d->fails_in_row >= 3) {
        d->sensor_ok = 0;
        d->sensor_lost++;
        qimud_log(d, 0, "sensor lost at 0x%02x on %s: %s; re-probing", d->o.addr, d->i2c.path,
                  qimu_sensor_strerror(rc));
    }
}

/* Part absent: try again every 100 ms (or at once after a signal). */
static void recover_sensor(qimud_state *d)
{
    uint64_t t = qimud_now_ns();
    if (sleep_until(t + 100000000u) != 0 || *d->stop) {
        return;
    }
    if (d->i2c.last_errno == ENODEV || d->i2c.last_errno == EBADF || d->i2c.fd < 0) {
        char err[256];
        if (qimu_i2c_reopen(&d->i2c, err, sizeof err) != 0) {
            return;
        }
    }
    if (qimud_sensor_setup(d) == QIMU_SENSOR_OK) {
        d->fails_in_row = 0;
        d->reconfigured++;
        d->resync = 1;
        d->last_ready_ns = qimud_now_ns();
        d->next_poll_ns = qimud_now_ns();
        qimud_log(d, 0, "sensor %s back at 0x%02x: re-configured (%.6g Hz)", d->dev.drv->name,
                  d->o.addr, (double)d->dev.config.odr_hz);
    }
}

/* ---- one sample ----------------------------------------------------------------------------- */

/* The time of a sample read at kernel time ts_ns, from the first sample [s]; counts the samples
 * missed since the one before (not across a re-configuration: that gap is the outage). */
static double sample_time(qimud_state *d, uint64_t ts_ns, double *t_prev_s)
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
    *t_prev_s = first ? 0.0 : (double)(d->t_prev_ns - d->t0_ns) * 1e-9;
    d->t_prev_ns = ts_ns;
    d->samples++;
    return (double)(ts_ns - d->t0_ns) * 1e-9;
}

/* The raw frame of a sample: the SI values back to counts at the part's scale factors. */
static void send_raw(qimud_state *d, uint32_t t_us, const qimu_sensor_sample *s)
{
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
    qimud_frame_sent(d, qimu_stream_raw(&d->st, t_us, &raw));
}

/* The trace row of a sample: the floats exactly as the filter got them. */
static void write_trace_row(qimud_state *d, double t_s, const qimu_sensor_sample *s)
{
    qimu_trace_row row;
    memset(&row, 0, sizeof row);
    row.t_s = t_s;
    for (int i = 0; i < 3; i++) {
        row.gyr_rad_s[i] = (double)s->gyro_rad_s[i];
        row.acc_m_s2[i] = (double)s->accel_m_s2[i];
        row.mag_ut[i] = (double)s->mag_ut[i];
    }
    row.has_mag = s->has_mag;
    qimud_trace_written(d, qimu_trace_write_row(d->trace, &row));
}

/* One sample read at kernel time ts_ns: filter, frames, trace. */
static void handle_sample(qimud_state *d, uint64_t ts_ns, const qimu_sensor_sample *s)
{
    int first = d->samples == 0;
    double t_prev_s;
    double t_s = sample_time(d, ts_ns, &t_prev_s);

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
        send_raw(d, t_us, s);
    }
    qimud_frame_sent(d, qimu_stream_orientation(&d->st, t_us, d->fo.q, d->fo.flags, mp != NULL));
    const qimu_vec3_f32 *heading_mag = qimu_stream_heading_mag(&d->st, mp);
    if (qimu_stream_internals_due(&d->st)) {
        qimu_wire_internals in;
        qimu_filter_run_internals(&d->filt, heading_mag, &in);
        qimud_frame_sent(d, qimu_stream_internals(&d->st, t_us, &in));
    }
    if (d->trace != NULL) {
        write_trace_row(d, t_s, s);
    }
}

/* Read one sample after data-ready; count failures; after a few in a row the part is lost. */
static void read_sample(qimud_state *d, uint64_t ts_ns)
{
    qimu_sensor_sample s;
    int rc = qimu_sensor_read(&d->dev, &s);
    if (rc == QIMU_SENSOR_OK) {
        d->fails_in_row = 0;
        handle_sample(d, ts_ns, &s);
        return;
    }
    read_failed(d, rc);
}

/* ---- data ready: edges or polling ------------------------------------------------------------ */

/* The sample of an edge; an edge no newer than the last sample (it came while polling, which
 * already read that sample) is dropped. */
static void edge_sample(qimud_state *d, uint64_t ts)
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

/* The line's chip went away (or another error): poll the part from now on. */
static void line_failed(qimud_state *d)
{
    qimud_log(d, 0, "data-ready line %s:%u failed: %s; polling the sensor from now on",
              d->drdy.chip_name, d->drdy.offset, strerror(errno));
    qimu_drdy_close(&d->drdy);
    d->have_line = 0;
    d->line_stuck = 0;
    d->next_poll_ns = qimud_now_ns();
}

/* Polling with a stuck line: listen to it until the next poll is due. 1 when that is done (an
 * edge was handled, the line failed or a signal came), 0: poll now. */
static int listen_to_stuck_line(qimud_state *d)
{
    uint64_t t = qimud_now_ns();
    int64_t left = d->next_poll_ns > t ? (int64_t)(d->next_poll_ns - t) : 0;
    uint64_t ts;
    int rc = qimu_drdy_wait(&d->drdy, left, &ts);
    if (rc == 1) {
        d->line_stuck = 0;
        d->status_stuck = 0;
        d->last_ready_ns = ts;
        qimud_log(d, 0, "data-ready line %s:%u toggles again: edge timing", d->drdy.chip_name,
                  d->drdy.offset);
        edge_sample(d, ts);
        return 1;
    }
    if (rc < 0) {
        if (errno != EINTR) {
            line_failed(d);
        }
        return 1;
    }
    return 0;
}

/* The part's status said no data: look again in 1/8 period; report a status that stays so. */
static void not_ready(qimud_state *d)
{
    uint64_t t = qimud_now_ns();
    d->not_ready++;
    d->next_poll_ns = t + d->period_ns / 8u;
    if (!d->status_stuck && t - d->last_ready_ns > d->period_ns * d->o.drdy_periods) {
        d->status_stuck = 1;
        d->drdy_stuck++;
        qimud_log(d, 0,
                  "no data ready for %u sample periods: the sensor's data-ready status is "
                  "stuck; still polling",
                  d->o.drdy_periods);
    }
}

/* Polling: ask the status register at the data rate, then a few times more within a period. */
static void poll_once(qimud_state *d)
{
    if (d->have_line) {
        /* Meanwhile listen to the stuck line: an edge means it toggles again. */
        if (listen_to_stuck_line(d)) {
            return;
        }
    } else if (sleep_until(d->next_poll_ns) != 0) {
        return;
    }
    int rc = qimu_sensor_data_ready(&d->dev);
    if (rc == QIMU_SENSOR_OK) {
        uint64_t ts = qimud_now_ns();
        d->last_ready_ns = ts;
        if (d->status_stuck) {
            d->status_stuck = 0;
            qimud_log(d, 0, "%s", "data ready again");
        }
        /* Look again a little before the next sample is due, then every 1/8 period until it
         * is there: the polls lock to the part's own clock instead of drifting behind it. */
        d->next_poll_ns = ts + d->period_ns - d->period_ns / 8u;
        read_sample(d, ts);
    } else if (rc == QIMU_SENSOR_ERR_NO_DATA) {
        not_ready(d);
    } else {
        d->next_poll_ns = qimud_now_ns() + d->period_ns / 8u;
        read_failed(d, rc);
    }
}

/* Edge timing: wait for the next rising edge for at most --drdy-timeout periods. */
static void wait_edge(qimud_state *d)
{
    uint64_t ts;
    int rc = qimu_drdy_wait(&d->drdy, (int64_t)(d->period_ns * d->o.drdy_periods), &ts);
    if (rc == 1) {
        d->last_ready_ns = ts;
        edge_sample(d, ts);
    } else if (rc == 0) {
        d->line_stuck = 1;
        d->drdy_stuck++;
        d->next_poll_ns = qimud_now_ns();
        qimud_log(d, 0, "data-ready line %s:%u: no edge for %u sample periods; polling the sensor",
                  d->drdy.chip_name, d->drdy.offset, d->o.drdy_periods);
    } else if (errno != EINTR) {
        line_failed(d);
    }
}

/* ---- status and the loop -------------------------------------------------------------------- */

static void status_report(qimud_state *d, uint64_t t_ns)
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
    qimud_frame_sent(d, qimu_stream_status(&d->st, t_us, d->fo.bias_rad_s, &s));
    const char *drdy = d->status_stuck ? "no-data"
                       : !d->have_line ? "polled"
                       : d->line_stuck ? "stuck(polling)"
                                       : "line";
    qimud_log(d, 1,
              "status: samples %lu rate %.1f Hz lost %u | i2c ok %u failed %u retries %u eio %u "
              "nack %u timeout %u again %u short %u other %u | sensor %s lost %u reconfigured "
              "%u read-errors %u | "
              "drdy %s edges %u stale %u stuck %u not-ready %u | frames dropped %u",
              d->samples, d->rate_measured_hz, d->lost, c->transfers, c->failed, c->retries, c->eio,
              c->nack, c->timeout, c->again, c->short_reads, c->other,
              d->sensor_ok ? "ok" : "absent", d->sensor_lost, d->reconfigured, d->read_errors, drdy,
              d->drdy.edges, d->stale_edges, d->drdy_stuck, d->not_ready, d->st.write_errors);
}

void qimud_run(qimud_state *d)
{
    const qimud_options *o = &d->o;
    d->next_poll_ns = qimud_now_ns();
    d->last_ready_ns = d->next_poll_ns;
    uint64_t status_ns = (uint64_t)llround((double)o->status_interval_s * 1e9);
    uint64_t next_status_ns = qimud_now_ns() + status_ns;
    d->t_at_status_ns = qimud_now_ns();
    while (!*d->stop && d->fatal[0] == '\0' && (o->samples == 0 || d->samples < o->samples)) {
        if (!d->sensor_ok) {
            recover_sensor(d);
        } else if (d->have_line && !d->line_stuck) {
            wait_edge(d);
        } else {
            poll_once(d);
        }
        uint64_t t = qimud_now_ns();
        if (t >= next_status_ns) {
            status_report(d, t);
            next_status_ns += status_ns;
            if (next_status_ns <= t) {
                next_status_ns = t + status_ns;
            }
        }
    }
    if (d->fatal[0] == '\0') {
        status_report(d, qimud_now_ns());
    }
}
