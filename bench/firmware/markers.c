/* SPDX-License-Identifier: MIT */
/* Region markers for the instruction-counting plugin, and a calibration sequence whose count is
 * known exactly. Written in assembly so that their instruction counts do not depend on the
 * compiler: each marker is exactly one instruction (bx lr on Arm, ret on RISC-V). */
#include "runner.h"

void bench_calibrate_empty(void);
void bench_calibrate_100(void);

#if defined(__riscv)
#define MARKER_RETURN "ret"
#define CALIB_ENTER   "addi sp, sp, -16\n\tsw ra, 12(sp)\n\t"
#define CALIB_CALL    "call "
#define CALIB_LEAVE   "lw ra, 12(sp)\n\taddi sp, sp, 16\n\tret"
#else
#define MARKER_RETURN "bx lr"
#define CALIB_ENTER   "push {r4, lr}\n\t"
#define CALIB_CALL    "bl "
#define CALIB_LEAVE   "pop {r4, pc}"
#endif

__attribute__((naked, noinline)) void bench_start(void)
{
    __asm__ volatile(MARKER_RETURN);
}

__attribute__((naked, noinline)) void bench_stop(void)
{
    __asm__ volatile(MARKER_RETURN);
}

/* start; stop. Counted: the start marker's return and the call of the stop marker. */
__attribute__((naked, noinline)) void bench_calibrate_empty(void)
{
    __asm__ volatile(CALIB_ENTER CALIB_CALL "bench_start\n\t" CALIB_CALL "bench_stop\n\t" CALIB_LEAVE);
}

/* start; 100 x nop; stop. Counted: exactly 100 more than bench_calibrate_empty. */
__attribute__((naked, noinline)) void bench_calibrate_100(void)
{
    __asm__ volatile(CALIB_ENTER CALIB_CALL "bench_start\n\t"
                                            ".rept 100\n\t"
                                            "nop\n\t"
                                            ".endr\n\t" CALIB_CALL "bench_stop\n\t" CALIB_LEAVE);
}
