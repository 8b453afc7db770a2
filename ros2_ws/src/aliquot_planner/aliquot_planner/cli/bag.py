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
    rep = report.write(bag, out, labels, zones if Path(zones).is_dir() else None)
    print(f"{len(rep['cycles'])} cycles, {rep['messages']} messages, "
          f"{'complete' if rep['complete'] else 'UNFINISHED'} bag")
    for label, s in rep["summary"].items():
        mean = "-" if s["mean_cycle_s"] is None else f"{s['mean_cycle_s']:.2f} s"
        tph = "-" if s["tubes_per_hour"] is None else f"{s['tubes_per_hour']:.1f}"
        print(f"  {label}: {s['cycles']} cycles, mean cycle (photo -> release) {mean}, {s['closed_cycles']} "
              f"closed periods, {tph} tubes/h, faults {s['faults']}")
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
    r.set_defaults(func=_guarded(_report))
    i = bsub.add_parser("info", help="topics, types, counts and QoS of a bag")
    i.add_argument("bag")
    i.set_defaults(func=_guarded(_info))
    v = bsub.add_parser("recover", help="rewrite a bag left unfinished by a killed recorder as a complete bag")
    v.add_argument("bag")
    v.add_argument("--out", help="output bag directory (default: <bag>_recovered)")
    v.set_defaults(func=_guarded(_recover))
