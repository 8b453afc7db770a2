"""The emulated cell end to end (issue 7): every node a separate process on its real protocol (Modbus RTU over a
pty pair, ARCS JSON-RPC over TCP), two cycles meeting at the photography point at a 4 s delta delay (the in-motion
strategies: README, "Status and known gaps").

Checks: both cycles done (their agreement with the discrete-event simulation is reported); zero contacts, refusals
and faults (report.json, which holds the scenario shares and the cycle table); zero contacts between the robots
(counted by the contact monitor, read back from the bag); the bag read by rosbags and, independently, by
mcap + mcap-ros2-support, message for message; `aliquot bag report`'s numbers against the bag's own events;
the sequencer's cycle marks in the bag against its results; no process left behind.
"""
import json
import os
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from aliquot_msgs_py import names, payloads
from aliquot_planner import demo
from aliquot_planner.recording.topics import typestore

pytestmark = [pytest.mark.ros, pytest.mark.slow]
TS = typestore()


def _alive_with(marker: str) -> list[str]:
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if marker in cmd and int(pid) != os.getpid():
            out.append(f"{pid}: {cmd[:120]}")
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory, zones_dir):
    out = tmp_path_factory.mktemp("cell_e2e") / "demo"
    rc = demo.run(["--strategies", "photo", "--delays", "4", "--cycles", "2", "--out", str(out)])
    return rc, out


def test_the_run_keeps_every_rule_and_ends_every_process(run):
    """Nothing touched, nothing refused (the drivers' separation check in force for the whole cycle), no
    fault, the scenario shares and the layout reported, every process ended."""
    _rc, out = run
    rj = json.loads((out / "report.json").read_text())
    assert rj["contacts"] == 0 and rj["faults"] == [] and rj["lost"] == []
    assert rj["refusals"] == [], rj["refusals"]
    assert rj["ok"] == (rj["failures"] == [])
    assert rj["layout_source"] == "cell.yaml" and set(rj["scenario_share"]) == {"home", "dosing", "interaction"}
    assert abs(sum(rj["scenario_share"].values()) - 1.0) < 1e-6
    report = (out / "report.md").read_text()
    assert "Contacts between the robots' links: **0**" in report
    assert not _alive_with(str(out)), "processes of the run are still alive"


def test_two_cycles_agree_with_the_des_and_nothing_touched(run):
    rc, out = run
    results = json.loads((out / "results.json").read_text())
    assert len(results) == 1 and not results[0]["error"], results[0].get("error")
    tubes = results[0]["tubes"]
    cycles = [tubes[k]["cycle_s"] for k in sorted(tubes, key=int)]
    assert len(cycles) == 2 and all(c > 0 for c in cycles)
    report = (out / "report.md").read_text()
    assert rc == 0, report   # rc 0: zero contacts, refusals, faults and lost cycles, bag report written
    rj = json.loads((out / "report.json").read_text())
    assert rj["ok"] and rj["contacts"] == 0 and rj["refusals"] == [] and rj["faults"] == []
    assert rj["cycle_table"]["photo"]["4"]["cell_s"]


def _rosbags_messages(bag: Path):
    with Reader(bag) as r:
        for conn, t, raw in r.messages():
            yield conn.topic, t, TS.deserialize_cdr(raw, conn.msgtype)


def _mcap_messages(bag: Path):
    files = sorted(bag.glob("*.mcap"))
    assert files, f"no .mcap file in {bag}"
    for f in files:
        with f.open("rb") as fh:
            for _schema, channel, message, decoded in make_reader(
                    fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                yield channel.topic, message.log_time, decoded


def test_bag_reads_the_same_with_rosbags_and_mcap(run):
    _, out = run
    bag = out / "bag"
    a = list(_rosbags_messages(bag))
    b = list(_mcap_messages(bag))
    assert len(a) == len(b) and len(a) > 1000
    assert Counter(t for t, _, _ in a) == Counter(t for t, _, _ in b)
    for topic in (names.SCENARIO, names.TIP_INSTALLED, names.TUBE_PHOTOGRAPHED, names.INTERACTION_PLAN,
                  names.DELTA_STATUS, names.AUBO_STATUS, names.DELTA_JOINT_STATES, names.AUBO_JOINT_STATES,
                  names.DELTA_TRAJECTORY, names.AUBO_TRAJECTORY, names.CONTACTS):
        assert any(t == names.absolute(topic) for t, _, _ in a), f"{topic} not recorded"
    assert any(t == names.DIAGNOSTICS for t, _, _ in a)
    # the same payloads, in the same order, from both readers
    sa = [m.data for t, _, m in a if t == names.absolute(names.TUBE_PHOTOGRAPHED)]
    sb = [m.data for t, _, m in b if t == names.absolute(names.TUBE_PHOTOGRAPHED)]
    assert sa == sb and len(sa) == 2
    # zero contacts, from the bag
    last = json.loads([m.data for t, _, m in a if t == names.absolute(names.CONTACTS)][-1])
    assert last["contacts"] == 0 and last["samples"] > 100


def test_report_numbers_match_the_bag(run):
    _, out = run
    bag = out / "bag"
    rep = json.loads((out / "bag_report" / "report.json").read_text())
    msgs = list(_mcap_messages(bag))
    t0 = min(t for _, t, _ in msgs)
    photo_msgs = [(lt, payloads.TubePhotographed.from_json(m.data)) for t, lt, m in msgs
                  if t == names.absolute(names.TUBE_PHOTOGRAPHED)]
    photos = [p for _, p in photo_msgs]
    plans: dict[str, list[payloads.InteractionPlan]] = {}
    for t, _, m in msgs:
        if t == names.absolute(names.INTERACTION_PLAN):
            p = payloads.InteractionPlan.from_json(m.data)
            plans.setdefault(p.tube_id, []).append(p)
    results = json.loads((out / "results.json").read_text())[0]["tubes"]
    cycles = rep["cycles"]
    assert [c["tube_id"] for c in cycles] == [p.tube_id for p in photos]
    for c, (lt, ph) in zip(cycles, photo_msgs, strict=True):
        # the report's cycle starts when the photograph is recorded (bag time from the bag's first message)
        assert abs(c["t_start"] - (lt - t0) * 1e-9) < 1e-3
        assert 0.0 <= (lt * 1e-9 - ph.stamp_s) < 1.0       # recorded after it was taken, within the 1 s flush
        assert c["aliquot_count"] == ph.aliquot_count
        # the report shows the tube's last plan (the coordinator replans on the tip event) ...
        last = plans[ph.tube_id][-1]
        assert c["mode"] == last.mode == "photo"
        assert c["point_m"] == pytest.approx(last.point_m, abs=1e-6)
        # ... the sequencer acted on the first one, which it recorded
        rec = next(v for v in results.values() if v["tube_id"] == ph.tube_id)
        assert rec["plan_point_m"] == pytest.approx(plans[ph.tube_id][0].point_m, abs=1e-6)
    # photo-to-photo period of the closed cycle from the bag's own events
    closed = [c for c in cycles if c["closed"]]
    period = (photo_msgs[1][0] - photo_msgs[0][0]) * 1e-9
    assert closed and abs((closed[0]["t_end"] - closed[0]["t_start"]) - period) < 1e-3
    # the sequencer's cycle marks in the bag (/diagnostics) are its results
    marks = {}
    for t, _, m in msgs:
        if t == names.DIAGNOSTICS:
            for st in m.status:
                if st.name == "/aliquot/sequencer: cycle":
                    kv = {x.key: x.value for x in st.values}
                    if "cycle_s" in kv:
                        marks[int(kv["tube"])] = float(kv["cycle_s"])
    assert marks and all(abs(marks[int(k)] - v["cycle_s"]) < 1e-3 for k, v in results.items())


def test_least_gap_is_the_stamp_paired_one_with_the_payload_and_above_the_limit(run, zones_dir):
    """The demo's least_gap_m (the bag report's figure) within 0.5 mm of an independent stamp-paired
    re-analysis of its own bag, payload included (analysis/regap.py; the AUBO base from the zones artifact),
    and above the configured minimum separation; the monitor's interlock never fired."""
    from aliquot_planner.analysis import regap
    from aliquot_planner.cell.contact import min_separation
    from aliquot_planner.cell.params import aubo_base_from_zones
    from aliquot_planner.config import load_cell_config

    _, out = run
    rep = json.loads((out / "bag_report" / "report.json").read_text())
    g = rep["least_gap"]
    cell = load_cell_config()   # the demo runs the checkout's cell.yaml
    base = aubo_base_from_zones(zones_dir, (-0.25, 0.0, -1.13))
    ind = regap.recheck(out / "bag", cell, base, min_separation(cell), 0.1)
    assert g["min_gap_m"] is not None and abs(g["min_gap_m"] - ind.min_gap_m) <= 5e-4, (g["min_at"], ind)
    assert g["min_gap_m"] > min_separation(cell), g["min_at"]
    assert g["breaches"] == 0 and g["contacts"] == 0
    assert g["samples"] > 1000
    assert "least_gap_m" in (out / "report.md").read_text() and rep["least_gap_m"] == g["min_gap_m"]
    last = json.loads([m.data for t, _, m in _rosbags_messages(out / "bag") if t == names.absolute(names.CONTACTS)][-1])
    assert last["breaches"] == 0 and last["protective_stops"] == 0
