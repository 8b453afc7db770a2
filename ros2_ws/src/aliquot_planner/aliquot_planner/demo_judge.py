"""How `make demo` judges a run of the emulated cell, and the report.json it writes. Pure Python (no ROS).

The demo fails for what is wrong with the cell: a contact between the robots, a motion a driver refused, a
driver fault, a lost message (a cycle that never reported its time) or a run that timed out. The agreement of
the measured cycle times with the DES is reported, never judged: on a loaded machine every motion runs a few
per cent late, and the drivers' timing is not what the demo tests.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aliquot_planner.cell.plancheck import scenario_share


@dataclass
class StatusTally:
    """Refusals and faults seen in the drivers' statuses (RobotStatus mappings), each counted once."""

    refusals: list[dict[str, Any]] = field(default_factory=list)
    faults: list[dict[str, Any]] = field(default_factory=list)
    _seen: set = field(default_factory=set)

    def feed(self, robot: str, status: dict[str, Any]) -> None:
        """One status message of `robot`."""
        if status.get("last_result") == "refused":
            key = ("refused", robot, status.get("last_command"), status.get("last_reason"))
            if key not in self._seen:
                self._seen.add(key)
                self.refusals.append({"robot": robot, "command": status.get("last_command"),
                                      "reason": status.get("last_reason")})
        fault = status.get("fault") or (status.get("last_reason") if status.get("state") == "FAULT" else None)
        if status.get("state") == "FAULT" or status.get("fault"):
            key = ("fault", robot, fault)
            if key not in self._seen:
                self._seen.add(key)
                self.faults.append({"robot": robot, "fault": fault, "state": status.get("state")})


@dataclass
class ScenarioLog:
    """The scenario switches the sequencer published: (stamp [s], scenario, carrying)."""

    switches: list[tuple[float, str, str | None]] = field(default_factory=list)

    def feed(self, msg: dict[str, Any]) -> None:
        """One Scenario message (its stamp_s, scenario, aubo_carrying)."""
        entry = (float(msg["stamp_s"]), str(msg["scenario"]), msg.get("aubo_carrying"))
        if not self.switches or self.switches[-1] != entry:
            self.switches.append(entry)

    def share(self, t0: float, t1: float) -> dict[str, float]:
        """Fraction of [t0, t1] [s, the switches' clock] in each scenario; before the first switch counts as
        the one in force at t0 (interaction when none was published yet)."""
        before = [s for s in self.switches if s[0] <= t0]
        start = [(t0, before[-1][1], before[-1][2])] if before else []
        return scenario_share(start + [s for s in self.switches if s[0] > t0], t1, t0)


def lost_cycles(expected_per_run: int, measured: dict[str, dict[float, list[float]]],
                runs: list[tuple[str, float]]) -> list[str]:
    """Runs that finished with fewer cycle times than tubes: an event or a status that never arrived."""
    out = []
    for s, d in runs:
        got = measured.get(s, {}).get(d)
        if got is not None and len(got) < expected_per_run:
            out.append(f"{s} @ {d:g} s: {len(got)} of {expected_per_run} cycle times")
    return out


def judge(run_failures: list[str], contacts: dict[str, Any], tally: StatusTally, lost: list[str]) -> list[str]:
    """Why the demo fails (empty: it passes). Cycle-time agreement with the DES is not among the reasons."""
    out = list(run_failures)
    n = contacts.get("contacts")
    if n != 0:
        out.append(f"contact count is {n}, expected 0")
    out += [f"{r['robot']} refused {r['command']}: {r['reason']}" for r in tally.refusals]
    out += [f"{f['robot']} fault: {f['fault']}" for f in tally.faults]
    out += [f"lost: {x}" for x in lost]
    return out


def agreement(worst_pct: float | None, limit_pct: float) -> dict[str, Any]:
    """The cell-vs-DES agreement as reported (not judged): the worst difference and whether it is within."""
    return {"worst_pct": worst_pct, "limit_pct": limit_pct,
            "within": None if worst_pct is None else bool(worst_pct <= limit_pct)}


def report(path: Path, *, contacts: dict[str, Any], tally: StatusTally, share: dict[str, float],
           layout_source: str, cycle_table: dict[str, Any], agreement_: dict[str, Any],
           failures: list[str], lost: list[str]) -> dict[str, Any]:
    """Write build/demo/report.json and return it."""
    gap = contacts.get("min_gap_m")
    doc = {
        "schema": "aliquot/DemoReport/1",
        "ok": not failures,
        "contacts": contacts.get("contacts"),
        "least_gap_m": gap if isinstance(gap, (int, float)) and math.isfinite(gap) else None,
        "refusals": tally.refusals,
        "faults": tally.faults,
        "lost": lost,
        "scenario_share": share,
        "layout_source": layout_source,
        "cycle_table": cycle_table,
        "des_agreement": agreement_,
        "failures": failures,
    }
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return doc
