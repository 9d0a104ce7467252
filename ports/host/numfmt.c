/* SPDX-License-Identifier: MIT */
#include "numfmt.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* 10^0 .. 10^22: every one exactly a double (5^22 < 2^53). */
static const double P10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                               1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                               1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* The fast paths need each double operation rounded once, to double (not x87's extended). */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0
#define NUMFMT_FAST 1
#else
#define NUMFMT_FAST 0
#endif

/* Scaled values stay below 2^52, where every half-integer is a double. */
#define SCALED_LIMIT 4503599627370496.0

/* The integer nearest to the exact a * 10^k (a >= 0, |k| <= 22), ties to even as printf rounds
 * the exact decimal value. s, the product (or quotient) rounded once, is on the same side of
 * every half-integer as the exact value, unless it is a half-integer itself: then the sign of
 * the rounding error, exact through fma(), decides. 0 when the result would not be below
 * SCALED_LIMIT. */
static int scaled_round(double a, int k, double *r)
{
    double p = P10[k < 0 ? -k : k];
    double s = k >= 0 ? a * p : a / p;
    if (!(s < SCALED_LIMIT)) {
        return 0;
    }
    double fl = floor(s);
    double frac = s - fl; /* exact: fl and s are within a factor of two, or fl is 0 */
    if (frac > 0.5) {
        *r = fl + 1.0;
    } else if (frac < 0.5) {
        *r = fl;
    } else {
        double err = k >= 0 ? fma(a, p, -s) : fma(-s, p, a); /* exact value - s, its sign */
        if (err > 0.0) {
            *r = fl + 1.0;
        } else if (err < 0.0) {
            *r = fl;
        } else {
            *r = fmod(fl, 2.0) == 0.0 ? fl : fl + 1.0;
        }
    }
    return 1;
}

/* "00" .. "99" */
static const char DIGIT_PAIRS[201] =
    "00010203040506070809101112131415161718192021222324252627282930"
    "31323334353637383940414243444546474849505152535455565758596061"
    "62636465666768697071727374757677787980818283848586878889909192"
    "93949596979899";

/* The decimal digits of n, at least min_digits (zero-padded, at most 20); their number. Two
 * digits per division, in 32 bits once n fits. */
static size_t put_digits(char *out, uint64_t n, size_t min_digits)
{
    char tmp[24];
    char *p = tmp + sizeof tmp;
    while (n > UINT32_MAX) {
        unsigned d = (unsigned)(n % 100u);
        n /= 100u;
        p -= 2;
        memcpy(p, &DIGIT_PAIRS[2u * d], 2);
    }
    uint32_t m = (uint32_t)n;
    while (m >= 100u) {
        unsigned d = m % 100u;
        m /= 100u;
        p -= 2;
        memcpy(p, &DIGIT_PAIRS[2u * d], 2);
    }
    if (m >= 10u) {
        p -= 2;
        memcpy(p, &DIGIT_PAIRS[2u * m], 2);
    } else {
        *--p = (char)('0' + m);
    }
    while ((size_t)(tmp + sizeof tmp - p) < min_digits) {
        *--p = '0';
    }
    size_t k = (size_t)(tmp + sizeof tmp - p);
    memcpy(out, p, k);
    return k;
}

size_t qimu_fmt_unsigned(char *out, unsigned long v)
{
    size_t n = put_digits(out, (uint64_t)v, 1u);
    out[n] = '\0';
    return n;
}

static size_t fallback(char *out, const char *fmt, int prec, double v)
{
    int n = snprintf(out, QIMU_NUMFMT_MAX + 1, fmt, prec, v);
    return n < 0 ? 0 : (size_t)n;
}

size_t qimu_fmt_fixed(char *out, double v, int decimals)
{
    double r;
    if (!NUMFMT_FAST || decimals < 0 || decimals > 9 || !(fabs(v) < 1e15) ||
        !scaled_round(fabs(v), decimals, &r)) {
        return fallback(out, "%.*f", decimals < 0 ? 0 : decimals, v);
    }
    char digits[24];
    size_t nd = put_digits(digits, (uint64_t)r, (size_t)decimals + 1u);
    size_t n = 0, whole = nd - (size_t)decimals;
    if (signbit(v)) {
        out[n++] = '-'; /* printf keeps the sign of -0.0 and of negatives that round to 0 */
    }
    for (size_t i = 0; i < whole; i++) {
        out[n++] = digits[i];
    }
    if (decimals > 0) {
        out[n++] = '.';
        for (size_t i = whole; i < nd; i++) {
            out[n++] = digits[i];
        }
    }
    out[n] = '\0';
    return n;
}

/* a > 0 finite: its P significant digits as an integer r (10^(P-1) <= r < 10^P) and the
 * decimal exponent x of the rounded value, as %e would write them. 0: no exact fast path. */
static int significant(double a, int P, double *r, int *x)
{
    int e = (int)floor(log10(a)); /* may be one off either way; corrected below */
    for (int attempt = 0; attempt < 3; attempt++) {
        int k = P - 1 - e;
        if (k > 22 || k < -22 || !scaled_round(a, k, r)) {
            return 0;
        }
        if (*r >= P10[P]) {
            e++; /* rounding carried into one more digit, or the estimate was low */
        } else if (*r < P10[P - 1]) {
            e--;
        } else {
            *x = e;
            return 1;
        }
    }
    return 0;
}

/* Drops the trailing zeros of a fraction written from out[dot] to out[n - 1], and the point
 * if nothing is left after it (the "%g" rule without '#'); the new length. */
static size_t trim_fraction(char *out, size_t dot, size_t n)
{
    while (n > dot + 1u && out[n - 1] == '0') {
        n--;
    }
    return n == dot + 1u ? dot : n;
}

size_t qimu_fmt_g(char *out, double v, int precision)
{
    double r;
    int x;
    if (!NUMFMT_FAST || precision < 1 || precision > 15 || !isfinite(v)) {
        return fallback(out, "%.*g", precision, v);
    }
    size_t n = 0;
    if (signbit(v)) {
        out[n++] = '-';
    }
    if (v == 0.0) {
        out[n++] = '0';
        out[n] = '\0';
        return n;
    }
    if (!significant(fabs(v), precision, &r, &x)) {
        return fallback(out, "%.*g", precision, v);
    }
    char digits[24];
    size_t nd = put_digits(digits, (uint64_t)r, 1u);
    if (x < -4 || x >= precision) {
        out[n++] = digits[0];
        size_t dot = n;
        out[n++] = '.';
        for (size_t i = 1; i < nd; i++) {
            out[n++] = digits[i];
        }
        n = trim_fraction(out, dot, n);
        out[n++] = 'e';
        out[n++] = x < 0 ? '-' : '+';
        n += put_digits(&out[n], (uint64_t)(x < 0 ? -x : x), 2u);
    } else if (x >= 0) {
        size_t whole = (size_t)x + 1u;
        for (size_t i = 0; i < whole; i++) {
            out[n++] = digits[i];
        }
        size_t dot = n;
        out[n++] = '.';
        for (size_t i = whole; i < nd; i++) {
            out[n++] = digits[i];
        }
        n = trim_fraction(out, dot, n);
    } else {
        out[n++] = '0';
        size_t dot = n;
        out[n++] = '.';
        for (int i = -1; i > x; i--) {
            out[n++] = '0';
        }
        for (size_t i = 0; i < nd; i++) {
            out[n++] = digits[i];
        }
        n = trim_fraction(out, dot, n);
    }
    out[n] = '\0';
    return n;
}

/* Significant digits kept exactly: 15 decimal digits are below 2^53. */
#define PARSE_MAX_DIGITS 15

/* The digits at *pp into m (significant ones, at most PARSE_MAX_DIGITS, else *exact = 0),
 * each one after the point (frac) lowering *e10; the number of digits read. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline int
scan_digits(const char **pp, uint64_t *m, int *nd, int *e10, int frac, int *exact)
{
    const char *p = *pp;
    for (; *p >= '0' && *p <= '9'; p++) {
        *e10 -= frac;
        if (*m == 0u && *p == '0') {
            continue; /* a leading zero */
        }
        if (++*nd > PARSE_MAX_DIGITS) {
            *exact = 0;
            continue;
        }
        *m = *m * 10u + (uint64_t)(*p - '0');
    }
    int n = (int)(p - *pp);
    *pp = p;
    return n;
}

int qimu_parse_decimal(const char *s, double *v)
{
    const char *p = s;
    uint64_t m = 0;
    int nd = 0, e10 = 0, exact = NUMFMT_FAST, neg = *p == '-';
    p += neg;
    int digits = scan_digits(&p, &m, &nd, &e10, 0, &exact);
    if (*p == '.') {
        p++;
        digits += scan_digits(&p, &m, &nd, &e10, 1, &exact);
    }
    if (digits == 0) {
        return 0;
    }
    if (*p == 'e' || *p == 'E') {
        int eneg = 0, ex = 0;
        p++;
        if (*p == '+' || *p == '-') {
            eneg = *p++ == '-';
        }
        if (!(*p >= '0' && *p <= '9')) {
            return 0;
        }
        for (; *p >= '0' && *p <= '9'; p++) {
            ex = ex < 100000 ? ex * 10 + (*p - '0') : ex;
        }
        e10 += eneg ? -ex : ex;
    }
    if (*p != '\0') {
        return 0;
    }
    if (!exact || e10 < -22 || e10 > 22) {
        *v = strtod(s, NULL);
        return 1;
    }
    double a = m == 0u ? 0.0 : e10 < 0 ? (double)m / P10[-e10] : (double)m * P10[e10];
    *v = neg ? -a : a;
    return 1;
}
