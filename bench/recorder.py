"""Recorder figures (printed, never asserted): writer throughput, recording over Fast DDS at several rates,
the data a SIGKILL loses, and the report's analysis speed.  Run: python bench/recorder.py"""
from __future__ import annotations

import os
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(102, 200)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from aliquot_msgs_py import names  # noqa: E402
from aliquot_msgs_py.qos import STATE_QOS  # noqa: E402
from aliquot_msgs_py.testing import Processes, wait_for  # noqa: E402
from aliquot_planner.analysis import bagio  # noqa: E402
from aliquot_planner.recording import recover  # noqa: E402
from aliquot_planner.recording.split import SplitBagWriter, SplitPolicy  # noqa: E402
from aliquot_planner.recording.topics import typestore  # noqa: E402
from aliquot_planner.recording.writer import BagWriter  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TS = typestore()


def _js_cdr(i: int) -> bytes:
    T = TS.types
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=i, nanosec=0), frame_id="aubo_base")
    msg = T["sensor_msgs/msg/JointState"](header=hdr, name=[f"joint{k}" for k in range(6)],
                                          position=np.full(6, 0.1 * i), velocity=np.zeros(6), effort=np.zeros(0))
    return TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")


def writer_throughput(tmp: Path, n: int = 50_000) -> None:
    raw = _js_cdr(1)
    t = time.perf_counter()
    with BagWriter(tmp / "w", fsync=True) as w:
        w.add_topic("/aliquot/aubo/joint_states", "sensor_msgs/msg/JointState", [])
        for i in range(n):
            w.write("/aliquot/aubo/joint_states", i, raw)
            if i % 2500 == 2499:
                w.flush()
    dt = time.perf_counter() - t
    size = (tmp / "w" / "w.mcap").stat().st_size
    print(f"writer: {n} JointState ({len(raw)} B) in {dt:.2f} s = {n / dt:,.0f} msg/s, "
          f"{size / dt / 1e6:.1f} MB/s, flush+fsync every 2500")
    t = time.perf_counter()
    data = bagio.load(tmp / "w")
    dt = time.perf_counter() - t
    print(f"bag read+decode: {len(data.records)} messages in {dt:.2f} s = {len(data.records) / dt:,.0f} msg/s")


def split_writer_throughput(tmp: Path, n: int = 50_000, max_bytes: int = 1 << 20) -> None:
    """The splitting writer against the plain one: the cost of the size check per message and of a rotation."""
    raw = _js_cdr(1)
    t = time.perf_counter()
    with SplitBagWriter(tmp / "s", SplitPolicy(max_bytes=max_bytes), fsync=True) as w:
        w.add_topic("/aliquot/aubo/joint_states", "sensor_msgs/msg/JointState", [])
        for i in range(n):
            w.write("/aliquot/aubo/joint_states", i, raw)
            if i % 2500 == 2499:
                w.flush()
    dt = time.perf_counter() - t
    print(f"split writer: {n} JointState in {dt:.2f} s = {n / dt:,.0f} msg/s into {len(w.paths)} bags of "
          f"<= {max_bytes / 2**20:.0f} MiB (+ one chunk), flush+fsync every 2500")


def _recording(log: Path, topic: str) -> bool:
    """True once the recorder's log says it subscribed to topic (a killed recorder's subscription can
    linger in DDS discovery for its lease duration, so the publisher's match count is not proof)."""
    return log.exists() and f"recording {topic} " in log.read_text()


def _node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_pub", namespace=names.NAMESPACE, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return ctx, node, ex


def over_dds(tmp: Path, rates=(100, 500, 1000), seconds: float = 3.0) -> None:
    ctx, node, ex = _node()
    try:
        for rate in rates:
            bag = tmp / f"dds{rate}"
            pub = node.create_publisher(JointState, names.AUBO_JOINT_STATES, STATE_QOS)
            with Processes() as procs:
                rec = procs.start(["recorder", "--ros-args", "--params-file", str(ROOT / "config/recorder.yaml"),
                                   "-p", f"bag_path:={bag}"], log=tmp / f"rec{rate}.log", cwd=ROOT)
                wait_for(lambda r=rate: _recording(tmp / f"rec{r}.log", names.absolute(names.AUBO_JOINT_STATES)), 20,
                         spin=lambda: ex.spin_once(timeout_sec=0.02))
                wait_for(lambda: False, 0.3, spin=lambda: ex.spin_once(timeout_sec=0.02))
                msg = JointState(name=[f"joint{k}" for k in range(6)], position=[0.0] * 6)
                sent, t0 = 0, time.perf_counter()
                while (el := time.perf_counter() - t0) < seconds:
                    while sent < el * rate:
                        msg.position = [float(sent)] * 6
                        pub.publish(msg)
                        sent += 1
                    time.sleep(0.0005)
                time.sleep(0.3)
                procs.stop(rec, timeout=10)
            got = bagio.load(bag).topics.get(names.absolute(names.AUBO_JOINT_STATES), {}).get("count", 0)
            print(f"over Fast DDS at {rate} Hz for {seconds:.0f} s: sent {sent}, recorded {got} "
                  f"({100.0 * got / max(sent, 1):.1f} %)")
            node.destroy_publisher(pub)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def sigkill_loss(tmp: Path, rate: int = 200, seconds: float = 3.0, runs: int = 3) -> None:
    ctx, node, ex = _node()
    try:
        losses = []
        for k in range(runs):
            bag = tmp / f"kill{k}"
            pub = node.create_publisher(JointState, names.AUBO_JOINT_STATES, STATE_QOS)
            with Processes() as procs:
                rec = procs.start(["recorder", "--ros-args", "--params-file", str(ROOT / "config/recorder.yaml"),
                                   "-p", f"bag_path:={bag}"], log=tmp / f"kill{k}.log", cwd=ROOT)
                wait_for(lambda k=k: _recording(tmp / f"kill{k}.log", names.absolute(names.AUBO_JOINT_STATES)), 20,
                         spin=lambda: ex.spin_once(timeout_sec=0.02))
                wait_for(lambda: False, 0.3, spin=lambda: ex.spin_once(timeout_sec=0.02))
                times, t0 = [], time.perf_counter()
                msg = JointState(name=["j"], position=[0.0])
                while (el := time.perf_counter() - t0) < seconds + random.random() * 0.5:
                    while len(times) < el * rate:
                        msg.position = [float(len(times))]
                        pub.publish(msg)
                        times.append(time.perf_counter())
                    time.sleep(0.0005)
                os.killpg(rec.pid, signal.SIGKILL)
                t_kill = time.perf_counter()
                rec.wait(5)
            kept = [m for m in recover.stream(bag) if m.topic == names.absolute(names.AUBO_JOINT_STATES)]
            last = int(TS.deserialize_cdr(kept[-1].raw, "sensor_msgs/msg/JointState").position[0]) if kept else -1
            losses.append(t_kill - times[last] if last >= 0 else float("inf"))
            node.destroy_publisher(pub)
        print(f"SIGKILL at {rate} Hz, flush_period_s 0.5: newest message kept was published "
              f"{', '.join(f'{x:.2f}' for x in losses)} s before the kill (bound: 1 s)")
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        writer_throughput(tmp)
        split_writer_throughput(tmp)
        over_dds(tmp)
        sigkill_loss(tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
