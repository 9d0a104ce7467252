/* SPDX-License-Identifier: MIT */
/*
 * qimud's sensor loop: the daemon's state, probing and configuring the part, and the loop that
 * waits for each sample (data-ready edges, or polling the part's status), reads it, runs the
 * filter, sends the frames, writes the trace row, re-probes a part that went away and reports
 * the counters.
 */
#ifndef QIMU_PORTS_LINUX_QIMUD_LOOP_H
#define QIMU_PORTS_LINUX_QIMUD_LOOP_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "drdy.h"
#include "filter_run.h"
#include "i2c_dev.h"
#include "qimud_options.h"
#include "sensor.h"
#include "stream_frames.h"

typedef struct {
    qimud_options o;
    const volatile sig_atomic_t *stop; /* the signal that stops the daemon, 0 until one came */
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
    FILE *trace;            /* --raw-trace, or NULL */
    qimu_cf_config_f32 cfg; /* the filter's configuration, for the part as configured */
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
} qimud_state;

/* CLOCK_MONOTONIC [ns]. */
uint64_t qimud_now_ns(void);

/* A log line on stderr: events always, the start and status lines (routine) not with -q. */
void qimud_log(const qimud_state *d, int routine, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Record the first fatal error ("cannot write WHAT NAME: strerror(e)"); the loop then stops. */
void qimud_fatal_errno(qimud_state *d, const char *what, const char *name, int e);

/* After a frame was sent (rc of qimu_stream_*): a full serial output drops the frame (counted),
 * a stop signal ends a wait for room, any other failure is fatal. */
void qimud_frame_sent(qimud_state *d, int rc);

/* After writing to the --raw-trace file (rc of qimu_trace_write_*): a failure is fatal. */
void qimud_trace_written(qimud_state *d, int rc);

/* Probe the part (at --address, or at the addresses the drivers name) and configure it with
 * d->scfg: QIMU_SENSOR_OK or the error; d->sensor_ok says which. */
int qimud_sensor_setup(qimud_state *d);

/* Sample until a stop signal, a fatal error or --samples; then the last status report. */
void qimud_run(qimud_state *d);

#endif /* QIMU_PORTS_LINUX_QIMUD_LOOP_H */
