#!/usr/bin/env bash
# The runtime extra on other Python versions: for each interpreter given (default: pyenv's
# 3.10, 3.12 and 3.13 where they exist), a fresh venv under ${TMPDIR:-/tmp}, `pip install
# ".[runtime]"` from this checkout plus the test tools, and the runtime's tests against the
# installed copy. docs/guide/edge.md has the results.
#   bash scripts/pythons.sh [/path/to/python3.X ...]
set -uo pipefail
cd "$(dirname "$0")/.."
pythons=("$@")
if [ ${#pythons[@]} -eq 0 ]; then
  for v in 3.10 3.12 3.13; do
    p=$(ls -d "$HOME"/.pyenv/versions/$v.*/bin/python 2>/dev/null | tail -1)
    [ -n "$p" ] && pythons+=("$p") || echo "[pythons] no Python $v here"
  done
fi
status=0
for py in "${pythons[@]}"; do
  v=$("$py" -c 'import platform; print(platform.python_version())')
  venv=${TMPDIR:-/tmp}/vinenav-py$v
  echo "[pythons] $v: $venv"
  "$py" -m venv --clear "$venv" || { status=1; continue; }
  "$venv/bin/pip" install -q ".[runtime]" pytest hypothesis onnx || { status=1; continue; }
  "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/core tests/cnn tests/test_compat.py \
    tests/test_config.py tests/test_errors.py tests/test_factory.py tests/test_layering.py \
    || status=1
done
exit $status
