/* SPDX-License-Identifier: MIT */
/**
 * @file numfmt.h
 * @brief Decimal text of numbers for the host tools' CSV output and input, byte for byte what
 *        printf's "%.*f" and "%.*g" write and the value strtod() reads, without their cost.
 *
 * Host code. glibc's printf and strtod work in arbitrary precision on every call; a trace row
 * has 13 to 17 numbers, so they dominated qimu-replay's time (docs/performance.md). These
 * functions take a fast exact path when one exists and call snprintf() / strtod() otherwise,
 * so the text and the values are always the same as theirs:
 *   - formatting: the value is scaled by a power of ten held exactly in a double (10^0..10^22)
 *     with one rounding; the exact error of that rounding (fma()) decides the one case where it
 *     matters, a scaled value exactly halfway between two integers (printf then rounds the exact
 *     decimal value, half to even);
 *   - parsing: Clinger's fast path (W. D. Clinger, "How to read floating point numbers
 *     accurately", PLDI 1990, section 3): a decimal of at most 15 significant digits times
 *     10^e with |e| <= 22 is one correctly rounded double operation on exact operands.
 */
#ifndef QIMU_HOST_NUMFMT_H
#define QIMU_HOST_NUMFMT_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Longest text of one number these functions write, NUL not counted: "%.9f" of -DBL_MAX
 *  (309 digits, sign, point, 9 decimals). */
#define QIMU_NUMFMT_MAX 320

/**
 * @brief printf("%.*f", decimals, v) into out.
 * @param[out] out      at least QIMU_NUMFMT_MAX + 1 bytes; NUL-terminated
 * @param[in]  v        any double (values at or beyond 1e15, NaN and Inf via snprintf)
 * @param[in]  decimals 0 to 9
 * @return the number of characters written (the NUL not counted)
 */
size_t qimu_fmt_fixed(char *out, double v, int decimals);

/**
 * @brief printf("%.*g", precision, v) into out.
 * @param[out] out       at least QIMU_NUMFMT_MAX + 1 bytes; NUL-terminated
 * @param[in]  v         any double
 * @param[in]  precision 1 to 15 significant digits
 * @return the number of characters written (the NUL not counted)
 */
size_t qimu_fmt_g(char *out, double v, int precision);

/** @brief printf("%lu", v) into out (at least 21 bytes); the number of characters written. */
size_t qimu_fmt_unsigned(char *out, unsigned long v);

/**
 * @brief Read a decimal number -?(digits[.digits]|.digits)([eE][-+]?digits)? that ends at the
 *        string's NUL (docs/trace-format.md), as strtod() reads it.
 * @param[in]  s the text
 * @param[out] v its value, correctly rounded as strtod rounds it (set only on success)
 * @return 1 when s is such a number, else 0
 */
int qimu_parse_decimal(const char *s, double *v);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_HOST_NUMFMT_H */
