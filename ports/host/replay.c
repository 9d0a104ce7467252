/* SPDX-License-Identifier: MIT */
/*
 * qimu-replay: run the qimu filter over a trace (docs/trace-format.md) and write the estimate
 * as CSV. The output quaternion is in the trace's earth frame unless --frame says otherwise;
 * the gyro full scale of the trace header enables the over-range handling.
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
               "Run the qimu complementary filter over a trace; write t,qw,qx,qy,qz,flags,\n"
               "bias_x,bias_y,bias_z (quaternion body -> earth, bias in rad/s) as CSV.\n"
               "\n"
               "filter:\n");
    qimu_cli_filter_help(f, "trace", "the trace's", "the trace header's gyr_range_rad_s");
    fprintf(f, "                       (mag_rate_hz default: the trace header's mag_rate_hz)\n"
               "time:\n"
               "  --rate HZ            fixed sample rate (default: per-sample dt from column t;\n"
               "                       the header's rate_hz for the first sample)\n"
               "output:\n"
               "  -o, --output FILE    write the CSV here, - for stdout (default: stdout, or\n"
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
        int status = pclose(in);
        if (status == -1 || (WIFEXITED(status) && WEXITSTATUS(status) != 0)) {
            die("cannot read trace '%s': gzip -dc failed (a corrupt or cut-off .gz?)", trace);
        }
    }
    die("%s", msg);
}

/* The wire stream of a replay: frames go to a serial device or a pty. */
typedef struct {
    qimu_stream s;
    qimu_pacer pacer;
    double pace, gyro_scale, accel_scale, mag_scale;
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

static void stream_sample(replay_stream *st, const qimu_filter_out *fo, const qimu_trace_row *row,
                          int use_mag)
{
    uint32_t t_us = (uint32_t)(uint64_t)llround(row->t_s * 1e6);
    if (st->pace > 0.0) {
        qimu_pacer_wait(&st->pacer);
    }
    qimu_wire_raw raw;
    memset(&raw, 0, sizeof raw);
    for (int i = 0; i < 3; i++) {
        raw.gyro[i] = qimu_stream_to_lsb(row->gyr_rad_s[i], st->gyro_scale);
        raw.accel[i] = qimu_stream_to_lsb(row->acc_m_s2[i], st->accel_scale);
        raw.mag[i] =
            use_mag && row->has_mag ? qimu_stream_to_lsb(row->mag_ut[i], st->mag_scale) : 0;
    }
    raw.gyro_scale_rad_s = (float)st->gyro_scale;
    raw.accel_scale_m_s2 = (float)st->accel_scale;
    raw.mag_scale_ut = (float)st->mag_scale;
    raw.flags = use_mag && row->has_mag ? QIMU_WIRE_RFLAG_MAG_VALID : 0u;
    stream_check(qimu_stream_raw(&st->s, t_us, &raw));
    stream_check(qimu_stream_orientation(&st->s, t_us, fo->q, fo->flags, use_mag && row->has_mag));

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

/* The options that take a value, for the message about one given without it. */
static const char *const VALUED[] = {"--filter", "--mode",   "--frame", "--set",
                                     "--rate",   "--stream", "--baud",  "--pace",
                                     "-o",       "--output", NULL};

int main(int argc, char **argv)
{
    const char *trace = NULL, *out_path = NULL, *out_name = "stdout";
    const char *stream_port = NULL;
    double pace = 1.0;
    unsigned baud = 921600;
    int wait_stdin = 0;
    float rate = 0.0f;
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    qimu_cli_filter fopt;
    qimu_cli_filter_init(&fopt);
    qimu_cli_set_prog("qimu-replay");

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            qimu_cli_check_stdout();
            return 0;
        } else if (strcmp(a, "--version") == 0) {
            printf("qimu-replay %s\n", QIMU_VERSION_STRING);
            qimu_cli_check_stdout();
            return 0;
        } else if (qimu_cli_filter_option(&fopt, &cfg, argc, argv, &i)) {
            continue;
        } else if (strcmp(a, "--rate") == 0 && has_val) {
            rate = parse_float(argv[++i], "--rate");
            if (!(rate > 0.0f)) {
                die("--rate must be positive, got '%s'", argv[i]);
            }
        } else if (strcmp(a, "--stream") == 0 && has_val) {
            stream_port = argv[++i];
        } else if (strcmp(a, "--baud") == 0 && has_val) {
            char *end;
            unsigned long b = strtoul(argv[++i], &end, 10);
            if (*end != '\0' || b == 0 || b > 4000000) {
                die("--baud must be a baud rate, got '%s'", argv[i]);
            }
            baud = (unsigned)b;
        } else if (strcmp(a, "--pace") == 0 && has_val) {
            pace = parse_float(argv[++i], "--pace");
            if (!(pace >= 0.0) || pace > 1000.0) {
                die("--pace must be between 0 (as fast as possible) and 1000, got '%s'", argv[i]);
            }
        } else if (strcmp(a, "--wait-stdin") == 0) {
            wait_stdin = 1;
        } else if ((strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) && has_val) {
            out_path = argv[++i];
        } else if (a[0] == '-' && a[1] != '\0') {
            qimu_cli_bad_option(a, has_val, VALUED);
        } else if (trace == NULL) {
            trace = a;
        } else {
            die("more than one trace given: '%s'", a);
        }
    }
    if (trace == NULL) {
        die("%s", "no trace given (see --help)");
    }
    int piped;
    FILE *in = open_trace(trace, &piped);
    if (in == NULL) {
        char msg[160];
        snprintf(msg, sizeof msg, "cannot open trace '%%s': %s", strerror(errno));
        die(msg, trace);
    }
    static qimu_trace_reader rd;
    if (qimu_trace_open(&rd, in, trace) != 0) {
        trace_failed(in, piped, trace, qimu_trace_error(&rd));
    }
    const char *frame = qimu_trace_meta(&rd, "earth_frame");
    if (!fopt.frame_given && frame != NULL) {
        cfg.earth_frame = strcmp(frame, "NED") == 0   ? QIMU_EARTH_NED
                          : strcmp(frame, "NWU") == 0 ? QIMU_EARTH_NWU
                                                      : QIMU_EARTH_ENU;
    }
    const char *range = qimu_trace_meta(&rd, "gyr_range_rad_s");
    if (!fopt.range_given && range != NULL) {
        cfg.gyro_range_rad_s = parse_float(range, "header gyr_range_rad_s");
    }
    const char *mag_rate = qimu_trace_meta(&rd, "mag_rate_hz");
    if (!fopt.mag_rate_given && mag_rate != NULL) {
        cfg.mag_rate_hz = parse_float(mag_rate, "header mag_rate_hz");
    }
    const char *rate_hz = qimu_trace_meta(&rd, "rate_hz");
    if (rate > 0.0f) {
        cfg.sample_rate_hz = rate;
    } else if (rate_hz != NULL) {
        cfg.sample_rate_hz = parse_float(rate_hz, "header rate_hz");
    }
    int use_mag = fopt.use_mag;

    static qimu_filter_run filt;
    if (qimu_filter_run_init(&filt, &cfg, fopt.use_q30) != 0) {
        die("%s", fopt.use_q30 ? "the configuration is out of range for the fixed-point filter "
                                 "(see qimu/cf_q30.h)"
                               : "the configuration is out of range (see qimu/cf_f32.h)");
    }

    if (out_path != NULL && strcmp(out_path, "-") == 0) {
        out_path = NULL; /* -o -: stdout */
    } else if (out_path == NULL && stream_port != NULL) {
        out_name = NULL; /* --stream alone: no CSV */
    }
    if (out_name != NULL && out_path == NULL && stream_port != NULL &&
        strcmp(stream_port, "-") == 0) {
        die("%s", "--stream - and the CSV both want stdout: give -o FILE for the CSV");
    }
    FILE *out = out_name != NULL ? stdout : NULL;
    if (out_path != NULL) {
        out_name = out_path;
        if ((out = fopen(out_path, "w")) == NULL) {
            char msg[160];
            snprintf(msg, sizeof msg, "cannot write '%%s': %s", strerror(errno));
            die(msg, out_path);
        }
    }
    if (out != NULL) {
        fprintf(out, "t,qw,qx,qy,qz,flags,bias_x,bias_y,bias_z\n");
    }
    static replay_stream st;
    if (stream_port != NULL) {
        char err[256];
        if (qimu_stream_open(&st.s, stream_port, baud, 0, err, sizeof err) != 0) {
            die("%s", err);
        }
        const char *g = qimu_trace_meta(&rd, "gyr_range_rad_s");
        const char *acc = qimu_trace_meta(&rd, "acc_range_m_s2");
        const char *mag = qimu_trace_meta(&rd, "mag_range_ut");
        /* LSB of a 16-bit sensor at the trace's full scale; without one, a scale that keeps
         * +-2000 deg/s, +-16 g and +-1600 uT. */
        st.gyro_scale = (g != NULL ? parse_float(g, "header gyr_range_rad_s") : 34.9066f) / 32768.0;
        st.accel_scale =
            (acc != NULL ? parse_float(acc, "header acc_range_m_s2") : 156.9064f) / 32768.0;
        st.mag_scale = (mag != NULL ? parse_float(mag, "header mag_range_ut") : 1600.0f) / 32768.0;
        st.pace = pace;
        if (wait_stdin) {
            char line[16];
            if (fgets(line, sizeof line, stdin) == NULL) {
                die("%s", "--wait-stdin: stdin closed before the start line");
            }
        }
        const char *preset = qimu_trace_meta(&rd, "preset");
        stream_check(qimu_stream_device_info(&st.s, 0, (double)cfg.sample_rate_hz, cfg.earth_frame,
                                             fopt.use_q30 ? QIMU_WIRE_CORE_Q30 : QIMU_WIRE_CORE_F32,
                                             preset != NULL ? preset : "replay"));
        if (pace > 0.0) {
            qimu_pacer_init(&st.pacer, (double)cfg.sample_rate_hz * pace);
        }
    }
    qimu_trace_row row;
    double t_prev = 0.0;
    long n = 0;
    int rc;
    while ((rc = qimu_trace_next(&rd, &row)) == 1) {
        qimu_vec3_f32 g = {(float)row.gyr_rad_s[0], (float)row.gyr_rad_s[1],
                           (float)row.gyr_rad_s[2]};
        qimu_vec3_f32 a = {(float)row.acc_m_s2[0], (float)row.acc_m_s2[1], (float)row.acc_m_s2[2]};
        qimu_vec3_f32 m = {(float)row.mag_ut[0], (float)row.mag_ut[1], (float)row.mag_ut[2]};
        const qimu_vec3_f32 *mp = use_mag && row.has_mag ? &m : NULL;
        int fixed_rate = rate > 0.0f || n == 0;
        qimu_filter_out fo;
        qimu_filter_run_update(&filt, &g, &a, mp, fixed_rate, (float)(row.t_s - t_prev), &fo);
        t_prev = row.t_s;
        n++;
        if (out != NULL) {
            fprintf(out, "%.6f,%.7f,%.7f,%.7f,%.7f,%u,%.7g,%.7g,%.7g\n", row.t_s, (double)fo.q.w,
                    (double)fo.q.x, (double)fo.q.y, (double)fo.q.z, fo.flags,
                    (double)fo.bias_rad_s.x, (double)fo.bias_rad_s.y, (double)fo.bias_rad_s.z);
            if (ferror(out)) {
                write_failed(out_name);
            }
        }
        if (stream_port != NULL) {
            stream_sample(&st, &fo, &row, use_mag);
        }
    }
    if (rc < 0) {
        trace_failed(in, piped, trace, qimu_trace_error(&rd));
    }
    if (piped ? pclose(in) != 0 : in != stdin && fclose(in) != 0) {
        die("cannot read trace '%s': gzip -dc failed (a corrupt or cut-off .gz?)", trace);
    }
    if (out == stdout) {
        qimu_cli_check_stdout();
    } else if (out != NULL && (ferror(out) || fclose(out) != 0)) {
        write_failed(out_name);
    }
    if (stream_port != NULL) {
        qimu_stream_close(&st.s, 5000); /* a pty reader gets every byte before the "unplug" */
    }
    return 0;
}
