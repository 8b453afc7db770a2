"""What an operator sees of the running cell, gathered from its topics: both robots' state and faults, the
active scenario, who holds control, the interaction plan, the sequencer's cycle in progress and the last
cycles' times, contacts and the latest refusals. Pure Python (no ROS): `aliquot cell status` and the
operator panel feed it decoded messages and read `snapshot()`, a JSON-ready dict (SI units, times in s).
"""
from __future__ import annotations

import json
import math
import threading
from collections import deque
from typing import Any

import numpy as np

from aliquot_msgs_py import names, payloads
from aliquot_planner.hmi.control import holder_of

#: How many refusals and cycle marks are kept.
KEEP = 10


def diag_key(name: str) -> str:
    """A /diagnostics status name without the leading slash and namespace, a component after ': ' joined with
    '/' ('/aliquot/sequencer', 'aliquot/sequencer' give 'sequencer'; '/aliquot/sequencer: cycle' and
    'aliquot/sequencer/cycle' give 'sequencer/cycle')."""
    key = name.lstrip("/").replace(": ", "/")
    ns = names.NAMESPACE.strip("/") + "/"
    return key[len(ns):] if key.startswith(ns) else key


def _num(v: str) -> float | str:
    try:
        x = float(v)
    except ValueError:
        return v
    return x if math.isfinite(x) else v


class CellState:
    """The latest of everything the operator sees; feed it from any thread, read snapshot() from any other."""

    def __init__(self, clock=None, on_change=None) -> None:
        import time

        self._clock = clock or time.time
        self._on_change = on_change
        self._lock = threading.Lock()
        self.status: dict[str, tuple[float, payloads.RobotStatus]] = {}
        self.joints: dict[str, tuple[float, np.ndarray]] = {}
        self.scenario: tuple[float, payloads.Scenario] | None = None
        self.plan: tuple[float, payloads.InteractionPlan] | None = None
        self.contacts: tuple[float, dict] | None = None
        self.sequencer: tuple[float, dict] | None = None
        self.marks: deque[dict] = deque(maxlen=KEEP)
        self.rejections: deque[dict] = deque(maxlen=KEEP)
        self.bad: deque[str] = deque(maxlen=KEEP)
        self.updates = 0

    # --------------------------------------------------------------------------------------------- feed
    def _bump(self) -> None:
        """Count an update and tell the listener (called with the lock held; the listener must not block)."""
        self.updates += 1
        if self._on_change is not None:
            self._on_change()

    def _decode(self, cls, text: str, topic: str):
        try:
            return cls.from_json(text)
        except payloads.PayloadError as exc:
            self.bad.append(f"{topic}: {exc}")
            return None

    def on_status(self, robot: str, text: str) -> payloads.RobotStatus | None:
        """A `<robot>/status` message (RobotStatus JSON)."""
        st = self._decode(payloads.RobotStatus, text, names.robot_topic(robot, "status"))
        if st is not None:
            with self._lock:
                self.status[robot] = (self._clock(), st)
                self._bump()
        return st

    def on_joints(self, robot: str, q: np.ndarray) -> None:
        """A robot's measured joints [rad] (already checked: finite, in the robot's joint order)."""
        with self._lock:
            self.joints[robot] = (self._clock(), np.asarray(q, dtype=float))
            if self._on_change is not None:
                self._on_change()

    def on_scenario(self, text: str) -> None:
        """A `scenario` message (Scenario JSON)."""
        sc = self._decode(payloads.Scenario, text, names.SCENARIO)
        if sc is not None:
            with self._lock:
                self.scenario = (self._clock(), sc)
                self._bump()

    def on_plan(self, text: str) -> None:
        """An `interaction/plan` message (InteractionPlan JSON)."""
        plan = self._decode(payloads.InteractionPlan, text, names.INTERACTION_PLAN)
        if plan is not None:
            with self._lock:
                self.plan = (self._clock(), plan)
                self._bump()

    def on_contacts(self, text: str) -> None:
        """A `monitor/contacts` message (Contacts JSON, a plain object)."""
        try:
            d = json.loads(text)
            if not isinstance(d, dict):
                raise ValueError("not an object")
        except ValueError as exc:
            self.bad.append(f"{names.CONTACTS}: {exc}")
            return
        with self._lock:
            self.contacts = (self._clock(), d)
            self._bump()

    def on_rejection(self, text: str) -> None:
        """An `events/rejected` message (Rejection JSON)."""
        rej = self._decode(payloads.Rejection, text, names.REJECTED)
        if rej is not None:
            with self._lock:
                self.rejections.append({"stamp_s": rej.stamp_s, "node": rej.node, "topic": rej.topic,
                                        "reason": rej.reason})
                self._bump()

    def on_diagnostic(self, name: str, level: int, message: str, values: dict[str, str]) -> None:
        """One /diagnostics status; the sequencer's ('sequencer', 'sequencer/cycle') are kept."""
        key = diag_key(name)
        if key == "sequencer":
            cycles = sorted(((int(k[len("cycle_"):-len("_s")]), float(v)) for k, v in values.items()
                             if k.startswith("cycle_") and k.endswith("_s") and k[6:-2].isdigit()), key=lambda c: c[0])
            d = {"level": level, "message": message, "state": values.get("state", ""),
                 "error": values.get("error", ""), "strategy": values.get("strategy", ""),
                 "delay_s": _num(values.get("delay_s", "nan")), "scenario": values.get("scenario", ""),
                 "cycles": [{"tube": k, "cycle_s": v} for k, v in cycles]}
            with self._lock:
                self.sequencer = (self._clock(), d)
                self._bump()
        elif key == "sequencer/cycle":
            mark = {"mark": values.get("mark", ""), "tube": values.get("tube", ""),
                    "t_s": _num(values.get("t_s", "nan"))}
            if "cycle_s" in values:
                mark["cycle_s"] = _num(values["cycle_s"])
            with self._lock:
                self.marks.append(mark)
                self._bump()

    # --------------------------------------------------------------------------------------------- read
    def joints_of(self, robot: str) -> np.ndarray | None:
        """The latest measured joints of a robot [rad] (None before the first)."""
        with self._lock:
            got = self.joints.get(robot)
        return None if got is None else got[1]

    def robot(self, robot: str) -> payloads.RobotStatus | None:
        """The latest status of a robot (None before the first)."""
        with self._lock:
            got = self.status.get(robot)
        return got[1] if got else None

    def snapshot(self) -> dict[str, Any]:
        """Everything, as plain JSON-ready data; `age_s` = seconds since each item was received."""
        now = self._clock()
        with self._lock:
            robots = {}
            for r in names.ROBOTS:
                got = self.status.get(r)
                if got is None:
                    robots[r] = None
                    continue
                t, st = got
                robots[r] = {"state": st.state, "enabled": st.enabled, "connected": st.connected,
                             "fault": st.fault, "joints": (dict(zip(st.joint_names, st.joint_positions_rad, strict=True))
                                                     if st.joint_positions_rad else {}),
                             "pose_m": st.pose_m, "active_command": st.active_command,
                             "last_command": st.last_command, "last_result": st.last_result,
                             "last_reason": st.last_reason, "scenario": st.scenario, "carrying": st.carrying,
                             "holder": holder_of(st), "stamp_s": st.stamp_s, "age_s": now - t}
            scen = None
            if self.scenario is not None:
                t, sc = self.scenario
                scen = {"scenario": sc.scenario, "aubo_carrying": sc.aubo_carrying, "reason": sc.reason,
                        "stamp_s": sc.stamp_s, "age_s": now - t}
            plan = None
            if self.plan is not None:
                t, p = self.plan
                plan = {"tube_id": p.tube_id, "mode": p.mode, "point_m": p.point_m, "t_meet_s": p.t_meet_s,
                        "predicted_delay_s": p.predicted_delay_s, "saved_s": p.saved_s,
                        "peak_speed_mps": p.peak_speed_mps, "step": p.inputs.get("step"),
                        "reason": p.inputs.get("reason", ""), "stamp_s": p.stamp_s, "age_s": now - t}
            seq = None
            if self.sequencer is not None:
                t, d = self.sequencer
                seq = {**d, "age_s": now - t}
            marks = list(self.marks)
            contacts = None
            if self.contacts is not None:
                t, c = self.contacts
                contacts = {"contacts": c.get("contacts"), "min_gap_m": c.get("min_gap_m"),
                            "in_contact": c.get("in_contact"), "min_at": c.get("min_at"), "age_s": now - t}
            out = {"stamp_s": now, "robots": robots, "scenario": scen, "plan": plan, "sequencer": seq,
                   "cycle": _cycle_in_progress(seq, marks), "marks": marks, "contacts": contacts,
                   "control": {r: (robots[r] or {}).get("holder") for r in names.ROBOTS},
                   "rejections": list(self.rejections), "undecodable": list(self.bad), "updates": self.updates}
        return out


def _cycle_in_progress(seq: dict | None, marks: list[dict]) -> dict | None:
    """The tube of the latest cycle mark and that mark, while the sequencer runs (None otherwise)."""
    if not seq or seq.get("state") not in ("RUNNING", "PAUSED") or not marks:
        return None
    last = marks[-1]
    done = {c["tube"] for c in seq.get("cycles", [])}
    tube = last.get("tube")
    try:
        tube_n = int(tube)
    except (TypeError, ValueError):
        tube_n = None
    return {"tube": tube, "last_mark": last.get("mark"), "t_s": last.get("t_s"),
            "finished": tube_n in done if tube_n is not None else False}
