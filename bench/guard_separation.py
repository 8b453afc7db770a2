"""Guard cost with the separation check (issue 15): per motion (ZoneGuard.check_path + the interference check
over the whole sampled path) and per streamed setpoint (the interference check of one setpoint), p50/p99.

Run: python bench/guard_separation.py [--n 300]. Prints figures; asserts nothing (speed is measured here,
never by a timed test). The poses are the shipped cell's: the AUBO ready pose holding a tube, the delta at
its power-on pose; the delta's motion a 1 s line sampled at 100 Hz, the AUBO's 20 knots.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.peer import safety_params
from aliquot_planner.guarded.separation import SeparationCheck
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones.guard import ZoneGuard


def pct(ts) -> str:
    a = np.asarray(ts) * 1e3
    return f"p50 {np.percentile(a, 50):7.3f} ms  p99 {np.percentile(a, 99):7.3f} ms  (n {len(a)})"


def timed(fn, n):
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    n = ap.parse_args().n
    cell = load_cell_config()
    guard = ZoneGuard.load(repo_root() / "build" / "zones", cell)
    sep = SeparationCheck(cell, guard.base, safety_params(cell))
    q_a = np.array(READY_Q)
    th0 = dk.ik(np.array([0.0, 0.0, -0.575]), cell.delta)[0]
    th1 = dk.ik(np.array([0.05, 0.05, -0.60]), cell.delta)[0]
    d_path = th0 + np.linspace(0, 1, 101)[:, None] * (th1 - th0)
    a_path = q_a + np.linspace(0, 1, 21)[:, None] * np.array([0.3, 0.05, -0.05, 0.0, 0.1, 0.2])
    for _ in range(20):  # warm-up (numba kernels, caches)
        guard.check_path("delta", d_path, "interaction")
        sep.check("delta", d_path, None, q_a, "tube", 0.05)
    print("delta motion (101 samples): guard      ", pct(timed(lambda: guard.check_path("delta", d_path,
                                                                                      "interaction"), n)))
    print("delta motion (101 samples): separation ", pct(timed(lambda: sep.check("delta", d_path, None, q_a, "tube",
                                                                                 0.05), n)))
    print("delta streamed setpoint:    separation ", pct(timed(lambda: sep.check("delta", d_path[50:51], None, q_a,
                                                                                 "tube", 0.05), n * 5)))
    print("aubo motion (21 knots):     guard      ", pct(timed(lambda: guard.check_path("aubo", a_path, "interaction",
                                                                                      carrying="tube"), n)))
    print("aubo motion (21 knots):     separation ", pct(timed(lambda: sep.check("aubo", a_path, "tube", th0, None,
                                                                                 0.05), n)))
    print("aubo poll (measured pose):  separation ", pct(timed(lambda: sep.check("aubo", a_path[:1], "tube", th0, None,
                                                                                 0.05), n * 5)))


if __name__ == "__main__":
    main()
