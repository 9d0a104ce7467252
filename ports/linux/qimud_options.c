/* SPDX-License-Identifier: MIT */
/* qimud's command line: qimud_options.h. */
#include "qimud_options.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "drdy.h"
#include "filter_run.h"
#include "qimu/version.h"
#include "sensor.h"

#define die qimu_cli_die

/* The driver names after "auto, or a driver name:", wrapped before column 80. */
static void usage_drivers(FILE *f)
{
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
}

static void usage_sensor(FILE *f)
{
    fprintf(f, "sensor:\n"
               "  -b, --bus BUS        i2c-dev adapter, /dev/i2c-N or N (default: 1)\n"
               "  -a, --address ADDR   7-bit I2C address, e.g. 0x68 (default: the addresses\n"
               "                       the part answers at, 0x68 first)\n"
               "  -s, --sensor NAME    auto, or a driver name:");
    usage_drivers(f);
    fprintf(f, "\n"
               "                       (default: auto: detected by WHO_AM_I; with a\n"
               "                       magnetometer (9D): mpu9250, icm20948 (detected) and\n"
               "                       lsm6dsox+lis3mdl (by name))\n"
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
               "                       (default: 5)\n");
}

static void usage_output(FILE *f)
{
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
               "  -h, --help           show this help and exit\n");
}

static void usage(FILE *f)
{
    fprintf(f, "usage: " QIMUD_PROG " [options]\n"
               "\n"
               "Read an I2C IMU through /dev/i2c-N, run the qimu complementary filter on every\n"
               "sample and stream the orientation as wire frames (docs/wire-protocol.md): device\n"
               "info at start, a raw and an orientation frame per sample, a status frame and a\n"
               "log line on stderr every --status-interval. Stops cleanly on SIGINT/SIGTERM.\n"
               "\n");
    usage_sensor(f);
    fprintf(f, "filter:\n");
    qimu_cli_filter_help(f, "sensor", "enu", "the --gyro-range");
    fprintf(f, "                       (mag_rate_hz default: the magnetometer's configured\n"
               "                       rate when it is slower than the part's data rate,\n"
               "                       e.g. 80 for the LIS3MDL at 104 Hz, 100 for the\n"
               "                       MPU-9250's AK8963 at 200 Hz; else 0)\n");
    fprintf(f, "  --fixed-dt           dt = 1 / (the part's data rate) for every sample\n"
               "                       (default: from the sample times)\n");
    usage_output(f);
    fprintf(f, "\n"
               "examples:\n"
               "  " QIMUD_PROG " -b 1 -r 200 -o /dev/ttyUSB0    (stream to a serial port)\n"
               "  " QIMUD_PROG " -b 1 -s mpu9250 -r 200 -o pty:ttyQIMU   (9D with the AK8963)\n"
               "  " QIMUD_PROG " -b /dev/i2c-1 -o pty:ttyQIMU --raw-trace rec.csv   (then:\n"
               "                       qimu monitor ttyQIMU)\n");
}

/* The options that take a value, for the message about one given without it. */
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

static void set_defaults(qimud_options *o)
{
    memset(o, 0, sizeof *o);
    o->bus = "1";
    o->sensor = "auto";
    o->output = "-";
    o->gpio_line = -1;
    o->addr = 0x68;
    o->rate_hz = 100.0f;
    o->gyro_range_dps = 2000.0f;
    o->accel_range_g = 16.0f;
    o->status_interval_s = 1.0f;
    o->baud = 921600;
    o->retries = 3;
    o->drdy_periods = 5;
    qimu_cli_filter_init(&o->fopt);
    qimu_cf_config_default_f32(&o->cfg);
}

/* a is the short option s (may be NULL) or the long option l. */
static int is(const char *a, const char *s, const char *l)
{
    return (s != NULL && strcmp(a, s) == 0) || strcmp(a, l) == 0;
}

/* A positive float, or die naming the option. */
static float positive(const char *v, const char *what)
{
    float x = qimu_cli_float(v, what);
    if (!(x > 0.0f)) {
        char msg[80];
        snprintf(msg, sizeof msg, "%s must be positive, got '%%s'", what);
        die(msg, v);
    }
    return x;
}

/* The options of the sensor and its data-ready line, with their value v: 1 when a is one. */
static int sensor_option(qimud_options *o, const char *a, const char *v)
{
    if (is(a, "-b", "--bus")) {
        o->bus = v;
    } else if (is(a, "-a", "--address")) {
        o->addr = (uint8_t)qimu_cli_ulong(v, 0x03, 0x77, "--address");
        o->addr_given = 1;
    } else if (is(a, "-s", "--sensor")) {
        o->sensor = v;
        if (strcmp(v, "auto") != 0 && qimu_sensor_driver_find(v) == NULL) {
            die("unknown sensor '%s' (see --help for the drivers)", v);
        }
    } else if (is(a, "-r", "--rate")) {
        o->rate_hz = qimu_cli_float(v, "--rate");
        if (!(o->rate_hz >= 1.0f && o->rate_hz <= 8000.0f)) {
            die("--rate must be between 1 and 8000 Hz, got '%s'", v);
        }
    } else if (is(a, NULL, "--gyro-range")) {
        o->gyro_range_dps = positive(v, "--gyro-range");
    } else if (is(a, NULL, "--accel-range")) {
        o->accel_range_g = positive(v, "--accel-range");
    } else if (is(a, NULL, "--retries")) {
        o->retries = (unsigned)qimu_cli_ulong(v, 0, 100, "--retries");
    } else if (is(a, NULL, "--gpio-chip")) {
        o->gpio_chip = v;
    } else if (is(a, NULL, "--gpio-line")) {
        o->gpio_line = (long)qimu_cli_ulong(v, 0, 65535, "--gpio-line");
    } else if (is(a, NULL, "--drdy-timeout")) {
        o->drdy_periods = (unsigned)qimu_cli_ulong(v, 2, 100000, "--drdy-timeout");
    } else {
        return 0;
    }
    return 1;
}

/* The output's options with their value v: 1 when a is one of them. */
static int output_option(qimud_options *o, const char *a, const char *v)
{
    if (is(a, "-o", "--output")) {
        o->output = v;
    } else if (is(a, NULL, "--baud")) {
        o->baud = (unsigned)qimu_cli_ulong(v, 1, 4000000, "--baud");
    } else if (is(a, NULL, "--raw-trace")) {
        o->raw_trace = v;
    } else if (is(a, NULL, "--status-interval")) {
        o->status_interval_s = qimu_cli_float(v, "--status-interval");
        if (!(o->status_interval_s >= 0.01f && o->status_interval_s <= 3600.0f)) {
            die("--status-interval must be between 0.01 and 3600 s, got '%s'", v);
        }
    } else if (is(a, NULL, "--samples")) {
        o->samples = qimu_cli_ulong(v, 0, 4000000000ul, "--samples");
    } else {
        return 0;
    }
    return 1;
}

/* The options without a value: 1 when a is one of them. */
static int flag_option(qimud_options *o, const char *a)
{
    int *flag = is(a, NULL, "--smbus")        ? &o->smbus
                : is(a, NULL, "--no-raw")     ? &o->no_raw
                : is(a, NULL, "--fixed-dt")   ? &o->fixed_dt
                : is(a, NULL, "--wait-stdin") ? &o->wait_stdin
                : is(a, "-q", "--quiet")      ? &o->quiet
                                              : NULL;
    if (flag != NULL) {
        *flag = 1;
    }
    return flag != NULL;
}

/* --help and --version: print and exit. */
static void help_or_version(const char *a)
{
    if (is(a, "-h", "--help")) {
        usage(stdout);
    } else if (is(a, NULL, "--version")) {
        printf(QIMUD_PROG " %s (%s)\n", QIMU_VERSION_STRING, qimu_drdy_library());
    } else {
        return;
    }
    qimu_cli_check_stdout();
    exit(0);
}

void qimud_filter_config(const qimud_options *o, float odr_hz, float gyro_range_dps,
                         float mag_rate_hz, qimu_cf_config_f32 *cfg)
{
    *cfg = o->cfg;
    cfg->sample_rate_hz = odr_hz;
    if (!o->fopt.gyro_range_given) {
        cfg->gyro_range_rad_s = gyro_range_dps * QIMUD_RAD_PER_DEG;
    }
    if (!o->fopt.mag_rate_given) {
        /* A magnetometer slower than the gyro: each reading's heading correction spans its
         * own interval (qimu/cf_f32.h mag_rate_hz), not one gyro sample's. */
        cfg->mag_rate_hz = mag_rate_hz;
    }
}

/* The options that belong together, and a filter configuration in range at the asked rate and
 * range: checked before any device is opened (the filter starts with the part's own values). */
static void validate(const qimud_options *o)
{
    if ((o->gpio_chip == NULL) != (o->gpio_line < 0)) {
        die("%s", "--gpio-chip and --gpio-line go together");
    }
    qimu_cf_config_f32 cfg;
    qimud_filter_config(o, o->rate_hz, o->gyro_range_dps, o->cfg.mag_rate_hz, &cfg);
    if (qimu_filter_run_check(&cfg, o->fopt.use_q30) != 0) {
        die("%s", "the filter configuration is out of range (see qimu/cf_f32.h)");
    }
}

void qimud_parse_options(qimud_options *o, int argc, char **argv)
{
    set_defaults(o);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        help_or_version(a);
        if (qimu_cli_filter_option(&o->fopt, &o->cfg, argc, argv, &i) || flag_option(o, a)) {
            continue;
        } else if (v != NULL && (sensor_option(o, a, v) || output_option(o, a, v))) {
            i++;
        } else if (a[0] == '-') {
            qimu_cli_bad_option(a, v != NULL, VALUED);
        } else {
            die("unexpected argument '%s' (see --help)", a);
        }
    }
    validate(o);
}
