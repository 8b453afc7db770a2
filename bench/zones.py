"""Zone build and ZoneGuard figures (printed, never asserted): build time at δ = 50 and 25 mm with peak memory,
speed-up of the compiled build over the literal Figs. 9/11 on the same reduced problem (identical cells),
ZoneGuard p50/p99 per 1 s motion of each robot. `--convergence` adds Table 1 at half the joint steps.

Run: `source scripts/env.sh && python bench/zones.py [--convergence] [--skip-25]`.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def timed_build(delta_m: float, out: Path) -> tuple[float, float, dict]:
    """Wall time [s] and peak RSS [MB] of `aliquot zones build` in a fresh process."""
    cmd = [sys.executable, "-m", "aliquot_planner.cli.main", "zones", "build", "--config",
           str(ROOT / "config" / "cell.yaml"), "--out", str(out), "--delta-m", str(delta_m), "--quiet",
           "--no-figures"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    meta = json.loads((out / "zones.json").read_text())
    meta["_cpu_s"] = cpu
    return wall, after.ru_maxrss / 1024.0, meta


def literal_speedup() -> None:
    """The literal Fig. 11 against the compiled enumeration on one reduced AUBO problem."""
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.zones import serial
    from aliquot_planner.zones.grid import Grid

    path = ROOT / "ros2_ws/src/aliquot_planner/test/zones_literal.py"
    spec = importlib.util.spec_from_file_location("zones_literal", path)
    lit = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lit)
    cell = load_cell_config()
    g = cell.aubo
    delta = 0.05
    O = np.array([-0.3, 0.0, -1.08])
    grid = Grid.covering(O - 1.6, O + 1.6, delta)
    obstacle = np.zeros(grid.shape, np.uint8)
    cells = grid.cells(np.ones(grid.shape, bool))
    inside = np.all(np.abs(cells * delta - (O + [0.45, 0.1, 0.55])) <= [0.2, 0.25, 0.3], axis=1)
    obstacle.reshape(-1)[grid.flat(cells[inside])] = serial.BIT_HOME
    fam = serial.subfamily(serial.families(g, math.radians(45), 1, 1)[0], slice(3, 5))
    configs = fam.configs(g)
    ctx_bits = np.array([serial.BIT_HOME], np.uint8)
    serial.enumerate_aubo(g, serial.subfamily(fam, slice(0, 1)), O, grid, obstacle, ctx_bits)   # warm
    t0 = time.perf_counter()
    for _ in range(5):
        res = serial.enumerate_aubo(g, fam, O, grid, obstacle, ctx_bits)
    fast = (time.perf_counter() - t0) / 5
    C = {tuple(int(v) for v in c) for c in grid.cells(obstacle > 0)}
    t0 = time.perf_counter()
    W_lit, B_lit = lit.fig11_aubo(configs, g, O, delta, C)
    slow = time.perf_counter() - t0
    W = {tuple(int(v) for v in c) for c in grid.cells(((res.W & 1) > 0).reshape(grid.shape))}
    B = {tuple(int(v) for v in c) for c in grid.cells(((res.B & 1) > 0).reshape(grid.shape))}
    same = W == W_lit and B == B_lit
    print(f"literal Fig. 11 vs compiled, {len(configs)} AUBO configurations, δ = 50 mm: literal {slow:.2f} s, "
          f"compiled {fast * 1e3:.2f} ms -> {slow / fast:.0f}x faster; identical W and B cells: {same} "
          f"({len(W)} W, {len(B)} B cells)")


def guard_timing(art: Path) -> None:
    """p50/p99 of ZoneGuard.check_path per 1 s motion (101 waypoints) of each robot, accepted paths: the delta
    along its dosing work (the layout's sites), the AUBO turned away from the delta, empty and with a tube."""
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.kinematics import delta as dk
    from aliquot_planner.zones.guard import ZoneGuard

    cell = load_cell_config()
    guard = ZoneGuard.load(art, cell)
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 101)[:, None]
    cases = {}
    lay = cell.raw["layout"]
    tool = np.array([0.0, 0.0, cell.delta.tool_length])
    sites = [np.asarray(lay[k], float) + tool for k in ("small_tubes_m", "used_tips_m", "new_tips_m")]
    # delta: 1 s moves between points of its dosing work (the flights between sites, a few mm off the line)
    pts = []
    for _ in range(2000):
        if len(pts) >= 200:
            break
        i = rng.integers(0, len(sites) - 1)
        u0, u1 = np.sort(rng.uniform(0.0, 1.0, 2))
        a = sites[i] + u0 * (sites[i + 1] - sites[i]) + rng.uniform(-0.003, 0.003, 3)
        b = sites[i] + u1 * (sites[i + 1] - sites[i]) + rng.uniform(-0.003, 0.003, 3)
        th, ok = dk.ik(np.stack([a, b]), cell.delta)
        if ok.all() and guard.check_path("delta", th[0] + t * (th[1] - th[0]), "dosing").ok:
            pts.append(th)
    cases["delta/dosing"] = [th[0] + t * (th[1] - th[0]) for th in pts]
    # AUBO: 1 s moves of ~0.5 rad per joint around a free pose turned away from the delta
    q0 = np.array([-2.4, 0.9, -1.9, 0.0, 1.0, 0.0])
    moves = []
    while len(moves) < 200:
        a = q0 + rng.uniform(-0.2, 0.2, 6)
        b = a + rng.uniform(-0.25, 0.25, 6)
        path = a + t * (b - a)
        if guard.check_path("aubo", path, "dosing").ok:
            moves.append(path)
    cases["aubo/dosing"] = moves
    # the same moves holding a tube upright (theta5 = -pi/2, theta4 = -(theta2 + theta3): Eq. 17)
    held = []
    for m in moves:
        h = m.copy()
        h[:, 4], h[:, 3] = -np.pi / 2, -(h[:, 1] + h[:, 2])
        if guard.check_path("aubo", h, "dosing", carrying="tube").ok:
            held.append(h)
    cases["aubo/dosing+tube"] = held
    for name, paths in cases.items():
        robot, scen = name.split("/")
        scen, _, carrying = scen.partition("+")
        ts, ns = [], []
        for p in paths:
            t0 = time.perf_counter()
            r = guard.check_path(robot, p, scen, carrying=carrying or None)
            ts.append(time.perf_counter() - t0)
            ns.append(r.n_samples)
        if not ts:
            print(f"ZoneGuard {name}: no accepted path found")
            continue
        ts = np.array(ts) * 1e3
        print(f"ZoneGuard {name}: 1 s motion (101 waypoints -> median {int(np.median(ns))} checked samples, "
              f"{len(ts)} paths): p50 {np.percentile(ts, 50):.3f} ms, p99 {np.percentile(ts, 99):.3f} ms")


def convergence() -> None:
    """Table 1 at the configured redundancy step of the per-cell search and at half of it (same δ), and
    with the delta's position step halved."""
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.zones.build import build, zone_params

    cell = load_cell_config()
    rows = {}
    pos = zone_params(cell)["delta_position_step_m"]
    for label, kw in (("configured", {}), ("redundancy step x0.5", {"redundancy_scale": 0.5}),
                      ("delta position step x0.5", {"position_step": pos / 2})):
        t0 = time.perf_counter()
        _, _, meta = build(cell, None, progress=False, **kw)
        rows[label] = meta["volumes_m3"]["aubo"]
        print(f"{label}: built in {time.perf_counter() - t0:.0f} s, O = "
              f"{[round(1e3 * v) for v in meta['placement_O_m']]} mm")
    for base, label in (("configured", "redundancy step x0.5"), ("configured", "delta position step x0.5")):
        print(f"{base} -> {label}:")
        for m in ("none", "rack", "tube"):
            for c in ("alone", "home", "dosing"):
                a, b = rows[base][m][c], rows[label][m][c]
                print(f"  {m:5} {c:7} {a:7.3f} -> {b:7.3f} m^3 ({100 * (b / a - 1) if a else float('nan'):+.1f} %)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--skip-25", action="store_true")
    ap.add_argument("--guard-only", metavar="DIR", default=None,
                    help="only the ZoneGuard timing, on the artifact in DIR (e.g. build/zones)")
    args = ap.parse_args()
    if args.guard_only:
        guard_timing(Path(args.guard_only))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        wall, rss, meta = timed_build(0.05, Path(tmp) / "z50")
        print(f"zone build δ = 50 mm: {wall:.1f} s wall, {meta['_cpu_s']:.1f} s CPU, peak RSS {rss:.0f} MB; "
              f"steps: {json.dumps(meta['timings_s'])}")
        if not args.skip_25:
            wall, rss, meta = timed_build(0.025, Path(tmp) / "z25")
            print(f"zone build δ = 25 mm: {wall:.1f} s wall, {meta['_cpu_s']:.1f} s CPU, peak RSS {rss:.0f} MB; "
                  f"Table 1 none/home/dosing at 25 mm: "
                  + ", ".join(f"{meta['volumes_m3']['aubo']['none'][c]:.3f}" for c in ("alone", "home", "dosing")))
        literal_speedup()
        guard_timing(Path(tmp) / "z50")
    if args.convergence:
        convergence()
    return 0


if __name__ == "__main__":
    sys.exit(main())
