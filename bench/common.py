# SPDX-License-Identifier: MIT
"""What every part of the benchmark shares: the targets, the record format of results.json,
and running a tool (its failure a BenchError)."""
import subprocess

TARGETS = {"cortex-m4f": "mps2-an386", "cortex-m0plus": "microbit", "rv32imc": "virt"}
TARGET_LABEL = {"cortex-m4f": "Cortex-M4F", "cortex-m0plus": "Cortex-M0+", "rv32imc": "RV32IMC",
                "host": "host"}
# qemu for each target, and the binutils prefix of its toolchain.
QEMU = {"cortex-m4f": ["qemu-system-arm", "-M", "mps2-an386"],
        "cortex-m0plus": ["qemu-system-arm", "-M", "microbit"],
        "rv32imc": ["qemu-system-riscv32", "-M", "virt", "-bios", "none"]}
TOOL_PREFIX = {"cortex-m4f": "arm-none-eabi-", "cortex-m0plus": "arm-none-eabi-",
               "rv32imc": "riscv64-unknown-elf-"}
# Targets whose static stack analysis (stack.py) and cycle tables (cycles.py) exist.
ARM_TARGETS = ("cortex-m4f", "cortex-m0plus")
# Float replay on target vs host: the same IEEE single operations in the same order give the
# same bits; libm calls (sinf, expf, atan2f...) may differ by an ulp or two between newlib and
# glibc, which after 512 steps stays far below this bound (about 8 ulp of 1.0).
F32_REPLAY_TOL = 1e-6


class BenchError(Exception):
    pass


# Fields beyond impl/target/mode/metric that tell records of the phase bench apart.
KEY_EXTRA = ("seq", "phase", "contract")


def record_key(r):
    """What identifies a record (or a budget entry) of results.json."""
    return (r["impl"], r["target"], r["mode"], r["metric"]) + tuple(r.get(k) for k in KEY_EXTRA)


def record(records, impl, target, mode, metric, value, **extra):
    r = {"impl": impl, "target": target, "mode": mode, "metric": metric, "value": value}
    r.update(extra)
    records.append(r)


def run(cmd, **kw):
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)
    except FileNotFoundError as e:
        raise BenchError(f"cannot run {cmd[0]}: {e}") from e
    except subprocess.CalledProcessError as e:
        raise BenchError(f"{' '.join(cmd)} failed ({e.returncode}): {e.stderr.strip()[-400:]}")
    except subprocess.TimeoutExpired as e:
        raise BenchError(f"{' '.join(cmd)} timed out after {e.timeout} s") from e
