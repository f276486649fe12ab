#!/usr/bin/env bash
# The main job on the bundled sample: install what is needed into .venv, detect the
# axis of samples/broken_jar.ply, write out/broken_jar.axis.json and compare with the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
.venv/bin/python -m core detect samples/broken_jar.ply \
  --json out/broken_jar.axis.json --support-npy out/broken_jar.support.npy
.venv/bin/python scripts/compare_axis.py out/broken_jar.axis.json samples/broken_jar.truth.json
