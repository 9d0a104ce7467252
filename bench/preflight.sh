#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: preflight.sh NOTES_FILE
# What `make bench` needs, checked all at once before anything is built. Installs nothing.
# Every missing tool is named with its Debian package and with what is then not measured.
#   required (exit 1, after listing all of them): qemu-system-arm, the Arm cross compiler and
#     newlib (nano.specs), the RISC-V cross compiler, picolibc and qemu-system-riscv32, python3,
#     cc;
#   optional (a line "skip <what> <why>" in NOTES_FILE; the bench still reports the rest):
#     valgrind (host instruction counts), arm-none-eabi-g++ and its newlib libstdc++ (VQF and
#     BasicVQF on target, which are C++), a host C++ compiler (VQF on the host), python3-venv
#     (the peers' download and the Python throughput figures).
set -u
notes=$1
mkdir -p "$(dirname "$notes")"
: >"$notes"
missing=0

need() { # COMMAND PACKAGE
  command -v "$1" >/dev/null 2>&1 && return 0
  echo "make bench: MISSING $1 (apt-get install $2): required" >&2
  missing=1
}
optional() { # KEY TEST PACKAGE WHAT
  if eval "$2" >/dev/null 2>&1; then return 0; fi
  echo "make bench: missing $3 (apt-get install $3): $4 not measured" >&2
  echo "skip $1 $3 is missing (apt-get install $3): $4 not measured" >>"$notes"
}

need qemu-system-arm qemu-system-arm
need arm-none-eabi-gcc gcc-arm-none-eabi
need riscv64-unknown-elf-gcc gcc-riscv64-unknown-elf
need qemu-system-riscv32 qemu-system-misc
need python3 python3
need cc gcc
if [ ! -f /usr/lib/picolibc/riscv64-unknown-elf/picolibc.specs ]; then
  echo "make bench: MISSING picolibc for riscv64-unknown-elf (apt-get install picolibc-riscv64-unknown-elf): required" >&2
  missing=1
fi
if command -v arm-none-eabi-gcc >/dev/null 2>&1 &&
   [ ! -f "$(arm-none-eabi-gcc -print-file-name=nano.specs)" ]; then
  echo "make bench: MISSING newlib for arm-none-eabi (apt-get install libnewlib-arm-none-eabi): required" >&2
  missing=1
fi
optional callgrind "command -v valgrind" valgrind "host instructions per update (callgrind)"
optional vqf-target "command -v arm-none-eabi-g++" gcc-arm-none-eabi \
  "VQF and BasicVQF on target (C++)"
optional vqf-target "echo '#include <cmath>' | arm-none-eabi-g++ -mcpu=cortex-m4 -mthumb -x c++ -fsyntax-only -" \
  libstdc++-arm-none-eabi-newlib "VQF and BasicVQF on target (C++ headers of newlib's libstdc++)"
optional vqf-host "command -v g++" g++ "VQF and BasicVQF on the host"
optional venv "python3 -c 'import ensurepip, venv'" python3-venv \
  "the peers' download (pip) and the Python decoder / qimu-replay throughput"
[ "$missing" = 0 ] || { echo "make bench: install the required packages above first" >&2; exit 1; }
exit 0
