#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: require.sh [--build] COMMAND|pkg:MODULE|file:PATH DEBIAN_PACKAGE
# Exits 0 when the tool is there. Otherwise prints a skip message naming the Debian package and
# exits 77 (skip), or 1 under CI=true, where a skip is a failure. With --build (a build target
# such as make cross, which has nothing to skip to) the message is an error and the status 1.
set -u
build=no
if [ "$1" = --build ]; then build=yes; shift; fi
what=$1 package=$2
case "$what" in
  pkg:*) pkg-config --exists "${what#pkg:}" 2>/dev/null && exit 0 ;;
  file:*) [ -f "${what#file:}" ] && exit 0 ;;
  *) command -v "$what" >/dev/null 2>&1 && exit 0 ;;
esac
if [ $build = yes ]; then
  echo "error: '${what#*:}' is missing: apt-get install $package" >&2
  exit 1
fi
if [ "${CI:-}" = true ]; then
  echo "FAIL: '${what#pkg:}' is missing (Debian package $package); under CI=true a skip is a failure" >&2
  exit 1
fi
echo "SKIP: '${what#pkg:}' is missing: apt-get install $package" >&2
exit 77
