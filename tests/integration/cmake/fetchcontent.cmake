# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.14)
project(app C)
include(FetchContent)
# QIMU_ARCHIVE: a qimu release archive, a URL or a local path (make dist-src makes one)
FetchContent_Declare(qimu URL "${QIMU_ARCHIVE}")
FetchContent_MakeAvailable(qimu)
add_executable(app main.c)
target_link_libraries(app PRIVATE qimu::qimu)
