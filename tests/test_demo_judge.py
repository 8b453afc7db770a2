"""How `make demo` judges the emulated cell (aliquot_planner.demo_judge): it fails for contacts, refusals,
faults and lost cycles, never for the cell running slower than the DES; report.json holds what the issue lists."""
import json

import pytest

from aliquot_planner import demo_judge as dj


def _status(**kw):
    base = {"robot": "aubo", "state": "IDLE", "last_command": "1.0", "last_result": "succeeded", "last_reason": ""}
    return {**base, **kw}


def test_refusals_and_faults_are_counted_once_each():
    t = dj.StatusTally()
    for _ in range(3):   # a latched status repeats: one refusal
        t.feed("aubo", _status(last_command="7.1", last_result="refused", last_reason="zone guard (dosing): ..."))
    t.feed("aubo", _status(last_command="7.2", last_result="refused", last_reason="zone guard (dosing): ..."))
    t.feed("delta", _status(robot="delta", state="FAULT", fault="link lost"))
    t.feed("delta", _status(robot="delta", state="FAULT", fault="link lost"))
    t.feed("delta", _status(robot="delta"))
    assert [r["command"] for r in t.refusals] == ["7.1", "7.2"]
    assert t.faults == [{"robot": "delta", "fault": "link lost", "state": "FAULT"}]


def test_the_demo_fails_for_the_cell_and_not_for_a_slow_machine():
    clean = dj.StatusTally()
    assert dj.judge([], {"contacts": 0}, clean, []) == []
    # 5.1 % slower than the DES (a loaded machine): reported, not a failure
    assert dj.agreement(5.1, 5.0) == {"worst_pct": 5.1, "limit_pct": 5.0, "within": False}
    assert dj.judge([], {"contacts": 0}, clean, []) == []
    assert dj.judge([], {"contacts": 1}, clean, []) == ["contact count is 1, expected 0"]
    assert dj.judge([], {}, clean, [])     # no contact count at all is a failure too (the monitor was silent)
    bad = dj.StatusTally()
    bad.feed("aubo", _status(last_result="refused", last_reason="zone guard"))
    assert any("refused" in f for f in dj.judge([], {"contacts": 0}, bad, []))
    assert dj.judge(["photo @ 2 s: run timed out"], {"contacts": 0}, clean, []) == ["photo @ 2 s: run timed out"]
    assert dj.judge([], {"contacts": 0}, clean, ["x"]) == ["lost: x"]


def test_lost_cycles_are_runs_short_of_cycle_times():
    m = {"photo": {2.0: [20.1, 20.3], 4.0: [21.0]}}
    assert dj.lost_cycles(2, m, [("photo", 2.0), ("photo", 4.0)]) == ["photo @ 4 s: 1 of 2 cycle times"]


def test_scenario_share_from_the_published_switches():
    log = dj.ScenarioLog()
    for m in ({"stamp_s": 10.0, "scenario": "dosing", "aubo_carrying": None},
              {"stamp_s": 10.0, "scenario": "dosing", "aubo_carrying": None},   # latched repeat
              {"stamp_s": 16.0, "scenario": "interaction", "aubo_carrying": "tube"},
              {"stamp_s": 18.0, "scenario": "dosing", "aubo_carrying": "tube"}):
        log.feed(m)
    assert len(log.switches) == 3
    share = log.share(12.0, 22.0)
    assert share == pytest.approx({"home": 0.0, "dosing": 0.8, "interaction": 0.2})
    assert sum(share.values()) == pytest.approx(1.0)
    assert dj.ScenarioLog().share(0.0, 1.0)["interaction"] == 1.0   # nothing published: the runner's start


def test_report_json_holds_the_listed_keys(tmp_path):
    t = dj.StatusTally()
    doc = dj.report(tmp_path / "report.json", contacts={"contacts": 0, "min_gap_m": 0.0211}, tally=t,
                    share={"home": 0.1, "dosing": 0.6, "interaction": 0.3}, layout_source="cell.yaml",
                    cycle_table={"photo": {"2": {"cell_s": [20.0], "des_s": 19.9}}},
                    agreement_=dj.agreement(0.5, 5.0), failures=[], lost=[])
    back = json.loads((tmp_path / "report.json").read_text())
    assert back == doc and doc["ok"]
    for k in ("contacts", "least_gap_m", "refusals", "faults", "scenario_share", "layout_source", "cycle_table"):
        assert k in back
    assert set(back["scenario_share"]) == {"home", "dosing", "interaction"}


def test_a_strategy_runs_at_its_own_time_scale_where_demo_yaml_names_one():
    from aliquot_planner.demo import time_scale_of

    cfg = {"time_scale": 2.0, "time_scale_by_strategy": {"motion": 1.0}}
    assert time_scale_of(cfg, "motion") == 1.0 and time_scale_of(cfg, "photo") == 2.0
    assert time_scale_of({}, "photo") == 1.0
    with pytest.raises(SystemExit, match="must be > 0"):
        time_scale_of({"time_scale_by_strategy": {"stop": 0.0}}, "stop")
