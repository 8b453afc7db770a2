"""`aliquot bag report`: the numbers of a run (report.json), a readable summary (report.md) and figures."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from aliquot_planner.analysis import bagio, figures, leastgap, tracks
from aliquot_planner.analysis.cycles import ROBOTS, as_dict, cycles, summary
from aliquot_planner.analysis.events import margins, timeline


def analyse(bag: Path | str, labels: dict[str, str] | None = None,
            zones_dir: Path | str | None = None, cell_config: Path | str | None = None) -> tuple[dict[str, Any], list, Any]:
    """Read a bag and compute the report data; returns (data, cycles, timeline).

    labels: optional tube_id → strategy label (else the plan's inputs['strategy'], else its mode).
    zones_dir: a zones artifact, for the AUBO's joint-state track (analysis.tracks) and its base O when the
    bag does not say it; None = status poses. cell_config: the geometry of the run (default config/cell.yaml).
    """
    from aliquot_planner.config import load_cell_config

    data = bagio.load(bag)
    tl = timeline(data)
    cs = cycles(tl, labels)
    gap, tally = leastgap.analyse(data, load_cell_config(cell_config), zones_dir)
    for c, m in zip(cs, leastgap.per_window(tally, data.start_ns * 1e-9,
                                            [(c.t_start, c.t_end, c.closed) for c in cs]), strict=True):
        c.min_margin_m = m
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
        "min_zone_margin_m": {src: min(m for _t, s, m in marg if s == src)
                              for src in sorted({s for _t, s, _m in marg})},
        "least_gap_m": gap["min_gap_m"],
        "least_gap": gap,
        "faults": faults,
        "rejections": [{"t": t, "node": r.node, "topic": r.topic, "reason": r.reason} for t, r in tl.rejections],
        "decode_errors": [{"t": t, "topic": topic, "reason": why} for t, topic, why in tl.errors],
        "tracks": trk_source,
    }
    tl.tracks = trk
    return report, cs, tl


def _f(x, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def _mm(x) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def _least_gap_lines(g: dict[str, Any]) -> list[str]:
    """The least-gap section: overall, per scenario, the closest link pairs, the bore, what was not covered."""
    if not g:
        return []
    at = g.get("min_at") or {}
    lines = ["", "## Least gap between the robots", "",
             f"Least gap **{_mm(g.get('min_gap_m'))} mm** ({at.get('delta_link', '-')} / {at.get('aubo_link', '-')}, "
             f"scenario {at.get('scenario', '-')}, carrying {at.get('carrying', '-')}); separation limit "
             f"{_mm(g.get('min_separation_m'))} mm; {g.get('contacts')} contact(s), {g.get('breaches')} breach(es); "
             f"tip to the held tube's bore at least {_mm(g.get('min_bore_clearance_m'))} mm over "
             f"{g.get('meeting_samples')} meeting instants. {g.get('samples')} instants paired by stamp, "
             f"{g.get('uncovered_samples')} not covered (a robot's samples more than "
             f"{_f(g.get('max_pair_gap_limit_s'), 3)} s apart: "
             + ", ".join(f"{r} {len(v)} gap(s), {g.get('uncovered_s', {}).get(r, 0.0):.2f} s"
                         for r, v in (g.get("sample_gaps") or {}).items()) + ").", "",
             "| scenario | least gap [mm] | links | carrying |", "|---|---|---|---|"]
    for sc, v in (g.get("by_scenario") or {}).items():
        lines.append(f"| {sc} | {_mm(v['gap_m'])} | {v['delta_link']} / {v['aubo_link']} | {v['carrying']} |")
    lines += ["", "| link pair | least gap [mm] |", "|---|---|"]
    lines += [f"| {k} | {_mm(v)} |" for k, v in list((g.get("by_pair") or {}).items())[:10]]
    return lines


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
             "Min margin = the least gap between the robots' links in the cycle, payload included, outside the "
             "meeting (both robots' joint states paired by stamp: the contact monitor's measure, recomputed from "
             "the bag); zone margin = the least zone margin the drivers reported.", "",
             "| strategy | cycles | closed | mean cycle [s] | stdev [s] | mean period [s] | tubes/h | delta wait [s] | "
             "AUBO wait [s] | faults | min margin [mm] | zone margin [m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, s in rep["summary"].items():
        lines.append(f"| {label} | {s['cycles']} | {s['closed_cycles']} | {_f(s['mean_cycle_s'])} | "
                     f"{_f(s['stdev_cycle_s'])} | {_f(s['mean_period_s'])} | {_f(s['tubes_per_hour'], 1)} | "
                     f"{_f(s['mean_wait_s']['delta'])} | {_f(s['mean_wait_s']['aubo'])} | "
                     f"{s['faults']} | {_mm(s['min_margin_m'])} | {_f(s['min_zone_margin_m'], 3)} |")
    lines += ["", "## Cycles", "",
              "| # | tube | strategy | mode | point [m] | delay [s] | cycle [s] | period [s] | delta move/wait [s] | "
              "AUBO move/wait [s] | min margin [mm] | faults |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in rep["cycles"]:
        pt = "-" if c["point_m"] is None else "(" + ", ".join(f"{x:.3f}" for x in c["point_m"]) + ")"
        d, a = c["robots"]["delta"], c["robots"]["aubo"]
        lines.append(f"| {c['index']} | {c['tube_id']} | {c['strategy']} | {c['mode'] or '-'} | {pt} | "
                     f"{_f(c['predicted_delay_s'])} | {_f(c['cycle_time_s'])} | "
                     f"{_f(c['period_s'])}{'' if c['closed'] else ' (open)'} | "
                     f"{_f(d['moving_s'])}/{_f(d['wait_s'])} | {_f(a['moving_s'])}/{_f(a['wait_s'])} | "
                     f"{_mm(c['min_margin_m'])} | {len(c['faults'])} |")
    lines += _least_gap_lines(rep.get("least_gap") or {})
    lines += ["", "## Timelines", ""]
    for c in rep["cycles"]:
        lines.append(f"### Cycle {c['index']} ({c['tube_id']}), t = {c['t_start']:.2f} .. {c['t_end']:.2f} s")
        for r in ROBOTS:
            segs = ", ".join(f"{s['state']} {s['t0'] - c['t_start']:.2f}-{s['t1'] - c['t_start']:.2f}"
                             + (f" [{s['motion'] or s['command']}]" if s["command"] else "")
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
          zones_dir: Path | str | None = None, cell_config: Path | str | None = None) -> dict[str, Any]:
    """Analyse a bag and write report.json, report.md and the figures into out; returns the data."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rep, cs, tl = analyse(bag, labels, zones_dir, cell_config)
    figs: list[Path] = []
    for label in rep["summary"]:
        figs.append(figures.timeline_chart(cs, tl, label, out))
        figs.append(figures.interaction_curves(cs, tl, label, out, tl.tracks))
    rep["figures"] = [p.name for p in figs]
    (out / "report.json").write_text(json.dumps(rep, indent=1, allow_nan=False), "utf8")
    (out / "report.md").write_text(markdown(rep, figs), "utf8")
    return rep
