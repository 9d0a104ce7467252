/* SPDX-License-Identifier: MIT */
/**
 * @file cli_common.h
 * @brief Command-line pieces shared by the host programs (qimu-replay, qimud): one-line errors,
 *        number parsing, and the filter options --filter, --mode, --frame and --set.
 */
#ifndef QIMU_PORTS_HOST_CLI_COMMON_H
#define QIMU_PORTS_HOST_CLI_COMMON_H

#include <stdio.h>

#include "qimu/cf_f32.h"

/** @brief Name used in error messages ("qimu-replay: ..."); set once at the start of main. */
void qimu_cli_set_prog(const char *prog);

/** @brief Print "PROG: error: " fmt (with one string argument) and a newline on stderr, exit 2. */
void qimu_cli_die(const char *fmt, const char *arg) __attribute__((noreturn));

/**
 * @brief Flush stdout and die with the reason when anything written to it was lost (a full disk,
 *        a closed pipe): call before a successful exit of a program that wrote to stdout.
 */
void qimu_cli_check_stdout(void);

/** @brief A finite float, or die naming what. */
float qimu_cli_float(const char *s, const char *what);

/** @brief An unsigned integer in [lo, hi], or die naming what. */
unsigned long qimu_cli_ulong(const char *s, unsigned long lo, unsigned long hi, const char *what);

/** @brief Set a float field of the filter config from NAME=VALUE, or die. */
void qimu_cli_set_field(qimu_cf_config_f32 *cfg, const char *arg);

/** What the filter options chose (on top of the config). */
typedef struct {
    int use_q30;          /**< --filter q30 */
    int use_mag;          /**< --mode 9d (the default) */
    int frame_given;      /**< --frame was given */
    int gyro_range_given; /**< --set gyro_range_rad_s=... was given */
    int mag_rate_given;   /**< --set mag_rate_hz=... was given */
} qimu_cli_filter;

/** @brief Defaults: float filter, 9D, nothing given. */
void qimu_cli_filter_init(qimu_cli_filter *f);

/**
 * @brief Handle argv[*i] when it is one of --filter, --mode, --frame, --set (with its value at
 *        argv[*i + 1]); dies on a bad value.
 * @return 1 when consumed (*i then points at the value), 0 when it is another option
 */
int qimu_cli_filter_option(qimu_cli_filter *f, qimu_cf_config_f32 *cfg, int argc, char **argv,
                           int *i);

/**
 * @brief The help lines of those options.
 * @param source        where the samples come from, e.g. "trace"
 * @param frame_default how the default earth frame is described, e.g. "the trace's"
 * @param gyro_range_default how the default gyro_range_rad_s is described
 */
void qimu_cli_filter_help(FILE *f, const char *source, const char *frame_default,
                          const char *gyro_range_default);

/**
 * @brief Die with "unknown option" or "option needs a value" for an option left unhandled.
 * @param valued NULL-terminated list of the options that take a value, or NULL: then an
 *               option at the end of the command line is taken as one missing its value
 */
void qimu_cli_bad_option(const char *a, int has_val, const char *const *valued)
    __attribute__((noreturn));

#endif /* QIMU_PORTS_HOST_CLI_COMMON_H */
