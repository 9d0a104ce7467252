/* SPDX-License-Identifier: MIT */
/*
 * qimu-magcal-run: the on-device calibrator (lib/include/qimu/magcal.h) over a stream of
 * magnetometer samples, as firmware runs it in front of the filter. Reads stdin: one line per
 * sample "MX MY MZ" [uT], or an empty line for a row without a magnetometer sample. Writes
 * stdout: one line per input line, the sample as qimu_magcal_apply_f32() hands it to the
 * filter ("CX CY CZ APPLIED", or an empty line), then the final state:
 *   fit PUBLISHED H0 H1 H2 S00 S01 ... S22 FIELD COVERAGE RESIDUAL AXIS_RATIO
 *   status SAMPLES STORED GATED INVALID FITS REFUSED COVERAGE OUTLIERS
 * Bad input: one line on stderr, exit status 2.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

int main(int argc, char **argv)
{
    (void)argv;
    if (argc > 1) {
        fprintf(stderr, "usage: qimu-magcal-run < SAMPLES (lines 'MX MY MZ' in uT, or empty)\n");
        return 2;
    }
    qimu_magcal_config_f32 cfg;
    qimu_magcal_f32 mc;
    qimu_magcal_config_default_f32(&cfg);
    qimu_magcal_init_f32(&mc, &cfg);
    char line[256];
    long n = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        ++n;
        if (line[0] == '\n' || line[0] == '\0') {
            puts("");
            continue;
        }
        float m[3];
        if (sscanf(line, "%f %f %f", &m[0], &m[1], &m[2]) != 3) {
            fprintf(stderr, "qimu-magcal-run: line %ld: expected 'MX MY MZ' or an empty line\n", n);
            return 2;
        }
        qimu_vec3_f32 raw = {m[0], m[1], m[2]}, cal;
        qimu_magcal_update_f32(&mc, &raw);
        int applied = qimu_magcal_apply_f32(&mc, &raw, &cal);
        printf("%.6f %.6f %.6f %d\n", (double)cal.x, (double)cal.y, (double)cal.z, applied);
    }
    qimu_magcal_fit_f32 f;
    memset(&f, 0, sizeof f);
    int published = qimu_magcal_get_f32(&mc, &f);
    print_fit("fit", published, &f);
    qimu_magcal_status_f32 st;
    qimu_magcal_status_get_f32(&mc, &st);
    print_fit("latest", st.fits > 0, &st.latest);
    printf("status %lu %lu %lu %lu %u %u %.6f %u\n", (unsigned long)st.samples,
           (unsigned long)st.stored, (unsigned long)st.gated, (unsigned long)st.invalid,
           (unsigned)st.fits, (unsigned)st.refused, (double)st.coverage, (unsigned)st.outliers);
    return 0;
}
