/* SPDX-License-Identifier: MIT */
/* Measured stack depth on target: paint the free stack below the current stack pointer, run,
 * then find the deepest word that changed. Shared by the bench and the phase firmware. */
#ifndef QIMU_BENCH_STACK_PAINT_H
#define QIMU_BENCH_STACK_PAINT_H

#include <stdint.h>

extern uint32_t __stack_limit__[];

#define STACK_PAINT 0xC5AC5AC5u

/* Inlined, so that painting below the stack pointer never overwrites a live frame (there are
 * no interrupts). */
static inline __attribute__((always_inline)) uint32_t *stack_pointer(void)
{
    uint32_t *sp;
#if defined(__riscv)
    __asm__ volatile("mv %0, sp" : "=r"(sp));
#else
    __asm__ volatile("mov %0, sp" : "=r"(sp));
#endif
    return sp;
}

static inline __attribute__((always_inline)) void stack_paint(uint32_t *top)
{
    for (volatile uint32_t *p = __stack_limit__; p < top; p++) {
        *p = STACK_PAINT;
    }
}

/* Bytes used below @p top since stack_paint(top). */
static inline uint32_t stack_used(uint32_t *top)
{
    const volatile uint32_t *p = __stack_limit__;
    while (p < top && *p == STACK_PAINT) {
        p++;
    }
    return (uint32_t)((uintptr_t)top - (uintptr_t)p);
}

#endif /* QIMU_BENCH_STACK_PAINT_H */
