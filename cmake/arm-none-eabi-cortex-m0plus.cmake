# SPDX-License-Identifier: MIT
# Cortex-M0+, no FPU: the flags of the Makefile's cross target cortex-m0plus (ARM_FLAGS_* and
# ARM_OPT; make test-cmake builds both ways and requires the same code).
set(QIMU_ARM_CPU_FLAGS "-mcpu=cortex-m0plus -mthumb -mfloat-abi=soft")
include("${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake")
