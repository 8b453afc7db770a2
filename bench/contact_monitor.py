"""Benchmark: the contact monitor's core per joint-state sample (online: pair by stamp + clearance with the
payload and the meeting rule, as the node does on every message) and offline throughput (the bag report).
Prints p50/p99 [ms] per sample and instants/s; asserts nothing.

Run: python bench/contact_monitor.py [SECONDS]   (default 20 s of a delta at 50 Hz and an AUBO at 20 Hz)
"""
from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from aliquot_planner.cell import monitor
from aliquot_planner.cell.contact import ClearanceModel
from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import delta as dk


def series(seconds: float):
    cell = load_cell_config()
    td = np.arange(0.0, seconds, 0.02)
    ta = np.arange(0.007, seconds, 0.05)
    tips = np.stack([0.25 + 0.1 * np.sin(td), 0.1 * np.cos(td), -0.85 + 0.03 * np.sin(3 * td)], axis=1)
    qd, _ok = dk.ik(tips + [0.0, 0.0, cell.delta.tool_length], cell.delta)
    qa = np.stack([np.pi + 0.3 * np.sin(ta), 0.6 + 0.1 * np.cos(ta), -0.5 + 0 * ta, 0 * ta, 0 * ta, 0.2 * ta], axis=1)
    return cell, {"delta": (td, qd), "aubo": (ta, qa)}


def main(seconds: float = 20.0) -> int:
    cell, sr = series(seconds)
    model = ClearanceModel(cell, np.array([-0.25, 0.0, -1.13]))
    sc = monitor.Scenarios()
    sc.add(0.0, "interaction", "tube")
    core = monitor.MonitorCore(model, 0.1)
    core.set_scenario(0.0, "interaction", "tube")
    feed = sorted([(t, "delta", i) for i, t in enumerate(sr["delta"][0])] +
                  [(t, "aubo", i) for i, t in enumerate(sr["aubo"][0])])
    dt = []
    for t, robot, i in feed:
        t0 = time.perf_counter()
        core.add(robot, t, sr[robot][1][i])
        dt.append(time.perf_counter() - t0)
    q = statistics.quantiles(dt, n=100)
    print(f"online: {len(dt)} samples, per sample p50 {q[49] * 1e3:.3f} ms, p99 {q[98] * 1e3:.3f} ms, "
          f"max {max(dt) * 1e3:.3f} ms")
    t0 = time.perf_counter()
    tally, _ = monitor.analyse(model, sr, sc, 0.1)
    el = time.perf_counter() - t0
    print(f"offline: {tally.samples} instants in {el:.3f} s ({tally.samples / el:,.0f} instants/s); "
          f"least gap {tally.least.gap_m * 1e3:.1f} mm (online {core.tally.least.gap_m * 1e3:.1f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0))
