"""Helpers for the HMI tools' graph tests: the simulated cell's drivers (sim backends) and the sequencer as
processes, a probe node that watches both statuses and sends slow motions, and `aliquot cell` run as a
subprocess. Real nodes over real DDS; only the arms are simulated."""
from __future__ import annotations

import json
import math
import subprocess
import threading
import time
from pathlib import Path

import numpy as np

from aliquot_msgs_py import names, payloads, qos
from aliquot_msgs_py.testing import Processes, executable, ros_env, wait_for
from aliquot_planner.config import repo_root

ROOT = repo_root()
DELTA_JOINTS = ("theta1", "theta2", "theta3")


def start_sim_drivers(procs: Processes, logdir: Path, zones_dir: Path, *, delta=(), aubo=()) -> dict:
    """Both drivers on their sim backends, configured and activated at start (still disabled)."""
    common = ["--ros-args", "-r", "__ns:=/aliquot"]
    return {
        "delta": procs.start(["delta_driver", *common, "--params-file", str(ROOT / "config" / "delta_driver.yaml"),
                              "-p", "backend:=sim", "-p", "autostart:=true", "-p", f"zones_dir:={zones_dir}",
                              *[x for o in delta for x in ("-p", o)]], env=ros_env(), log=logdir / "delta_driver.log"),
        "aubo": procs.start(["aubo_driver", *common, "--params-file", str(ROOT / "config" / "aubo_driver.yaml"),
                             "-p", "backend:=sim", "-p", "autostart:=true", "-p", f"zones_dir:={zones_dir}",
                             "-p", "status_period_s:=0.1", *[x for o in aubo for x in ("-p", o)]],
                            env=ros_env(), log=logdir / "aubo_driver.log"),
    }


def demo_cell_config() -> Path:
    """The cell.yaml the demo runs: the checkout's, on its own layout (Figure 26)."""
    return ROOT / "config" / "cell.yaml"


def start_sequencer(procs: Processes, logdir: Path, zones_dir: Path, cell_cfg: Path, *overrides: str):
    """The sequencer node with config/sequencer.yaml, the given cell.yaml and overrides ('key:=value')."""
    argv = ["sequencer", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
            str(ROOT / "config" / "sequencer.yaml"), "-p", f"zones_dir:={zones_dir}", "-p", f"cell_config:={cell_cfg}"]
    for o in overrides:
        argv += ["-p", o]
    return procs.start(argv, env=ros_env(), log=logdir / "sequencer.log")


def run_cli(*args: str, timeout_s: float = 90.0) -> tuple[int, dict | None, str]:
    """`aliquot cell ARGS --json` as a subprocess: (exit code, the JSON it printed or None, stdout + stderr)."""
    p = subprocess.run([executable("aliquot"), "cell", *args, "--json"], env=ros_env(), capture_output=True,
                       text=True, timeout=timeout_s)
    out = p.stdout.strip()
    try:
        data = json.loads(out.splitlines()[-1]) if out else None
    except json.JSONDecodeError:
        data = None
    return p.returncode, data, p.stdout + p.stderr


class Probe:
    """A test node spun by a thread of its own: both drivers' statuses (with the wall time each change
    arrived), slow motions, and the control lease (`claim`/`release`: the drivers take motions only from the
    holder where they have a single point of control; the thread keeps the lease renewed)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("hmi_probe", namespace=names.NAMESPACE, context=self.ctx)
        self.status: dict[str, payloads.RobotStatus] = {}
        self.changes: list[tuple[float, str, str, str]] = []  # (wall time, robot, state, last_result)
        for r in names.ROBOTS:
            self.node.create_subscription(String, names.robot_topic(r, "status"),
                                          lambda m, r=r: self._on_status(r, m), qos.LATCHED_QOS)
        self.traj: dict = {}   # trajectory publishers, made by move(), dropped by quiet()
        self._JointTrajectory = JointTrajectory
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        from aliquot_planner.hmi import control

        # 8 s: the probe's renewals (every lease_s / 3 on its spin thread) went 2 s without an answer on a
        # loaded fresh-clone run, and the lapse (rightly) disarmed the delta mid-test
        self.lease = control.lease_for(self.node, self.node.get_fully_qualified_name(), lease_s=8.0)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin_forever, daemon=True)
        self._thread.start()

    def _spin_forever(self) -> None:
        while not self._stop.is_set():
            try:
                self.ex.spin_once(timeout_sec=0.02)
            except Exception:  # noqa: BLE001 - the context went down at close
                if self._stop.is_set():
                    return
                raise

    def claim(self, timeout_s: float = 15.0) -> tuple[bool, str]:
        """Claim both drivers' control (nothing to claim where they have no lease: ok)."""
        if not self.lease.available():
            return True, "no lease service"
        return self.lease.claim(names.ROBOTS, timeout_s)

    def release(self, timeout_s: float = 10.0) -> tuple[bool, str]:
        """Release both drivers' control."""
        if not self.lease.available():
            return True, "no lease service"
        return self.lease.release(names.ROBOTS, timeout_s)

    def _on_status(self, robot: str, msg) -> None:
        st = payloads.RobotStatus.from_msg(msg)
        prev = self.status.get(robot)
        if prev is None or (prev.state, prev.last_result, prev.last_command) != (st.state, st.last_result,
                                                                                st.last_command):
            self.changes.append((time.time(), robot, st.state, st.last_result))
        self.status[robot] = st

    def spin(self, t: float = 0.02) -> None:
        """Let the thread spin (a pause)."""
        time.sleep(t)

    def until(self, pred, timeout_s: float = 20.0) -> bool:
        return wait_for(pred, timeout_s)

    def state(self, robot: str) -> str | None:
        st = self.status.get(robot)
        return st.state if st else None

    def move(self, robot: str, dq: np.ndarray, duration_s: float, n: int = 10) -> str:
        """A straight joint move by dq [rad] from the measured joints over duration_s; returns its id."""
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        st = self.status[robot]
        q0 = np.asarray(st.joint_positions_rad, dtype=float)
        m = JointTrajectory()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.joint_names = list(st.joint_names)
        for k in range(1, n + 1):
            f = k / n
            pt = JointTrajectoryPoint()
            pt.positions = [float(x) for x in q0 + f * np.asarray(dq, dtype=float)]
            t = f * duration_s
            pt.time_from_start = Duration(sec=int(math.floor(t)), nanosec=int((t - math.floor(t)) * 1e9))
            m.points.append(pt)
        if robot not in self.traj:
            self.traj[robot] = self.node.create_publisher(self._JointTrajectory,
                                                          names.robot_topic(robot, "joint_trajectory"), qos.STATE_QOS)
            wait_for(lambda: self.traj[robot].get_subscription_count() > 0, 10.0)
        self.traj[robot].publish(m)
        return payloads.command_id(m.header.stamp)

    def quiet(self) -> None:
        """Drop the trajectory publishers: a driver with a single point of control refuses motions while a
        node other than the holder publishes on its trajectory topic (e.g. before a sequencer run)."""
        for pub in self.traj.values():
            self.node.destroy_publisher(pub)
        self.traj.clear()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


#: Slow moves that stay inside the `interaction` zones from the sim drivers' power-on poses [rad].
SLOW_MOVE = {"delta": np.array([0.08, 0.08, 0.08]), "aubo": np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])}
