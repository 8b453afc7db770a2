"""The cell's events and states as time series, decoded from a bag's records (times in s from bag start).

String topics carry aliquot_msgs_py payloads and are decoded with payloads.decode; a payload that does not
decode is kept in `errors` with its topic and time, so the report shows it instead of dropping it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from aliquot_msgs_py import names, payloads
from aliquot_planner.analysis.bagio import BagData

_ABS = names.absolute


@dataclass
class Timeline:
    """Decoded series; each list holds (t_s, item) in time order."""

    start_ns: int
    end_s: float
    status: dict[str, list[tuple[float, payloads.RobotStatus]]] = field(default_factory=lambda: {"delta": [], "aubo": []})
    photos: list[tuple[float, payloads.TubePhotographed]] = field(default_factory=list)
    plans: list[tuple[float, payloads.InteractionPlan]] = field(default_factory=list)
    tips: list[tuple[float, payloads.TipInstalled]] = field(default_factory=list)
    scenarios: list[tuple[float, payloads.Scenario]] = field(default_factory=list)
    rejections: list[tuple[float, payloads.Rejection]] = field(default_factory=list)
    diagnostics: list[tuple[float, dict[str, Any]]] = field(default_factory=list)  # name, level, message, values
    errors: list[tuple[float, str, str]] = field(default_factory=list)            # topic, reason
    counts: dict[str, int] = field(default_factory=dict)
    tracks: dict[str, list] = field(default_factory=dict)                          # set by report.analyse
    motion_names: dict[tuple[int, int], str] = field(default_factory=dict)         # command id → cycle step


MOTION_DIAG = "/aliquot/sequencer: motion"


def command_key(cmd: str | None) -> tuple[int, int] | None:
    """A command id 'sec.nanosec' (zero-padded or not) as (sec, nanosec); None if it is not one."""
    if not cmd or "." not in cmd:
        return None
    a, b = cmd.split(".", 1)
    try:
        return int(a), int(b)
    except ValueError:
        return None


def motion_name(tl: Timeline, cmd: str | None) -> str | None:
    """The cycle step a command was (the sequencer's motion name), else the raw command id."""
    key = command_key(cmd)
    return tl.motion_names.get(key, cmd) if key is not None else cmd


_PAYLOAD_TOPICS = {
    _ABS(names.DELTA_STATUS): ("status", "delta", payloads.RobotStatus),
    _ABS(names.AUBO_STATUS): ("status", "aubo", payloads.RobotStatus),
    _ABS(names.TUBE_PHOTOGRAPHED): ("photos", None, payloads.TubePhotographed),
    _ABS(names.INTERACTION_PLAN): ("plans", None, payloads.InteractionPlan),
    _ABS(names.TIP_INSTALLED): ("tips", None, payloads.TipInstalled),
    _ABS(names.SCENARIO): ("scenarios", None, payloads.Scenario),
    _ABS(names.REJECTED): ("rejections", None, payloads.Rejection),
}


def _level(v) -> int:
    if isinstance(v, (bytes, bytearray)):
        return v[0]
    return int(v)


def _number(text: str) -> float | None:
    try:
        x = float(text)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def timeline(bag: BagData) -> Timeline:
    """Decode the payload topics and /diagnostics of a bag into a Timeline."""
    t0 = bag.start_ns
    tl = Timeline(start_ns=t0, end_s=(bag.end_ns - t0) * 1e-9)
    for rec in bag.records:
        t = (rec.t_ns - t0) * 1e-9
        tl.counts[rec.topic] = tl.counts.get(rec.topic, 0) + 1
        spec = _PAYLOAD_TOPICS.get(rec.topic)
        if spec is not None:
            attr, robot, cls = spec
            try:
                p = payloads.decode(rec.msg.data)
                if not isinstance(p, cls):
                    raise payloads.PayloadError(f"expected {cls.schema()}, got {p.schema()}")
            except payloads.PayloadError as exc:
                tl.errors.append((t, rec.topic, str(exc)))
                continue
            if attr == "status":
                tl.status[robot].append((t, p))
            else:
                getattr(tl, attr).append((t, p))
        elif rec.topic == names.DIAGNOSTICS:
            for st in rec.msg.status:
                vals = {kv.key: kv.value for kv in st.values}
                if st.name == MOTION_DIAG:       # the sequencer names each motion it sends
                    key = command_key(vals.get("command"))
                    if key is not None and vals.get("name"):
                        tl.motion_names[key] = vals["name"]
                    continue
                tl.diagnostics.append((t, {
                    "name": st.name, "level": _level(st.level), "message": st.message, "values": vals,
                }))
    return tl


def margins(tl: Timeline) -> list[tuple[float, str, float]]:
    """Every zone-margin sample (t_s, source, metres): numbers under keys ending in 'margin_m'.

    Sources: RobotStatus.extra (at any depth, source = robot) and /diagnostics values (source = status name).
    """
    out: list[tuple[float, str, float]] = []

    def walk(t: float, src: str, obj: Any) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                if isinstance(k, str) and k.endswith("margin_m") and isinstance(v, (int, float)) \
                        and not isinstance(v, bool) and math.isfinite(v):
                    out.append((t, src, float(v)))
                else:
                    walk(t, src, v)
        elif isinstance(obj, list):
            for v in obj:
                walk(t, src, v)

    for robot, series in tl.status.items():
        for t, st in series:
            walk(t, robot, st.extra)
    for t, d in tl.diagnostics:
        for k, v in d["values"].items():
            x = _number(v)
            if k.endswith("margin_m") and x is not None:
                out.append((t, d["name"], x))
    out.sort(key=lambda s: s[0])
    return out
