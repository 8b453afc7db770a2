"""The coordinator's state machine (no ROS): tip bookkeeping, prediction sources, replanning, health; and
the `aliquot interaction solve` command."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml

from aliquot_msgs_py import payloads
from aliquot_planner.cli.main import main as cli_main
from aliquot_planner.config import load_cell_config
from aliquot_planner.interaction.core import CoordinatorCore, CoreConfig, task_from_status
from aliquot_planner.interaction.decision import DecisionConfig

# the paper's Section 6.2 case lives on its Figure 26 sites (cell.yaml `figure26:`), not on the cell's layout
_RAW = load_cell_config().raw
CELL = dataclasses.replace(load_cell_config(), raw={**_RAW, "layout": dict(_RAW["figure26"])})
NOW = 1000.0


def core(**kw):
    return CoordinatorCore(CELL, CoreConfig(decision=DecisionConfig(**kw)))


def tube(tid, stamp=NOW, n=4):
    return payloads.TubePhotographed(tube_id=tid, stamp_s=stamp, levels_m=[0.06, 0.035], aliquot_count=n,
                                     aliquot_volume_m3=5e-7).to_json()


def tip(stamp, tube_id=None):
    return payloads.TipInstalled(stamp_s=stamp, position_m=[0.15, 0.45, -0.95], tube_id=tube_id).to_json()


def status(stamp, tip_state, left=0, state="IDLE", pose=(0.45, -0.25, -0.95), fault=None):
    return payloads.RobotStatus(robot="delta", stamp_s=stamp, state=state, enabled=True, connected=True,
                                pose_m=list(pose), fault=fault,
                                extra={"tip": tip_state, "aliquots_left": left, "aliquot_volume_m3": 5e-7}
                                ).to_json()


def test_pending_tip_belongs_to_the_next_tube_and_is_used_once():
    c = core()
    assert c.on_tip(tip(NOW - 1.0), NOW).plan is None and c.pending_tip is not None
    r = c.on_tube(tube("A"), NOW)
    assert r.plan.mode == "photo" and r.plan.inputs["reason"] == "tip_first"
    # the next tube has no tip yet: the delta's task comes from tube A (4 aliquots to dispense)
    r = c.on_tube(tube("B", NOW + 1.0), NOW + 1.0)
    assert r.plan.inputs["release_source"] == "prediction" and r.plan.inputs["step"] == 6
    assert r.decision.prediction.stages["dispense"] > 0


def test_status_change_replans_but_an_unchanged_answer_is_not_republished():
    c = core(mode="stop")
    c.on_status("delta", status(NOW, "used", left=3), NOW)
    first = c.on_tube(tube("A"), NOW).plan
    assert first is not None and first.mode == "stop"
    again = c.on_status("delta", status(NOW, "used", left=3), NOW)     # same task, same answer
    assert again.plan is None and again.rejected is None
    fewer = c.on_status("delta", status(NOW, "used", left=1), NOW)     # less work left: earlier release
    assert fewer.plan is not None and fewer.plan.t_meet_s < first.t_meet_s
    ready = c.on_status("delta", status(NOW, "fresh", pose=(0.15, 0.45, -0.95)), NOW)
    assert ready.plan is not None and ready.plan.mode == "photo"


def test_tip_event_teaches_the_predictor_and_is_reported():
    c = core()
    c.on_status("delta", status(NOW, "used", left=3), NOW)
    pred = c.on_tube(tube("A"), NOW).decision.prediction
    r = c.on_tip(tip(NOW + 0.6 * pred.model_s), NOW + 0.6 * pred.model_s)
    assert r.plan is not None and r.plan.inputs["release_source"] == "tip_event"
    stats = c.predictor.stats()
    assert stats["n"] == 1 and stats["bias_s"] == pytest.approx(0.4 * pred.model_s)
    assert c.predictor.scale < 1.0


def test_faulted_delta_keeps_the_photography_point_and_health_says_why():
    c = core()
    c.on_status("delta", status(NOW, "used", left=2, state="FAULT", fault="encoder lost"), NOW)
    r = c.on_tube(tube("A"), NOW)
    assert r.plan.mode == "photo" and r.plan.inputs["reason"] == "no_delta_state"
    level, msg, values = c.health(NOW)
    assert level == 2 and "encoder lost" in msg and values["delta_state"] == "FAULT"


def test_health_warns_without_or_with_old_status():
    c = core()
    assert c.health(NOW)[0] == 1
    c.on_status("delta", status(NOW, "fresh"), NOW)
    assert c.health(NOW + 0.5)[0] == 0
    level, msg, _ = c.health(NOW + 10.0)
    assert level == 1 and "old" in msg


def test_rejections_change_nothing_and_eviction_forgets_old_tubes():
    c = CoordinatorCore(CELL, CoreConfig(max_tubes=2))
    for i in range(3):
        c.on_tube(tube(f"T{i}", NOW + i), NOW + i)
    assert list(c.tubes) == ["T1", "T2"]
    plans = c.counts["plans"]
    r = c.on_tip(tip(NOW + 2, tube_id="T0"), NOW + 2)
    assert "unknown tube" in r.rejected and c.counts["plans"] == plans and c.counts["rejected"] == 1
    r = c.on_status("delta", payloads.RobotStatus(robot="aubo", stamp_s=NOW, state="IDLE", enabled=True,
                                                  connected=True).to_json(), NOW)
    assert "published on delta/status" in r.rejected
    c.reset()
    assert not c.tubes and c.counts["rejected"] == 0


def test_task_from_status_needs_pose_and_tip():
    st = payloads.RobotStatus.from_json(status(NOW, "used", left=2))
    assert task_from_status(st).aliquots_left == 2
    bare = payloads.RobotStatus(robot="delta", stamp_s=NOW, state="IDLE", enabled=True, connected=True)
    assert task_from_status(bare) is None
    bad = payloads.RobotStatus.from_json(status(NOW, "used").replace('"aliquots_left":0', '"aliquots_left":-1'))
    with pytest.raises(ValueError, match="aliquots_left"):
        task_from_status(bad)


# ------------------------------------------------------------------------------------------------ CLI

# `aliquot interaction solve` puts its point on a config's `layout:`: the paper's sites here
_PAPER_CFG = Path(tempfile.mkdtemp(prefix="paper_layout_")) / "cell.yaml"
_PAPER_CFG.write_text(yaml.safe_dump(CELL.raw))
PAPER = ["interaction", "solve", "--t0", "9", "--t1", "0.53", "--v0", "0.3", "--v1", "0.0375", "--a", "0.01",
         "--x0", "0.15", "--y0", "0.45", "--y1", "0.5", "--config", str(_PAPER_CFG)]


@pytest.mark.parametrize("mode, t, y", [("motion", 9.92, 0.218), ("stop", 9.716, 0.296), ("photo", 9.527, 0.5)])
def test_cli_solve_json(capsys, mode, t, y):
    assert cli_main([*PAPER, "--mode", mode, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"t_meet_s", "point_m", "mode", "peak_speed_mps", "saved_s"} <= set(out)
    assert out["mode"] == mode and out["t_meet_s"] == pytest.approx(t, abs=0.001)
    assert out["point_m"] == pytest.approx([0.0, y, -0.90], abs=0.0005)


def test_cli_plot_and_bad_input(tmp_path, capsys):
    fig = tmp_path / "fig37.png"
    assert cli_main([*PAPER, "--mode", "motion", "--plot", str(fig)]) == 0
    assert fig.stat().st_size > 10_000 and fig.read_bytes()[:4] == b"\x89PNG"
    assert "t = 9.920 s" in capsys.readouterr().out
    assert cli_main([*PAPER[:9], "0.5", *PAPER[10:], "--mode", "stop"]) == 2     # v1 = 0.5 > v0
    assert "faster" in capsys.readouterr().err


def test_cli_console_script_runs():
    exe = Path(sys.executable).parent / "aliquot"
    out = subprocess.run([str(exe), *PAPER, "--mode", "motion", "--json"], capture_output=True, text=True,
                         timeout=60, check=True)
    assert json.loads(out.stdout)["point_m"][1] == pytest.approx(0.218, abs=0.0005)
