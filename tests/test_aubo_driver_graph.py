"""The aubo_driver node over real Fast DDS with the arcs backend against the emulator process over TCP:
scenario in, enable, a motion to completion, a zone refusal on events/rejected with nothing on the wire,
a DDS-level fuzz (node stays up, every recorded motion re-checked), a protective stop → FAULT + diagnostics
ERROR → enable, and a zones artifact of another config refused at configure."""
from __future__ import annotations

import json
import math
import os
import secrets
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from aliquot_aubo_driver.testing import EmulatorProcess, clear_pose, independent_violations
from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.testing import start_peer
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics.aubo import JOINT_NAMES

pytestmark = pytest.mark.ros

CELL = load_cell_config()
ENABLE_ANSWER_S = 40.0   # > startup_timeout_s + 4 x rpc_timeout_s, the driver's longest legitimate arming


class Probe:
    """The test's side of the graph."""

    def __init__(self, log: Path | None = None):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from std_srvs.srv import SetBool, Trigger
        from trajectory_msgs.msg import JointTrajectory

        self.log = log   # the driver's log, shown when the driver does not answer
        self.node = rclpy.create_node("aubo_probe", namespace=names.NAMESPACE)
        self.scenario_pub = self.node.create_publisher(String, names.SCENARIO, qos.qos_for(names.SCENARIO))
        self.traj_pub = self.node.create_publisher(JointTrajectory, names.AUBO_TRAJECTORY,
                                                   qos.qos_for(names.AUBO_TRAJECTORY))
        self.status: list[payloads.RobotStatus] = []
        self.rejected: list[payloads.Rejection] = []
        self.diag = []
        self.js = []
        self.node.create_subscription(String, names.AUBO_STATUS,
                                      lambda m: self.status.append(payloads.RobotStatus.from_msg(m)),
                                      qos.qos_for(names.AUBO_STATUS))
        self.node.create_subscription(String, names.REJECTED,
                                      lambda m: self.rejected.append(payloads.Rejection.from_msg(m)),
                                      qos.qos_for(names.REJECTED))
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, lambda m: self.diag.extend(
            s for s in m.status if s.name == "/aliquot/aubo_driver"), qos.qos_for(names.DIAGNOSTICS))
        self.node.create_subscription(JointState, names.AUBO_JOINT_STATES, self.js.append,
                                      qos.qos_for(names.AUBO_JOINT_STATES))
        self.enable_cli = self.node.create_client(SetBool, names.driver_service("aubo", "enable"))
        self.stop_cli = self.node.create_client(Trigger, names.driver_service("aubo", "stop"))
        from aliquot_planner.guarded.client import ControlClient
        self.control = ControlClient(self.node, ("aubo", "delta"), lease_s=10.0)  # the test thread spins it
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def spin(self):
        self.ex.spin_once(timeout_sec=0.02)

    def wait(self, pred, timeout=10.0):
        return wait_for(pred, timeout, spin=self.spin)

    def last(self):
        return self.status[-1] if self.status else None

    def claim(self, timeout=60.0):
        """Claim both drivers (the delta peer may still be starting)."""
        deadline = time.monotonic() + timeout
        while True:
            ok, why = self.control.claim(spin=self.spin)
            if ok or time.monotonic() > deadline:
                return ok, why
            self.wait(lambda: False, 0.5)

    def scenario(self, sc, carrying=None, timeout=30.0):
        """Switch to sc, asked again until the driver reports it (True) or timeout: the switch is refused while
        the driver has no state of the other robot yet (a peer still starting on a loaded machine)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.scenario_pub.publish(payloads.Scenario(stamp_s=time.time(), scenario=sc,
                                                        aubo_carrying=carrying).to_msg())
            if self.wait(lambda: self.last() is not None and self.last().scenario == sc, 2.0):
                return True
        return False

    def enable(self, on=True):
        from std_srvs.srv import SetBool
        assert self.enable_cli.wait_for_service(timeout_sec=10.0)
        # Arming may power the arm on and release its brakes: up to startup_timeout_s (10 s) plus a few RPCs
        # of rpc_timeout_s (3 s here) on a loaded machine, so the answer is awaited longer than that. A
        # service answer can also be lost on a loaded machine: enable is asked once more (it is idempotent).
        futs = []
        for _ in range(2):
            futs.append(self.enable_cli.call_async(SetBool.Request(data=on)))
            if self.wait(lambda: any(f.done() for f in futs), ENABLE_ANSWER_S / 2):
                return next(f for f in futs if f.done()).result()
        raise AssertionError(f"no answer to enable({on}) in {ENABLE_ANSWER_S} s; driver log:\n{self.log_tail()}")

    def log_tail(self, n=4000):
        return self.log.read_text()[-n:] if self.log is not None and self.log.exists() else "(no log)"

    def send(self, points, dt=0.5, names_=JOINT_NAMES, stamp=None):
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        msg = JointTrajectory()
        msg.header.stamp = self.node.get_clock().now().to_msg() if stamp is None else stamp
        msg.joint_names = list(names_)
        for k, p in enumerate(points):
            t = dt * (k + 1)
            msg.points.append(JointTrajectoryPoint(positions=[float(x) for x in p],
                                                   time_from_start=Duration(sec=int(t),
                                                                            nanosec=int((t % 1) * 1e9))))
        self.traj_pub.publish(msg)
        return payloads.command_id(msg.header.stamp)

    def transition(self, transition_id, tries=5):
        """Drive the driver's lifecycle through aubo_driver/change_state (lifecycle_msgs). The status says
        INACTIVE from inside on_configure, a moment before the lifecycle leaves `configuring`: a transition
        asked in that moment is refused, so it is asked again (at most `tries` times, 0.5 s apart)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        cli = self.node.create_client(ChangeState, "aubo_driver/change_state")
        assert cli.wait_for_service(timeout_sec=15.0)
        try:
            for _ in range(tries):
                fut = cli.call_async(ChangeState.Request(transition=Transition(id=transition_id)))
                assert self.wait(fut.done, 15.0)
                if fut.result().success:
                    return True
                self.wait(lambda: False, 0.5)
            return False
        finally:
            self.node.destroy_client(cli)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()



def start_driver(procs, emu_port, tmp_path, zones_dir, extra_env=None, params=(), autostart=True):
    env = ros_env({"AUBO_GRAPH_USER": "cell", "AUBO_GRAPH_SECRET": secrets.token_hex(38), **(extra_env or {})})
    argv = ["aubo_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
            str(repo_root() / "config" / "aubo_driver.yaml"), "-p", "backend:=arcs", "-p", f"port:={emu_port}",
            "-p", f"autostart:={'true' if autostart else 'false'}", "-p", "user_env:=AUBO_GRAPH_USER", "-p", "secret_env:=AUBO_GRAPH_SECRET",
            "-p", f"zones_dir:={zones_dir}", "-p", "rpc_timeout_s:=3.0", *params]  # timeouts are tested in test_aubo_driver_core
    return procs.start(argv, env=env, log=tmp_path / "aubo_driver.log"), env


def test_driver_over_dds(rcl, zones_dir, tmp_path):
    from aliquot_planner.zones.guard import ZoneGuard
    guard = ZoneGuard.load(zones_dir, CELL)
    Q0 = clear_pose(guard)
    creds = {"AUBO_GRAPH_USER": "cell", "AUBO_GRAPH_SECRET": secrets.token_hex(38)}
    emu = EmulatorProcess("--q0", *map(str, Q0), "--user-env", "AUBO_GRAPH_USER", "--secret-env", "AUBO_GRAPH_SECRET", "--require-login",
                          "--start-mode", "PowerOff", "--startup-delay-s", "0.1", env={**os.environ, **creds})
    probe = None
    with Processes() as procs:
        emu.start()
        try:
            node, _ = start_driver(procs, emu.port, tmp_path, zones_dir, extra_env=creds, autostart=False)
            start_peer(procs, "delta", tmp_path / "delta_peer.log", zones_dir)   # the other robot (sim)
            probe = Probe(tmp_path / "aubo_driver.log")
            assert probe.wait(lambda: probe.last() is not None and probe.last().state == "UNCONFIGURED", 30.0)
            assert not probe.enable(True).success                      # not active: refused
            from lifecycle_msgs.msg import Transition
            assert probe.transition(Transition.TRANSITION_CONFIGURE)
            assert probe.wait(lambda: probe.last().state == "INACTIVE")
            assert probe.transition(Transition.TRANSITION_ACTIVATE)
            assert probe.wait(lambda: probe.last() is not None and probe.last().state == "DISABLED", 30.0), \
                (tmp_path / "aubo_driver.log").read_text()[-3000:]
            assert probe.last().connected
            # Without control, enable is refused naming the lease; claimed: enable works. No scenario yet:
            # motions are refused with that reason.
            assert "no commander holds control" in probe.enable(True).message
            assert probe.claim()[0]
            assert probe.enable(True).success
            # A safety limit changed at run time is refused with the reason (never accepted and ignored).
            from rcl_interfaces.srv import SetParameters
            from rclpy.parameter import Parameter
            pcli = probe.node.create_client(SetParameters, "aubo_driver/set_parameters")
            assert pcli.wait_for_service(timeout_sec=10.0)
            for name, v, why in (("max_joint_speed_rad_s", 0.1, "read-only after configure"),
                                 ("max_joint_speed_rad_s", -5.0, "finite number >= 0"),
                                 ("rpc_timeout_s", 0.1, "read at configure"), ("state_rate_hz", 5.0, "node starts"),
                                 ("status_period_s", 0.2, "")):
                fut = pcli.call_async(SetParameters.Request(parameters=[Parameter(name, value=v).to_parameter_msg()]))
                assert probe.wait(fut.done, 10.0)
                res = fut.result().results[0]
                assert res.successful if not why else (not res.successful and why in res.reason), (name, res.reason)
            probe.send([Q0 + 0.02])
            assert probe.wait(lambda: any("no scenario" in r.reason for r in probe.rejected))
            assert probe.scenario("dosing"), [r.reason for r in probe.rejected]
            assert probe.wait(lambda: probe.last().scenario == "dosing" and probe.last().state == "IDLE")
            assert probe.wait(lambda: len(probe.js) > 2)
            assert list(probe.js[-1].name) == list(JOINT_NAMES) and probe.js[-1].header.frame_id == "aubo_base"
            assert np.allclose(probe.js[-1].position, Q0, atol=1e-6)

            # 1. a motion runs to completion; its id is the header stamp
            target = Q0 + np.array([0.1, 0.05, -0.05, 0.0, 0.1, 0.2])
            cid = probe.send([(Q0 + target) / 2, target], dt=0.3)
            assert probe.wait(lambda: probe.last().last_command == cid and probe.last().state == "IDLE"
                              and probe.last().last_result == "succeeded", 10.0), probe.last()
            assert np.allclose(probe.last().joint_positions_rad, target, atol=1e-6)
            assert probe.last().pose_m is not None
            n_moves = len(emu.motions())
            assert n_moves == 2

            # 2. a zone refusal reaches events/rejected and nothing reaches the emulator
            rng = np.random.default_rng(5)
            q_now = target
            for _ in range(5000):
                q_bad = q_now + rng.uniform(-1.2, 1.2, 6)
                first = q_now + np.clip(q_bad - q_now, -0.3, 0.3)
                if np.all(np.abs(q_bad) < 3.0) and guard.check_path("aubo", np.vstack([q_now, first]), "dosing").ok \
                        and not guard.check_path("aubo", np.vstack([q_now, first, q_bad]), "dosing").ok:
                    break
            else:
                raise AssertionError("no violating target")
            n_rej = len(probe.rejected)
            probe.send([first, q_bad], dt=3.0)
            assert probe.wait(lambda: len(probe.rejected) > n_rej)
            assert probe.rejected[-1].reason.startswith("zone check failed (dosing")
            assert probe.wait(lambda: probe.last().last_result == "refused")
            assert len(emu.motions()) == n_moves

            # 3. DDS-level fuzz: malformed and random trajectories; the node stays up, nothing unsafe moves.
            # Each command is paced by its own outcome (a rejection naming its id, or the status taking it up),
            # so every one is accounted for however loaded the machine is.
            names_bad = [list(JOINT_NAMES), list(JOINT_NAMES)[::-1], list(JOINT_NAMES)[:5] + ["x"], []]
            from std_srvs.srv import Trigger
            outcomes: dict[str, str] = {}
            malformed: list[str] = []
            for k in range(150):
                q_now = np.asarray(probe.last().joint_positions_rad)
                pts = [q_now + rng.uniform(-0.35, 0.35, 6) * (j + 1) for j in range(rng.integers(1, 4))]
                if k % 5 == 1:
                    pts[0][k % 6] = math.nan
                if k % 7 == 2:
                    pts = [p[:4] for p in pts]
                nm = names_bad[k % 4] if k % 3 == 0 else list(JOINT_NAMES)
                if nm == list(JOINT_NAMES)[::-1]:
                    pts = [list(p)[::-1] for p in pts]
                n_rej = len(probe.rejected)
                cid = probe.send(pts, dt=float(rng.uniform(0.05, 1.0)), names_=nm)
                if k % 5 == 1 or k % 7 == 2 or nm in (names_bad[2], names_bad[3]):
                    malformed.append(cid)

                def outcome(cid=cid, n_rej=n_rej):
                    if any(r.payload == cid for r in probe.rejected[n_rej:]):
                        return "rejected"
                    st_ = probe.last()
                    if st_.active_command == cid or (st_.last_command == cid and st_.last_result != "refused"):
                        return "accepted"
                    return None
                assert probe.wait(lambda: outcome() is not None, 30.0), (k, cid, probe.last())
                outcomes[cid] = outcome()
                if outcomes[cid] == "accepted":
                    assert probe.stop_cli.wait_for_service(timeout_sec=5)
                    fut = probe.stop_cli.call_async(Trigger.Request())
                    assert probe.wait(fut.done, 5.0) and fut.result().success
                    assert probe.wait(lambda: probe.last().active_command is None, 5.0), probe.last()
            assert len(outcomes) == 150
            assert all(outcomes[c] == "rejected" for c in malformed), [c for c in malformed if outcomes[c] != "rejected"]
            n_refused = sum(o == "rejected" for o in outcomes.values())
            assert len(malformed) <= n_refused < 150, outcomes
            assert node.poll() is None
            assert probe.wait(lambda: probe.last().state in ("IDLE", "MOVING"), 5.0), probe.last()
            rec = emu.motions()
            segs = [(r["q_from"], r["q"]) for r in rec[n_moves:]]
            assert independent_violations(segs, "dosing", None, zones_dir, CELL.aubo) == []
            for a, b in segs:
                assert guard.check_path("aubo", np.array([a, b]), "dosing").ok

            # 4. protective stop mid-motion: FAULT, diagnostics ERROR, explicit enable, no resume.
            # The last fuzzed command may still be running (its MOVING status can trail the IDLE one we saw):
            # stop it, and start from rest.
            from std_srvs.srv import Trigger
            fut = probe.stop_cli.call_async(Trigger.Request())
            assert probe.wait(fut.done, 5.0) and fut.result().success
            assert probe.wait(lambda: probe.last().state == "IDLE" and probe.last().active_command is None, 10.0)
            q_now = np.asarray(probe.last().joint_positions_rad)
            # The fuzz leaves the arm wherever its last accepted motion ended (timing-dependent), possibly next
            # to a zone: take the first 0.3 rad step the zones allow, so the motion itself is never refused.
            steps = [np.array(v, float) * sgn for v in ([0.3, 0, 0, 0, 0, 0.3], [0, 0.3, 0, 0, 0, 0.3],
                                                       [0, 0, 0.3, 0, 0, 0.3], [0, 0, 0, 0.3, 0, 0.3])
                     for sgn in (1.0, -1.0)]
            ok_steps = [st for st in steps if ak.within_limits(q_now + st, CELL.aubo)
                        and guard.check_path("aubo", np.vstack([q_now, q_now + st]), "dosing").ok]
            assert ok_steps, f"no allowed 0.3 rad step from {q_now.tolist()}"
            step = ok_steps[0]
            n_rej = len(probe.rejected)
            cid = probe.send([q_now + step / 3, q_now + step], dt=1.0)
            assert probe.wait(lambda: probe.last().active_command == cid, 5.0), (
                probe.last(), [r.reason for r in probe.rejected[n_rej:]])
            time.sleep(0.3)
            emu.inject("protective_stop")
            assert probe.wait(lambda: probe.last().state == "FAULT", 5.0)
            assert "ProtectiveStop" in probe.last().fault and probe.last().last_result == "aborted"
            assert probe.wait(lambda: probe.diag and diagnostics.level_of(probe.diag[-1]) == diagnostics.ERROR, 5.0)
            n_moves = len(emu.motions())
            probe.send([np.asarray(probe.last().joint_positions_rad)])
            assert probe.wait(lambda: "FAULT" in probe.rejected[-1].reason)
            assert probe.enable(True).success
            assert probe.wait(lambda: probe.last().state == "IDLE", 5.0)
            q_a = np.asarray(probe.last().joint_positions_rad)
            time.sleep(1.0)
            probe.wait(lambda: False, 0.3)
            q_b = np.asarray(probe.last().joint_positions_rad)
            assert np.allclose(q_a, q_b) and np.max(np.abs(q_b - (q_now + step))) > 0.05
            assert len(emu.motions()) == n_moves
            assert probe.wait(lambda: diagnostics.level_of(probe.diag[-1]) == diagnostics.OK, 5.0)
        finally:
            if probe is not None:
                probe.close()
            procs.stop_all()
            emu.stop()


def test_configure_refuses_a_zones_artifact_of_another_config(rcl, zones_dir, tmp_path):
    bad = tmp_path / "zones_other"
    bad.mkdir()
    shutil.copy(Path(zones_dir) / "zones.npz", bad / "zones.npz")
    meta = json.loads((Path(zones_dir) / "zones.json").read_text())
    meta["config_sha256"] = "0" * 64
    (bad / "zones.json").write_text(json.dumps(meta))
    probe = None
    with Processes() as procs, EmulatorProcess() as emu:
        try:
            start_driver(procs, emu.port, tmp_path, bad)
            probe = Probe(tmp_path / "aubo_driver.log")
            assert probe.wait(lambda: probe.last() is not None and probe.last().extra.get("error"), 30.0)
            st = probe.last()
            assert st.state == "UNCONFIGURED" and "built from config 000000000000" in st.extra["error"]
            assert probe.wait(lambda: probe.diag and diagnostics.level_of(probe.diag[-1]) == diagnostics.ERROR)
            assert not probe.enable(True).success
            assert emu.motions() == []
        finally:
            if probe is not None:
                probe.close()
