/* SPDX-License-Identifier: MIT */
#include "semihost.h"

/* Semihosting operation numbers and exit reasons (Arm semihosting specification 3.0). */
#define SYS_WRITE0                   0x04u
#define SYS_EXIT                     0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUNTIME_ERROR    0x20023u

#if defined(__riscv)
/* RISC-V semihosting (riscv-non-isa/riscv-semihosting, version 0.2): the same operations and
 * parameters as 32-bit Arm, a0 = operation, a1 = parameter, result in a0; the trap is the
 * uncompressed sequence slli x0, x0, 0x1f; ebreak; srai x0, x0, 7, within one page (hence the
 * alignment). The bench's RV32 firmware (ports/riscv) shares this file. */
static uint32_t semihost_call(uint32_t op, const void *arg)
{
    register uint32_t a0 __asm__("a0") = op;
    register const void *a1 __asm__("a1") = arg;
    __asm__ volatile(".option push\n\t.option norvc\n\t.balign 16\n\t"
                     "slli x0, x0, 0x1f\n\tebreak\n\tsrai x0, x0, 7\n\t.option pop"
                     : "+r"(a0)
                     : "r"(a1)
                     : "memory");
    return a0;
}
#else
/* r0 = operation, r1 = parameter; the host returns in r0. BKPT 0xAB is the M-profile trap. */
static uint32_t semihost_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
#endif

void semihost_puts(const char *s)
{
    (void)semihost_call(SYS_WRITE0, s);
}

void semihost_put_u32(uint32_t v)
{
    /* Subtracting powers of ten needs no division helper on ARMv6-M (no divide instruction). */
    static const uint32_t pow10[] = {1000000000u, 100000000u, 10000000u, 1000000u, 100000u,
                                     10000u,      1000u,      100u,      10u,      1u};
    char buf[11];
    unsigned n = 0;
    for (unsigned i = 0; i < sizeof pow10 / sizeof pow10[0]; i++) {
        char digit = '0';
        while (v >= pow10[i]) {
            v -= pow10[i];
            digit++;
        }
        if (n > 0u || digit != '0' || i + 1u == sizeof pow10 / sizeof pow10[0]) {
            buf[n++] = digit;
        }
    }
    buf[n] = '\0';
    semihost_puts(buf);
}

void semihost_put_i32(int32_t v)
{
    if (v < 0) {
        semihost_puts("-");
        semihost_put_u32(0u - (uint32_t)v);
    } else {
        semihost_put_u32((uint32_t)v);
    }
}

void semihost_put_hex32(uint32_t v)
{
    static const char digits[] = "0123456789abcdef";
    char buf[9];
    for (unsigned i = 0; i < 8u; i++) {
        buf[i] = digits[(v >> (28u - 4u * i)) & 0xfu];
    }
    buf[8] = '\0';
    semihost_puts(buf);
}

void semihost_exit(int code)
{
    /* On 32-bit targets SYS_EXIT takes the reason code itself in r1, not a pointer. */
    uint32_t reason = code == 0 ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR;
    (void)semihost_call(SYS_EXIT, (const void *)(uintptr_t)reason);
    for (;;) {
    }
}
