#!/usr/bin/env bash
# Mutation testing of one scope with cargo-mutants (config:
# .cargo/mutants.toml). Results go to target/mutants/<scope>/mutants.out/
# (caught.txt, missed.txt, timeout.txt, unviable.txt, outcomes.json).
#
#   tools/mutants.sh SCOPE [cargo-mutants args...]
#
# SCOPE is one of the scopes below (the files, and the tests that judge
# them), or a path to a source file, whose crate's tests judge it.
#   motion     crates/lhvp-motion/src/**       lhvp-motion's tests
#   validate   crates/lhvp-runtime/src/validate.rs  lhvp-runtime --test validate
#   coverage   crates/lhvp-eval/src/coverage.rs  lhvp-eval --test coverage
#   claims     the claim rules in crates/lhvp-eval/src/report.rs
#                                              lhvp-eval --test experiments
#   executor   crates/lhvp-exec/src/executor.rs  lhvp-exec's tests, and the
#                                              end-to-end patrols (tests/tests/exec.rs)
#   ig         crates/lhvp-plan/src/ig.rs        lhvp-plan's unit tests, and
#                                              tests/tests/plan.rs
#   transit    crates/lhvp-plan/src/transit.rs, and the transit choice and
#              seek_unseen in planner.rs      tests/tests/plan.rs (its tests of
#                                              transit, the lookahead, the seen
#                                              set and determinism)
#   pass       crates/lhvp-exec/src/pass.rs      lhvp-exec --test pass, lhvp-runtime --test alloc
#              (the pass-through in generator.rs: its .rs scope with
#              --re, docs/testing.md)
# Extra arguments go to cargo-mutants (--list to see the mutants only,
# -j 2 for two jobs, --re REGEX for some of them).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo-mutants >/dev/null || {
    echo "cargo-mutants is needed: cargo install --locked cargo-mutants" >&2
    exit 2
}
scope=${1:?usage: tools/mutants.sh SCOPE [cargo-mutants args...]}
shift
args=()
tail=()
baseline=()
case "$scope" in
motion) args=(--file 'crates/lhvp-motion/src/**' --test-package lhvp-motion) ;;
validate) args=(--file crates/lhvp-runtime/src/validate.rs --test-package lhvp-runtime
    --cargo-test-arg=--lib --cargo-test-arg=--test=validate --cargo-test-arg=--test=stamps) ;;
coverage) args=(--file crates/lhvp-eval/src/coverage.rs --test-package lhvp-eval
    --cargo-test-arg=--test=coverage) ;;
claims) args=(--file crates/lhvp-eval/src/report.rs --test-package lhvp-eval
    --cargo-test-arg=--test=experiments
    # The claim rules: report() and its sections (Report's methods), and
    # what it decides with (the selections, Cell, Pick, Param's); not the
    # plots.
    --re 'report\.rs.*(in report\b|Report::|main_weighting|at_default_params|in is\b|Cell::|Pick::|Param::(order|cells|values))')
    # The report's and the claims' tests, not the patrols.
    tail=(-- -- claim report checker) ;;
executor) args=(--file crates/lhvp-exec/src/executor.rs --test-package lhvp-exec
    --test-package lhvp-tests --cargo-test-arg=--test=core --cargo-test-arg=--test=executor
    --cargo-test-arg=--test=exec)
    baseline=(-p lhvp-exec -p lhvp-tests --test core --test executor --test exec) ;;
ig) args=(--file crates/lhvp-plan/src/ig.rs --test-package lhvp-plan --test-package lhvp-tests
    --cargo-test-arg=--lib --cargo-test-arg=--test=plan)
    baseline=(-p lhvp-plan -p lhvp-tests --lib --test plan) ;;
transit) args=(--file crates/lhvp-plan/src/transit.rs --file crates/lhvp-plan/src/planner.rs
    --test-package lhvp-tests --cargo-test-arg=--test=plan
    --re 'transit\.rs|transit_totals|pick_by_totals|toward_unseen|Planner::choose')
    baseline=(-p lhvp-tests --test plan)
    tail=(-- -- transit lookahead seen bit_identical nothing_new greedy_takes) ;;
pass) args=(--file crates/lhvp-exec/src/pass.rs --test-package lhvp-exec --test-package lhvp-runtime
    --cargo-test-arg=--test=pass --cargo-test-arg=--test=alloc)
    baseline=(-p lhvp-exec -p lhvp-runtime --test pass --test alloc) ;;
*.rs)
    [ -f "$scope" ] || { echo "no file $scope" >&2; exit 2; }
    crate=$(cd "$(dirname "$scope")" && cargo metadata --no-deps --format-version 1 |
        python3 -c 'import json,sys,os; m=json.load(sys.stdin); d=os.getcwd()
print(max((p for p in m["packages"] if d.startswith(os.path.dirname(p["manifest_path"]))), key=lambda p: len(p["manifest_path"]))["name"])')
    args=(--file "$scope" --test-package "$crate")
    scope=$(basename "$scope" .rs)
    ;;
*) echo "unknown scope $scope (motion, validate, coverage, claims, executor, ig, transit, pass, or a .rs file)" >&2; exit 2 ;;
esac
mkdir -p "target/mutants/$scope"
if [ ${#baseline[@]} -gt 0 ] && [[ " $* " != *" --list "* ]]; then
    # cargo-mutants (27.1) runs its baseline with the mutated package's
    # tests only, where a test of another package (--test exec) is not
    # found; so the baseline is run here, with every judging package, and
    # the mutants' test timeout set from it (3 x, at least 20 s, as the
    # config's multiplier would).
    t0=$(date +%s)
    cargo test "${baseline[@]}" >"target/mutants/$scope/baseline.log" 2>&1 || {
        echo "the tests fail on the unmutated tree: target/mutants/$scope/baseline.log" >&2
        exit 1
    }
    took=$(( $(date +%s) - t0 ))
    timeout=$(( took * 3 > 20 ? took * 3 : 20 ))
    args+=(--baseline=skip --timeout "$timeout" --build-timeout 600)
fi
exec cargo mutants --workspace --output "target/mutants/$scope" "${args[@]}" "$@" "${tail[@]}"
