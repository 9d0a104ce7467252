#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: cmake_test.sh OUT ARCHIVE REFERENCE_OUTPUT
# CMakeLists.txt used the three ways a CMake project takes a library, each from the release
# archive ARCHIVE (make dist-src), each building tests/integration/filter_run.c as main.c and
# printing what the Makefile's build of it printed (REFERENCE_OUTPUT, compare_runs.py):
#   subdirectory  tests/integration/cmake/subdirectory.cmake, the archive unpacked in third_party/
#   fetchcontent  tests/integration/cmake/fetchcontent.cmake, FetchContent from the archive's path
#   package       cmake --install of the archive into a prefix, then
#                 tests/integration/cmake/package.cmake (find_package(qimu 0.1 CONFIG)); a
#                 request for 0.2 or 1.0 must find nothing (the version file)
# Each way's compile_commands.json of the library is kept in OUT/<way>/ for
# check_cmake_build.py.
set -euo pipefail
out=$(realpath -m "$1") archive=$(realpath "$2") reference=$3
here=tests/integration
cmake_q() { cmake "$@" > "$log" 2>&1 || { cat "$log"; echo "cmake_test: cmake $* failed"; exit 1; }; }

unpack() { mkdir -p "$1" && tar -xzf "$archive" -C "$1" --strip-components=1; }

configure_build_run() { # WAY SOURCE_DIR [cmake options]
  local way=$1 src=$2; shift 2
  log=$out/$way/cmake.log
  cp "$here/cmake/$way.cmake" "$src/CMakeLists.txt"
  cp "$here/filter_run.c" "$src/main.c"
  cmake_q -S "$src" -B "$out/$way/build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON -DQIMU_STRICT_WARNINGS=ON "$@"
  cmake_q --build "$out/$way/build"
  cp "$out/$way/build/compile_commands.json" "$out/$way/"
  "$out/$way/build/app" > "$out/$way/app.out"
  python3 "$here/compare_runs.py" "$reference" "$out/$way/app.out"
}

rm -rf "$out" && mkdir -p "$out"
for way in subdirectory fetchcontent package; do mkdir -p "$out/$way/src"; done

unpack "$out/subdirectory/src/third_party/qimu"
configure_build_run subdirectory "$out/subdirectory/src"

configure_build_run fetchcontent "$out/fetchcontent/src" -DQIMU_ARCHIVE="$archive"

prefix=$out/package/prefix
unpack "$out/package/qimu"
log=$out/package/install.log
cmake_q -S "$out/package/qimu" -B "$out/package/qimu-build" -DQIMU_STRICT_WARNINGS=ON \
    -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
cmake_q --build "$out/package/qimu-build"
cmake_q --install "$out/package/qimu-build"
for f in include/qimu/qimu.h lib/libqimu.a lib/cmake/qimu/qimuConfig.cmake \
         lib/cmake/qimu/qimuConfigVersion.cmake lib/cmake/qimu/qimuTargets.cmake; do
  [ -f "$prefix/$f" ] || { echo "cmake_test: cmake --install wrote no $f"; exit 1; }
done
configure_build_run package "$out/package/src" -DCMAKE_PREFIX_PATH="$prefix"
cp "$out/package/qimu-build/compile_commands.json" "$out/package/"  # the library's, not the app's
for wanted in 0.2 1.0; do
  mkdir -p "$out/package/want-$wanted"
  sed "s/find_package(qimu 0.1 /find_package(qimu $wanted /" "$here/cmake/package.cmake" \
      > "$out/package/want-$wanted/CMakeLists.txt"
  touch "$out/package/want-$wanted/main.c"
  if cmake -S "$out/package/want-$wanted" -B "$out/package/want-$wanted/build" \
         -DCMAKE_PREFIX_PATH="$prefix" > "$out/package/want-$wanted/cmake.log" 2>&1; then
    echo "cmake_test: find_package(qimu $wanted CONFIG) accepted the installed 0.1"; exit 1
  fi
  grep -q "considered but not accepted" "$out/package/want-$wanted/cmake.log" || {
    cat "$out/package/want-$wanted/cmake.log"; echo "cmake_test: refused for another reason"; exit 1; }
done
echo "cmake_test: add_subdirectory, FetchContent and find_package(qimu 0.1 CONFIG) each built and ran the program; find_package refuses 0.2 and 1.0"
