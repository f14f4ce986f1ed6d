"""telerehab.decode_payload: one raw payload off the wire, decoded by the logger's schemas."""

import pytest

import telerehab
from telerehab.errors import ConfigError, TelerehabIOError


def test_an_unknown_kind_names_the_argument():
    with pytest.raises(ConfigError) as e:
        telerehab.decode_payload("telemetri", b"")
    assert e.value.key == "kind"
    assert "telemetry" in str(e.value)


@pytest.mark.parametrize("kind", ["telemetry", "events", "link", "device_state", "device_command"])
def test_a_payload_of_the_wrong_size_is_refused_naming_its_type(kind):
    with pytest.raises(TelerehabIOError) as e:
        telerehab.decode_payload(kind, b"\x00" * 7)
    assert e.value.key == "payload"
    assert "got 7" in str(e.value)


def test_the_right_size_decodes_every_field_by_name():
    # The size is in the error of a wrong one; a zero payload then decodes to zeros.
    with pytest.raises(TelerehabIOError) as e:
        telerehab.decode_payload("device_state", b"")
    size = int(str(e.value).split(" bytes")[0].split()[-1])
    d = telerehab.decode_payload("device_state", bytes(size))
    assert d["header.seq"] == 0.0
    assert "xdot[0]" in d and all(v == 0.0 for v in d.values())
