#!/usr/bin/env bash
# The whole test suite, real-Blender tests included: installs the development
# requirements (Blender as a Python module among them) into .venv, lints, tests.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --dev
.venv/bin/python -m ruff check .
# One BLAS thread per process: the suite runs processes side by side on small machines.
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
.venv/bin/python -m pytest "$@"
