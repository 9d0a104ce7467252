/* SPDX-License-Identifier: MIT */
/**
 * @file trace_csv.h
 * @brief Reader and writer of qimu traces (docs/trace-format.md, versions 1 and 2) on stdio
 * streams: the one place in C that knows the format's lines.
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

#define QIMU_TRACE_VERSION     2    /**< the newest version; the reader reads 1 and 2 */
#define QIMU_TRACE_COLUMNS     17   /**< the columns of every version */
#define QIMU_TRACE_EST_COLUMNS 8    /**< version 2: the estimate columns after them, or none */
#define QIMU_TRACE_MAX_LINE    1024 /**< longest line accepted, newline not counted */
#define QIMU_TRACE_MAX_META    32   /**< header keys kept */
#define QIMU_TRACE_MAX_KEY     32
#define QIMU_TRACE_MAX_VALUE   512
#define QIMU_TRACE_MAX_ERROR   320
/** Allowed |norm - 1| of a truth quaternion (same as the Python reader). */
#define QIMU_TRACE_QUAT_NORM_TOL 1e-5
/** Allowed |norm - 1| of an estimate quaternion (float arithmetic; same as the Python reader). */
#define QIMU_TRACE_EST_NORM_TOL 1e-3

/** The estimate columns of a version 2 row: what an estimator gave for the sample. */
typedef struct {
    double quat[4];       /**< w x y z, sensor -> the header's estimate_earth_frame */
    long flags;           /**< the estimator's flags (qimu: QIMU_CF_FLAG_*), -1 when empty */
    double bias_rad_s[3]; /**< gyro bias estimate, sensor frame [rad/s]; NaN when has_bias 0 */
    int has_bias;
} qimu_trace_estimate;

/** One row. Absent magnetometer or truth values are NaN, with has_mag / has_quat 0. */
typedef struct {
    double t_s;              /**< time [s] */
    double gyr_rad_s[3];     /**< angular rate, sensor frame [rad/s] */
    double acc_m_s2[3];      /**< specific force, sensor frame [m/s^2] */
    double mag_ut[3];        /**< magnetic field, sensor frame [uT]; NaN when has_mag is 0 */
    double quat[4];          /**< truth w x y z, sensor -> earth; NaN when has_quat is 0 */
    int has_mag, has_quat;   /**< 1 when the row has the values */
    int truth, eval, rest;   /**< flags: truth valid, evaluate here, at rest (0 or 1) */
    int has_estimate;        /**< 1 when the trace has the estimate columns (version 2) */
    qimu_trace_estimate est; /**< the estimate columns when has_estimate */
} qimu_trace_row;

/** Reader state (members are private; use the functions). */
typedef struct {
    FILE *f;
    char name[128];
    long line;         /**< number of the last line read */
    long rows;         /**< data rows read */
    int failed;        /**< 1 after an error */
    int at_end;        /**< 1 after the end of the data */
    int with_estimate; /**< 1 when the rows have the estimate columns */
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

/** @brief The i-th header key in file order (0 first), or NULL past the last. */
const char *qimu_trace_meta_key(const qimu_trace_reader *r, int i);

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

/** @brief The same for a trace with the estimate columns: `# qimu-trace 2`, the units line. */
int qimu_trace_write_start_estimate(FILE *f);

/** @brief One header line `# key: value`, the value formatted by printf's fmt. */
int qimu_trace_write_meta(FILE *f, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/** @brief The column-name line that ends the header. */
int qimu_trace_write_columns(FILE *f);

/** @brief The column-name line of a version 2 trace with the estimate columns (the header
 *         needs the key estimate_earth_frame). */
int qimu_trace_write_columns_estimate(FILE *f);

/**
 * @brief One row: t with 9 decimals, every other number with %.9g (9 significant digits: a
 *        float written and read back is the same float), mag and quat empty unless
 *        has_mag / has_quat, then the flags truth, eval, rest as 0 or 1.
 */
int qimu_trace_write_row(FILE *f, const qimu_trace_row *row);

/**
 * @brief One row of a version 2 trace: the row as qimu_trace_write_row() writes it, then the
 *        estimate columns: quat and bias with %.9g (a float estimate read back and rounded to
 *        float is the same float), the bias empty unless has_bias, the flags empty when -1.
 */
int qimu_trace_write_row_estimate(FILE *f, const qimu_trace_row *row,
                                  const qimu_trace_estimate *est);

#endif /* QIMU_TRACE_CSV_H */
