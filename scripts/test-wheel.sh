#!/usr/bin/env bash
# The wheel from scripts/build-wheel.sh works on a machine without Rust: installs
# dist/telerehab-*.whl into a fresh virtual environment in a temporary folder (numpy, pytest,
# matplotlib and the MCAP readers from PyPI, versions as in python/requirements-dev.txt) and
# runs the Python tests there with every cargo/rustc directory removed from PATH and
# CARGO_HOME/RUSTUP_HOME unset. TELEREHAB_WHEEL_TEST=1 makes python/tests/test_install.py
# check, inside that run, that no cargo or rustc is found and that telerehab is the installed
# wheel, not the source tree. Tests of the CLI use the built binary TELEREHAB_BIN (default
# debug/telerehab in $CARGO_TARGET_DIR or target/), not a toolchain.
# Usage (from anywhere): bash scripts/build-wheel.sh && bash scripts/test-wheel.sh
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
# The CLI the tests run: TELEREHAB_BIN, or the debug build in cargo's target directory.
BIN="${TELEREHAB_BIN:-$(realpath -m "${CARGO_TARGET_DIR:-target}")/debug/telerehab}"

shopt -s nullglob
wheels=(dist/telerehab-*.whl)
if [ "${#wheels[@]}" -ne 1 ]; then
    echo "test-wheel: expected one dist/telerehab-*.whl, found ${#wheels[@]} (run scripts/build-wheel.sh)" >&2
    exit 1
fi
WHEEL="$ROOT/${wheels[0]}"

TMP=$(mktemp -d "${TMPDIR:-/tmp}/telerehab-wheel.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
python3 -m venv "$TMP/venv"
PY="$TMP/venv/bin/python"
# The test tools of requirements-dev.txt, without the build tools (maturin) and mypy.
grep -vE '^[[:space:]]*(#|$|maturin|mypy)' python/requirements-dev.txt > "$TMP/requirements.txt"
"$PY" -m pip install --quiet --disable-pip-version-check --only-binary=:all: \
    "$WHEEL" -r "$TMP/requirements.txt"

# PATH without any directory that holds cargo, rustc or rustup (nor ~/.cargo/bin).
CLEAN_PATH=""
IFS=: read -r -a dirs <<< "$PATH"
for d in "${dirs[@]}"; do
    case "$d" in "" | *cargo* | *rustup*) continue ;; esac
    if [ -e "$d/cargo" ] || [ -e "$d/rustc" ] || [ -e "$d/rustup" ]; then continue; fi
    CLEAN_PATH="${CLEAN_PATH:+$CLEAN_PATH:}$d"
done

echo "test-wheel: $(basename "$WHEEL") in $TMP/venv, PATH=$CLEAN_PATH"
cd "$TMP"
env -u CARGO_HOME -u RUSTUP_HOME -u CARGO -u RUSTC -u RUSTUP_TOOLCHAIN \
    PATH="$CLEAN_PATH" TELEREHAB_WHEEL_TEST=1 PYTHONDONTWRITEBYTECODE=1 \
    TELEREHAB_BIN="$BIN" \
    "$PY" -m pytest "$ROOT/python/tests" -q -p no:cacheprovider
