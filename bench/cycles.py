# SPDX-License-Identifier: MIT
"""ESTIMATED cycles from the plugin's per-instruction histogram (insn_count.c hist=1).

Each executed instruction is charged the cycles the processor's Technical Reference Manual
documents for its class, with zero-wait-state memory and no interrupts:

  Cortex-M4 (Arm DDI 0439B, table 3-1 "Cortex-M4 instruction set summary"; FPU: table 7-1):
    data processing 1, MUL 1, MLA/MLS 2, long multiplies 1, SDIV/UDIV 2-12, single load/store
    2 (1 when it pipelines behind another single load/store), LDRD/STRD 3, LDM/STM/PUSH/POP
    1+N, taken branch 1+P and untaken 1, with P the pipeline refill of 1-3 cycles; a load or
    pop into pc adds P as well. IT 0-1 (it can fold). FPU: VADD/VSUB/VMUL/VNMUL/VABS/VNEG/VCMP/
    VCVT/VMOV/VMRS 1, VMLA/VMLS/VNMLA/VNMLS and VFMA/VFMS/VFNMA/VFNMS 3, VDIV/VSQRT 14,
    VLDR/VSTR 2, VLDM/VSTM/VPUSH/VPOP 1+N (N single-precision registers).
    The estimate is a range: the low end takes P=1, every pipelining pair and folded IT, the
    shortest divide; the high end P=3, no pipelining, the longest divide.
  Cortex-M0+ (Arm DDI 0484C, table 3-1 "Cortex-M0+ instruction summary"):
    data processing 1, MULS 1 (the single-cycle multiplier option; 32 with the small one),
    loads and stores 2, LDM/STM/PUSH/POP 1+N, POP with pc 3+N, B<cc> 2 taken / 1 not, B 2, BL 3,
    BX/BLX 2, a write to pc by MOV/ADD 2. No range: the M0+ has no such variation.

Branches are charged as taken as often as the plugin saw the next block start elsewhere. The
microbit machine is a Cortex-M0; its instructions are the M0+'s (ARMv6-M), the timings here are
the M0+'s. Anything not in the tables is charged 1 cycle and listed as unknown. This is an
estimate, not a measurement: real parts add flash wait states, bus contention and interrupts.
"""
import re

CONDS = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt",
         "gt", "le")
COND_BRANCHES = {"b" + c for c in CONDS}
ALU = set("""adc add addw adr and asr bfc bfi bic clz cmn cmp eor lsl lsr mov movt movw mvn neg orn
orr qadd qsub rbit rev rev16 revsh ror rrx rsb sbc sbfx sel ssat sub sxtab sxtah sxtb sxth teq
tst ubfx uxtab uxtah uxtb uxth usat nop subw""".split())
MUL1 = {"mul", "smull", "umull", "smlal", "umlal", "smmul", "smulbb", "smulbt", "smultb",
        "smultt", "smulwb", "smulwt"}
MUL2 = {"mla", "mls", "smmla", "smmls", "smlabb", "smlabt", "smlatb", "smlatt"}
LOADSTORE = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrex", "ldrt", "str", "strb", "strh",
             "strex", "strt"}
MULTI = {"ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "push", "pop"}
FP1 = {"vadd", "vsub", "vmul", "vnmul", "vabs", "vneg", "vcmp", "vcmpe", "vcvt", "vcvtr", "vmov",
       "vmrs", "vmsr"}
FP3 = {"vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"}
FP14 = {"vdiv", "vsqrt"}
FPMULTI = {"vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb", "vpush", "vpop"}
REG = re.compile(r"\b([rsd])(\d+)\b|\b(sb|sl|fp|ip|sp|lr|pc)\b")
SETS_FLAGS = re.compile(r"^(.*[a-z])s$")


def base_mnemonic(mnemonic):
    """'ldr.w' -> 'ldr', 'vmul.f32' -> 'vmul', 'adds' -> 'add', 'itete' -> 'it'."""
    m = mnemonic.split(".")[0]
    if m.startswith("it") and set(m[2:]) <= {"t", "e"}:
        return "it"
    known = ALU | MUL1 | MUL2 | LOADSTORE | MULTI | FP1 | FP3 | FP14 | FPMULTI | COND_BRANCHES | \
        {"b", "bl", "blx", "bx", "cbz", "cbnz", "ldrd", "strd", "sdiv", "udiv", "tbb", "tbh",
         "muls", "vldr", "vstr"}
    if m in known:
        return m
    s = SETS_FLAGS.match(m)
    if s and s.group(1) in known:
        return s.group(1)
    return m


def reg_count(operands):
    """Registers in a {list}, in 32-bit words (a d register is two)."""
    inside = operands[operands.find("{") + 1:operands.find("}")] if "{" in operands else ""
    words = 0
    for part in inside.split(","):
        part = part.strip()
        m = re.match(r"([rsd])(\d+)-[rsd](\d+)$", part)
        if m:
            n = int(m.group(3)) - int(m.group(2)) + 1
            words += 2 * n if m.group(1) == "d" else n
        elif part:
            words += 2 if part.startswith("d") else 1
    return words


def writes_pc(base, operands):
    ops = operands.replace(" ", "")
    if base in MULTI:
        return base in ("pop", "ldm", "ldmia", "ldmdb") and "pc" in ops.split("{", 1)[-1]
    return ops.startswith("pc,")


class Model:
    """Cycles of one region: (low, high) for the M4, (n, n) for the M0+."""

    def __init__(self, core):
        if core not in ("cortex-m4", "cortex-m0plus"):
            raise ValueError(core)
        self.core = core
        self.unknown = {}

    def cost(self, disas, count, taken, pipelined):
        """(low, high) cycles of `count` executions, `taken` of them leaving the block."""
        mnemonic, _, operands = disas.partition(" ")
        b = base_mnemonic(mnemonic)
        if self.core == "cortex-m0plus":
            c = self._m0(b, operands, count, taken)
            return c, c
        return self._m4(b, operands, count, taken, pipelined)

    def _unknown(self, b, count):
        self.unknown[b] = self.unknown.get(b, 0) + count
        return count

    def _m0(self, b, ops, n, taken):
        if b in COND_BRANCHES:
            return n + taken  # 2 taken, 1 not
        if b == "b" or b in ("bx", "blx"):
            return 2 * n
        if b == "bl":
            return 3 * n
        if b in MULTI:
            return n * (1 + reg_count(ops) + (2 if writes_pc(b, ops) else 0))
        if b in LOADSTORE:
            return 2 * n
        if b in ALU or b in ("mul", "muls"):
            return n * (2 if writes_pc(b, ops) else 1)
        return self._unknown(b, n)

    def _m4(self, b, ops, n, taken, pipelined):
        lo_p, hi_p = 1, 3
        if b in COND_BRANCHES or b in ("cbz", "cbnz"):
            return n + lo_p * taken, n + hi_p * taken
        if b in ("b", "bl", "bx", "blx"):
            return n * (1 + lo_p), n * (1 + hi_p)
        if b in ("tbb", "tbh"):
            return n * (2 + lo_p), n * (2 + hi_p)
        if b == "it":
            return 0, n
        if b in MULTI:
            k = 1 + reg_count(ops)
            return (n * (k + lo_p), n * (k + hi_p)) if writes_pc(b, ops) else (n * k, n * k)
        if b in LOADSTORE:
            if writes_pc(b, ops):
                return n * (2 + lo_p), n * (2 + hi_p)
            return (n if pipelined else 2 * n), 2 * n
        if b in ("ldrd", "strd"):
            return 3 * n, 3 * n
        if b in ("sdiv", "udiv"):
            return 2 * n, 12 * n
        if b in ALU or b in MUL1:
            if writes_pc(b, ops):
                return n * (1 + lo_p), n * (1 + hi_p)
            return n, n
        if b in MUL2:
            return 2 * n, 2 * n
        if b in FP1:
            # VMOV between two core registers and a d register (or two s) takes 2
            two = b == "vmov" and ops.count("r") >= 2 and "," in ops and \
                len([x for x in ops.split(",") if x.strip().startswith("r")]) == 2
            return (2 * n, 2 * n) if two else (n, n)
        if b in FP3:
            return 3 * n, 3 * n
        if b in FP14:
            return 14 * n, 14 * n
        if b in ("vldr", "vstr"):
            return 2 * n, 2 * n
        if b in FPMULTI:
            k = 1 + reg_count(ops)
            return n * k, n * k
        c = self._unknown(b, n)
        return c, c


def region_cycles(core, sites):
    """sites: list of (pc, count, taken, size, disas) of one region -> ((low, high), unknown)."""
    model = Model(core)
    single = {}
    for pc, _, _, size, disas in sites:
        b = base_mnemonic(disas.split(" ", 1)[0])
        single[pc] = (size, b in LOADSTORE and not writes_pc(b, disas.partition(" ")[2]))
    lo = hi = 0
    for pc, count, taken, size, disas in sites:
        # pipelines when the instruction right before it (in memory) is a single load/store;
        # an optimistic reading for the low end, since a branch may also lead here.
        prev = next((single[p] for p in (pc - 2, pc - 4) if p in single and
                     single[p][0] == pc - p), (0, False))
        a, b = model.cost(disas, count, taken, prev[1])
        lo += a
        hi += b
    return (lo, hi), model.unknown
