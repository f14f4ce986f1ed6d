"""Shared fixtures: the CLI binary built by `cargo build` in the same checkout."""

from __future__ import annotations

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def telerehab_cli() -> str:
    """Path of the `telerehab` binary (TELEREHAB_BIN, or target/debug/telerehab)."""
    candidates = [os.environ.get("TELEREHAB_BIN"), str(ROOT / "target/debug/telerehab"),
                  shutil.which("telerehab")]
    for c in candidates:
        if c and os.path.exists(c):
            return c
    pytest.fail("the telerehab CLI is not built: run `cargo build -p telerehab-io` first")


@pytest.fixture(scope="session")
def scenarios_dir() -> pathlib.Path:
    return ROOT / "crates/sim/scenarios"
