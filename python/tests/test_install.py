"""The installed package is the one under test (scripts/test-wheel.sh sets TELEREHAB_WHEEL_TEST=1
when it runs these tests from the wheel in a fresh venv without a Rust toolchain)."""

from __future__ import annotations

import os
import pathlib
import shutil
import sys

import pytest

import telerehab

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_package_is_installed_with_its_stubs() -> None:
    pkg = pathlib.Path(telerehab.__file__).resolve().parent
    assert ROOT / "python/python" not in pkg.parents, f"imported from the source tree: {pkg}"
    assert (pkg / "py.typed").exists() and (pkg / "_telerehab.pyi").exists()
    assert pathlib.Path(sys.prefix) in pkg.parents, f"{pkg} is not in the venv {sys.prefix}"


@pytest.mark.skipif(os.environ.get("TELEREHAB_WHEEL_TEST") != "1",
                    reason="only in scripts/test-wheel.sh (a fresh venv without Rust)")
def test_no_rust_toolchain_in_the_wheel_run() -> None:
    for tool in ("cargo", "rustc", "rustup"):
        assert shutil.which(tool) is None, f"{tool} is on PATH: {shutil.which(tool)}"
    assert "CARGO_HOME" not in os.environ and "RUSTUP_HOME" not in os.environ
    # The extension is the wheel's compiled module, next to the Python sources.
    ext = pathlib.Path(telerehab._telerehab.__file__)
    assert ext.suffix in {".so", ".pyd"} and ext.parent == pathlib.Path(telerehab.__file__).parent
