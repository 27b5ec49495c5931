#!/usr/bin/env bash
# Runs the whole test suite: the main suite in .venv (ROS 2 included), then the ROS 1
# suite in .venv-ros1. Everything runs inside a private network namespace (`unshare -n`)
# with only loopback up, so DDS discovery and rosmaster never reach another machine.
# pytest's exit code 5 ("no tests collected") counts as a failure.
# Arguments go to pytest (paths, -k, -x ...). To select by marker, set MARKERS: it is and-ed with
# each suite's own expression (a -m argument would replace it, since pytest keeps the last -m):
#   MARKERS="not slow" bash scripts/test.sh
set -uo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=$(( (RANDOM % 100) + 1 ))
export MUJOCO_GL=${MUJOCO_GL:-egl}
export PYTHONHASHSEED=0
reports=$(mktemp -d)

in_netns() {
  if [ "$(id -u)" -eq 0 ] && unshare -n true 2>/dev/null; then
    unshare -n bash -c 'ip link set lo up 2>/dev/null || true; exec "$@"' _ "$@"
  else
    echo "[test] warning: cannot create a network namespace; running on the host network" >&2
    "$@"
  fi
}

status=0
run_suite() {  # name python marker-expression
  local name=$1 py=$2 expr=$3
  echo "[test] suite '$name' ($py)"
  in_netns "$py" -m pytest -m "$expr" --junitxml="$reports/$name.xml" "${@:4}"
  local rc=$?
  if [ $rc -eq 5 ]; then echo "[test] suite '$name' collected no tests: failure"; rc=1; fi
  [ $rc -eq 0 ] || status=1
}

with_markers() { echo "$1${MARKERS:+ and ($MARKERS)}"; }

run_suite main .venv/bin/python "$(with_markers "not ros1")" "$@"
if [ -x .venv-ros1/bin/python ]; then
  # Only tests/ros: the other areas' tests import torch, hypothesis... that .venv-ros1 lacks.
  run_suite ros1 .venv-ros1/bin/python "$(with_markers ros1)" tests/ros "$@"
else
  echo "[test] .venv-ros1 missing: run scripts/install.sh"; status=1
fi

if [ $# -eq 0 ]; then  # the whole suite: the code must also be lint- and type-clean
  echo "[test] ruff and mypy"
  .venv/bin/ruff check src tests || status=1
  .venv/bin/mypy || status=1
  # The documentation site: strict (a broken link, a missing page or a results file that cannot
  # be read fails), offline, into a temporary folder; its log is shown only when it fails (not
  # --quiet: that hides the warnings from the strict check too).
  echo "[test] mkdocs build --strict"
  site=$(mktemp -d)
  if ! NO_MKDOCS_2_WARNING=1 .venv/bin/mkdocs build --strict --site-dir "$site/site" >"$site/log" 2>&1; then
    cat "$site/log"; status=1
  fi
  rm -rf "$site"
fi

.venv/bin/python - "$reports" <<'PY'
import sys, pathlib, xml.etree.ElementTree as ET
p = f = s = 0
for x in pathlib.Path(sys.argv[1]).glob("*.xml"):
    for ts in ET.parse(x).getroot().iter("testsuite"):
        t, fl, er, sk = (int(ts.get(k, 0)) for k in ("tests", "failures", "errors", "skipped"))
        p += t - fl - er - sk; f += fl + er; s += sk
print(f"total: {p} passed, {f} failed, {s} skipped")
PY
exit $status
