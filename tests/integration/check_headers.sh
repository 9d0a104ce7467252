#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: check_headers.sh [INCLUDE_DIR]   (default lib/include/qimu)
# Fails, naming each problem, when a public header lacks its extern "C" guard (an
# `#ifdef __cplusplus` / `extern "C" {` opening and a `}` closing inside `#ifdef __cplusplus`)
# or when the umbrella qimu.h does not include it. --self-test runs it on broken copies first.
set -u
if [ "${1:-}" = --self-test ]; then
  dir=$(mktemp -d) && trap 'rm -rf "$dir"' EXIT
  mkdir "$dir/ok" && cp lib/include/qimu/*.h "$dir/ok/"
  "$0" "$dir/ok" >/dev/null || { echo "check_headers self-test: the real headers fail"; exit 1; }
  cp -r "$dir/ok" "$dir/unguarded"
  printf '#ifndef X_H\n#define X_H\nvoid qimu_new(void);\n#endif\n' > "$dir/unguarded/new.h"
  echo '#include "qimu/new.h"' >> "$dir/unguarded/qimu.h"
  cp -r "$dir/ok" "$dir/missing"
  printf '#ifdef __cplusplus\nextern "C" {\n#endif\n#ifdef __cplusplus\n}\n#endif\n' > "$dir/missing/new.h"
  for broken in unguarded missing; do
    if "$0" "$dir/$broken" >/dev/null 2>&1; then
      echo "check_headers self-test: a $broken header passed"; exit 1
    fi
  done
  echo "check_headers self-test: an unguarded header and one missing from qimu.h both fail"
  exec "$0"
fi
inc=${1:-lib/include/qimu}
bad=0 n=0
for h in "$inc"/*.h; do
  name=$(basename "$h")
  [ "$name" = qimu.h ] && continue
  n=$((n + 1))
  # the opening: #ifdef __cplusplus, then extern "C" { on the next line; the closing: } alone
  # on the line after another #ifdef __cplusplus
  if ! awk '/^#ifdef __cplusplus$/ { getline l; if (l == "extern \"C\" {") o = 1; else if (l == "}") c = 1 }
            END { exit !(o && c) }' "$h"; then
    echo "check_headers: $h has no extern \"C\" guard (#ifdef __cplusplus / extern \"C\" { ... })"
    bad=1
  fi
  if ! grep -q "^#include \"qimu/$name\"" "$inc/qimu.h"; then
    echo "check_headers: $inc/qimu.h does not include qimu/$name"
    bad=1
  fi
done
[ $bad = 0 ] && echo "check_headers: $n headers, each guarded and included by qimu.h"
exit $bad
