#!/usr/bin/env bash
# README command 2: every check CI runs, set-up included.
#   1. ruff (lint and format)      2. pytest over tests/ (but tests/browser)
#   3. nbval over every chapter    4. the book build, warnings as errors
#   5. the built book in Chromium (tests/browser: every page, links, images, a player)
# Each stage prints its wall time; any failure stops the run with its exit code.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${RETARGET_VENV:-$ROOT/.venv}
cd "$ROOT"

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

stage "set-up" bash "$ROOT/scripts/setup.sh" --browser
stage "ruff" "$VENV/bin/ruff" check src tests benchmarks scripts
stage "ruff format" "$VENV/bin/ruff" format --check src tests benchmarks scripts
stage "unit tests" "$VENV/bin/pytest" -q -p no:cacheprovider --ignore=tests/browser tests
mapfile -t chapters < <("$VENV/bin/python" "$ROOT/scripts/chapters.py")
# Chapters whose outputs were stored on another kind of CPU: their float32
# RNN tables can differ in the last digits here (scripts/chapters.py explains).
elsewhere=$("$VENV/bin/python" "$ROOT/scripts/chapters.py" --elsewhere)
if [ -n "$elsewhere" ]; then
    echo "note: stored outputs from another machine; nbval may report last-digit differences"
    echo "      in their RNN results (bash scripts/execute.sh re-executes them here):"
    echo "$elsewhere" | sed 's/^/      /'
fi
stage "nbval (${#chapters[@]} chapters)" env RETARGET_PROFILE=book "$VENV/bin/pytest" -q -p no:cacheprovider \
    --nbval --nbval-current-env --nbval-cell-timeout=900 --junitxml="$ROOT/_build/nbval-junit.xml" \
    --nbval-sanitize-with "$ROOT/tests/nbval_sanitize.cfg" "${chapters[@]}"
stage "book build" "$VENV/bin/jupyter-book" build . --builder html --warningiserror --nitpick --keep-going --quiet
stage "browser" "$VENV/bin/pytest" -q -p no:cacheprovider tests/browser
echo "all checks passed"
