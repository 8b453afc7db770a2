"""The least gap between the robots, measured offline from a bag the way the contact monitor measures it
online (the same core, aliquot_planner.cell.monitor): both robots' joint states paired by header stamp,
the AUBO's payload by the Scenario in force, the meeting rule; per scenario, per link pair and per cycle.

The AUBO base, the separation limit and the pairing bound are the ones the monitor ran with (its last
monitor/contacts message in the bag) when the bag has them, else the zones artifact and config/.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from aliquot_msgs_py import names, payloads
from aliquot_planner.analysis.bagio import BagData
from aliquot_planner.cell import monitor
from aliquot_planner.cell.contact import ClearanceModel
from aliquot_planner.config import CellConfig, load_cell_config, repo_root
from aliquot_planner.kinematics import aubo as ak

JOINTS = {"delta": monitor.DELTA_JOINT_NAMES, "aubo": ak.JOINT_NAMES}
TOPICS = {names.absolute(names.DELTA_JOINT_STATES): "delta", names.absolute(names.AUBO_JOINT_STATES): "aubo"}


def monitor_params(path: Path | str | None = None) -> dict[str, Any]:
    """config/contact_monitor.yaml's ros__parameters (the pairing bound, the default payload)."""
    p = Path(path) if path else repo_root() / "config" / "contact_monitor.yaml"
    raw = yaml.safe_load(p.read_text("utf8")) or {}
    for v in raw.values():
        if isinstance(v, dict) and "ros__parameters" in v:
            return dict(v["ros__parameters"])
    return {}


def joint_series(bag: BagData) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, int]]:
    """Each robot's (stamps [s], joints) from its joint_states (by name), and the samples refused per robot."""
    rows: dict[str, list] = {"delta": [], "aubo": []}
    bad = {"delta": 0, "aubo": 0}
    for rec in bag.records:
        robot = TOPICS.get(rec.topic)
        if robot is None:
            continue
        m = rec.msg
        t = int(m.header.stamp.sec) + int(m.header.stamp.nanosec) * 1e-9
        got = list(m.name)
        try:
            q = [float(m.position[got.index(n)]) for n in JOINTS[robot]]
        except (ValueError, IndexError):
            bad[robot] += 1
            continue
        if t <= 0.0 or not all(math.isfinite(x) for x in q):
            bad[robot] += 1
            continue
        rows[robot].append((t, q))
    out = {}
    for r, n in (("delta", 3), ("aubo", 6)):
        t = np.array([x[0] for x in rows[r]], dtype=float)
        q = np.array([x[1] for x in rows[r]], dtype=float).reshape(len(t), n)
        out[r] = (t, q)
    return out, bad


def scenarios(bag: BagData, default_carrying: str = "none") -> monitor.Scenarios:
    """The Scenario messages of the bag, by their stamps."""
    sc = monitor.Scenarios(default_carrying)
    topic = names.absolute(names.SCENARIO)
    for rec in bag.records:
        if rec.topic == topic:
            try:
                s = payloads.Scenario.from_json(rec.msg.data)
            except payloads.PayloadError:
                continue
            sc.add(s.stamp_s, s.scenario, s.aubo_carrying)
    return sc


def monitor_settings(bag: BagData) -> dict[str, Any]:
    """What the monitor ran with, from its last monitor/contacts message ({} when the bag has none)."""
    topic = names.absolute(names.CONTACTS)
    for rec in reversed(bag.records):
        if rec.topic == topic:
            try:
                d = json.loads(rec.msg.data)
            except ValueError:
                continue
            if isinstance(d, dict):
                return d
    return {}


def analyse(bag: BagData, cell: CellConfig | None = None, zones_dir: Path | str | None = None,
            params: dict[str, Any] | None = None) -> tuple[dict[str, Any], monitor.Tally]:
    """The least gap of a bag: the monitor's figures (Tally.to_dict) plus what they were measured with and the
    sample gaps beyond the bound (times from the bag's start); and the tally (its series: per_window)."""
    from aliquot_planner.cell.params import aubo_base_from_zones

    cell = cell or load_cell_config()
    params = monitor_params() if params is None else params
    ran = monitor_settings(bag)
    if isinstance(ran.get("aubo_base_m"), list) and len(ran["aubo_base_m"]) == 3:
        base, base_from = np.asarray(ran["aubo_base_m"], float), "monitor"
    elif zones_dir is not None and (Path(zones_dir) / "zones.json").is_file():
        base, base_from = np.asarray(aubo_base_from_zones(zones_dir, (0.0, 0.0, 0.0)), float), "zones"
    else:
        base, base_from = np.asarray(params.get("aubo_base_m", [-0.25, 0.0, -1.13]), float), "config"
    min_sep = ran.get("min_separation_m")
    model = ClearanceModel(cell, base, float(min_sep) if isinstance(min_sep, (int, float)) else None)
    max_gap = float(ran.get("max_pair_gap_limit_s") or params.get("max_pair_gap_s", 0.1))
    series, bad = joint_series(bag)
    tally, gaps = monitor.analyse(model, series, scenarios(bag, str(params.get("default_carrying", "none"))),
                                  max_gap)
    out = tally.to_dict()
    t0 = bag.start_ns * 1e-9
    out.update({
        "aubo_base_m": base.tolist(), "aubo_base_from": base_from, "max_pair_gap_limit_s": max_gap,
        "corridor_m": model.corridor_m, "bad_samples": bad,
        "sample_gaps": {r: [[a - t0, b - t0] for a, b in g] for r, g in gaps.items()},
        "uncovered_s": {r: float(sum(b - a for a, b in g)) for r, g in gaps.items()},
    })
    return out, tally


def per_window(tally: monitor.Tally, t0_s: float, windows: list[tuple[float, float, bool]]) -> list[float | None]:
    """Least gap [m] of the covered instants inside each (start, end, closed) window [s from bag start]."""
    if not tally.series:
        return [None for _ in windows]
    t = np.concatenate([s[0] for s in tally.series]) - t0_s
    g = np.concatenate([s[1] for s in tally.series])
    out = []
    for a, b, closed in windows:
        m = (t >= a) & ((t < b) if closed else (t <= b))
        out.append(float(np.min(g[m])) if np.any(m) else None)
    return out



def of_bag(bag: Path | str, zones_dir: Path | str | None = None,
           cell_config: Path | str | None = None) -> dict[str, Any]:
    """The least-gap figures of a bag directory (what `aliquot bag report` writes as report.json least_gap;
    its min_gap_m is the demo's least_gap_m)."""
    from aliquot_planner.analysis import bagio

    return analyse(bagio.load(bag), load_cell_config(cell_config), zones_dir)[0]
