/* SPDX-License-Identifier: MIT */
/* The C trace reader (ports/host/trace_csv.h): a good file read exactly, and every bad file of
 * tests/data/bad-traces/ rejected at the same line and with the same problem as the Python
 * reader. Run from the repository root (as `make test` does). */
#include <criterion/criterion.h>
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "trace_csv.h"

#define TRACE_HEADER                                                                               \
    "# qimu-trace 1\n"                                                                             \
    "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth\n"                        \
    "# earth_frame: NED\n"                                                                         \
    "# rate_hz: 100\n"                                                                             \
    "# source: sim\n"                                                                              \
    "# scenario: a b: c\n"                                                                         \
    "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n"

#define BAD_DIR "tests/data/bad-traces/"

static FILE *trace_csv_mem(const char *text)
{
    FILE *f = fmemopen((void *)text, strlen(text), "r");
    cr_assert_not_null(f);
    return f;
}

Test(trace_csv, reads_a_good_file_exactly)
{
    static const char text[] =
        TRACE_HEADER "0.000000,0.5,-0.25,1e-3,0.0,-0.0,9.80665,20.5,0.0,-40.0,1,0,0,0,1,1,1\n"
                     "0.010000,.5,1.,-2E+2,1,2,3,,,,0.5,0.5,0.5,0.5,1,0,0\n"
                     "0.020000,0,0,0,0,0,0,,,,,,,,0,0,0\n";
    FILE *f = trace_csv_mem(text);
    qimu_trace_reader r;
    qimu_trace_row row;
    cr_assert_eq(qimu_trace_open(&r, f, "good.csv"), 0, "%s", qimu_trace_error(&r));
    cr_assert_str_eq(qimu_trace_meta(&r, "earth_frame"), "NED");
    cr_assert_str_eq(qimu_trace_meta(&r, "rate_hz"), "100");
    cr_assert_str_eq(qimu_trace_meta(&r, "scenario"), "a b: c");
    cr_assert_null(qimu_trace_meta(&r, "seed"));

    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert(row.t_s == 0.0 && row.gyr_rad_s[0] == 0.5 && row.gyr_rad_s[1] == -0.25);
    cr_assert(row.gyr_rad_s[2] == 1e-3 && row.acc_m_s2[2] == 9.80665);
    cr_assert(row.has_mag && row.mag_ut[0] == 20.5 && row.mag_ut[2] == -40.0);
    cr_assert(row.has_quat && row.quat[0] == 1.0 && row.quat[3] == 0.0);
    cr_assert(row.truth == 1 && row.eval == 1 && row.rest == 1);

    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert(row.gyr_rad_s[0] == 0.5 && row.gyr_rad_s[1] == 1.0 && row.gyr_rad_s[2] == -200.0);
    cr_assert(!row.has_mag && isnan(row.mag_ut[0]) && isnan(row.mag_ut[2]));
    cr_assert(row.has_quat && row.quat[2] == 0.5 && row.truth == 1 && row.eval == 0);

    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert(!row.has_quat && isnan(row.quat[0]) && row.truth == 0 && row.rest == 0);

    cr_assert_eq(qimu_trace_next(&r, &row), 0);
    cr_assert_eq(qimu_trace_next(&r, &row), 0, "the end stays the end");
    cr_assert_str_eq(qimu_trace_error(&r), "");
    fclose(f);
}

/* Reads a whole trace; returns the row count or -1 on error. */
static long trace_csv_read_all(qimu_trace_reader *r, FILE *f, const char *name)
{
    qimu_trace_row row;
    long n = 0;
    int rc;
    if (qimu_trace_open(r, f, name) != 0)
        return -1;
    while ((rc = qimu_trace_next(r, &row)) == 1)
        n++;
    return rc < 0 ? -1 : n;
}

Test(trace_csv, every_shared_bad_file_fails_at_its_line)
{
    FILE *list = fopen(BAD_DIR "expected.txt", "r");
    cr_assert_not_null(list, "run from the repository root");
    char line[512];
    int cases = 0;
    while (fgets(line, sizeof line, list) != NULL) {
        if (line[0] == '#')
            continue;
        line[strcspn(line, "\n")] = '\0';
        char name[128], path[256], expect[512];
        long lineno;
        int used = 0;
        cr_assert_eq(sscanf(line, "%127s %ld %n", name, &lineno, &used), 2, "bad list line");
        snprintf(path, sizeof path, BAD_DIR "%s", name);
        snprintf(expect, sizeof expect, "%s:%ld: ", path, lineno);
        FILE *f = fopen(path, "r");
        cr_assert_not_null(f, "%s", path);
        qimu_trace_reader r;
        cr_expect_eq(trace_csv_read_all(&r, f, path), -1, "%s was accepted", path);
        const char *err = qimu_trace_error(&r);
        cr_expect(strncmp(err, expect, strlen(expect)) == 0, "%s: got '%s', want line %ld", name,
                  err, lineno);
        cr_expect(strstr(err, line + used) != NULL, "%s: got '%s', want '%s'", name, err,
                  line + used);
        cr_expect(strchr(err, '\n') == NULL, "one line");
        qimu_trace_row row;
        cr_expect_eq(qimu_trace_next(&r, &row), -1, "an error is final");
        fclose(f);
        cases++;
    }
    fclose(list);
    cr_assert_geq(cases, 30, "only %d cases listed", cases);
}

Test(trace_csv, a_failed_reader_keeps_failing_and_leaves_the_row_untouched)
{
    static const char text[] = TRACE_HEADER "0.0,0,0,0,0,0,0,,,,,,,,0,0,0\n"
                                            "0.0,0,0,0,0,0,0,,,,,,,,0,0,0\n"
                                            "0.1,0,0,0,0,0,0,,,,,,,,0,0,0\n";
    FILE *f = trace_csv_mem(text);
    qimu_trace_reader r;
    qimu_trace_row row;
    cr_assert_eq(qimu_trace_open(&r, f, "x"), 0);
    cr_assert_eq(qimu_trace_next(&r, &row), 1);
    row.t_s = 42.0;
    cr_assert_eq(qimu_trace_next(&r, &row), -1);
    cr_assert_str_eq(qimu_trace_error(&r),
                     "x:9: time goes backwards or stands still: t = 0 after 0");
    cr_assert_eq(qimu_trace_next(&r, &row), -1);
    cr_assert(row.t_s == 42.0);
    fclose(f);
}

/* Every committed trace (gzip) reads through the C reader via a pipe, to its end. */
Test(trace_csv, reads_every_committed_trace_through_gzip)
{
    glob_t g;
    cr_assert_eq(glob("tests/data/*.csv.gz", 0, NULL, &g), 0, "no tests/data/*.csv.gz");
    cr_assert_geq(g.gl_pathc, 12);
    for (size_t i = 0; i < g.gl_pathc; i++) {
        char cmd[512];
        snprintf(cmd, sizeof cmd, "gzip -dc '%s'", g.gl_pathv[i]);
        FILE *f = popen(cmd, "r");
        cr_assert_not_null(f);
        qimu_trace_reader r;
        qimu_trace_row row;
        long rows = 0, mag_rows = 0;
        int rc;
        cr_assert_eq(qimu_trace_open(&r, f, g.gl_pathv[i]), 0, "%s", qimu_trace_error(&r));
        cr_assert_str_eq(qimu_trace_meta(&r, "source"), "sim");
        long header_lines = r.line;
        while ((rc = qimu_trace_next(&r, &row)) == 1) {
            rows++;
            mag_rows += row.has_mag;
            cr_expect(row.has_quat && row.truth, "%s:%ld: no truth", g.gl_pathv[i], r.line);
        }
        cr_expect_eq(rc, 0, "%s", qimu_trace_error(&r));
        cr_expect_eq(pclose(f), 0, "gzip failed on %s", g.gl_pathv[i]);
        cr_expect_gt(rows, 5000, "%s: %ld rows", g.gl_pathv[i], rows);
        cr_expect_eq(r.line - header_lines, rows);
        cr_expect_gt(mag_rows, 0, "%s has no magnetometer rows", g.gl_pathv[i]);
    }
    globfree(&g);
}

/* Opens n bytes of text (NUL bytes included) as a stream. */
static FILE *trace_csv_bytes(const char *text, size_t n)
{
    FILE *f = fmemopen((void *)text, n, "r");
    cr_assert_not_null(f);
    return f;
}

Test(trace_csv, a_crlf_line_end_is_named)
{
    static const char header_crlf[] = "# qimu-trace 1\r\n";
    FILE *f = trace_csv_mem(header_crlf);
    qimu_trace_reader r;
    cr_assert_eq(qimu_trace_open(&r, f, "dos.csv"), -1);
    cr_assert_str_eq(qimu_trace_error(&r), "dos.csv:1: the line ends with CR LF; traces have \\n "
                                           "line ends (convert with dos2unix)");
    fclose(f);

    static const char row_crlf[] = TRACE_HEADER "0.0,0,0,0,0,0,1,,,,,,,,0,0,0\n"
                                                "0.1,0,0,0,0,0,1,,,,,,,,0,0,0\r\n";
    f = trace_csv_mem(row_crlf);
    qimu_trace_row row;
    cr_assert_eq(qimu_trace_open(&r, f, "dos.csv"), 0, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), -1);
    cr_assert_str_eq(qimu_trace_error(&r), "dos.csv:9: the line ends with CR LF; traces have \\n "
                                           "line ends (convert with dos2unix)");
    fclose(f);
}

Test(trace_csv, a_nul_byte_is_named_with_its_line)
{
    static const char text[] = TRACE_HEADER "0.0,0,0,0,0,0,1,,,,,,,,0,0,0\n"
                                            "0.1,0,0\0,0,0,0,1,,,,,,,,0,0,0\n"
                                            "0.2,0,0,0,0,0,1,,,,,,,,0,0,0\n";
    FILE *f = trace_csv_bytes(text, sizeof text - 1);
    qimu_trace_reader r;
    qimu_trace_row row;
    cr_assert_eq(qimu_trace_open(&r, f, "bin.csv"), 0, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), -1);
    cr_assert_str_eq(qimu_trace_error(&r), "bin.csv:9: the line contains a NUL byte (a binary "
                                           "file?)");
    fclose(f);

    /* A NUL in the last line, which has no newline either: the NUL is the first problem. */
    static const char last[] = TRACE_HEADER "0.0,0,0,0,0,0,1,,,,,,,,0,0\0";
    f = trace_csv_bytes(last, sizeof last - 1);
    cr_assert_eq(qimu_trace_open(&r, f, "bin.csv"), 0, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), -1);
    cr_assert_str_eq(qimu_trace_error(&r), "bin.csv:8: the line contains a NUL byte (a binary "
                                           "file?)");
    fclose(f);
}

Test(trace_csv, a_read_error_says_why)
{
    FILE *f = fopen("tests/data", "r"); /* a directory: fopen works, reading fails */
    cr_assert_not_null(f, "run from the repository root");
    qimu_trace_reader r;
    cr_assert_eq(qimu_trace_open(&r, f, "tests/data"), -1);
    cr_assert_str_eq(qimu_trace_error(&r), "tests/data:1: read error: Is a directory");
    fclose(f);
}

/* The writer (trace_csv.h): the exact bytes of a header and two rows, read back by the reader
 * with every float as it was written. */
Test(trace_csv, the_writer_writes_what_the_reader_reads)
{
    char *text = NULL;
    size_t size = 0;
    FILE *f = open_memstream(&text, &size);
    cr_assert_not_null(f);
    cr_assert_eq(qimu_trace_write_start(f), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "earth_frame", "%s", "NED"), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "rate_hz", "%.6g", 104.0), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "source", "%s", "recorded"), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "Bad Key", "%s", "x"), -1);
    cr_assert_eq(qimu_trace_write_columns(f), 0);
    const float g[3] = {0.1f, -1.0f / 3.0f, 1e-7f}, a[3] = {0.0f, -9.80665f, 1e4f};
    const float m[3] = {21.3f, -0.5f, 40.0f}, q[4] = {0.5f, -0.5f, 0.5f, 0.5f};
    qimu_trace_row w[2];
    memset(w, 0, sizeof w);
    for (int r = 0; r < 2; r++) {
        w[r].t_s = r * 0.0096153846;
        for (int i = 0; i < 3; i++) {
            w[r].gyr_rad_s[i] = (double)g[i];
            w[r].acc_m_s2[i] = (double)a[i];
            w[r].mag_ut[i] = (double)m[i];
        }
        for (int i = 0; i < 4; i++)
            w[r].quat[i] = (double)q[i];
    }
    w[0].has_mag = w[0].has_quat = w[0].truth = w[0].eval = w[0].rest = 1;
    for (int r = 0; r < 2; r++)
        cr_assert_eq(qimu_trace_write_row(f, &w[r]), 0);
    cr_assert_eq(fclose(f), 0);
    cr_assert_str_eq(text, "# qimu-trace 1\n"
                           "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth\n"
                           "# earth_frame: NED\n"
                           "# rate_hz: 104\n"
                           "# source: recorded\n"
                           "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest\n"
                           "0.000000000,0.100000001,-0.333333343,1.00000001e-07,0,-9.80665016,"
                           "10000,21.2999992,-0.5,40,0.5,-0.5,0.5,0.5,1,1,1\n"
                           "0.009615385,0.100000001,-0.333333343,1.00000001e-07,0,-9.80665016,"
                           "10000,,,,,,,,0,0,0\n");

    qimu_trace_reader rd;
    qimu_trace_row row;
    f = trace_csv_mem(text);
    cr_assert_eq(qimu_trace_open(&rd, f, "written.csv"), 0, "%s", qimu_trace_error(&rd));
    cr_assert_str_eq(qimu_trace_meta(&rd, "earth_frame"), "NED");
    for (int r = 0; r < 2; r++) {
        cr_assert_eq(qimu_trace_next(&rd, &row), 1, "%s", qimu_trace_error(&rd));
        for (int i = 0; i < 3; i++) {
            cr_assert((float)row.gyr_rad_s[i] == g[i] && (float)row.acc_m_s2[i] == a[i]);
            cr_assert(r == 1 ? isnan(row.mag_ut[i]) : (float)row.mag_ut[i] == m[i]);
        }
        cr_assert(r == 1 ? !row.has_quat : (float)row.quat[1] == q[1]);
        cr_assert(row.truth == w[r].truth && row.eval == w[r].eval && row.rest == w[r].rest);
    }
    cr_assert_eq(qimu_trace_next(&rd, &row), 0, "%s", qimu_trace_error(&rd));
    fclose(f);
    free(text);
}

Test(trace_csv, the_writer_reports_a_stream_error)
{
    FILE *f = fopen("/dev/null", "r"); /* read-only: every write fails */
    cr_assert_not_null(f);
    qimu_trace_row row;
    memset(&row, 0, sizeof row);
    cr_assert_eq(qimu_trace_write_start(f), -1);
    cr_assert_eq(qimu_trace_write_row(f, &row), -1);
    fclose(f);
}

/* Version 2: the estimate columns written and read back, a float estimate the same float; the
 * flags and the bias may be empty, and a row keeps its v1 fields. */
Test(trace_csv, writes_and_reads_the_estimate_columns)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    cr_assert_not_null(f);
    cr_assert_eq(qimu_trace_write_start_estimate(f), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "earth_frame", "%s", "ENU"), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "rate_hz", "%s", "100"), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "source", "%s", "sim"), 0);
    cr_assert_eq(qimu_trace_write_meta(f, "estimate_earth_frame", "%s", "NWU"), 0);
    cr_assert_eq(qimu_trace_write_columns_estimate(f), 0);
    const float q[4] = {0.70710677f, -1.0f / 3.0f, 1e-7f, 0.62360954f};
    const float b[3] = {1e-4f, -2.5e-3f, 0.0f};
    qimu_trace_row w;
    memset(&w, 0, sizeof w);
    w.gyr_rad_s[2] = 0.5;
    w.acc_m_s2[2] = 9.8;
    qimu_trace_estimate e[2] = {{{0}, 0x13, {0}, 1}, {{0}, -1, {NAN, NAN, NAN}, 0}};
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 4; i++)
            e[k].quat[i] = (double)q[i];
    for (int i = 0; i < 3; i++)
        e[0].bias_rad_s[i] = (double)b[i];
    for (int k = 0; k < 2; k++) {
        w.t_s = 0.01 * k;
        cr_assert_eq(qimu_trace_write_row_estimate(f, &w, &e[k]), 0);
    }
    cr_assert_eq(fclose(f), 0);
    const char *rows = strstr(text, "est_bias_z\n");
    cr_assert_not_null(rows);
    cr_assert_str_eq(rows + strlen("est_bias_z\n"),
                     "0.000000000,0,0,0.5,0,0,9.8,,,,,,,,0,0,0,0.707106769,-0.333333343,"
                     "1.00000001e-07,0.623609543,19,9.99999975e-05,-0.00249999994,0\n"
                     "0.010000000,0,0,0.5,0,0,9.8,,,,,,,,0,0,0,0.707106769,-0.333333343,"
                     "1.00000001e-07,0.623609543,,,,\n");

    qimu_trace_reader rd;
    qimu_trace_row row;
    f = trace_csv_mem(text);
    cr_assert_eq(qimu_trace_open(&rd, f, "est.csv"), 0, "%s", qimu_trace_error(&rd));
    for (int k = 0; k < 2; k++) {
        cr_assert_eq(qimu_trace_next(&rd, &row), 1, "%s", qimu_trace_error(&rd));
        cr_assert(row.has_estimate && (float)row.acc_m_s2[2] == 9.8f);
        for (int i = 0; i < 4; i++)
            cr_assert((float)row.est.quat[i] == q[i], "est_q %d", i);
        cr_assert_eq(row.est.flags, e[k].flags);
        cr_assert_eq(row.est.has_bias, k == 0);
        for (int i = 0; i < 3; i++)
            cr_assert(k == 1 ? isnan(row.est.bias_rad_s[i]) : (float)row.est.bias_rad_s[i] == b[i]);
    }
    cr_assert_eq(qimu_trace_next(&rd, &row), 0, "%s", qimu_trace_error(&rd));
    fclose(f);
    free(text);
}

/* A version 1 file is read as before: no estimate in its rows. */
Test(trace_csv, a_version_1_row_has_no_estimate)
{
    static const char text[] = TRACE_HEADER "0.000000,0,0,0,0,0,9.8,,,,,,,,0,0,0\n";
    FILE *f = trace_csv_mem(text);
    qimu_trace_reader r;
    qimu_trace_row row;
    cr_assert_eq(qimu_trace_open(&r, f, "v1.csv"), 0, "%s", qimu_trace_error(&r));
    cr_assert_eq(qimu_trace_next(&r, &row), 1, "%s", qimu_trace_error(&r));
    cr_assert(!row.has_estimate);
    cr_assert_str_eq(qimu_trace_meta_key(&r, 0), "earth_frame");
    cr_assert_null(qimu_trace_meta_key(&r, 4));
    fclose(f);
}
