"""`aliquot bag report`: the numbers of a run (report.json), a readable summary (report.md) and figures."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from aliquot_planner.analysis import bagio, figures, tracks
from aliquot_planner.analysis.cycles import ROBOTS, as_dict, cycles, summary
from aliquot_planner.analysis.events import margins, timeline


def analyse(bag: Path | str, labels: dict[str, str] | None = None,
            zones_dir: Path | str | None = None) -> tuple[dict[str, Any], list, Any]:
    """Read a bag and compute the report data; returns (data, cycles, timeline).

    labels: optional tube_id → strategy label (else the plan's inputs['strategy'], else its mode).
    zones_dir: a zones artifact, for the AUBO's joint-state track (analysis.tracks); None = status poses.
    """
    data = bagio.load(bag)
    tl = timeline(data)
    cs = cycles(tl, labels)
    marg = margins(tl)
    trk, trk_source = tracks.tracks(data, tl, zones_dir)
    faults = [{"t": t, "source": r, "kind": "fault", "reason": st.fault or ""}
              for r in ROBOTS for t, st in tl.status.get(r, []) if st.state == "FAULT"]
    report = {
        "bag": str(Path(bag)),
        "complete": data.complete,
        "custom_data": data.custom_data,
        "duration_s": tl.end_s,
        "messages": len(data.records),
        "topics": data.topics,
        "cycles": [as_dict(c) for c in cs],
        "summary": summary(cs),
        "min_margin_m": {src: min(m for _t, s, m in marg if s == src) for src in sorted({s for _t, s, _m in marg})},
        "faults": faults,
        "rejections": [{"t": t, "node": r.node, "topic": r.topic, "reason": r.reason} for t, r in tl.rejections],
        "decode_errors": [{"t": t, "topic": topic, "reason": why} for t, topic, why in tl.errors],
        "tracks": trk_source,
    }
    tl.tracks = trk
    return report, cs, tl


def _f(x, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def markdown(rep: dict[str, Any], figs: list[Path]) -> str:
    """report.md: summary per strategy, one line per cycle, each cycle's timelines and faults."""
    lines = [f"# Bag report: {rep['bag']}", "",
             f"{rep['messages']} messages over {rep['duration_s']:.2f} s, "
             f"{'complete bag' if rep['complete'] else 'UNFINISHED bag (recorder killed): read up to its last flush'}; "
             f"{len(rep['cycles'])} cycles, {len(rep['faults'])} fault samples, {len(rep['rejections'])} rejections, "
             f"{len(rep['decode_errors'])} undecodable payloads.", "",
             "Cycle = Table 2's measure: the photograph of a tube (events/tube_photographed) to the AUBO's release "
             "of it in the spent rack (the sequencer's mark). Period = photo-to-photo, the throughput's measure "
             "(tubes/h = 3600 / mean period); the last window is open (ends at the last motion) and is not in the "
             "period means. Wait = IDLE time of a robot in the window.", "",
             "## Per strategy", "",
             "| strategy | cycles | closed | mean cycle [s] | stdev [s] | mean period [s] | tubes/h | delta wait [s] | "
             "AUBO wait [s] | faults | min margin [m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, s in rep["summary"].items():
        lines.append(f"| {label} | {s['cycles']} | {s['closed_cycles']} | {_f(s['mean_cycle_s'])} | "
                     f"{_f(s['stdev_cycle_s'])} | {_f(s['mean_period_s'])} | {_f(s['tubes_per_hour'], 1)} | "
                     f"{_f(s['mean_wait_s']['delta'])} | {_f(s['mean_wait_s']['aubo'])} | "
                     f"{s['faults']} | {_f(s['min_margin_m'], 3)} |")
    lines += ["", "## Cycles", "",
              "| # | tube | strategy | mode | point [m] | delay [s] | cycle [s] | period [s] | delta move/wait [s] | "
              "AUBO move/wait [s] | min margin [m] | faults |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in rep["cycles"]:
        pt = "-" if c["point_m"] is None else "(" + ", ".join(f"{x:.3f}" for x in c["point_m"]) + ")"
        d, a = c["robots"]["delta"], c["robots"]["aubo"]
        lines.append(f"| {c['index']} | {c['tube_id']} | {c['strategy']} | {c['mode'] or '-'} | {pt} | "
                     f"{_f(c['predicted_delay_s'])} | {_f(c['cycle_time_s'])} | "
                     f"{_f(c['period_s'])}{'' if c['closed'] else ' (open)'} | "
                     f"{_f(d['moving_s'])}/{_f(d['wait_s'])} | {_f(a['moving_s'])}/{_f(a['wait_s'])} | "
                     f"{_f(c['min_margin_m'], 3)} | {len(c['faults'])} |")
    lines += ["", "## Timelines", ""]
    for c in rep["cycles"]:
        lines.append(f"### Cycle {c['index']} ({c['tube_id']}), t = {c['t_start']:.2f} .. {c['t_end']:.2f} s")
        for r in ROBOTS:
            segs = ", ".join(f"{s['state']} {s['t0'] - c['t_start']:.2f}-{s['t1'] - c['t_start']:.2f}"
                             + (f" [{s['command']}]" if s["command"] else "")
                             for s in c["robots"][r]["segments"])
            lines.append(f"- {r}: {segs or 'no status'}")
        for f in c["faults"]:
            lines.append(f"- {f['kind']} at {f['t']:.2f} s from {f['source']}: {f['reason']}")
        lines.append("")
    if rep["decode_errors"]:
        lines += ["## Undecodable payloads", ""]
        lines += [f"- {e['t']:.2f} s {e['topic']}: {e['reason']}" for e in rep["decode_errors"]]
        lines.append("")
    if figs:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs] + [""]
    return "\n".join(lines)


def write(bag: Path | str, out: Path | str, labels: dict[str, str] | None = None,
          zones_dir: Path | str | None = None) -> dict[str, Any]:
    """Analyse a bag and write report.json, report.md and the figures into out; returns the data."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rep, cs, tl = analyse(bag, labels, zones_dir)
    figs: list[Path] = []
    for label in rep["summary"]:
        figs.append(figures.timeline_chart(cs, tl, label, out))
        figs.append(figures.interaction_curves(cs, tl, label, out, tl.tracks))
    rep["figures"] = [p.name for p in figs]
    (out / "report.json").write_text(json.dumps(rep, indent=1, allow_nan=False), "utf8")
    (out / "report.md").write_text(markdown(rep, figs), "utf8")
    return rep
