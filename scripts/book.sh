#!/usr/bin/env bash
# README command 1: build the HTML book into _build/html from the chapters'
# stored outputs (set-up included). Extra arguments go to `jupyter-book build`.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
VENV=${RETARGET_VENV:-$ROOT/.venv}
cd "$ROOT"
"$VENV/bin/jupyter-book" build . --builder html --warningiserror --nitpick --keep-going "$@"
echo "book: open $ROOT/_build/html/index.html"
