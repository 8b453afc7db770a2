"""The whole cycle checked offline against the real zones artifact before anything moves: every motion of
every strategy turned into joints and passed through ZoneGuard under the scenario active at its start, the
delta's joint rates within the driver's limit, and both robots' links compared sample by sample, the AUBO's
gripper and the tube it holds included (no contact). Run on cell.yaml's Figure 26 layout, the one the demo and
the end-to-end test use, with the dosing scenario in force while the delta doses."""
from pathlib import Path

import pytest
import yaml

from aliquot_planner.cell import experiments as ex
from aliquot_planner.cell import plancheck
from aliquot_planner.config import load_cell_config
from aliquot_planner.demo import time_scale_of
from aliquot_planner.zones.guard import ZoneGuard

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cell_run(tmp_path_factory, zones_dir):
    demo = yaml.safe_load((ROOT / "config" / "demo.yaml").read_text())
    assert "layout_override" not in demo, "the demo runs cell.yaml's layout"
    p = ROOT / "config" / "cell.yaml"
    cell = load_cell_config(p)
    return p, cell, ZoneGuard.load(zones_dir, cell), float(demo["time_scale"]), demo


@pytest.mark.parametrize("strategy", ["photo", "stop", "photo_motion", "motion"])
def test_cycle_passes_the_guard_and_never_touches(cell_run, zones_dir, strategy):
    path, cell, guard, _k, demo = cell_run
    setup = ex.load_setup(path, None, zones_dir, time_scale_of(demo, strategy), cell=cell)
    a = demo.get("aubo_driver", {})
    sim, rep = plancheck.check(setup.model(strategy, 4.0, 2), ex.tube_list(2), cell, guard,
                               aubo_v=float(a.get("max_joint_speed_rad_s", 1.0)),
                               aubo_a=float(a.get("max_joint_accel_rad_s2", 3.0)))
    assert rep.refusals == []
    assert rep.contacts == 0 and rep.min_gap_m > 0.0, rep.min_gap_at
    assert len(sim.cycle_times()) == 2
    print(f"{strategy}: {rep.motions} motions, least gap {rep.min_gap_m * 1e3:.1f} mm at {rep.min_gap_at}")


def test_a_motion_into_the_table_is_found(cell_run, zones_dir):
    """The check is real: the same cycle with the rack tubes gripped 12 cm lower hits the table zone."""
    import dataclasses

    path, cell, guard, k, _ = cell_run
    setup = ex.load_setup(path, None, zones_dir, k, cell=cell)
    low = dataclasses.replace(setup, params=dataclasses.replace(setup.params, grip_below_mouth_m=0.17))
    _, rep = plancheck.check(low.model("photo", 4.0, 1), ex.tube_list(1), cell, guard, aubo_v=2.5, aubo_a=12.0)
    assert any("table" in r[4] or "zone" in r[4] for r in rep.refusals), rep.refusals
