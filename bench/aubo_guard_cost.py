"""Bench: ZoneGuard cost per AUBO motion (and the driver's whole pre-wire pipeline) on the built artifact.

Run after `make zones`: `python bench/aubo_guard_cost.py [N]`. Prints per-motion p50/p99 for motions of
1, 4 and 16 points (random relative steps from a clear pose), split into validation and guard.
"""
import sys
import time
from pathlib import Path

import numpy as np

from aliquot_aubo_driver.testing import clear_pose
from aliquot_aubo_driver.validation import Limits, TrajectoryCommand, validate_trajectory
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics.aubo import JOINT_NAMES
from aliquot_planner.zones.guard import ZoneGuard


def main(n: int = 300) -> None:
    cell = load_cell_config()
    zones = Path(repo_root()) / "build" / "zones"
    t0 = time.perf_counter()
    guard = ZoneGuard.load(zones, cell)
    print(f"ZoneGuard.load: {(time.perf_counter() - t0) * 1e3:.1f} ms")
    q0 = clear_pose(guard)
    lim = Limits(q_min=np.array(cell.aubo.joint_min), q_max=np.array(cell.aubo.joint_max),
                 v_max=np.full(6, 1.0), max_start_jump_rad=0.5, max_points=64, max_duration_s=600.0)
    rng = np.random.default_rng(0)
    for n_pts in (1, 4, 16):
        tv, tg, samples, oks = [], [], [], 0
        for _ in range(n):
            steps = rng.uniform(-0.25, 0.25, (n_pts, 6)) * min(1.0, 4.0 / n_pts)
            pts = np.clip(q0 + np.cumsum(steps, axis=0), -3.0, 3.0)
            now = time.time()
            cmd = TrajectoryCommand(list(JOINT_NAMES), pts.tolist(), [0.5 * (k + 1) for k in range(n_pts)], now)
            a = time.perf_counter()
            motion = validate_trajectory(cmd, q0, now, lim)
            b = time.perf_counter()
            res = guard.check_path("aubo", motion.knots, "dosing")
            c = time.perf_counter()
            tv.append(b - a)
            tg.append(c - b)
            samples.append(res.n_samples)
            oks += res.ok
        tv, tg = np.array(tv) * 1e3, np.array(tg) * 1e3
        print(f"{n_pts:2d}-point motion, n={n}: validation p50 {np.percentile(tv, 50):.3f} ms; guard p50 "
              f"{np.percentile(tg, 50):.3f} ms p99 {np.percentile(tg, 99):.3f} ms; samples/motion median "
              f"{int(np.median(samples))}; {oks} of {n} allowed")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
