"""An independent reading of a bag with mcap + mcap-ros2-support only (no rosbags), to check a report.

`read` gives the topic counts, the photo times and each robot's state changes straight from the MCAP
file; `compare` lists every report number that disagrees with them (empty = the report matches the bag).
The end-to-end test runs it on the demo's bag.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from aliquot_msgs_py import names
from aliquot_planner.recording import recover


@dataclass
class Independent:
    """What mcap alone reads from the bag (times in s from the first message)."""

    counts: dict[str, int] = field(default_factory=dict)
    photos: list[tuple[float, str]] = field(default_factory=list)           # (t, tube_id)
    changes: dict[str, list[tuple[float, str]]] = field(default_factory=dict)  # robot → (t, new state)
    end_s: float = 0.0


def read(bag: Path | str) -> Independent:
    """Decode the bag's MCAP file with mcap_ros2 (JSON payloads with json, not aliquot_msgs_py)."""
    path = recover.mcap_file(bag)
    rows = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            rows.append((message.log_time, channel.topic, decoded))
    out = Independent()
    if not rows:
        return out
    t0 = rows[0][0]
    status_topics = {names.absolute(names.robot_topic(r, "status")): r for r in names.ROBOTS}
    last: dict[str, str] = {}
    for t_ns, topic, msg in rows:
        t = (t_ns - t0) * 1e-9
        out.counts[topic] = out.counts.get(topic, 0) + 1
        if topic == names.absolute(names.TUBE_PHOTOGRAPHED):
            d = _json(msg.data)
            if d is not None:
                out.photos.append((t, str(d.get("tube_id"))))
        elif topic in status_topics:
            d = _json(msg.data)
            robot = status_topics[topic]
            if d is not None and d.get("state") != last.get(robot):
                last[robot] = d.get("state")
                out.changes.setdefault(robot, []).append((t, d.get("state")))
        out.end_s = t
    return out


def _json(text: str) -> dict | None:
    try:
        d = json.loads(text)
    except ValueError:
        return None
    return d if isinstance(d, dict) else None


def compare(rep: dict[str, Any], ind: Independent, tol_s: float = 1e-6) -> list[str]:
    """Every disagreement between a report (report.json data) and the independent reading."""
    bad: list[str] = []
    counts = {t: i["count"] for t, i in rep["topics"].items()}
    if counts != ind.counts:
        bad.append(f"topic counts differ: report {counts} vs mcap {ind.counts}")
    if rep["messages"] != sum(ind.counts.values()):
        bad.append(f"message count {rep['messages']} vs mcap {sum(ind.counts.values())}")
    cycles = rep["cycles"]
    if [c["tube_id"] for c in cycles] != [tube for _t, tube in ind.photos]:
        bad.append("cycle tubes differ from the photographed tubes")
    for i, c in enumerate(cycles):
        if i < len(ind.photos) and abs(c["t_start"] - ind.photos[i][0]) > tol_s:
            bad.append(f"cycle {c['index']} starts at {c['t_start']} but its photo is at {ind.photos[i][0]}")
        if i + 1 < len(ind.photos):
            want = ind.photos[i + 1][0] - ind.photos[i][0]
            if not c["closed"] or abs(c["period_s"] - want) > tol_s:
                bad.append(f"cycle {c['index']} period {c['period_s']} vs photo-to-photo {want}")
        for robot, rc in c["robots"].items():
            moving = _time_in(ind.changes.get(robot, []), "MOVING", c["t_start"], c["t_end"], ind.end_s)
            if abs(rc["moving_s"] - moving) > 1e-6 + tol_s:
                bad.append(f"cycle {c['index']} {robot} moving {rc['moving_s']} vs {moving}")
            idle = _time_in(ind.changes.get(robot, []), "IDLE", c["t_start"], c["t_end"], ind.end_s)
            if abs(rc["wait_s"] - idle) > 1e-6 + tol_s:
                bad.append(f"cycle {c['index']} {robot} wait {rc['wait_s']} vs {idle}")
    return bad


def _time_in(changes: list[tuple[float, str]], state: str, a: float, b: float, end_s: float) -> float:
    """Time in `state` within [a, b] from state-change instants (a state lasts until the next change)."""
    total = 0.0
    for k, (t, s) in enumerate(changes):
        if s != state:
            continue
        t_next = changes[k + 1][0] if k + 1 < len(changes) else max(end_s, b)
        total += max(0.0, min(t_next, b) - max(t, a))
    return total
