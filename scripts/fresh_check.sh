#!/usr/bin/env bash
# The fresh-clone check: what CI and a new user see, run on this machine.
#   bash scripts/fresh_check.sh          # clone HEAD, run .ci/run there, print each stage's time
#   bash scripts/fresh_check.sh --keep   # ... and keep the clone and its log
# It clones the committed HEAD of this checkout (uncommitted changes are not in
# it) into a new temporary folder, with a virtual environment and a cache of its
# own (RETARGET_CACHE, RETARGET_VENV and RETARGET_RESULTS are cleared), and runs
# `CI=true bash .ci/run` there, as CI does. Packages that pip and apt downloaded
# before are reused; nothing else is. It ends with the commit, the exit status,
# the whole time and each stage's, and exits with the run's status.
set -euo pipefail
case "${1:-}" in
    -h|--help) echo "usage: bash scripts/fresh_check.sh [--keep]"; sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed -e '$d' -e 's/^# \{0,1\}//'; exit 0 ;;
    --keep|"") ;;
    *) echo "usage: bash scripts/fresh_check.sh [--keep]   (got '$1')" >&2; exit 2 ;;
esac
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -n "$(git -C "$ROOT" status --porcelain --untracked-files=no)" ]; then
    echo "note: this checkout has uncommitted changes; the check runs the committed HEAD"
fi
WORK=$(mktemp -d "${TMPDIR:-/tmp}/retarget-fresh.XXXXXX")
[ "${1:-}" = "--keep" ] || trap 'rm -rf "$WORK"' EXIT
git clone -q "$ROOT" "$WORK/clone"
commit=$(git -C "$WORK/clone" log -1 --format='%h %s' | cut -c1-72)
echo "fresh clone of $commit in $WORK/clone"
start=$SECONDS
rc=0
(cd "$WORK/clone" && env -u RETARGET_CACHE -u RETARGET_VENV -u RETARGET_RESULTS \
    -u RETARGET_KERNELS CI=true bash .ci/run) 2>&1 | tee "$WORK/run.log" || rc=$?
echo
echo "== fresh-clone check: $commit"
echo "== exit $rc after $((SECONDS - start)) s; the stages:"
grep -E '^<== |^!! ' "$WORK/run.log" | sed 's/^/   /' || true
[ "${1:-}" = "--keep" ] && echo "== kept: $WORK (the log is run.log)"
exit "$rc"
