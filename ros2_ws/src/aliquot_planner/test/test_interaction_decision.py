"""The six steps of Section 6.2 (every branch), the delay predictor's learning, the timing model and the line."""
from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.config import ConfigError, load_cell_config
from aliquot_planner.interaction import solver as sv
from aliquot_planner.interaction.decision import DecisionConfig, TipInfo, TubeInfo, decide
from aliquot_planner.interaction.line import Line, line_from_config, reachable_length
from aliquot_planner.interaction.predictor import DelayPredictor
from aliquot_planner.interaction.timing import DeltaTask, Timing, remaining

# the paper's Section 6.2 case lives on its Figure 26 sites (cell.yaml `figure26:`), not on the cell's layout
_RAW = load_cell_config().raw
CELL = dataclasses.replace(load_cell_config(), raw={**_RAW, "layout": dict(_RAW["figure26"])})
LINE = line_from_config(CELL)
TM = Timing.from_config(CELL)
NEW_TIPS = (0.15, 0.45, -0.95)
T1 = 100.53                                     # the paper's t1 = 0.53 s on an absolute clock
TUBE = TubeInfo("tube-1", T1, (0.060, 0.035), 4, 5e-7)


def run(tip=None, task=None, now=100.0, **cfg):
    return decide(TUBE, tip, task, now, DelayPredictor(TM), LINE, 0.40, DecisionConfig(**cfg))


# ------------------------------------------------------------------------------------------ decision steps


def test_step3_tip_before_the_tube_meets_at_the_photography_point():
    d = run(tip=TipInfo(T1 - 1.0, NEW_TIPS))
    assert (d.step, d.reason, d.mode) == (3, "tip_first", "photo")
    assert d.point_m == [0.0, 0.5, -0.90] and d.saved_s == 0.0
    assert d.t_meet_s == pytest.approx(T1)            # the delta is there before the tube is ready


def test_step4_without_tip_event_or_delta_state_keeps_the_photography_point():
    d = run()
    assert (d.step, d.reason, d.mode, d.release_source) == (4, "no_delta_state", "photo", "none")


def test_step5_predicted_no_delay_keeps_the_photography_point():
    d = run(task=DeltaTask(NEW_TIPS, tip="fresh"), now=T1 - 2.0)
    assert (d.step, d.reason, d.mode, d.release_source) == (5, "no_delay", "photo", "prediction")
    assert d.predicted_delay_s < 0


def test_step5_tolerance_absorbs_a_small_delay():
    tip = TipInfo(T1 - 0.4, (0.9, 0.45, -0.95))      # after t1 it is late by 0.35 s at the photo point
    late = run(tip=TipInfo(T1 + 0.1, NEW_TIPS), delay_tolerance_s=0.7)
    assert (late.step, late.reason) == (5, "no_delay") and 0 < late.predicted_delay_s < 0.7
    assert run(tip=tip).step == 3


@pytest.mark.parametrize("mode, t_meet, y", [("motion", 9.920, 0.2182), ("stop", 9.716, 0.2961)])
def test_step6_paper_case_through_the_decision(mode, t_meet, y):
    d = run(tip=TipInfo(109.0, NEW_TIPS), mode=mode, comotion=False)
    assert (d.step, d.reason, d.mode, d.release_source) == (6, "relocated", mode, "tip_event")
    assert d.t_meet_s - 100.0 == pytest.approx(t_meet, abs=0.001)
    assert d.point_m == pytest.approx([0.0, y, -0.90], abs=2e-4)
    assert d.predicted_delay_s == pytest.approx(9.0 + math.hypot(0.15, 0.05) / 0.3 - 0.53)
    assert d.inputs()["status"] == "crossing"


def test_step6_with_the_predictor():
    task = DeltaTask((0.45, -0.25, -0.95), aliquots_left=2, aliquot_volume_m3=5e-7, tip="used")
    d = run(task=task, now=100.0, mode="stop")
    r, pos, _ = remaining(task, TM)
    assert d.release_source == "prediction" and d.t_release_s == pytest.approx(100.0 + r)
    assert d.release_point_m == pos == NEW_TIPS
    assert d.step == 6 and d.mode == "stop" and d.saved_s > 0.05


def test_step6_segment_end_and_co_motion_dwell():
    d = decide(TUBE, TipInfo(130.0, NEW_TIPS), None, 100.0, DelayPredictor(TM), LINE, 0.10,
               DecisionConfig(mode="motion"))
    assert (d.step, d.reason) == (6, "segment_end")
    assert d.point_m == pytest.approx([0.0, 0.40, -0.90])
    assert d.dwell_s == pytest.approx(TM.aspiration_s(TUBE.levels_m))


def test_step6_relocation_that_does_not_pay_keeps_the_photography_point():
    d = run(tip=TipInfo(109.0, NEW_TIPS), mode="stop", min_saving_s=5.0)
    assert (d.step, d.reason, d.mode) == (6, "does_not_pay", "photo")
    assert 0 < d.inputs()["would_save_s"] < 5.0 and d.point_m == [0.0, 0.5, -0.90]


def test_decision_config_is_validated():
    for kw in (dict(mode="photo"), dict(saving_reference="moon"), dict(min_saving_s=-1.0)):
        with pytest.raises(ValueError):
            DecisionConfig(**kw)


def test_inputs_are_plain_finite_json():
    import json
    d = run(tip=TipInfo(109.0, NEW_TIPS))
    json.dumps(d.inputs(), allow_nan=False)


# ------------------------------------------------------------------------------------------------ predictor


def test_predictor_learns_that_the_model_is_too_slow():
    pr = DelayPredictor(TM, window=10)
    task = DeltaTask((0.45, -0.25, -0.95), aliquots_left=3, aliquot_volume_m3=5e-7, tip="used")
    errs = []
    for i in range(10):
        p = pr.predict(1000.0 * i, task)
        actual = p.made_at_s + 0.7 * p.model_s        # the real robot is 30 % faster (Section 7)
        errs.append(pr.observe(p, actual))
    assert errs[0] == pytest.approx(0.3 * pr.predict(0, task).model_s)   # first: the plain model, too late
    assert abs(errs[-1]) < 0.15 * abs(errs[0])
    assert pr.scale == pytest.approx(0.7, abs=0.03)
    st_ = pr.stats()
    assert st_["n"] == 10 and st_["bias_s"] > 0 and st_["max_abs_error_s"] == pytest.approx(abs(errs[0]))
    pr.reset()
    assert pr.scale == 1.0 and pr.stats()["n"] == 0


def test_predictor_ignores_ready_deltas_for_learning_and_clamps_the_scale():
    pr = DelayPredictor(TM, k_max=2.0)
    ready = pr.predict(5.0, DeltaTask(NEW_TIPS, tip="fresh"))
    assert ready.t_release_s == 5.0 and ready.model_s == 0.0
    assert pr.observe(ready, 6.0) == pytest.approx(-1.0) and pr.scale == 1.0
    task = DeltaTask(NEW_TIPS, tip="none")
    for _ in range(30):
        p = pr.predict(0.0, task)
        pr.observe(p, 100.0 * p.model_s)
    assert pr.scale == 2.0
    with pytest.raises(ValueError):
        pr.observe(p, math.nan)


# ------------------------------------------------------------------------------------------------ timing


def test_timing_stages_for_each_tip_state():
    assert remaining(DeltaTask((0.3, 0.3, -0.9), tip="fresh"), TM)[:2] == (0.0, (0.3, 0.3, -0.9))
    t_none, pos, st_none = remaining(DeltaTask(TM.used_tips, tip="none"), TM)
    assert set(st_none) == {"to_new_tips", "pick_tip"} and pos == TM.new_tips
    assert st_none["to_new_tips"] == pytest.approx(math.dist(TM.used_tips, TM.new_tips) / 0.3)
    t_used, _, st_used = remaining(DeltaTask(TM.small_tubes, 2, 4e-7, "used"), TM)
    assert st_used["dispense"] == pytest.approx(2 * (0.02 / 0.3 + 2 * 0.03 / 0.09 + 4e-7 / 2e-7 + 0.3))
    assert t_used == pytest.approx(sum(st_used.values())) and t_used > t_none
    with pytest.raises(ValueError):
        DeltaTask(NEW_TIPS, aliquots_left=2, tip="fresh")
    with pytest.raises(ValueError):
        DeltaTask((math.nan, 0, 0))


def test_aspiration_time_follows_the_levels():
    # descend 50 mm and withdraw at 90 mm/s, follow 25 - 2 mm of liquid at 3 mm/s
    assert TM.aspiration_s([0.060, 0.035]) == pytest.approx(2 * 0.05 / 0.09 + 0.023 / 0.003)
    assert TM.aspiration_s([0.060, 0.059]) == pytest.approx(2 * 0.05 / 0.09)


def test_timing_config_is_validated():
    raw = dict(CELL.raw)
    raw["timing"] = {"tube_speed_mps": -1.0}
    with pytest.raises(ConfigError, match="tube_speed_mps"):
        Timing.from_config(dataclasses.replace(CELL, raw=raw))


# ------------------------------------------------------------------------------------------------ line


def test_line_of_the_layout_is_the_papers_frame():
    assert LINE.y1 == pytest.approx(0.5) and LINE.to_local(NEW_TIPS) == pytest.approx((0.15, 0.45))
    assert LINE.to_cell(0.0, 0.218) == pytest.approx([0.0, 0.218, -0.90])
    assert reachable_length(LINE, CELL) == pytest.approx(0.40)


def test_reachable_length_stops_at_the_delta_workspace():
    far = Line(photo=(0.0, 0.5, -0.95), direction=(0.0, 1.0, 0.0), length_m=1.0, approach_z=-0.90)
    usable = reachable_length(far, CELL)
    assert 0.0 < usable < 1.0
    import numpy as np

    from aliquot_planner.kinematics import delta as dk
    for s, ok in ((usable, True), (usable + 0.01, False)):
        p = np.array([0.0, 0.5 + s, -0.90 + CELL.delta.tool_length])
        th, reach = dk.ik(p, CELL.delta)
        assert bool(reach and dk.within_limits(th, CELL.delta)) is ok


@settings(max_examples=60, deadline=None)
@given(ang=st.floats(-math.pi, math.pi), x=st.floats(-0.5, 0.5), y=st.floats(-0.5, 0.5))
def test_line_frame_round_trip(ang, x, y):
    ln = Line(photo=(0.1, -0.2, -0.95), direction=(math.cos(ang), math.sin(ang), 0.0), length_m=0.3,
              approach_z=-0.9)
    assert ln.to_local(ln.to_cell(x, y)) == pytest.approx((x, y), abs=1e-12)
    p = ln.to_cell(0.0, ln.y1 - 0.1)           # 0.1 m along the line from the photography point
    assert math.dist(p[:2], ln.photo[:2]) == pytest.approx(0.1)
    assert p[0] - 0.1 == pytest.approx(0.1 * math.cos(ang), abs=1e-12)


def test_solver_paper_numbers_are_what_the_plan_reports():
    s = sv.solve(sv.paper_case(segment_m=0.4), "motion")
    d = run(tip=TipInfo(109.0, NEW_TIPS), mode="motion", comotion=False)
    assert d.saved_s == pytest.approx(s.saved_s) and d.peak_speed_mps == pytest.approx(s.peak_speed_mps)
