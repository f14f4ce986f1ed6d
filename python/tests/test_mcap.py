"""telerehab.read_mcap on a log written by a real session (processes, iceoryx2, MCAP)."""

from __future__ import annotations

import json
import pathlib
import subprocess

import numpy as np
import pytest

import telerehab


def test_read_mcap_of_a_session_log(telerehab_cli: str, tmp_path: pathlib.Path) -> None:
    name = f"pytest{tmp_path.name[-8:]}".replace("-", "")
    proc = subprocess.run(
        [telerehab_cli, "session", "--sim", "--duration", "2", "--out", str(tmp_path),
         "--name", name, "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    log = telerehab.read_mcap(summary["log_path"])
    assert summary["messages"]["lost"] == 0
    # Every logged message comes back, as float64 columns keyed by field name.
    total = 0
    for topic, fields in log.items():
        assert topic.startswith(f"telerehab/{name}/")
        lengths = {len(a) for a in fields.values()}
        assert len(lengths) == 1
        assert all(a.dtype == np.float64 for a in fields.values())
        total += lengths.pop()
    assert total == summary["messages"]["logged"]
    telemetry = log[f"telerehab/{name}/patient/telemetry"]
    seq = next(v for k, v in telemetry.items() if k.endswith("seq") or k == "sequence")
    assert np.all(np.diff(seq) == 1), "no sequence gaps"


def test_read_mcap_of_a_missing_file_raises_io_error(tmp_path: pathlib.Path) -> None:
    with pytest.raises(telerehab.TelerehabIOError):
        telerehab.read_mcap(tmp_path / "none.mcap")
