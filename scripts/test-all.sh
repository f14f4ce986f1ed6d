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

# The site link (crates/link) is the only crate with zenoh, tokio and rustls (about 270
# crates, and a second copy of rapier/iceoryx2 from feature unification): it is left out of the
# default run, which must stay well inside CI's time on 2 cores. TELEREHAB_TEST_LINK=1 adds its
# clippy, docs and tests (the namespace tests need root; without it they use loopback).
LINK_EXCLUDE=(--exclude telerehab-link)

step "cargo clippy (warnings denied)"
cargo clippy --workspace "${LINK_EXCLUDE[@]}" --all-targets --locked -- -D warnings

step "cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace "${LINK_EXCLUDE[@]}" --no-deps --locked --quiet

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

if [ "${TELEREHAB_TEST_LINK:-0}" = "1" ]; then
    step "site link (crates/link): clippy, docs, tests"
    cargo clippy -p telerehab-link --all-targets --locked -- -D warnings
    RUSTDOCFLAGS="-D warnings" cargo doc -p telerehab-link --no-deps --locked --quiet
    cargo test -p telerehab-link --locked
fi
