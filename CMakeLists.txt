# SPDX-License-Identifier: MIT
# qimu for CMake projects: the static library target qimu::qimu (C99, no heap, no OS).
#   add_subdirectory(path/to/qimu)                           then link qimu::qimu
#   FetchContent_Declare(qimu URL ...) FetchContent_MakeAvailable(qimu)   the same
#   cmake --install, then find_package(qimu CONFIG)           exported target and version file
# Cross builds: -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi-cortex-m4f.cmake (or -m0plus). The
# top-level Makefile stays the project's own driver; both read the sources from lib/sources.txt
# (make test-cmake checks they agree, and builds and uses this file in all the ways above).
cmake_minimum_required(VERSION 3.13)

file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/lib/include/qimu/version.h" qimu_version_line
     REGEX "^#define QIMU_VERSION_STRING \"[0-9.]+\"")
string(REGEX REPLACE ".*\"([0-9.]+)\".*" "\\1" qimu_version "${qimu_version_line}")
project(qimu VERSION ${qimu_version} LANGUAGES C)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(qimu_top_level ON)
else()
  set(qimu_top_level OFF)
endif()
option(QIMU_INSTALL "Install the library, its headers and the CMake package files" ${qimu_top_level})
option(QIMU_STRICT_WARNINGS "Build lib/ with the project's warnings, as errors" OFF)

file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/lib/sources.txt" qimu_sources REGEX "^[^#]")
list(TRANSFORM qimu_sources PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/lib/")

add_library(qimu STATIC ${qimu_sources})
add_library(qimu::qimu ALIAS qimu)
set_target_properties(qimu PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
include(GNUInstallDirs)
target_include_directories(qimu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The float configuration conversion (cf_q30_config.c) calls libm; MSVC has no separate libm.
target_link_libraries(qimu PUBLIC $<$<NOT:$<C_COMPILER_ID:MSVC>>:m>)
if(QIMU_STRICT_WARNINGS)
  # The Makefile's LIB_WARN (make test-cmake compares the two).
  target_compile_options(qimu PRIVATE -pedantic -Wall -Wextra -Werror -Wconversion
    -Wdouble-promotion -Wshadow -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Wundef
    -Wfloat-equal)
endif()

if(QIMU_INSTALL)
  include(CMakePackageConfigHelpers)
  set(qimu_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/qimu")
  install(TARGETS qimu EXPORT qimuTargets ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
  install(DIRECTORY lib/include/qimu DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(EXPORT qimuTargets NAMESPACE qimu:: DESTINATION "${qimu_cmake_dir}")
  configure_package_config_file(cmake/qimuConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/qimuConfig.cmake" INSTALL_DESTINATION "${qimu_cmake_dir}")
  # 0.x: a minor version may break the API, so only the same major.minor is compatible.
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/qimuConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/qimuConfig.cmake"
    "${CMAKE_CURRENT_BINARY_DIR}/qimuConfigVersion.cmake" DESTINATION "${qimu_cmake_dir}")
endif()
