#!/usr/bin/env bash
# The sanitizer and fuzzing pass (docs/security.md, "Fuzzing and sanitizers"): a clang build
# with AddressSanitizer, UndefinedBehaviorSanitizer (any finding aborts) and libFuzzer
# coverage; the unit tests under the sanitizers; then each parser's fuzzer for
# FUZZ_SECONDS (default 60) from its seed corpus in tests/fuzz/corpus (and its dictionary,
# tests/fuzz/<target>.dict, if there is one), two at a time.
# A finding leaves its input in $BUILD/fuzz-findings and fails the script; add the input to
# the target's corpus folder once fixed, so every later run replays it.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
JOBS=$(nproc)
FUZZERS=(device_frame device_flat grid_message operator_api scenario matpower psse shard_message)
UNIT_TESTS=(core_tests pem_tests grid_tests phasor_tests control_tests sim_tests docs_tests net_tests)

# -O0 by default: the sanitized build of the Beast-heavy files takes half the time of -O1
# (CI builds it on two cores); FUZZ_OPT=-O1 fuzzes about twice as fast for longer runs.
FUZZ_OPT=${FUZZ_OPT:--O0}

echo "== sanitizer build (clang-14, ASan + UBSan + libFuzzer coverage, $FUZZ_OPT) in $BUILD"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=None \
    -DCMAKE_CXX_FLAGS="$FUZZ_OPT" -DPACKETGRID_WERROR=ON -DPACKETGRID_SANITIZE=ON \
    -DPACKETGRID_FUZZ=ON -DPACKETGRID_BUILD_BENCHMARKS=OFF -DPACKETGRID_BUILD_PYTHON=OFF >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target "${UNIT_TESTS[@]}" "${FUZZERS[@]/%/_fuzz}"

echo "== unit tests under the sanitizers"
# detect_leaks: a leak is a finding too. halt_on_error: the first report fails the test.
export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$BUILD" -L unit --output-on-failure -j "$JOBS"

echo "== fuzzing, ${FUZZ_SECONDS} s per target"
findings="$(cd "$BUILD" && pwd)/fuzz-findings"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$findings"
run_fuzzer() {
    local t=$1
    mkdir -p "$work/$t"
    # New inputs go to a scratch corpus; the seeds (and past findings) are read from the tree,
    # with the project's own scenarios and cases as seeds of their readers.
    local seeds=("tests/fuzz/corpus/$t")
    [[ $t == scenario ]] && seeds+=(scenarios)
    [[ $t == matpower ]] && seeds+=(data/cases)
    local dict=()
    [[ -f tests/fuzz/$t.dict ]] && dict=(-dict="tests/fuzz/$t.dict")
    if "$BUILD/bin/${t}_fuzz" "${dict[@]}" -max_total_time="$FUZZ_SECONDS" -rss_limit_mb=2048 \
        -timeout=10 -print_final_stats=1 -artifact_prefix="$findings/${t}-" \
        "$work/$t" "${seeds[@]}" >"$work/$t.log" 2>&1; then
        local done_line
        done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$work/$t.log" | tail -n 1)
        echo "  $t: ${done_line:-done}"
    else
        echo "  $t: FINDING (inputs in $findings)"
        grep -E 'ERROR|runtime error|fuzz property|SUMMARY' "$work/$t.log" | head -n 10 |
            sed 's/^/    /'
        return 1
    fi
}
status=0
for ((i = 0; i < ${#FUZZERS[@]}; i += 2)); do
    pids=()
    for t in "${FUZZERS[@]:i:2}"; do
        run_fuzzer "$t" &
        pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p" || status=1; done
done
exit $status
