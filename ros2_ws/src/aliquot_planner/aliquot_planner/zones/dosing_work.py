"""The delta's dosing work, from the layout: the tip positions and straight paths it uses while the AUBO may
serve its racks (Section 4.4 scenario 2 as the drivers enforce it), and their work safety zone.

The cycle (cell/cycle.py) flies the tip in straight lines small tubes -> used tips -> new tips, and from the
new tips up to the home position at the end of a run; at each site the tip goes down into the tip, the tip
drop or the small tube and back up (cell.yaml `timing:` tip_descent_m, small_tube_descent_m). The zone is
these positions' links (Fig. 9) inflated by `zones.dosing_work_tolerance_m`, so that the servo's path error
and the guard's sampling between build samples stay inside. Table 1's dosing column keeps the paper's
definition (the x >= 0 half of the workspace, build.py); this zone is what the guard uses. Pure numpy.
"""
from __future__ import annotations

import numpy as np

from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones import obstacles, workspace
from aliquot_planner.zones.grid import Grid
from aliquot_planner.zones.spherocylinder import rasterise

#: Sample spacing [m] of the tip along each dosing path: well below the tolerance the links are inflated by.
SAMPLE_M = 0.005


class LayoutError(ValueError):
    """A layout site or path that the delta's zones cannot admit (named in the message)."""


def _site(lay: dict, key: str) -> np.ndarray:
    v = lay.get(key)
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise LayoutError(f"layout.{key}: expected [x, y, z] in metres, got {v!r}")
    a = np.asarray(v, float)
    if not np.all(np.isfinite(a)):
        raise LayoutError(f"layout.{key}: must be finite, got {v!r}")
    return a


def _line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / SAMPLE_M)) + 1)
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def dosing_paths(cell: CellConfig, home_tip: np.ndarray | None) -> list[tuple[str, np.ndarray]]:
    """Named tip paths (N_i, 3) [m, cell] of the dosing work: each site's descent and the moves between."""
    lay = cell.section("layout")
    tm = cell.section("timing")
    new, used, small = (_site(lay, k) for k in ("new_tips_m", "used_tips_m", "small_tubes_m"))
    tip_down = np.array([0.0, 0.0, float(tm.get("tip_descent_m", 0.03))])
    tube_down = np.array([0.0, 0.0, float(tm.get("small_tube_descent_m", 0.03))])
    paths = [
        ("new_tips_m (descent)", _line(new, new - tip_down)),
        ("used_tips_m (descent)", _line(used, used - tip_down)),
        ("small_tubes_m (descent)", _line(small, small - tube_down)),
        ("small_tubes_m -> used_tips_m", _line(small, used)),
        ("used_tips_m -> new_tips_m", _line(used, new)),
    ]
    if home_tip is not None:
        paths.append(("new_tips_m -> home", _line(new, np.asarray(home_tip, float))))
    return paths


def dosing_work_zone(grid: Grid, cell: CellConfig, home_tip: np.ndarray | None, tolerance: float,
                     table: obstacles.Box, clearance: float, keep_off: np.ndarray,
                     max_skew: float | None) -> tuple[np.ndarray, int]:
    """(zone, samples): the cells of the dosing paths' links inflated by tolerance [m].

    LayoutError when a path leaves the delta's admissible workspace (Fig. 9's metrics), brings a link nearer
    the table than the clearance, or puts a link cell on the AUBO's pedestal (keep_off), which would shut the
    AUBO out in the dosing scenario."""
    zone = grid.empty()
    n = 0
    tool = np.array([0.0, 0.0, cell.delta.tool_length])
    for name, tips in dosing_paths(cell, home_tip):
        p = tips + tool
        ok, th = workspace.delta_admissible(p, cell.delta, max_skew)
        if not ok.all():
            bad = tips[np.flatnonzero(~ok)[0]]
            raise LayoutError(f"layout {name}: the tip at {np.round(bad, 3).tolist()} m is outside the delta's "
                              "admissible workspace (reach, joint limits, ball-joint skew or link contact)")
        seg, radii = dk.link_segments(th, p, cell.delta)
        gaps = obstacles.capsule_box_gaps(seg, radii, table)
        if gaps.min() < clearance:
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            raise LayoutError(f"layout {name}: delta link {dk.LINK_NAMES[j]} comes {gaps[i, j] * 1e3:.1f} mm from "
                              f"the table at tip {np.round(tips[i], 3).tolist()} m (clearance "
                              f"{clearance * 1e3:.0f} mm)")
        part = rasterise(grid, seg, radii + tolerance)
        if (part & keep_off).any():
            raise LayoutError(f"layout {name}: the delta's links reach the AUBO's pedestal (its base and shoulder "
                              "swept over theta1); move the site away from the AUBO's base")
        zone |= part
        n += len(p)
    return zone, n
