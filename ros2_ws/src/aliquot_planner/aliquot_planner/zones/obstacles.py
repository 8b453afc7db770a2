"""Fixed obstacles of the cell (the table, the fixtures of cell.yaml) as axis-aligned boxes, and the exact
distance [m] from a link's spherocylinder to them.

The guard checks the robots' links against these by distance, not by cells: a link may come as close to the
table as its radius plus `table.clearance_m`, where Eq. 22's cell threshold would keep its axis ~45 mm
further up at δ = 50 mm. Pure numpy/numba (no ROS).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import CellConfig, ConfigError
from aliquot_planner.zones._jit import njit

#: Iterations of the ternary search along a link axis: the point found lies within (2/3)^60 ~ 3e-11 of the
#: axis length from the nearest one, so the distance is exact to well below a micrometre.
_ITER = 60


@dataclass(frozen=True)
class Box:
    """An axis-aligned box [m, frame `cell`] that no robot link may enter (closer than the clearance)."""

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def _vec3(v, where: str) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"{where}: expected [x, y, z] in metres, got {v!r}")
    out = tuple(float(x) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ConfigError(f"{where}: must be finite, got {v!r}")
    return out  # type: ignore[return-value]


def static_obstacles(cell: CellConfig, table_z: float) -> list[Box]:
    """The table's box (its top at table_z [m], `depth_m` below it to the floor) and every `table.fixtures`
    box of cell.yaml; each fixture is {name, min_m: [x, y, z], max_m: [x, y, z]}."""
    t = cell.section("table")
    sx, sy = float(t["size_x_m"]), float(t["size_y_m"])
    cx, cy = (float(v) for v in t["centre_xy_m"])
    depth = float(t.get("depth_m", 0.75))
    boxes = [Box("table", (cx - sx / 2, cy - sy / 2, table_z - depth), (cx + sx / 2, cy + sy / 2, table_z))]
    for i, f in enumerate(t.get("fixtures") or []):
        if not isinstance(f, dict) or "min_m" not in f or "max_m" not in f:
            raise ConfigError(f"table.fixtures[{i}]: expected {{name, min_m, max_m}}, got {f!r}")
        lo, hi = _vec3(f["min_m"], f"table.fixtures[{i}].min_m"), _vec3(f["max_m"], f"table.fixtures[{i}].max_m")
        if any(a >= b for a, b in zip(lo, hi, strict=True)):
            raise ConfigError(f"table.fixtures[{i}]: min_m must be < max_m on every axis")
        boxes.append(Box(str(f.get("name", f"fixture{i}")), lo, hi))
    return boxes


def table_clearance(cell: CellConfig) -> float:
    """`table.clearance_m` [m]: the least gap a link's surface keeps from the table and the fixtures."""
    c = float(cell.section("table").get("clearance_m", 0.01))
    if not (c >= 0 and math.isfinite(c)):
        raise ConfigError(f"table.clearance_m must be >= 0, got {c}")
    return c


@njit
def _point_box_d2(px, py, pz, lo, hi):
    dx = max(lo[0] - px, 0.0, px - hi[0])
    dy = max(lo[1] - py, 0.0, py - hi[1])
    dz = max(lo[2] - pz, 0.0, pz - hi[2])
    return dx * dx + dy * dy + dz * dz


@njit
def _seg_box_dist(p0x, p0y, p0z, vx, vy, vz, lo, hi):
    """Least distance from the segment p0 + t v (t in [0, 1]) to the box: the distance to a convex set is a
    convex function of t, so a ternary search finds its minimum."""
    a, b = 0.0, 1.0
    for _ in range(_ITER):
        m1 = a + (b - a) / 3.0
        m2 = b - (b - a) / 3.0
        f1 = _point_box_d2(p0x + m1 * vx, p0y + m1 * vy, p0z + m1 * vz, lo, hi)
        f2 = _point_box_d2(p0x + m2 * vx, p0y + m2 * vy, p0z + m2 * vz, lo, hi)
        if f1 <= f2:
            b = m2
        else:
            a = m1
    t = 0.5 * (a + b)
    best = _point_box_d2(p0x + t * vx, p0y + t * vy, p0z + t * vz, lo, hi)
    best = min(best, _point_box_d2(p0x, p0y, p0z, lo, hi), _point_box_d2(p0x + vx, p0y + vy, p0z + vz, lo, hi))
    return math.sqrt(best)


@njit
def _gaps_kernel(seg, radii, lo, hi, out):
    for i in range(seg.shape[0]):
        for j in range(seg.shape[1]):
            p0x, p0y, p0z = seg[i, j, 0, 0], seg[i, j, 0, 1], seg[i, j, 0, 2]
            d = _seg_box_dist(p0x, p0y, p0z, seg[i, j, 1, 0] - p0x, seg[i, j, 1, 1] - p0y, seg[i, j, 1, 2] - p0z,
                              lo, hi)
            out[i, j] = d - radii[j]


def capsule_box_gaps(seg: np.ndarray, radii: np.ndarray, box: Box) -> np.ndarray:
    """Gaps (K, L) [m] between the spherocylinders seg (K, L, 2, 3) [m] of radii (L,) and the box (negative:
    the capsule enters it; a segment inside the box gives -radius)."""
    seg = np.ascontiguousarray(seg, dtype=float)
    out = np.empty(seg.shape[:2])
    _gaps_kernel(seg, np.ascontiguousarray(radii, dtype=float), np.asarray(box.lo, float), np.asarray(box.hi, float),
                 out)
    return out


def first_violation(seg: np.ndarray, radii: np.ndarray, boxes: list[Box],
                    clearance: float) -> tuple[int, int, str, float] | None:
    """The first (sample, link, box name, gap [m]) whose gap to a box is below the clearance, or None."""
    worst = None
    for b in boxes:
        g = capsule_box_gaps(seg, radii, b)
        bad = g < clearance
        if bad.any():
            i, j = np.argwhere(bad)[0]
            if worst is None or i < worst[0]:
                worst = (int(i), int(j), b.name, float(g[i, j]))
    return worst
