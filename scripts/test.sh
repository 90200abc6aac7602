#!/usr/bin/env bash
# README command 2: every check CI runs, set-up included.
#   1. ruff (lint and format); mypy over src/, beside
#   2. pytest over tests/ (but tests/browser) on two workers, under coverage, and the
#      core modules' branch coverage against its floor (scripts/core_coverage.py)
#   3. nbval over every chapter, in two lanes side by side: the second runs those
#      showing RNN results (and retarget, which balances the lanes) as another kind
#      of CPU would (scripts/other_machine.py), so that their stored outputs are
#      shown not to hang on the machine that recorded the results store
#   4. the retrain check: the cheapest record of each chapter retrained from scratch
#      and compared with the store (scripts/retrain.py --sample), beside
#   5. the book build, warnings as errors, and Chromium on the built book
#      (tests/browser/test_built_book.py: every page, links, images, a player), then
#   6. Chromium on the chapters with live players, run in JupyterLab
#      (tests/browser/test_lab.py, through bash scripts/lab.sh)
# Everything generated that a chapter or a test reads (sessions, corpora, compiled
# kernels, trained networks) is built in this run, into a cache of its own that
# starts empty (_build/test-cache, as RETARGET_CACHE): only the committed results
# store and downloaded packages carry over, so a warm machine sees what a fresh
# clone sees; and the run fails if it changed a stored chapter or record. Each
# stage prints its wall time; any failure stops the run.
#
#   bash scripts/test.sh --quick   the development loop, not a substitute for the
#      whole command: ruff, mypy, the unit tests not marked slow (each under a
#      second), and nbval over the chapters changed since main (committed or
#      not), on the usual cache
set -euo pipefail
QUICK=0
case "${1:-}" in
    -h|--help)
        echo "usage: bash scripts/test.sh [--quick]"
        sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed -e '$d' -e 's/^# \{0,1\}//'
        exit 0 ;;
    --quick) QUICK=1 ;;
    "") ;;
    *) echo "usage: bash scripts/test.sh [--quick]   (got '$1')" >&2; exit 2 ;;
esac
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${RETARGET_VENV:-$ROOT/.venv}
cd "$ROOT"
# A skipped test fails the run unless tests/conftest.py expects it on this machine.
export RETARGET_NO_SILENT_SKIPS=1

stage() {
    local name=$1; shift
    local t0=$SECONDS
    echo "==> $name"
    local rc=0
    "$@" || rc=$?
    # pytest exits 5 when it collected nothing: that is a failure here.
    if [ "$rc" -eq 5 ]; then echo "!! $name: no tests collected"; exit 5; fi
    if [ "$rc" -ne 0 ]; then echo "!! $name failed (exit $rc)"; exit "$rc"; fi
    echo "<== $name: $((SECONDS - t0)) s"
}

lint() {
    stage "ruff" "$VENV/bin/ruff" check src tests benchmarks scripts
    stage "ruff format" "$VENV/bin/ruff" format --check src tests benchmarks scripts
}
if [ "$QUICK" -eq 1 ]; then
    start=$SECONDS
    stage "set-up" bash "$ROOT/scripts/setup.sh"
    lint
    stage "mypy" "$VENV/bin/mypy" src
    stage "unit tests not marked slow" "$VENV/bin/pytest" -q -p no:cacheprovider -m "not slow" \
        --ignore=tests/browser tests
    mapfile -t changed < <("$VENV/bin/python" "$ROOT/scripts/chapters.py" --changed)
    if [ ${#changed[@]} -gt 0 ]; then
        stage "nbval (${#changed[@]} chapters changed since main)" env RETARGET_PROFILE=book \
            "$VENV/bin/pytest" -q -p no:cacheprovider --nbval --nbval-current-env \
            --nbval-sanitize-with "$ROOT/tests/nbval_sanitize.cfg" "${changed[@]}"
    else
        echo "no chapter changed since main: nbval left out"
    fi
    echo "quick checks passed in $((SECONDS - start)) s (not a substitute for bash scripts/test.sh)"
    exit 0
fi
stored() {  # what git sees of the stored chapters and the results store (nothing outside git)
    git -C "$ROOT" status --porcelain --untracked-files=all -- book results 2>/dev/null || true
}
stored_before=$(stored)
export RETARGET_CACHE="$ROOT/_build/test-cache"
unset RETARGET_KERNELS
rm -rf "$RETARGET_CACHE"
mkdir -p "$RETARGET_CACHE"
stage "set-up" bash "$ROOT/scripts/setup.sh" --browser
lint
# mypy (one core, half a minute from a fresh clone) runs beside the session's build and
# the unit tests; its verdict is a stage of its own after them.
mkdir -p "$ROOT/_build"
"$VENV/bin/mypy" src > "$ROOT/_build/mypy.log" 2>&1 &
mypy_pid=$!
mypy_verdict() { local rc=0; wait "$mypy_pid" || rc=$?; cat "$ROOT/_build/mypy.log"; return "$rc"; }
read -r -a one_thread < <("$VENV/bin/python" "$ROOT/scripts/chapters.py" --one-thread)
# The book's session and its corpus, which the chapters and the tests of the retarget
# command read, are built first (on one core, beside mypy), so that two tests on the
# two workers do not both build them.
stage "the session and its corpus, beside mypy" env "${one_thread[@]}" "$VENV/bin/python" -c \
    "from retarget_lib.corpus import book_data; book_data()"
# Two workers, one thread each (most tests use one core; torch and BLAS would
# otherwise fight over both), each test file on one worker in its order but for
# the tests marked alone, the files with slow tests first (tests/conftest.py).
stage "unit tests, with branch coverage" env "${one_thread[@]}" COVERAGE_FILE="$ROOT/_build/.coverage" \
    "$VENV/bin/pytest" -q -p no:cacheprovider -n 2 --dist loadgroup --no-loadscope-reorder --cov=retarget_lib \
    --cov-branch --cov-report= --ignore=tests/browser --durations=25 \
    --junitxml="$ROOT/_build/unit-junit.xml" tests
stage "mypy, run beside the session and the unit tests" mypy_verdict
stage "core coverage floor" "$VENV/bin/python" "$ROOT/scripts/core_coverage.py" --data "$ROOT/_build/.coverage"
mapfile -t plain < <("$VENV/bin/python" "$ROOT/scripts/chapters.py" --lane 1)
mapfile -t rnn < <("$VENV/bin/python" "$ROOT/scripts/chapters.py" --lane 2)
elsewhere=$("$VENV/bin/python" "$ROOT/scripts/chapters.py" --elsewhere)
if [ -n "$elsewhere" ]; then
    echo "note: stored outputs from another machine (their RNN results come from results/;"
    echo "      what a chapter computes itself in float32 may differ in its last digits):"
    echo "$elsewhere" | sed 's/^/      /'
fi
nbval() {  # nbval REPORT CHAPTER...: under the environment words of the array nbval_env
    local report=$1; shift
    env RETARGET_PROFILE=book "${nbval_env[@]}" "$VENV/bin/pytest" -q -p no:cacheprovider \
        --nbval --nbval-current-env --nbval-cell-timeout=900 --junitxml="$ROOT/_build/$report" \
        --nbval-sanitize-with "$ROOT/tests/nbval_sanitize.cfg" "$@"
}
read -r -a other < <("$VENV/bin/python" "$ROOT/scripts/other_machine.py")
both_nbval() {
    # The two groups run side by side, each on one thread (torch, numpy's BLAS
    # and OSMesa's rasteriser), so that on two cores they share the machine
    # instead of fighting over it; each writes its own log, shown when both
    # are done. The session and its corpus are built first, so that they do
    # not build them twice.
    mkdir -p "$ROOT/_build"
    local plain_rc=0 rnn_rc=0 plain_pid rnn_pid
    nbval_env=("${one_thread[@]}")
    nbval nbval-junit.xml "${plain[@]}" > "$ROOT/_build/nbval.log" 2>&1 &
    plain_pid=$!
    nbval_env=("${one_thread[@]}" "${other[@]}")
    nbval nbval-rnn-junit.xml "${rnn[@]}" > "$ROOT/_build/nbval-rnn.log" 2>&1 &
    rnn_pid=$!
    wait "$plain_pid" || plain_rc=$?
    wait "$rnn_pid" || rnn_rc=$?
    echo "--- ${#plain[@]} chapters:"; cat "$ROOT/_build/nbval.log"
    echo "--- ${#rnn[@]} chapters (RNN results, and chapters.SECOND_LANE), as another machine would (${other[*]}):"
    cat "$ROOT/_build/nbval-rnn.log"
    [ "$plain_rc" -eq 0 ] && [ "$rnn_rc" -eq 0 ]
}
stage "nbval (${#plain[@]} chapters, and ${#rnn[@]} as another machine would)" both_nbval
book_and_its_pages() {
    "$VENV/bin/jupyter-book" build . --builder html --warningiserror --nitpick --keep-going --quiet &&
        "$VENV/bin/pytest" -q -p no:cacheprovider tests/browser/test_built_book.py
}
retrain_beside_the_browsers() {
    # The retrain check (torch, on one thread, about five minutes) beside the book
    # build and the built book's browser test (Sphinx, then Chromium serving and
    # drawing pages, which leave most of a core free), then the chapters in
    # JupyterLab; each writes its own log, shown when all are done.
    local retrain_rc=0 book_rc=0 lab_rc=0 retrain_pid
    env "${one_thread[@]}" "$VENV/bin/python" "$ROOT/scripts/retrain.py" --sample \
        > "$ROOT/_build/retrain.log" 2>&1 &
    retrain_pid=$!
    book_and_its_pages > "$ROOT/_build/book.log" 2>&1 || book_rc=$?
    "$VENV/bin/pytest" -q -p no:cacheprovider tests/browser/test_lab.py \
        > "$ROOT/_build/lab.log" 2>&1 || lab_rc=$?
    wait "$retrain_pid" || retrain_rc=$?
    echo "--- the retrain check:"; cat "$ROOT/_build/retrain.log"
    echo "--- the book build, and its pages in Chromium:"; cat "$ROOT/_build/book.log"
    echo "--- the chapters in JupyterLab, in Chromium:"; cat "$ROOT/_build/lab.log"
    [ "$retrain_rc" -eq 0 ] && [ "$book_rc" -eq 0 ] && [ "$lab_rc" -eq 0 ]
}
stage "retrain check, beside the book build, its pages and the chapters in JupyterLab" \
    retrain_beside_the_browsers
if [ "$(stored)" != "$stored_before" ]; then
    echo "!! the run changed stored outputs (book/ or results/), which it must only compare:"
    diff <(echo "$stored_before") <(stored) || true
    exit 1
fi
echo "all checks passed"
