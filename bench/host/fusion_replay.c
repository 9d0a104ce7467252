/* SPDX-License-Identifier: MIT */
/*
 * The Fusion harness: qimu-replay's job with x-io Fusion as the filter, written the plain way,
 * for bench/host_rates.py to compare qimu-replay's samples/s with.
 *   fusion_replay 6d|9d TRACE.csv[.gz]
 * Reads the trace through gzip -dc as qimu-replay does, each row with fgets() and strtod()
 * (no validation), runs the bench's Fusion case (bench/cases/fusion.c: FusionBiasUpdate, then
 * FusionAhrsUpdate or its NoMagnetometer form, README settings, 100 Hz) and writes qimu-replay's
 * columns t,qw,qx,qy,qz,flags,bias_x,bias_y,bias_z with qimu-replay's former printf format
 * (flags and bias 0: Fusion has neither in this form) to stdout.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"

extern const bench_case bench_cases_fusion[];

#define TRACE_FIELDS 13 /* t, gyr x3, acc x3, mag x3, quat x4 (the rest not needed) */
#define RAD_TO_DEG   57.29577951308232
#define G_M_S2       9.80665

static union {
    double align;
    unsigned char bytes[BENCH_STATE_MAX];
} state;

static FILE *open_trace(const char *path)
{
    char cmd[1100];
    if (strchr(path, '\'') != NULL || strlen(path) > 1000) {
        fprintf(stderr, "fusion_replay: unusable trace name '%s'\n", path);
        exit(2);
    }
    snprintf(cmd, sizeof cmd, "gzip -dcf -- '%s'", path);
    return popen(cmd, "r");
}

/* The row's numbers; an empty field (no magnetometer) reads as NaN. */
static int parse_row(char *line, double v[TRACE_FIELDS])
{
    char *p = line;
    for (int i = 0; i < TRACE_FIELDS; i++) {
        char *end;
        v[i] = strtod(p, &end);
        if (end == p) {
            v[i] = (double)NAN;
        }
        p = strchr(end, ',');
        if (p == NULL) {
            return i == TRACE_FIELDS - 1;
        }
        p++;
    }
    return 1;
}

int main(int argc, char **argv)
{
    if (argc != 3 || (strcmp(argv[1], "6d") != 0 && strcmp(argv[1], "9d") != 0)) {
        fprintf(stderr, "usage: fusion_replay 6d|9d TRACE.csv[.gz]\n");
        return 2;
    }
    const bench_case *c = &bench_cases_fusion[strcmp(argv[1], "9d") == 0 ? 1 : 0];
    FILE *f = open_trace(argv[2]);
    if (f == NULL) {
        fprintf(stderr, "fusion_replay: cannot read '%s'\n", argv[2]);
        return 1;
    }
    char line[2048];
    long rows = 0;
    c->init(state.bytes);
    printf("t,qw,qx,qy,qz,flags,bias_x,bias_y,bias_z\n");
    while (fgets(line, sizeof line, f) != NULL) {
        double v[TRACE_FIELDS];
        if ((line[0] < '0' || line[0] > '9') && line[0] != '-') {
            continue; /* header lines and the column line */
        }
        if (!parse_row(line, v)) {
            fprintf(stderr, "fusion_replay: row %ld is short\n", rows + 1);
            return 1;
        }
        bench_sample s;
        memset(&s, 0, sizeof s);
        for (int k = 0; k < 3; k++) {
            s.gyro_dps[k] = (float)(v[1 + k] * RAD_TO_DEG);
            s.accel_g[k] = (float)(v[4 + k] / G_M_S2);
            s.mag_ut[k] = (float)v[7 + k];
        }
        s.mag_new = v[7] == v[7]; /* not NaN */
        c->update(state.bytes, &s);
        uint32_t q[4];
        float qf[4];
        c->quat(state.bytes, q);
        memcpy(qf, q, sizeof qf);
        printf("%.6f,%.7f,%.7f,%.7f,%.7f,%u,%.7g,%.7g,%.7g\n", v[0], (double)qf[0], (double)qf[1],
               (double)qf[2], (double)qf[3], 0u, 0.0, 0.0, 0.0);
        rows++;
    }
    if (pclose(f) != 0 || rows == 0) {
        fprintf(stderr, "fusion_replay: reading '%s' failed\n", argv[2]);
        return 1;
    }
    return 0;
}
