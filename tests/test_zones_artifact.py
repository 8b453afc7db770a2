"""The zones artifact (built once per session by the zones_dir fixture) and the ZoneGuard on it."""
from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from aliquot_planner.config import CellConfig, load_cell_config
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones import artifact, serial
from aliquot_planner.zones.grid import cell_of
from aliquot_planner.zones.guard import ZoneArtifactError, ZoneGuard
from aliquot_planner.zones.scenarios import PAPER_TABLE1


@pytest.fixture(scope="module")
def cell() -> CellConfig:
    return load_cell_config()


@pytest.fixture(scope="module")
def art(zones_dir):
    return artifact.load(zones_dir)


@pytest.fixture(scope="module")
def guard(zones_dir, cell) -> ZoneGuard:
    return ZoneGuard.load(zones_dir, cell)


def test_json_holds_the_contract(zones_dir, cell):
    meta = json.loads((zones_dir / "zones.json").read_text())
    assert meta["config_sha256"] == cell.sha256
    assert len(meta["placement_O_m"]) == 3 and meta["placement_O_m"][0] < 0 and meta["placement_O_m"][1] == 0
    assert meta["home_m"][:2] == [0.0, 0.0] and meta["home_m"][2] < 0
    for mode in ("none", "rack", "tube"):
        for ctx in ("alone", "home", "dosing"):
            ours, paper = meta["volumes_m3"]["aubo"][mode][ctx], PAPER_TABLE1[mode][ctx]
            assert 0.6 * paper < ours < 1.4 * paper, (mode, ctx, ours, paper)
        # the delta's zone and the table only ever take volume away
        v = meta["volumes_m3"]["aubo"][mode]
        assert v["alone"] > v["interaction"] > v["home"] > v["dosing"]
    assert set(meta["reduction_pct"]) == {"home", "dosing"}
    assert meta["delta_m"] == 0.05 and meta["timings_s"]["total_s"] > 0


def test_zones_do_not_intersect_fig21(art):
    """Fig. 21: the AUBO's zone of each scenario never meets the delta's zone of that scenario."""
    a = art.arrays
    for ci, s in ((1, "home"), (2, "dosing")):
        for m in serial.MODES:
            B = ((a["aubo_B_bits"] >> serial.bit(m, ci, 4)) & 1).astype(bool)
            assert B.any()
            assert not (B & a[f"delta_{s}_B"]).any()


def test_aubo_zone_is_conservative(art, cell):
    """Surface points of the links of admitted AUBO configurations lie in the AUBO's zone cells."""
    rng = np.random.default_rng(3)
    g, O, grid = cell.aubo, np.array(art.meta["placement_O_m"]), art.grid
    B = ((art.arrays["aubo_B_bits"] >> serial.bit("none", 0, 4)) & 1).astype(bool)
    W = ((art.arrays["aubo_W_bits"] >> serial.bit("none", 0, 4)) & 1).astype(bool)
    step = art.meta["params"]["aubo_joint_step_rad"]
    q = rng.integers(-11, 12, (400, 6)) * step
    q[:, 5] = 0.0
    seg, radii = ak.link_segments(q, g, O)
    from aliquot_planner.zones.segments import links_intersect
    ok = ~links_intersect(seg, radii, serial.AUBO_PAIRS)
    assert ok.sum() > 100
    P = seg[ok, -1, 1]
    # W counts the cells the workspace touches (reach.touching_workspace_bits): a lattice P lies in a W cell
    assert W[tuple(grid.local(cell_of(P, grid.delta)).T)].all()
    u = rng.normal(size=(ok.sum(), 8, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    t = rng.uniform(size=(ok.sum(), 8, 1))
    pts = seg[ok, :, 0] + t * (seg[ok, :, 1] - seg[ok, :, 0]) + radii[None, :, None] * u
    assert B[tuple(grid.local(cell_of(pts.reshape(-1, 3), grid.delta)).T)].all()


# ---------------------------------------------------------------------------------------------- guard


def _delta_q(cell, pts):
    th, ok = dk.ik(np.asarray(pts, float), cell.delta)
    assert ok.all()
    return th


def test_guard_accepts_paths_inside_and_refuses_outside(guard, cell, art):
    home = np.array(art.meta["home_m"])
    q_home = _delta_q(cell, [home])
    assert guard.check_path("delta", q_home, "home").ok
    # leaving home while the scenario is home: the first violating sample, link and cell are named
    path = _delta_q(cell, [home, [0.25, 0.1, -0.8]])
    r = guard.check_path("delta", path, "home")
    assert not r.ok and r.sample_index is not None and r.sample_index > 0 and r.link in dk.LINK_NAMES
    assert r.cell is not None and not art.arrays["guard_delta_home"][tuple(np.subtract(r.cell, art.grid.lo))]
    # dosing: the layout's dosing work is accepted, a move off it (toward the photography point) refused
    from aliquot_planner.zones import dosing_work
    tips = [t for _, path in dosing_work.dosing_paths(cell, None) for t in path[:: max(1, len(path) // 4)]]
    work = _delta_q(cell, [np.add(t, [0, 0, cell.delta.tool_length]) for t in tips])
    for i in range(len(work)):
        assert guard.check_path("delta", work[i], "dosing").ok, tips[i]
    new = np.asarray(cell.raw["layout"]["new_tips_m"], float) + [0, 0, cell.delta.tool_length]
    photo = np.asarray(cell.raw["layout"]["photo_point_m"], float) + [0, 0, 0.05 + cell.delta.tool_length]
    across = _delta_q(cell, [new, photo])
    r = guard.check_path("delta", across, "dosing")
    assert not r.ok and 0 < r.path_param < 1
    assert guard.check_path("delta", across, "interaction").ok
    # the tool may not come nearer the table than its radius plus table.clearance_m (exact distance), any scenario
    zt = art.meta["table_surface_z_m"]
    tool_r = cell.delta.link_radius["tool"]
    c = art.meta["guard"]["table_clearance_m"]
    ok_low = _delta_q(cell, [[0.15, 0.0, zt + tool_r + c + 0.002 + cell.delta.tool_length]])
    assert guard.check_path("delta", ok_low, "interaction").ok
    low = _delta_q(cell, [[0.15, 0.0, zt + 0.3], [0.15, 0.0, zt + tool_r + c - 0.002 + cell.delta.tool_length]])
    r = guard.check_path("delta", low, "interaction")
    assert not r.ok and r.link == "tool" and "table" in r.reason and r.margin_m == pytest.approx(-0.002, abs=1e-4)


def test_guard_aubo_keep_out(guard, cell, art):
    # reaching into the delta's home zone over the table centre
    q_in = np.array([[0.0, 0.5, -0.5, 0.0, 0.0, 0.0]])
    r = guard.check_path("aubo", q_in, "home")
    assert not r.ok and r.link in ak.LINK_NAMES
    assert art.arrays["guard_aubo_home"][tuple(np.subtract(r.cell, art.grid.lo))]
    # folded up, turned away from the delta (its shoulder offset toward -x, the forearm over the -y side of the
    # base): free in every scenario. In dosing only theta1 in about [-2.9, -2.2] rad is free for this pose: the
    # delta's zone there holds its -x chain's arm and rods, which hang over the AUBO's side in every position.
    q_away = np.array([[-2.3, 1.0, -1.7, 0.0, 1.0, 0.0], [-2.6, 1.0, -1.7, 0.2, 1.0, 0.0]])
    for s in ("home", "dosing", "interaction"):
        assert guard.check_path("aubo", q_away, s).ok, s
    # a rack must be carried flange-down (Eq. 16)
    r = guard.check_path("aubo", q_away, "home", carrying="rack")
    assert not r.ok and "Eq. 16" in r.reason


def test_guard_refuses_bad_input(guard):
    assert "non-finite" in guard.check_path("aubo", [[0, np.nan, 0, 0, 0, 0]], "home").reason
    assert not guard.check_path("aubo", np.zeros((2, 5)), "home").ok
    assert not guard.check_path("delta", np.zeros((2, 6)), "home").ok
    assert "limit" in guard.check_path("delta", [[0.0, 0.0, 3.0]], "interaction").reason
    assert "limit" in guard.check_path("aubo", [[0, 0, 0, 0, 0, 3.2]], "interaction").reason
    assert not guard.check_path("aubo", np.zeros((1, 6)), "lunch").ok
    assert not guard.check_path("robot", np.zeros((1, 6)), "home").ok
    assert not guard.check_path("aubo", [[np.inf] * 6], "home").ok


def test_guard_samples_finer_than_half_delta(guard, cell):
    """A path with far-apart configurations is densified: no link point moves more than δ/2 per sample."""
    q = np.array([[2.9, 1.2, -2.2, 0.0, 1.0, 0.0], [-2.9, 0.2, -0.4, 1.0, -1.0, 0.0]])
    qs, _, seg, _ = guard._densify("aubo", q)
    assert len(qs) > 20
    step = np.linalg.norm(seg[1:] - seg[:-1], axis=-1).max()
    assert step <= guard.grid.delta / 2 + 1e-9


def test_guard_refuses_a_stale_or_missing_artifact(zones_dir, cell, tmp_path):
    with pytest.raises(ZoneArtifactError, match="missing|no zones"):
        ZoneGuard.load(tmp_path / "nowhere", cell)
    other = dataclasses.replace(cell, raw={**cell.raw, "zones": {**cell.raw["zones"], "delta_m": 0.04}})
    with pytest.raises(ZoneArtifactError, match="rebuild"):
        ZoneGuard.load(zones_dir, other)
    bad = tmp_path / "bad"
    shutil.copytree(zones_dir, bad, ignore=shutil.ignore_patterns("figures"))
    (bad / "zones.npz").write_bytes(b"not a zip")
    with pytest.raises(ZoneArtifactError, match="unreadable"):
        ZoneGuard.load(bad, cell)


def test_guard_time_per_motion(guard, cell):
    """A 1 s motion of each robot (as the drivers send them) is checked; timing is printed by bench/zones.py."""
    t = np.linspace(0, 1, 50)[:, None]
    qa = np.array([-2.3, 1.0, -1.7, 0.0, 1.0, 0.0]) + t * np.array([-0.3, 0.0, 0.0, 0.2, 0.0, 0.0])  # as q_away
    r = guard.check_path("aubo", qa, "dosing")
    assert r.ok and 2 <= r.n_samples <= 50   # thinned to what keeps the δ/2 bound


def test_if_stale_rebuilds_an_artifact_of_older_build_code(zones_dir, cell, tmp_path):
    # A build-code change (the placement, a kernel) must not leave `make test` on yesterday's artifact.
    shutil.copytree(zones_dir, tmp_path / "z")
    assert artifact.is_current(tmp_path / "z", cell.sha256)
    meta = json.loads((tmp_path / "z" / artifact.JSON).read_text())
    meta["code_sha256"] = "0" * 64
    (tmp_path / "z" / artifact.JSON).write_text(json.dumps(meta))
    assert not artifact.is_current(tmp_path / "z", cell.sha256)
    ZoneGuard.load(tmp_path / "z", cell)        # the drivers still load it: only the config hash binds them


def test_guard_exempts_the_fixed_height_base_and_shoulder_from_the_table(guard, cell):
    # The base (O -> D) stands on the table and the shoulder (D -> E) at a height no joint changes: they are
    # not checked against the table (else every configuration would be refused); a moving link is, exactly.
    q = np.array([[-2.3, 1.0, -1.7, 0.0, 1.0, 0.0], [-2.6, 1.0, -1.7, 0.2, 1.0, 0.0]])
    assert guard.check_path("aubo", q, "interaction").ok
    seg, r = ak.link_segments(q[:1], cell.aubo, guard.base)
    from aliquot_planner.zones import obstacles
    assert obstacles.capsule_box_gaps(seg[:, :1], r[:1], guard.obstacles[0])[0, 0] < 0   # the base is on it
    down = np.array([[-2.3, -0.6, 0.0, 0.0, 0.0, 0.0]])      # the arm stretched down over the table
    r = guard.check_path("aubo", down, "interaction")
    assert not r.ok and "table" in r.reason and r.link not in ("base", "shoulder")


def test_the_guard_dosing_zone_is_the_layouts_dosing_work_off_the_pedestal(art, cell):
    # The guard's dosing zone is the delta's work at the layout's sites; the AUBO's base and shoulder, swept over
    # theta1, hold none of it, so the guard passes the mounted links at every theta1 in the dosing scenario.
    from aliquot_planner.zones.build import mounted_sweep_cells
    pedestal = mounted_sweep_cells(art.grid, cell.aubo, np.array(art.meta["placement_O_m"]), serial.MOUNTED_LINKS)
    assert pedestal.sum() > 20
    a = art.arrays
    assert not (pedestal & a["delta_dosing_B"]).any()
    assert not (pedestal & a["guard_delta_dosing"]).any()
    assert np.array_equal(a["guard_aubo_dosing"], a["guard_delta_dosing"])
    assert a["guard_delta_dosing"].sum() < a["delta_dosing_B"].sum()   # far less than Table 1's x >= 0 half
    g = ZoneGuard(art.grid, {**a, "guard_aubo_dosing": a["guard_aubo_dosing"] & pedestal}, cell, art.meta)
    for t1 in np.linspace(cell.aubo.joint_min[0], cell.aubo.joint_max[0], 37):
        q = np.array([[t1, 1.3, 0.0, 0.0, 0.0, 0.0]])
        assert g.check_path("aubo", q, "dosing").ok, t1
    assert art.meta["delta_positions"]["dosing_dropped_at_aubo_mount"] > 0   # Table 1's rule still drops some


def test_the_guard_interaction_zone_is_every_delta_position_clear_of_the_table(art, cell):
    # The interaction zone holds the inflated links of every admissible position whose links keep the clearance
    # from the table (exact distance), and the dosing and home zones.
    from aliquot_planner.zones import obstacles, workspace
    from aliquot_planner.zones.build import zone_params
    prm = zone_params(cell)
    ds = workspace.delta_set(workspace.delta_position_grid(cell.delta, prm["delta_position_step_m"]), cell.delta,
                             prm["ball_joint_max_skew_rad"])
    box = obstacles.static_obstacles(cell, art.meta["table_surface_z_m"])[0]
    gaps = np.stack([obstacles.capsule_box_gaps(ds.seg[:, j:j + 1], ds.radii[j:j + 1], box)[:, 0]
                     for j in range(ds.seg.shape[1])], 1)
    usable = gaps.min(1) >= art.meta["guard"]["table_clearance_m"]
    assert art.meta["guard"]["interaction_positions"] == int(usable.sum())
    zone = workspace.zone_fig9(art.grid, ds.seg[usable], ds.radii + prm["guard_margin_m"])
    a = art.arrays
    assert np.array_equal(a["guard_delta_interaction"], zone | a["guard_delta_dosing"] | a["guard_delta_home"])
    assert not a["guard_aubo_interaction"].any()
