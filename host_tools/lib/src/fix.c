/* SPDX-License-Identifier: MIT */
#include "qimu/fix.h"

#include "fix_core.h"

/* ---------------------------------------------------------------------------------------------
 * Saturating arithmetic
 * ------------------------------------------------------------------------------------------- */

int32_t qimu_fix_add_sat(int32_t a, int32_t b)
{
    /* Add in uint32_t (wraps, no undefined behaviour); the sum overflowed when both operands
     * have the same sign and the sum's sign differs from it (the test libfixmath's fix16_add
     * uses). */
    uint32_t ua = (uint32_t)a;
    uint32_t ub = (uint32_t)b;
    uint32_t sum = ua + ub;
    if ((~(ua ^ ub) & (ua ^ sum)) & 0x80000000u) {
        return (ua & 0x80000000u) ? INT32_MIN : INT32_MAX;
    }
    return (int32_t)sum;
}

int32_t qimu_fix_sub_sat(int32_t a, int32_t b)
{
    /* Overflow when the operands have different signs and the difference's sign differs from
     * the minuend's. */
    uint32_t ua = (uint32_t)a;
    uint32_t ub = (uint32_t)b;
    uint32_t diff = ua - ub;
    if (((ua ^ ub) & (ua ^ diff)) & 0x80000000u) {
        return (ua & 0x80000000u) ? INT32_MIN : INT32_MAX;
    }
    return (int32_t)diff;
}

int32_t qimu_fix_neg_sat(int32_t a)
{
    return (a == INT32_MIN) ? INT32_MAX : -a;
}

int32_t qimu_fix_mul(int32_t a, int32_t b, unsigned shift)
{
    int64_t p = (int64_t)a * b; /* |p| <= 2^62 */
    if (shift == 0u) {
        return qimu_sat32(p);
    }
    if (shift > 62u) {
        shift = 62u;
    }
    return qimu_sat32(qimu_rshift_round(p, shift));
}

int32_t qimu_fix_mul_q30(int32_t a, int32_t b)
{
    return qimu_sat32(qimu_rshift_round((int64_t)a * b, 30u));
}

/* ---------------------------------------------------------------------------------------------
 * Square root and reciprocal square root
 * ------------------------------------------------------------------------------------------- */

uint32_t qimu_fix_isqrt_u64(uint64_t x)
{
    /* Digit-by-digit (restoring) square root, two bits of x per result bit; afterwards
     * rem = x - root^2 with root = floor(sqrt(x)). */
    uint64_t rem = x;
    uint64_t root = 0u;
    uint64_t bit = (uint64_t)1 << 62;
    while (bit > rem) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (rem >= root + bit) {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    /* round(sqrt(x)) = root + 1 exactly when x >= (root + 1/2)^2 = root^2 + root + 1/4, i.e.
     * rem > root for integers. */
    if (rem > root) {
        root += 1u;
    }
    return (root > UINT32_MAX) ? UINT32_MAX : (uint32_t)root;
}

int32_t qimu_fix_sqrt_q30(int32_t x)
{
    if (x <= 0) {
        return 0;
    }
    /* sqrt(x / 2^30) * 2^30 = sqrt(x * 2^30); below sqrt(2^61) < 2^31, so it fits. */
    return (int32_t)qimu_fix_isqrt_u64((uint64_t)x << 30);
}

/* 1/sqrt(M) at the middle of each of the 48 intervals [j/64, (j+1)/64), j = 16..63, of the
 * normalized mantissa M in [1/4, 1); unsigned Q1.15. Seed error below 1.6 %, so three Newton
 * steps (error e -> 1.5 e^2) reach 2^-43 before rounding. */
static const uint16_t rsqrt_seed[48] = {
    64535u, 62664u, 60947u, 59364u, 57898u, 56535u, 55265u, 54076u, 52961u, 51912u, 50923u, 49989u,
    49104u, 48265u, 47467u, 46707u, 45983u, 45292u, 44630u, 43997u, 43390u, 42808u, 42248u, 41710u,
    41192u, 40693u, 40211u, 39746u, 39297u, 38863u, 38443u, 38036u, 37642u, 37260u, 36889u, 36529u,
    36179u, 35840u, 35509u, 35188u, 34875u, 34571u, 34274u, 33985u, 33703u, 33427u, 33159u, 32897u,
};

qimu_fix_scaled qimu_fix_rsqrt_u64(uint64_t x)
{
    qimu_fix_scaled r;
    unsigned s = 0u;
    uint32_t m, mlo;
    uint32_t y;
    int i;

    if (x == 0u) {
        r.mant = 0x80000000u;
        r.exp = 64;
        return r;
    }
    /* Even shift s so that x << s is in [2^62, 2^64): x = M * 2^(64 - s), M in [1/4, 1). */
    while ((x >> 62) == 0u) {
        x <<= 2;
        s += 2u;
    }
    m = (uint32_t)(x >> 32); /* M in unsigned Q0.32; the low word refines the last steps */
    mlo = (uint32_t)x;
    y = (uint32_t)rsqrt_seed[(m >> 26) - 16u] << 15; /* unsigned Q2.30, 1 < y <= 2 */

    for (i = 0; i < 3; ++i) {
        /* Newton step for f(y) = 1/y^2 - M: y <- y + y (1 - M y^2) / 2. M y^2 in Q4.60 from
         * the 64-bit M and the 62-bit y^2 split into 32-bit halves (the dropped low x low
         * product is below 2^-60), so the residual keeps 2^-60 resolution. */
        uint64_t y2 = (uint64_t)y * y;
        uint64_t p = (uint64_t)m * (y2 >> 32) + (((uint64_t)m * (uint32_t)y2) >> 32) +
                     (((uint64_t)mlo * (y2 >> 32)) >> 32);
        int64_t e = (int64_t)((uint64_t)1 << 60) - (int64_t)p; /* |e| < 0.05 * 2^60 */
        int64_t dy;
        if (e < ((int64_t)1 << 40) && e > -((int64_t)1 << 40)) {
            dy = qimu_rshift_round((int64_t)y * qimu_asr64(e, 10u), 51u); /* e kept to 2^-50 */
        } else {
            dy = qimu_rshift_round((int64_t)y * qimu_asr64(e, 28u), 33u);
        }
        y = (uint32_t)((int64_t)y + dy);
    }
    r.mant = y;
    /* 1/sqrt(x) = 1/sqrt(M) * 2^((s - 64) / 2) = y * 2^(exp - 30) */
    r.exp = ((int32_t)s - 64) / 2;
    return r;
}

int32_t qimu_fix_rsqrt_q30(int32_t x)
{
    qimu_fix_scaled r;
    int64_t v;
    if (x <= (int32_t)0x10000000) {
        return INT32_MAX; /* 1/sqrt(x) >= 2 (or x <= 0): saturate */
    }
    r = qimu_fix_rsqrt_u64((uint64_t)x);
    /* 1/sqrt(x / 2^30) * 2^30 = 2^45 / sqrt(x) = mant * 2^(exp + 15), exp + 15 in {0, -1}. */
    v = (int64_t)r.mant;
    if (r.exp + 15 < 0) {
        v = qimu_rshift_round(v, (unsigned)(-(r.exp + 15)));
    }
    return qimu_sat32(v);
}

/* ---------------------------------------------------------------------------------------------
 * Sine and cosine
 * ------------------------------------------------------------------------------------------- */

/* Taylor coefficients in Q1.31 (Abramowitz & Stegun 4.3.65 and 4.3.66):
 * cos a - 1 = z (-1/2! + z/4! - z^2/6! + z^3/8! - z^4/10! + z^5/12!),
 * sin(a)/a - 1 = z (-1/3! + z/5! - z^2/7! + z^3/9! - z^4/11!), z = a^2. */
static const int32_t cos_coef[6] = {-1073741824, 89478485, -2982616, 53261, -592, 4};
static const int32_t sinc_coef[5] = {-357913941, 17895697, -426088, 5918, -54};

int64_t qimu_fix_core_mul_q62(int32_t a, int64_t b_q62)
{
    /* b = hi 2^31 + lo with 0 <= lo < 2^31: a b / 2^31 = a hi + a lo / 2^31 */
    int64_t hi = qimu_asr64(b_q62, 31u);
    int64_t lo = b_q62 - hi * ((int64_t)1 << 31);
    return (int64_t)a * hi + qimu_asr64((int64_t)a * lo, 31u);
}

qimu_cos_sinc_m1 qimu_fix_core_cos_sinc_m1(int32_t z_q31)
{
    qimu_cos_sinc_m1 r;
    int32_t c = cos_coef[5];
    int32_t s = sinc_coef[4];
    int i;
    /* Horner in Q1.31 for the small higher-order parts; the last step (adding -1/2 or -1/6)
     * and the final multiply by z are exact 64-bit products, so the leading terms carry no
     * Q1.31 rounding. */
    for (i = 4; i >= 1; --i) {
        c = cos_coef[i] + qimu_mul_q31(z_q31, c);
    }
    for (i = 3; i >= 1; --i) {
        s = sinc_coef[i] + qimu_mul_q31(z_q31, s);
    }
    r.cos_m1 = qimu_fix_core_mul_q62(z_q31, (int64_t)cos_coef[0] * ((int64_t)1 << 31) +
                                                (int64_t)z_q31 * c);
    r.sinc_m1 = qimu_fix_core_mul_q62(z_q31, (int64_t)sinc_coef[0] * ((int64_t)1 << 31) +
                                                 (int64_t)z_q31 * s);
    return r;
}

/* pi/2 in units of 2^-60 rad, and 2/pi in unsigned Q0.32, both rounded to nearest. */
#define PI_2_Q60        INT64_C(1811004864519280711)
#define TWO_OVER_PI_Q32 INT64_C(2734261102)

qimu_sincos_q30 qimu_fix_core_sincos(int64_t angle_q60)
{
    qimu_sincos_q30 out;
    qimu_cos_sinc_m1 p;
    int64_t k, r, r32, s62;
    uint64_t mag;
    int32_t z, sr, cr;
    unsigned quadrant;

    /* Quadrant k = round(angle * 2/pi) from the top 32 bits (a wrong k near an octant
     * boundary only makes |r| slightly exceed pi/4, where the polynomials still hold). */
    k = qimu_rshift_round(qimu_asr64(angle_q60, 31u) * TWO_OVER_PI_Q32, 61u);
    r = angle_q60 - k * PI_2_Q60;    /* |r| <= pi/4 + 2^-28, error 3 * 2^-61 */
    r32 = qimu_rshift_round(r, 28u); /* Q.32, |r32| < 0.79 * 2^32 */
    mag = (uint64_t)(r32 < 0 ? -r32 : r32);
    z = (int32_t)(((mag * mag) + ((uint64_t)1 << 32)) >> 33); /* r^2 in Q1.31 */
    p = qimu_fix_core_cos_sinc_m1(z);
    /* sin r = r + r (sinc - 1) in Q2.62, the leading term r exact */
    s62 = r * 4 + qimu_fix_core_mul_q62((int32_t)qimu_asr64(r32, 1u), p.sinc_m1);
    sr = (int32_t)qimu_rshift_round(s62, 32u);
    cr = (int32_t)qimu_rshift_round(((int64_t)1 << 62) + p.cos_m1, 32u);

    quadrant = (unsigned)(k + 4) & 3u;
    switch (quadrant) {
    case 0u:
        out.s = sr;
        out.c = cr;
        break;
    case 1u:
        out.s = cr;
        out.c = -sr;
        break;
    case 2u:
        out.s = -sr;
        out.c = -cr;
        break;
    default:
        out.s = -cr;
        out.c = sr;
        break;
    }
    return out;
}

int32_t qimu_fix_sin_q30(int32_t angle_q29)
{
    return qimu_fix_core_sincos((int64_t)angle_q29 * ((int64_t)1 << 31)).s;
}

int32_t qimu_fix_cos_q30(int32_t angle_q29)
{
    return qimu_fix_core_sincos((int64_t)angle_q29 * ((int64_t)1 << 31)).c;
}

/* ---------------------------------------------------------------------------------------------
 * atan2 and asin
 * ------------------------------------------------------------------------------------------- */

/* atan(2^-i) in units of 2^-61 rad for i = 0..20; from i = 21 on atan(2^-i) = 2^-i to within
 * 2^-63 / 3, so the table ends there. */
static const int64_t atan_table[21] = {
    INT64_C(1811004864519280711), INT64_C(1069098597953152948), INT64_C(564882337777596249),
    INT64_C(286743094836456889),  INT64_C(143927976672616092),  INT64_C(72034151524184357),
    INT64_C(36025865417378411),   INT64_C(18014032019027246),   INT64_C(9007153442175927),
    INT64_C(4503593900760542),    INT64_C(2251799097857775),    INT64_C(1125899817364151),
    INT64_C(562949942236502),     INT64_C(281474975312555),     INT64_C(140737488180565),
    INT64_C(70368744155819),      INT64_C(35184372086101),      INT64_C(17592186044075),
    INT64_C(8796093022165),       INT64_C(4398046511099),       INT64_C(2199023255551),
};
#define PI_Q61            INT64_C(7244019458077122842)
#define CORDIC_ITERATIONS 34

int64_t qimu_fix_core_atan2(int64_t y, int64_t x)
{
    int64_t offset = 0;
    int64_t z = 0;
    uint64_t m;
    int i;

    if (x == 0 && y == 0) {
        return 0;
    }
    /* Fold the left half-plane onto the right one: atan2(y, x) = atan2(-y, -x) +- pi. */
    if (x < 0) {
        offset = (y >= 0) ? PI_Q61 : -PI_Q61;
        x = -x;
        y = -y;
    }
    /* Scale so that max(|x|, |y|) is in [2^59, 2^60): the CORDIC gain 1.647 times sqrt(2)
     * keeps every intermediate below 2^62, and 2^-60 relative resolution is far below the
     * result's LSB. */
    m = (uint64_t)x > (uint64_t)(y < 0 ? -y : y) ? (uint64_t)x : (uint64_t)(y < 0 ? -y : y);
    while (m >= ((uint64_t)1 << 60)) {
        x = qimu_asr64(x, 1u);
        y = qimu_asr64(y, 1u);
        m >>= 1;
    }
    while (m < ((uint64_t)1 << 59)) {
        x *= 2;
        y *= 2;
        m <<= 1;
    }
    /* CORDIC vectoring (Volder 1959): rotate (x, y) towards the x axis by +-atan(2^-i) and add
     * up the angles; after n steps the residual angle is below atan(2^-(n-1)). */
    for (i = 0; i < CORDIC_ITERATIONS; ++i) {
        int64_t step = (i < 21) ? atan_table[i] : ((int64_t)1 << (61 - i));
        int64_t xs = qimu_asr64(x, (unsigned)i);
        int64_t ys = qimu_asr64(y, (unsigned)i);
        if (y >= 0) {
            x += ys;
            y -= xs;
            z += step;
        } else {
            x -= ys;
            y += xs;
            z -= step;
        }
    }
    return z + offset;
}

int32_t qimu_fix_atan2_q29(int32_t y, int32_t x)
{
    return (int32_t)qimu_rshift_round(qimu_fix_core_atan2(y, x), 32u);
}

int32_t qimu_fix_asin_q29(int32_t x_q30)
{
    int64_t x = x_q30;
    uint64_t d;
    uint32_t c;
    if (x > QIMU_Q30_ONE) {
        x = QIMU_Q30_ONE;
    } else if (x < -QIMU_Q30_ONE) {
        x = -QIMU_Q30_ONE;
    }
    /* asin x = atan2(x, sqrt(1 - x^2)); 1 - x^2 = (1 - x)(1 + x) exactly in Q4.60, and the
     * square root of four times that gives sqrt(1 - x^2) in Q1.31. */
    d = (uint64_t)(QIMU_Q30_ONE - x) * (uint64_t)(QIMU_Q30_ONE + x);
    c = qimu_fix_isqrt_u64(d << 2);
    return (int32_t)qimu_rshift_round(qimu_fix_core_atan2(x * 2, (int64_t)c), 32u);
}
