# SPDX-License-Identifier: MIT
# What the two arm-none-eabi toolchain files share (they set QIMU_ARM_CPU_FLAGS first): bare
# metal, so CMake's compiler checks build a static library instead of linking a program.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_AR arm-none-eabi-ar CACHE FILEPATH "archiver")
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(CMAKE_C_FLAGS_INIT "${QIMU_ARM_CPU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${QIMU_ARM_CPU_FLAGS}")
# The Makefile's ARM_OPT, whatever the build type (in place of CMake's -O3 -DNDEBUG and such).
foreach(config RELEASE MINSIZEREL RELWITHDEBINFO DEBUG)
  set(CMAKE_C_FLAGS_${config} "-O2 -ffunction-sections -fdata-sections" CACHE STRING
      "C flags of the ${config} build type: the Makefile's ARM_OPT")
endforeach()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type")
endif()
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
