#!/usr/bin/env bash
# Re-execute chapters in place with the `book` profile, storing their outputs
# (what nbval later compares against). No arguments: every chapter of _toc.yml.
#   bash scripts/execute.sh                  # all chapters
#   bash scripts/execute.sh book/data.ipynb  # only the ones named
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
VENV=${RETARGET_VENV:-$ROOT/.venv}
cd "$ROOT"
RETARGET_PROFILE=${RETARGET_PROFILE:-book} "$VENV/bin/python" "$ROOT/scripts/chapters.py" --execute "$@"
