/* SPDX-License-Identifier: MIT */
/*
 * Seeded random mix over the complementary filters (make test-cf-mix, make fuzz-long):
 * episodes of good motion, then a burst of garbage samples, then good motion again, replayed
 * the same for cf_f32 and cf_q30, 6D and 9D, each in a child process with a time limit.
 *
 *   usage: mix EPISODES [FIRST_SEED]    run episodes FIRST_SEED .. FIRST_SEED + EPISODES - 1
 *          mix --show SEED              print that episode's setup and garbage samples
 *
 * An episode (seed s, everything drawn from s, the same for every filter):
 *   - fixed-rate update or update_dt (dt jittered +-20 %), default config at 100 Hz;
 *   - a known motion (cf_truth_f64.h readings): segments of rest and of constant rotation
 *     (20 to 115 deg/s per axis), small white noise and a small constant gyro bias;
 *   - phase A, 15 s of good data (skipped in a quarter of the episodes, so the garbage can be
 *     the very first sample), phase B, a burst of 1 to 300 garbage samples (each field is,
 *     at random, realistic, an extreme finite value, a denormal, -0, NaN or Inf; dt 1.4e-45,
 *     0, negative, NaN, a gap or huge), phase C, 30 s of good data.
 * Counted per filter: updates; hangs (the episode's child did not finish within
 * MIX_LIMIT_S: killed by alarm()); crashes (any other signal); non-finite (an episode in which
 * some update broke a cf_pair.h invariant: a float output not finite, | |q| - 1 | > 1e-5, or
 * the fixed-point norm outside its band); not recovered (the tilt error against the truth
 * above MIX_RECOVER_DEG at some sample 25 to 30 s after good data resumed, or not finite).
 * The exit status is 1 if any episode failed in any way.
 */
#include <errno.h>
#include <float.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cf_pair.h"
#include "cf_truth_f64.h"

#define MIX_LIMIT_S     2u   /* per episode and filter; an episode takes milliseconds */
#define MIX_RECOVER_DEG 3.0  /* tilt error bound 25 to 30 s after good data resumed */
#define MIX_GOOD_A_S    15.0 /* phase A */
#define MIX_GOOD_C_S    30.0 /* phase C */
#define MIX_WINDOW_S    25.0 /* start of the recovery window in phase C */
#define MIX_MAX_BURST   300
#define MIX_SHOW_MAX    12 /* garbage samples shown per episode by --show */

enum { V_F32_6D, V_F32_9D, V_Q30_6D, V_Q30_9D, V_N };
static const char *const vname[V_N] = {"cf_f32 6D", "cf_f32 9D", "cf_q30 6D", "cf_q30 9D"};

typedef struct {
    long updates;
    long bad_at;       /* first update that broke an invariant, -1 if none */
    unsigned bad_what; /* CFP_* bits of it */
    double bad_q[4];   /* the state q_es after it (fixed point: divided by 2^30) */
    double window_max; /* largest tilt error in the recovery window [deg] (NaN: not finite) */
    int recovered;
} result;

static const float specials[] = {1e18f,    -1e18f,    1e6f,     -1e6f,   3e38f,   -3e38f, FLT_MAX,
                                 1e10f,    1e15f,     1.4e-45f, -1e-40f, -0.0f,   0.0f,   NAN,
                                 INFINITY, -INFINITY, 1e-20f,   64.0f,   -300.0f, 5000.0f};
#define NSPECIAL (sizeof specials / sizeof specials[0])
static const float bad_dts[] = {1.4e-45f, 0.0f, -0.01f, NAN, 0.7f, 1e30f, INFINITY, 1e-9f, 3e38f};
#define NBADDT (sizeof bad_dts / sizeof bad_dts[0])

typedef struct {
    qref_rng rng;
    cft_truth t;
    int use_dt;
    double seg_left; /* s left in the current motion segment */
    qref_vec bias;   /* gyro bias of the simulated sensor [rad/s] */
} episode;

static double gauss(qref_rng *r)
{
    /* sum of four uniforms, scaled to unit variance: enough for test noise */
    double s = 0.0;
    for (int i = 0; i < 4; i++) {
        s += qref_uniform(r, -1.0, 1.0);
    }
    return s * sqrt(3.0 / 4.0);
}

static void next_segment(episode *e)
{
    e->seg_left = qref_uniform(&e->rng, 1.0, 4.0);
    if (qref_uniform(&e->rng, 0.0, 1.0) < 0.35) {
        e->t.w.x = e->t.w.y = e->t.w.z = 0.0;
        return;
    }
    double *w[3] = {&e->t.w.x, &e->t.w.y, &e->t.w.z};
    for (int i = 0; i < 3; i++) {
        double m = qref_uniform(&e->rng, 0.35, 2.0);
        *w[i] = qref_uniform(&e->rng, 0.0, 1.0) < 0.5 ? -m : m;
    }
}

/* One good sample of the motion (with noise) and its dt; the motion then advances by dt. */
static void good_sample(episode *e, cfp_sample *s, double *dt)
{
    *dt = CFT_DT * (e->use_dt ? qref_uniform(&e->rng, 0.8, 1.2) : 1.0);
    cft_sense(&e->t, &s->gyro, &s->accel, &s->mag);
    s->gyro.x += (float)(e->bias.x + 0.005 * gauss(&e->rng));
    s->gyro.y += (float)(e->bias.y + 0.005 * gauss(&e->rng));
    s->gyro.z += (float)(e->bias.z + 0.005 * gauss(&e->rng));
    s->accel.x += (float)(0.03 * gauss(&e->rng));
    s->accel.y += (float)(0.03 * gauss(&e->rng));
    s->accel.z += (float)(0.03 * gauss(&e->rng));
    s->mag.x += (float)(0.3 * gauss(&e->rng));
    s->mag.y += (float)(0.3 * gauss(&e->rng));
    s->mag.z += (float)(0.3 * gauss(&e->rng));
    s->dt = (float)*dt;
}

static void advance(episode *e, double dt)
{
    qref_vec r = {e->t.w.x * dt, e->t.w.y * dt, e->t.w.z * dt};
    e->t.q = qref_normalize(qref_mul(e->t.q, qref_exp(r)));
    e->seg_left -= dt;
    if (e->seg_left <= 0.0) {
        next_segment(e);
    }
}

static float pick_special(episode *e)
{
    return specials[qref_next(&e->rng) % NSPECIAL];
}

/* Garble a good sample: each field realistic (half the time), or one axis / all axes extreme. */
static void garble_vec(episode *e, qimu_vec3_f32 *v)
{
    uint64_t c = qref_next(&e->rng) % 4u;
    float *a[3] = {&v->x, &v->y, &v->z};
    if (c == 1u) {
        *a[qref_next(&e->rng) % 3u] = pick_special(e);
    } else if (c == 2u) {
        for (int i = 0; i < 3; i++) {
            *a[i] = pick_special(e);
        }
    }
}

static void garbage_sample(episode *e, cfp_sample *s, double *dt)
{
    good_sample(e, s, dt);
    garble_vec(e, &s->gyro);
    garble_vec(e, &s->accel);
    garble_vec(e, &s->mag);
    if (e->use_dt && qref_next(&e->rng) % 3u == 0u) {
        s->dt = bad_dts[qref_next(&e->rng) % NBADDT];
    }
}

static double tilt_err_deg(const cfp_pair *p, int q30, qref_quat truth)
{
    qref_vec u = qref_rotate(qref_conj(truth), (qref_vec){0.0, 0.0, 1.0});
    if (q30) {
        qimu_vec3_i32 g = qimu_cf_gravity_q30(&p->q);
        return cfp_angle_deg(g.x, g.y, g.z, u.x, u.y, u.z);
    }
    qimu_vec3_f32 g = qimu_cf_gravity_f32(&p->f);
    return cfp_angle_deg(g.x, g.y, g.z, u.x, u.y, u.z);
}

static void fmt_vec(char *buf, size_t n, qimu_vec3_f32 v)
{
    snprintf(buf, n, "(%.9g, %.9g, %.9g)", v.x, v.y, v.z);
}

/* Run episode seed for variant v (v < 0: print the setup and garbage instead). */
static result run_episode(uint64_t seed, int v)
{
    episode e;
    cfp_pair p;
    qimu_cf_config_f32 cfg;
    qimu_cf_config_q30 c30;
    result r = {0, -1, 0, {0.0, 0.0, 0.0, 0.0}, 0.0, 1};
    int q30 = v == V_Q30_6D || v == V_Q30_9D;
    memset(&e, 0, sizeof e);
    memset(&p, 0, sizeof p);
    e.rng.s = seed * 0x2545F4914F6CDD1Dull + 1u;
    e.use_dt = qref_uniform(&e.rng, 0.0, 1.0) < 0.5;
    e.t = cft_at(qref_uniform(&e.rng, -M_PI, M_PI), qref_uniform(&e.rng, -1.0, 1.0),
                 qref_uniform(&e.rng, -M_PI, M_PI));
    e.bias.x = qref_uniform(&e.rng, -0.005, 0.005);
    e.bias.y = qref_uniform(&e.rng, -0.005, 0.005);
    e.bias.z = qref_uniform(&e.rng, -0.005, 0.005);
    next_segment(&e);
    int skip_a = qref_uniform(&e.rng, 0.0, 1.0) < 0.25;
    int burst = 1 + (int)(qref_next(&e.rng) % MIX_MAX_BURST);
    if (qref_next(&e.rng) % 2u) {
        burst = 1 + burst % 10; /* half the bursts are short */
    }
    qimu_cf_config_default_f32(&cfg);
    p.nine_d = v == V_F32_9D || v == V_Q30_9D;
    p.use_dt = e.use_dt;
    if (qimu_cf_init_f32(&p.f, &cfg) != QIMU_CF_OK || qimu_cf_config_to_q30(&cfg, &c30) != 0 ||
        qimu_cf_init_q30(&p.q, &c30) != QIMU_CF_OK) {
        fprintf(stderr, "mix: the default config is rejected\n");
        exit(2);
    }
    if (v < 0) {
        printf("episode %llu: %s, phase A %s, burst of %d garbage samples\n",
               (unsigned long long)seed, e.use_dt ? "update_dt" : "update",
               skip_a ? "skipped" : "15 s", burst);
    }
    long n_a = skip_a ? 0 : (long)(MIX_GOOD_A_S * CFT_RATE_HZ);
    long n_c = (long)(MIX_GOOD_C_S * CFT_RATE_HZ);
    double t_c = 0.0;
    for (long i = 0; i < n_a + burst + n_c; i++) {
        cfp_sample s;
        double dt;
        int garbage = i >= n_a && i < n_a + burst;
        if (garbage) {
            garbage_sample(&e, &s, &dt);
        } else {
            good_sample(&e, &s, &dt);
        }
        if (v < 0) {
            if (garbage && i - n_a < MIX_SHOW_MAX) {
                char g[96], a[96], m[96];
                fmt_vec(g, sizeof g, s.gyro);
                fmt_vec(a, sizeof a, s.accel);
                fmt_vec(m, sizeof m, s.mag);
                printf("  sample %ld: gyro %s accel %s mag %s dt %.9g\n", i, g, a, m, s.dt);
            }
            advance(&e, dt);
            continue;
        }
        if (q30) {
            cfp_update_q30(&p, &s);
        } else {
            cfp_update_f32(&p, &s);
        }
        r.updates++;
        unsigned bad = q30 ? cfp_check_q30(&p.q) : cfp_check_f32(&p.f);
        if (bad && r.bad_at < 0) {
            r.bad_at = i;
            r.bad_what = bad;
            r.bad_q[0] = q30 ? p.q.q.w / 1073741824.0 : p.f.q.w;
            r.bad_q[1] = q30 ? p.q.q.x / 1073741824.0 : p.f.q.x;
            r.bad_q[2] = q30 ? p.q.q.y / 1073741824.0 : p.f.q.y;
            r.bad_q[3] = q30 ? p.q.q.z / 1073741824.0 : p.f.q.z;
        }
        advance(&e, dt);
        if (i >= n_a + burst) {
            t_c += dt;
#ifdef MIX_TRACE
            /* -DMIX_TRACE: the recovery of each filter, once a second */
            if ((i - n_a - burst) % 100 == 0) {
                qimu_vec3_f32 b = qimu_cf_bias_f32(&p.f);
                qimu_vec3_i32 bq = qimu_cf_bias_q30(&p.q);
                if (q30) {
                    b = qimu_vec3_i32_to_f32(bq, QIMU_RATE_FRAC);
                }
                fprintf(stderr, "%s t %.2f tilt error %.3f deg bias %.4f %.4f %.4f flags %#x\n",
                        vname[v], t_c, tilt_err_deg(&p, q30, e.t.q), b.x, b.y, b.z,
                        q30 ? qimu_cf_flags_q30(&p.q) : qimu_cf_flags_f32(&p.f));
            }
#endif
            if (t_c >= MIX_WINDOW_S) {
                double err = tilt_err_deg(&p, q30, e.t.q);
                if (!(err <= MIX_RECOVER_DEG)) {
                    r.recovered = 0;
                }
                if (!(err <= r.window_max)) {
                    r.window_max = err; /* NaN sticks */
                }
            }
        }
    }
    return r;
}

typedef struct {
    long episodes, updates, hangs, crashes, nonfinite, not_recovered;
    double worst_window; /* largest tilt error in a recovery window of an episode that
                          * recovered [deg] */
} tally;

/* Run one episode for one filter in a child with a time limit. Returns 0 ok, 1 hang,
 * 2 crash; *r is the child's result when it finished. */
static int run_child(uint64_t seed, int v, result *r)
{
    int fd[2];
    if (pipe(fd) != 0) {
        perror("mix: pipe");
        exit(2);
    }
    pid_t pid = fork();
    if (pid < 0) {
        perror("mix: fork");
        exit(2);
    }
    if (pid == 0) {
        close(fd[0]);
        alarm(MIX_LIMIT_S);
        result res = run_episode(seed, v);
        ssize_t w = write(fd[1], &res, sizeof res);
        _exit(w == (ssize_t)sizeof res ? 0 : 3);
    }
    close(fd[1]);
    ssize_t got = 0, k;
    while (got < (ssize_t)sizeof *r &&
           ((k = read(fd[0], (char *)r + got, sizeof *r - (size_t)got)) > 0 ||
            (k < 0 && errno == EINTR))) {
        got += k > 0 ? k : 0;
    }
    close(fd[0]);
    int st;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    if (WIFSIGNALED(st)) {
        return WTERMSIG(st) == SIGALRM ? 1 : 2;
    }
    return (WIFEXITED(st) && WEXITSTATUS(st) == 0 && got == (ssize_t)sizeof *r) ? 0 : 2;
}

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--show") == 0) {
        (void)run_episode(strtoull(argv[2], NULL, 10), -1);
        return 0;
    }
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: mix EPISODES [FIRST_SEED] | mix --show SEED\n");
        return 2;
    }
    setvbuf(stdout, NULL, _IOLBF, 0); /* the failure lines as they come */
    long n = strtol(argv[1], NULL, 10);
    uint64_t first = argc == 3 ? strtoull(argv[2], NULL, 10) : 1u;
    tally t[V_N];
    memset(t, 0, sizeof t);
    int shown[V_N][4] = {{0}};
    for (long k = 0; k < n; k++) {
        uint64_t seed = first + (uint64_t)k;
        for (int v = 0; v < V_N; v++) {
            result r;
            memset(&r, 0, sizeof r);
            int rc = run_child(seed, v, &r);
            t[v].episodes++;
            const char *what = NULL;
            int kind = -1;
            if (rc == 1) {
                t[v].hangs++;
                kind = 0;
                what = "hang";
            } else if (rc == 2) {
                t[v].crashes++;
                kind = 1;
                what = "crash";
            } else {
                t[v].updates += r.updates;
                if (r.bad_at >= 0) {
                    t[v].nonfinite++;
                    kind = 2;
                    what = (r.bad_what & CFP_NONFINITE) ? "non-finite" : "norm";
                }
                if (!r.recovered) {
                    t[v].not_recovered++;
                    if (kind < 0) {
                        kind = 3;
                        what = "not recovered";
                    }
                } else if (r.window_max > t[v].worst_window) {
                    t[v].worst_window = r.window_max;
                }
            }
            if (kind >= 0 && shown[v][kind]++ < 3) {
                printf("mix: %s episode %llu: %s", vname[v], (unsigned long long)seed, what);
                if (rc == 0 && r.bad_at >= 0) {
                    printf(" at sample %ld (state q %.9g %.9g %.9g %.9g)", r.bad_at, r.bad_q[0],
                           r.bad_q[1], r.bad_q[2], r.bad_q[3]);
                }
                if (rc == 0) {
                    printf(", tilt error 25-30 s after the garbage up to %.3g deg", r.window_max);
                }
                printf(" (mix --show %llu)\n", (unsigned long long)seed);
            }
        }
    }
    int bad = 0;
    printf("mix: %ld episodes from seed %llu (good %.0f s, garbage burst, good %.0f s; recovered: "
           "tilt error <= %.1f deg %.0f-%.0f s after)\n",
           n, (unsigned long long)first, MIX_GOOD_A_S, MIX_GOOD_C_S, MIX_RECOVER_DEG, MIX_WINDOW_S,
           MIX_GOOD_C_S);
    printf("mix: %-10s %10s %6s %8s %11s %14s %12s\n", "filter", "updates", "hangs", "crashes",
           "non-finite", "not recovered", "worst [deg]");
    for (int v = 0; v < V_N; v++) {
        printf("mix: %-10s %10ld %6ld %8ld %11ld %14ld %12.3f\n", vname[v], t[v].updates,
               t[v].hangs, t[v].crashes, t[v].nonfinite, t[v].not_recovered, t[v].worst_window);
        bad |= t[v].hangs || t[v].crashes || t[v].nonfinite || t[v].not_recovered;
    }
    return bad ? 1 : 0;
}
