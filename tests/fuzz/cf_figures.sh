#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: cf_figures.sh FUZZ_CF_BIN RUN_DIR TIMEOUT_S -- the figures of one fork-mode run of the
# filter fuzzer (RUN_DIR/fuzz.log, RUN_DIR/artifacts, RUN_DIR/seeds): inputs executed, failing
# inputs and hangs, every failing input replayed once with the checks it failed counted by kind,
# and every seed replayed (fork mode drops a failing seed without a word).
# Exit status 1 when any input failed or hung.
set -u
bin=$1 dir=$2 timeout_s=$3
checks() {
    sed -nE -e 's/^fuzz_cf: FAIL (.*) at sample [^;]*; ([a-z ]*),.*/\1, \2/p' \
        -e 's/^.*\/([a-z0-9_]+\.[ch]:[0-9]+):[0-9]+: runtime error: [-+.e0-9]+ (is outside.*)$/\1: a value \2/p' \
        -e 's/^.*\/([a-z0-9_]+\.[ch]:[0-9]+):[0-9]+: (runtime error: .*)$/\1: \2/p' \
        -e 's/^.*ERROR: libFuzzer: (timeout) .*/hang (\1)/p' | sort -u | paste -sd ';' -
}
log=$dir/fuzz.log
last=$(grep -E '^#[0-9]+: ' "$log" | tail -n 1)
execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
counts=$(sed -nE 's#.*oom/timeout/crash: ([0-9]+)/([0-9]+)/([0-9]+).*#\1 \2 \3#p' <<<"$last")
read -r ooms hangs crashes <<<"${counts:-0 0 0}"
echo "fuzz_cf: ${execs:-0} inputs executed, ${crashes} failing, ${hangs} hangs (over ${timeout_s} s), ${ooms} out of memory"
shopt -s nullglob
fails=("$dir"/artifacts/crash-*)
if ((${#fails[@]})); then
    for f in "${fails[@]}"; do
        timeout $((2 * timeout_s)) "$bin" "$f" 2>&1 |
            checks | tr ';' '\n'
    done | sort | uniq -c | sed 's/^/fuzz_cf: failing inputs by check: /'
    echo "fuzz_cf: replay one with: $bin ${fails[0]}"
fi
seed_bad=0
for f in "$dir"/seeds/*; do
    out=$(timeout $((2 * timeout_s)) "$bin" -timeout="$timeout_s" "$f" 2>&1)
    rc=$?
    what=$(checks <<<"$out")
    ((rc == 124)) && what="hang (killed after $((2 * timeout_s)) s)"
    if ((rc != 0)); then
        seed_bad=1
        echo "fuzz_cf: seed ${f##*/}: ${what:-exit status $rc}"
    fi
done
tos=("$dir"/artifacts/timeout-*)
if ((${#tos[@]})); then
    echo "fuzz_cf: a hang: $bin -timeout=$timeout_s ${tos[0]}"
fi
((crashes == 0 && hangs == 0 && ${#fails[@]} == 0 && ${#tos[@]} == 0 && seed_bad == 0))
