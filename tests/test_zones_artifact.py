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
    # dosing: fine on the dosing side, refused when it crosses to x < 0 (platform heights above the table z_O)
    z = art.meta["table_surface_z_m"] + 0.31
    dosing = _delta_q(cell, [[0.2, 0.08, z], [0.15, -0.08, z - 0.01], [0.12, 0.0, z]])
    assert guard.check_path("delta", dosing, "dosing").ok
    across = _delta_q(cell, [[0.2, 0.08, z], [-0.2, 0.08, z]])
    r = guard.check_path("delta", across, "dosing")
    assert not r.ok and 0 < r.path_param < 1
    assert guard.check_path("delta", across, "interaction").ok
    # the tool may not reach the table's cells (z_O) in any scenario
    low = _delta_q(cell, [[0.15, 0.0, z - 0.05], [0.15, 0.0, art.meta["table_surface_z_m"] + 0.06]])
    r = guard.check_path("delta", low, "interaction")
    assert not r.ok and r.link == "tool"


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


def test_refined_placement_is_lattice_free_and_keeps_the_dosing_workspace(tmp_path):
    # zones.placement: refined puts O at the bisected extremes; the delta's dosing positions whose links reach
    # into the AUBO's fixed base link are dropped there (without that, every dosing entry of Table 1 was 0).
    import yaml

    from aliquot_planner.config import repo_root
    from aliquot_planner.zones.build import build
    raw = yaml.safe_load((repo_root() / "config" / "cell.yaml").read_text())
    raw["zones"]["placement"] = "refined"
    p = tmp_path / "cell.yaml"
    p.write_text(yaml.safe_dump(raw))
    _, _, meta = build(load_cell_config(p), None, progress=False)
    assert meta["placement_O_m"] == meta["placement_refined"]["placement_O_m"]
    assert meta["placement_O_m"] != meta["placement_lattice"]["placement_O_m"]
    assert meta["delta_positions"]["dosing_dropped_at_aubo_mount"] > 0
    v = meta["volumes_m3"]["aubo"]
    for mode in ("none", "rack", "tube"):
        assert 0.6 * PAPER_TABLE1[mode]["dosing"] < v[mode]["dosing"] < 1.4 * PAPER_TABLE1[mode]["dosing"]


def test_guard_exempts_the_fixed_height_base_and_shoulder_from_the_table(art, cell):
    # The table's cell layer can lie up to δ/2 above the AUBO's base, inside the shoulder's cell threshold: the
    # shoulder (D -> E, at a height no joint changes) would then "hit" the table in every configuration. Put the
    # table's cells where the base and the shoulder are: the guard still passes the arm, and refuses it when
    # the same cells hold a link that moves (the forearm's).
    from aliquot_planner.zones.spherocylinder import rasterise
    q = np.array([[-2.3, 1.0, -1.7, 0.0, 1.0, 0.0], [-2.6, 1.0, -1.7, 0.2, 1.0, 0.0]])
    O = np.array(art.meta["placement_O_m"])
    dense = q[0] + np.linspace(0.0, 1.0, 200)[:, None] * (q[1] - q[0])    # every sample the guard may check
    seg, radii = ak.link_segments(dense, cell.aubo, O)
    others = rasterise(art.grid, seg[:, 2:], radii[2:])
    mounted = rasterise(art.grid, seg[:, :2], radii[:2]) & ~others       # cells of the base and shoulder only
    assert mounted.any()
    moving = rasterise(art.grid, seg[:1, 4:5], radii[4:5])
    for cells, ok in ((mounted, True), (moving, False)):
        arrays = {k: v.copy() for k, v in art.arrays.items()}
        arrays["table"] |= cells
        for s in ("home", "dosing", "interaction"):
            arrays[f"guard_aubo_{s}"] |= cells
        g = ZoneGuard(art.grid, arrays, cell, art.meta)
        for s in ("home", "dosing", "interaction"):
            r = g.check_path("aubo", q, s)
            assert r.ok == ok, (s, r.reason)


def test_the_delta_keeps_off_the_aubo_pedestal_in_the_dosing_scenario(art, cell):
    # The AUBO's base and shoulder, swept over theta1, hold no cell of the delta's dosing zone: not Table 1's,
    # not the guard's (inflated) one. A delta cell there shut the AUBO out of a sector of theta1, and the
    # dosing column of Table 1 then did not converge in the position step.
    from aliquot_planner.zones.build import mounted_sweep_cells
    pedestal = mounted_sweep_cells(art.grid, cell.aubo, np.array(art.meta["placement_O_m"]), serial.MOUNTED_LINKS)
    assert pedestal.sum() > 20
    a = art.arrays
    assert not (pedestal & a["delta_dosing_B"]).any()
    assert not (pedestal & a["guard_delta_dosing"]).any()
    assert not (pedestal & a["guard_aubo_dosing"] & ~a["table"]).any()
    # and the guard passes the mounted links at every theta1 in the dosing scenario (the rest of the arm up)
    g = ZoneGuard(art.grid, {**a, "guard_aubo_dosing": a["guard_aubo_dosing"] & pedestal}, cell, art.meta)
    for t1 in np.linspace(cell.aubo.joint_min[0], cell.aubo.joint_max[0], 37):
        q = np.array([[t1, 1.3, 0.0, 0.0, 0.0, 0.0]])
        assert g.check_path("aubo", q, "dosing").ok, t1
    # the delta's dosing positions that reach into the pedestal were dropped (there are such positions)
    assert art.meta["delta_positions"]["dosing_dropped_at_aubo_mount"] > 0


def test_the_guard_interaction_zone_is_every_delta_position_clear_of_the_table(art, cell):
    # The dosing zone keeps off the AUBO's pedestal, the interaction zone does not: it holds the inflated
    # links of every admissible position whose links clear the table (the pedestal-dropped ones included).
    from aliquot_planner.zones import workspace
    from aliquot_planner.zones.build import zone_params
    prm = zone_params(cell)
    ds = workspace.delta_set(workspace.delta_position_grid(cell.delta, prm["delta_position_step_m"]), cell.delta,
                             prm["ball_joint_max_skew_rad"])
    r = ds.radii + prm["guard_margin_m"]
    usable, zone = workspace.zone_fig11(art.grid, ds.seg, r, art.arrays["table"])
    assert art.meta["delta_positions"]["clear_of_table"] == int(usable.sum())
    assert np.array_equal(art.arrays["guard_delta_interaction"], zone & ~art.arrays["table"])
    assert (art.arrays["guard_delta_interaction"] & ~art.arrays["guard_delta_dosing"]).any()
