"""Figures of the report (matplotlib, Agg): a timeline chart and the interaction curves per strategy."""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from aliquot_planner.analysis.cycles import ROBOTS, Cycle  # noqa: E402
from aliquot_planner.analysis.events import Timeline  # noqa: E402

COLORS = {"MOVING": "tab:blue", "IDLE": "0.85", "FAULT": "tab:red"}
ROBOT_COLORS = {"delta": "tab:blue", "aubo": "tab:orange"}
MAX_CYCLES = 8


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label) or "none"


def _meet_rel(c: Cycle, tl: Timeline) -> float | None:
    """The planned meeting time relative to the cycle start [s] (plan times are ROS times)."""
    if c.t_meet_s is None:
        return None
    return c.t_meet_s - tl.start_ns * 1e-9 - c.t_start


def timeline_chart(cs: list[Cycle], tl: Timeline, label: str, out: Path) -> Path:
    """Gantt chart: per cycle one bar row per robot, coloured by state, time from the photo [s]."""
    group = [c for c in cs if c.strategy == label][:MAX_CYCLES]
    fig, ax = plt.subplots(figsize=(9, 0.6 + 0.55 * 2 * max(1, len(group))))
    ticks, names = [], []
    row = 0
    for c in group:
        for r in ROBOTS:
            for s in c.robots[r].segments:
                ax.barh(row, s.duration, left=s.t0 - c.t_start, height=0.8,
                        color=COLORS.get(s.state, "0.4"), edgecolor="none")
            ticks.append(row)
            names.append(f"{c.tube_id} {r}")
            row += 1
        meet = _meet_rel(c, tl)
        if meet is not None:
            ax.plot([meet, meet], [row - 2.4, row - 0.6], color="k", lw=1.2)
        if c.cycle_time_s is not None:      # Table 2's cycle end: the AUBO released the tube
            ax.plot([c.cycle_time_s] * 2, [row - 2.4, row - 0.6], color="tab:green", lw=1.2)
    ax.set_yticks(ticks, names)
    ax.invert_yaxis()
    ax.set_xlabel("time since the tube was photographed [s]")
    ax.set_title(f"Robot timelines, strategy {label} (blue moving, grey idle, red fault; "
                 "black: planned meeting, green: cycle end)", fontsize=9)
    fig.tight_layout()
    path = out / f"timeline_{_slug(label)}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def interaction_curves(cs: list[Cycle], tl: Timeline, label: str, out: Path, tracks=None) -> Path:
    """y of both robots' tool points against time, with the planned meeting point/time; written as a PNG.

    tracks: robot → [(t, xyz)] (analysis.tracks); default: the status pose_m samples.
    """
    fig = interaction_figure(cs, tl, label, tracks)
    path = out / f"interaction_{_slug(label)}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def interaction_figure(cs: list[Cycle], tl: Timeline, label: str, tracks=None):
    """The interaction curves' figure: each robot in its colour (ROBOT_COLORS), one line style per tube."""
    if tracks is None:
        tracks = {r: [(t, st.pose_m) for t, st in tl.status.get(r, []) if st.pose_m is not None] for r in ROBOTS}
    group = [c for c in cs if c.strategy == label][:MAX_CYCLES]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    styles = ("-", "--", ":", "-.")
    for k, c in enumerate(group):
        style = styles[k % len(styles)]
        for r in ROBOTS:
            pts = [(t - c.t_start, xyz[1]) for t, xyz in tracks.get(r, []) if c.t_start <= t <= c.t_end]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], style, color=ROBOT_COLORS[r], lw=1.2,
                        marker=".", ms=3, label=f"{c.tube_id} {r}")
        meet = _meet_rel(c, tl)
        if meet is not None and c.point_m is not None:
            ax.plot([meet], [c.point_m[1]], "o", color="k", ms=6, mfc="none")
    ax.set_xlabel("time since the tube was photographed [s]")
    ax.set_ylabel("y in cell [m]")
    ax.set_title(f"Interaction curves, strategy {label} (blue delta, orange AUBO; one line style per tube; "
                 "circle: planned meeting)", fontsize=9)
    if group:
        ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
