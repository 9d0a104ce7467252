/* SPDX-License-Identifier: MIT */
/**
 * @file trace_csv.h
 * @brief Reader and writer of qimu traces (docs/trace-format.md, version 1) on stdio streams:
 *        the one place in C that knows the format's lines.
 *
 * Host code (stdio, not for lib/). Reads plain CSV only: give it a compressed trace through a
 * pipe (`popen("gzip -dc FILE", "r")`) or decompress it first. One row at a time, with the same
 * rules as the Python reader; the first problem stops the reader with a message
 * `NAME:LINE: problem` and every later call fails the same way, so nothing is half-read
 * silently: a caller that stops at the first non-1 return of qimu_trace_next() has read either
 * the whole file (return 0) or knows that it has not (return -1).
 *
 *     qimu_trace_reader r;
 *     qimu_trace_row row;
 *     if (qimu_trace_open(&r, f, "x.csv") != 0) { puts(qimu_trace_error(&r)); ... }
 *     while ((rc = qimu_trace_next(&r, &row)) == 1) { ... }
 *     if (rc < 0) { puts(qimu_trace_error(&r)); ... }
 */
#ifndef QIMU_TRACE_CSV_H
#define QIMU_TRACE_CSV_H

#include <stdio.h>

#define QIMU_TRACE_VERSION   1
#define QIMU_TRACE_COLUMNS   17
#define QIMU_TRACE_MAX_LINE  1024 /**< longest line accepted, newline not counted */
#define QIMU_TRACE_MAX_META  32   /**< header keys kept */
#define QIMU_TRACE_MAX_KEY   32
#define QIMU_TRACE_MAX_VALUE 512
#define QIMU_TRACE_MAX_ERROR 320
/** Allowed |norm - 1| of a truth quaternion (same as the Python reader). */
#define QIMU_TRACE_QUAT_NORM_TOL 1e-5

/** One row. Absent magnetometer or truth values are NaN, with has_mag / has_quat 0. */
typedef struct {
    double t_s;            /**< time [s] */
    double gyr_rad_s[3];   /**< angular rate, sensor frame [rad/s] */
    double acc_m_s2[3];    /**< specific force, sensor frame [m/s^2] */
    double mag_ut[3];      /**< magnetic field, sensor frame [uT]; NaN when has_mag is 0 */
    double quat[4];        /**< truth w x y z, sensor -> earth; NaN when has_quat is 0 */
    int has_mag, has_quat; /**< 1 when the row has the values */
    int truth, eval, rest; /**< flags: truth valid, evaluate here, at rest (0 or 1) */
} qimu_trace_row;

/** Reader state (members are private; use the functions). */
typedef struct {
    FILE *f;
    char name[128];
    long line;  /**< number of the last line read */
    long rows;  /**< data rows read */
    int failed; /**< 1 after an error */
    int at_end; /**< 1 after the end of the data */
    double last_t;
    int n_meta;
    char key[QIMU_TRACE_MAX_META][QIMU_TRACE_MAX_KEY];
    char value[QIMU_TRACE_MAX_META][QIMU_TRACE_MAX_VALUE];
    char error[QIMU_TRACE_MAX_ERROR];
    char buf[QIMU_TRACE_MAX_LINE + 2];
} qimu_trace_reader;

/**
 * @brief Reads and checks the header block up to and including the column line.
 * @param[out] r    reader to initialise
 * @param[in]  f    open stream positioned at the start of the trace (not closed by the reader)
 * @param[in]  name name used in error messages (e.g. the file name)
 * @return 0 on success, -1 on error (message in qimu_trace_error())
 */
int qimu_trace_open(qimu_trace_reader *r, FILE *f, const char *name);

/**
 * @brief Reads and checks the next row.
 * @param[in,out] r   reader opened by qimu_trace_open()
 * @param[out]    row the row (unchanged unless 1 is returned)
 * @return 1 with a row, 0 at the end of a complete trace, -1 on error
 */
int qimu_trace_next(qimu_trace_reader *r, qimu_trace_row *row);

/** @brief The value of a header key (`earth_frame`, `rate_hz`, ...), or NULL when absent. */
const char *qimu_trace_meta(const qimu_trace_reader *r, const char *key);

/** @brief The last error message `NAME:LINE: problem`, or "" when there was none. */
const char *qimu_trace_error(const qimu_trace_reader *r);

/*
 * Writer. The header comes first: qimu_trace_write_start() (version and units lines), one
 * qimu_trace_write_meta() per key, qimu_trace_write_columns(); then one qimu_trace_write_row()
 * per sample. Every call returns 0, or -1 when the stream has an error (ferror(f): the caller
 * reports errno) or, for a key, when it is not [a-z0-9_]+ (nothing is written then).
 *
 *     qimu_trace_write_start(f);
 *     qimu_trace_write_meta(f, "earth_frame", "%s", "ENU");
 *     qimu_trace_write_meta(f, "rate_hz", "%.6g", 100.0);
 *     qimu_trace_write_meta(f, "source", "%s", "recorded");
 *     qimu_trace_write_columns(f);
 *     qimu_trace_write_row(f, &row);
 */

/** @brief The first two lines: `# qimu-trace 1` and the units line. */
int qimu_trace_write_start(FILE *f);

/** @brief One header line `# key: value`, the value formatted by printf's fmt. */
int qimu_trace_write_meta(FILE *f, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/** @brief The column-name line that ends the header. */
int qimu_trace_write_columns(FILE *f);

/**
 * @brief One row: t with 9 decimals, every other number with %.9g (9 significant digits: a
 *        float written and read back is the same float), mag and quat empty unless
 *        has_mag / has_quat, then the flags truth, eval, rest as 0 or 1.
 */
int qimu_trace_write_row(FILE *f, const qimu_trace_row *row);

#endif /* QIMU_TRACE_CSV_H */
