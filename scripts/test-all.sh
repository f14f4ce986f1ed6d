#!/usr/bin/env bash
# Every check of the project, Rust and Python: formatting, clippy (warnings denied), docs,
# the Rust tests, then the Python package built from source as a wheel, its stubs and tests in
# the project venv, and the same wheel's tests in a fresh venv with no Rust toolchain on PATH.
# Usage (from anywhere): bash scripts/test-all.sh
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

# Disk: the whole run writes about NEED_GB into the target directory (measured on a fresh
# clone; README "On a fresh machine"). A full disk fails deep inside rustc with "No space
# left on device", so the free space is printed at the start and the target's size at the
# end, and a warning names the shortfall up front. Incremental compilation is off (it only
# helps a rebuild after an edit and wrote 1.7 GB more); export CARGO_INCREMENTAL=1 to keep it.
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"
# Absolute, as later steps run from other folders; cargo reads a relative one from here.
TARGET="$(realpath -m "${CARGO_TARGET_DIR:-target}")"
NEED_GB=6
disk_report() {
    mkdir -p "$TARGET"
    local free_kb
    free_kb=$(df -Pk "$TARGET" | awk 'NR == 2 { print $4 }')
    printf 'disk: %s GB free where the target directory is (%s)' \
        "$((free_kb / 1024 / 1024))" "$TARGET"
    printf ', the target directory holds %s\n' "$(du -sh "$TARGET" 2>/dev/null | cut -f1)"
    if [ "$1" = start ] && [ "$free_kb" -lt $((NEED_GB * 1024 * 1024)) ]; then
        printf 'warning: a run from an empty target directory writes about %s GB; with less' "$NEED_GB"
        printf ' free, a build step may fail with "No space left on device"\n'
    fi
}
step "disk"
disk_report start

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

# Everything in one cargo invocation per step, the site link (crates/link: zenoh, tokio,
# rustls) included: building link on its own would change features of shared dependencies and
# build a second copy of rapier/iceoryx2. Its tests run real processes in two network
# namespaces (root; without it they say so and use loopback). The remote-observer test runs
# python/examples/zenoh_observer.py with the project venv, so it runs once more after the
# wheel is installed, with TELEREHAB_REQUIRE_PYTHON=1 (a missing package fails instead of
# skipping). TELEREHAB_SKIP_LINK=1 leaves link out.
if [ "${TELEREHAB_SKIP_LINK:-0}" = "1" ]; then
    WS=(--workspace --exclude telerehab-link)
else
    WS=(--workspace)
fi
# The tests: the workspace without the Python extension crate (a cdylib for the wheel;
# `cargo test` must not link an extension module). The default members plus link.
TESTS=("${WS[@]}" --exclude telerehab-python)

step "cargo clippy (warnings denied)"
cargo clippy "${WS[@]}" --all-targets --locked -- -D warnings

step "cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc "${WS[@]}" --no-deps --locked --quiet

step "cargo test"
TELEREHAB_PYTHON="$PY" cargo test "${TESTS[@]}" --locked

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
TELEREHAB_BIN="$TARGET/debug/telerehab" "$PY" -m pytest python/tests -q

step "the wheel in a fresh venv without Rust (scripts/test-wheel.sh)"
TELEREHAB_BIN="$TARGET/debug/telerehab" bash scripts/test-wheel.sh

if [ "${TELEREHAB_SKIP_LINK:-0}" != "1" ]; then
    step "the remote observer over the site link, with the installed wheel"
    TELEREHAB_PYTHON="$PY" TELEREHAB_REQUIRE_PYTHON=1 cargo test "${TESTS[@]}" --locked --test observer
fi

step "disk"
disk_report end
