"""Figures like Figs. 13-21 of the paper, from the artifact: side (x-z) and top (x-y) projections of the
workspaces and zones, in frame `cell` [m]. matplotlib with the Agg backend (no display needed).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from aliquot_planner.zones import serial
from aliquot_planner.zones.scenarios import AUBO_CONTEXTS


def _bit(arrays, kind: str, mode: str, ctx: str) -> np.ndarray:
    b = serial.bit(mode, AUBO_CONTEXTS.index(ctx), len(AUBO_CONTEXTS))
    return ((arrays[f"aubo_{kind}_bits"] >> b) & 1).astype(bool)


def _extent(grid, axes):
    lo = np.asarray(grid.lo) * grid.delta - grid.delta / 2
    hi = lo + np.asarray(grid.shape) * grid.delta
    return [lo[axes[0]], hi[axes[0]], lo[axes[1]], hi[axes[1]]]


def _panel(ax, grid, layers, view: str, title: str):
    """Draw boolean grids `layers` [(mask, rgba)] projected along y (side) or z (top)."""
    axis = 1 if view == "side" else 2
    axes = (0, 2) if view == "side" else (0, 1)
    img = np.ones((grid.shape[axes[1]], grid.shape[axes[0]], 4))
    for mask, rgba in layers:
        proj = mask.any(axis=axis).T  # rows: second axis
        img[proj] = img[proj] * (1 - rgba[3]) + np.asarray(rgba) * rgba[3]
    ax.imshow(img, origin="lower", extent=_extent(grid, axes), interpolation="nearest")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]" if view == "side" else "y [m]")
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")


BLUE, RED, GREEN, PURPLE, GREY = ((0.2, 0.4, 0.9, 0.8), (0.9, 0.3, 0.2, 0.8), (0.2, 0.7, 0.3, 0.7),
                                  (0.6, 0.2, 0.7, 0.7), (0.4, 0.4, 0.4, 0.9))


def draw_all(out_dir, grid, arrays, meta) -> list[Path]:
    """Write DIR/figures/fig13..fig21 *.png; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = Path(out_dir) / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    a = arrays
    vol = meta["volumes_m3"]
    specs = [
        ("fig13_aubo_workspace_zone", [("workspace W", [(_bit(a, "W", "none", "alone"), RED)]),
                                       ("work safety zone B", [(_bit(a, "B", "none", "alone"), RED)])]),
        ("fig14_delta_workspace_zone", [("workspace W_d", [(a["delta_W"], BLUE)]),
                                        ("work safety zone S_d", [(a["delta_B"], BLUE)])]),
        ("fig15_delta_home_zone", [("home zone (P_h)", [(a["delta_home_B"], BLUE)])]),
        ("fig16_delta_dosing", [("dosing workspace W_dr (x ≥ 0)", [(a["delta_dosing_W"], BLUE)]),
                                ("dosing work safety zone", [(a["delta_dosing_B"], BLUE)])]),
        ("fig17_delta_zone_table", [("delta zone + table", [(a["delta_B"], BLUE), (a["table"], GREY)])]),
        ("fig18_aubo_orientation", [(f"AUBO W, {m} ({vol['aubo'][m]['alone']:.2f} m³)",
                                     [(_bit(a, "W", m, "alone"), RED)]) for m in serial.MODES]),
        ("fig19_aubo_home", [(f"AUBO W home, {m} ({vol['aubo'][m]['home']:.2f} m³)",
                              [(a["guard_aubo_home"], GREY), (_bit(a, "W", m, "home"), RED)])
                             for m in serial.MODES]),
        ("fig20_aubo_dosing", [(f"AUBO W dosing, {m} ({vol['aubo'][m]['dosing']:.2f} m³)",
                                [(a["guard_aubo_dosing"], GREY), (_bit(a, "W", m, "dosing"), RED)])
                               for m in serial.MODES]),
        ("fig21_combined_zones", [(f"scenario {s}: AUBO B (green), delta (purple)",
                                   [(_bit(a, "B", "none", s), GREEN), (a[f"guard_aubo_{s}"] & ~a["table"], PURPLE),
                                    (a["table"], GREY)]) for s in ("home", "dosing")]),
    ]
    paths = []
    for name, panels in specs:
        fig, axs = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 7.5), squeeze=False)
        for k, (title, layers) in enumerate(panels):
            _panel(axs[0, k], grid, layers, "side", title + " - side")
            _panel(axs[1, k], grid, layers, "top", title + " - top")
        fig.suptitle(f"{name.replace('_', ' ')}  (δ = {grid.delta * 1000:.0f} mm, frame cell)", fontsize=10)
        fig.tight_layout()
        p = fig_dir / f"{name}.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        paths.append(p)
    return paths
