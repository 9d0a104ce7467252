/* SPDX-License-Identifier: MIT */
/* The case lists the bench runs. Peers are compiled in only when their sources were fetched
 * (the Makefile defines BENCH_HAVE_<PEER>); our own lists are always there (cases/qimu.c). */
#include "bench.h"

extern const bench_case bench_cases_qimu_f32[];
extern const bench_case bench_cases_qimu_q30[];
extern const bench_case bench_cases_qimu_cf_q30[];
extern const bench_case bench_cases_qimu_wire[];
extern const bench_case bench_cases_qimu_magcal[];
extern const bench_case bench_cases_madgwick[];
extern const bench_case bench_cases_mahony[];
#ifdef BENCH_HAVE_FUSION
extern const bench_case bench_cases_fusion[];
#endif
#ifdef BENCH_HAVE_VQF
extern const bench_case bench_cases_vqf[];
extern const bench_case bench_cases_basicvqf[];
#endif

const bench_case *const bench_cases[] = {
    bench_cases_qimu_f32,
    bench_cases_qimu_q30,
    bench_cases_qimu_cf_q30,
    bench_cases_qimu_wire,
    bench_cases_qimu_magcal,
    bench_cases_madgwick,
    bench_cases_mahony,
#ifdef BENCH_HAVE_FUSION
    bench_cases_fusion,
#endif
#ifdef BENCH_HAVE_VQF
    bench_cases_vqf,
    bench_cases_basicvqf,
#endif
    NULL,
};

static void null_init(void *state)
{
    (void)state;
}

/* Not static and not inlinable across the function pointer: it costs the call and return
 * the loop makes for every case, which is what the measurement removes. */
void bench_null_update(void *state, const bench_sample *s);
void bench_null_update(void *state, const bench_sample *s)
{
    (void)state;
    (void)s;
}

static void null_quat(const void *state, uint32_t out[4])
{
    (void)state;
    out[0] = out[1] = out[2] = out[3] = 0u;
}

const bench_case bench_null_case = {"harness-null", "none", "f32", 0u,
                                    null_init,      bench_null_update, null_quat};
