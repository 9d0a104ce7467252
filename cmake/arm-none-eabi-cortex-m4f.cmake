# SPDX-License-Identifier: MIT
# Cortex-M4F, hard float: the flags of the Makefile's cross target cortex-m4f (ARM_FLAGS_* and
# ARM_OPT; make test-cmake builds both ways and requires the same code).
set(QIMU_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
include("${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake")
