#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: run_groups.sh LOG_DIR GROUP...      (MAKE names the make to call, default make)
# `make test`: runs `$MAKE GROUP` for every group in turn, whatever the earlier ones did; each
# group's output goes to the terminal and to LOG_DIR/GROUP.log. Then prints one line per group
# (passed, FAILED or skipped, and its time) and the end of each failed group's log, and exits 1
# if any group failed. A group counts as skipped when it passed but printed a "SKIP:" line
# (tests/tools/require.sh: a tool is missing; under CI=true that is a failure instead).
set -u
log_dir=$1
shift
make=${MAKE:-make}
mkdir -p "$log_dir"
names=() results=() times=()
seconds() { printf '%d.%d' $(($1 / 1000)) $(($1 % 1000 / 100)); }
now_ms() { local t=${EPOCHREALTIME//[.,]/}; echo $((10#$t / 1000)); }
start_all=$(now_ms)
for group in "$@"; do
  log=$log_dir/$group.log
  echo "==== make $group"
  start=$(now_ms)
  $make --no-print-directory "$group" </dev/null 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  elapsed=$(($(now_ms) - start))
  if [ "$rc" != 0 ]; then
    result=FAILED
  elif grep -q '^SKIP: ' "$log"; then
    result=skipped
  else
    result=passed
  fi
  names+=("$group") results+=("$result") times+=("$(seconds "$elapsed")")
  echo "==== make $group: $result (${times[-1]} s)"
done

failed=0 skipped=0
echo
echo "make test: summary ($(seconds $(($(now_ms) - start_all))) s in all)"
for i in "${!names[@]}"; do
  printf '  %-8s %7s s  %s\n' "${results[$i]}" "${times[$i]}" "${names[$i]}"
  case ${results[$i]} in
    FAILED) failed=$((failed + 1)) ;;
    skipped) skipped=$((skipped + 1)) ;;
  esac
done
for i in "${!names[@]}"; do
  log=$log_dir/${names[$i]}.log
  case ${results[$i]} in
    FAILED)
      echo
      echo "---- ${names[$i]} FAILED; the end of $log:"
      tail -n 20 "$log" ;;
    skipped)
      echo
      echo "---- ${names[$i]} skipped parts:"
      grep '^SKIP: ' "$log" ;;
  esac
done
echo
passed=$((${#names[@]} - failed - skipped))
if [ "$failed" != 0 ]; then
  echo "make test: $failed of ${#names[@]} groups FAILED ($passed passed, $skipped skipped)"
  exit 1
fi
echo "make test: all ${#names[@]} groups passed ($skipped of them skipped parts)"
