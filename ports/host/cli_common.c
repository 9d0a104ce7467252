/* SPDX-License-Identifier: MIT */
#include "cli_common.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static const char *cli_prog = "qimu";

void qimu_cli_set_prog(const char *prog)
{
    cli_prog = prog;
}

void qimu_cli_die(const char *fmt, const char *arg)
{
    fprintf(stderr, "%s: error: ", cli_prog);
    fprintf(stderr, fmt, arg);
    fputc('\n', stderr);
    exit(2);
}

void qimu_cli_check_stdout(void)
{
    errno = 0;
    int flushed = fflush(stdout) == 0;
    if (!flushed || ferror(stdout)) {
        /* errno is that of the failed flush; an earlier failed write left only the flag. */
        qimu_cli_die("cannot write to stdout: %s", errno != 0 ? strerror(errno) : "write error");
    }
}

float qimu_cli_float(const char *s, const char *what)
{
    char *end;
    errno = 0;
    float v = strtof(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !isfinite(v)) {
        qimu_cli_die("bad number for %s", what);
    }
    return v;
}

unsigned long qimu_cli_ulong(const char *s, unsigned long lo, unsigned long hi, const char *what)
{
    char *end;
    errno = 0;
    unsigned long v = strtoul(s, &end, 0);
    if (end == s || *end != '\0' || errno != 0 || s[0] == '-' || v < lo || v > hi) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s must be a number from %lu to %lu, got '%%s'", what, lo, hi);
        qimu_cli_die(msg, s);
    }
    return v;
}

typedef struct {
    const char *name;
    size_t offset;
} cli_field;

#define FIELD(n)                                                                                   \
    {                                                                                              \
#n, offsetof(qimu_cf_config_f32, n)                                                        \
    }
static const cli_field FIELDS[] = {
    FIELD(tau_accel_s),       FIELD(tau_mag_s),        FIELD(startup_s),
    FIELD(bias_tau_motion_s), FIELD(rest_tau_s),       FIELD(bias_limit_rad_s),
    FIELD(rest_gyro_rad_s),   FIELD(rest_accel_m_s2),  FIELD(rest_time_s),
    FIELD(accel_reject_rad),  FIELD(accel_recovery_s), FIELD(mag_tol),
    FIELD(mag_reject_max_s),  FIELD(gyro_range_rad_s), FIELD(max_gap_s),
    FIELD(sample_rate_hz),    FIELD(mag_rate_hz),
};

void qimu_cli_set_field(qimu_cf_config_f32 *cfg, const char *arg)
{
    const char *eq = strchr(arg, '=');
    if (eq == NULL) {
        qimu_cli_die("--set needs NAME=VALUE, got '%s'", arg);
    }
    for (size_t i = 0; i < sizeof FIELDS / sizeof FIELDS[0]; i++) {
        if (strlen(FIELDS[i].name) == (size_t)(eq - arg) &&
            strncmp(FIELDS[i].name, arg, (size_t)(eq - arg)) == 0) {
            *(float *)(void *)((char *)cfg + FIELDS[i].offset) = qimu_cli_float(eq + 1, arg);
            return;
        }
    }
    qimu_cli_die("unknown config field in --set '%s' (see qimu/cf_f32.h)", arg);
}

void qimu_cli_filter_init(qimu_cli_filter *f)
{
    f->use_q30 = 0;
    f->use_mag = 1;
    f->frame_given = 0;
    f->gyro_range_given = 0;
    f->mag_rate_given = 0;
}

int qimu_cli_filter_option(qimu_cli_filter *f, qimu_cf_config_f32 *cfg, int argc, char **argv,
                           int *i)
{
    const char *a = argv[*i];
    if (*i + 1 >= argc) {
        return 0;
    }
    const char *v = argv[*i + 1];
    if (strcmp(a, "--filter") == 0) {
        f->use_q30 = strcmp(v, "q30") == 0;
        if (strcmp(v, "f32") != 0 && !f->use_q30) {
            qimu_cli_die("--filter must be f32 or q30, got '%s'", v);
        }
    } else if (strcmp(a, "--mode") == 0) {
        f->use_mag = strcmp(v, "9d") == 0;
        if (strcmp(v, "6d") != 0 && !f->use_mag) {
            qimu_cli_die("--mode must be 6d or 9d, got '%s'", v);
        }
    } else if (strcmp(a, "--frame") == 0) {
        f->frame_given = 1;
        if (strcmp(v, "enu") == 0) {
            cfg->earth_frame = QIMU_EARTH_ENU;
        } else if (strcmp(v, "ned") == 0) {
            cfg->earth_frame = QIMU_EARTH_NED;
        } else if (strcmp(v, "nwu") == 0) {
            cfg->earth_frame = QIMU_EARTH_NWU;
        } else {
            qimu_cli_die("--frame must be enu, ned or nwu, got '%s'", v);
        }
    } else if (strcmp(a, "--set") == 0) {
        qimu_cli_set_field(cfg, v);
        f->gyro_range_given |= strncmp(v, "gyro_range_rad_s=", 17) == 0;
        f->mag_rate_given |= strncmp(v, "mag_rate_hz=", 12) == 0;
    } else {
        return 0;
    }
    (*i)++;
    return 1;
}

void qimu_cli_filter_help(FILE *f, const char *source, const char *frame_default,
                          const char *gyro_range_default)
{
    fprintf(f,
            "  --filter f32|q30     implementation (default: f32)\n"
            "  --mode 6d|9d         without or with the magnetometer (default: 9d, which\n"
            "                       uses the magnetometer where the %s has it)\n"
            "  --frame enu|ned|nwu  earth frame of the output (default: %s)\n"
            "  --set NAME=VALUE     set a float field of qimu_cf_config_f32 (repeatable),\n"
            "                       e.g. --set tau_accel_s=3 (gyro_range_rad_s default:\n"
            "                       %s)\n",
            source, frame_default, gyro_range_default);
}

void qimu_cli_bad_option(const char *a, int has_val, const char *const *valued)
{
    int needs_value = !has_val && strncmp(a, "--", 2) == 0;
    if (valued != NULL) {
        needs_value = 0;
        for (size_t i = 0; valued[i] != NULL; i++) {
            needs_value |= strcmp(valued[i], a) == 0;
        }
    }
    qimu_cli_die(needs_value ? "option '%s' needs a value" : "unknown option '%s' (see --help)", a);
}
