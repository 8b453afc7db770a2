"""Soak (prints, asserts nothing): the emulated cell of `make demo` (every node a process on its real protocol)
runs cycle after cycle while faults are injected at random, and is brought back by an explicit enable only.

Faults, one at a random instant of a run (probability --fault-rate per run):
  delta_link_drop   the delta emulator drops its Modbus replies (more than the driver's tries)
  aubo_link_drop    the AUBO emulator drops the driver's TCP session
  protective_stop   the AUBO emulator enters a protective stop
  delta_alarm       the delta emulator raises a servo alarm
  emulator_restart  the delta emulator is killed and started again (at the pose it had)
  node_kill         a driver node (delta or AUBO) is killed (SIGKILL) and started again
After a faulted run: every robot not IDLE is enabled (as an operator would), then the next run starts.

Prints: runs, cycles completed, faults injected / recovered by enable, contacts and separation breaches
(the contact monitor: must be 0), commands lost (published trajectories absent from the bag: must be 0),
events lost (photographs and tip installations seen on the graph but not in the bag) and whether the bag is
complete (closed by the recorder, readable to its end).

Run: source scripts/env.sh && python bench/soak.py --cycles 20 --faults random   (at most --minutes 10)
     python bench/soak.py --cycles 0 --minutes 30 --faults random          (the 30-minute figure)
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import yaml

from aliquot_planner import demo
from aliquot_planner.config import load_cell_config, repo_root

ROOT = repo_root()
FAULTS = ("delta_link_drop", "aubo_link_drop", "protective_stop", "delta_alarm", "emulator_restart", "node_kill")


def emulator_control(logfile: Path, timeout: float = 30.0):
    """The delta emulator's control socket, from the ready line it logs."""
    from aliquot_delta_driver.emulator import ControlClient

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if logfile.exists():
            ready = [ln for ln in logfile.read_text().splitlines() if ln.startswith("{") and '"ready"' in ln]
            if ready:
                return ControlClient("127.0.0.1", json.loads(ready[-1])["control_port"])
        time.sleep(0.05)
    raise RuntimeError(f"delta_emulator logged no ready line in {logfile}")


class Soak:
    """The cell, a client that sees what the graph carries, and the fault injector."""

    def __init__(self, args):
        self.args = args
        self.rng = random.Random(args.seed)
        self.cfg = demo.load_demo_config(args.config)
        self.k = float(self.cfg.get("time_scale", 1.0))
        self.out = Path(args.out) if Path(args.out).is_absolute() else ROOT / args.out
        self.seen = {"commands": {"delta": set(), "aubo": set()}, "events": Counter()}
        self.injected: Counter = Counter()
        self.recovered: Counter = Counter()
        self.unrecovered: list[str] = []
        self.cycles = 0
        self.runs = 0
        self.run_errors: Counter = Counter()
        self.delta_ctl = None

    # ---------------------------------------------------------------------------------- set-up
    def setup(self) -> None:
        import shutil

        from aliquot_planner.cell import experiments as ex

        if self.out.exists():
            shutil.rmtree(self.out)
        self.out.mkdir(parents=True)
        cell_path = ROOT / "config" / "cell.yaml"
        self.zones = ROOT / "build" / "zones"
        subprocess.run(["aliquot", "zones", "build", "--config", str(cell_path), "--out", str(self.zones),
                        "--if-stale"], check=True, cwd=ROOT)
        cell = load_cell_config(cell_path)
        self.scaled = self.out / "cell_scaled.yaml"
        self.scaled.write_text(yaml.safe_dump(ex.scaled_cell_raw(cell.raw, self.k, None), sort_keys=False))
        demo.write_tubes(self.out / "tubes.yaml", self.args.cycles_per_run, int(self.cfg.get("seed", 0)),
                         self.cfg.get("max_aliquots"))
        self.seq_params = demo.write_sequencer_params(self.out / "sequencer.yaml", self.cfg.get("sequencer") or {})
        self.setup_ = ex.load_setup(cell_path, self.seq_params, self.zones, self.k, cell=cell)
        domain = str(random.SystemRandom().randint(150, 230))
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=domain, PYTHONUNBUFFERED="1")
        demo.log(f"soak: ROS_DOMAIN_ID={domain}; logs in {self.out / 'logs'}")
        self.c = demo.Cell(self.cfg, self.out, env, self.zones)
        self.c.start_devices(cell_path, ("--control", "127.0.0.1:0"))
        self.delta_ctl = emulator_control(self.c.logs / "delta_emulator.log")
        self.c.start_client()
        self._watch_graph()
        self.c.wait_ready(float(self.cfg.get("startup_timeout_s", 40.0)))
        a = self.cfg.get("aubo_driver", {})
        self.results = self.out / "results.json"
        self.c.ros("sequencer", str(self.seq_params), f"params_file:={self.seq_params}",
                   f"cycles:={self.args.cycles_per_run}", f"speed_profile:={self.setup_.profile}",
                   f"time_scale:={self.k}", f"results_file:={self.results}", f"cell_config:={cell_path}",
                   f"aubo_joint_speed_rad_s:={a.get('max_joint_speed_rad_s', 1.0)}",
                   f"aubo_joint_accel_rad_s2:={a.get('max_joint_accel_rad_s2', 3.0)}", name="sequencer")
        self.c.ros("coordinator", "coordinator.yaml",
                   *demo.coordinator_overrides(self.args.strategy, self.args.delay, self.k, self.scaled))
        clog = self.c.logs / "coordinator.log"
        deadline = time.monotonic() + 60.0
        while not (clog.exists() and "coordinator: mode" in clog.read_text()):
            if time.monotonic() > deadline:
                raise RuntimeError("the coordinator did not come up")
            time.sleep(0.1)
        self.c.set_params("/aliquot/sequencer", {"strategy": self.args.strategy, "delay_s": float(self.args.delay)})

    def _watch_graph(self) -> None:
        """Subscribe to what must reach the bag: both trajectory topics and the cycle's events."""
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        from aliquot_msgs_py import names, payloads, qos

        n = self.c.node
        for robot, topic in (("delta", names.DELTA_TRAJECTORY), ("aubo", names.AUBO_TRAJECTORY)):
            n.create_subscription(JointTrajectory, topic,
                                  lambda m, r=robot: self.seen["commands"][r].add(payloads.command_id(m.header.stamp)),
                                  qos.qos_for(topic))
        for topic in (names.TUBE_PHOTOGRAPHED, names.TIP_INSTALLED):
            n.create_subscription(String, topic, lambda m, t=topic: self.seen["events"].update([(t, m.data)]),
                                  qos.qos_for(topic))

    # ---------------------------------------------------------------------------------- faults
    def state(self, robot: str) -> str | None:
        with self.c.lock:
            return (self.c.status.get(robot) or {}).get("state")

    def inject(self, kind: str) -> None:
        """Inject one fault now (restarts included: a killed process is started again at once)."""
        from aliquot_aubo_driver.arcs_client import ArcsClient

        demo.log(f"soak: inject {kind}")
        self.injected[kind] += 1
        if kind == "delta_link_drop":
            self.delta_ctl.call(cmd="inject", fault="drop", count=12)
        elif kind == "delta_alarm":
            self.delta_ctl.call(cmd="inject", fault="alarm", code=3)
        elif kind in ("aubo_link_drop", "protective_stop"):
            cli = ArcsClient("127.0.0.1", self.c.aubo_port, framing="json", timeout_s=2.0)
            cli.connect()
            try:
                cli.call("Emulator.injectFault", ["drop_connection" if kind == "aubo_link_drop" else kind, 0.0])
            finally:
                cli.close()
        elif kind == "emulator_restart":
            with self.c.lock:
                q = (self.c.status.get("delta") or {}).get("joint_positions_rad")
            extra = ("--initial-theta=" + ",".join(f"{float(v):.9f}" for v in q),) if q else ()
            (self.c.logs / "delta_emulator.log").unlink(missing_ok=True)
            self.c.restart("delta_emulator", extra, kill=True)
            self.delta_ctl.close()
            self.delta_ctl = emulator_control(self.c.logs / "delta_emulator.log")
        elif kind == "node_kill":
            robot = self.rng.choice(("delta", "aubo"))
            demo.log(f"soak: killing {robot}_driver")
            self.c.restart(f"{robot}_driver", kill=True)
        else:
            raise ValueError(kind)

    def recover(self, timeout: float = 90.0) -> bool:
        """Enable every robot that is not IDLE until both are (an operator's explicit re-enable)."""
        deadline = time.monotonic() + timeout
        tried = 0.0
        while time.monotonic() < deadline:
            states = {r: self.state(r) for r in ("delta", "aubo")}
            if all(s == "IDLE" for s in states.values()):
                return True
            if time.monotonic() - tried > 3.0:
                tried = time.monotonic()
                for r, s in states.items():
                    if s in ("DISABLED", "FAULT"):
                        ok, msg = self.c.enable(r)
                        demo.log(f"soak: {r} {s} -> enable: {ok} ({msg})")
            time.sleep(0.2)
        demo.log(f"soak: not recovered: {states}")
        return False

    # ---------------------------------------------------------------------------------- loop
    def one_run(self) -> None:
        """A run of cycles_per_run tubes, with at most one fault injected at a random instant."""
        before = len(demo.read_runs(self.results))
        ok, msg = self.c.trigger("/aliquot/sequencer/start", timeout=30.0)
        if not ok:
            demo.log(f"soak: start refused: {msg}")
            self.run_errors[f"start refused: {msg[:80]}"] += 1
            self.recover()
            time.sleep(1.0)
            return
        self.runs += 1
        fault = None
        if self.args.faults == "random" and self.rng.random() < self.args.fault_rate:
            fault = self.rng.choice(FAULTS)
        t_fault = time.monotonic() + self.rng.uniform(0.5, self.args.fault_window_s)
        deadline = time.monotonic() + float(self.cfg.get("run_timeout_s", 90.0)) * self.args.cycles_per_run
        runs, fault_done = [], None
        while time.monotonic() < deadline:
            if fault is not None and time.monotonic() >= t_fault:
                self.inject(fault)
                fault_done, fault = fault, None
            runs = demo.read_runs(self.results)
            if len(runs) > before:
                break
            time.sleep(0.1)
        else:
            self.c.trigger("/aliquot/sequencer/stop")
            self.run_errors["run timed out"] += 1
        if runs and len(runs) > before:
            r = runs[-1]
            self.cycles += sum(1 for t in r["tubes"].values() if "cycle_s" in t)
            if r.get("error"):
                self.run_errors[r["error"].split(":")[0][:60]] += 1
        kind = fault_done
        if kind is not None or any(self.state(r) != "IDLE" for r in ("delta", "aubo")):
            ok = self.recover()
            if kind is not None:
                if ok:
                    self.recovered[kind] += 1
                else:
                    self.unrecovered.append(kind)

    def loop(self) -> None:
        t_end = time.monotonic() + 60.0 * self.args.minutes if self.args.minutes else None
        while True:
            if self.args.cycles and self.cycles >= self.args.cycles:
                break
            if t_end is not None and time.monotonic() >= t_end:
                break
            self.one_run()
            demo.log(f"soak: {self.runs} runs, {self.cycles} cycles, faults {dict(self.injected)}, "
                     f"recovered {dict(self.recovered)}, contacts {(self.c.contacts or {}).get('contacts')}")

    # ---------------------------------------------------------------------------------- the bag
    def bag_check(self) -> dict:
        """Commands and events of the graph against the bag's (read by rosbags, the topics asked only)."""
        from rosbags.rosbag2 import Reader

        from aliquot_msgs_py import names, payloads
        from aliquot_planner.recording import recover
        from aliquot_planner.recording.topics import typestore

        bag = self.out / "bag"
        ts = typestore()
        complete = (bag / "metadata.yaml").is_file() and recover.is_complete(bag)
        in_bag = {"delta": set(), "aubo": set()}
        events: Counter = Counter()
        n = 0
        topic_robot = {names.absolute(names.DELTA_TRAJECTORY): "delta", names.absolute(names.AUBO_TRAJECTORY): "aubo"}
        ev_topics = {names.absolute(t): t for t in (names.TUBE_PHOTOGRAPHED, names.TIP_INSTALLED)}
        readable = True
        try:
            with Reader(bag) as reader:
                conns = [c for c in reader.connections if c.topic in topic_robot or c.topic in ev_topics]
                n = sum(c.msgcount for c in reader.connections)
                for conn, _t, raw in reader.messages(connections=conns):
                    m = ts.deserialize_cdr(raw, conn.msgtype)
                    if conn.topic in topic_robot:
                        in_bag[topic_robot[conn.topic]].add(payloads.command_id(m.header.stamp))
                    else:
                        events[(ev_topics[conn.topic], m.data)] += 1
        except Exception as exc:   # a bag that does not read to its end is the finding
            readable = False
            demo.log(f"soak: the bag does not read: {exc}")
        lost_cmd = {r: sorted(self.seen["commands"][r] - in_bag[r]) for r in in_bag}
        lost_ev = sum((self.seen["events"] - events).values())
        return {"complete": bool(complete and readable), "messages": n,
                "commands_seen": {r: len(v) for r, v in self.seen["commands"].items()},
                "commands_lost": {r: len(v) for r, v in lost_cmd.items()}, "lost_ids": lost_cmd,
                "events_seen": sum(self.seen["events"].values()), "events_lost": lost_ev}


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=20, help="stop after this many completed cycles (0: no limit)")
    ap.add_argument("--minutes", type=float, default=10.0,
                    help="stop after this long [min] even if --cycles are not done (0: no limit)")
    ap.add_argument("--faults", choices=("random", "none"), default="random")
    ap.add_argument("--fault-rate", type=float, default=0.6, help="probability of a fault in a run")
    ap.add_argument("--fault-window-s", type=float, default=12.0, help="a fault comes this soon in a run [s]")
    ap.add_argument("--cycles-per-run", type=int, default=2)
    # photo: the meetings in motion do not run reliably in the emulated cell yet (README, known gaps)
    ap.add_argument("--strategy", default="photo")
    ap.add_argument("--delay", type=float, default=2.0, help="the delta's delay t0 [s, cell time]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--config", default=None, help="demo settings (default config/demo.yaml)")
    ap.add_argument("--out", default="build/soak")
    args = ap.parse_args(argv)
    if not args.cycles and not args.minutes:
        ap.error("give --cycles or --minutes")
    s = Soak(args)
    # SIGTERM (a `timeout`, a CI runner) ends the soak like Ctrl-C: the finally below stops every process
    signal.signal(signal.SIGTERM, _interrupt)
    t0 = time.monotonic()
    contacts: dict = {}
    try:
        s.setup()
        s.loop()
        time.sleep(1.5)     # the last statuses and the monitor's count reach the bag
    except KeyboardInterrupt:
        demo.log("soak: interrupted; the figures below are those of the runs so far")
    try:
        contacts = dict(s.c.contacts or {})
    finally:
        demo.log("soak: shutting down every process ...")
        s.c.close()
    bag = s.bag_check()
    wall = time.monotonic() - t0
    faults = sum(s.injected.values())
    print(f"soak: {wall / 60:.1f} min wall, {s.runs} runs, {s.cycles} cycles completed "
          f"(strategy {args.strategy}, delay {args.delay:g} s, time scale x{s.k:g})")
    print(f"faults injected {faults}: {dict(s.injected)}")
    print(f"recovered by enable {sum(s.recovered.values())}: {dict(s.recovered)}; not recovered: {s.unrecovered}")
    print(f"runs ended early: {dict(s.run_errors)}")
    print(f"contacts {contacts.get('contacts')}, separation breaches {contacts.get('breaches')}, "
          f"protective stops by the monitor {contacts.get('protective_stops')}")
    print(f"commands seen {bag['commands_seen']}, lost {bag['commands_lost']}; events seen {bag['events_seen']}, "
          f"lost {bag['events_lost']}; bag complete {bag['complete']} ({bag['messages']} messages)")
    (s.out / "soak.json").write_text(json.dumps({
        "wall_s": wall, "runs": s.runs, "cycles": s.cycles, "injected": dict(s.injected),
        "recovered": dict(s.recovered), "unrecovered": s.unrecovered, "run_errors": dict(s.run_errors),
        "contacts": contacts, "bag": {k: v for k, v in bag.items() if k != "lost_ids"}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
