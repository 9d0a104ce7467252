# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.13)
project(app C)
add_subdirectory(third_party/qimu)   # the qimu source tree (a release archive, unpacked)
add_executable(app main.c)
target_link_libraries(app PRIVATE qimu::qimu)
