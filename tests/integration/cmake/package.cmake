# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.13)
project(app C)
# after `cmake --install` of qimu into a prefix on CMAKE_PREFIX_PATH
find_package(qimu 0.1 CONFIG REQUIRED)
add_executable(app main.c)
target_link_libraries(app PRIVATE qimu::qimu)
