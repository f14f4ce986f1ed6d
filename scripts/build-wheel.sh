#!/usr/bin/env bash
# Builds the Python package as a wheel: `maturin build --release --strip`, written to dist/
# (git-ignored). The wheel holds the compiled extension (abi3, CPython >= 3.11), so it installs
# with `pip install dist/telerehab-*.whl` on a machine of the same OS and architecture without
# a Rust toolchain. Needs Rust here; maturin comes from the project's venv (.venv/, or
# $TELEREHAB_VENV), created as scripts/test-all.sh does when missing.
# Usage (from anywhere): bash scripts/build-wheel.sh   -> prints the wheel's path last
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${TELEREHAB_VENV:-$PWD/.venv}"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
if [ ! -x "$VENV/bin/maturin" ]; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r python/requirements-dev.txt
fi

mkdir -p dist
# Only this version's wheel in dist/, so `dist/telerehab-*.whl` names one file.
rm -f dist/telerehab-*.whl
"$VENV/bin/maturin" build --release --locked --manifest-path python/Cargo.toml \
    --interpreter "$VENV/bin/python" --strip --out dist
ls dist/telerehab-*.whl
