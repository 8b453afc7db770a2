"""What the operator sees (hmi.state, pure): statuses with faults and their reasons, who holds control, the
scenario and plan, the sequencer's cycle in progress and cycle times (diagnostics named with or without the
namespace), refusals; undecodable input is listed, never raised; the snapshot is strict JSON."""
from __future__ import annotations

import json

from aliquot_msgs_py import payloads
from aliquot_planner.hmi import control
from aliquot_planner.hmi.state import CellState, diag_key


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _status(robot, state, **kw):
    return payloads.RobotStatus(robot=robot, stamp_s=99.0, state=state, enabled=state != "DISABLED",
                                connected=True, **kw).to_json()


def test_snapshot_of_a_running_cell():
    clock = Clock()
    changes = []
    s = CellState(clock=clock, on_change=lambda: changes.append(1))
    s.on_status("delta", _status("delta", "FAULT", fault="device alarm 3: servo fault",
                                 joint_names=["theta1", "theta2", "theta3"], joint_positions_rad=[0.1, 0.2, 0.3]))
    s.on_status("aubo", _status("aubo", "MOVING", carrying="tube", extra={"control": {"holder": "/aliquot/sequencer"}}))
    s.on_scenario(payloads.Scenario(stamp_s=98.0, scenario="interaction", aubo_carrying="tube",
                                    reason="tube to the line").to_json())
    s.on_plan(payloads.InteractionPlan(stamp_s=98.5, tube_id="T0003", mode="motion", t_meet_s=110.0,
                                       point_m=[0.0, 0.4, -0.9], predicted_delay_s=2.5, saved_s=0.55,
                                       peak_speed_mps=0.03, inputs={"step": 6, "reason": "solved"}).to_json())
    s.on_diagnostic("/aliquot/sequencer", 0, "running", {"state": "RUNNING", "error": "", "strategy": "motion",
                                                          "delay_s": "4.0", "cycle_1_s": "21.5000",
                                                          "cycle_2_s": "20.2500", "scenario": "interaction/tube"})
    s.on_diagnostic("aliquot/sequencer/cycle", 0, "photo tube 3", {"mark": "t_photo", "tube": "3",
                                                                    "t_s": "98.000000"})
    s.on_diagnostic("/aliquot/delta_driver", 2, "fault", {"x": "1"})  # not the sequencer's: ignored
    s.on_contacts(json.dumps({"schema": "aliquot/Contacts/1", "contacts": 0, "min_gap_m": 0.023,
                              "in_contact": False, "min_at": None}))
    s.on_rejection(payloads.Rejection(stamp_s=99.5, node="/aliquot/delta_driver", topic="/aliquot/scenario",
                                      reason="outside the dosing zone").to_json())
    clock.t = 101.0
    snap = s.snapshot()
    json.dumps(snap, allow_nan=False)  # strict JSON
    d, a = snap["robots"]["delta"], snap["robots"]["aubo"]
    assert d["state"] == "FAULT" and d["fault"] == "device alarm 3: servo fault"
    assert d["joints"] == {"theta1": 0.1, "theta2": 0.2, "theta3": 0.3} and d["age_s"] == 1.0
    assert a["state"] == "MOVING" and a["carrying"] == "tube" and a["holder"] == "/aliquot/sequencer"
    assert snap["control"] == {"delta": None, "aubo": "/aliquot/sequencer"}
    assert snap["scenario"]["scenario"] == "interaction" and snap["scenario"]["aubo_carrying"] == "tube"
    p = snap["plan"]
    assert (p["tube_id"], p["mode"], p["predicted_delay_s"], p["saved_s"], p["step"]) == ("T0003", "motion", 2.5,
                                                                                         0.55, 6)
    q = snap["sequencer"]
    assert q["state"] == "RUNNING" and q["strategy"] == "motion" and q["delay_s"] == 4.0
    assert q["cycles"] == [{"tube": 1, "cycle_s": 21.5}, {"tube": 2, "cycle_s": 20.25}]
    assert snap["cycle"] == {"tube": "3", "last_mark": "t_photo", "t_s": 98.0, "finished": False}
    assert snap["contacts"]["min_gap_m"] == 0.023
    assert snap["rejections"][-1]["reason"] == "outside the dosing zone"
    assert snap["undecodable"] == []
    assert len(changes) == snap["updates"] == 8


def test_bad_input_is_listed_not_raised():
    s = CellState()
    assert s.on_status("delta", '{"schema": "aliquot/RobotStatus/1", "robot": "delta"}') is None
    s.on_plan("not json")
    s.on_scenario('{"schema": "aliquot/Scenario/1", "stamp_s": 1, "scenario": "nowhere"}')
    s.on_contacts("[1, 2]")
    s.on_rejection('{"stamp_s": NaN}')
    snap = s.snapshot()
    assert snap["robots"] == {"delta": None, "aubo": None} and snap["plan"] is None and snap["scenario"] is None
    assert len(snap["undecodable"]) == 5 and snap["updates"] == 0
    assert "missing field" in snap["undecodable"][0]
    json.dumps(snap, allow_nan=False)


def test_no_cycle_in_progress_when_idle():
    s = CellState()
    s.on_diagnostic("aliquot/sequencer/cycle", 0, "", {"mark": "delta_at_dosing", "tube": "1", "t_s": "5.0",
                                                        "cycle_s": "20.0"})
    s.on_diagnostic("aliquot/sequencer", 0, "idle", {"state": "IDLE", "delay_s": "nan"})
    snap = s.snapshot()
    assert snap["cycle"] is None and snap["marks"][-1]["cycle_s"] == 20.0
    assert snap["sequencer"]["delay_s"] == "nan"  # a non-finite value stays text: the snapshot is strict JSON
    json.dumps(snap, allow_nan=False)


def test_diag_key_and_holder():
    assert diag_key("/aliquot/sequencer") == diag_key("aliquot/sequencer") == "sequencer"
    assert diag_key("/other/sequencer") == "other/sequencer"
    assert diag_key("/aliquot/sequencer: cycle") == diag_key("aliquot/sequencer/cycle") == "sequencer/cycle"
    st = payloads.RobotStatus(robot="delta", stamp_s=1.0, state="IDLE", enabled=True, connected=True,
                              extra={"holder": "hmi-2"})
    assert control.holder_of(st) == "hmi-2"
    assert control.holder_of(None) is None
    assert control.holder_of(payloads.RobotStatus(robot="delta", stamp_s=1.0, state="IDLE", enabled=True,
                                                  connected=True)) is None


def test_the_stand_in_lease_never_claims():
    lease = control.NoLeaseService("me")
    ok, why = lease.claim(["delta"], 1.0)
    assert not ok and "no single point of control" in why
    assert not lease.release(["delta"], 1.0)[0]
    ran = []
    with control.session(lease, ["delta"], 1.0):  # drivers without control take commands: the block runs
        ran.append(1)
    assert ran == [1]
