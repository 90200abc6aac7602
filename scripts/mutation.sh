#!/usr/bin/env bash
# Mutation testing of the core modules (issue 23); not part of the test command.
#   bash scripts/mutation.sh [MODULE ...] [--jobs N] [--report-only]
# Runs after the README's set-up (it needs .venv); installs the pinned mutmut
# itself, runs it per module in _build/mutation/ and writes tests/mutation/report.md.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${RETARGET_VENV:-$ROOT/.venv}
if [ ! -x "$VENV/bin/python" ]; then
    echo "no $VENV: run the README's set-up first (bash scripts/setup.sh)" >&2
    exit 1
fi
exec "$VENV/bin/python" "$ROOT/scripts/mutation.py" "$@"
