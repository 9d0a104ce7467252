/* SPDX-License-Identifier: MIT */
/*
 * qimu-magcal-run: the on-device calibrator (lib/include/qimu/magcal.h) over a stream of
 * magnetometer samples, as firmware runs it in front of the filter. Reads stdin: one line per
 * sample "MX MY MZ" [uT] (or "MX MY MZ AX AY AZ": with the accelerometer [m/s^2], which aligns
 * the fit, qimu_magcal_update_accel_f32()), or an empty line for a row without a magnetometer
 * sample. Writes
 * stdout: one line per input line, the sample as qimu_magcal_apply_f32() hands it to the
 * filter ("CX CY CZ APPLIED", or an empty line), then the final state:
 *   fit PUBLISHED H0 H1 H2 S00 S01 ... S22 FIELD COVERAGE RESIDUAL AXIS_RATIO
 *   status SAMPLES STORED GATED INVALID FITS REFUSED COVERAGE OUTLIERS
 * With --filter RATE_HZ MAG_RATE_HZ it runs the whole device pipeline instead: each line is a
 * sample "DT GX GY GZ AX AY AZ MX MY MZ" (s, rad/s, m/s^2, uT; the magnetometer "nan nan nan"
 * when the row has none), the calibrated sample goes to the float filter (cf_f32, defaults,
 * ENU) and the filter is reset whenever a new fit is published (magcal.h, publications);
 * each output line is "QW QX QY QZ APPLIED" (sensor -> ENU), then the same final state.
 * Bad input: one line on stderr, exit status 2.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qimu/cf_f32.h"
#include "qimu/magcal.h"

static void print_fit(const char *what, int published, const qimu_magcal_fit_f32 *f)
{
    printf("%s %d %.6f %.6f %.6f", what, published, (double)f->hard_iron_ut[0],
           (double)f->hard_iron_ut[1], (double)f->hard_iron_ut[2]);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            printf(" %.8f", (double)f->soft_iron[r][c]);
        }
    }
    printf(" %.6f %.6f %.6f %.6f\n", (double)f->field_ut, (double)f->coverage, (double)f->residual,
           (double)f->axis_ratio);
}

static int bad_line(long n, const char *expected)
{
    fprintf(stderr, "qimu-magcal-run: line %ld: expected %s\n", n, expected);
    return 2;
}

/* The magnetometer column alone: the calibrated samples as apply() hands them over. */
static int run_mag(qimu_magcal_f32 *mc)
{
    char line[256];
    long n = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        ++n;
        if (line[0] == '\n' || line[0] == '\0') {
            puts("");
            continue;
        }
        qimu_vec3_f32 raw, cal, acc;
        int got = sscanf(line, "%f %f %f %f %f %f", &raw.x, &raw.y, &raw.z, &acc.x, &acc.y, &acc.z);
        if (got != 3 && got != 6) {
            return bad_line(n, "'MX MY MZ [AX AY AZ]' or an empty line");
        }
        qimu_magcal_update_accel_f32(mc, &raw, got == 6 ? &acc : NULL);
        int applied = qimu_magcal_apply_f32(mc, &raw, &cal);
        printf("%.6f %.6f %.6f %d\n", (double)cal.x, (double)cal.y, (double)cal.z, applied);
    }
    return 0;
}

/* The device pipeline: calibrator, then the filter, reset when a new fit is published. */
static int run_filter(qimu_magcal_f32 *mc, float rate_hz, float mag_rate_hz)
{
    qimu_cf_config_f32 cfg;
    qimu_cf_f32 cf;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = rate_hz;
    cfg.mag_rate_hz = mag_rate_hz;
    if (qimu_cf_init_f32(&cf, &cfg) != QIMU_CF_OK) {
        fprintf(stderr, "qimu-magcal-run: the filter refuses --filter %g %g\n", (double)rate_hz,
                (double)mag_rate_hz);
        return 2;
    }
    char line[512];
    long n = 0;
    uint16_t publications = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        ++n;
        float dt;
        qimu_vec3_f32 g, a, raw, cal;
        if (sscanf(line, "%f %f %f %f %f %f %f %f %f %f", &dt, &g.x, &g.y, &g.z, &a.x, &a.y, &a.z,
                   &raw.x, &raw.y, &raw.z) != 10) {
            return bad_line(n, "'DT GX GY GZ AX AY AZ MX MY MZ'");
        }
        int has_mag = raw.x == raw.x, applied = 0;
        if (has_mag) {
            qimu_magcal_status_f32 st;
            qimu_magcal_update_accel_f32(mc, &raw, &a);
            applied = qimu_magcal_apply_f32(mc, &raw, &cal);
            qimu_magcal_status_get_f32(mc, &st);
            if (st.publications != publications) {
                publications = st.publications;
                qimu_cf_reset_f32(&cf);
            }
        }
        qimu_cf_update_dt_f32(&cf, &g, &a, has_mag ? &cal : NULL, dt);
        qimu_quat_f32 q = qimu_cf_quat_f32(&cf);
        printf("%.8f %.8f %.8f %.8f %d\n", (double)q.w, (double)q.x, (double)q.y, (double)q.z,
               applied);
    }
    return 0;
}

int main(int argc, char **argv)
{
    int filter = argc == 4 && strcmp(argv[1], "--filter") == 0;
    if (argc > 1 && !filter) {
        fprintf(stderr, "usage: qimu-magcal-run [--filter RATE_HZ MAG_RATE_HZ] < SAMPLES\n");
        return 2;
    }
    qimu_magcal_config_f32 cfg;
    qimu_magcal_f32 mc;
    qimu_magcal_config_default_f32(&cfg);
    qimu_magcal_init_f32(&mc, &cfg);
    int rc = filter ? run_filter(&mc, strtof(argv[2], NULL), strtof(argv[3], NULL)) : run_mag(&mc);
    if (rc != 0) {
        return rc;
    }
    qimu_magcal_fit_f32 f;
    memset(&f, 0, sizeof f);
    int published = qimu_magcal_get_f32(&mc, &f);
    print_fit("fit", published, &f);
    qimu_magcal_status_f32 st;
    qimu_magcal_status_get_f32(&mc, &st);
    print_fit("latest", st.fits > 0, &st.latest);
    printf("status %lu %lu %lu %lu %u %u %.6f %u %u\n", (unsigned long)st.samples,
           (unsigned long)st.stored, (unsigned long)st.gated, (unsigned long)st.invalid,
           (unsigned)st.fits, (unsigned)st.refused, (double)st.coverage, (unsigned)st.outliers,
           (unsigned)st.publications);
    return 0;
}
