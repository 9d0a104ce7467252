/* SPDX-License-Identifier: MIT */
/* ports/host/numfmt.c against the C library it stands in for: every text byte for byte equal
 * to snprintf's, every parsed value bit for bit equal to strtod's, over random values of every
 * kind the traces hold and the cases where a fast path must give way (exact ties, carries,
 * negatives that round to zero, huge, tiny, NaN, Inf). */
#include <criterion/criterion.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "numfmt.h"

#define NUMFMT_RANDOM_VALUES 200000

static uint64_t nf_state = 0x9E3779B97F4A7C15u;

/* splitmix64 (Steele, Lea, Flood, OOPSLA 2014) */
static uint64_t nf_rand(void)
{
    uint64_t z = (nf_state += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

/* A value of one of the kinds: a float (as the filter's outputs), a double of trace-like
 * magnitude, a double anywhere, a number with few binary digits (exact ties), or a bit pattern. */
static double nf_value(unsigned kind)
{
    double u = (double)(nf_rand() >> 11) * 0x1p-53;
    double sign = (nf_rand() & 1u) ? -1.0 : 1.0;
    switch (kind % 5u) {
    case 0:
        return (double)(float)(sign * u * 2.0);
    case 1:
        return sign * u * pow(10.0, (double)(int)(nf_rand() % 12u) - 6.0);
    case 2:
        return sign * u * pow(10.0, (double)(int)(nf_rand() % 40u) - 20.0);
    case 3:
        return sign * (double)(nf_rand() % 4096u) / (double)(1u << (nf_rand() % 12u));
    default: {
        uint64_t bits = nf_rand();
        double v;
        memcpy(&v, &bits, sizeof v);
        return v;
    }
    }
}

/* qimu_fmt_fixed (conv 'f') or qimu_fmt_g (conv 'g') against snprintf "%.*f" / "%.*g". */
static void nf_check(char conv, double v, int prec)
{
    char got[QIMU_NUMFMT_MAX + 1], want[QIMU_NUMFMT_MAX + 1];
    size_t n = conv == 'f' ? qimu_fmt_fixed(got, v, prec) : qimu_fmt_g(got, v, prec);
    snprintf(want, sizeof want, conv == 'f' ? "%.*f" : "%.*g", prec, v);
    cr_assert_str_eq(got, want, "%%.%d%c of %a", prec, conv, v);
    cr_assert_eq(n, strlen(want));
}

static void nf_check_parse(const char *s)
{
    double got = 0.0, want = strtod(s, NULL);
    cr_assert_eq(qimu_parse_decimal(s, &got), 1, "'%s' not read as a number", s);
    cr_assert_eq(memcmp(&got, &want, sizeof got), 0, "'%s': %a, strtod %a", s, got, want);
}

Test(numfmt, fixed_equals_printf)
{
    for (int i = 0; i < NUMFMT_RANDOM_VALUES; i++) {
        double v = nf_value((unsigned)i);
        if (fabs(v) < 1e30 || isnan(v)) {
            nf_check('f', v, 6 + i % 4);
            nf_check('f', v, i % 10);
        }
    }
}

Test(numfmt, g_equals_printf)
{
    for (int i = 0; i < NUMFMT_RANDOM_VALUES; i++) {
        double v = nf_value((unsigned)i);
        nf_check('g', v, 7);
        nf_check('g', v, 9);
        nf_check('g', v, 1 + i % 15);
    }
}

Test(numfmt, edge_cases_equal_printf)
{
    static const double v[] = {
        0.0,       -0.0,       0.5,          1.5,           2.5,    0.125,  -0.125,  0.375,
        9.9999999, 99999995.0, 9999999.5,    -5e-8,         -4e-8,  1e-5,   1.25e-5, 0.0001,
        1e15,      -1e15,      1e16,         123456789,     1e-300, 5e-324, 1e300,   INFINITY,
        -INFINITY, NAN,        0.9999999999, 0.00012345675, 1e22,   1e-22};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        for (int d = 0; d <= 9; d++) {
            nf_check('f', v[i], d);
        }
        for (int p = 1; p <= 15; p++) {
            nf_check('g', v[i], p);
        }
    }
}

Test(numfmt, unsigned_equals_printf)
{
    static const unsigned long v[] = {0ul, 1ul, 9ul, 10ul, 65535ul, 4294967295ul, ULONG_MAX};
    char got[32], want[32];
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        size_t n = qimu_fmt_unsigned(got, v[i]);
        snprintf(want, sizeof want, "%lu", v[i]);
        cr_assert_str_eq(got, want);
        cr_assert_eq(n, strlen(want));
    }
}

Test(numfmt, parse_equals_strtod)
{
    static const char *const fixed[] = {"0",
                                        "-0",
                                        "0.0",
                                        ".5",
                                        "5.",
                                        "00012.3400",
                                        "1e-05",
                                        "1E+05",
                                        "-1e5",
                                        "1e22",
                                        "1e23",
                                        "1e-22",
                                        "1e-23",
                                        "123456789012345",
                                        "1234567890123456",
                                        "0.000000000000000000000001",
                                        "9007199254740993",
                                        "4.9e-324",
                                        "1.7976931348623157e308",
                                        "-0.01234567",
                                        "3.14159265358979"};
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        nf_check_parse(fixed[i]);
    }
    static const char *const not_numbers[] = {"",    "-",   ".",     "-.",  "+1",    "1e",
                                              "1e+", "e5",  "1.2.3", "1 ",  " 1",    "0x10",
                                              "nan", "inf", "1,5",   "--1", "1e5.0", "1d5"};
    for (size_t i = 0; i < sizeof not_numbers / sizeof not_numbers[0]; i++) {
        double v = 42.0;
        cr_assert_eq(qimu_parse_decimal(not_numbers[i], &v), 0, "'%s' read", not_numbers[i]);
        cr_assert_eq(v, 42.0);
    }
    char s[64];
    for (int i = 0; i < NUMFMT_RANDOM_VALUES; i++) {
        double v = nf_value((unsigned)i);
        if (!isfinite(v)) {
            continue;
        }
        snprintf(s, sizeof s, "%.*g", 1 + i % 17, v);
        nf_check_parse(s);
        if (fabs(v) < 1e9) {
            snprintf(s, sizeof s, "%.*f", i % 10, v);
            nf_check_parse(s);
        }
    }
}
