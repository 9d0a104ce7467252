/* SPDX-License-Identifier: MIT */
/*
 * RV32 startup for the bench and check firmware on qemu's `virt` machine (-bios none: the
 * reset code jumps to this ELF's entry in machine mode). Sets the global and stack pointers,
 * copies .data, clears .bss, points mtvec at a handler that reports a trap over semihosting,
 * then returns main()'s status through semihost_exit(). Symbols from virt.ld.
 * (RISC-V Unprivileged ISA, chapter 2; Privileged ISA, section 3.1.7 mtvec.)
 */
    .section .text.start, "ax"
    .globl _start
_start:
    .option push
    .option norelax
    la      gp, __global_pointer$
    .option pop
    la      sp, __stack_top__
    la      t0, __data_load__
    la      t1, __data_start__
    la      t2, __data_end__
1:  bgeu    t1, t2, 2f
    lw      t3, 0(t0)
    sw      t3, 0(t1)
    addi    t0, t0, 4
    addi    t1, t1, 4
    j       1b
2:  la      t1, __bss_start__
    la      t2, __bss_end__
3:  bgeu    t1, t2, 4f
    sw      zero, 0(t1)
    addi    t1, t1, 4
    j       3b
4:  la      t0, trap
    .option push
    .option arch, +zicsr
    csrw    mtvec, t0
    .option pop
    call    main
    tail    semihost_exit

    .balign 4
trap:
    la      sp, __stack_top__
    la      a0, trap_message
    call    semihost_puts
    li      a0, 1
    tail    semihost_exit

    .section .rodata.trap_message, "a"
trap_message:
    .asciz  "fault: trap\n"
