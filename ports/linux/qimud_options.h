/* SPDX-License-Identifier: MIT */
/*
 * qimud's command line: the options, their defaults, their parsing and validation, and the
 * filter configuration they give for the part as configured.
 *
 * Units are in the names, one name per unit along the whole path (docs/linux.md, "Units"):
 * --gyro-range DPS is gyro_range_dps here and in the sensor configuration, and becomes the
 * filter's gyro_range_rad_s; --accel-range G is accel_range_g; rates are *_hz.
 */
#ifndef QIMU_PORTS_LINUX_QIMUD_OPTIONS_H
#define QIMU_PORTS_LINUX_QIMUD_OPTIONS_H

#include <stdint.h>

#include "cli_common.h"
#include "qimu/cf_f32.h"

#ifndef QIMUD_PROG
#define QIMUD_PROG "qimud"
#endif

/* Exact conversions, as the daemon has always made them (float for the filter's range, double
 * for the trace header's accelerometer range). */
#define QIMUD_RAD_PER_DEG 0.017453292519943295f
#define QIMUD_M_S2_PER_G  9.80665

typedef struct {
    const char *bus, *sensor, *gpio_chip, *output, *raw_trace;
    long gpio_line; /* -1: no --gpio-line */
    uint8_t addr;
    int addr_given;
    float rate_hz;           /* --rate: asked of the part [Hz] */
    float gyro_range_dps;    /* --gyro-range: gyro full scale [deg/s] */
    float accel_range_g;     /* --accel-range: accelerometer full scale [g] */
    float status_interval_s; /* --status-interval [s] */
    unsigned baud, retries, drdy_periods;
    unsigned long samples;
    int smbus, no_raw, quiet, wait_stdin, fixed_dt;
    qimu_cli_filter fopt;
    qimu_cf_config_f32 cfg; /* --set and --frame on the defaults; qimud_filter_config() adds
                               the part's rate, range and magnetometer rate */
} qimud_options;

/*
 * Parse argv into o (defaults first). --help and --version print and exit 0; a bad option or
 * value, or a filter configuration out of range at the asked rate and range, dies with a
 * one-line message (exit 2) before anything is opened.
 */
void qimud_parse_options(qimud_options *o, int argc, char **argv);

/*
 * The filter configuration for a part that runs at odr_hz with the gyro full scale
 * gyro_range_dps and a magnetometer of mag_rate_hz (0: none slower than the samples): o->cfg
 * with those, except where --set gave gyro_range_rad_s or mag_rate_hz.
 */
void qimud_filter_config(const qimud_options *o, float odr_hz, float gyro_range_dps,
                         float mag_rate_hz, qimu_cf_config_f32 *cfg);

#endif /* QIMU_PORTS_LINUX_QIMUD_OPTIONS_H */
