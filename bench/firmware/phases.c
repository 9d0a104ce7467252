/* SPDX-License-Identifier: MIT */
/*
 * Phase firmware: every 6D / 9D filter case through the phase sequences of bench_sequences
 * (bench/gen_inputs.py --phases), each update between the markers on its own, so that the
 * counting plugin writes one region per update: the first update after init, the transitions
 * and every phase are there, and the driver (bench/phases.py) takes the maximum, the 99th
 * percentile and the median per phase. Printed over semihosting, in the order the regions run:
 *   null <first region> <n>                          the per-update harness overhead
 *   seq <first region> <impl> <mode> <sequence> <n>  n regions, one per update
 *   stack <impl> <mode> <sequence> <bytes>           painted-stack depth over the sequence
 * A sample is expanded from counts (bench_raw_sample) into a bench_sample before its update's
 * region opens, as a driver would hand it over; the expansion is not counted.
 */
#include <stdint.h>
#include <string.h>

#include "runner.h"
#include "semihost.h"
#include "stack_paint.h"

#ifndef BENCH_TARGET
#define BENCH_TARGET "unknown"
#endif

void bench_out(const char *s)
{
    semihost_puts(s);
}

static uint32_t region;
static bench_sample sample;

/* Counts to every unit a case takes (bench.h). The float values are the counts times the
 * scale (as a driver computes them); the Q formats are exact integer products. */
static void expand(const bench_raw_sample *r, uint32_t mag_new, bench_sample *s)
{
    static const float gyro_lsb = (float)BENCH_GYRO_LSB_Q25 / 33554432.0f;
    static const float accel_lsb = (float)BENCH_ACCEL_LSB_Q16 / 65536.0f;
    static const float mag_lsb = (float)BENCH_MAG_LSB_Q16 / 65536.0f;
    for (int k = 0; k < 3; k++) {
        s->gyro_q25[k] = (int32_t)r->gyro[k] * BENCH_GYRO_LSB_Q25;
        s->accel_q16[k] = (int32_t)r->accel[k] * BENCH_ACCEL_LSB_Q16;
        s->mag_q16[k] = (int32_t)r->mag[k] * BENCH_MAG_LSB_Q16;
        s->gyro_rad_s[k] = (float)r->gyro[k] * gyro_lsb;
        s->accel_m_s2[k] = (float)r->accel[k] * accel_lsb;
        s->mag_ut[k] = (float)r->mag[k] * mag_lsb;
        s->gyro_dps[k] = s->gyro_rad_s[k] * 57.29578f;
        s->accel_g[k] = s->accel_m_s2[k] * (1.0f / 9.80665f);
        s->quat_q30[k] = 0;
    }
    s->quat_q30[3] = 0;
    s->mag_new = mag_new;
}

/* " IMPL MODE SEQUENCE": the words that name a case on a sequence. */
static void case_words(const bench_case *c, const bench_sequence *q)
{
    bench_out(" ");
    bench_out(c->impl);
    bench_out(" ");
    bench_out(c->mode);
    bench_out(" ");
    bench_out(q->name);
}

static void header(const char *tag, const bench_case *c, const bench_sequence *q)
{
    bench_out(tag);
    bench_out(" ");
    bench_out_u32(region);
    if (c != NULL) {
        case_words(c, q);
    }
    bench_out(" ");
    bench_out_u32(q->n);
    bench_out("\n");
}

/* init, then every sample of q, one region per update; the painted stack depth below this
 * function's frame over the sequence's updates (init not included). */
static uint32_t run_sequence(const bench_case *c, const bench_sequence *q)
{
    void *st = bench_state();
    uint32_t *top;
    c->init(st);
    top = stack_pointer();
    stack_paint(top);
    for (uint32_t i = 0; i < q->n; i++) {
        expand(&bench_phase_samples[q->first + i], i % q->mag_every == 0u, &sample);
        bench_start();
        c->update(st, &sample);
        bench_stop();
    }
    region += q->n;
    return stack_used(top);
}

/* The filters' own updates: the 6D and 9D modes (the wire encoder, the core workloads and the
 * synthetic rest cases have their own figures in the main bench). */
static int is_filter(const bench_case *c)
{
    return (strcmp(c->mode, "6d") == 0 || strcmp(c->mode, "9d") == 0) &&
           strcmp(c->numeric, "u32") != 0;
}

int main(void)
{
    bench_out("qimu-bench phases " BENCH_TARGET "\n");
    header("null", NULL, &bench_sequences[0]);
    (void)run_sequence(&bench_null_case, &bench_sequences[0]);
    for (const bench_sequence *q = bench_sequences; q->name != NULL; q++) {
        for (const bench_case *const *list = bench_cases; *list != NULL; list++) {
            for (const bench_case *c = *list; c->impl != NULL; c++) {
                if (!is_filter(c) || !bench_case_fits(c)) {
                    continue;
                }
                header("seq", c, q);
                uint32_t used = run_sequence(c, q);
                bench_out("stack");
                case_words(c, q);
                bench_out(" ");
                bench_out_u32(used);
                bench_out("\n");
            }
        }
    }
    bench_out("end\n");
    return 0;
}
