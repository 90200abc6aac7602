#!/usr/bin/env bash
# Open the book's chapters in JupyterLab, the students' route.
#
#   bash scripts/lab.sh [JUPYTER-LAB OPTIONS ...]     e.g. --no-browser, --ip=0.0.0.0
#
# 1. The set-up (scripts/setup.sh, idempotent): the virtual environment with
#    JupyterLab and the library, and the stored chapters trusted, so that their
#    static players play as soon as a chapter opens.
# 2. JupyterLab on a free local port (RETARGET_LAB_PORT picks one), with the
#    repository as its root and a fresh token; as root it adds --allow-root.
#    The first line it prints is the address to open.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
VENV=${RETARGET_VENV:-$ROOT/.venv}

PORT=${RETARGET_LAB_PORT:-$("$VENV/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')}
TOKEN=$("$VENV/bin/python" -c 'import secrets; print(secrets.token_hex(24))')
extra=()
[ "$(id -u)" -eq 0 ] && extra+=(--allow-root)

echo "[lab] JupyterLab on the book: http://127.0.0.1:$PORT/lab/tree/book/intro.ipynb?token=$TOKEN"
exec "$VENV/bin/jupyter" lab --ServerApp.root_dir="$ROOT" --ServerApp.port="$PORT" \
    --ServerApp.port_retries=0 --ServerApp.ip=127.0.0.1 --IdentityProvider.token="$TOKEN" \
    "${extra[@]}" "$@"
