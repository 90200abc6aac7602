#!/usr/bin/env bash
# Retrain every record of the results store from scratch and print a table of
# relative differences against the stored results (scripts/retrain.py; pass
# --sample for the cheapest record of each chapter, as CI does). Run it after
# any change to training code: a difference above the tolerance means the
# change altered results, so bump retarget_lib.experiments.RESULTS_VERSION and
# re-record (bash scripts/execute.sh --record).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
VENV=${RETARGET_VENV:-$ROOT/.venv}
cd "$ROOT"
RETARGET_PROFILE=book exec "$VENV/bin/python" "$ROOT/scripts/retrain.py" "$@"
