#!/usr/bin/env bash
# Set-up shared by the README's two commands (scripts/book.sh, scripts/test.sh).
# Idempotent: a second run with an unchanged pyproject.toml does nothing but checks.
#
#  1. Python 3.11 (3.12 also works) and a virtual environment in .venv
#     (RETARGET_VENV overrides the place). On Debian, python3-venv is installed
#     through apt when the venv module is missing and apt can run.
#  2. The packages of requirements.lock, at exactly its versions (scripts/lock.py
#     makes it from pyproject.toml's ranges and checks the installed versions
#     against it), and the library installed editable.
#  3. pyrender with --no-deps. Its only release (0.1.45) pins PyOpenGL==3.1.0,
#     which lacks OSMesaCreateContextAttribs, so OSMesa contexts fail; pip cannot
#     override a dependency's pin, so pyrender goes in without its dependencies
#     and pyproject.toml lists what it really needs (PyOpenGL 3.1.10, which
#     renders through both OSMesa and EGL). numpy 2 removed np.infty, which
#     pyrender still uses; retarget_lib.render restores the alias before import.
#  4. Debian's libosmesa6 (software OpenGL without a display), and libgl1 and
#     libglu1-mesa (which pyrender's import needs through pyglet), through apt
#     when missing; where apt cannot run, a message says what to install and
#     rendering falls back to EGL on Mesa (llvmpipe) if that is present.
#  5. A C compiler for the LSTM kernel (Debian's gcc through apt when none is
#     found; without one, training falls back to slower torch operations).
#  6. Smoke tests: one frame rendered offscreen (saying which platform did it),
#     and which LSTM kernel runs ("c" compiled, or "torch"). Then the stored
#     chapters are trusted (jupyter trust), so that JupyterLab runs their static
#     players' scripts as soon as a chapter opens, before anything runs. Trust
#     is kept per user and per notebook content, so it is given at every run
#     (a re-executed chapter is new content).
#  7. With --browser (scripts/test.sh passes it): Debian's chromium, which the
#     browser test drives through Playwright, installed through apt when missing;
#     and, where npm is found, the Khronos glTF validator (into .venv/node) that
#     the tests of the retarget command run on the .glb files it writes, and
#     actionlint's WebAssembly build, which checks .github/workflows.
set -euo pipefail
BROWSER=0
[ "${1:-}" = "--browser" ] && BROWSER=1

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${RETARGET_VENV:-$ROOT/.venv}
STAMP=$VENV/.retarget-setup-stamp

say() { printf '[setup] %s\n' "$*" >&2; }

as_root() {
    # Run a command as root: directly when we are root, through sudo without a
    # password prompt otherwise. Returns 1 when neither is possible.
    if [ "$(id -u)" -eq 0 ]; then "$@"
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo "$@"
    else return 1
    fi
}

APT_UPDATED=0
apt_install() {
    command -v apt-get >/dev/null 2>&1 || return 1
    if [ "$APT_UPDATED" -eq 0 ]; then
        as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null || return 1
        APT_UPDATED=1
    fi
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

find_python() {
    for cand in ${PYTHON:-} python3.11 python3.12 python3; do
        if command -v "$cand" >/dev/null 2>&1 &&
            "$cand" -c 'import sys; sys.exit(not ((3, 11) <= sys.version_info[:2] <= (3, 12)))' 2>/dev/null; then
            echo "$cand"; return 0
        fi
    done
    return 1
}

have_lib() { ldconfig -p 2>/dev/null | grep -q "$1" || [ -n "$(find /usr/lib /usr/local/lib /lib -name "$1*" -print -quit 2>/dev/null)" ]; }

# --- 1. Python and the virtual environment ---------------------------------
if [ ! -x "$VENV/bin/python" ]; then
    PY=$(find_python) || { say "Python 3.11 or 3.12 is needed (Debian 12: apt-get install python3)"; exit 1; }
    if ! "$PY" -c 'import ensurepip, venv' 2>/dev/null; then
        say "the venv module is missing; installing Debian's python3-venv"
        apt_install python3-venv || { say "cannot run apt; install python3-venv by hand"; exit 1; }
    fi
    say "creating $VENV with $PY"
    "$PY" -m venv "$VENV"
fi

# --- 2 and 3. Packages ------------------------------------------------------
LOCK=$ROOT/requirements.lock
want=$(cat "$ROOT/pyproject.toml" "$LOCK" "$ROOT/scripts/setup.sh" | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
    say "installing the locked packages into $VENV (a few minutes the first time)"
    "$VENV/bin/python" -m pip install -q "$(grep -m1 '^pip==' "$LOCK")"
    "$VENV/bin/python" -m pip install -q -r "$LOCK"
    "$VENV/bin/python" -m pip install -q --no-deps -e "$ROOT"
    nodeps=$("$VENV/bin/python" - "$ROOT/pyproject.toml" <<'PY'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    print(" ".join(tomllib.load(f)["tool"]["retarget_lib"]["install-without-deps"]))
PY
)
    # shellcheck disable=SC2086
    "$VENV/bin/python" -m pip install -q --no-deps $nodeps
    # pip check flags the PyOpenGL pin that step 3 deliberately ignores; show anything else.
    problems=$("$VENV/bin/python" -m pip check 2>&1 | grep -v -i -e '^pyrender .*pyopengl' -e '^No broken' || true)
    [ -z "$problems" ] || say "pip check: $problems"
    "$VENV/bin/python" "$ROOT/scripts/lock.py" --installed || exit 1
    echo "$want" >"$STAMP"
fi

# --- 4. OSMesa and the GL libraries pyrender's import needs ------------------
# pyrender imports pyglet (for its viewer), and pyglet loads libGL and libGLU
# at import time even when only offscreen rendering is used.
missing=()
have_lib libOSMesa.so || missing+=(libosmesa6)
have_lib libGL.so.1 || missing+=(libgl1)
have_lib libGLU.so.1 || missing+=(libglu1-mesa)
if [ ${#missing[@]} -gt 0 ]; then
    say "missing system libraries; installing Debian's ${missing[*]}"
    if ! apt_install "${missing[@]}"; then
        say "could not run apt-get as root: install them with 'sudo apt-get install ${missing[*]}'."
        say "Without libosmesa6 rendering tries EGL on Mesa (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)."
    fi
fi

# --- 5. A C compiler for the LSTM kernel (retarget_lib/rnn/kernel.py) ----------
# Without one, training runs the same formulas as torch operations, more slowly
# and rounded differently, so the chapters' stored digits would not all match.
if [ -z "${CC:-}" ] && ! command -v cc >/dev/null 2>&1 && ! command -v gcc >/dev/null 2>&1; then
    say "no C compiler; installing Debian's gcc for the LSTM kernel"
    apt_install gcc libc6-dev || say "could not run apt-get as root: install gcc (sudo apt-get install gcc). Until then the LSTM runs as torch operations and the test command skips the compiled kernel's tests, by name (tests/conftest.py)"
fi

# --- 6. Smoke tests: the renderer, and which LSTM kernel runs ------------------
"$VENV/bin/python" -m retarget_lib.render --check >&2
"$VENV/bin/python" -c 'from retarget_lib.rnn import kernel; print(f"[setup] LSTM steps: {kernel.name()}")' >&2
"$VENV/bin/jupyter" trust "$ROOT"/book/*.ipynb >/dev/null

# --- 7. Chromium for the browser test, and the Khronos glTF validator ------------
if [ "$BROWSER" -eq 1 ] && [ -z "${RETARGET_CHROMIUM:-}" ] && ! command -v chromium >/dev/null 2>&1; then
    say "installing Debian's chromium for the browser test (tests/browser)"
    apt_install chromium || say "could not run apt-get as root: install chromium (sudo apt-get install chromium) or set RETARGET_CHROMIUM"
fi
if [ "$BROWSER" -eq 1 ] && [ ! -f "$VENV/node/node_modules/gltf-validator/package.json" ]; then
    if command -v npm >/dev/null 2>&1; then
        say "installing the Khronos glTF validator from npm for the tests of the retarget command"
        timeout 300 npm install --silent --no-audit --no-fund --prefix "$VENV/node" gltf-validator@2.0.0-dev.3.10 >/dev/null 2>&1 \
            || say "npm could not install gltf-validator; the .glb tests check with pygltflib and trimesh only"
    else
        say "no npm: the .glb tests check with pygltflib and trimesh only (Debian: apt-get install npm)"
    fi
fi
if [ "$BROWSER" -eq 1 ] && [ ! -f "$VENV/node/node_modules/actionlint/package.json" ]; then
    if command -v npm >/dev/null 2>&1; then
        say "installing actionlint (its WebAssembly build) from npm for the test of the workflows"
        timeout 300 npm install --silent --no-audit --no-fund --prefix "$VENV/node" actionlint@2.0.6 >/dev/null 2>&1 \
            || say "npm could not install actionlint; the workflows are checked for their structure only"
    else
        say "no npm: the workflows are checked for their structure only (Debian: apt-get install npm)"
    fi
fi
