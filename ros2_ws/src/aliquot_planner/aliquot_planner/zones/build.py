"""The zone build of Section 4 (Fig. 12): delta workspace → AUBO placement and delta home → delta zones per
scenario → table cells → AUBO workspaces and zones alone and given (delta zone ∪ table) → Table 1.

`build(cell, out_dir)` writes the artifact (zones.npz, zones.json); figures are drawn by figures.py.
"""
from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aliquot_planner.config import AuboGeometry, CellConfig, zone_inputs
from aliquot_planner.kinematics import aubo as aubo_kin
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones import artifact, dosing_work, extremes, obstacles, placement, serial, workspace
from aliquot_planner.zones import reach as cell_search
from aliquot_planner.zones.grid import Grid, cell_of
from aliquot_planner.zones.progress import Progress
from aliquot_planner.zones.scenarios import (
    AUBO_CONTEXTS,
    PAPER_HOME_M,
    PAPER_PLACEMENT_O_M,
    PAPER_REDUCTION_PCT,
    PAPER_TABLE1,
)
from aliquot_planner.zones.spherocylinder import rasterise

#: Obstacle bits of each AUBO context (Table 1 columns + interaction).
CTX_BITS = np.array([0, serial.BIT_TABLE | serial.BIT_HOME, serial.BIT_TABLE | serial.BIT_DOSING,
                     serial.BIT_TABLE], np.uint8)


def zone_params(cell: CellConfig, delta_m: float | None = None) -> dict[str, Any]:
    """Build inputs from the `zones:` (and `delta:`) sections, with their defaults."""
    z = cell.section("zones")
    d = cell.section("delta")
    p = {
        "delta_m": float(delta_m if delta_m is not None else z.get("delta_m", 0.05)),
        "delta_position_step_m": float(z.get("delta_position_step_m", 0.025)),
        "aubo_joint_step_rad": float(z.get("aubo_joint_step_rad", math.radians(15))),
        "aubo_tube_step_rad": float(z.get("aubo_tube_step_rad", math.radians(15))),
        "aubo_rack_step_rad": float(z.get("aubo_rack_step_rad", math.radians(5))),
        "aubo_redundancy_step_rad": float(z.get("aubo_redundancy_step_rad", math.radians(20))),
        "aubo_redundancy_coarse_factor": int(z.get("aubo_redundancy_coarse_factor", 3)),
        "aubo_rack_cone_ring": int(z.get("aubo_rack_cone_ring", 8)),
        "placement": str(z.get("placement", "refined")),
        "aubo_workspace_membership": str(z.get("aubo_workspace_membership", "touch")),
        "home_tolerance_m": float(z.get("home_tolerance_m", 0.01)),
        "guard_margin_m": float(z.get("guard_margin_m", 0.02)),
        "dosing_work_tolerance_m": float(z.get("dosing_work_tolerance_m", 0.02)),
        "delta_keep_off_aubo_links": int(z.get("delta_keep_off_aubo_links", serial.MOUNTED_LINKS)),
        "ball_joint_max_skew_rad": d.get("ball_joint_max_skew_rad"),
        "threads": int(z.get("threads", 2)),
    }
    if p["ball_joint_max_skew_rad"] is not None:
        p["ball_joint_max_skew_rad"] = float(p["ball_joint_max_skew_rad"])
    if p["placement"] not in ("lattice", "refined"):
        raise ValueError(f"zones.placement must be 'lattice' or 'refined', got {p['placement']!r}")
    if p["aubo_workspace_membership"] not in ("centre", "touch"):
        raise ValueError("zones.aubo_workspace_membership must be 'centre' or 'touch', "
                         f"got {p['aubo_workspace_membership']!r}")
    if p["aubo_rack_cone_ring"] < 0:
        raise ValueError(f"zones.aubo_rack_cone_ring must be >= 0, got {p['aubo_rack_cone_ring']}")
    if not 0 <= p["delta_keep_off_aubo_links"] <= 8:
        raise ValueError(f"zones.delta_keep_off_aubo_links must be 0..8, got {p['delta_keep_off_aubo_links']}")
    if p["aubo_redundancy_coarse_factor"] < 1:
        raise ValueError(f"zones.aubo_redundancy_coarse_factor must be >= 1, got {p['aubo_redundancy_coarse_factor']}")
    for k in ("delta_m", "delta_position_step_m", "aubo_joint_step_rad", "aubo_tube_step_rad",
              "aubo_rack_step_rad", "aubo_redundancy_step_rad"):
        if not (p[k] > 0 and math.isfinite(p[k])):
            raise ValueError(f"zones.{k} must be a positive number, got {p[k]}")
    return p


def table_cells(grid: Grid, cell: CellConfig, z_surface: float) -> np.ndarray:
    """Cells (Eq. 18) of the table's top surface: the rectangle of `table:` at height z_surface [m]."""
    t = cell.section("table")
    sx, sy = float(t["size_x_m"]), float(t["size_y_m"])
    cx, cy = (float(v) for v in t["centre_xy_m"])
    lo = cell_of(np.array([cx - sx / 2, cy - sy / 2, z_surface]), grid.delta)
    hi = cell_of(np.array([cx + sx / 2, cy + sy / 2, z_surface]), grid.delta)
    xs, ys = np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    cells = np.stack([X.ravel(), Y.ravel(), np.full(X.size, lo[2])], -1)
    return grid.from_cells(cells)


def _concurrently(threads: int, *calls: tuple) -> list:
    """Results of calls (fn, *args), run on up to `threads` threads (the compiled kernels release the GIL)."""
    if threads <= 1 or len(calls) == 1:
        return [fn(*args) for fn, *args in calls]
    with ThreadPoolExecutor(max_workers=min(threads, len(calls))) as pool:
        futures = [pool.submit(fn, *args) for fn, *args in calls]
        return [f.result() for f in futures]


def mounted_sweep_cells(grid: Grid, g: AuboGeometry, O: np.ndarray, n_links: int,
                        step: float = math.radians(1.0)) -> np.ndarray:
    """Cells of the AUBO's first n_links links (base, shoulder) over θ1's whole range: its pedestal.

    The delta's dosing positions must keep their links out of these. The base and the shoulder stand at
    heights no joint changes and every configuration holds them somewhere on this sweep, so a delta link in
    it shuts the AUBO out of a whole sector of θ1. Keeping the delta off the base alone (n_links = 1) left
    its zone free to hug the shoulder's sweep: each halving of the position step then added a cell or two
    there and took 3-5 % off Table 1's dosing column (not converged).
    """
    if n_links == 0:
        return grid.empty()
    q = np.zeros((int(np.ceil((g.joint_max[0] - g.joint_min[0]) / step)) + 1, 6))
    q[:, 0] = np.linspace(g.joint_min[0], g.joint_max[0], len(q))
    seg, r = aubo_kin.link_segments(q, g, O)
    return rasterise(grid, seg[:, :n_links], r[:n_links])


def home_links(cell: CellConfig, P_h: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Link axes (N, 13, 2, 3) and radii of the delta at P_h and the 26 positions ±tol [m] about it (those it
    can reach: at the top of the axis the tolerance is kept below P_h only)."""
    off = np.stack(np.meshgrid(*[np.array([-tol, 0.0, tol])] * 3, indexing="ij"), -1).reshape(-1, 3)
    home_p = P_h + off
    th, ok = dk.ik(home_p, cell.delta)
    ok &= dk.within_limits(th, cell.delta)
    return dk.link_segments(th[ok], home_p[ok], cell.delta)


@dataclass
class GuardZones:
    """The guard's arrays (scenarios.GUARD_ZONES) and what zones.json says of them."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def guard_zones(cell: CellConfig, prm: dict[str, Any], ds: workspace.DeltaSet, P_h: np.ndarray, O: np.ndarray,
                table_z: float, grid: Grid) -> GuardZones:
    """The zones ZoneGuard enforces, on the artifact's grid:

    * interaction: every admissible delta position whose links keep table.clearance_m from the table
      (exact capsule-to-box distance), links inflated by guard_margin_m so that positions between the
      lattice points are covered; with the dosing and home zones in it, so a switch to interaction never
      strands the delta;
    * dosing: the work safety zone of the delta's actual dosing positions and paths (dosing_work.py);
    * home: P_h's links inflated by the servo tolerance.
    The delta keeps in and the AUBO keeps out of the same array. The table and the fixtures are no cells
    here: the guard checks them exactly (obstacles.py), both robots."""
    box = obstacles.static_obstacles(cell, table_z)[0]
    clearance = obstacles.table_clearance(cell)
    eps = prm["guard_margin_m"]
    gaps = obstacles.capsule_box_gaps(ds.seg.reshape(-1, *ds.seg.shape[2:])[:, None], np.zeros(1), box)
    gaps = gaps.reshape(len(ds.p), -1) - ds.radii[None, :]
    usable = gaps.min(axis=1) >= clearance
    tol = prm["home_tolerance_m"]
    hseg, hr = home_links(cell, P_h, tol)
    home = rasterise(grid, hseg, hr + tol)
    keep_off = mounted_sweep_cells(grid, cell.aubo, O, prm["delta_keep_off_aubo_links"])
    home_tip = P_h - np.array([0.0, 0.0, cell.delta.tool_length])
    dosing, n_work = dosing_work.dosing_work_zone(grid, cell, home_tip, prm["dosing_work_tolerance_m"], box,
                                                  clearance, keep_off, prm["ball_joint_max_skew_rad"])
    interaction = workspace.zone_fig9(grid, ds.seg[usable], ds.radii + eps) | dosing | home
    arrays = {"guard_delta_home": home, "guard_delta_dosing": dosing, "guard_delta_interaction": interaction,
              "guard_aubo_home": home.copy(), "guard_aubo_dosing": dosing.copy(),
              "guard_aubo_interaction": grid.empty()}
    meta = {"table_clearance_m": clearance,
            "dosing_work_tolerance_m": prm["dosing_work_tolerance_m"], "dosing_work_samples": n_work,
            "dosing_work_paths": [name for name, _ in dosing_work.dosing_paths(cell, home_tip)],
            "interaction_positions": int(usable.sum()),
            "volumes_m3": {k: grid.volume_m3(v) for k, v in arrays.items()}}
    return GuardZones(arrays, meta)


def _aubo_reach_bound(cell: CellConfig) -> float:
    """Upper bound [m] on the distance of any AUBO link point from the shoulder D (triangle inequality)."""
    g = cell.aubo
    return g.L1 + g.L2 + g.L3b + g.L3 + g.L5 + g.L4 + g.L6 + max(g.link_radius.values())


def build(cell: CellConfig, out_dir: str | Path | None = None, delta_m: float | None = None,
          progress: bool = True, step_scale: float = 1.0, position_step: float | None = None,
          redundancy_scale: float = 1.0) -> tuple[Grid, dict[str, np.ndarray], dict[str, Any]]:
    """Compute every zone and Table 1; write the artifact to out_dir when given. Returns (grid, arrays, meta).

    step_scale multiplies the AUBO joint steps and the redundancy step; redundancy_scale multiplies only the
    per-cell search's redundancy step (0.5 = Table 1's convergence check); position_step overrides the
    delta's position lattice step [m].
    """
    prm = zone_params(cell, delta_m)
    for k in ("aubo_joint_step_rad", "aubo_tube_step_rad", "aubo_rack_step_rad", "aubo_redundancy_step_rad"):
        prm[k] *= float(step_scale)
    prm["aubo_redundancy_step_rad"] *= float(redundancy_scale)
    if position_step is not None:
        prm["delta_position_step_m"] = float(position_step)
    delta = prm["delta_m"]
    timings: dict[str, float] = {}
    t_all = time.perf_counter()

    # 4.1 the delta's workspace W_d (Fig. 9's metrics over the position lattice A)
    t0 = time.perf_counter()
    A = workspace.delta_position_grid(cell.delta, prm["delta_position_step_m"])
    with Progress("delta workspace", 1, progress) as bar:
        ds = workspace.delta_set(A, cell.delta, prm["ball_joint_max_skew_rad"])
        bar.update()
    timings["delta_workspace_s"] = time.perf_counter() - t0

    # 4.2-4.3 the AUBO's workspace at O = 0 (no cells), then O and P_h
    t0 = time.perf_counter()
    fams = serial.families(cell.aubo, prm["aubo_joint_step_rad"], prm["aubo_tube_step_rad"],
                           prm["aubo_rack_step_rad"])
    light = serial.enumerate_aubo(cell.aubo, fams[0], np.zeros(3), None, None, np.array([0], np.uint8),
                                  n_threads=prm["threads"])
    xr_lat = light.x_range[serial.bit("none", 0, 1)]
    O_lat = placement.aubo_base(ds.p, (float(xr_lat[0]), float(xr_lat[1])))
    P_h_lat = placement.delta_home(ds.p)
    # Eqs. 23-26 take extremes of the lattices; refined off them (extremes.py) O and P_h do not move with the
    # position step or the joint step (the lattice values stay in zones.json as placement_lattice)
    xr_ref = extremes.aubo_x_range(cell.aubo, (float(xr_lat[0]), float(xr_lat[1])))
    ex = extremes.delta_extremes(ds.p, cell.delta, prm["delta_position_step_m"], prm["ball_joint_max_skew_rad"])
    O_ref = placement.aubo_base_from(ex.x_max, ex.z_widest_low, xr_ref)
    if prm["placement"] == "refined":
        O, P_h, xr = O_ref, np.array([0.0, 0.0, ex.z_top]), xr_ref
    else:   # "lattice": the extremes of the lattices, as Eqs. 23-26 print them
        O, P_h, xr = O_lat, P_h_lat, xr_lat
    timings["placement_s"] = time.perf_counter() - t0

    # the common grid: the delta's links, the AUBO's reach around D, the table
    seg_lo = ds.seg.reshape(-1, 3).min(0) - max(ds.radii) - delta
    seg_hi = ds.seg.reshape(-1, 3).max(0) + max(ds.radii) + delta
    D = O + np.array([0.0, 0.0, cell.aubo.L0])
    reach = _aubo_reach_bound(cell) + delta
    t = cell.section("table")
    half = np.array([float(t["size_x_m"]), float(t["size_y_m"]), 0.0]) / 2
    c = np.array([*(float(v) for v in t["centre_xy_m"]), O[2]])
    pmin = np.minimum.reduce([seg_lo, D - reach, c - half])
    pmax = np.maximum.reduce([seg_hi, D + reach, c + half])
    grid = Grid.covering(pmin, pmax, delta, pad_cells=2)

    # 4.4 the delta's zones per scenario
    t0 = time.perf_counter()
    with Progress("delta zones", 3, progress) as bar:
        delta_W = workspace.workspace_cells(grid, ds.p)
        bar.update()
        # Scenario 2: A = W_d ∩ {x ≥ 0} (workspace.dosing_side), less the positions whose links reach into the
        # cells of the AUBO's mounted links swept over θ1 (Fig. 11 with C = those cells; see mounted_sweep_cells)
        keep_off = mounted_sweep_cells(grid, cell.aubo, O, prm["delta_keep_off_aubo_links"])
        side = workspace.dosing_side(ds.p)
        clear_of_mount = np.ones(len(ds.p), bool)
        # Fig. 11's B is the Fig. 9 zone of the admitted positions: the dosing zone comes with the filter. The
        # zone of a union of positions is the union of their zones, so each position is rasterised once.
        (clear_of_mount[side], delta_dosing_B), rest_B = _concurrently(
            prm["threads"], (workspace.zone_fig11, grid, ds.seg[side], ds.radii, keep_off),
            (workspace.zone_fig9, grid, ds.seg[~side], ds.radii))
        dos, dropped = side & clear_of_mount, side & ~clear_of_mount
        delta_dosing_W = workspace.workspace_cells(grid, ds.p[dos])
        delta_B = delta_dosing_B | rest_B | workspace.zone_fig9(grid, ds.seg[dropped], ds.radii)
        bar.update()
        tol = prm["home_tolerance_m"]
        hseg, hr = home_links(cell, P_h, tol)
        delta_home_B = rasterise(grid, hseg, hr + tol)
        bar.update()
    timings["delta_zones_s"] = time.perf_counter() - t0

    table_z = cell.section("table").get("surface_z_m")
    table_z = float(O[2] if table_z is None else table_z)
    table = table_cells(grid, cell, table_z)

    # the guard's zones (the table checked exactly by the guard, the dosing zone from the layout's work)
    t0 = time.perf_counter()
    gz = guard_zones(cell, prm, ds, P_h, O, table_z, grid)
    timings["guard_zones_s"] = time.perf_counter() - t0

    # 4.5 the AUBO given (delta zone ∪ table), every mode and context in one pass
    t0 = time.perf_counter()
    ctx_grid = (table * serial.BIT_TABLE | delta_home_B * serial.BIT_HOME
                | delta_dosing_B * serial.BIT_DOSING).astype(np.uint8)
    n_ctx = len(AUBO_CONTEXTS)
    W_bits = np.zeros(grid.size, np.uint16)
    B_bits = np.zeros(grid.size, np.uint16)
    counts = np.zeros(3 * n_ctx, np.int64)
    chunk = 2 * prm["threads"]
    steps = [(f, s) for f in fams for s in range(0, len(f.q1), chunk)]
    with Progress("aubo workspaces and zones", sum(f.size for f in fams), progress) as bar:
        for fam, s in steps:
            part = serial.subfamily(fam, slice(s, s + chunk))
            r = serial.enumerate_aubo(cell.aubo, part, O, grid, ctx_grid, CTX_BITS, n_threads=prm["threads"])
            if r.outside:
                raise RuntimeError(f"{r.outside} AUBO cells fall outside the zone grid")
            W_bits |= r.W
            B_bits |= r.B
            counts += r.counts
            bar.update(part.size)
    timings["aubo_s"] = time.perf_counter() - t0
    # Table 1's W: the per-cell existence search (reach.py: the cells touching the workspace, or with
    # membership 'centre' those whose centre it holds) replaces the lattice's end-effector cells, which
    # depend on the joint step; B (the link cells) stays the enumeration's
    t0 = time.perf_counter()
    with Progress("aubo workspaces (per-cell search)", 1, progress) as bar:
        k = prm["aubo_redundancy_coarse_factor"]
        args = (cell.aubo, O, grid, ctx_grid, CTX_BITS, prm["aubo_redundancy_step_rad"])
        coarse = k * prm["aubo_redundancy_step_rad"] if k > 1 else None
        if prm["aubo_workspace_membership"] == "touch":
            W_bits = cell_search.touching_workspace_bits(*args, n_threads=prm["threads"], coarse_step=coarse,
                                                         rack_cone_ring=prm["aubo_rack_cone_ring"])
        else:
            W_bits, _ = cell_search.workspace_bits(*args, n_threads=prm["threads"], coarse_step=coarse,
                                                   cells=cell_search.candidate_cells(cell.aubo, O, grid),
                                                   rack_cone_ring=prm["aubo_rack_cone_ring"])
        bar.update()
    timings["aubo_reach_s"] = time.perf_counter() - t0
    W_bits = W_bits.reshape(grid.shape)
    B_bits = B_bits.reshape(grid.shape)

    vol: dict[str, Any] = {"aubo": {}, "delta": {}}
    for m in serial.MODES:
        vol["aubo"][m] = {}
        for ci, cname in enumerate(AUBO_CONTEXTS):
            b = serial.bit(m, ci, n_ctx)
            vol["aubo"][m][cname] = grid.volume_m3((W_bits >> b) & 1 == 1)
    vol["aubo_zone"] = {m: {cname: grid.volume_m3((B_bits >> serial.bit(m, ci, n_ctx)) & 1 == 1)
                            for ci, cname in enumerate(AUBO_CONTEXTS)} for m in serial.MODES}
    vol["delta"] = {
        "workspace": grid.volume_m3(delta_W), "zone": grid.volume_m3(delta_B),
        "dosing_workspace": grid.volume_m3(delta_dosing_W), "dosing_zone": grid.volume_m3(delta_dosing_B),
        "home_zone": grid.volume_m3(delta_home_B), "table": grid.volume_m3(table),
    }
    none = vol["aubo"]["none"]
    reduction = {s: 100.0 * (1.0 - none[s] / none["alone"]) for s in ("home", "dosing")}

    arrays = {
        "delta_W": delta_W, "delta_B": delta_B, "delta_dosing_W": delta_dosing_W,
        "delta_dosing_B": delta_dosing_B, "delta_home_B": delta_home_B, "table": table,
        "aubo_W_bits": W_bits, "aubo_B_bits": B_bits,
        **gz.arrays,
    }
    timings["total_s"] = time.perf_counter() - t_all
    meta = {
        "schema": "aliquot/Zones/1",
        "config_sha256": cell.sha256,
        "config_inputs": zone_inputs(cell.raw),
        "code_sha256": artifact.build_code_sha256(),
        "config_path": str(cell.path) if cell.path else None,
        "delta_m": delta,
        "grid": {"lo": list(grid.lo), "shape": list(grid.shape), "origin_m": grid.origin_m.tolist(),
                 "frame": "cell"},
        "placement_O_m": O.tolist(),
        "home_m": P_h.tolist(),
        "table_surface_z_m": table_z,
        "volumes_m3": vol,
        "reduction_pct": reduction,
        "params": prm,
        "aubo_contexts": list(AUBO_CONTEXTS),
        "aubo_bits": {f"{m}/{c}": serial.bit(m, ci, n_ctx) for m in serial.MODES
                      for ci, c in enumerate(AUBO_CONTEXTS)},
        "aubo_admitted_configs": {f"{m}/{c}": int(counts[serial.bit(m, ci, n_ctx)])
                                  for m in serial.MODES for ci, c in enumerate(AUBO_CONTEXTS)},
        "aubo_configs": {serial.MODES[int(np.log2(f.modes))]: f.size for f in fams},
        "aubo_x_range_at_O0_m": [float(xr[0]), float(xr[1])],
        "placement_lattice": {"placement_O_m": O_lat.tolist(), "home_m": P_h_lat.tolist(),
                              "aubo_x_range_at_O0_m": [float(xr_lat[0]), float(xr_lat[1])]},
        "placement_refined": {"placement_O_m": O_ref.tolist(), "home_m": [0.0, 0.0, ex.z_top],
                              "aubo_x_range_at_O0_m": [float(xr_ref[0]), float(xr_ref[1])]},
        "delta_extremes_m": {"x_max": ex.x_max, "z_at_x_max": ex.z_at_x_max, "z_top": ex.z_top,
                             "z_widest_low": ex.z_widest_low},
        "guard_link_margin_m": prm["guard_margin_m"],
        "guard": gz.meta,
        "delta_positions": {"lattice": int(len(A)), "admissible": int(len(ds.p)),
                            "dosing": int(dos.sum()),
                            "dosing_dropped_at_aubo_mount": int(dropped.sum()),
                            "home_samples": int(len(hseg))},
        "timings_s": timings,
        "paper": {"table1_m3": PAPER_TABLE1, "reduction_pct": PAPER_REDUCTION_PCT,
                  "placement_O_m": list(PAPER_PLACEMENT_O_M), "home_m": list(PAPER_HOME_M)},
    }
    if out_dir is not None:
        artifact.save(out_dir, grid, arrays, meta)
    return grid, arrays, meta
