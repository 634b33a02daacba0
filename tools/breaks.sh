#!/usr/bin/env bash
# The deliberate breaks of docs/testing.md: each patch in tools/breaks/
# breaks the behaviour a test is named for, and that test must fail with
# it applied. Each is applied in a scratch worktree of HEAD (the build
# shares this tree's target/ for the dependencies), its test run, and the
# outcome printed: `caught` (the test failed) or `MISSED` (it passed: the
# test proves nothing about that break). Exit 1 when any is missed.
#
#   tools/breaks.sh [--at REV] [NAME...]     (default: every patch, at HEAD)
#
# With --at REV the tests of REV are run instead (the patches touch only
# code, not tests): on the commit before the tests were mended, a break
# that passes shows the gap the mend closed.
set -uo pipefail
cd "$(dirname "$0")/.."
root=$PWD
rev=HEAD
if [ "${1:-}" = "--at" ]; then
    rev=${2:?--at REV}
    shift 2
fi
tree=$root/target/breaks/tree
rm -rf "$tree"
git worktree prune
git worktree add --detach -q "$tree" "$rev" || exit 2
trap 'git -C "$root" worktree remove --force "$tree" >/dev/null 2>&1' EXIT
names=("$@")
[ ${#names[@]} -eq 0 ] && names=($(ls tools/breaks/*.patch | xargs -n1 basename | sed 's/\.patch$//'))
missed=0
for n in "${names[@]}"; do
    p=$root/tools/breaks/$n.patch
    [ -f "$p" ] || { echo "no patch $n"; exit 2; }
    test=$(sed -n 's/^# test: //p' "$p")
    git -C "$tree" checkout -q -- .
    git -C "$tree" apply "$p" || { echo "$n: does not apply"; missed=1; continue; }
    log=$root/target/breaks/$n.log
    start=$SECONDS
    # A break that does not build proves nothing about the test.
    if ! (cd "$tree" && CARGO_TARGET_DIR=$root/target ${test/cargo test/cargo test --no-run}) >"$log" 2>&1; then
        echo "$n: DOES NOT BUILD (see $log)"
        missed=1
        continue
    fi
    (cd "$tree" && CARGO_TARGET_DIR=$root/target LHVP_REQUIRE_ALL_TESTS=${LHVP_REQUIRE_ALL_TESTS:-0} $test) >>"$log" 2>&1
    rc=$?
    why=$(grep -m1 -A1 "panicked at" "$log" | tail -1 | cut -c1-160)
    if [ $rc -ne 0 ]; then
        echo "$n: caught in $((SECONDS - start)) s by \`$test\`: $why"
    else
        echo "$n: MISSED: \`$test\` passed with the break"
        missed=1
    fi
done
git -C "$tree" checkout -q -- .
exit $missed
