/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the complementary filters (`make fuzz`): cf_f32 and cf_q30, 6D and 9D,
 * all four fed the same stream decoded from the input bytes, with the fixed-rate update or the
 * per-sample update_dt (one input byte chooses).
 *
 * Input layout (every byte is optional: a short input reads zeros):
 *   mode byte   bit 0: update_dt; bit 1: config changes must be accepted by both filters.
 *   n, changes  n % 16 config changes: a field byte, a choice byte, and for a raw choice the
 *               float's four bytes. A change is kept only if qimu_cf_init_f32() accepts the
 *               config with it (in the common mode: and qimu_cf_config_to_q30() and
 *               qimu_cf_init_q30() too), so the config is hostile but accepted. The fixed
 *               point runs on the last config both accept.
 *   pose, bias  the start pose and a constant gyro bias of the realistic readings (6 bytes).
 *   ops         runs of realistic samples of a known motion; single samples whose fields are
 *               realistic, extreme finite (1e18, 3e38, denormals, -0), NaN or Inf, with dt
 *               1.4e-45, 0 or huge; resets.
 *
 * Checks after every update (cf_pair.h): float outputs and state finite, | |q| - 1 | <= 1e-5
 * (cf_f32.h), the fixed-point | |q| - 2^30 | within its renormalization band, the internals of
 * both (with the sample's magnetometer) finite and within their documented ranges. Agreement of the
 * two filters, when they run the same config:
 *   - On the realistic prefix (no garbage sample and no split decision, CF_DECISIONS, since
 *     init): the tilt (the up direction in sensor axes) within CF_TILT_TOL_DEG and the
 *     orientation within CF_QUAT_TOL_DEG at every sample (6D too: without a heading reference
 *     both still integrate the same gyro from the same start).
 *   - After garbage or a split decision the filters may disagree (the fixed point saturates
 *     what the float takes at face value, e.g. a 1e6 rad/s rate), and the difference must
 *     decay: once the realistic run since then is longer than the settling time
 *         startup_s + accel_recovery_s + 7 tau_accel_s  (9D: + mag_reject_max_s + 7 tau_mag_s),
 *     i.e. every rejection timer ran out and a difference of 180 deg decayed below 0.2 deg, the
 *     tilt must agree within CF_TILT_TOL_DEG + 1.5 tau_accel_s E, E the envelope of the bias
 *     difference |Db| decaying with tau_accel_s (the offset a bias difference leaves in a
 *     first-order correction); in 9D the orientation within CF_QUAT_TOL_DEG + 1.5 tau E, tau
 *     the larger of tau_accel_s and tau_mag_s. The biases themselves are not required to
 *     agree: they may keep the garbage's imprint for bias_tau_motion_s, and one filter may
 *     declare rest (and re-estimate its bias) long before the other.
 * A hang is caught by libFuzzer's -timeout. A failed check prints "fuzz_cf: FAIL <what> ..."
 * (the first one also the config) and retires that filter for the rest of the input, so a
 * shallow float failure does not hide the fixed point's behaviour; the input aborts at its end
 * and libFuzzer saves it as a crash.
 */
#include <float.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "cf_pair.h"
#include "cf_truth_f64.h"

/* Agreement tolerances [deg] on realistic input (see above). The committed traces agree to
 * 0.003 deg RMS (make test-cf-q30-traces); hostile configs (gains at their 1/2 limit, rejection
 * thresholds at zero) quantize coarser in fixed point, so the fuzz bound is wider. */
#define CF_TILT_TOL_DEG 0.5
#define CF_QUAT_TOL_DEG 1.0
/* Threshold decisions: when the two filters' flags differ in one of these after an update
 * (one declares rest, rejects the accelerometer or the magnetometer, or re-learns the field, and
 * the other does not: possible at a threshold's edge, as the formats differ), they follow
 * different corrections from then on, and the check treats it as garbage: settle again. */
#define CF_DECISIONS                                                                               \
    (QIMU_CF_FLAG_AT_REST | QIMU_CF_FLAG_ACCEL_REJECTED | QIMU_CF_FLAG_MAG_REJECTED |              \
     QIMU_CF_FLAG_MAG_RELEARNED | QIMU_CF_FLAG_INITIALIZING)
/* Decay: the settling time spans this many time constants (180 deg e^-7 = 0.16 deg). */
#define CF_SETTLE_TAUS 7.0
/* Upper limit of samples per input: 300 s at 100 Hz, longer than the settling time of the
 * default config in 9D (192 s), and about 0.3 s of fuzzing time under the sanitizers. */
#define CF_MAX_SAMPLES 30000L

typedef struct {
    const uint8_t *p;
    size_t n, i;
} reader;

static uint8_t rd8(reader *r)
{
    return r->i < r->n ? r->p[r->i++] : 0u;
}

static float rdf(reader *r)
{
    uint32_t u = 0;
    float f;
    for (int k = 0; k < 4; k++) {
        u = (u << 8) | rd8(r);
    }
    memcpy(&f, &u, sizeof f);
    return f;
}

/* --------------------------------------------------------------------------------------------
 * Config
 * ------------------------------------------------------------------------------------------ */

#define NCAND 10
typedef struct {
    size_t off;
    float cand[NCAND];
} field;

#define F(name) offsetof(qimu_cf_config_f32, name)
#define TINY    1.4e-45f
static const field fields[] = {
    {F(sample_rate_hz),
     {100.0f, 50.0f, 200.0f, 1000.0f, 10.5f, 1.5f, 65535.0f, 1e6f, 3e38f, 20.0f}},
    {F(tau_accel_s), {TINY, 0.01f, 0.5f, 1.0f, 30.0f, 254.0f, 1e6f, 3e38f, 0.04f, 10.0f}},
    {F(tau_mag_s), {TINY, 0.01f, 0.5f, 2.0f, 30.0f, 254.0f, 1e6f, 3e38f, 0.04f, 10.0f}},
    {F(startup_s), {TINY, 0.05f, 0.2f, 0.5f, 5.0f, 254.0f, 1e6f, 3e38f, 0.1f, 2.0f}},
    {F(bias_tau_motion_s), {0.0f, TINY, 1e-30f, 0.1f, 10.0f, 254.0f, 1e6f, 3e38f, 1.0f, 1000.0f}},
    {F(rest_tau_s), {TINY, 0.02f, 0.1f, 1.0f, 10.0f, 254.0f, 1e6f, 3e38f, 0.5f, 5.0f}},
    {F(bias_limit_rad_s), {0.0f, TINY, 0.01f, 1.0f, 1.99f, 10.0f, 1e6f, 3e38f, 0.1f, 0.5f}},
    {F(rest_gyro_rad_s), {TINY, 1e-6f, 0.01f, 0.1f, 0.99f, 1.5f, 1e6f, 3e38f, 0.5f, 0.05f}},
    {F(rest_accel_m_s2), {TINY, 1e-6f, 0.01f, 0.1f, 1.0f, 1.99f, 1e6f, 3e38f, 0.3f, 5.0f}},
    {F(rest_time_s), {0.0f, TINY, 0.01f, 0.2f, 1.0f, 100.0f, 254.0f, 1e6f, 3e38f, 5.0f}},
    {F(accel_reject_rad), {TINY, 0.001f, 0.05f, 0.5f, 1.5707f, 1.5708f, 3.2f, 3e38f, 1.0f, 0.3f}},
    {F(accel_recovery_s), {0.0f, TINY, 0.01f, 0.5f, 2.0f, 100.0f, 254.0f, 1e6f, 3e38f, 10.0f}},
    {F(mag_tol), {TINY, 0.001f, 0.05f, 0.5f, 1.0f, 1.99f, 10.0f, 3e38f, 0.2f, 0.01f}},
    {F(mag_reject_max_s), {0.0f, TINY, 0.01f, 0.5f, 5.0f, 100.0f, 254.0f, 1e6f, 3e38f, 20.0f}},
    {F(gyro_range_rad_s), {0.0f, TINY, 0.5f, 4.36f, 8.7f, 34.9f, 65.0f, 1e6f, 3e38f, 17.4f}},
    {F(max_gap_s), {TINY, 0.001f, 0.02f, 0.1f, 0.5f, 0.999f, 2.0f, 1e6f, 3e38f, 0.05f}},
    {F(mag_rate_hz), {0.0f, TINY, 0.5f, 1.01f, 10.0f, 25.0f, 50.0f, 1e4f, 3e38f, 2.0f}},
};
#define NFIELDS (sizeof fields / sizeof fields[0])

/* Accepted by both filters. qimu_cf_init_q30() is asked too: it rejects some configs that
 * qimu_cf_config_to_q30() accepts (a tiny rest_accel_m_s2, rest_gyro_rad_s, mag_tol or
 * max_gap_s rounds to a zero field), which leaves the caller with a converted config it
 * cannot use; the fuzzer treats those as not accepted by the fixed point. */
static int both_accept(const qimu_cf_config_f32 *c)
{
    qimu_cf_f32 f;
    qimu_cf_q30 z;
    qimu_cf_config_q30 q;
    return qimu_cf_init_f32(&f, c) == QIMU_CF_OK && qimu_cf_config_to_q30(c, &q) == QIMU_CF_OK &&
           qimu_cf_init_q30(&z, &q) == QIMU_CF_OK;
}

/* Draw the configs: cf for the float filter, cq (accepted by both) for the fixed point. */
static void draw_config(reader *r, int common, qimu_cf_config_f32 *cf, qimu_cf_config_f32 *cq)
{
    qimu_cf_config_default_f32(cf);
    *cq = *cf;
    unsigned n = rd8(r) % 16u;
    for (unsigned k = 0; k < n; k++) {
        qimu_cf_config_f32 t = *cf;
        uint8_t which = rd8(r), choice = rd8(r);
        unsigned fi = which % (NFIELDS + 2u);
        if (fi < NFIELDS) {
            float v = choice < NCAND * 24 ? fields[fi].cand[choice % NCAND] : rdf(r);
            memcpy((char *)&t + fields[fi].off, &v, sizeof v);
        } else if (fi == NFIELDS) {
            t.earth_frame = (qimu_earth_frame)(choice % 3u);
        } else {
            /* one of the 24 axis permutations (some pairs are not perpendicular: rejected) */
            qimu_quat_f32 a;
            if (qimu_cf_alignment_from_axes_f32(
                    (qimu_axis)(choice % 6u), (qimu_axis)((choice / 6u) % 6u), &a) == QIMU_CF_OK) {
                t.alignment = a;
            }
        }
        qimu_cf_f32 probe;
        if (common ? both_accept(&t) : qimu_cf_init_f32(&probe, &t) == QIMU_CF_OK) {
            *cf = t;
            if (both_accept(cf)) {
                *cq = *cf;
            }
        }
    }
}

/* --------------------------------------------------------------------------------------------
 * Samples
 * ------------------------------------------------------------------------------------------ */

static const float specials[] = {
    1e18f,     -1e18f, 1e6f,     -1e6f,   3e38f,   -3e38f, FLT_MAX,   -FLT_MAX,
    1e10f,     1e15f,  1.4e-45f, -1e-40f, -0.0f,   0.0f,   NAN,       INFINITY,
    -INFINITY, 64.0f,  -64.0f,   256.5f,  4096.5f, 1e-20f, -1.4e-45f, 1.18e-38f,
};
#define NSPECIAL (sizeof specials / sizeof specials[0])

static float special(reader *r)
{
    uint8_t c = rd8(r);
    return c < 240u ? specials[c % NSPECIAL] : rdf(r);
}

/* Replace parts of v by extreme values (class byte c): 1 one axis, 2 all axes, 3 scaled. */
static int garble(reader *r, qimu_vec3_f32 *v)
{
    uint8_t c = rd8(r);
    float *a[3] = {&v->x, &v->y, &v->z};
    switch (c & 3u) {
    case 1:
        *a[(c >> 2) % 3u] = special(r);
        return 1;
    case 2:
        for (int i = 0; i < 3; i++) {
            *a[i] = special(r);
        }
        return 1;
    case 3: {
        float s = special(r);
        for (int i = 0; i < 3; i++) {
            *a[i] *= s;
        }
        return 1;
    }
    default:
        return 0;
    }
}

typedef struct {
    cfp_pair p[2];          /* 6D, 9D */
    int q30_same;           /* the fixed point runs the float's config */
    qimu_cf_config_f32 cfg; /* the float's */
    double settle_s[2];     /* settling time after garbage, per dimension */
    double good_s[2];       /* per dimension: realistic run since the last garbage sample or
                             * split decision [s] */
    int clean[2];           /* per dimension: no garbage and no split decision since init */
    int retired[2][3];      /* per dimension: float, fixed point, agreement check failed */
    int failed;
    long splits;
    double db_env[2][2]; /* per dimension: bias difference envelopes [deg/s] (step()) */
    float dt_nom;
    long samples;
    cft_truth t;
    float gyro_bias[3]; /* added to the realistic gyro readings [rad/s] */
} fz;

static const char *const field_names[] = {
    "sample_rate_hz",    "tau_accel_s",      "tau_mag_s",        "startup_s",
    "bias_tau_motion_s", "rest_tau_s",       "bias_limit_rad_s", "rest_gyro_rad_s",
    "rest_accel_m_s2",   "rest_time_s",      "accel_reject_rad", "accel_recovery_s",
    "mag_tol",           "mag_reject_max_s", "gyro_range_rad_s", "max_gap_s",
    "mag_rate_hz"};

/* The config fields that differ from the defaults, for the failure report. */
static void print_config(const fz *z)
{
    qimu_cf_config_f32 d;
    qimu_cf_config_default_f32(&d);
    fprintf(stderr, "fuzz_cf: config (%s):", z->q30_same ? "both filters" : "float only");
    for (size_t i = 0; i < NFIELDS; i++) {
        float a, b;
        memcpy(&a, (const char *)&z->cfg + fields[i].off, sizeof a);
        memcpy(&b, (const char *)&d + fields[i].off, sizeof b);
        if (memcmp(&a, &b, sizeof a) != 0) {
            fprintf(stderr, " %s=%.9g", field_names[i], a);
        }
    }
    if (z->cfg.earth_frame != d.earth_frame) {
        fprintf(stderr, " earth_frame=%d", (int)z->cfg.earth_frame);
    }
    if (memcmp(&z->cfg.alignment, &d.alignment, sizeof d.alignment) != 0) {
        fprintf(stderr, " alignment=(%g %g %g %g)", z->cfg.alignment.w, z->cfg.alignment.x,
                z->cfg.alignment.y, z->cfg.alignment.z);
    }
    fprintf(stderr, "\n");
}

/* A failed check retires that filter for the rest of the input (so a shallow float failure
 * does not hide the fixed point's behaviour further on) and fails the input at its end. */
static void fail(fz *z, int d, int which, const char *what, double a, double b)
{
    if (!z->failed) {
        print_config(z);
    }
    fprintf(stderr,
            "fuzz_cf: FAIL %s %s %s at sample %ld: %.6g (limit %.6g); %s, good run %.3f s\n", what,
            d ? "9D" : "6D", z->p[d].use_dt ? "update_dt" : "update", z->samples, a, b,
            z->clean[d] ? "realistic so far" : "after garbage or a split decision", z->good_s[d]);
    z->retired[d][which] = 1;
    z->failed = 1;
}

static void step(fz *z, const cfp_sample *s, int garbage, double adv_dt)
{
    for (int d = 0; d < 2; d++) {
        cfp_pair *p = &z->p[d];
        if (garbage) {
            z->clean[d] = 0;
            z->good_s[d] = 0.0;
        } else {
            z->good_s[d] += adv_dt;
        }
        if (!z->retired[d][0]) {
            cfp_update_f32(p, s);
            unsigned bf = cfp_check_f32(&p->f);
            if (bf & CFP_NONFINITE) {
                fail(z, d, 0, "cf_f32 non-finite state", 0.0, 0.0);
            } else if (bf & CFP_NORM) {
                qimu_quat_f32 q = qimu_cf_quat_f32(&p->f);
                fail(z, d, 0, "cf_f32 | |q| - 1 |", fabs(cfp_norm4(q.w, q.x, q.y, q.z) - 1.0),
                     CFP_F32_NORM_TOL);
            }
        }
        if (!z->retired[d][1]) {
            cfp_update_q30(p, s);
            if (cfp_check_q30(&p->q)) {
                fail(z, d, 1, "cf_q30 | |q| - 2^30 | [LSB]", cfp_q30_norm_err_lsb(p->q.q),
                     CFP_Q30_NORM_TOL_LSB);
            }
        }
        unsigned bi = cfp_check_internals(p, s, !z->retired[d][0], !z->retired[d][1]);
        if (bi & 1u) {
            fail(z, d, 0, "cf_f32 internals out of range", 0.0, 0.0);
        }
        if (bi & 2u) {
            fail(z, d, 1, "cf_q30 internals out of range", 0.0, 0.0);
        }
        /* The steady offset a bias difference Db(s) leaves decays with the correction's time
         * constant tau, so it is bounded by tau times the envelope max(|Db(t)|, its past values
         * decayed by e^(-(t - s) / tau)). Kept in deg/s, for tau_accel_s (tilt) and the
         * larger of tau_accel_s and tau_mag_s (orientation in 9D). */
        if (!z->retired[d][0] && !z->retired[d][1] &&
            ((qimu_cf_flags_f32(&p->f) ^ qimu_cf_flags_q30(&p->q)) & CF_DECISIONS)) {
            z->clean[d] = 0;
            z->good_s[d] = 0.0;
            z->splits++;
        }
        if (!z->clean[d] && !z->retired[d][0] && !z->retired[d][1]) {
            double db = cfp_bias_diff(p) * (180.0 / M_PI);
            double taus[2] = {z->cfg.tau_accel_s,
                              d ? fmax(z->cfg.tau_accel_s, z->cfg.tau_mag_s) : z->cfg.tau_accel_s};
            for (int k = 0; k < 2; k++) {
                z->db_env[d][k] = fmax(db, z->db_env[d][k] * exp(-adv_dt / taus[k]));
            }
        }
        if (z->retired[d][0] || z->retired[d][1] || z->retired[d][2] || !z->q30_same ||
            !(z->clean[d] || z->good_s[d] > z->settle_s[d])) {
            continue;
        }
        double tau = d ? fmax(z->cfg.tau_accel_s, z->cfg.tau_mag_s) : z->cfg.tau_accel_s;
        double tilt_tol = CF_TILT_TOL_DEG + 1.5 * z->db_env[d][0] * z->cfg.tau_accel_s;
        double quat_tol = CF_QUAT_TOL_DEG + 1.5 * z->db_env[d][1] * tau;
        double tilt = cfp_tilt_diff_deg(p);
        double dq = cfp_quat_diff_deg(p);
        if (!(tilt <= tilt_tol)) {
            fail(z, d, 2, "tilt disagreement [deg]", tilt, tilt_tol);
        } else if ((d || z->clean[d]) && !(dq <= quat_tol)) {
            /* 6D after garbage: no heading reference, so a heading difference never decays */
            fail(z, d, 2, "orientation disagreement [deg]", dq, quat_tol);
        }
    }
    z->samples++;
}

/* The realistic reading of the motion now, then the motion advanced by dt. */
static void realistic(fz *z, cfp_sample *s, float dt)
{
    cft_sense(&z->t, &s->gyro, &s->accel, &s->mag);
    s->gyro.x += z->gyro_bias[0];
    s->gyro.y += z->gyro_bias[1];
    s->gyro.z += z->gyro_bias[2];
    s->dt = dt;
}

static void advance(fz *z, double dt)
{
    qref_vec r = {z->t.w.x * dt, z->t.w.y * dt, z->t.w.z * dt};
    z->t.q = qref_normalize(qref_mul(z->t.q, qref_exp(r)));
}

/* A run of realistic samples: a constant body rate (or rest), dt jittered in update_dt mode. */
static void good_run(fz *z, reader *r)
{
    long n = 16L * (1 + rd8(r));
    uint8_t m = rd8(r);
    double scale = (m & 3u) == 0 ? 0.0 : ((m & 3u) == 1 ? 0.1 : ((m & 3u) == 2 ? 1.0 : 5.0));
    z->t.w.x = scale * ((int)rd8(r) - 128) / 128.0;
    z->t.w.y = scale * ((int)rd8(r) - 128) / 128.0;
    z->t.w.z = scale * ((int)rd8(r) - 128) / 128.0;
    uint8_t jit = rd8(r);
    for (long i = 0; i < n && z->samples < CF_MAX_SAMPLES; i++) {
        cfp_sample s;
        /* jitter up to +-50 % of the nominal dt in update_dt mode (a pattern from the byte) */
        float dt = z->dt_nom;
        if (z->p[0].use_dt && jit) {
            dt *= 1.0f + 0.5f * (float)(((long)jit * (i + 1)) % 201 - 100) / 100.0f;
        }
        realistic(z, &s, dt);
        step(z, &s, 0, dt);
        advance(z, dt);
    }
}

static void one_sample(fz *z, reader *r)
{
    cfp_sample s;
    realistic(z, &s, z->dt_nom);
    int g = garble(r, &s.gyro);
    g |= garble(r, &s.accel);
    g |= garble(r, &s.mag);
    uint8_t c = rd8(r);
    if (z->p[0].use_dt && (c & 1u)) {
        s.dt = special(r);
        g = 1;
    }
    step(z, &s, g, z->dt_nom);
    advance(z, z->dt_nom);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader r = {data, size, 0};
    static fz z; /* large: keep it off the stack */
    qimu_cf_config_f32 cq;
    qimu_cf_config_q30 c30;
    memset(&z, 0, sizeof z);
    uint8_t mode = rd8(&r);
    /* QIMU_FUZZ_CF_ONLY=f32 or q30 runs one filter alone (a hang in the other would stop the
     * whole input; make fuzz-long runs each alone as well as both) */
    const char *only = getenv("QIMU_FUZZ_CF_ONLY");
    draw_config(&r, (mode & 2u) != 0, &z.cfg, &cq);
    z.q30_same = memcmp(&z.cfg, &cq, sizeof cq) == 0;
    if (qimu_cf_config_to_q30(&cq, &c30) != QIMU_CF_OK) {
        fprintf(stderr, "fuzz_cf: harness: the common config is rejected\n");
        abort(); /* cq is accepted by construction */
    }
    for (int d = 0; d < 2; d++) {
        z.p[d].nine_d = d;
        z.p[d].use_dt = mode & 1u;
        if (qimu_cf_init_f32(&z.p[d].f, &z.cfg) != QIMU_CF_OK) {
            fprintf(stderr, "fuzz_cf: harness: the drawn float config is rejected\n");
            abort();
        }
        if (qimu_cf_init_q30(&z.p[d].q, &c30) != QIMU_CF_OK) {
            fprintf(stderr, "fuzz_cf: FAIL qimu_cf_init_q30 rejects what qimu_cf_config_to_q30 "
                            "accepted\n");
            abort();
        }
        double taus = d ? fmax(z.cfg.tau_accel_s, z.cfg.tau_mag_s) : z.cfg.tau_accel_s;
        z.settle_s[d] = (double)z.cfg.startup_s + z.cfg.accel_recovery_s + CF_SETTLE_TAUS * taus +
                        (d ? (double)z.cfg.mag_reject_max_s : 0.0);
    }
    for (int d = 0; d < 2 && only; d++) {
        z.retired[d][0] = strcmp(only, "q30") == 0;
        z.retired[d][1] = strcmp(only, "f32") == 0;
    }
    z.dt_nom = 1.0f / z.cfg.sample_rate_hz;
    z.clean[0] = z.clean[1] = 1;
    /* the start pose (yaw, pitch, roll), then the gyro's constant bias (up to 1.15 deg/s per
     * axis: with it the corrections work all the time, so a gain that differs between the two
     * filters shows; noise-free readings of a known motion alone leave them nothing to do) */
    double pose[3];
    for (int k = 0; k < 3; k++) {
        pose[k] = ((int)rd8(&r) - 128) / 128.0 * M_PI;
    }
    z.t = cft_at(0.3 * pose[0], 0.45 * pose[1], pose[2]);
    for (int k = 0; k < 3; k++) {
        z.gyro_bias[k] = 0.02f * (float)((int)rd8(&r) - 128) / 128.0f;
    }
    while (r.i < r.n && z.samples < CF_MAX_SAMPLES) {
        uint8_t op = rd8(&r);
        switch (op % 8u) {
        case 0:
        case 1:
        case 2:
            good_run(&z, &r);
            break;
        case 7:
            for (int d = 0; d < 2; d++) {
                qimu_cf_reset_f32(&z.p[d].f);
                qimu_cf_reset_q30(&z.p[d].q);
            }
            break;
        default:
            one_sample(&z, &r);
            break;
        }
    }
    if (z.failed) {
        abort();
    }
    return 0;
}
