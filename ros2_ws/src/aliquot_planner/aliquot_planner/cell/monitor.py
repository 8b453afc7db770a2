"""The contact monitor's core, shared by the node (online) and `aliquot bag report` (offline): both robots'
joint states paired by stamp (cell/pairing.py), the clearance with the payload and the meeting rule
(cell/contact.py ClearanceModel) under what the AUBO carries (the Scenario in force at each instant), and a
tally: least gaps overall, per scenario and per link pair, the bore clearance, contact and breach episodes,
uncovered instants. Pure numpy; times are ROS times [s], lengths [m].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aliquot_planner.cell import pairing
from aliquot_planner.cell.contact import ClearanceModel, carrying_key
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk

JOINTS = {"delta": 3, "aubo": len(ak.JOINT_NAMES)}
DELTA_JOINT_NAMES = ("theta1", "theta2", "theta3")
UNKNOWN = "unknown"


@dataclass(frozen=True)
class Least:
    """A least clearance [m], when [s, ROS time] and where (link pair, scenario, payload)."""

    gap_m: float
    t_s: float
    delta_link: str
    aubo_link: str
    scenario: str
    carrying: str

    def to_dict(self) -> dict[str, Any]:
        return {"gap_m": self.gap_m, "t_s": self.t_s, "delta_link": self.delta_link, "aubo_link": self.aubo_link,
                "scenario": self.scenario, "carrying": self.carrying}


@dataclass(frozen=True)
class Event:
    """The start of an episode: kind 'contact' (a gap < 0) or 'breach' (a gap < min_separation), at t_s."""

    kind: str
    t_s: float
    where: Least
    bore: bool          # True: the tip against the held tube's bore (the meeting), False: a link gap


@dataclass
class Tally:
    """What the monitor measured (see the module docstring)."""

    min_separation_m: float
    samples: int = 0
    uncovered: int = 0
    contacts: int = 0
    breaches: int = 0
    least: Least | None = None
    bore: Least | None = None
    by_scenario: dict[str, Least] = field(default_factory=dict)
    by_pair: dict[str, float] = field(default_factory=dict)
    meeting_samples: int = 0
    in_contact: bool = False
    in_breach: bool = False
    max_gap_s: dict[str, float] = field(default_factory=lambda: {"delta": 0.0, "aubo": 0.0})
    events: list[Event] = field(default_factory=list)
    keep_series: bool = False                     # offline: keep (t, least gap) of every covered instant
    series: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)

    def add(self, paired: pairing.Paired, ev, rows: np.ndarray, scenario: str, carrying: str) -> list[Event]:
        """Tally instants `rows` of a pairing, evaluated as ev (same rows, in order); returns the new episodes."""
        new: list[Event] = []
        t = paired.t[rows]
        covered = paired.covered[rows]
        for r in pairing.ROBOTS:
            g = paired.gap_s[r][rows]
            if len(g):
                self.max_gap_s[r] = max(self.max_gap_s[r], float(np.max(g)))
        least = ev.least
        self.uncovered += int(np.count_nonzero(~covered))
        flat = ev.gaps.reshape(len(t), -1)
        valid = covered & np.isfinite(least)
        if self.keep_series and np.any(valid):
            self.series.append((t[valid], least[valid]))
        if np.any(valid):
            col = np.where(np.isnan(flat[valid]), np.inf, flat[valid]).min(axis=0)
            for k in np.nonzero(np.isfinite(col))[0]:
                a, b = divmod(int(k), len(ev.aubo_links))
                key = f"{dk.LINK_NAMES[a]}/{ev.aubo_links[b]}"
                self.by_pair[key] = min(self.by_pair.get(key, math.inf), float(col[k]))
        for i in range(len(t)):
            if not valid[i]:
                continue
            self.samples += 1
            g = float(least[i])
            bore = float(ev.bore_m[i])
            if ev.meeting[i]:
                self.meeting_samples += 1
            if g < math.inf and (self.least is None or g < self.least.gap_m):
                self.least = Least(g, float(t[i]), *ev.least_pair(i), scenario, carrying)
            if g < math.inf:
                sc = self.by_scenario.get(scenario)
                if sc is None or g < sc.gap_m:
                    self.by_scenario[scenario] = Least(g, float(t[i]), *ev.least_pair(i), scenario, carrying)
            if math.isfinite(bore) and (self.bore is None or bore < self.bore.gap_m):
                self.bore = Least(bore, float(t[i]), "tool", "tube bore", scenario, carrying)
            bore_hit = math.isfinite(bore) and bore < 0.0   # never, by the meeting rule; kept as a guard
            touching = g < 0.0 or bore_hit
            breach = g < self.min_separation_m or bore_hit
            if touching and not self.in_contact:
                self.contacts += 1
                new.append(self._event("contact", t[i], ev, i, g, bore, bore_hit and not g < 0.0, scenario, carrying))
            if breach and not self.in_breach:
                self.breaches += 1
                new.append(self._event("breach", t[i], ev, i, g, bore, bore_hit and not g < self.min_separation_m,
                                       scenario, carrying))
            self.in_contact, self.in_breach = touching, breach
        self.events += new
        return new

    @staticmethod
    def _event(kind, t, ev, i, g, bore, at_bore, scenario, carrying) -> Event:
        if at_bore:
            where = Least(bore, float(t), "tool", "tube bore", scenario, carrying)
        else:
            where = Least(g, float(t), *ev.least_pair(i), scenario, carrying)
        return Event(kind, float(t), where, at_bore)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready figures (None where nothing was measured)."""
        return {
            "samples": self.samples, "uncovered_samples": self.uncovered, "contacts": self.contacts,
            "breaches": self.breaches, "in_contact": self.in_contact, "in_breach": self.in_breach,
            "min_separation_m": self.min_separation_m,
            "min_gap_m": self.least.gap_m if self.least else None,
            "min_at": self.least.to_dict() if self.least else None,
            "min_bore_clearance_m": self.bore.gap_m if self.bore else None,
            "bore_at": self.bore.to_dict() if self.bore else None,
            "meeting_samples": self.meeting_samples,
            "by_scenario": {k: v.to_dict() for k, v in sorted(self.by_scenario.items())},
            "by_pair": dict(sorted(self.by_pair.items(), key=lambda kv: kv[1])),
            "max_pair_gap_s": dict(self.max_gap_s),
        }


@dataclass
class Scenarios:
    """What is in force when: (stamp [s], scenario, carrying) in stamp order; before the first, `default`."""

    default_carrying: str = "none"
    changes: list[tuple[float, str, str]] = field(default_factory=list)

    def add(self, t: float, scenario: str, carrying: str | None) -> None:
        self.changes.append((float(t), scenario, carrying_key(carrying)))
        self.changes.sort(key=lambda c: c[0])

    def segments(self, t: np.ndarray) -> list[tuple[np.ndarray, str, str]]:
        """Rows of instants t grouped by the scenario in force: [(rows, scenario, carrying)], in time order."""
        stamps = np.array([c[0] for c in self.changes])
        idx = np.searchsorted(stamps, t, side="right") - 1 if len(stamps) else np.full(len(t), -1)
        out = []
        for k in np.unique(idx):
            rows = np.nonzero(idx == k)[0]
            sc, ca = (UNKNOWN, carrying_key(self.default_carrying)) if k < 0 else self.changes[k][1:]
            out.append((rows, sc, ca))
        out.sort(key=lambda x: x[0][0])
        return out


def evaluate(model: ClearanceModel, tally: Tally, paired: pairing.Paired, scenarios: Scenarios,
             chunk: int = 4096) -> list[Event]:
    """Evaluate and tally the instants of a pairing (in time order) under the scenarios in force."""
    new: list[Event] = []
    if len(paired) == 0:
        return new
    for rows, scenario, carrying in scenarios.segments(paired.t):
        for k in range(0, len(rows), chunk):
            r = rows[k:k + chunk]
            ev = model.evaluate(paired.q["delta"][r], paired.q["aubo"][r], carrying)
            new += tally.add(paired, ev, r, scenario, carrying)
    return new


class MonitorCore:
    """Online: feed joint samples (by stamp) and scenarios as they arrive; tallies what becomes evaluable."""

    def __init__(self, model: ClearanceModel, max_gap_s: float, default_carrying: str = "none"):
        self.model = model
        self.pairer = pairing.StampPairer(dict(JOINTS), float(max_gap_s))
        self.tally = Tally(model.min_separation_m)
        self.scenarios = Scenarios(default_carrying)
        self.late_scenarios = 0          # Scenarios stamped before instants already evaluated (under the old one)
        self.max_scenario_late_s = 0.0

    def set_scenario(self, t: float, scenario: str, carrying: str | None) -> bool:
        """A Scenario stamped t [s]; False when it came after instants it governs were evaluated (they keep
        the previous payload: counted, the offline figure from the bag is exact)."""
        self.scenarios.add(t, scenario, carrying)
        if t < self.pairer.t_done:
            self.late_scenarios += 1
            self.max_scenario_late_s = max(self.max_scenario_late_s, self.pairer.t_done - t)
            return False
        return True

    def add(self, robot: str, t: float, q) -> list[Event]:
        """One joint sample of a robot (stamp t [s]); the episodes it starts."""
        got = self.pairer.add(robot, t, q)
        return evaluate(self.model, self.tally, got, self.scenarios) if got is not None else []


def analyse(model: ClearanceModel, series: dict[str, tuple[np.ndarray, np.ndarray]], scenarios: Scenarios,
            max_gap_s: float) -> tuple[Tally, dict[str, list[tuple[float, float]]]]:
    """Offline: the whole of both series at once; the tally and each robot's sample gaps beyond max_gap_s."""
    clean = {r: pairing.clean(*series[r], JOINTS[r]) for r in pairing.ROBOTS}
    paired = pairing.pair(clean, max_gap_s)
    tally = Tally(model.min_separation_m, keep_series=True)
    evaluate(model, tally, paired, scenarios)
    gaps = {}
    if len(paired):
        for r in pairing.ROBOTS:
            gaps[r] = pairing.uncovered_intervals(clean[r][0], max_gap_s, float(paired.t[0]), float(paired.t[-1]))
    return tally, gaps
