"""`aliquot cell status|enable|disable|start|pause|resume|stop|scenario|claim|release [--json]`: the running
cell from a script or an HMI, over DDS (rclpy), where the `ros2` CLI is not installed; on a full install it
works beside `ros2 topic/service` (the same topics and services). Exit code 0 = done, 1 = refused or no
answer (the message says which), 2 = bad arguments.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

from aliquot_msgs_py import names, payloads
from aliquot_planner.hmi.commands import ACTIONS, Outcome, check_robots
from aliquot_planner.hmi.topics import subscribe_state

ROBOT_HELP = f"robots: {' '.join(names.ROBOTS)} (default: both)"


def register(sub) -> None:
    """Add `aliquot cell ...`."""
    p = sub.add_parser("cell", help="status and commands of the running cell over DDS (no ros2 CLI needed)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cs = p.add_subparsers(dest="action", required=True)

    def common(sp):
        sp.add_argument("--json", action="store_true", help="print JSON (for scripts)")
        sp.add_argument("--timeout", type=float, default=5.0, help="service / discovery timeout [s] (5)")
        return sp

    st = common(cs.add_parser("status", help="both robots, scenario, control, plan, cycle, contacts"))
    st.add_argument("--wait", type=float, default=1.5,
                    help="listen this long for the periodic topics (the sequencer's 1 Hz diagnostics) [s]")
    for leaf, text in (("enable", "arm the drivers (the only way out of FAULT)"),
                       ("disable", "disarm the drivers (stop, servo off)"),
                       ("stop", "stop the sequencer's run and every robot (always allowed)"),
                       ("claim", "claim control of the drivers (kept renewed while --hold runs)"),
                       ("release", "release control of the drivers")):
        sp = common(cs.add_parser(leaf, help=text))
        sp.add_argument("robots", nargs="*", metavar="ROBOT", help=ROBOT_HELP)
        if leaf == "claim":
            sp.add_argument("--hold", type=float, default=-1.0,
                            help="keep control this long [s], renewing the lease, then release it (default: "
                                 "until Ctrl-C; 0 = claim and exit: the lease then lapses, which stops the robot)")
    for leaf, text in (("start", "start a run of the sequencer"), ("pause", "hold before the next motion"),
                       ("resume", "continue a paused run")):
        common(cs.add_parser(leaf, help=text))
    sc = common(cs.add_parser("scenario", help="show, or set, the active zone scenario"))
    sc.add_argument("scenario", nargs="?", choices=payloads.SCENARIOS, help="set this scenario (omit: show it)")
    sc.add_argument("--carrying", choices=("none", "tube", "rack"), default="none",
                    help="what the AUBO carries (orientation limit), with a scenario to set")
    p.set_defaults(func=run)


class _Client:
    """An rclpy node of its own context for one CLI run; spin() advances it."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        # one name for every run: a lease is held and released under it (the drivers know holders by name)
        self.node = rclpy.create_node("aliquot_cell", namespace=names.NAMESPACE, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def spin(self, timeout_s: float) -> None:
        self.ex.spin_once(timeout_sec=max(timeout_s, 0.0))

    def listen(self, seconds: float, done=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (done is not None and done()):
            self.spin(min(0.05, end - time.monotonic()))

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def _fmt(v, unit="", nd=3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}{unit}"
    return f"{v}{unit}"


def format_status(snap: dict) -> str:
    """The status snapshot as text for a person."""
    lines = []
    for r in names.ROBOTS:
        st = snap["robots"].get(r)
        if st is None:
            lines.append(f"{r:6s} no status (driver not running?)")
            continue
        pose = "[" + ", ".join(f"{x:.3f}" for x in st["pose_m"]) + "] m" if st["pose_m"] else "-"
        lines.append(f"{r:6s} {st['state']:12s} enabled={st['enabled']} connected={st['connected']} "
                     f"scenario={st['scenario']} pose={pose} control={st['holder'] or '-'}")
        if st["fault"]:
            lines.append(f"       FAULT: {st['fault']}")
        if st["last_command"]:
            lines.append(f"       last {st['last_command']}: {st['last_result']} {st['last_reason']}".rstrip())
    sc = snap["scenario"]
    lines.append(f"scenario: {sc['scenario']} (carrying {sc['aubo_carrying'] or 'none'}; {sc['reason']})"
                 if sc else "scenario: none published")
    pl = snap["plan"]
    if pl:
        pt = ", ".join(f"{x:.3f}" for x in pl["point_m"])
        lines.append(f"plan: tube {pl['tube_id']} mode {pl['mode']} at [{pt}] m, predicted delay "
                     f"{pl['predicted_delay_s']:.2f} s, saved {pl['saved_s']:.2f} s")
    else:
        lines.append("plan: none")
    seq = snap["sequencer"]
    if seq:
        cyc = ", ".join(f"#{c['tube']} {c['cycle_s']:.2f} s" for c in seq["cycles"][-5:]) or "none yet"
        lines.append(f"sequencer: {seq['state']} {seq['error']}".rstrip() + f" (strategy {seq['strategy']}); "
                     f"cycles: {cyc}")
        if snap["cycle"]:
            lines.append(f"  in progress: tube {snap['cycle']['tube']}, last mark {snap['cycle']['last_mark']}")
    else:
        lines.append("sequencer: not heard")
    c = snap["contacts"]
    if c:
        lines.append(f"contacts: {c['contacts']} (least gap {_fmt(c['min_gap_m'], ' m', 4)})")
    for rej in snap["rejections"][-3:]:
        lines.append(f"refused by {rej['node']} on {rej['topic']}: {rej['reason']}")
    return "\n".join(lines)


def _print(args, data: dict, text: str) -> None:
    print(json.dumps(data, allow_nan=False, indent=None if args.json else 2) if args.json else text)


def _status(args, cli: _Client) -> int:
    from aliquot_planner.hmi.state import CellState

    state = CellState()
    subscribe_state(cli.node, state)
    # latched topics arrive on discovery (up to --timeout); the sequencer's diagnostics come at 1 Hz (--wait)
    cli.listen(max(args.timeout, 0.0), done=lambda: all(state.robot(r) is not None for r in names.ROBOTS))
    cli.listen(max(args.wait, 0.0), done=lambda: state.sequencer is not None)
    snap = state.snapshot()
    _print(args, snap, format_status(snap))
    return 0 if all(snap["robots"][r] is not None for r in names.ROBOTS) else 1


def _outcome(args, out: Outcome, what: str) -> int:
    text = f"{what}: {'ok' if out.ok else 'FAILED'}\n" + "\n".join(
        f"  {k}: {'ok' if v[0] else 'refused'}: {v[1]}" for k, v in out.targets.items())
    _print(args, {"action": what, **out.to_dict()}, text if out.targets else f"{what}: {out.message}")
    return 0 if out.ok else 1


def run(args) -> int:
    """Run one `aliquot cell` action; the exit code says whether it was done."""
    if args.action not in ACTIONS + ("status",):
        print(f"unknown action {args.action}", file=sys.stderr)
        return 2
    try:
        robots = check_robots(getattr(args, "robots", None))
    except ValueError as exc:
        print(f"aliquot cell {args.action}: {exc}", file=sys.stderr)
        return 2
    from aliquot_planner.hmi.commands import CellCommands

    cli = _Client()
    try:
        if args.action == "status":
            return _status(args, cli)
        cmd = CellCommands(cli.node, spin=cli.spin, service_timeout_s=args.timeout)
        if args.action == "scenario" and args.scenario is None:
            from aliquot_planner.hmi.state import CellState

            state = CellState()
            subscribe_state(cli.node, state)
            cli.listen(args.timeout, done=lambda: all(state.robot(r) is not None for r in names.ROBOTS))
            cli.listen(0.5, done=lambda: state.scenario is not None)
            snap = state.snapshot()
            sc = snap["scenario"]
            drivers = {r: (snap["robots"][r] or {}).get("scenario") for r in names.ROBOTS}
            text = ("scenario: none published" if sc is None else
                    f"scenario: {sc['scenario']} (carrying {sc['aubo_carrying'] or 'nothing'}; {sc['reason']})")
            text += "\ndrivers: " + ", ".join(f"{r} {drivers[r] or 'none'}" for r in names.ROBOTS)
            _print(args, {"scenario": sc, "drivers": drivers}, text)
            return 0 if sc is not None or any(drivers.values()) else 1
        if args.action == "scenario":
            carrying = None if args.carrying == "none" else args.carrying
            out = cmd.scenario(args.scenario, carrying, reason=f"aliquot cell scenario (pid {os.getpid()})")
        else:
            out = cmd.run(args.action, robots)
        rc = _outcome(args, out, args.action)
        if args.action == "claim" and out.ok and args.hold != 0:
            stop = []
            signal.signal(signal.SIGINT, lambda *_: stop.append(1))
            signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
            cli.listen(args.hold if args.hold > 0 else float("inf"), done=lambda: bool(stop))
            rc = _outcome(args, cmd.release(robots), "release")
        return rc
    finally:
        cli.close()
