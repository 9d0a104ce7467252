/* SPDX-License-Identifier: MIT */
/*
 * The magnetometer calibrator (qimu/magcal.h) on synthetic samples with known hard and soft
 * iron: a calibration dance (a direction path over the whole sphere) recovers them and agrees
 * with a double-precision reference fit of the same model; too little coverage, a constant
 * field and bad samples never publish; a passing magnet does not move the fit; the saved
 * state restores exactly and a damaged one is refused.
 */
#include <criterion/criterion.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "qimu/magcal.h"

#define FIELD_UT        50.0
#define NOISE_UT        0.3
#define DANCE_SAMPLES   2400  /* 96 s at 25 Hz */
#define HARD_TOL_UT     0.3   /* recovered offset vs the true one */
#define SHAPE_TOL       0.01  /* recovered S^T S / det^(2/3) vs the true one, per element */
#define REF_AGREE_UT    0.2   /* offset vs the double-precision reference fit */
#define MAGNET_TOL_UT   1.0   /* issue target: a passing magnet moves the offset less */
#define MAGNET_SOFT_TOL 0.01  /* ... and S less than this per element */
#define ALIGN_TOL_DEG   0.3   /* the aligned S vs the true one: angle of S_true S^-1 */
#define APPLY_TOL_UT    1e-4  /* a restored fit calibrates as the saved one */
#define SIZE_BUDGET     1856u /* bytes of qimu_magcal_f32 (1832 on x86-64 and Cortex-M) */

static const double TRUE_H[3] = {25.0, -40.0, 12.0};
/* Soft-iron distortion A (symmetric): m_raw = A m + h, so S = A^-1 up to a rotation. */
static const double TRUE_A[3][3] = {{1.15, 0.06, -0.04}, {0.06, 0.86, 0.08}, {-0.04, 0.08, 1.02}};

/* Deterministic noise: xorshift32, the sum of 4 uniforms scaled to unit variance. */
static uint32_t rng_state = 1u;
static double noise(void)
{
    double s = 0.0;
    for (int k = 0; k < 4; ++k) {
        rng_state ^= rng_state << 13;
        rng_state ^= rng_state >> 17;
        rng_state ^= rng_state << 5;
        s += (double)rng_state / 4294967296.0 - 0.5;
    }
    return s * sqrt(3.0);
}

/* The true field direction at sample k of a dance: polar angle and azimuth swept at
 * incommensurate rates, so the path crosses the whole sphere. */
static void dance_dir(int k, double d[3])
{
    double t = k / 25.0, th = acos(cos(0.31 * t)), ph = 0.83 * t;
    d[0] = sin(th) * cos(ph);
    d[1] = sin(th) * sin(ph);
    d[2] = cos(th);
}

/* Normal use only: turns about the vertical with tilts of up to 15 deg; the field dips
 * 60 deg. */
static void use_dir(int k, double d[3])
{
    double t = k / 25.0, tilt = 15.0 * M_PI / 180.0 * sin(0.4 * t), dip = M_PI / 3.0 + tilt;
    d[0] = cos(dip) * cos(0.5 * t);
    d[1] = cos(dip) * sin(0.5 * t);
    d[2] = -sin(dip);
}

static qimu_vec3_f32 raw_sample(const double d[3], const double extra_ut[3])
{
    double m[3];
    for (int r = 0; r < 3; ++r) {
        m[r] = TRUE_H[r] + extra_ut[r] + NOISE_UT * noise();
        for (int c = 0; c < 3; ++c) {
            m[r] += TRUE_A[r][c] * FIELD_UT * d[c];
        }
    }
    return (qimu_vec3_f32){(float)m[0], (float)m[1], (float)m[2]};
}

static void start(qimu_magcal_f32 *mc)
{
    qimu_magcal_config_f32 cfg;
    qimu_magcal_config_default_f32(&cfg);
    cr_assert_eq(qimu_magcal_init_f32(mc, &cfg), QIMU_MAGCAL_OK);
    rng_state = 1u;
}

/* A magnet of peak 100 uT passing in 6 s (a raised cosine) around sample at. */
static void magnet(int k, int at, double out[3])
{
    double u = (k - at) / 75.0;
    double a = fabs(u) < 1.0 ? 50.0 * (1.0 + cos(M_PI * u)) : 0.0;
    out[0] = a;
    out[1] = -0.5 * a;
    out[2] = 0.8 * a;
}

static void run_dance(qimu_magcal_f32 *mc, qimu_vec3_f32 *samples, int magnet_at)
{
    for (int k = 0; k < DANCE_SAMPLES; ++k) {
        double d[3], extra[3] = {0.0, 0.0, 0.0};
        dance_dir(k, d);
        if (magnet_at >= 0) {
            magnet(k, magnet_at, extra);
        }
        qimu_vec3_f32 m = raw_sample(d, extra);
        if (samples != NULL) {
            samples[k] = m;
        }
        qimu_magcal_update_f32(mc, &m);
    }
}

static double det3(const double a[3][3])
{
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

/* The shape of S, independent of its scale and of a rotation in front: S^T S / det(S)^(2/3). */
static void shape(const double s[3][3], double out[3][3])
{
    double det = det3(s);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            out[r][c] = 0.0;
            for (int k = 0; k < 3; ++k) {
                out[r][c] += s[k][r] * s[k][c];
            }
            out[r][c] /= pow(fabs(det), 2.0 / 3.0);
        }
    }
}

static void invert3(const double a[3][3], double out[3][3])
{
    double det = det3(a);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
            out[r][c] = (a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]) / det;
        }
    }
}

/* Double-precision reference: the same algebraic ellipsoid (x^T A x + 2 b^T x = 1, centred on
 * the samples' mean) by least squares over all n samples, Gaussian elimination with partial
 * pivoting; returns the centre. */
static void reference_centre(const qimu_vec3_f32 *m, int n, double h[3])
{
    double mean[3] = {0, 0, 0}, ata[9][10];
    memset(ata, 0, sizeof ata);
    for (int i = 0; i < n; ++i) {
        mean[0] += m[i].x / n;
        mean[1] += m[i].y / n;
        mean[2] += m[i].z / n;
    }
    for (int i = 0; i < n; ++i) {
        double x = (m[i].x - mean[0]) / FIELD_UT, y = (m[i].y - mean[1]) / FIELD_UT,
               z = (m[i].z - mean[2]) / FIELD_UT;
        double row[9] = {x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z};
        for (int r = 0; r < 9; ++r) {
            for (int c = 0; c < 9; ++c) {
                ata[r][c] += row[r] * row[c];
            }
            ata[r][9] += row[r];
        }
    }
    for (int p = 0; p < 9; ++p) {
        int best = p;
        for (int r = p + 1; r < 9; ++r) {
            best = fabs(ata[r][p]) > fabs(ata[best][p]) ? r : best;
        }
        for (int c = 0; c < 10; ++c) {
            double t = ata[p][c];
            ata[p][c] = ata[best][c];
            ata[best][c] = t;
        }
        for (int r = 0; r < 9; ++r) {
            double f = r == p ? 0.0 : ata[r][p] / ata[p][p];
            for (int c = p; c < 10; ++c) {
                ata[r][c] -= f * ata[p][c];
            }
        }
    }
    double p[9], a[3][3], ai[3][3];
    for (int r = 0; r < 9; ++r) {
        p[r] = ata[r][9] / ata[r][r];
    }
    double a_[3][3] = {{p[0], p[3], p[4]}, {p[3], p[1], p[5]}, {p[4], p[5], p[2]}};
    memcpy(a, a_, sizeof a);
    invert3(a, ai);
    for (int r = 0; r < 3; ++r) {
        h[r] = mean[r] - FIELD_UT * (ai[r][0] * p[6] + ai[r][1] * p[7] + ai[r][2] * p[8]);
    }
}

static double dist3(const float a[3], const double b[3])
{
    return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

Test(magcal, object_is_fixed_size_and_small)
{
    cr_assert_leq(sizeof(qimu_magcal_f32), SIZE_BUDGET, "sizeof = %zu", sizeof(qimu_magcal_f32));
}

Test(magcal, dance_recovers_known_hard_and_soft_iron)
{
    static qimu_vec3_f32 samples[DANCE_SAMPLES];
    qimu_magcal_f32 mc;
    start(&mc);
    run_dance(&mc, samples, -1);
    qimu_magcal_fit_f32 f;
    cr_assert_eq(qimu_magcal_get_f32(&mc, &f), 1, "no fit published");
    cr_expect_lt(dist3(f.hard_iron_ut, TRUE_H), HARD_TOL_UT, "offset %g %g %g",
                 (double)f.hard_iron_ut[0], (double)f.hard_iron_ut[1], (double)f.hard_iron_ut[2]);
    double s[3][3], ainv[3][3], got[3][3], want[3][3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            s[r][c] = f.soft_iron[r][c];
        }
    }
    invert3(TRUE_A, ainv);
    shape(s, got);
    shape(ainv, want);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            cr_expect_lt(fabs(got[r][c] - want[r][c]), SHAPE_TOL, "shape[%d][%d] %g vs %g", r, c,
                         got[r][c], want[r][c]);
        }
    }
    double ref[3];
    reference_centre(samples, DANCE_SAMPLES, ref);
    cr_expect_lt(dist3(f.hard_iron_ut, ref), REF_AGREE_UT, "reference offset %g %g %g", ref[0],
                 ref[1], ref[2]);
    cr_expect_gt(f.coverage, 0.6f, "coverage %g", (double)f.coverage);
    cr_expect_lt(f.residual, 0.02f, "residual %g", (double)f.residual);
}

Test(magcal, normal_use_alone_never_publishes)
{
    qimu_magcal_f32 mc;
    start(&mc);
    const double none[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < 3 * DANCE_SAMPLES; ++k) {
        double d[3];
        use_dir(k, d);
        qimu_vec3_f32 m = raw_sample(d, none), out;
        qimu_magcal_update_f32(&mc, &m);
        cr_assert_eq(qimu_magcal_apply_f32(&mc, &m, &out), 0);
        cr_assert(out.x == m.x && out.y == m.y && out.z == m.z, "not passed through");
    }
    qimu_magcal_status_f32 st;
    qimu_magcal_status_get_f32(&mc, &st);
    cr_expect_eq(st.published, 0);
    cr_expect_gt(st.fits, 0, "the refusal must be of fits, not for want of any");
    cr_expect_gt(st.refused, 0);
    cr_expect_lt(st.latest.coverage, 0.5f, "coverage %g", (double)st.latest.coverage);
}

Test(magcal, constant_field_never_publishes)
{
    qimu_magcal_f32 mc;
    start(&mc);
    const double d[3] = {0.5, 0.5, -0.70710678}, none[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < DANCE_SAMPLES; ++k) {
        qimu_vec3_f32 m = raw_sample(d, none);
        qimu_magcal_update_f32(&mc, &m);
    }
    qimu_magcal_fit_f32 f;
    cr_expect_eq(qimu_magcal_get_f32(&mc, &f), 0);
}

Test(magcal, passing_magnet_does_not_move_the_fit)
{
    qimu_magcal_f32 clean, with;
    start(&clean);
    run_dance(&clean, NULL, -1);
    /* once early (before any fit covers the sphere) and once after publication */
    int passes[2] = {300, 2300};
    for (int p = 0; p < 2; ++p) {
        start(&with);
        run_dance(&with, NULL, passes[p]);
        qimu_magcal_fit_f32 a, b;
        cr_assert_eq(qimu_magcal_get_f32(&clean, &a), 1);
        cr_assert_eq(qimu_magcal_get_f32(&with, &b), 1, "magnet at %d: nothing published",
                     passes[p]);
        double ha[3] = {a.hard_iron_ut[0], a.hard_iron_ut[1], a.hard_iron_ut[2]};
        cr_expect_lt(dist3(b.hard_iron_ut, ha), MAGNET_TOL_UT, "magnet at %d moved it %g uT",
                     passes[p], dist3(b.hard_iron_ut, ha));
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                cr_expect_lt(fabsf(a.soft_iron[r][c] - b.soft_iron[r][c]), MAGNET_SOFT_TOL);
            }
        }
    }
    qimu_magcal_status_f32 st;
    qimu_magcal_status_get_f32(&with, &st);
    cr_expect_gt(st.gated, 0, "the late magnet's samples are gated");
}

Test(magcal, saved_state_restores_and_damage_is_refused)
{
    qimu_magcal_f32 mc, back;
    start(&mc);
    run_dance(&mc, NULL, -1);
    qimu_magcal_saved_f32 saved;
    cr_assert_eq(qimu_magcal_save_f32(&mc, &saved), 1);
    qimu_magcal_config_f32 cfg;
    qimu_magcal_config_default_f32(&cfg);
    cr_assert_eq(qimu_magcal_restore_f32(&back, &cfg, &saved), QIMU_MAGCAL_OK);
    const qimu_vec3_f32 probe[3] = {{10.0f, 20.0f, -30.0f}, {-5.0f, 0.5f, 60.0f}, {0, 0, 0}};
    for (int i = 0; i < 3; ++i) {
        qimu_vec3_f32 a, b;
        cr_assert_eq(qimu_magcal_apply_f32(&mc, &probe[i], &a), 1);
        cr_assert_eq(qimu_magcal_apply_f32(&back, &probe[i], &b), 1);
        cr_expect_lt(fabsf(a.x - b.x) + fabsf(a.y - b.y) + fabsf(a.z - b.z), APPLY_TOL_UT);
    }
    for (size_t byte = 0; byte < sizeof saved; byte += 7) {
        qimu_magcal_saved_f32 bad = saved;
        ((uint8_t *)&bad)[byte] ^= 0x10u;
        cr_expect_eq(qimu_magcal_restore_f32(&back, &cfg, &bad), QIMU_MAGCAL_BAD_STATE,
                     "byte %zu flipped", byte);
    }
    qimu_magcal_f32 fresh;
    start(&fresh);
    cr_expect_eq(qimu_magcal_save_f32(&fresh, &saved), 0, "nothing published, nothing saved");
}

Test(magcal, crc_is_zlibs_crc32)
{
    /* The host writes the C initializer with zlib's crc32 over the same bytes (magfit.py):
     * a state of known bytes gives the CRC-32 check value of its bytes. */
    qimu_magcal_saved_f32 s;
    memset(&s, 0, sizeof s);
    s.version = QIMU_MAGCAL_SAVED_VERSION;
    s.fit.field_ut = 50.0f;
    s.fit.axis_ratio = 1.0f;
    for (int k = 0; k < 3; ++k) {
        s.fit.soft_iron[k][k] = 1.0f;
    }
    /* zlib.crc32(struct.pack("<I16f", 0x4D430001, 0,0,0, 1,0,0, 0,1,0, 0,0,1, 50, 0, 0, 1)) */
    s.crc32 = 0xbed56b0fu;
    qimu_magcal_config_f32 cfg;
    qimu_magcal_f32 mc;
    qimu_magcal_config_default_f32(&cfg);
    cr_expect_eq(qimu_magcal_restore_f32(&mc, &cfg, &s), QIMU_MAGCAL_OK);
}

Test(magcal, bad_samples_and_configs)
{
    qimu_magcal_f32 mc;
    start(&mc);
    const qimu_vec3_f32 bad[4] = {{NAN, 0, 0}, {0, INFINITY, 0}, {0, 0, -INFINITY}, {2000, 0, 0}};
    for (int i = 0; i < 4; ++i) {
        qimu_magcal_update_f32(&mc, &bad[i]);
    }
    qimu_magcal_status_f32 st;
    qimu_magcal_status_get_f32(&mc, &st);
    cr_expect_eq(st.invalid, 4);
    cr_expect_eq(st.stored, 0);
    qimu_magcal_config_f32 cfg;
    float *fields[] = {&cfg.min_coverage, &cfg.max_residual, &cfg.max_axis_ratio, &cfg.agree,
                       &cfg.gate,         &cfg.outlier_min,  &cfg.field_ut};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; ++i) {
        const float wrong[] = {NAN, -1.0f, 1e6f};
        for (int w = 0; w < 3; ++w) {
            qimu_magcal_config_default_f32(&cfg);
            *fields[i] = wrong[w];
            cr_expect_eq(qimu_magcal_init_f32(&mc, &cfg), QIMU_MAGCAL_BAD_CONFIG, "field %zu = %g",
                         i, (double)wrong[w]);
        }
    }
}

/* A dance with a consistent orientation: the accelerometer reads gravity, the magnetometer
 * m_raw = A R^T b_e + h with a non-symmetric A (a rotation in front of the soft iron). */
static void pose(int k, double r[3][3])
{
    double t = k / 25.0, y = 0.83 * t, p = 1.3 * sin(0.31 * t), q = 2.6 * sin(0.17 * t);
    double cy = cos(y), sy = sin(y), cp = cos(p), sp = sin(p), cr = cos(q), sr = sin(q);
    double m[3][3] = {{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
                      {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
                      {-sp, cp * sr, cp * cr}};
    memcpy(r, m, sizeof m);
}

Test(magcal, the_accelerometer_aligns_the_soft_iron)
{
    const double earth[3] = {0.0, 25.0, -43.30127}, up[3] = {0.0, 0.0, 9.80665};
    const double c = cos(2.0 * M_PI / 180.0), sn = sin(2.0 * M_PI / 180.0);
    const double rot[3][3] = {{c, -sn, 0.0}, {sn, c, 0.0}, {0.0, 0.0, 1.0}}; /* 2 deg about z */
    double a[3][3];
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            a[i][j] = 0.0;
            for (int k = 0; k < 3; ++k) {
                a[i][j] += TRUE_A[i][k] * rot[k][j];
            }
        }
    }
    qimu_magcal_f32 mc, plain;
    start(&mc);
    start(&plain);
    for (int k = 0; k < 2 * DANCE_SAMPLES; ++k) {
        double r[3][3], b[3], g[3];
        pose(k, r);
        for (int i = 0; i < 3; ++i) { /* sensor frame: R^T v */
            b[i] = r[0][i] * earth[0] + r[1][i] * earth[1] + r[2][i] * earth[2];
            g[i] = r[0][i] * up[0] + r[1][i] * up[1] + r[2][i] * up[2];
        }
        double m[3];
        for (int i = 0; i < 3; ++i) {
            m[i] =
                TRUE_H[i] + NOISE_UT * noise() + a[i][0] * b[0] + a[i][1] * b[1] + a[i][2] * b[2];
        }
        qimu_vec3_f32 mv = {(float)m[0], (float)m[1], (float)m[2]};
        qimu_vec3_f32 av = {(float)g[0], (float)g[1], (float)g[2]};
        qimu_magcal_update_accel_f32(&mc, &mv, &av);
        qimu_magcal_update_f32(&plain, &mv);
    }
    qimu_magcal_fit_f32 f, fp;
    cr_assert_eq(qimu_magcal_get_f32(&mc, &f), 1);
    cr_assert_eq(qimu_magcal_get_f32(&plain, &fp), 1);
    /* S A should be a multiple of the identity: its angle from one is the heading error */
    double angle[2];
    const qimu_magcal_fit_f32 *fits[2] = {&f, &fp};
    for (int w = 0; w < 2; ++w) {
        double sa[3][3], tr = 0.0;
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                sa[i][j] = 0.0;
                for (int k = 0; k < 3; ++k) {
                    sa[i][j] += fits[w]->soft_iron[i][k] * a[k][j];
                }
            }
        }
        double scale = cbrt(det3(sa));
        for (int i = 0; i < 3; ++i) {
            tr += sa[i][i] / scale;
        }
        angle[w] = acos(fmin(1.0, (tr - 1.0) / 2.0)) * 180.0 / M_PI;
    }
    cr_expect_lt(angle[0], ALIGN_TOL_DEG, "aligned: %g deg", angle[0]);
    cr_expect_gt(angle[1], 1.0, "without the accelerometer the rotation stays: %g deg", angle[1]);
}
