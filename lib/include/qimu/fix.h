/* SPDX-License-Identifier: MIT */
/**
 * @file fix.h
 * @brief Fixed-point scalars: Q formats, rounding multiply, saturating add/subtract, square root,
 *        reciprocal square root, sine/cosine, atan2 and asin.
 *
 * Q formats (see conventions.h: Qm.n is a signed 32-bit integer, value = raw / 2^n)
 *   - Quaternion components, unit vectors, sin/cos and other unit-scale values: Q2.30,
 *     range [-2, 2), 1.0 = 0x40000000 exactly, LSB 9.3e-10.
 *   - Angles [rad]: Q3.29, range [-4, 4) (covers [-pi, pi] with headroom), LSB 1.9e-9 rad.
 *   - Angular rates [rad/s]: Q7.25, range [-64, 64) rad/s, LSB 3.0e-8 rad/s. A +-2000 deg/s
 *     gyro (+-34.9 rad/s) fits with a factor 1.8 to spare, so a rotated rate vector (whose
 *     components can grow to sqrt(3) times the largest input component) still fits.
 *   - Accelerations [m/s^2]: Q16.16, range [-32768, 32768) m/s^2, LSB 1.5e-5 m/s^2. A +-16 g
 *     accelerometer (+-157 m/s^2) fits with a wide margin.
 *   - Time steps [s]: unsigned Q0.32 in a uint32_t, range [0, 1) s, LSB 2.3e-10 s
 *     (1 ms = 4294967).
 *
 * Rounding: unless a function says otherwise, results are rounded to nearest with ties toward
 * +infinity (add half an LSB, then shift right arithmetically). Saturation: a result that does
 * not fit is clamped to INT32_MIN or INT32_MAX; no function has undefined behaviour for any input.
 *
 * These functions use no floating point and no division. On Cortex-M0/M0+ a 32x32->64-bit
 * multiply is a call to __aeabi_lmul (about 30-40 cycles) and a variable 64-bit shift may be a
 * call to __aeabi_llsl/__aeabi_lasr; functions that need them say so ("Cost" lines).
 * For host and test conversions from and to float see quat_q30_float.h.
 */
#ifndef QIMU_FIX_H
#define QIMU_FIX_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Fraction bits of the quaternion / unit-vector format Q2.30. */
#define QIMU_Q30_FRAC 30
/** Fraction bits of the angle format Q3.29 [rad]. */
#define QIMU_ANGLE_FRAC 29
/** Fraction bits of the angular-rate format Q7.25 [rad/s]. */
#define QIMU_RATE_FRAC 25
/** Fraction bits of the acceleration format Q16.16 [m/s^2]. */
#define QIMU_ACCEL_FRAC 16
/** Fraction bits of the unsigned time-step format Q0.32 [s]. */
#define QIMU_DT_FRAC 32

/** 1.0 in Q2.30. */
#define QIMU_Q30_ONE ((int32_t)0x40000000)
/** pi in Q3.29 [rad], rounded to nearest (1686629713). */
#define QIMU_ANGLE_PI ((int32_t)1686629713)
/** pi/2 in Q3.29 [rad], rounded to nearest (843314857). */
#define QIMU_ANGLE_PI_2 ((int32_t)843314857)

/** A positive value m * 2^exp, m an unsigned Q2.30 mantissa in [1, 2]. */
typedef struct {
    uint32_t mant; /**< unsigned Q2.30 mantissa, 0x40000000 <= mant <= 0x80000000 */
    int32_t exp;   /**< power-of-two exponent */
} qimu_fix_scaled;

/**
 * @brief Saturating addition a + b of two values in the same Q format.
 *
 * Scaling and overflow: exact when the sum fits in 32 bits; otherwise the result saturates to
 * INT32_MAX (positive overflow) or INT32_MIN (negative overflow). Overflow is detected on the
 * unsigned sum, without signed overflow.
 */
int32_t qimu_fix_add_sat(int32_t a, int32_t b);

/**
 * @brief Saturating subtraction a - b of two values in the same Q format.
 *
 * Scaling and overflow: exact when the difference fits; otherwise saturates to INT32_MAX or
 * INT32_MIN (so 0 - INT32_MIN = INT32_MAX).
 */
int32_t qimu_fix_sub_sat(int32_t a, int32_t b);

/**
 * @brief Saturating negation -a.
 *
 * Scaling and overflow: exact except -INT32_MIN, which saturates to INT32_MAX.
 */
int32_t qimu_fix_neg_sat(int32_t a);

/**
 * @brief Rounding multiply of raw values: round(a * b / 2^shift).
 * @param[in] shift 0..62; a Qm.n times a Qp.r value gives Q(n + r - shift).
 *
 * Scaling and overflow: the full 64-bit product is rounded to nearest (ties toward +inf), so the
 * error is at most 0.5 LSB of the result; a result outside the int32 range saturates. A shift
 * above 62 is treated as 62. Cost: one 32x32->64 multiply (__aeabi_lmul on Cortex-M0).
 */
int32_t qimu_fix_mul(int32_t a, int32_t b, unsigned shift);

/**
 * @brief Rounding multiply in Q2.30: round(a * b / 2^30).
 *
 * Scaling and overflow: inputs and output Q2.30; error at most 0.5 LSB; saturates when
 * |a * b| >= 2 (for example INT32_MIN * INT32_MIN = 4.0 gives INT32_MAX).
 * Cost: one 32x32->64 multiply.
 */
int32_t qimu_fix_mul_q30(int32_t a, int32_t b);

/**
 * @brief Integer square root, rounded to nearest: round(sqrt(x)).
 *
 * Scaling and overflow: exact rounding (error at most 0.5); the only result that does not fit,
 * for x >= (2^32 - 0.5)^2, saturates to UINT32_MAX. Digit-by-digit method, 32 iterations of
 * 64-bit shifts, compares and subtractions; no multiply.
 */
uint32_t qimu_fix_isqrt_u64(uint64_t x);

/**
 * @brief Square root in Q2.30: sqrt(x).
 *
 * Scaling and overflow: input and output Q2.30. For x in [0, 2) the result is sqrt(x) rounded to
 * nearest (error at most 0.5 LSB, QIMU_FIX_SQRT_MAX_ERR_LSB); x <= 0 gives 0. Never saturates.
 */
int32_t qimu_fix_sqrt_q30(int32_t x);

/** Maximum error of qimu_fix_sqrt_q30 [LSB of Q2.30]: exact rounding. */
#define QIMU_FIX_SQRT_MAX_ERR_LSB 0.5

/**
 * @brief Reciprocal square root of a 64-bit integer, normalized: 1/sqrt(x) = mant * 2^(exp - 30).
 *
 * Scaling and overflow: for any x > 0 the relative error of mant * 2^(exp - 30) is at most
 * QIMU_FIX_RSQRT_U64_MAX_ERR_LSB LSB of the Q2.30 mantissa divided by the mantissa; x = 0 gives
 * mant = 0x80000000, exp = 64 (a large finite stand-in for +inf). Table seed plus three Newton
 * steps y <- y (3 - x y^2) / 2 on the full 64-bit mantissa. Cost: fifteen 32x32->64
 * multiplies.
 */
qimu_fix_scaled qimu_fix_rsqrt_u64(uint64_t x);

/** Maximum error of qimu_fix_rsqrt_u64's mantissa [LSB of Q2.30]: 0.5 from the final rounding
 *  plus below 2^-20 from the truncated residual (measured 0.50). */
#define QIMU_FIX_RSQRT_U64_MAX_ERR_LSB 0.75

/**
 * @brief Reciprocal square root in Q2.30: 1 / sqrt(x).
 *
 * Scaling and overflow: input and output Q2.30. For x in (0.25, 2) the result is within
 * QIMU_FIX_RSQRT_MAX_ERR_LSB of 1/sqrt(x); for 0 < x <= 0.25 the true result is >= 2 and
 * saturates to INT32_MAX, as does x <= 0 (the limit 1/sqrt(0+) = +inf).
 */
int32_t qimu_fix_rsqrt_q30(int32_t x);

/** Maximum error of qimu_fix_rsqrt_q30 [LSB of Q2.30] over (0.25, 2): the mantissa's 0.5 LSB,
 *  halved for x >= 1, plus a second rounding (measured 0.75). */
#define QIMU_FIX_RSQRT_MAX_ERR_LSB 0.75

/**
 * @brief Sine: sin(angle).
 * @param[in] angle_q29 angle [rad], Q3.29, any value in [-4, 4).
 * @return sin(angle) in Q2.30; +-1.0 are exact (0x40000000).
 *
 * Scaling and overflow: the whole input range is valid; the argument is reduced by multiples of
 * pi/2 with a 2^-60 rad constant, then a degree-11 Taylor polynomial in Q1.31 is evaluated.
 * The error is at most QIMU_FIX_SINCOS_MAX_ERR_LSB of the exact sine of the exact input.
 * Never saturates. Cost: about eight 32x32->64 multiplies.
 */
int32_t qimu_fix_sin_q30(int32_t angle_q29);

/**
 * @brief Cosine: cos(angle).
 * @param[in] angle_q29 angle [rad], Q3.29, any value in [-4, 4).
 * @return cos(angle) in Q2.30; cos(0) = 1.0 exactly.
 *
 * Scaling and overflow: as qimu_fix_sin_q30.
 */
int32_t qimu_fix_cos_q30(int32_t angle_q29);

/** Maximum error of qimu_fix_sin_q30 and qimu_fix_cos_q30 [LSB of Q2.30] (measured 0.84 and
 *  0.88 over the whole input range). */
#define QIMU_FIX_SINCOS_MAX_ERR_LSB 1.0

/**
 * @brief Four-quadrant arc tangent atan2(y, x).
 * @param[in] y, x any values in one common Q format (only their ratio matters).
 * @return angle [rad] in Q3.29, in [-pi, pi]; atan2(0, 0) = 0; atan2(0, x < 0) = +pi.
 *
 * Scaling and overflow: every input pair is valid (INT32_MIN included). The inputs are widened
 * to 64 bits and normalized, then 34 CORDIC vectoring iterations with a 2^-61 rad angle table
 * run. The error is at most QIMU_FIX_ATAN2_MAX_ERR_LSB. Never saturates.
 * Cost: no multiply; 34 iterations of 64-bit shifts and additions.
 */
int32_t qimu_fix_atan2_q29(int32_t y, int32_t x);

/** Maximum error of qimu_fix_atan2_q29 [LSB of Q3.29] (measured 0.56). */
#define QIMU_FIX_ATAN2_MAX_ERR_LSB 1.0

/**
 * @brief Arc sine asin(x).
 * @param[in] x_q30 sine in Q2.30.
 * @return angle [rad] in Q3.29, in [-pi/2, pi/2].
 *
 * Scaling and overflow: x in [-1, 1] gives asin(x) within QIMU_FIX_ASIN_MAX_ERR_LSB; x outside
 * saturates to +-pi/2. Computed as atan2(x, sqrt(1 - x^2)) with the exact 64-bit 1 - x^2, so it
 * stays accurate near +-1 where asin is steep.
 */
int32_t qimu_fix_asin_q29(int32_t x_q30);

/** Maximum error of qimu_fix_asin_q29 [LSB of Q3.29] (measured 0.68). */
#define QIMU_FIX_ASIN_MAX_ERR_LSB 1.0

#ifdef __cplusplus
}
#endif

#endif /* QIMU_FIX_H */
