"""`aliquot zones check`: the ZoneGuard the drivers call, on JSON-lines joint paths, one JSON line per path."""
import json
import subprocess
import sys

import numpy as np

from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import delta as dk


def _run(zones_dir, tmp_path, robot, scenario, lines, *extra):
    f = tmp_path / "paths.jsonl"
    f.write_text("\n".join(lines) + "\n")
    res = subprocess.run([sys.executable, "-m", "aliquot_planner.cli.main", "zones", "check", "--zones",
                          str(zones_dir), "--robot", robot, "--scenario", scenario, "--paths", str(f), "--json",
                          *extra], capture_output=True, text=True, cwd=repo_root(), timeout=300)
    return res.returncode, [json.loads(x) for x in res.stdout.splitlines() if x.strip()]


def test_check_answers_as_the_guard(zones_dir, tmp_path):
    cell = load_cell_config()
    lay = cell.raw["layout"]
    new = np.add(lay["new_tips_m"], [0, 0, cell.delta.tool_length])
    used = np.add(lay["used_tips_m"], [0, 0, cell.delta.tool_length])
    photo = np.add(lay["photo_point_m"], [0, 0, 0.07 + cell.delta.tool_length])
    q_ok = dk.ik(np.array([new, used]), cell.delta)[0].tolist()
    q_off = dk.ik(np.array([new, photo]), cell.delta)[0].tolist()
    rc, rows = _run(zones_dir, tmp_path, "delta", "dosing", [json.dumps(q_ok), json.dumps(q_off), "[1, 2", "",
                                                             json.dumps([[0.0, float("nan"), 0.0]]).replace("NaN", "1e999")])
    assert rc == 1
    assert [r["line"] for r in rows] == [1, 2, 3, 5]
    assert rows[0] == {"line": 1, "ok": True, "reason": "ok"}
    assert not rows[1]["ok"] and rows[1]["link"] in dk.LINK_NAMES and rows[1]["sample"] is not None
    assert "leaves the dosing zone" in rows[1]["reason"] and len(rows[1]["cell"]) == 3
    assert not rows[2]["ok"] and "malformed JSON" in rows[2]["reason"]
    assert not rows[3]["ok"] and "non-finite" in rows[3]["reason"]
    rc, rows = _run(zones_dir, tmp_path, "delta", "interaction", [json.dumps(q_off)])
    assert rc == 0 and rows[0]["ok"]


def test_check_with_what_the_aubo_carries_and_a_bad_artifact(zones_dir, tmp_path):
    q = [[0.5, 1.147, 0.218, -1.365, -np.pi / 2, -2.486]]   # tube upright, every link well above the table
    rc, rows = _run(zones_dir, tmp_path, "aubo", "interaction", [json.dumps(q)], "--carrying", "rack")
    assert rc == 1 and "Eq. 16" in rows[0]["reason"]
    rc, rows = _run(zones_dir, tmp_path, "aubo", "interaction", [json.dumps(q)], "--carrying", "tube")
    assert rc == 0 and rows[0]["ok"], rows
    rc, rows = _run(tmp_path / "nowhere", tmp_path, "aubo", "home", [json.dumps(q)])
    assert rc == 2 and not rows[0]["ok"] and "cannot load the zones" in rows[0]["reason"]
