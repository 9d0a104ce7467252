/* SPDX-License-Identifier: MIT */
/* Magnetometer calibration, float (magcal.h; the method in docs/magcal.md). */
#include "qimu/magcal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define EMPTY              INT16_MIN
#define RES_HIST_WIDTH     0.0025f /* residual histogram bin [fraction of the field] */
#define OUTLIER_MEDIANS    4.0f    /* bins beyond 4 median residuals are outliers */
#define MIN_FIT_BINS       12u     /* fewer bins than this: no fit (9 unknowns) */
#define JACOBI_SWEEPS      8       /* cyclic Jacobi on 3x3 converges to float precision in 4-5 */
#define ACC_LSB_PER_M_S2   1024.0f /* stored accelerometer samples [1/1024 m/s^2] */
#define ACC_STILL          0.05f   /* |accel| within 5 % of g: gravity alone, usable to align */
#define GRAVITY_M_S2       9.80665f
#define MIN_ALIGN_BINS     24u   /* bins with an accelerometer sample needed to align */
#define MAX_ALIGN_STEP_RAD 0.05f /* largest alignment correction per sweep */
#define TAN30              0.57735027f
#define TAN60              1.7320508f

static void vsub(const float a[3], const float b[3], float out[3])
{
    out[0] = a[0] - b[0];
    out[1] = a[1] - b[1];
    out[2] = a[2] - b[2];
}

static float vnorm(const float v[3])
{
    return sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* out = m v, m row-major 3x3 */
static void matvec(const float *m, const float v[3], float out[3])
{
    for (int r = 0; r < 3; ++r) {
        out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
    }
}

static int bit_get(const uint8_t *bits, unsigned i)
{
    return (bits[i >> 3] >> (i & 7u)) & 1;
}

static void bit_set(uint8_t *bits, unsigned i)
{
    bits[i >> 3] = (uint8_t)(bits[i >> 3] | (1u << (i & 7u)));
}

static uint16_t sat_inc16(uint16_t v)
{
    return v == UINT16_MAX ? v : (uint16_t)(v + 1u);
}

/* The bin of direction v: band of equal height in z (equal area), sector of 30 deg around z,
 * found by turning (x, y) into the first quadrant and comparing with tan 30 and tan 60 (no
 * atan2). Returns QIMU_MAGCAL_BINS for a direction too short to have one. */
static unsigned bin_of(const float v[3])
{
    float r = vnorm(v);
    if (!(r > 1e-3f)) {
        return QIMU_MAGCAL_BINS;
    }
    float zb = (v[2] / r + 1.0f) * (0.5f * (float)QIMU_MAGCAL_BANDS);
    unsigned band = zb <= 0.0f ? 0u : (unsigned)zb;
    if (band >= QIMU_MAGCAL_BANDS) {
        band = QIMU_MAGCAL_BANDS - 1u;
    }
    float x = v[0], y = v[1], t;
    unsigned quad = 0;
    while (!(x > 0.0f && y >= 0.0f) && quad < 4u) { /* rotate by -90 deg until in quadrant 0 */
        t = x;
        x = y;
        y = -t;
        ++quad;
    }
    unsigned sub = (unsigned)(y > TAN30 * x) + (unsigned)(y > TAN60 * x);
    return band * QIMU_MAGCAL_SECTORS + (3u * (quad & 3u) + sub) % QIMU_MAGCAL_SECTORS;
}

/* |S (m - h)| / field - 1 of fit f. */
static float residual_of(const qimu_magcal_fit_f32 *f, const float m_ut[3])
{
    float d[3], c[3];
    vsub(m_ut, f->hard_iron_ut, d);
    matvec(&f->soft_iron[0][0], d, c);
    return vnorm(c) / f->field_ut - 1.0f;
}

static void bin_load(const qimu_magcal_f32 *mc, unsigned i, float m_ut[3])
{
    for (int k = 0; k < 3; ++k) {
        m_ut[k] = (float)mc->bin[i][k] * (1.0f / QIMU_MAGCAL_LSB_PER_UT);
    }
}

void qimu_magcal_config_default_f32(qimu_magcal_config_f32 *cfg)
{
    static const qimu_magcal_config_f32 DEFAULTS = {.min_coverage = 0.5f,
                                                    .max_residual = 0.02f,
                                                    .max_axis_ratio = 2.0f,
                                                    .agree = 0.02f,
                                                    .gate = 0.1f,
                                                    .outlier_min = 0.03f,
                                                    .field_ut = 0.0f};
    *cfg = DEFAULTS;
}

static int in_open(float v, float lo, float hi)
{
    return v > lo && v < hi;
}

int qimu_magcal_config_check_f32(const qimu_magcal_config_f32 *cfg)
{
    int ok = cfg->min_coverage > 0.0f && cfg->min_coverage <= 1.0f &&
             in_open(cfg->max_residual, 0.0f, 1.0f) && cfg->max_axis_ratio >= 1.0f &&
             cfg->max_axis_ratio <= 10.0f && in_open(cfg->agree, 0.0f, 1.0f) &&
             in_open(cfg->gate, 0.0f, 1.0f) && in_open(cfg->outlier_min, 0.0f, 1.0f) &&
             cfg->field_ut >= 0.0f && cfg->field_ut < QIMU_MAGCAL_RANGE_UT;
    return ok ? QIMU_MAGCAL_OK : QIMU_MAGCAL_BAD_CONFIG;
}

/* The next sweep: empty sums, centred on the candidate (or the extremes' midpoint). */
static void sweep_start(qimu_magcal_f32 *mc)
{
    memset(mc->ata, 0, sizeof mc->ata);
    memset(mc->atb, 0, sizeof mc->atb);
    memset(mc->seen, 0, sizeof mc->seen);
    memset(mc->res_hist, 0, sizeof mc->res_hist);
    mc->res2_sum = 0.0f;
    mc->used = 0;
    memset(mc->align_ata, 0, sizeof mc->align_ata);
    memset(mc->align_atb, 0, sizeof mc->align_atb);
    mc->align_used = 0;
    mc->outliers = 0;
    mc->cursor = 0;
    for (int k = 0; k < 3; ++k) {
        mc->sweep_lo_ut[k] = QIMU_MAGCAL_RANGE_UT;
        mc->sweep_hi_ut[k] = -QIMU_MAGCAL_RANGE_UT;
    }
    if (mc->have_cand) {
        memcpy(mc->centre_ut, mc->cand.hard_iron_ut, sizeof mc->centre_ut);
        mc->scale_ut = mc->cand.field_ut;
        return;
    }
    mc->scale_ut = 1.0f;
    for (int k = 0; k < 3; ++k) {
        mc->centre_ut[k] =
            mc->hi_ut[k] >= mc->lo_ut[k] ? 0.5f * (mc->hi_ut[k] + mc->lo_ut[k]) : 0.0f;
        float half = 0.5f * (mc->hi_ut[k] - mc->lo_ut[k]);
        mc->scale_ut = half > mc->scale_ut ? half : mc->scale_ut;
    }
}

int qimu_magcal_init_f32(qimu_magcal_f32 *mc, const qimu_magcal_config_f32 *cfg)
{
    if (qimu_magcal_config_check_f32(cfg) != QIMU_MAGCAL_OK) {
        return QIMU_MAGCAL_BAD_CONFIG;
    }
    memset(mc, 0, sizeof *mc);
    mc->cfg = *cfg;
    for (unsigned i = 0; i < QIMU_MAGCAL_BINS; ++i) {
        mc->bin[i][0] = EMPTY;
    }
    for (int k = 0; k < 3; ++k) {
        mc->lo_ut[k] = QIMU_MAGCAL_RANGE_UT;
        mc->hi_ut[k] = -QIMU_MAGCAL_RANGE_UT;
    }
    mc->outlier_bound = cfg->outlier_min;
    mc->align[0][0] = mc->align[1][1] = mc->align[2][2] = 1.0f;
    sweep_start(mc);
    return QIMU_MAGCAL_OK;
}

/* The fit new samples are gated against: the published one, else an evaluated fit that covers
 * min_coverage (a fit from a small part of the sphere may extrapolate badly: no gate then). */
static const qimu_magcal_fit_f32 *gate_fit(const qimu_magcal_f32 *mc)
{
    if (mc->have_published) {
        return &mc->published;
    }
    if (mc->have_evaluated && mc->evaluated.coverage >= mc->cfg.min_coverage) {
        return &mc->evaluated;
    }
    return NULL;
}

/* The centre the bins are seen from: the published fit's; else that of the last evaluated
 * fit once it covers half of min_coverage with a residual within max_residual; before, the
 * midpoint of the stored samples' extremes (a first fit from a few directions may put its
 * centre far off, and samples binned from there would crowd into a few bins). */
static void bin_centre(const qimu_magcal_f32 *mc, float c[3])
{
    const qimu_magcal_fit_f32 *e = &mc->evaluated;
    int trusted = mc->have_evaluated && e->coverage >= 0.5f * mc->cfg.min_coverage &&
                  e->residual <= mc->cfg.max_residual;
    for (int k = 0; k < 3; ++k) {
        c[k] = mc->have_published ? mc->published.hard_iron_ut[k]
               : trusted          ? e->hard_iron_ut[k]
                                  : 0.5f * (mc->lo_ut[k] + mc->hi_ut[k]);
    }
}

/* The accelerometer sample beside the magnetometer's, when it reads gravity alone (|a| within
 * ACC_STILL of g): the alignment uses it (align_step()). */
static void store_accel(qimu_magcal_f32 *mc, unsigned b, const qimu_vec3_f32 *acc)
{
    mc->acc[b][0] = EMPTY;
    if (acc == NULL) {
        return;
    }
    float n = sqrtf(acc->x * acc->x + acc->y * acc->y + acc->z * acc->z);
    if (!(fabsf(n - GRAVITY_M_S2) <= ACC_STILL * GRAVITY_M_S2)) {
        return; /* NaN too */
    }
    mc->acc[b][0] = (int16_t)lrintf(acc->x * ACC_LSB_PER_M_S2);
    mc->acc[b][1] = (int16_t)lrintf(acc->y * ACC_LSB_PER_M_S2);
    mc->acc[b][2] = (int16_t)lrintf(acc->z * ACC_LSB_PER_M_S2);
}

/* Step 1 of update: store the sample in the bin of its direction from bin_centre(). */
static void store_sample(qimu_magcal_f32 *mc, const float m[3], const qimu_vec3_f32 *acc)
{
    const qimu_magcal_fit_f32 *g = gate_fit(mc);
    if (g != NULL && fabsf(residual_of(g, m)) > mc->cfg.gate) {
        mc->gated++;
        return;
    }
    float c[3], d[3];
    for (int k = 0; k < 3; ++k) {
        mc->lo_ut[k] = m[k] < mc->lo_ut[k] ? m[k] : mc->lo_ut[k];
        mc->hi_ut[k] = m[k] > mc->hi_ut[k] ? m[k] : mc->hi_ut[k];
    }
    bin_centre(mc, c);
    vsub(m, c, d);
    unsigned b = bin_of(d);
    if (b >= QIMU_MAGCAL_BINS) {
        return;
    }
    if (mc->bin[b][0] == EMPTY) {
        mc->filled++;
    }
    for (int k = 0; k < 3; ++k) {
        mc->bin[b][k] = (int16_t)lrintf(m[k] * QIMU_MAGCAL_LSB_PER_UT);
    }
    store_accel(mc, b, acc);
    mc->stored++;
}

/* One row of the design matrix (Li and Griffiths 2004, eq. 1, constant fixed to 1):
 * [x^2 y^2 z^2 2xy 2xz 2yz 2x 2y 2z] p = 1, summed into the packed normal equations. */
static void accumulate(qimu_magcal_f32 *mc, const float u[3])
{
    float row[9] = {u[0] * u[0],        u[1] * u[1],        u[2] * u[2],
                    2.0f * u[0] * u[1], 2.0f * u[0] * u[2], 2.0f * u[1] * u[2],
                    2.0f * u[0],        2.0f * u[1],        2.0f * u[2]};
    float *a = mc->ata;
    for (int r = 0; r < 9; ++r) {
        for (int c = r; c < 9; ++c) {
            *a++ += row[r] * row[c];
        }
        mc->atb[r] += row[r];
    }
    mc->used++;
}

/* The sample of bin i belongs to bin b from the candidate's centre: moved there if b is empty,
 * else left in i until a sample of i's direction replaces it (dropping it would lose a
 * direction whenever the centre moves a little). Returns the bin that holds it now, or
 * QIMU_MAGCAL_BINS if it has no direction at all (dropped). */
static unsigned rebin(qimu_magcal_f32 *mc, unsigned i, unsigned b)
{
    if (b >= QIMU_MAGCAL_BINS) {
        mc->bin[i][0] = EMPTY;
        mc->filled--;
        return QIMU_MAGCAL_BINS;
    }
    if (b == i || mc->bin[b][0] != EMPTY) {
        return i;
    }
    memcpy(mc->bin[b], mc->bin[i], sizeof mc->bin[b]);
    memcpy(mc->acc[b], mc->acc[i], sizeof mc->acc[b]);
    mc->bin[i][0] = EMPTY;
    return b;
}

/* One row of the alignment's normal equations, from the sample of bin b. The angle between
 * gravity and the earth field is the same in every orientation, so a_hat . (R c_hat) = d for
 * the calibrated field c = S (m - h) and the alignment R the fit cannot see (S is symmetric:
 * it leaves out the rotation part of the iron and of the magnetometer's misalignment to the
 * accelerometer). Linearized about the current R0, R = exp([w]x) R0: the residual
 * a.c0 + (c0 x a).w - d, a row [c0 x a, -1] of the unknowns (w, d) (Gauss-Newton; the
 * dot-product invariant of Vasconcelos et al., "Geometric approach to strapdown magnetometer
 * calibration in sensor frame", IEEE Trans. Aerospace and Electronic Systems 47(2), 2011). */
static void align_accumulate(qimu_magcal_f32 *mc, unsigned b, const float d_ut[3])
{
    if (mc->acc[b][0] == EMPTY) {
        return;
    }
    float a[3], c[3], c0[3], row[4];
    for (int k = 0; k < 3; ++k) {
        a[k] = (float)mc->acc[b][k];
    }
    matvec(&mc->cand.soft_iron[0][0], d_ut, c);
    matvec(&mc->align[0][0], c, c0);
    float na = vnorm(a), nc = vnorm(c0);
    if (!(na > 0.0f && nc > 0.0f)) {
        return;
    }
    for (int k = 0; k < 3; ++k) {
        a[k] /= na;
        c0[k] /= nc;
    }
    row[0] = c0[1] * a[2] - c0[2] * a[1];
    row[1] = c0[2] * a[0] - c0[0] * a[2];
    row[2] = c0[0] * a[1] - c0[1] * a[0];
    row[3] = -1.0f;
    float r0 = a[0] * c0[0] + a[1] * c0[1] + a[2] * c0[2];
    float *n = mc->align_ata;
    for (int r = 0; r < 4; ++r) {
        for (int q = r; q < 4; ++q) {
            *n++ += row[r] * row[q];
        }
        mc->align_atb[r] -= row[r] * r0;
    }
    mc->align_used++;
}

/* Step 2 of update: one bin of the sweep. Its residual under the candidate (its histogram,
 * coverage and RMS evaluate the candidate) decides whether it joins the next fit's sums. */
static void sweep_bin(qimu_magcal_f32 *mc, unsigned i)
{
    if (mc->bin[i][0] == EMPTY) {
        return;
    }
    float m[3], u[3], c[3];
    bin_load(mc, i, m);
    bin_centre(mc, c);
    vsub(m, c, u);
    unsigned slot = rebin(mc, i, bin_of(u));
    if (slot >= QIMU_MAGCAL_BINS) {
        return;
    }
    if (mc->have_cand) {
        float r = fabsf(residual_of(&mc->cand, m));
        unsigned h = (unsigned)(r * (1.0f / RES_HIST_WIDTH));
        mc->res_hist[h < 16u ? h : 15u]++;
        if (r > mc->outlier_bound) {
            mc->outliers++;
            return;
        }
        mc->res2_sum += r * r;
        vsub(m, mc->cand.hard_iron_ut, u);
        unsigned b = bin_of(u);
        if (b < QIMU_MAGCAL_BINS) {
            bit_set(mc->seen, b);
        }
        align_accumulate(mc, slot, u);
    }
    for (int k = 0; k < 3; ++k) {
        mc->sweep_lo_ut[k] = m[k] < mc->sweep_lo_ut[k] ? m[k] : mc->sweep_lo_ut[k];
        mc->sweep_hi_ut[k] = m[k] > mc->sweep_hi_ut[k] ? m[k] : mc->sweep_hi_ut[k];
        u[k] = (m[k] - mc->centre_ut[k]) / mc->scale_ut;
    }
    accumulate(mc, u);
}

/* Solve the packed (upper triangle, row by row) symmetric positive definite system n x = y of
 * dim <= 9 unknowns by Cholesky, x into y. Returns 0 if a pivot is not positive (the data do
 * not determine the unknowns). */
static int solve_spd(const float *n, float *y, int dim)
{
    float l[9][9], trace = 0.0f;
    const float *a = n;
    for (int r = 0; r < dim; ++r) {
        for (int c = r; c < dim; ++c) {
            l[c][r] = *a++;
        }
        trace += l[r][r];
    }
    float tiny = 1e-7f * trace;
    for (int j = 0; j < dim; ++j) {
        for (int k = 0; k < j; ++k) {
            l[j][j] -= l[j][k] * l[j][k];
        }
        if (!(l[j][j] > tiny)) {
            return 0;
        }
        l[j][j] = sqrtf(l[j][j]);
        for (int i = j + 1; i < dim; ++i) {
            for (int k = 0; k < j; ++k) {
                l[i][j] -= l[i][k] * l[j][k];
            }
            l[i][j] /= l[j][j];
        }
    }
    for (int i = 0; i < dim; ++i) { /* L z = y, then L^T x = z */
        for (int k = 0; k < i; ++k) {
            y[i] -= l[i][k] * y[k];
        }
        y[i] /= l[i][i];
    }
    for (int i = dim - 1; i >= 0; --i) {
        for (int k = i + 1; k < dim; ++k) {
            y[i] -= l[k][i] * y[k];
        }
        y[i] /= l[i][i];
    }
    return 1;
}

/* Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations (Golub and Van
 * Loan, Matrix Computations, 4th ed., section 8.5.2, algorithm 8.5.3): a = v diag(w) v^T. */
static void jacobi3(float a[3][3], float w[3], float v[3][3])
{
    static const int P[3] = {0, 0, 1}, Q[3] = {1, 2, 2};
    memset(v, 0, 9 * sizeof(float));
    v[0][0] = v[1][1] = v[2][2] = 1.0f;
    for (int sweep = 0; sweep < JACOBI_SWEEPS; ++sweep) {
        for (int k = 0; k < 3; ++k) {
            int p = P[k], q = Q[k];
            if (fabsf(a[p][q]) <= 1e-12f * (fabsf(a[p][p]) + fabsf(a[q][q]))) {
                continue;
            }
            float tau = (a[q][q] - a[p][p]) / (2.0f * a[p][q]);
            float t = (tau >= 0.0f ? 1.0f : -1.0f) / (fabsf(tau) + sqrtf(1.0f + tau * tau));
            float c = 1.0f / sqrtf(1.0f + t * t), s = t * c;
            for (int i = 0; i < 3; ++i) { /* a = J^T a J, v = v J */
                float aip = a[i][p], aiq = a[i][q];
                a[i][p] = c * aip - s * aiq;
                a[i][q] = s * aip + c * aiq;
            }
            for (int i = 0; i < 3; ++i) {
                float api = a[p][i], aqi = a[q][i];
                a[p][i] = c * api - s * aqi;
                a[q][i] = s * api + c * aqi;
                float vip = v[i][p], viq = v[i][q];
                v[i][p] = c * vip - s * viq;
                v[i][q] = s * vip + c * viq;
            }
        }
    }
    for (int i = 0; i < 3; ++i) {
        w[i] = a[i][i];
    }
}

/* 3x3 inverse by the adjugate; returns 0 if singular. */
static int inv3(float m[3][3], float out[3][3])
{
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
            out[r][c] = m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1];
        }
    }
    float det = m[0][0] * out[0][0] + m[0][1] * out[1][0] + m[0][2] * out[2][0];
    if (!(fabsf(det) > 1e-20f)) {
        return 0;
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            out[r][c] /= det;
        }
    }
    return 1;
}

/* The ellipsoid of parameters p (centred, scaled coordinates) as h, S and the field:
 * x^T A x + 2 b^T x = 1 is (x - x0)^T (A / k) (x - x0) = 1 with x0 = -A^-1 b, k = 1 + x0^T A x0;
 * S = f sqrtm(A / k) maps it onto the sphere of radius f (in scaled units). */
static int fit_from_params(const qimu_magcal_f32 *mc, const float p[9], qimu_magcal_fit_f32 *f)
{
    float a[3][3] = {{p[0], p[3], p[4]}, {p[3], p[1], p[5]}, {p[4], p[5], p[2]}}, ai[3][3];
    float x0[3], ax0[3], w[3], v[3][3];
    if (!inv3(a, ai)) {
        return 0;
    }
    matvec(&ai[0][0], p + 6, x0);
    for (int k = 0; k < 3; ++k) {
        x0[k] = -x0[k];
    }
    matvec(&a[0][0], x0, ax0);
    float k = 1.0f + x0[0] * ax0[0] + x0[1] * ax0[1] + x0[2] * ax0[2];
    if (!(k > 0.0f)) {
        return 0;
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            a[r][c] /= k;
        }
    }
    jacobi3(a, w, v);
    float wmin = fminf(w[0], fminf(w[1], w[2])), wmax = fmaxf(w[0], fmaxf(w[1], w[2]));
    if (!(wmin > 0.0f) || !isfinite(wmax)) {
        return 0;
    }
    /* det S = 1: f^3 sqrt(w0 w1 w2) = 1; else |S (m - h)| = field_ut */
    float scale = mc->scale_ut;
    float f0 = mc->cfg.field_ut > 0.0f ? mc->cfg.field_ut / scale
                                       : 1.0f / cbrtf(sqrtf(w[0] * w[1] * w[2]));
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            f->soft_iron[r][c] =
                f0 * (v[r][0] * v[c][0] * sqrtf(w[0]) + v[r][1] * v[c][1] * sqrtf(w[1]) +
                      v[r][2] * v[c][2] * sqrtf(w[2]));
        }
        f->hard_iron_ut[r] = mc->centre_ut[r] + scale * x0[r];
    }
    f->field_ut = f0 * scale;
    f->axis_ratio = sqrtf(wmax / wmin);
    f->coverage = 0.0f;
    f->residual = 0.0f;
    return isfinite(f->field_ut) && f->field_ut > 0.0f;
}

static unsigned popcount_bins(const uint8_t *bits)
{
    unsigned n = 0;
    for (unsigned i = 0; i < QIMU_MAGCAL_BINS; ++i) {
        n += (unsigned)bit_get(bits, i);
    }
    return n;
}

/* f with the soft iron of c turned by the alignment: R S. */
static void aligned(const qimu_magcal_f32 *mc, const qimu_magcal_fit_f32 *c, qimu_magcal_fit_f32 *f)
{
    for (int r = 0; r < 3; ++r) {
        for (int q = 0; q < 3; ++q) {
            f->soft_iron[r][q] = mc->align[r][0] * c->soft_iron[0][q] +
                                 mc->align[r][1] * c->soft_iron[1][q] +
                                 mc->align[r][2] * c->soft_iron[2][q];
        }
    }
}

/* R = exp([k]x th) by Rodrigues' formula, k a unit axis, th <= MAX_ALIGN_STEP_RAD: sin and
 * 1 - cos by their Taylor series to th^3 and th^4 (the next terms below 3e-9 there), so that
 * no libm sinf / cosf is linked for one small step per sweep. */
static void rodrigues(const float k[3], float th, float r[3][3])
{
    float t2 = th * th, s = th * (1.0f - t2 / 6.0f), v = 0.5f * t2 * (1.0f - t2 / 12.0f);
    r[0][0] = 1.0f - v * (k[1] * k[1] + k[2] * k[2]);
    r[1][1] = 1.0f - v * (k[0] * k[0] + k[2] * k[2]);
    r[2][2] = 1.0f - v * (k[0] * k[0] + k[1] * k[1]);
    r[0][1] = v * k[0] * k[1] - s * k[2];
    r[1][0] = v * k[0] * k[1] + s * k[2];
    r[0][2] = v * k[0] * k[2] + s * k[1];
    r[2][0] = v * k[0] * k[2] - s * k[1];
    r[1][2] = v * k[1] * k[2] - s * k[0];
    r[2][1] = v * k[1] * k[2] + s * k[0];
}

/* The end of a sweep, alignment: one Gauss-Newton step R = exp([w]x) R, w limited to
 * MAX_ALIGN_STEP_RAD, when enough bins held an accelerometer sample. */
static void align_step(qimu_magcal_f32 *mc)
{
    float x[4];
    memcpy(x, mc->align_atb, sizeof x);
    if (mc->align_used < MIN_ALIGN_BINS || !solve_spd(mc->align_ata, x, 4)) {
        return;
    }
    float th = sqrtf(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    if (!(th > 1e-9f)) {
        return;
    }
    float k[3] = {x[0] / th, x[1] / th, x[2] / th}, r[3][3], out[3][3];
    rodrigues(k, fminf(th, MAX_ALIGN_STEP_RAD), r);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            out[i][j] =
                r[i][0] * mc->align[0][j] + r[i][1] * mc->align[1][j] + r[i][2] * mc->align[2][j];
        }
    }
    for (int i = 0; i < 3; ++i) { /* (element-wise: GCC 12 -O3 misreads a memcpy of it) */
        for (int j = 0; j < 3; ++j) {
            mc->align[i][j] = out[i][j];
        }
    }
}

/* The candidate of the last sweep, now that this sweep measured it: coverage, residual, and
 * whether it is published; the next sweep's outlier bound from the median residual. */
static void evaluate_candidate(qimu_magcal_f32 *mc)
{
    qimu_magcal_fit_f32 *c = &mc->cand;
    unsigned inliers = mc->used, half = (mc->used + mc->outliers + 1u) / 2u, cum = 0, h = 0;
    c->coverage = (float)popcount_bins(mc->seen) / (float)QIMU_MAGCAL_BINS;
    c->residual = inliers > 0u ? sqrtf(mc->res2_sum / (float)inliers) : 1.0f;
    while (h < 15u && cum + mc->res_hist[h] < half) {
        cum += mc->res_hist[h++];
    }
    float median = (float)(h + 1u) * RES_HIST_WIDTH;
    mc->outlier_bound = fmaxf(mc->cfg.outlier_min, OUTLIER_MEDIANS * median);
    const qimu_magcal_config_f32 *g = &mc->cfg;
    int ok = c->coverage >= g->min_coverage && c->residual <= g->max_residual &&
             c->axis_ratio <= g->max_axis_ratio && mc->have_evaluated;
    if (ok) {
        float d[3];
        vsub(c->hard_iron_ut, mc->evaluated.hard_iron_ut, d);
        ok = vnorm(d) <= g->agree * c->field_ut;
    }
    if (ok) {
        mc->published = *c;
        aligned(mc, c, &mc->published);
        mc->have_published = 1;
        mc->publications = sat_inc16(mc->publications);
    } else {
        mc->refused = sat_inc16(mc->refused);
    }
    mc->evaluated = *c;
    mc->have_evaluated = 1;
}

/* A fit's centre beyond the data's extremes by more than its own radius is no ellipsoid of
 * these data (nearly planar data, say). */
static int centre_plausible(const qimu_magcal_f32 *mc, const qimu_magcal_fit_f32 *f)
{
    for (int k = 0; k < 3; ++k) {
        if (!(f->hard_iron_ut[k] >= mc->lo_ut[k] - f->field_ut &&
              f->hard_iron_ut[k] <= mc->hi_ut[k] + f->field_ut)) {
            return 0;
        }
    }
    return 1;
}

/* The end of a sweep: evaluate the candidate, solve the next one, start the next sweep. */
static void sweep_end(qimu_magcal_f32 *mc)
{
    if (mc->used > 0u) { /* the extremes of the inliers still held: a transient's go */
        memcpy(mc->lo_ut, mc->sweep_lo_ut, sizeof mc->lo_ut);
        memcpy(mc->hi_ut, mc->sweep_hi_ut, sizeof mc->hi_ut);
    }
    if (mc->have_cand) {
        evaluate_candidate(mc);
        align_step(mc);
        if (mc->outliers > mc->used) {
            /* Most bins disagree with the candidate: it is the outlier (a fit of a transient,
             * or of too few directions). The next sweep starts afresh from every bin. */
            mc->have_cand = 0;
            sweep_start(mc);
            return;
        }
    }
    /* No fit, or one centred beyond the data: the next sweep is centred on the extremes'
     * midpoint (seen from a centre far off, the data lie in a small cap and the normal
     * equations stay singular: a candidate kept then would never be replaced). */
    qimu_magcal_fit_f32 f;
    mc->have_cand = 0;
    if (mc->used >= MIN_FIT_BINS && solve_spd(mc->ata, mc->atb, 9) &&
        fit_from_params(mc, mc->atb, &f)) {
        mc->fits = sat_inc16(mc->fits);
        mc->have_cand = (uint8_t)centre_plausible(mc, &f);
        mc->cand = f;
    }
    sweep_start(mc);
}

void qimu_magcal_update_accel_f32(qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut,
                                  const qimu_vec3_f32 *accel_m_s2)
{
    float m[3] = {mag_raw_ut->x, mag_raw_ut->y, mag_raw_ut->z};
    mc->samples++;
    if (!(fabsf(m[0]) <= QIMU_MAGCAL_RANGE_UT && fabsf(m[1]) <= QIMU_MAGCAL_RANGE_UT &&
          fabsf(m[2]) <= QIMU_MAGCAL_RANGE_UT)) {
        mc->invalid++; /* NaN fails every comparison */
    } else {
        store_sample(mc, m, accel_m_s2);
    }
    if (mc->cursor < QIMU_MAGCAL_BINS) {
        sweep_bin(mc, mc->cursor++);
    } else {
        sweep_end(mc);
    }
}

void qimu_magcal_update_f32(qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut)
{
    qimu_magcal_update_accel_f32(mc, mag_raw_ut, NULL);
}

int qimu_magcal_apply_f32(const qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut,
                          qimu_vec3_f32 *mag_cal_ut)
{
    if (!mc->have_published) {
        *mag_cal_ut = *mag_raw_ut;
        return 0;
    }
    float m[3] = {mag_raw_ut->x, mag_raw_ut->y, mag_raw_ut->z}, d[3], c[3];
    vsub(m, mc->published.hard_iron_ut, d);
    matvec(&mc->published.soft_iron[0][0], d, c);
    mag_cal_ut->x = c[0];
    mag_cal_ut->y = c[1];
    mag_cal_ut->z = c[2];
    return 1;
}

int qimu_magcal_get_f32(const qimu_magcal_f32 *mc, qimu_magcal_fit_f32 *out)
{
    if (!mc->have_published) {
        return 0;
    }
    *out = mc->published;
    return 1;
}

void qimu_magcal_status_get_f32(const qimu_magcal_f32 *mc, qimu_magcal_status_f32 *out)
{
    memset(out, 0, sizeof *out);
    out->coverage = (float)mc->filled / (float)QIMU_MAGCAL_BINS;
    if (mc->have_evaluated) {
        out->latest = mc->evaluated;
    }
    out->samples = mc->samples;
    out->stored = mc->stored;
    out->gated = mc->gated;
    out->invalid = mc->invalid;
    out->fits = mc->fits;
    out->refused = mc->refused;
    out->published = mc->have_published;
    out->publications = mc->publications;
    out->outliers = mc->outliers;
}

/* CRC-32, IEEE 802.3 polynomial, reflected (0xEDB88320), initial and final value 0xFFFFFFFF:
 * the check value of "123456789" is 0xCBF43926. Bitwise: no table in flash. */
static uint32_t crc32_of(const void *data, size_t n)
{
    const uint8_t *p = (const uint8_t *)data;
    uint32_t crc = 0xFFFFFFFFu;
    while (n--) {
        crc ^= *p++;
        for (int k = 0; k < 8; ++k) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return ~crc;
}

int qimu_magcal_save_f32(const qimu_magcal_f32 *mc, qimu_magcal_saved_f32 *out)
{
    if (!mc->have_published) {
        return 0;
    }
    memset(out, 0, sizeof *out);
    out->version = QIMU_MAGCAL_SAVED_VERSION;
    out->fit = mc->published;
    out->crc32 = crc32_of(out, offsetof(qimu_magcal_saved_f32, crc32));
    return 1;
}

/* A restored fit must look like one the calibrator publishes. */
static int fit_plausible(const qimu_magcal_fit_f32 *f)
{
    const float *s = &f->soft_iron[0][0];
    for (int i = 0; i < 9; ++i) {
        if (!(fabsf(s[i]) < 100.0f)) {
            return 0;
        }
    }
    for (int k = 0; k < 3; ++k) {
        if (!(fabsf(f->hard_iron_ut[k]) <= QIMU_MAGCAL_RANGE_UT)) {
            return 0;
        }
    }
    return f->field_ut > 0.0f && f->field_ut <= QIMU_MAGCAL_RANGE_UT && f->coverage >= 0.0f &&
           f->coverage <= 1.0f && f->residual >= 0.0f && f->residual < 1.0f &&
           f->axis_ratio >= 1.0f && f->axis_ratio <= 10.0f;
}

int qimu_magcal_restore_f32(qimu_magcal_f32 *mc, const qimu_magcal_config_f32 *cfg,
                            const qimu_magcal_saved_f32 *saved)
{
    if (qimu_magcal_config_check_f32(cfg) != QIMU_MAGCAL_OK) {
        return QIMU_MAGCAL_BAD_CONFIG;
    }
    if (saved->version != QIMU_MAGCAL_SAVED_VERSION ||
        saved->crc32 != crc32_of(saved, offsetof(qimu_magcal_saved_f32, crc32)) ||
        !fit_plausible(&saved->fit)) {
        return QIMU_MAGCAL_BAD_STATE;
    }
    (void)qimu_magcal_init_f32(mc, cfg);
    mc->published = saved->fit;
    mc->cand = saved->fit;
    mc->have_published = 1;
    mc->have_cand = 1;
    sweep_start(mc);
    return QIMU_MAGCAL_OK;
}
