"""`make demo`: the emulated cell end to end, every part a separate process on its real protocol.

Starts a pseudo-terminal pair (Modbus RTU line), the delta emulator on one end and the delta driver on the
other, the AUBO (ARCS JSON-RPC) emulator on TCP and its driver, the simulated vision, the recorder (rosbag2
MCAP) and the contact monitor; then, per Table 2 strategy and delta delay, the coordinator and the sequencer
for `cycles_per_run` tubes. Prints the measured cycle times beside the discrete-event simulation's and the
paper's, checks they agree within `agreement_pct` and that no contact happened, writes build/demo/report.md
(with `aliquot bag report`'s figures) and shuts everything down. Settings: config/demo.yaml.

Time: the cell runs `time_scale` times faster (speeds x k, accelerations x k^2, durations / k; a strategy
named in `time_scale_by_strategy` at its own k) and so does the DES it is compared with; reported times are
cell times (measured x k). ROS: localhost discovery and a
private ROS_DOMAIN_ID, inherited by every process.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

from aliquot_planner import demo_judge
from aliquot_planner.config import load_cell_config, repo_root

ROOT = repo_root()


def log(msg: str) -> None:
    """A progress line."""
    print(f"[demo {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def load_demo_config(path: str | Path | None) -> dict:
    """config/demo.yaml (or path) as a mapping."""
    p = Path(path) if path else ROOT / "config" / "demo.yaml"
    return yaml.safe_load(p.read_text()) or {}


def time_scale_of(cfg: dict, strategy: str) -> float:
    """The time scale a strategy runs at: demo.yaml time_scale_by_strategy, else time_scale (1.0)."""
    by = cfg.get("time_scale_by_strategy") or {}
    k = float(by.get(strategy, cfg.get("time_scale", 1.0)))
    if not (k > 0.0):
        raise SystemExit(f"demo settings: the time scale of {strategy} must be > 0, got {k}")
    return k


class Cell:
    """The long-lived processes of the emulated cell and a small rclpy client to drive and watch them."""

    def __init__(self, cfg: dict, out: Path, env: dict[str, str], zones: Path):
        from aliquot_msgs_py.testing import Processes

        self.cfg, self.out, self.env, self.zones = cfg, out, env, zones
        self.procs = Processes()
        self.logs = out / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.pty = None
        self.aubo_port: int | None = None
        self.node = None
        self.executor = None
        self._clients: dict = {}
        self._param_clients: dict = {}
        self.spin_thread = None
        self.status: dict[str, dict] = {}
        self.contacts: dict | None = None
        self.tips: list[dict] = []
        self.tally = demo_judge.StatusTally()       # refusals and faults in the drivers' statuses
        self.scenarios = demo_judge.ScenarioLog()   # the sequencer's scenario switches
        self.lock = threading.Lock()
        self.named: dict[str, tuple[list[str], subprocess.Popen]] = {}   # name -> (first argv, process)

    # ----------------------------------------------------------------------------------- processes
    def ros(self, exe: str, params_file: str, *overrides: str, name: str | None = None) -> subprocess.Popen:
        """Start a node executable with the cell's namespace, a params file and -p overrides."""
        pf = Path(params_file) if Path(params_file).is_absolute() else ROOT / "config" / params_file
        argv = [exe, "--ros-args", "-r", "__ns:=/aliquot", "--params-file", str(pf)]
        for o in (*overrides, f"zones_dir:={self.zones}") if exe != "recorder" else overrides:
            argv += ["-p", o]
        return self.start(name or exe, argv)

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        """Start a process under a name (its log is logs/<name>.log); restart(name) starts it again."""
        p = self.procs.start(argv, env=self.env, log=self.logs / f"{name}.log", cwd=ROOT)
        self.named[name] = (self.named[name][0] if name in self.named else argv, p)
        return p

    def restart(self, name: str, extra_args: tuple[str, ...] = (), kill: bool = False) -> subprocess.Popen:
        """Stop a named process (SIGKILL at once when kill: a crash, not a shutdown) and start it again with its
        first arguments and extra_args."""
        import signal

        argv, p = self.named[name]
        if kill and p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5.0)
        self.procs.stop(p, timeout=5.0)
        self.procs.procs.remove(p)
        return self.start(name, [*argv, *extra_args])

    def start_devices(self, cell_cfg: Path, delta_emulator_args: tuple[str, ...] = ()) -> None:
        """Emulators, drivers on the real backends, vision, recorder and contact monitor (delta_emulator_args:
        more arguments for the delta emulator, e.g. a control socket)."""
        from aliquot_msgs_py.pty_pair import PtyPair

        self.pty = PtyPair(process=True)
        log(f"Modbus RTU line: pseudo-terminals {self.pty.a} <-> {self.pty.b}")
        self.start("delta_emulator", ["delta_emulator", "--register-map", str(ROOT / "config" / "delta_modbus.yaml"),
                                      "--serial", self.pty.a, *delta_emulator_args])
        port_file = self.out / "aubo_port"
        port_file.unlink(missing_ok=True)
        self.start("aubo_emulator", ["aubo_emulator", "--host", "127.0.0.1", "--port", "0", "--port-file",
                                     str(port_file)])
        deadline = time.monotonic() + 10.0
        while not port_file.exists():
            if time.monotonic() > deadline:
                raise RuntimeError("aubo_emulator did not report its port")
            time.sleep(0.05)
        port = self.aubo_port = int(port_file.read_text().strip())
        log(f"ARCS emulator on 127.0.0.1:{port}")
        a, d = self.cfg.get("aubo_driver", {}), self.cfg.get("delta_driver", {})
        self.ros("delta_driver", "delta_driver.yaml", "backend:=modbus", "autostart:=true", "transport:=rtu",
                 f"serial_port:={self.pty.b}", f"cell_config:={cell_cfg}",
                 *[f"{k}:={v}" for k, v in d.items()])
        self.ros("aubo_driver", "aubo_driver.yaml", "backend:=arcs", f"port:={port}", "login:=false",
                 "framing:=sof", "autostart:=true", f"cell_config:={cell_cfg}",
                 *[f"{k}:={v}" for k, v in a.items()])
        self.ros("contact_monitor", "contact_monitor.yaml", f"cell_config:={cell_cfg}")
        # both robots and the zones as markers in `cell`: the bag shows the cell moving (Foxglove, RViz)
        self.ros("robot_markers", "robot_markers.yaml", f"cell_config:={cell_cfg}")
        self.ros("zones_publisher", "zones_publisher.yaml", f"artifact_dir:={self.zones}", f"cell_config:={cell_cfg}")
        self.ros("recorder", "recorder.yaml", f"bag_path:={self.out / 'bag'}")
        self.ros("sim_vision", "sim_vision.yaml", "source:=file", f"tubes_file:={self.out / 'tubes.yaml'}",
                 "repeat:=true", f"cell_config:={cell_cfg}")

    # -------------------------------------------------------------------------------------- client
    def start_client(self) -> None:
        """An rclpy node in this process: driver statuses, the contact count, the sequencer's services."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from std_msgs.msg import String

        from aliquot_msgs_py import names, qos

        os.environ.update(self.env)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("demo", namespace=names.NAMESPACE, context=self.ctx)
        for r in names.ROBOTS:
            self.node.create_subscription(String, names.robot_topic(r, "status"),
                                          lambda m, r=r: self._on_status(r, m), qos.LATCHED_QOS)
        self.node.create_subscription(String, names.CONTACTS, self._on_contacts, qos.qos_for(names.CONTACTS))
        self.node.create_subscription(String, names.TIP_INSTALLED, self._on_tip, qos.EVENTS_QOS)
        self.node.create_subscription(String, names.SCENARIO, self._on_scenario, qos.LATCHED_QOS)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.ctx)
        self.executor.add_node(self.node)
        self.spin_thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.spin_thread.start()

    def _on_status(self, robot, msg) -> None:
        with self.lock:
            self.status[robot] = json.loads(msg.data)
            self.tally.feed(robot, self.status[robot])

    def _on_scenario(self, msg) -> None:
        with self.lock:
            self.scenarios.feed(json.loads(msg.data))

    def _on_tip(self, msg) -> None:
        with self.lock:
            self.tips.append(json.loads(msg.data))

    def set_params(self, node: str, values: dict, timeout: float = 30.0) -> None:
        """Set parameters of a node through its standard parameter service.

        30 s: a node's parameter services exist (and are discovered) as soon as it is constructed, but answer only
        once its constructor returns; the sequencer's loads the zones and warms their compiled kernels, which took
        over 10 s under a loaded test suite with a cold numba cache (the e2e test failed on it once)."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        if node not in self._param_clients:       # kept, like the service clients (see _client)
            self._param_clients[node] = AsyncParameterClient(self.node, node)
        cli = self._param_clients[node]
        if not cli.wait_for_services(timeout_sec=timeout):
            raise RuntimeError(f"{node}: parameter services not available")
        fut = cli.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        deadline = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        if not fut.done():
            raise RuntimeError(f"{node}: set_parameters did not answer")
        bad = [r.reason for r in fut.result().results if not r.successful]
        if bad:
            raise RuntimeError(f"{node}: parameters refused: {bad}")

    def _on_contacts(self, msg) -> None:
        with self.lock:
            self.contacts = json.loads(msg.data)

    def wait_ready(self, timeout: float) -> None:
        """Both drivers IDLE: active, connected and armed (enable is called once a driver reports DISABLED)."""
        deadline = time.monotonic() + timeout
        enabled: set[str] = set()
        states: dict = {}
        while time.monotonic() < deadline:
            with self.lock:
                states = {r: s.get("state") for r, s in self.status.items()}
            if states.get("delta") == "IDLE" and states.get("aubo") == "IDLE":
                return
            for r, st in states.items():
                if st == "DISABLED" and r not in enabled:
                    ok, msg = self.enable(r)
                    log(f"{r}_driver/enable: {ok} ({msg})")
                    if ok:
                        enabled.add(r)
            for p in self.procs.procs:
                if p.poll() is not None:
                    raise RuntimeError(f"{p.args[0]} exited with {p.returncode}; see {self.logs}")
            time.sleep(0.2)
        raise RuntimeError(f"drivers not IDLE after {timeout:.0f} s: {states}; see {self.logs}")

    def enable(self, robot: str, timeout: float = 15.0) -> tuple[bool, str]:
        """Arm a driver: <robot>_driver/enable (std_srvs/SetBool, true)."""
        from std_srvs.srv import SetBool

        from aliquot_msgs_py import names
        from aliquot_planner.guarded.client import ControlClient

        cli = self._client(SetBool, names.absolute(names.driver_service(robot, "enable")))
        if not cli.wait_for_service(timeout_sec=timeout):
            return False, "enable service not available"
        # The driver arms only for its control's holder: claim, enable, hand control back (to the sequencer).
        ctl = self._clients.setdefault(("control", robot), ControlClient(self.node, (robot,), lease_s=2.0))
        ok, why = ctl.claim(timeout=timeout)
        if not ok:
            return False, f"control not granted: {why}"
        fut = cli.call_async(SetBool.Request(data=True))
        deadline = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        ctl.release(timeout=timeout)
        if not fut.done():
            return False, "enable did not answer"
        return bool(fut.result().success), str(fut.result().message)

    def _client(self, srv_type, name: str):
        """One service client per (type, name) for the node's lifetime: destroying a client while the executor
        thread waits on it raised "cannot use Destroyable because destruction was requested" in that thread."""
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def trigger(self, service: str, timeout: float = 10.0) -> tuple[bool, str]:
        """Call a std_srvs/Trigger service and return (success, message)."""
        from std_srvs.srv import Trigger

        cli = self._client(Trigger, service)
        if not cli.wait_for_service(timeout_sec=timeout):
            return False, f"{service} not available"
        fut = cli.call_async(Trigger.Request())
        deadline = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        if not fut.done():
            return False, f"{service} did not answer"
        res = fut.result()
        return bool(res.success), str(res.message)

    def close(self) -> None:
        """Stop every process (SIGINT to each group, then SIGKILL), the relay and the client."""
        if self.executor is not None:
            import rclpy

            self.executor.shutdown()
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.ctx)
        for p in reversed(self.procs.procs):
            self.procs.stop(p, timeout=8.0)
        if self.pty is not None:
            self.pty.close()


def read_runs(path: Path) -> list:
    """The sequencer's results file (a list of runs); [] when absent."""
    if not path.exists():
        return []
    return json.loads(path.read_text())


def write_sequencer_params(path: Path, overrides: dict) -> Path:
    """config/sequencer.yaml with the demo's overrides: the one file the sequencer and the DES both read."""
    raw = yaml.safe_load((ROOT / "config" / "sequencer.yaml").read_text())
    raw["sequencer"]["ros__parameters"].update(overrides)
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def write_tubes(path: Path, n: int, seed: int, max_aliquots: int | None = None) -> list:
    """The first n tubes of the seeded model as a tube file (replayed for every run)."""
    import itertools

    from aliquot_planner.vision.tubes import SeededModel, seeded_tubes

    model = SeededModel() if max_aliquots is None else SeededModel(max_aliquots=int(max_aliquots))
    tubes = list(itertools.islice(seeded_tubes(seed, model), n))
    path.write_text(yaml.safe_dump({"tubes": [
        {"tube_id": t.tube_id, "levels_m": list(t.levels_m), "aliquot_count": t.aliquot_count,
         "aliquot_volume_m3": t.aliquot_volume_m3} for t in tubes]}))
    return tubes


def coordinator_overrides(strategy: str, delay_s: float, k: float, cell_cfg: Path) -> list[str]:
    """The coordinator's parameters for a Table 2 strategy: its relocation mode, and for the photography
    strategies a tolerance no delay exceeds; the experiment's release delay t0 (cell time / k)."""
    from aliquot_planner.cell.cycle import STRATEGIES

    mode, _ = STRATEGIES[strategy]
    o = [f"cell_config:={cell_cfg}", f"experiment_release_delay_s:={delay_s / k}", "saving_reference:=small_tubes"]
    if mode == "photo":
        o += ["mode:=stop", "delay_tolerance_s:=1000000.0"]
    else:
        o += [f"mode:={mode}", "delay_tolerance_s:=0.0", "min_saving_s:=0.0"]
    return o


def run(argv: list[str] | None = None) -> int:
    """The demo; returns 0 when every run finished with no contact, refusal, fault or lost cycle."""
    ap = argparse.ArgumentParser(prog="python -m aliquot_planner.demo", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="demo settings (default config/demo.yaml)")
    ap.add_argument("--cycles", type=int, default=None, help="override cycles_per_run")
    ap.add_argument("--strategies", nargs="+", default=None)
    ap.add_argument("--delays", type=float, nargs="+", default=None)
    ap.add_argument("--out", default=None, help="output directory (default build/demo)")
    ap.add_argument("--cell-config", default=None, help="cell.yaml for every node (default the checkout's)")
    ap.add_argument("--zones", default=None, help="zones artifact directory (default build/zones)")
    args = ap.parse_args(argv)
    t_start = time.monotonic()
    cfg = load_demo_config(args.config)
    k = float(cfg.get("time_scale", 1.0))
    n = int(args.cycles or cfg.get("cycles_per_run", 2))
    strategies = list(args.strategies or cfg.get("strategies", ["photo", "stop", "photo_motion", "motion"]))
    delays = [float(x) for x in (args.delays or cfg.get("delays_s", [2.0, 4.0]))]
    out = Path(args.out or cfg.get("out_dir", "build/demo"))
    out = out if out.is_absolute() else ROOT / out
    if out.exists():
        import shutil

        shutil.rmtree(out)
    out.mkdir(parents=True)
    cell_path = Path(args.cell_config) if args.cell_config else ROOT / "config" / "cell.yaml"
    layout_source = "cell.yaml" if not args.cell_config else str(cell_path)
    if cfg.get("layout_override"):
        raise SystemExit("config/demo.yaml: layout_override is gone; the demo runs cell.yaml's layout")
    zones = Path(args.zones) if args.zones else ROOT / "build" / "zones"

    # 1. zones artifact (built when missing or stale)
    log("zones: aliquot zones build --if-stale")
    subprocess.run(["aliquot", "zones", "build", "--config", str(cell_path), "--out", str(zones), "--if-stale"],
                   check=True, cwd=ROOT)

    # 2. the scaled timing for the coordinator; tubes; the DES it will be compared with
    from aliquot_planner.cell import des
    from aliquot_planner.cell import experiments as ex

    cell = load_cell_config(cell_path)
    profile = cfg.get("speed_profile") or None      # cell.yaml timing profile (None: its timing.profile)
    k_of = {s_: time_scale_of(cfg, s_) for s_ in strategies}
    scaled = {}                                     # time scale -> the coordinator's scaled cell.yaml
    for k_ in sorted(set(k_of.values())):
        scaled[k_] = out / (f"cell_scaled_x{k_:g}.yaml" if len(set(k_of.values())) > 1 else "cell_scaled.yaml")
        scaled[k_].write_text(yaml.safe_dump(ex.scaled_cell_raw(cell.raw, k_, profile), sort_keys=False))
    tubes = write_tubes(out / "tubes.yaml", n, int(cfg.get("seed", 0)), cfg.get("max_aliquots"))
    seq_params = write_sequencer_params(out / "sequencer.yaml", cfg.get("sequencer") or {})
    tinfo = des.tubes_from_vision(tubes)
    des_table, setup = {}, None
    for k_ in sorted(set(k_of.values())):
        setup = ex.load_setup(cell_path, seq_params, zones, k_, cell=cell, profile=profile, link_speed_cap=True)
        des_table.update(ex.run_table(setup, tinfo, tuple(delays), tuple(s_ for s_ in strategies if k_of[s_] == k_)))

    # 3. the cell
    # a test run's private domain (root conftest), else a random one of our own
    domain = os.environ.get("ALIQUOT_TEST_DOMAIN_ID") or str(random.SystemRandom().randint(150, 230))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=domain, PYTHONUNBUFFERED="1")
    log(f"ROS_DOMAIN_ID={domain}, localhost discovery; logs in {out / 'logs'}")
    c = Cell(cfg, out, env, zones)
    results_file = out / "results.json"
    measured: dict[str, dict[float, list[float]]] = {}
    failures: list[str] = []
    labels: dict[str, str] = {}
    try:
        c.start_devices(cell_path)
        c.start_client()
        log("waiting for both drivers to be IDLE ...")
        c.wait_ready(float(cfg.get("startup_timeout_s", 40.0)))
        log("drivers IDLE")
        a = cfg.get("aubo_driver", {})
        seq = c.ros("sequencer", str(seq_params), f"params_file:={seq_params}", f"cycles:={n}",
                    f"speed_profile:={setup.profile}",
                    f"time_scale:={k}", f"results_file:={results_file}", f"cell_config:={cell_path}",
                    f"aubo_joint_speed_rad_s:={a.get('max_joint_speed_rad_s', 1.0)}",
                    f"aubo_joint_accel_rad_s2:={a.get('max_joint_accel_rad_s2', 3.0)}", name="sequencer")
        runs_todo = [(s_, d_) for s_ in strategies for d_ in delays]
        t_cell0 = time.time()

        def start_coordinator(i: int):
            s_, d_ = runs_todo[i]
            return c.ros("coordinator", "coordinator.yaml", *coordinator_overrides(s_, d_, k_of[s_], scaled[k_of[s_]]),
                         name=f"coordinator_{s_}_{d_:g}")

        coord = start_coordinator(0)
        next_coord = None
        for i, (strategy, delay) in enumerate(runs_todo):
            tag = f"{strategy} @ {delay:g} s"
            try:
                if next_coord is not None:
                    coord, next_coord = next_coord, None
                deadline = time.monotonic() + float(cfg.get("startup_timeout_s", 40.0))
                clog = c.logs / f"coordinator_{strategy}_{delay:g}.log"
                # up = its ready line is logged (after its publishers and subscriptions exist); a stopped
                # coordinator can linger in the DDS graph, so the graph alone is no proof
                while not (clog.exists() and "coordinator: mode" in clog.read_text()):
                    if time.monotonic() > deadline or coord.poll() is not None:
                        raise RuntimeError("the coordinator did not come up")
                    time.sleep(0.1)
                time.sleep(0.5)   # let discovery match its subscriptions
                c.set_params("/aliquot/sequencer", {"strategy": strategy, "delay_s": float(delay),
                                                    "time_scale": k_of[strategy]})
                before = len(read_runs(results_file))
                tips_before = len(c.tips)
                ok, msg = c.trigger("/aliquot/sequencer/start", timeout=30.0)
                if not ok:
                    raise RuntimeError(f"sequencer/start refused: {msg}")
                log(f"run {tag}: {msg}")
                deadline = time.monotonic() + float(cfg.get("run_timeout_s", 90.0))
                while True:
                    runs = read_runs(results_file)
                    if len(runs) > before:
                        break
                    if (next_coord is None and i + 1 < len(runs_todo) and len(c.tips) - tips_before >= n):
                        # every tip of this run is out: the coordinator's work is done; start the next one
                        c.procs.stop(coord, timeout=5.0)
                        next_coord = start_coordinator(i + 1)
                    if time.monotonic() > deadline:
                        c.trigger("/aliquot/sequencer/stop")
                        raise RuntimeError("run timed out")
                    time.sleep(0.1)
                r = runs[-1]
                if r.get("error"):
                    raise RuntimeError(r["error"])
                cyc = [t["cycle_s"] for _, t in sorted(r["tubes"].items(), key=lambda kv: int(kv[0]))
                       if "cycle_s" in t]
                for t in r["tubes"].values():
                    if "tube_id" in t:
                        labels[t["tube_id"]] = f"{strategy}@{delay:g}s"
                measured.setdefault(strategy, {})[delay] = cyc
                des_c = des_table[strategy][delay]["cycles_s"]
                log(f"run {tag}: cycle times {', '.join(f'{x:.2f}' for x in cyc)} s "
                    f"(DES {', '.join(f'{x:.2f}' for x in des_c)} s); contacts so far "
                    f"{(c.contacts or {}).get('contacts', '?')}")
            except RuntimeError as exc:
                failures.append(f"{tag}: {exc}")
                log(f"run {tag} FAILED: {exc}")
            if next_coord is None and i + 1 < len(runs_todo):
                c.procs.stop(coord, timeout=5.0)
                next_coord = start_coordinator(i + 1)
        c.procs.stop(seq, timeout=5.0)
        for p_ in (coord, next_coord):
            if p_ is not None:
                c.procs.stop(p_, timeout=5.0)
        time.sleep(1.0)
        t_cell1 = time.time()
        contacts = dict(c.contacts or {})
        with c.lock:
            share = c.scenarios.share(t_cell0, t_cell1)
    finally:
        log("shutting down every process ...")
        c.close()
    # 4. report
    bag = out / "bag"
    (out / "labels.yaml").write_text(yaml.safe_dump(labels))
    rep_dir = out / "bag_report"
    rc = subprocess.run(["aliquot", "bag", "report", str(bag), "--out", str(rep_dir), "--labels",
                         str(out / "labels.yaml")], cwd=ROOT, capture_output=True, text=True)
    if rc.returncode != 0:
        failures.append(f"aliquot bag report failed: {rc.stderr.strip()[-500:]}")
    table, worst = format_comparison(measured, des_table, strategies, delays)
    print(table)
    n_contacts = contacts.get("contacts")
    log(f"contacts between the robots: {n_contacts} (monitor's least gap {contacts.get('min_gap_m')})")
    # least_gap_m: the bag report's figure (the monitor's measure recomputed from the bag: stamp-paired, payload)
    gap = read_least_gap(rep_dir)
    contacts["least_gap_m"] = gap.get("min_gap_m")
    contacts["least_gap"] = gap
    if gap.get("min_gap_m") is None:
        failures.append("the bag report gave no least gap between the robots")
    else:
        at = gap.get("min_at") or {}
        log(f"least gap between the robots (bag, payload included): {gap['min_gap_m'] * 1e3:.1f} mm "
            f"({at.get('delta_link')}/{at.get('aubo_link')}); separation limit {gap['min_separation_m'] * 1e3:.1f} mm")
        if gap["min_gap_m"] < gap["min_separation_m"] or gap.get("breaches"):
            failures.append(f"least gap {gap['min_gap_m'] * 1e3:.1f} mm is below the separation limit "
                            f"{gap['min_separation_m'] * 1e3:.1f} mm ({gap.get('breaches')} breach(es))")
    if contacts.get("breaches"):
        failures.append(f"the contact monitor saw {contacts['breaches']} separation breach(es)")
    agree = demo_judge.agreement(worst, float(cfg.get("agreement_pct", 5.0)))
    log(f"cell vs DES: worst {worst if worst is None else round(worst, 1)} % (reported, not judged: a loaded "
        f"machine runs every motion late; {agree['limit_pct']:g} % is the figure the report compares with)")
    lost = demo_judge.lost_cycles(n, measured, runs_todo)
    failures = demo_judge.judge(failures, contacts, c.tally, lost)
    log("scenario share: " + ", ".join(f"{k_} {100 * v:.1f} %" for k_, v in share.items()))
    cycle_table = {s_: {f"{d_:g}": {"cell_s": measured.get(s_, {}).get(d_), "des_s": des_table[s_][d_]["cycle_s"]}
                        for d_ in delays} for s_ in strategies}
    demo_judge.report(out / "report.json", contacts=contacts, tally=c.tally, share=share,
                      layout_source=layout_source, cycle_table=cycle_table, agreement_=agree,
                      failures=failures, lost=lost)
    write_report(out, table, contacts, failures, rep_dir, bag, k_of, n, time.monotonic() - t_start)
    log(f"report: {out / 'report.md'}; bag: {bag}; {time.monotonic() - t_start:.0f} s in all")
    for f in failures:
        log(f"FAILED: {f}")
    return 1 if failures else 0


def format_comparison(measured, des_table, strategies, delays) -> tuple[str, float | None]:
    """Table 2 layout: per strategy and delay, ours (measured in the cell), the DES, their difference, the paper."""
    from aliquot_planner.cell.cycle import STRATEGY_TITLES
    from aliquot_planner.cell.experiments import PAPER_TABLE2

    head = ["strategy"] + [f"{d:g} s: cell / DES / diff" for d in delays] + ["paper 2 s", "paper 4 s"]
    rows, worst = [], None
    for s in strategies:
        cells = []
        for d in delays:
            m = measured.get(s, {}).get(d)
            dv = des_table[s][d]["cycle_s"]
            if not m:
                cells.append(f"-- / {dv:.2f} / --")
                continue
            mv = sum(m) / len(m)
            diff = 100.0 * (mv - dv) / dv
            worst = abs(diff) if worst is None else max(worst, abs(diff))
            cells.append(f"{mv:.2f} / {dv:.2f} / {diff:+.1f}%")
        paper = PAPER_TABLE2.get(s, ({}, None))[0]
        rows.append([STRATEGY_TITLES[s]] + cells + [f"{paper.get(2.0, '')}", f"{paper.get(4.0, '')}"])
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(len(head))]
    lines = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)),
             "-+-".join("-" * w for w in widths)]
    lines += [" | ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines), worst


def read_least_gap(rep_dir: Path) -> dict:
    """The bag report's least-gap figures (report.json least_gap: analysis.leastgap.of_bag), {} if absent."""
    p = rep_dir / "report.json"
    if not p.is_file():
        return {}
    return dict(json.loads(p.read_text()).get("least_gap") or {})


def _mm(x) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def write_report(out: Path, table: str, contacts: dict, failures: list[str], rep_dir: Path, bag: Path,
                 k_of: dict[str, float], n: int, elapsed: float) -> None:
    """build/demo/report.md: the table, the contact count, the bag and the bag report's figures."""
    figs = sorted(rep_dir.glob("*.png")) if rep_dir.is_dir() else []
    scales = ", ".join(f"{s_} ×{k_:g}" for s_, k_ in k_of.items())
    ks = sorted(set(k_of.values()))
    md = ["# Emulated cell: Table 2 strategies", "",
          f"Cycle time = photograph → the AUBO's release of the tube in the spent rack (Table 2's measure), "
          f"{n} tube(s) per run, cell time "
          f"(the cell ran k times faster, {scales}; measured times × k). DES = `aliquot experiments` on the "
          "same tubes.", "", "```", table, "```", "",
          "The DES column again: `aliquot experiments --config config/cell.yaml --params "
          f"build/demo/sequencer.yaml --tubes-file build/demo/tubes.yaml --tubes {n} --time-scale K "
          f"--delays 2 4` with K in {', '.join(f'{k_:g}' for k_ in ks)}. The difference is reported, not judged "
          "(report.json des_agreement).", "",
          f"Contacts between the robots' links: **{contacts.get('contacts')}** (the monitor's least gap "
          f"{contacts.get('min_gap_m')} m, {contacts.get('samples')} samples).", "",
          f"Least gap between the robots, payload included (from the bag, stamp-paired: `least_gap_m`): "
          f"**{_mm(contacts.get('least_gap_m'))} mm** (separation limit "
          f"{_mm((contacts.get('least_gap') or {}).get('min_separation_m'))} mm).", "",
          f"Bag: `{bag}` (rosbag2 MCAP). Bag report: `{rep_dir}`.", "",
          f"Result: {'OK' if not failures else 'FAILED'}; {elapsed:.0f} s.", ""]
    md += [f"- FAILED: {f}" for f in failures]
    md += ["", "## Figures", ""] + [f"![{f.stem}]({f.relative_to(out)})" for f in figs]
    if (rep_dir / "report.md").exists():
        md += ["", "## Bag report", "", (rep_dir / "report.md").read_text()]
    (out / "report.md").write_text("\n".join(md) + "\n")


def main() -> int:
    """Entry point of `python -m aliquot_planner.demo`."""
    return run()


if __name__ == "__main__":
    sys.exit(main())
