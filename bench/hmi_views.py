"""Cost of what the operator panel and robot_markers compute per update: both robots' links (payload
included) and their views, the MarkerArray of the links, a panel snapshot as JSON, and the zones' footprints
(once at start). Prints figures; asserts nothing about speed.

    source scripts/env.sh && python bench/hmi_views.py
"""
from __future__ import annotations

import json
import time

import numpy as np

from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.hmi.state import CellState
from aliquot_planner.viz import scene
from aliquot_planner.zones import artifact

CELL = load_cell_config()
BASE = np.array([-0.249, 0.0, -1.042])


def per_call(fn, n: int) -> float:
    """Mean wall time of fn() over n calls [ms]."""
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e3


def main() -> None:
    from builtin_interfaces.msg import Time

    from aliquot_planner.nodes.robot_markers import build_markers

    rng = np.random.default_rng(0)
    theta = np.array([0.3, 0.35, 0.25])
    q = np.array([-2.3562, 0.6, -0.5, 0.0, 0.0, 0.0])
    links = scene.scene_links(CELL, BASE, theta, q, "tube")
    colors = {g: [0.5, 0.5, 0.5, 1.0] for g in scene.GROUPS}
    n = 300
    print(f"links of both robots + payload ({len(links)}): "
          f"{per_call(lambda: scene.scene_links(CELL, BASE, theta + rng.normal(0, 1e-3, 3), q, 'tube'), n):.3f} ms")
    print(f"their two views (link_views): {per_call(lambda: scene.link_views(links), n):.3f} ms")
    print(f"MarkerArray of the links (build_markers, {2 * len(links) + 2} markers): "
          f"{per_call(lambda: build_markers(links, 'cell', Time(), colors, 1.0), n):.3f} ms")
    state = CellState()
    snap = lambda: json.dumps({**state.snapshot(), "links": scene.link_views(links)})  # noqa: E731
    print(f"panel snapshot as JSON: {per_call(snap, n):.3f} ms, {len(snap())} bytes")
    zdir = repo_root() / "build" / "zones"
    try:
        a = artifact.load(zdir, expect_sha256=CELL.sha256)
    except artifact.ZoneArtifactError as exc:
        print(f"zones: not measured ({exc})")
        return
    names = ["table"] + [f"guard_{r}_{s}" for r in ("delta", "aubo") for s in ("home", "dosing", "interaction")]
    masks = {z: a.arrays[z] for z in names if z in a.arrays}
    t = time.perf_counter()
    sc = scene.zones_scene(a.grid.lo, a.grid.shape, a.grid.delta, masks)
    dt = time.perf_counter() - t
    rects = sum(len(v) for z in sc["zones"].values() for v in z.values())
    print(f"zones' footprints ({len(masks)} zones, grid {tuple(a.grid.shape)}): {dt * 1e3:.1f} ms once, "
          f"{rects} rectangles, {len(json.dumps(sc))} bytes")


if __name__ == "__main__":
    main()
