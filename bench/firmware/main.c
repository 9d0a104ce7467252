/* SPDX-License-Identifier: MIT */
/*
 * Bench firmware (Cortex-M4F on mps2-an386, Cortex-M0+ code on microbit). Prints, over
 * semihosting, one line per measured region in the order the regions run, so the driver can pair
 * them with the counting plugin's "region <index> <count>" lines:
 *   calib <region> <expected extra instructions>     the plugin's exactness check
 *   null <region> <n>                                the loop overhead every case pays
 *   case <region> <impl> <mode> <numeric> <state bytes> <n> <update function address>
 *   stack <impl> <mode> <bytes>                      measured stack depth (painted stack)
 *   quat <impl> <mode> <step> <w> <x> <y> <z>        replay output (hex words)
 */
#include <stdint.h>

#include "runner.h"
#include "semihost.h"
#include "stack_paint.h"

#ifndef BENCH_TARGET
#define BENCH_TARGET "unknown"
#endif

void bench_calibrate_empty(void);
void bench_calibrate_100(void);

void bench_out(const char *s)
{
    semihost_puts(s);
}

static uint32_t region;

static void report_case(const char *tag, const bench_case *c)
{
    bench_out(tag);
    bench_out(" ");
    bench_out_u32(region++);
    bench_out(" ");
    bench_out(c->impl);
    bench_out(" ");
    bench_out(c->mode);
    bench_out(" ");
    bench_out(c->numeric);
    bench_out(" ");
    bench_out_u32(c->state_bytes);
    bench_out(" ");
    bench_out_u32(BENCH_MEASURED);
    bench_out(" ");
    bench_out_hex32((uint32_t)(uintptr_t)c->update);
    bench_out("\n");
}

/* Stack depth of the replay of @p c, measured from this function's stack pointer. */
static uint32_t measure_stack(const bench_case *c)
{
    uint32_t *top = stack_pointer();
    stack_paint(top);
    bench_prepare(c);
    bench_run(c, BENCH_MEASURED, 0);
    return stack_used(top);
}

static void run_case(const bench_case *c)
{
    if (!bench_case_fits(c)) {
        bench_out("skip ");
        bench_out(c->impl);
        bench_out(" ");
        bench_out(c->mode);
        bench_out(" state does not fit BENCH_STATE_MAX\n");
        return;
    }
    bench_prepare(c);
    report_case("case", c);
    bench_run(c, BENCH_MEASURED, 1);
    bench_out("stack ");
    bench_out(c->impl);
    bench_out(" ");
    bench_out(c->mode);
    bench_out(" ");
    bench_out_u32(measure_stack(c));
    bench_out("\n");
    bench_replay(c);
}

int main(void)
{
    bench_out("qimu-bench target " BENCH_TARGET "\n");
    bench_out("calib ");
    bench_out_u32(region++);
    bench_out(" 0\n");
    bench_calibrate_empty();
    bench_out("calib ");
    bench_out_u32(region++);
    bench_out(" 100\n");
    bench_calibrate_100();

    bench_prepare(&bench_null_case);
    report_case("null", &bench_null_case);
    bench_run(&bench_null_case, BENCH_MEASURED, 1);
    bench_out("stack harness-null none ");
    bench_out_u32(measure_stack(&bench_null_case));
    bench_out("\n");

    for (const bench_case *const *list = bench_cases; *list != NULL; list++) {
        for (const bench_case *c = *list; c->impl != NULL; c++) {
            run_case(c);
        }
    }
    bench_out("end\n");
    return 0;
}
