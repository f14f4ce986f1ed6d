"""scripts/bench-peers-report.py: the `laws` rows from benches/law_flops.json (the flop
counts of scripts/count-flops), and what happens when a count is missing."""

from __future__ import annotations

import importlib.util
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "bench-peers-report.py"


def report():
    spec = importlib.util.spec_from_file_location("bench_peers_report", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def medians(table):
    return lambda bench_id: table.get(bench_id)


def test_rows_take_the_counted_flops_and_the_floor_of_ceil_half():
    r = report()
    m = medians({"laws/dfr_n1": 10.0, "floor/fma_5": 2.5, "laws/gvf_n2": 9.0, "floor/fma_4": 3.0})
    rows, notes = r.law_rows(m, {"dfr_n1": 9, "gvf_n2": 8}, laws=["dfr_n1", "gvf_n2"])
    assert rows["dfr_n1"] == {"median_ns": 10.0, "flops": 9, "floor_ns": 2.5, "ratio_to_floor": 4.0}
    # 8 flops: 4 FMAs (a wrong floor/fma_8 would give no floor at all here)
    assert rows["gvf_n2"]["floor_ns"] == 3.0 and rows["gvf_n2"]["ratio_to_floor"] == 3.0
    assert notes == []


def test_a_missing_flop_count_is_a_note_naming_the_law_not_a_crash():
    r = report()
    m = medians({"laws/aan_master_n2": 264.0, "laws/dfr_n2": 9.3, "floor/fma_15": 5.8})
    rows, notes = r.law_rows(m, {"dfr_n2": 30}, laws=["aan_master_n2", "dfr_n2"])
    assert rows["aan_master_n2"] == {
        "median_ns": 264.0, "flops": None, "floor_ns": None, "ratio_to_floor": None,
    }
    assert rows["dfr_n2"]["ratio_to_floor"] is not None
    assert len(notes) == 1 and "laws.aan_master_n2" in notes[0] and "count-flops" in notes[0]


def test_a_missing_floor_median_is_a_note():
    r = report()
    rows, notes = r.law_rows(medians({"laws/dfr_n1": 10.0}), {"dfr_n1": 9}, laws=["dfr_n1"])
    assert rows["dfr_n1"]["floor_ns"] is None and rows["dfr_n1"]["ratio_to_floor"] is None
    assert any("floor/fma_5" in n for n in notes)


def test_the_checked_in_counts_cover_every_row():
    r = report()
    flops, notes = r.load_law_flops(str(ROOT / "benches" / "law_flops.json"))
    assert notes == []
    assert set(r.LAWS) <= set(flops), set(r.LAWS) - set(flops)
    # The counter's cross-checks: the DFR's arithmetic counted by hand (N = 1: 6 mul, 2 sub,
    # 1 add; N = 2: 18 mul, 4 sub, 8 add).
    assert flops["dfr_n1"] == 9 and flops["dfr_n2"] == 30


def test_unreadable_or_foreign_flop_files_are_notes(tmp_path):
    r = report()
    flops, notes = r.load_law_flops(str(tmp_path / "absent.json"))
    assert flops == {} and "count-flops" in notes[0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"FLOPS": {"mtdpc_n1": 21}}))
    flops, notes = r.load_law_flops(str(bad))
    assert flops == {} and "not a count-flops file" in notes[0]
    # an entry without a usable count is left out (and so gets its own note in law_rows)
    odd = tmp_path / "odd.json"
    odd.write_text(json.dumps({"laws": {"mtdpc_n1": {"flops": 20}, "dfr_n1": {"flops": None}}}))
    flops, notes = r.load_law_flops(str(odd))
    assert flops == {"mtdpc_n1": 20}


def test_the_whole_report_runs_without_flop_counts(tmp_path):
    """An empty run folder and no flop file: every output mode prints, the JSON keeps every
    law key with null flops and says why."""
    for mode in ([], ["--json"], ["--markdown"], ["--only-laws"]):
        out = subprocess.run(
            [sys.executable, str(SCRIPT), "--dir", str(tmp_path), "--started", "0",
             "--criterion", str(tmp_path / "criterion"),
             "--law-flops", str(tmp_path / "none.json"), *mode],
            capture_output=True, text=True, check=True,
        ).stdout
        if mode == ["--json"]:
            doc = json.loads(out)
            assert set(doc["laws"]) == set(report().LAWS)
            assert all(set(v) == {"median_ns", "flops", "floor_ns", "ratio_to_floor"} for v in doc["laws"].values())
            assert any("no flop counts" in n for n in doc["notes"])
