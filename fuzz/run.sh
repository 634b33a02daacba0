#!/usr/bin/env bash
# Fuzz every target for SECONDS each (default 600), two at a time (one per
# core), from the seeds and the corpus kept so far; a crash stops its
# target and leaves the case in fuzz/artifacts/TARGET/. The corpus each run
# grows is merged back into fuzz/corpus/TARGET (what adds coverage). A
# crash found becomes a regression case: move it to fuzz/regressions/TARGET/
# (tests/tests/fuzz_cases.rs runs every one, and the corpus, on each test
# run).
#
#   fuzz/run.sh [SECONDS] [TARGET...]
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`); libFuzzer's flags need a
# nightly compiler, which the stable toolchain stands in for with
# RUSTC_BOOTSTRAP=1.
#
# LHVP_FUZZ_BUILD picks the build: `-O` (the default: optimised, for real
# fuzzing) or `--dev` (unoptimised, much quicker to compile: CI's smoke run,
# which only shows that every target builds and runs its kept cases).
# LHVP_FUZZ_MERGE=0 skips merging what a run found back into the kept
# corpus (CI's smoke run, whose few seconds find nothing worth keeping).
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-600}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(msgs scene_toml robot mesh recording scene_mesh recording_crashed)
fi
export RUSTC_BOOTSTRAP=1
command -v cargo-fuzz > /dev/null || cargo install cargo-fuzz --locked
build="${LHVP_FUZZ_BUILD:--O}"
case "$build" in
    -O | --dev) ;;
    *) echo "LHVP_FUZZ_BUILD must be -O or --dev, not '$build'" >&2; exit 2 ;;
esac
cargo fuzz build "$build"
run() {
    local t="$1"
    mkdir -p "corpus/$t" "artifacts/$t" "regressions/$t" "/tmp/lhvp-fuzz-grow/$t"
    local rc=0
    cargo fuzz run "$build" "$t" "/tmp/lhvp-fuzz-grow/$t" "corpus/$t" "seeds/$t" "regressions/$t" -- \
        -max_total_time="$secs" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 > "/tmp/lhvp-fuzz-$t.log" 2>&1 || rc=$?
    # Keep what the run found that adds coverage: merge it into the kept
    # corpus.
    if [ "${LHVP_FUZZ_MERGE:-1}" != 0 ]; then
        cargo fuzz run "$build" "$t" "corpus/$t" "/tmp/lhvp-fuzz-grow/$t" -- -merge=1 \
            > /dev/null 2>&1 || true
    fi
    echo "$t: exit $rc; $(grep -E 'stat::number_of_executed_units' "/tmp/lhvp-fuzz-$t.log" | tail -1); $(ls "artifacts/$t" | wc -l) crash files"
    return $rc
}
status=0
for ((i = 0; i < ${#targets[@]}; i += 2)); do
    run "${targets[i]}" & a=$!
    if [ $((i + 1)) -lt ${#targets[@]} ]; then
        run "${targets[i+1]}" & b=$!
        wait $b || status=1
    fi
    wait $a || status=1
done
exit $status
