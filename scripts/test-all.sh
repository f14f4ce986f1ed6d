#!/usr/bin/env bash
# Every check of the project, Rust and Python: formatting, clippy (warnings denied), docs,
# the Rust tests, then the Python package built from source as a wheel, its stubs and tests in
# the project venv, and the same wheel's tests in a fresh venv with no Rust toolchain on PATH.
# Usage (from anywhere): bash scripts/test-all.sh
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

# Python runs in the project's own virtual environment (.venv/, git-ignored, or
# $TELEREHAB_VENV): nothing is installed into the system's interpreter.
VENV="${TELEREHAB_VENV:-$PWD/.venv}"
step "python virtual environment ($VENV)"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
"$PY" -m pip install --quiet --disable-pip-version-check -r python/requirements-dev.txt

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings denied)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet

step "cargo test"
cargo test --locked

# The extension is compiled once, as the release wheel (dist/, git-ignored); the project venv
# and the clean-venv check below both install that wheel.
step "python wheel (scripts/build-wheel.sh), installed into $VENV"
TELEREHAB_VENV="$VENV" bash scripts/build-wheel.sh
"$PY" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    dist/telerehab-*.whl

step "stubs match the extension module (mypy stubtest)"
(cd /tmp && "$PY" -m mypy.stubtest telerehab._telerehab \
    --allowlist "$OLDPWD/python/stubtest-allowlist.txt")

step "pytest"
TELEREHAB_BIN="$PWD/target/debug/telerehab" "$PY" -m pytest python/tests -q

step "the wheel in a fresh venv without Rust (scripts/test-wheel.sh)"
TELEREHAB_BIN="$PWD/target/debug/telerehab" bash scripts/test-wheel.sh
