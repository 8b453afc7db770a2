"""`aliquot bag report BAG [--out DIR]`, `aliquot bag info BAG`, `aliquot bag recover BAG [--out DIR]`."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _report(args: argparse.Namespace) -> int:
    from aliquot_planner.analysis import report

    bag = Path(args.bag)
    if not bag.exists():
        print(f"aliquot bag report: {bag}: no such bag", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else bag.parent / f"{bag.name}_report"
    labels = None
    if args.labels:
        import yaml

        labels = yaml.safe_load(Path(args.labels).read_text("utf8"))
        if not isinstance(labels, dict):
            print(f"aliquot bag report: {args.labels}: expected a mapping tube_id: label", file=sys.stderr)
            return 2
        labels = {str(k): str(v) for k, v in labels.items()}
    zones = args.zones
    if zones is None:
        from aliquot_planner.config import repo_root

        zones = repo_root() / "build" / "zones"
    rep = report.write(bag, out, labels, zones if Path(zones).is_dir() else None, args.config)
    print(f"{len(rep['cycles'])} cycles, {rep['messages']} messages, "
          f"{'complete' if rep['complete'] else 'UNFINISHED'} bag")
    for label, s in rep["summary"].items():
        mean = "-" if s["mean_cycle_s"] is None else f"{s['mean_cycle_s']:.2f} s"
        tph = "-" if s["tubes_per_hour"] is None else f"{s['tubes_per_hour']:.1f}"
        print(f"  {label}: {s['cycles']} cycles, mean cycle (photo -> release) {mean}, {s['closed_cycles']} "
              f"closed periods, {tph} tubes/h, faults {s['faults']}")
    g = rep["least_gap"]
    least = "-" if g["min_gap_m"] is None else f"{g['min_gap_m'] * 1e3:.1f} mm"
    at = g["min_at"] or {}
    print(f"  least gap between the robots {least} ({at.get('delta_link', '-')}/{at.get('aubo_link', '-')}), "
          f"{g['contacts']} contact(s), {g['breaches']} breach(es) of {g['min_separation_m'] * 1e3:.1f} mm, "
          f"{g['uncovered_samples']} of {g['samples'] + g['uncovered_samples']} instants not covered")
    print(f"report: {out / 'report.md'}")
    return 0


def _info(args: argparse.Namespace) -> int:
    from aliquot_planner.analysis import bagio

    bag = Path(args.bag)
    if not bag.exists():
        print(f"aliquot bag info: {bag}: no such bag", file=sys.stderr)
        return 2
    data = bagio.load(bag)
    dur = (data.end_ns - data.start_ns) * 1e-9
    print(f"{bag}: {'complete' if data.complete else 'UNFINISHED (no MCAP footer; `aliquot bag recover`)'}, "
          f"{len(data.records)} messages, {dur:.2f} s")
    for topic, info in sorted(data.topics.items()):
        print(f"  {topic} [{info['type']}] {info['count']} msgs, durability {','.join(info['qos']) or '?'}")
    return 0


def _recover(args: argparse.Namespace) -> int:
    from aliquot_planner.recording import recover

    bag = Path(args.bag)
    if not bag.exists():
        print(f"aliquot bag recover: {bag}: no such bag", file=sys.stderr)
        return 2
    if recover.is_complete(bag):
        print(f"{bag} is complete; nothing to recover")
        return 0
    out = Path(args.out) if args.out else bag.parent / f"{bag.name}_recovered"
    counts = recover.recover(bag, out)
    print(f"recovered {sum(counts.values())} messages on {len(counts)} topics into {out}")
    return 0


def _gap(args: argparse.Namespace) -> int:
    from aliquot_planner.analysis import bagio, leastgap, regap
    from aliquot_planner.config import load_cell_config

    bag = Path(args.bag)
    if not bag.exists():
        print(f"aliquot bag gap: {bag}: no such bag", file=sys.stderr)
        return 2
    cell = load_cell_config(args.config)
    zones = Path(args.zones) if args.zones else None
    g, _ = leastgap.analyse(bagio.load(bag), cell, zones if zones is not None and zones.is_dir() else None)
    ind = regap.recheck(bag, cell, g["aubo_base_m"], g["min_separation_m"], g["max_pair_gap_limit_s"])
    out = {"least_gap_m": g["min_gap_m"], "min_at": g["min_at"], "independent_m": ind.min_gap_m,
           "independent_at": {"t_s": ind.t_s, "delta_link": ind.delta_link, "aubo_link": ind.aubo_link},
           "difference_m": (None if g["min_gap_m"] is None else abs(g["min_gap_m"] - ind.min_gap_m)),
           "min_separation_m": g["min_separation_m"], "aubo_base_m": g["aubo_base_m"],
           "aubo_base_from": g["aubo_base_from"], "instants": g["samples"], "uncovered": g["uncovered_samples"],
           "independent_instants": ind.evaluated, "independent_left_out": ind.left_out,
           "min_bore_clearance_m": g["min_bore_clearance_m"], "independent_bore_m": ind.min_bore_m}
    if args.json:
        import json

        print(json.dumps(out, indent=1))
    else:
        at = g["min_at"] or {}
        mm = lambda x: "-" if x is None else f"{x * 1e3:.2f} mm"  # noqa: E731
        print(f"least gap {mm(g['min_gap_m'])} ({at.get('delta_link')}/{at.get('aubo_link')}, scenario "
              f"{at.get('scenario')}, carrying {at.get('carrying')}); independent {mm(ind.min_gap_m)} "
              f"({ind.delta_link}/{ind.aubo_link}); difference {mm(out['difference_m'])}; separation limit "
              f"{mm(g['min_separation_m'])}; {g['samples']} instants ({g['uncovered_samples']} not covered), "
              f"base {g['aubo_base_from']}")
    return 0


def _guarded(func):
    """Run a subcommand; a missing or unreadable bag is a one-line error (exit 2), not a traceback."""
    def run(args: argparse.Namespace) -> int:
        from rosbags.rosbag2 import ReaderError

        try:
            return func(args)
        except (FileNotFoundError, ReaderError, ValueError) as exc:
            print(f"aliquot bag {args.bag_command}: {exc}", file=sys.stderr)
            return 2
    return run


def register(sub) -> None:
    """Add `bag` with its report, info and recover subcommands."""
    p = sub.add_parser("bag", help="read and report cell bags (rosbag2 MCAP)")
    bsub = p.add_subparsers(dest="bag_command", required=True)
    r = bsub.add_parser("report", help="per-cycle timelines, waits, modes, cycle times, margins, faults, figures")
    r.add_argument("bag", help="bag directory")
    r.add_argument("--out", help="output directory (default: <bag>_report beside the bag)")
    r.add_argument("--labels", help="YAML/JSON mapping tube_id: strategy label (default: the plan's "
                   "inputs['strategy'], else its mode)")
    r.add_argument("--zones", help="zones artifact, for the AUBO track from joint states (default build/zones if "
                   "present; else the status poses)")
    r.add_argument("--config", help="cell.yaml of the run (its geometry and payload; default config/cell.yaml)")
    r.set_defaults(func=_guarded(_report))
    g = bsub.add_parser("gap", help="least gap between the robots (the monitor's measure) beside an independent "
                        "re-analysis of the same bag")
    g.add_argument("bag", help="bag directory")
    g.add_argument("--zones", help="zones artifact for the AUBO base when the bag's monitor did not record it")
    g.add_argument("--config", help="cell.yaml of the run (default config/cell.yaml)")
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=_guarded(_gap))
    i = bsub.add_parser("info", help="topics, types, counts and QoS of a bag")
    i.add_argument("bag")
    i.set_defaults(func=_guarded(_info))
    v = bsub.add_parser("recover", help="rewrite a bag left unfinished by a killed recorder as a complete bag")
    v.add_argument("bag")
    v.add_argument("--out", help="output bag directory (default: <bag>_recovered)")
    v.set_defaults(func=_guarded(_recover))
