/* SPDX-License-Identifier: MIT */
/*
 * qimu-replay: run the qimu filter over a trace (docs/trace-format.md) and write the estimate
 * as a trace (version 2: the input's rows and header, the estimate in its own columns). The
 * estimate quaternion is in the trace's earth frame unless --frame says otherwise; the gyro
 * full scale of the trace header enables the over-range handling.
 */
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/stat.h>
#include <sys/wait.h>

#include "cli_common.h"
#include "filter_run.h"
#include "numfmt.h"
#include "qimu/cf_f32.h"
#include "qimu/version.h"
#include "qimu/wire.h"
#include "serial_out.h"
#include "stream_frames.h"
#include "trace_csv.h"

static void usage(FILE *f)
{
    fprintf(f, "usage: qimu-replay [options] TRACE.csv[.gz]\n"
               "\n"
               "Run the qimu complementary filter over a trace; write the trace with the\n"
               "estimate beside the truth (trace format version 2: columns est_qw..est_qz,\n"
               "quaternion sensor -> earth, est_flags, est_bias_x..z in rad/s).\n"
               "\n"
               "filter:\n");
    qimu_cli_filter_help(f, "trace", "the trace's", "the trace header's gyr_range_rad_s");
    fprintf(f, "                       (mag_rate_hz default: the trace header's mag_rate_hz)\n"
               "time:\n"
               "  --rate HZ            fixed sample rate (default: per-sample dt from column t;\n"
               "                       the header's rate_hz for the first sample)\n"
               "output:\n"
               "  -o, --output FILE    write the trace here, - for stdout (default: stdout, or\n"
               "                       none with --stream)\n"
               "  --stream PORT        send the estimate as wire frames (docs/wire-protocol.md)\n"
               "                       to an existing serial device, to pty:LINK (a new\n"
               "                       pseudo-terminal, LINK a symlink to it) or to - (stdout):\n"
               "                       device info, then per sample a raw and an orientation\n"
               "                       frame, and a status frame every second\n"
               "  --baud BAUD          baud rate of a serial device (default: 921600)\n"
               "  --pace FACTOR        stream at FACTOR times real time; 0: as fast as possible\n"
               "                       (default: 1)\n"
               "  --wait-stdin         with --stream: start sending after a line on stdin (so\n"
               "                       that a reader can open the port first)\n"
               "  --version            print the version and exit\n"
               "  -h, --help           show this help and exit\n"
               "\n"
               "examples:\n"
               "  qimu-replay tests/data/vehicle.csv.gz -o vehicle-est.csv\n"
               "                       (then `qimu plot vehicle-est.csv`, `qimu eval ...`)\n"
               "  qimu-replay --mode 6d --filter q30 trace.csv > est.csv\n"
               "  qimu-replay trace.csv --stream pty:ttyQIMU --wait-stdin\n"
               "                       (then `qimu monitor ttyQIMU` elsewhere, and Enter here)\n");
}

#define die         qimu_cli_die
#define parse_float qimu_cli_float

/* Dies unless path names something readable that is not a directory. */
static void check_trace_path(const char *path)
{
    struct stat sb;
    if (stat(path, &sb) != 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "cannot open trace '%%s': %s", strerror(errno));
        die(msg, path);
    }
    if (S_ISDIR(sb.st_mode)) {
        die("'%s' is a directory, not a trace", path);
    }
}

/* Open a trace: "-" is stdin; a file that starts with the gzip magic bytes is read through
 * gzip -dc whatever its name, as the Python reader decides (docs/trace-format.md). gzip's own
 * messages are dropped: a failed gzip is reported once, by trace_failed(). */
static FILE *open_trace(const char *path, int *piped)
{
    *piped = 0;
    if (strcmp(path, "-") == 0) {
        return stdin;
    }
    check_trace_path(path);
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    unsigned char magic[2];
    if (fread(magic, 1, sizeof magic, f) != sizeof magic || magic[0] != 0x1f || magic[1] != 0x8b) {
        rewind(f);
        return f;
    }
    fclose(f);
    /* Single-quote the name for the shell; a ' inside becomes '\''. */
    char cmd[1200] = "gzip -dc -- '";
    size_t k = strlen(cmd);
    for (const char *c = path; *c != '\0'; c++) {
        if (k + 24 >= sizeof cmd) {
            die("trace name too long: '%s'", path);
        }
        if (*c == '\'') {
            memcpy(cmd + k, "'\\''", 4);
            k += 4;
        } else {
            cmd[k++] = *c;
        }
    }
    snprintf(cmd + k, sizeof cmd - k, "' 2>/dev/null");
    *piped = 1;
    return popen(cmd, "r");
}

/* The trace cannot be read: a failed gzip (a corrupt or cut-off .gz) is the cause when there
 * is one, else the reader's message. */
static void trace_failed(FILE *in, int piped, const char *trace, const char *msg)
    __attribute__((noreturn));
static void trace_failed(FILE *in, int piped, const char *trace, const char *msg)
{
    if (piped) {
        /* Read what gzip still writes, so that it is not cut off by a closed pipe: its exit
         * status then says whether the .gz itself is at fault. */
        char drain[4096];
        while (fread(drain, 1, sizeof drain, in) == sizeof drain) {
        }
        int status = pclose(in);
        if (status == -1 || (WIFEXITED(status) && WEXITSTATUS(status) != 0)) {
            die("cannot read trace '%s': gzip -dc failed (a corrupt or cut-off .gz?)", trace);
        }
    }
    die("%s", msg);
}

/* What the command line asked for. */
typedef struct {
    const char *trace, *out_path, *stream_port;
    double pace;
    unsigned baud;
    int wait_stdin;
    float rate_hz; /* --rate: fixed sample rate [Hz]; 0: dt from column t */
    qimu_cf_config_f32 cfg;
    qimu_cli_filter fopt;
} replay_options;

/* The options that take a value, for the message about one given without it. */
static const char *const VALUED[] = {"--filter", "--mode",   "--frame", "--set",
                                     "--rate",   "--stream", "--baud",  "--pace",
                                     "-o",       "--output", NULL};

/* One option with its value v (NULL when it is the last argument): 1 when consumed (with its
 * value), 0 when a is not one of these. */
static int valued_option(replay_options *o, const char *a, const char *v)
{
    if (v == NULL) {
        return 0;
    } else if (strcmp(a, "--rate") == 0) {
        o->rate_hz = parse_float(v, "--rate");
        if (!(o->rate_hz > 0.0f)) {
            die("--rate must be positive, got '%s'", v);
        }
    } else if (strcmp(a, "--stream") == 0) {
        o->stream_port = v;
    } else if (strcmp(a, "--baud") == 0) {
        char *end;
        unsigned long b = strtoul(v, &end, 10);
        if (*end != '\0' || b == 0 || b > 4000000) {
            die("--baud must be a baud rate, got '%s'", v);
        }
        o->baud = (unsigned)b;
    } else if (strcmp(a, "--pace") == 0) {
        o->pace = parse_float(v, "--pace");
        if (!(o->pace >= 0.0) || o->pace > 1000.0) {
            die("--pace must be between 0 (as fast as possible) and 1000, got '%s'", v);
        }
    } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
        o->out_path = v;
    } else {
        return 0;
    }
    return 1;
}

/* --help and --version: print and exit. */
static void help_or_version(const char *a)
{
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
        usage(stdout);
    } else if (strcmp(a, "--version") == 0) {
        printf("qimu-replay %s\n", QIMU_VERSION_STRING);
    } else {
        return;
    }
    qimu_cli_check_stdout();
    exit(0);
}

static void parse_options(replay_options *o, int argc, char **argv)
{
    memset(o, 0, sizeof *o);
    o->pace = 1.0;
    o->baud = 921600;
    qimu_cf_config_default_f32(&o->cfg);
    qimu_cli_filter_init(&o->fopt);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        help_or_version(a);
        if (qimu_cli_filter_option(&o->fopt, &o->cfg, argc, argv, &i)) {
            continue;
        } else if (valued_option(o, a, v)) {
            i++;
        } else if (strcmp(a, "--wait-stdin") == 0) {
            o->wait_stdin = 1;
        } else if (a[0] == '-' && a[1] != '\0') {
            qimu_cli_bad_option(a, v != NULL, VALUED);
        } else if (o->trace == NULL) {
            o->trace = a;
        } else {
            die("more than one trace given: '%s'", a);
        }
    }
    if (o->trace == NULL) {
        die("%s", "no trace given (see --help)");
    }
}

/* The filter configuration: the options on what the trace header says (earth frame, gyro
 * range, magnetometer rate, sample rate), where the options did not say it themselves. */
static void config_from_header(const replay_options *o, const qimu_trace_reader *rd,
                               qimu_cf_config_f32 *cfg)
{
    *cfg = o->cfg;
    const char *frame = qimu_trace_meta(rd, "earth_frame");
    if (!o->fopt.frame_given && frame != NULL) {
        cfg->earth_frame = strcmp(frame, "NED") == 0   ? QIMU_EARTH_NED
                           : strcmp(frame, "NWU") == 0 ? QIMU_EARTH_NWU
                                                       : QIMU_EARTH_ENU;
    }
    const char *range = qimu_trace_meta(rd, "gyr_range_rad_s");
    if (!o->fopt.gyro_range_given && range != NULL) {
        cfg->gyro_range_rad_s = parse_float(range, "header gyr_range_rad_s");
    }
    const char *mag_rate = qimu_trace_meta(rd, "mag_rate_hz");
    if (!o->fopt.mag_rate_given && mag_rate != NULL) {
        cfg->mag_rate_hz = parse_float(mag_rate, "header mag_rate_hz");
    }
    const char *rate_hz = qimu_trace_meta(rd, "rate_hz");
    if (o->rate_hz > 0.0f) {
        cfg->sample_rate_hz = o->rate_hz;
    } else if (rate_hz != NULL) {
        cfg->sample_rate_hz = parse_float(rate_hz, "header rate_hz");
    }
}

static const char *const FRAME_NAME[] = {"ENU", "NED", "NWU"};

/* The output trace's header: the input's keys (but those of an earlier estimate), then what
 * the estimate is (docs/trace-format.md, version 2). */
static void write_header(FILE *out, const replay_options *o, const qimu_trace_reader *rd,
                         const qimu_cf_config_f32 *cfg)
{
    qimu_trace_write_start_estimate(out);
    const char *key;
    for (int i = 0; (key = qimu_trace_meta_key(rd, i)) != NULL; i++) {
        if (strcmp(key, "estimator") != 0 && strcmp(key, "estimate_earth_frame") != 0 &&
            strcmp(key, "estimate_mode") != 0) {
            qimu_trace_write_meta(out, key, "%s", qimu_trace_meta(rd, key));
        }
    }
    const char *mode = o->fopt.use_mag ? "9d" : "6d";
    char rate[32] = "";
    if (o->rate_hz > 0.0f) {
        snprintf(rate, sizeof rate, " --rate %g", (double)o->rate_hz);
    }
    qimu_trace_write_meta(out, "estimator", "qimu-replay %s --filter %s --mode %s%s",
                          QIMU_VERSION_STRING, o->fopt.use_q30 ? "q30" : "f32", mode, rate);
    qimu_trace_write_meta(out, "estimate_earth_frame", "%s", FRAME_NAME[cfg->earth_frame]);
    qimu_trace_write_meta(out, "estimate_mode", "%s", mode);
    qimu_trace_write_columns_estimate(out);
}

/* The trace output (NULL: none) with its header; *name is what a write error names. */
static FILE *open_csv(const replay_options *o, const qimu_trace_reader *rd,
                      const qimu_cf_config_f32 *cfg, const char **name)
{
    const char *path = o->out_path;
    *name = "stdout";
    if (path != NULL && strcmp(path, "-") == 0) {
        path = NULL; /* -o -: stdout */
    } else if (path == NULL && o->stream_port != NULL) {
        *name = NULL; /* --stream alone: no CSV */
    }
    if (*name != NULL && path == NULL && o->stream_port != NULL &&
        strcmp(o->stream_port, "-") == 0) {
        die("%s", "--stream - and the CSV both want stdout: give -o FILE for the CSV");
    }
    FILE *out = *name != NULL ? stdout : NULL;
    if (path != NULL) {
        *name = path;
        if ((out = fopen(path, "w")) == NULL) {
            char msg[160];
            snprintf(msg, sizeof msg, "cannot write '%%s': %s", strerror(errno));
            die(msg, path);
        }
    }
    if (out != NULL) {
        write_header(out, o, rd, cfg);
    }
    return out;
}

/* The wire stream of a replay: frames go to a serial device or a pty. */
typedef struct {
    qimu_stream s;
    qimu_pacer pacer;
    double pace;
    /* LSB of the raw frames: of a 16-bit sensor at the trace's full scale */
    double gyro_rad_s_per_lsb, accel_m_s2_per_lsb, mag_ut_per_lsb;
    uint32_t accel_rejected, mag_rejected;
    double t_status;
} replay_stream;

static void write_failed(const char *name)
{
    char msg[160];
    snprintf(msg, sizeof msg, "cannot write to %%s: %s", strerror(errno != 0 ? errno : EIO));
    die(msg, name);
}

static void stream_check(int rc)
{
    if (rc != 0) {
        die("cannot write to the stream: %s", strerror(errno));
    }
}

/* A header full scale over the 16-bit counts of a raw frame, or fallback without the key. */
static double lsb_of(const qimu_trace_reader *rd, const char *key, float fallback)
{
    char what[48];
    snprintf(what, sizeof what, "header %s", key);
    const char *v = qimu_trace_meta(rd, key);
    return (v != NULL ? parse_float(v, what) : fallback) / 32768.0;
}

/* --stream: open the port, wait for the start line, send the device info. */
static void open_stream(replay_stream *st, const replay_options *o, const qimu_trace_reader *rd,
                        const qimu_cf_config_f32 *cfg)
{
    char err[256];
    if (qimu_stream_open(&st->s, o->stream_port, o->baud, 0, err, sizeof err) != 0) {
        die("%s", err);
    }
    /* Without a full scale in the header, one that keeps +-2000 deg/s, +-16 g and +-1600 uT. */
    st->gyro_rad_s_per_lsb = lsb_of(rd, "gyr_range_rad_s", 34.9066f);
    st->accel_m_s2_per_lsb = lsb_of(rd, "acc_range_m_s2", 156.9064f);
    st->mag_ut_per_lsb = lsb_of(rd, "mag_range_ut", 1600.0f);
    st->pace = o->pace;
    if (o->wait_stdin) {
        char line[16];
        if (fgets(line, sizeof line, stdin) == NULL) {
            die("%s", "--wait-stdin: stdin closed before the start line");
        }
    }
    const char *preset = qimu_trace_meta(rd, "preset");
    stream_check(qimu_stream_device_info(&st->s, 0, (double)cfg->sample_rate_hz, cfg->earth_frame,
                                         o->fopt.use_q30 ? QIMU_WIRE_CORE_Q30 : QIMU_WIRE_CORE_F32,
                                         preset != NULL ? preset : "replay"));
    qimu_stream_set_internals_rate(&st->s, (double)cfg->sample_rate_hz);
    if (o->pace > 0.0) {
        qimu_pacer_init(&st->pacer, (double)cfg->sample_rate_hz * o->pace);
    }
}

static void stream_sample(replay_stream *st, const qimu_filter_run *filt, const qimu_filter_out *fo,
                          const qimu_trace_row *row, const qimu_vec3_f32 *mag_ut, int use_mag)
{
    uint32_t t_us = (uint32_t)(uint64_t)llround(row->t_s * 1e6);
    if (st->pace > 0.0) {
        qimu_pacer_wait(&st->pacer);
    }
    qimu_wire_raw raw;
    memset(&raw, 0, sizeof raw);
    for (int i = 0; i < 3; i++) {
        raw.gyro[i] = qimu_stream_to_lsb(row->gyr_rad_s[i], st->gyro_rad_s_per_lsb);
        raw.accel[i] = qimu_stream_to_lsb(row->acc_m_s2[i], st->accel_m_s2_per_lsb);
        raw.mag[i] =
            use_mag && row->has_mag ? qimu_stream_to_lsb(row->mag_ut[i], st->mag_ut_per_lsb) : 0;
    }
    raw.gyro_scale_rad_s = (float)st->gyro_rad_s_per_lsb;
    raw.accel_scale_m_s2 = (float)st->accel_m_s2_per_lsb;
    raw.mag_scale_ut = (float)st->mag_ut_per_lsb;
    raw.flags = use_mag && row->has_mag ? QIMU_WIRE_RFLAG_MAG_VALID : 0u;
    stream_check(qimu_stream_raw(&st->s, t_us, &raw));
    stream_check(qimu_stream_orientation(&st->s, t_us, fo->q, fo->flags, use_mag && row->has_mag));
    const qimu_vec3_f32 *heading_mag = qimu_stream_heading_mag(&st->s, mag_ut);
    if (qimu_stream_internals_due(&st->s)) {
        qimu_wire_internals in;
        qimu_filter_run_internals(filt, heading_mag, &in);
        stream_check(qimu_stream_internals(&st->s, t_us, &in));
    }

    st->accel_rejected += (fo->flags & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    st->mag_rejected += (fo->flags & QIMU_CF_FLAG_MAG_REJECTED) != 0;
    if (row->t_s >= st->t_status) {
        qimu_wire_status s;
        memset(&s, 0, sizeof s);
        s.accel_rejected = st->accel_rejected;
        s.mag_rejected = st->mag_rejected;
        s.invalid_samples = fo->skipped.samples;
        stream_check(qimu_stream_status(&st->s, t_us, fo->bias_rad_s, &s));
        st->t_status = row->t_s + 1.0;
    }
}

/* Every row through the filter, to the CSV (out, may be NULL) and the stream (st, may be NULL);
 * the reader's last return (0 at the end, -1 on an error). */
static int replay_rows(qimu_trace_reader *rd, qimu_filter_run *filt, const replay_options *o,
                       FILE *out, const char *out_name, replay_stream *st)
{
    qimu_trace_row row;
    double t_prev = 0.0;
    long n = 0;
    int rc;
    while ((rc = qimu_trace_next(rd, &row)) == 1) {
        qimu_vec3_f32 g = {(float)row.gyr_rad_s[0], (float)row.gyr_rad_s[1],
                           (float)row.gyr_rad_s[2]};
        qimu_vec3_f32 a = {(float)row.acc_m_s2[0], (float)row.acc_m_s2[1], (float)row.acc_m_s2[2]};
        qimu_vec3_f32 m = {(float)row.mag_ut[0], (float)row.mag_ut[1], (float)row.mag_ut[2]};
        const qimu_vec3_f32 *mp = o->fopt.use_mag && row.has_mag ? &m : NULL;
        int fixed_rate = o->rate_hz > 0.0f || n == 0;
        qimu_filter_out fo;
        qimu_filter_run_update(filt, &g, &a, mp, fixed_rate, (float)(row.t_s - t_prev), &fo);
        t_prev = row.t_s;
        n++;
        if (out != NULL) {
            qimu_trace_estimate est = {
                {(double)fo.q.w, (double)fo.q.x, (double)fo.q.y, (double)fo.q.z},
                (long)fo.flags,
                {(double)fo.bias_rad_s.x, (double)fo.bias_rad_s.y, (double)fo.bias_rad_s.z},
                1};
            if (qimu_trace_write_row_estimate(out, &row, &est) != 0) {
                write_failed(out_name);
            }
        }
        if (st != NULL) {
            stream_sample(st, filt, &fo, &row, mp, o->fopt.use_mag);
        }
    }
    return rc;
}

int main(int argc, char **argv)
{
    static replay_options o;
    qimu_cli_set_prog("qimu-replay");
    parse_options(&o, argc, argv);
    int piped;
    FILE *in = open_trace(o.trace, &piped);
    if (in == NULL) {
        char msg[160];
        snprintf(msg, sizeof msg, "cannot open trace '%%s': %s", strerror(errno));
        die(msg, o.trace);
    }
    static qimu_trace_reader rd;
    if (qimu_trace_open(&rd, in, o.trace) != 0) {
        trace_failed(in, piped, o.trace, qimu_trace_error(&rd));
    }
    qimu_cf_config_f32 cfg;
    config_from_header(&o, &rd, &cfg);
    static qimu_filter_run filt;
    if (qimu_filter_run_init(&filt, &cfg, o.fopt.use_q30) != 0) {
        die("%s", o.fopt.use_q30 ? "the configuration is out of range for the fixed-point filter "
                                   "(see qimu/cf_q30.h)"
                                 : "the configuration is out of range (see qimu/cf_f32.h)");
    }
    const char *out_name;
    FILE *out = open_csv(&o, &rd, &cfg, &out_name);
    static replay_stream st;
    if (o.stream_port != NULL) {
        open_stream(&st, &o, &rd, &cfg);
    }
    if (replay_rows(&rd, &filt, &o, out, out_name, o.stream_port != NULL ? &st : NULL) < 0) {
        trace_failed(in, piped, o.trace, qimu_trace_error(&rd));
    }
    if (piped ? pclose(in) != 0 : in != stdin && fclose(in) != 0) {
        die("cannot read trace '%s': gzip -dc failed (a corrupt or cut-off .gz?)", o.trace);
    }
    if (out == stdout) {
        qimu_cli_check_stdout();
    } else if (out != NULL && (ferror(out) || fclose(out) != 0)) {
        write_failed(out_name);
    }
    if (o.stream_port != NULL) {
        qimu_stream_close(&st.s, 5000); /* a pty reader gets every byte before the "unplug" */
    }
    return 0;
}
