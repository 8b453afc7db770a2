"""The delta's tip speeds that keep every link within the interaction link-speed cap (pure numpy; m, s).

In `interaction` each driver refuses a motion whose links move faster than its `safety.link_speed_m_s` (the
other driver's separation check grows this robot by that speed). The delta's elbows and rods move faster than
its tip (2.3x at worst on this layout), so a cycle planned at the tip speeds of the timing model would be
refused, or slowed by the sequencer after it was planned, and a slowed meeting in motion arrives behind the
tube. Planning the delta's fly and approach speeds at or below tip_speed_cap keeps the plan, the DES and the
cell on the same times.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from aliquot_planner.cell.params import Layout
from aliquot_planner.config import CellConfig
from aliquot_planner.interaction.timing import Timing
from aliquot_planner.kinematics import delta as dk

#: In `interaction` a trajectory's fastest link stays at this fraction of safety.link_speed_m_s, as planned here
#: and as the runner slows it to (the drivers measure the same chord speeds; the margin absorbs rounding).
MARGIN = 0.95


def _tips_of_the_cycle(layout: Layout, samples: int = 7) -> list[tuple[np.ndarray, np.ndarray]]:
    """The straight tip moves of the delta's cycle (Fig. 27's segments I and V between the sites, and along the
    line of interaction at the approach height), each (start, end) [m, cell]."""
    z = float(layout.delta_approach_z)
    line = [layout.photo_point + s * layout.direction for s in np.linspace(0.0, layout.segment_length, samples)]
    line = [np.array([p[0], p[1], z]) for p in line]
    sites = [np.asarray(layout.new_tips, float), np.asarray(layout.used_tips, float),
             np.asarray(layout.small_tubes, float)]
    moves = [(a, b) for a in sites for b in sites if a is not b]
    moves += [(s, p) for s in sites for p in line] + [(p, s) for s in sites for p in line]
    moves += [(line[i], line[i + 1]) for i in range(len(line) - 1)]
    moves += [(p, p - np.array([0.0, 0.0, 0.1])) for p in line]         # descents into the held tube
    return moves


def link_to_tip_ratio(cell: CellConfig, layout: Layout, steps: int = 40) -> float:
    """The largest ratio of any delta link end's speed to the tip's, over the cycle's straight tip moves."""
    worst = 1.0
    for a, b in _tips_of_the_cycle(layout):
        tips = a + np.linspace(0.0, 1.0, steps + 1)[:, None] * (b - a)
        plat = tips + np.array([0.0, 0.0, cell.delta.tool_length])
        theta, ok = dk.ik(plat, cell.delta)
        if not np.all(ok):
            continue          # not a move of the cycle (the plan check and the drivers refuse such a pose)
        seg, _r = dk.link_segments(theta, plat, cell.delta)                   # (K, links, 2, 3)
        ends = np.linalg.norm(np.diff(seg, axis=0), axis=-1).max(axis=(1, 2))
        tip = np.linalg.norm(np.diff(tips, axis=0), axis=-1)
        worst = max(worst, float(np.max(ends / np.maximum(tip, 1e-12))))
    return worst


def tip_speed_cap(cell: CellConfig, layout: Layout) -> float:
    """The fastest tip speed [m/s] at which no delta link exceeds MARGIN x safety.link_speed_m_s.delta."""
    from aliquot_planner.guarded.peer import safety_params

    return MARGIN * safety_params(cell).speed("delta") / link_to_tip_ratio(cell, layout)


def capped_timing(timing: Timing, cell: CellConfig, layout: Layout) -> Timing:
    """timing with the delta's fly and approach speeds at most tip_speed_cap (the rest unchanged)."""
    cap = tip_speed_cap(cell, layout)
    return replace(timing, v_free=min(timing.v_free, cap), v_approach=min(timing.v_approach, cap))
