#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer targets with clang (no CMake) and runs each for a bounded time.
#
#   tests/fuzz/run.sh [SECONDS]      # SECONDS per target, default 60
#
# Targets:
#   fuzz_problem   problem YAML  -> dct_problem_load   (src/problem/*.c base/decimal.c base/utf8.c base/grow.c base/interp.c base/status.c base/fsutil.c (edit.c writes files), libcyaml, yaml-0.1)
#   fuzz_measured  CSV bytes     -> dct_measured_load  (src/diagnose/measured.c measured_sidecar.c base/grow.c base/decimal.c base/utf8.c base/status.c, jansson), fixed valid sidecar
#   fuzz_sidecar   sidecar JSON  -> dct_measured_load  (fuzz_measured.c with -DDCT_FUZZ_SIDECAR), fixed valid CSV
#
# Each target runs on a copy of its seed corpus in a temporary work folder (the
# committed corpora never grow). The script exits non-zero on any crash, leak,
# timeout, out-of-memory or sanitizer report, keeps the work folder with the logs and
# the reproducers (crash-*, leak-*, timeout-*, oom-*) and prints where it is; with no
# finding it removes the folder. The last lines give the executions of each target.
set -euo pipefail

seconds="${1:-60}"
case "$seconds" in
'' | *[!0-9]*)
    echo "usage: $0 [SECONDS]  (a positive whole number of seconds per target)" >&2
    exit 2
    ;;
esac

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cc="${CC:-clang}"
work="$(mktemp -d "${TMPDIR:-/tmp}/dctcal_fuzz.XXXXXX")"
# The targets make their per-process input files under $TMPDIR: inside the work folder.
export TMPDIR="$work/tmp"
mkdir -p "$TMPDIR" "$work/bin" "$work/artifacts"

# Every sanitizer report is fatal (UBSan would otherwise print and go on).
cflags=(-std=c17 -D_POSIX_C_SOURCE=200809L -g -O1 -fno-omit-frame-pointer -ffp-contract=off
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -I"$root/include")
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"

echo "== building in $work/bin with $cc"
# shellcheck disable=SC2046  # pkg-config output is meant to be split into words
"$cc" "${cflags[@]}" -o "$work/bin/fuzz_problem" "$root/tests/fuzz/fuzz_problem.c" "$root"/src/problem/*.c \
    "$root/src/base/decimal.c" "$root/src/base/utf8.c" "$root/src/base/grow.c" "$root/src/base/interp.c" "$root/src/base/status.c" "$root/src/base/fsutil.c" \
    -I"$root/src" $(pkg-config --cflags --libs libcyaml yaml-0.1) -lm
"$cc" "${cflags[@]}" -o "$work/bin/fuzz_measured" "$root/tests/fuzz/fuzz_measured.c" \
    "$root/src/diagnose/measured.c" "$root/src/diagnose/measured_sidecar.c" "$root/src/base/grow.c" "$root/src/base/decimal.c" "$root/src/base/utf8.c" "$root/src/base/status.c" -I"$root/src" $(pkg-config --cflags --libs jansson) -lm
"$cc" "${cflags[@]}" -DDCT_FUZZ_SIDECAR -o "$work/bin/fuzz_sidecar" "$root/tests/fuzz/fuzz_measured.c" \
    "$root/src/diagnose/measured.c" "$root/src/diagnose/measured_sidecar.c" "$root/src/base/grow.c" "$root/src/base/decimal.c" "$root/src/base/utf8.c" "$root/src/base/status.c" -I"$root/src" $(pkg-config --cflags --libs jansson) -lm

failed=0
summary=()

# run_target NAME SEED_FILES...: fuzzes bin/NAME on a copy of the seeds.
run_target() {
    local name="$1"
    shift
    local corpus="$work/corpus_$name" log="$work/$name.log"
    mkdir -p "$corpus"
    cp -- "$@" "$corpus/"
    echo "== $name: ${seconds} s on $(find "$corpus" -type f | wc -l) seeds (log: $log)"
    local rc=0
    "$work/bin/$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$work/artifacts/$name-" "$corpus" >"$log" 2>&1 || rc=$?
    local execs
    execs="$(awk '/stat::number_of_executed_units:/ {n = $2} END {print (n == "" ? "unknown" : n)}' "$log")"
    local finding=""
    if [ "$rc" -ne 0 ]; then
        finding="exit status $rc"
    fi
    if grep -Eq 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: (Address|Leak|Undefined)|ALARM: working on the last Unit|out-of-memory|deadly signal|broken guarantee|malformed message' "$log"; then
        finding="${finding:+$finding, }sanitizer or libFuzzer report"
    fi
    if compgen -G "$work/artifacts/$name-*" >/dev/null; then
        finding="${finding:+$finding, }reproducer $(ls "$work/artifacts/$name-"* | tr '\n' ' ')"
    fi
    if [ -n "$finding" ]; then
        failed=1
        echo "!! $name: FINDING: $finding"
        grep -E -m 20 'ERROR|runtime error|SUMMARY|broken guarantee|malformed message|Test unit written' "$log" || true
        summary+=("$name: executions $execs, FINDING ($finding)")
    else
        summary+=("$name: executions $execs, no finding")
    fi
}

run_target fuzz_problem "$root"/tests/fuzz/corpus_problem/*
run_target fuzz_measured "$root"/tests/fuzz/corpus_measured/*
run_target fuzz_sidecar "$root"/tests/bad_measured/*.json

echo "== summary (${seconds} s per target)"
for line in "${summary[@]}"; do
    echo "$line"
done
if [ "$failed" -ne 0 ]; then
    echo "work folder kept: $work"
    exit 1
fi
rm -rf -- "$work"
