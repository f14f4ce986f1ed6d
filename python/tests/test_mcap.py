"""telerehab.read_mcap on a log written by a real session (processes, iceoryx2, MCAP), and
the same file through the official MCAP readers (`mcap` + `mcap-ros2-support` from PyPI)."""

from __future__ import annotations

import json
import pathlib
import subprocess
from collections import Counter
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import telerehab


@pytest.fixture(scope="module")
def session_log(telerehab_cli: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Runs a 2 s simulated session once; returns its JSON summary (with `name`)."""
    out = tmp_path_factory.mktemp("session")
    name = f"pytest{out.name[-8:]}".replace("-", "").replace("_", "")
    proc = subprocess.run(
        [telerehab_cli, "session", "--sim", "--duration", "2", "--out", str(out),
         "--name", name, "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    summary: dict[str, Any] = json.loads(proc.stdout)
    summary["name"] = name
    return summary


def test_read_mcap_of_a_session_log(session_log: dict[str, Any]) -> None:
    name = session_log["name"]
    log = telerehab.read_mcap(session_log["log_path"])
    assert session_log["messages"]["lost"] == 0
    # Every logged message comes back, as float64 columns keyed by field name.
    total = 0
    for topic, fields in log.items():
        assert topic.startswith(f"telerehab/{name}/")
        lengths = {len(a) for a in fields.values()}
        assert len(lengths) == 1
        assert all(a.dtype == np.float64 for a in fields.values())
        total += lengths.pop()
    assert total == session_log["messages"]["logged"]
    telemetry = log[f"telerehab/{name}/patient/telemetry"]
    seq = telemetry["header.seq"]
    assert np.all(np.diff(seq) == 1), "no sequence gaps"


def test_the_official_mcap_reader_decodes_every_message_to_named_fields(
    session_log: dict[str, Any],
) -> None:
    name = session_log["name"]
    ours = telerehab.read_mcap(session_log["log_path"])
    counts: Counter[str] = Counter()
    xdot0: list[float] = []
    seqs: list[int] = []
    with open(session_log["log_path"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == session_log["messages"]["logged"]
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg" and schema.name.startswith("telerehab_msgs/msg/")
        gaps = {m.name: m.metadata for m in reader.iter_metadata()}["telerehab.gaps"]
        assert gaps.pop("total_gaps") == "0", gaps
        assert int(gaps.pop("total_logged")) == session_log["messages"]["logged"]
        assert all(" gaps=0 " in v for v in gaps.values()), gaps
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == f"telerehab/{name}/patient/device/state":
                xdot0.append(decoded.xdot[0])
                seqs.append(decoded.header.seq)
    # Same messages, same values as telerehab.read_mcap, field by field.
    assert dict(counts) == {t: len(next(iter(f.values()))) for t, f in ours.items()}
    state = ours[f"telerehab/{name}/patient/device/state"]
    np.testing.assert_array_equal(np.asarray(xdot0), state["xdot[0]"])
    np.testing.assert_array_equal(np.asarray(seqs, dtype=np.float64), state["header.seq"])
    assert np.any(np.abs(state["xdot[0]"]) > 0), "the simulated hand moved the handle"


def test_read_mcap_of_a_missing_file_raises_io_error(tmp_path: pathlib.Path) -> None:
    with pytest.raises(telerehab.TelerehabIOError):
        telerehab.read_mcap(tmp_path / "none.mcap")
