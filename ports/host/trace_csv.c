/* SPDX-License-Identifier: MIT */
/* Reader and writer of qimu traces: docs/trace-format.md. The reader's rules and their order
 * within a row are those of host_tools/src/qimu/trace.py, so both readers name the same line for
 * a bad file. */
#include "trace_csv.h"

#include "numfmt.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

static const char MAGIC[] = "# qimu-trace";
static const char UNITS_LINE[] =
    "# units: t s; gyr rad/s; acc m/s^2; mag uT; quat wxyz sensor->earth";
static const char COLUMN_LINE[] = "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,truth,eval,rest";
static const char EST_COLUMNS[] =
    ",est_qw,est_qx,est_qy,est_qz,est_flags,est_bias_x,est_bias_y,est_bias_z";
static const char *const COLUMN[QIMU_TRACE_COLUMNS] = {"t",  "gx", "gy",    "gz",   "ax",  "ay",
                                                       "az", "mx", "my",    "mz",   "qw",  "qx",
                                                       "qy", "qz", "truth", "eval", "rest"};
static const char *const REQUIRED[] = {"earth_frame", "rate_hz", "source"};
#define N_NUMBERS 14 /* columns before the three flags */

static int fail(qimu_trace_reader *r, long line, const char *fmt, ...)
{
    /* A message longer than the buffer is cut, never overrun. */
    int n = snprintf(r->error, sizeof r->error, "%s:%ld: ", r->name, line);
    if (n > 0 && (size_t)n < sizeof r->error) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(r->error + n, sizeof r->error - (size_t)n, fmt, ap);
        va_end(ap);
    }
    r->failed = 1;
    return -1;
}

/* Reads one line into r->buf without its newline. 1: a line, 0: end of file, -1: error. A line
 * with a NUL byte or a CR LF end is named as such (the format is text with \n line ends).
 * fgets() reads the line at once; the buffer is filled with a byte that is neither NUL nor a
 * newline first, so that its newline, or without one the NUL fgets() ends with (the last NUL
 * in the buffer: the line's own NULs come before it), gives the line's length. */
#define READ_FILL 0x01
static int read_line(qimu_trace_reader *r)
{
    const size_t cap = sizeof r->buf; /* QIMU_TRACE_MAX_LINE + 1 characters, then the NUL */
    memset(r->buf, READ_FILL, cap);
    if (fgets(r->buf, (int)cap, r->f) == NULL) {
        if (ferror(r->f))
            return fail(r, r->line + 1, "read error: %s", strerror(errno));
        return 0;
    }
    const char *nl = memchr(r->buf, '\n', cap - 1);
    size_t len;
    if (nl != NULL) {
        len = (size_t)(nl - r->buf);
    } else {
        len = cap - 1;
        while (len > 0 && r->buf[len] != '\0')
            len--;
    }
    if (nl == NULL && ferror(r->f))
        return fail(r, r->line + 1, "read error: %s", strerror(errno));
    r->line++;
    if (len > QIMU_TRACE_MAX_LINE)
        return fail(r, r->line, "line longer than %d characters", QIMU_TRACE_MAX_LINE);
    if (memchr(r->buf, '\0', len) != NULL)
        return fail(r, r->line, "the line contains a NUL byte (a binary file?)");
    if (nl == NULL)
        return fail(r, r->line, "the last line does not end with a newline (truncated file?)");
    r->buf[len] = '\0';
    if (len > 0 && r->buf[len - 1] == '\r')
        return fail(r, r->line,
                    "the line ends with CR LF; traces have \\n line ends (convert with dos2unix)");
    return 1;
}

/* Python's str.strip() on ASCII whitespace, in place; returns the start. */
static char *strip(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    size_t n = strlen(s);
    while (n > 0 && isspace((unsigned char)s[n - 1]))
        s[--n] = '\0';
    return s;
}

/* "nan", "inf", "infinity" in any case, with signs or spaces around: named in the message. */
static int is_nan_or_inf_word(const char *s)
{
    char word[16];
    size_t n = 0;
    while (isspace((unsigned char)*s))
        s++;
    while (*s == '+' || *s == '-')
        s++;
    while (*s != '\0' && !isspace((unsigned char)*s) && n + 1 < sizeof word)
        word[n++] = (char)tolower((unsigned char)*s++);
    word[n] = '\0';
    while (isspace((unsigned char)*s))
        s++;
    return *s == '\0' &&
           (strcmp(word, "nan") == 0 || strcmp(word, "inf") == 0 || strcmp(word, "infinity") == 0);
}

static int is_key(const char *s)
{
    if (*s == '\0')
        return 0;
    for (; *s != '\0'; s++)
        if (!(islower((unsigned char)*s) || isdigit((unsigned char)*s) || *s == '_'))
            return 0;
    return 1;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

static int check_value(qimu_trace_reader *r, const char *key, const char *value)
{
    if (strcmp(key, "earth_frame") == 0 && strcmp(value, "ENU") != 0 && strcmp(value, "NED") != 0 &&
        strcmp(value, "NWU") != 0)
        return fail(r, r->line, "earth_frame '%s' is not one of ENU, NED, NWU", value);
    if (strcmp(key, "source") == 0 && strcmp(value, "sim") != 0 && strcmp(value, "recorded") != 0)
        return fail(r, r->line, "source '%s' is not one of sim, recorded", value);
    if (ends_with(key, "_hz") || ends_with(key, "_range_rad_s") || ends_with(key, "_range_m_s2") ||
        ends_with(key, "_range_ut")) {
        double v = 0.0;
        (void)qimu_parse_decimal(value, &v);
        if (!(v > 0.0) || !isfinite(v))
            return fail(r, r->line, "%s '%s' is not a positive number", key, value);
    }
    return 0;
}

int qimu_trace_open(qimu_trace_reader *r, FILE *f, const char *name)
{
    memset(r, 0, sizeof *r);
    r->f = f;
    snprintf(r->name, sizeof r->name, "%s", name);
    int rc = read_line(r);
    if (rc < 0)
        return -1;
    if (rc == 0)
        return fail(r, 1, "empty file: not a qimu trace");
    if (strncmp(r->buf, MAGIC, sizeof MAGIC - 1) != 0)
        return fail(r, 1, "not a qimu trace (line 1 must be '%s N', N one of 1, 2)", MAGIC);
    const char *version = strip(r->buf + sizeof MAGIC - 1);
    int v2 = strcmp(version, "2") == 0;
    if (strcmp(version, "1") != 0 && !v2)
        return fail(r, 1, "unknown format version '%s' (this reader knows 1, 2)", version);
    rc = read_line(r);
    if (rc < 0)
        return -1;
    if (rc == 0 || strcmp(r->buf, UNITS_LINE) != 0)
        return fail(r, 2, "line 2 must be '%s'", UNITS_LINE);
    for (;;) {
        rc = read_line(r);
        if (rc < 0)
            return -1;
        if (rc == 0 || r->buf[0] != '#')
            break;
        char *text = strip(r->buf + 1);
        char *colon = strchr(text, ':');
        if (colon == NULL)
            return fail(r, r->line, "header line is not '# key: value' with key [a-z0-9_]+");
        *colon = '\0';
        char *key = strip(text), *value = strip(colon + 1);
        if (!is_key(key))
            return fail(r, r->line, "header line is not '# key: value' with key [a-z0-9_]+");
        if (qimu_trace_meta(r, key) != NULL)
            return fail(r, r->line, "header key '%s' given twice", key);
        if (check_value(r, key, value) != 0)
            return -1;
        if (r->n_meta == QIMU_TRACE_MAX_META || strlen(key) >= QIMU_TRACE_MAX_KEY ||
            strlen(value) >= QIMU_TRACE_MAX_VALUE)
            return fail(r, r->line, "header too large for this reader (%d keys, %d characters)",
                        QIMU_TRACE_MAX_META, QIMU_TRACE_MAX_VALUE - 1);
        strcpy(r->key[r->n_meta], key);
        strcpy(r->value[r->n_meta], value);
        r->n_meta++;
    }
    long here = rc == 0 ? r->line + 1 : r->line;
    for (size_t i = 0; i < sizeof REQUIRED / sizeof REQUIRED[0]; i++)
        if (qimu_trace_meta(r, REQUIRED[i]) == NULL)
            return fail(r, here, "header lacks the required key '%s'", REQUIRED[i]);
    size_t n_col = sizeof COLUMN_LINE - 1;
    r->with_estimate = v2 && rc != 0 && strncmp(r->buf, COLUMN_LINE, n_col) == 0 &&
                       strcmp(r->buf + n_col, EST_COLUMNS) == 0;
    if (rc == 0 || (strcmp(r->buf, COLUMN_LINE) != 0 && !r->with_estimate))
        return fail(r, here, "expected the column line '%s'%s%s%s", COLUMN_LINE,
                    v2 ? " (version 2: or with '" : "", v2 ? EST_COLUMNS : "", v2 ? "')" : "");
    const char *frame = qimu_trace_meta(r, "estimate_earth_frame");
    if (r->with_estimate && frame == NULL)
        return fail(r, here, "the estimate columns need the header key 'estimate_earth_frame'");
    if (r->with_estimate && strcmp(frame, "ENU") != 0 && strcmp(frame, "NED") != 0 &&
        strcmp(frame, "NWU") != 0)
        return fail(r, here, "estimate_earth_frame '%s' is not one of ENU, NED, NWU", frame);
    return 0;
}

static int all_nan(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isnan(v[i]))
            return 0;
    return 1;
}

static int any_nan(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (isnan(v[i]))
            return 1;
    return 0;
}

static int any_inf(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (isinf(v[i]))
            return 1;
    return 0;
}

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* The row rules in the order of trace.py's _validate(). */
static int check_row(qimu_trace_reader *r, const qimu_trace_row *w)
{
    if (!isfinite(w->t_s))
        return fail(r, r->line, "t is missing or not finite");
    if (!all_finite(w->gyr_rad_s, 3))
        return fail(r, r->line, "gyr is missing or not finite");
    if (!all_finite(w->acc_m_s2, 3))
        return fail(r, r->line, "acc is missing or not finite");
    if (r->rows > 0 && !(w->t_s > r->last_t))
        return fail(r, r->line, "time goes backwards or stands still: t = %.15g after %.15g",
                    w->t_s, r->last_t);
    if (any_nan(w->mag_ut, 3) && !all_nan(w->mag_ut, 3))
        return fail(r, r->line, "mag is partly empty: give all 3 values or none");
    if (any_inf(w->mag_ut, 3))
        return fail(r, r->line, "mag is not finite");
    if (any_nan(w->quat, 4) && !all_nan(w->quat, 4))
        return fail(r, r->line, "quat is partly empty: give all 4 values or none");
    if (any_inf(w->quat, 4))
        return fail(r, r->line, "quat is not finite");
    if (w->has_quat) {
        const double *q = w->quat;
        double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (fabs(norm - 1.0) > QIMU_TRACE_QUAT_NORM_TOL)
            return fail(r, r->line, "truth quaternion norm differs from 1 by more than %g",
                        QIMU_TRACE_QUAT_NORM_TOL);
    }
    if (w->truth && !w->has_quat)
        return fail(r, r->line, "truth = 1 but the quaternion is empty");
    if (w->eval && !w->truth)
        return fail(r, r->line, "eval = 1 needs truth = 1");
    return 0;
}

#define MAX_FIELDS (QIMU_TRACE_COLUMNS + QIMU_TRACE_EST_COLUMNS)

/* Cuts r->buf at its commas into field; the number of fields (more than MAX_FIELDS are
 * counted, not kept). */
static int split_fields(qimu_trace_reader *r, char *field[MAX_FIELDS])
{
    int n = 0;
    for (char *p = r->buf;; p++) {
        if (n < MAX_FIELDS)
            field[n] = p;
        n++;
        p = strchr(p, ',');
        if (p == NULL)
            break;
        *p = '\0';
    }
    return n;
}

/* A number field into *v (empty: NaN), or the error naming the column. */
static int parse_number(qimu_trace_reader *r, const char *name, const char *s, double *v)
{
    if (s[0] == '\0') {
        *v = (double)NAN;
    } else if (qimu_parse_decimal(s, v)) {
        /* a number */
    } else if (is_nan_or_inf_word(s)) {
        return fail(r, r->line,
                    "%s is '%s': NaN/Inf not allowed (leave the field empty for no value)", name,
                    s);
    } else {
        return fail(r, r->line, "%s is '%s', not a number", name, s);
    }
    return 0;
}

static const char *const EST_NAME[QIMU_TRACE_EST_COLUMNS] = {
    "est_qw", "est_qx", "est_qy", "est_qz", "est_flags", "est_bias_x", "est_bias_y", "est_bias_z"};

/* The estimate columns (fields 17..24) into w->est, with their rules (trace.py's order). */
static int parse_estimate(qimu_trace_reader *r, char *const field[MAX_FIELDS], qimu_trace_row *w)
{
    char *const *e = field + QIMU_TRACE_COLUMNS;
    double b[3];
    for (int i = 0; i < 4; i++)
        if (parse_number(r, EST_NAME[i], e[i], &w->est.quat[i]) != 0)
            return -1;
    w->est.flags = -1;
    if (e[4][0] != '\0') {
        char *end;
        errno = 0;
        w->est.flags = strtol(e[4], &end, 10);
        if (!isdigit((unsigned char)e[4][0]) || *end != '\0' || errno != 0)
            return fail(r, r->line, "est_flags is '%s', not a non-negative integer", e[4]);
    }
    for (int i = 0; i < 3; i++)
        if (parse_number(r, EST_NAME[5 + i], e[5 + i], &b[i]) != 0)
            return -1;
    memcpy(w->est.bias_rad_s, b, sizeof b);
    w->est.has_bias = !isnan(b[0]) || !isnan(b[1]) || !isnan(b[2]);
    w->has_estimate = 1;
    return 0;
}

/* The rules of the estimate columns. */
static int check_estimate(qimu_trace_reader *r, const qimu_trace_estimate *e)
{
    const double *q = e->quat;
    if (!all_finite(q, 4))
        return fail(r, r->line, "the estimate quaternion is missing or not finite");
    double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (fabs(norm - 1.0) > QIMU_TRACE_EST_NORM_TOL)
        return fail(r, r->line, "estimate quaternion norm differs from 1 by more than %g",
                    QIMU_TRACE_EST_NORM_TOL);
    if (e->has_bias && any_nan(e->bias_rad_s, 3))
        return fail(r, r->line, "est_bias is partly empty: give all 3 values or none");
    if (any_inf(e->bias_rad_s, 3))
        return fail(r, r->line, "est_bias is not finite");
    return 0;
}

/* The numbers (an empty field is NaN) and the flags of a row of fields, into w. */
static int parse_fields(qimu_trace_reader *r, char *const field[MAX_FIELDS], qimu_trace_row *w)
{
    double num[N_NUMBERS];
    for (int i = 0; i < N_NUMBERS; i++) {
        if (parse_number(r, COLUMN[i], field[i], &num[i]) != 0)
            return -1;
    }
    int flag[3];
    for (int i = 0; i < 3; i++) {
        const char *s = field[N_NUMBERS + i];
        if (strcmp(s, "0") != 0 && strcmp(s, "1") != 0)
            return fail(r, r->line, "flag %s is '%s', expected 0 or 1", COLUMN[N_NUMBERS + i], s);
        flag[i] = s[0] == '1';
    }
    w->t_s = num[0];
    memcpy(w->gyr_rad_s, num + 1, sizeof w->gyr_rad_s);
    memcpy(w->acc_m_s2, num + 4, sizeof w->acc_m_s2);
    memcpy(w->mag_ut, num + 7, sizeof w->mag_ut);
    memcpy(w->quat, num + 10, sizeof w->quat);
    w->has_mag = all_finite(w->mag_ut, 3);
    w->has_quat = all_finite(w->quat, 4);
    w->truth = flag[0];
    w->eval = flag[1];
    w->rest = flag[2];
    return r->with_estimate ? parse_estimate(r, field, w) : 0;
}

int qimu_trace_next(qimu_trace_reader *r, qimu_trace_row *row)
{
    if (r->failed)
        return -1;
    if (r->at_end)
        return 0;
    int rc = read_line(r);
    if (rc < 0)
        return -1;
    if (rc == 0) {
        if (r->rows == 0)
            return fail(r, r->line + 1, "no data rows");
        r->at_end = 1;
        return 0;
    }
    char *field[MAX_FIELDS];
    int n = split_fields(r, field);
    int want = QIMU_TRACE_COLUMNS + (r->with_estimate ? QIMU_TRACE_EST_COLUMNS : 0);
    if (n != want)
        return fail(r, r->line, "%d fields, expected %d", n, want);
    qimu_trace_row w;
    memset(&w, 0, sizeof w); /* all set by parse_fields(); zeroed for the compiler's sake */
    if (parse_fields(r, field, &w) != 0 || check_row(r, &w) != 0 ||
        (w.has_estimate && check_estimate(r, &w.est) != 0))
        return -1;
    r->last_t = w.t_s;
    r->rows++;
    *row = w;
    return 1;
}

const char *qimu_trace_meta(const qimu_trace_reader *r, const char *key)
{
    for (int i = 0; i < r->n_meta; i++)
        if (strcmp(r->key[i], key) == 0)
            return r->value[i];
    return NULL;
}

const char *qimu_trace_meta_key(const qimu_trace_reader *r, int i)
{
    return i >= 0 && i < r->n_meta ? r->key[i] : NULL;
}

const char *qimu_trace_error(const qimu_trace_reader *r)
{
    return r->error;
}

/* ---- writer ------------------------------------------------------------------------------- */

static int written(FILE *f)
{
    return ferror(f) ? -1 : 0;
}

int qimu_trace_write_start(FILE *f)
{
    fprintf(f, "%s 1\n%s\n", MAGIC, UNITS_LINE);
    return written(f);
}

int qimu_trace_write_start_estimate(FILE *f)
{
    fprintf(f, "%s 2\n%s\n", MAGIC, UNITS_LINE);
    return written(f);
}

int qimu_trace_write_meta(FILE *f, const char *key, const char *fmt, ...)
{
    if (!is_key(key))
        return -1;
    fprintf(f, "# %s: ", key);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(f, fmt, ap);
    va_end(ap);
    fputc('\n', f);
    return written(f);
}

int qimu_trace_write_columns(FILE *f)
{
    fprintf(f, "%s\n", COLUMN_LINE);
    return written(f);
}

int qimu_trace_write_columns_estimate(FILE *f)
{
    fprintf(f, "%s%s\n", COLUMN_LINE, EST_COLUMNS);
    return written(f);
}

/* ",v" for each of the n values as %.9g writes them (numfmt.h), or n empty fields. */
static size_t put_values(char *out, const double *v, int n, int present)
{
    size_t k = 0;
    for (int i = 0; i < n; i++) {
        out[k++] = ',';
        if (present)
            k += qimu_fmt_g(&out[k], v[i], 9);
    }
    return k;
}

/* The v1 fields of a row as printf "%.9f", then ",%.9g" per value, then the three flags would
 * write them, without the line end; returns the length. */
static size_t put_fields(char *line, const qimu_trace_row *row)
{
    size_t k = qimu_fmt_fixed(line, row->t_s, 9);
    k += put_values(&line[k], row->gyr_rad_s, 3, 1);
    k += put_values(&line[k], row->acc_m_s2, 3, 1);
    k += put_values(&line[k], row->mag_ut, 3, row->has_mag);
    k += put_values(&line[k], row->quat, 4, row->has_quat);
    const int flag[3] = {row->truth != 0, row->eval != 0, row->rest != 0};
    for (int i = 0; i < 3; i++) {
        line[k++] = ',';
        line[k++] = flag[i] ? '1' : '0';
    }
    return k;
}

int qimu_trace_write_row(FILE *f, const qimu_trace_row *row)
{
    char line[14 * (QIMU_NUMFMT_MAX + 1) + 8];
    size_t k = put_fields(line, row);
    line[k++] = '\n';
    fwrite(line, 1, k, f);
    return written(f);
}

/* The row, then the estimate: its quaternion and bias as ",%.9g" per value, its flags as
 * ",%ld" (or an empty field). */
int qimu_trace_write_row_estimate(FILE *f, const qimu_trace_row *row,
                                  const qimu_trace_estimate *est)
{
    char line[22 * (QIMU_NUMFMT_MAX + 1) + 8];
    size_t k = put_fields(line, row);
    k += put_values(&line[k], est->quat, 4, 1);
    line[k++] = ',';
    if (est->flags >= 0)
        k += qimu_fmt_unsigned(&line[k], (unsigned long)est->flags);
    k += put_values(&line[k], est->bias_rad_s, 3, est->has_bias);
    line[k++] = '\n';
    fwrite(line, 1, k, f);
    return written(f);
}
