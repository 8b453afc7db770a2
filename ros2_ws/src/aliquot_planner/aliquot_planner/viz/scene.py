"""The cell's scene from measured joints: both robots' link spherocylinders (payload included) in `cell`, their
top and side projections, and the zones' footprints. Pure numpy (no ROS): the operator panel and the robot
markers are thin shells over it.

Views: `top` looks down -z (horizontal x, vertical y), `side` looks along +y (horizontal x, vertical z); every
coordinate is in metres in frame `cell`.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pk

DELTA_JOINTS = ("theta1", "theta2", "theta3")
AUBO_JOINTS = ak.JOINT_NAMES
#: Plane axes (indices into x, y, z) of each view.
VIEWS = {"top": (0, 1), "side": (0, 2)}
#: Which link group a link belongs to: the delta's, the AUBO's or the AUBO's payload (gripper, tube, rack).
GROUPS = ("delta", "aubo", "payload")


class SceneError(ValueError):
    """Joints that cannot be shown: wrong names or count, NaN/inf (the message says which)."""


@dataclass(frozen=True)
class Links:
    """Spherocylinders: axes (k, 2, 3) [m, cell], radii (k,) [m], names and groups (delta|aubo|payload)."""

    axes: np.ndarray
    radii: np.ndarray
    names: tuple[str, ...]
    groups: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.names)

    def of(self, group: str) -> Links:
        """The links of one group."""
        keep = [i for i, g in enumerate(self.groups) if g == group]
        return Links(self.axes[keep], self.radii[keep], tuple(self.names[i] for i in keep),
                     tuple(self.groups[i] for i in keep))


def joints_by_name(names: Sequence[str], positions: Sequence[float], want: Sequence[str]) -> np.ndarray:
    """The positions [rad] of the joints `want`, in that order, from a JointState's name/position lists."""
    names = list(names)
    if len(names) != len(positions):
        raise SceneError(f"{len(names)} joint names but {len(positions)} positions")
    try:
        q = np.array([float(positions[names.index(n)]) for n in want])
    except ValueError:
        missing = [n for n in want if n not in names]
        raise SceneError(f"joint(s) {missing} missing (got {names})") from None
    if not np.all(np.isfinite(q)):
        raise SceneError(f"non-finite joint position in {dict(zip(want, q.tolist(), strict=True))}")
    return q


def _empty() -> Links:
    return Links(np.zeros((0, 2, 3)), np.zeros(0), (), ())


def delta_links(theta: np.ndarray, cell: CellConfig) -> Links:
    """The delta's 13 links for drive angles theta (3,) [rad]; none when the pose cannot be assembled."""
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (3,) or not np.all(np.isfinite(theta)):
        raise SceneError(f"need 3 finite delta angles, got {theta.tolist()}")
    p, ok = dk.fk(theta, cell.delta)
    if not bool(ok):
        return _empty()
    seg, r = dk.link_segments(theta, p, cell.delta)
    return Links(seg, r, dk.LINK_NAMES, ("delta",) * len(dk.LINK_NAMES))


def aubo_links(q: np.ndarray, cell: CellConfig, base: Sequence[float], carrying: str | None = None) -> Links:
    """The AUBO's 8 links then its payload's (gripper, and the tube or rack it carries) for joints q (6,)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise SceneError(f"need 6 finite AUBO angles, got {q.tolist()}")
    seg, r, names = pk.all_segments(q, cell.aubo, np.asarray(base, dtype=float), carrying)
    groups = ("aubo",) * len(ak.LINK_NAMES) + ("payload",) * (len(names) - len(ak.LINK_NAMES))
    return Links(seg, r, tuple(names), groups)


def scene_links(cell: CellConfig, base: Sequence[float], theta: np.ndarray | None = None,
                q: np.ndarray | None = None, carrying: str | None = None) -> Links:
    """Every link of the robots whose joints are known (None = not shown): the delta's, the AUBO's, payload."""
    parts = []
    if theta is not None:
        parts.append(delta_links(theta, cell))
    if q is not None:
        parts.append(aubo_links(q, cell, base, carrying))
    parts = [p for p in parts if len(p)]
    if not parts:
        return _empty()
    return Links(np.concatenate([p.axes for p in parts]), np.concatenate([p.radii for p in parts]),
                 sum((p.names for p in parts), ()), sum((p.groups for p in parts), ()))


def project(points: np.ndarray, view: str) -> np.ndarray:
    """Points (..., 3) [m] in a view's plane (..., 2) [m]."""
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of {sorted(VIEWS)}")
    return np.asarray(points, dtype=float)[..., list(VIEWS[view])]


def footprint(mask: np.ndarray, view: str) -> np.ndarray:
    """A zone (bool grid, axes x, y, z) seen in a view: a 2D bool grid, True where any cell along the line
    of sight is set (axes: the view's horizontal then vertical)."""
    drop = ({0, 1, 2} - set(VIEWS[view])).pop()
    return np.asarray(mask, dtype=bool).any(axis=drop)


def rectangles(mask2d: np.ndarray, lo: Sequence[int], delta: float) -> np.ndarray:
    """Cover a 2D bool grid with axis-aligned rectangles (N, 4) = [u0, v0, width, height] [m]: runs along the
    first axis, merged across equal runs of consecutive rows. lo = the grid's first cell index on each axis;
    cell i covers [(lo + i - 1/2)·δ, (lo + i + 1/2)·δ]. The rectangles cover exactly the set cells."""
    m = np.asarray(mask2d, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"need a 2D grid, got shape {m.shape}")
    out: list[list[float]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (u_start, u_end) -> first v of the run
    for v in range(m.shape[1] + 1):
        col = m[:, v] if v < m.shape[1] else np.zeros(m.shape[0], bool)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], col.astype(np.int8), [0]])))
        runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run in list(open_runs):
            if run not in runs:
                v0 = open_runs.pop(run)
                out.append([(lo[0] + run[0] - 0.5) * delta, (lo[1] + v0 - 0.5) * delta,
                            (run[1] - run[0]) * delta, (v - v0) * delta])
        for run in runs:
            open_runs.setdefault(run, v)
    return np.array(out, dtype=float).reshape(-1, 4)


def zone_view(mask: np.ndarray, grid_lo: Sequence[int], delta: float, view: str) -> np.ndarray:
    """A zone's footprint in a view as rectangles (N, 4) [m] (see rectangles)."""
    axes = VIEWS[view]
    return rectangles(footprint(mask, view), (grid_lo[axes[0]], grid_lo[axes[1]]), delta)


def link_views(links: Links) -> list[dict]:
    """Each link for drawing: name, group, radius_m and its axis in both views ([[u0, v0], [u1, v1]] [m])."""
    out = []
    for i, name in enumerate(links.names):
        out.append({"name": name, "group": links.groups[i], "radius_m": float(links.radii[i]),
                    **{v: np.round(project(links.axes[i], v), 5).tolist() for v in VIEWS}})
    return out


def zones_scene(grid_lo: Sequence[int], grid_shape: Sequence[int], delta: float,
                masks: dict[str, np.ndarray]) -> dict:
    """The zones for drawing: per zone and view the footprint rectangles [m], and each view's bounds
    [u_min, v_min, u_max, v_max] [m] (the grid's box)."""
    lo = np.asarray(grid_lo, dtype=float)
    hi = lo + np.asarray(grid_shape, dtype=float) - 1.0
    bounds = {}
    for v, (a, b) in VIEWS.items():
        bounds[v] = [(lo[a] - 0.5) * delta, (lo[b] - 0.5) * delta, (hi[a] + 0.5) * delta, (hi[b] + 0.5) * delta]
    zones = {name: {v: np.round(zone_view(m, grid_lo, delta, v), 5).tolist() for v in VIEWS}
             for name, m in masks.items()}
    return {"bounds": bounds, "zones": zones, "delta_m": float(delta)}
