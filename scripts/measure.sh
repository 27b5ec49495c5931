#!/usr/bin/env bash
# Reruns the figures behind the README's results table and the docs' results pages, and
# writes each to docs/results/NAME.json with its command, machine, date and commit; then
# regenerates the README's table. Arguments go to scripts/measure.py (--list, --cheap, NAME...).
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl}
exec .venv/bin/python scripts/measure.py "$@"
