"""Every command an HMI gives the running cell, over DDS through an rclpy node: the one place the `aliquot
cell` CLI and the operator panel call the drivers and the sequencer (the same services `ros2 service call`
reaches on a full install).

- enable / disable: `<robot>_driver/enable` [std_srvs/SetBool] true / false, under the control lease.
- scenario: publishes a Scenario on `scenario` (latched) under the control lease and waits until every
  driver's status reports it (a driver that refuses it says why on `events/rejected`).
- start / pause / resume: `sequencer/<leaf>` [std_srvs/Trigger].
- stop: `sequencer/stop` (when a sequencer runs) and every driver's `<robot>_driver/stop` [Trigger]; no lease
  is needed to stop.
- claim / release: the control lease (aliquot_planner.hmi.control).

Waiting: `spin` given = the caller owns the executor (the CLI), the call spins it while it waits; `spin`
None = another thread spins the node (the panel), the call blocks on the future's done callback.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from aliquot_msgs_py import names, payloads, qos
from aliquot_planner.hmi import control

ACTIONS = ("enable", "disable", "start", "pause", "resume", "stop", "scenario", "claim", "release")


@dataclass
class Outcome:
    """The result of one command: ok, a message a person can act on, and each target's (ok, message)."""

    ok: bool
    message: str
    targets: dict[str, tuple[bool, str]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """As JSON-ready data."""
        return {"ok": self.ok, "message": self.message,
                "targets": {k: {"ok": v[0], "message": v[1]} for k, v in self.targets.items()}}


def _combine(targets: dict[str, tuple[bool, str]], what: str) -> Outcome:
    ok = all(v[0] for v in targets.values()) and bool(targets)
    msg = "; ".join(f"{k}: {v[1]}" for k, v in targets.items()) or f"{what}: nothing to do"
    return Outcome(ok, msg, targets)


def check_robots(robots: Sequence[str] | None) -> tuple[str, ...]:
    """The robots named (default: both); an unknown name raises ValueError."""
    robots = tuple(robots) if robots else names.ROBOTS
    bad = [r for r in robots if r not in names.ROBOTS]
    if bad:
        raise ValueError(f"unknown robot(s) {bad}; expected {list(names.ROBOTS)}")
    return robots


class CellCommands:
    """Commands to the cell through `node` (an rclpy Node in the cell's namespace or any other)."""

    def __init__(self, node, *, spin: Callable[[float], None] | None = None, holder: str | None = None,
                 service_timeout_s: float = 5.0) -> None:
        from std_msgs.msg import String

        self.node = node
        self._spin = spin
        self.timeout_s = float(service_timeout_s)
        self.holder = holder or node.get_fully_qualified_name()
        self.lease = control.lease_for(node, self.holder, spin)
        self._clients: dict[tuple[str, str], Any] = {}
        self._status: dict[str, payloads.RobotStatus] = {}
        self._rejections: list[payloads.Rejection] = []
        self._cond = threading.Condition()
        for r in names.ROBOTS:
            node.create_subscription(String, names.absolute(names.robot_topic(r, "status")),
                                     lambda m, r=r: self._on_status(r, m), qos.LATCHED_QOS)
        node.create_subscription(String, names.absolute(names.REJECTED), self._on_rejected, qos.EVENTS_QOS)

    # ------------------------------------------------------------------------------------------ plumbing
    def _on_status(self, robot: str, msg) -> None:
        try:
            st = payloads.RobotStatus.from_json(msg.data)
        except payloads.PayloadError:
            return
        with self._cond:
            self._status[robot] = st
            self._cond.notify_all()

    def _on_rejected(self, msg) -> None:
        try:
            rej = payloads.Rejection.from_json(msg.data)
        except payloads.PayloadError:
            return
        with self._cond:
            self._rejections.append(rej)
            del self._rejections[:-50]
            self._cond.notify_all()

    def _wait(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while True:
            if pred():
                return True
            left = end - time.monotonic()
            if left <= 0:
                return bool(pred())
            if self._spin is not None:
                self._spin(min(left, 0.05))
            else:
                with self._cond:
                    self._cond.wait(min(left, 0.05))

    def _client(self, srv_type, name: str):
        key = (srv_type.__name__, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, names.absolute(name))
        return self._clients[key]

    def _call(self, srv_type, name: str, request, timeout_s: float | None = None,
              keep: bool = True) -> tuple[bool, str]:
        """Call a service; (success, message), or (False, why) when it is not there or does not answer.
        keep=False: the client exists only for this call (a driver reads a command's sender from who holds a
        client of its command service, so an idle client of an HMI must not linger there)."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        if not keep:
            cli = self.node.create_client(srv_type, names.absolute(name))
            try:
                return self._call_with(cli, name, request, timeout_s)
            finally:
                self.node.destroy_client(cli)
        return self._call_with(self._client(srv_type, name), name, request, timeout_s)

    def _call_with(self, cli, name: str, request, timeout_s: float) -> tuple[bool, str]:
        if not self._wait(cli.service_is_ready, timeout_s):
            return False, f"service {names.absolute(name)} is not available (is the node running?)"
        fut = cli.call_async(request)
        done = threading.Event()
        fut.add_done_callback(lambda _f: done.set())
        if self._spin is not None:
            ok = self._wait(fut.done, timeout_s)
        else:
            ok = done.wait(timeout_s)
        if not ok:
            fut.cancel()
            return False, f"service {names.absolute(name)} did not answer within {timeout_s:g} s"
        res = fut.result()
        return bool(res.success), str(res.message) or ("done" if res.success else "refused")

    def status_of(self, robot: str) -> payloads.RobotStatus | None:
        """The latest status this client has heard from a driver."""
        with self._cond:
            return self._status.get(robot)

    # ------------------------------------------------------------------------------------------ commands
    def enable(self, robots: Sequence[str] | None = None, on: bool = True) -> Outcome:
        """Arm (on) or disarm the robots' drivers; enable is also the only way out of a FAULT."""
        from std_srvs.srv import SetBool

        robots = check_robots(robots)
        try:
            with control.session(self.lease, robots, self.timeout_s):
                targets = {r: self._call(SetBool, names.driver_service(r, "enable"), SetBool.Request(data=on),
                                         keep=False) for r in robots}
        except control.ControlError as exc:
            return Outcome(False, f"control refused: {exc}", {r: (False, str(exc)) for r in robots})
        return _combine(targets, "enable" if on else "disable")

    def disable(self, robots: Sequence[str] | None = None) -> Outcome:
        """Disarm the robots' drivers (stop + servo off)."""
        return self.enable(robots, on=False)

    def sequencer(self, leaf: str) -> Outcome:
        """sequencer/start, pause or resume."""
        from std_srvs.srv import Trigger

        if leaf not in ("start", "pause", "resume"):
            raise ValueError(f"unknown sequencer command {leaf!r}")
        ok, msg = self._call(Trigger, f"sequencer/{leaf}", Trigger.Request())
        return Outcome(ok, msg, {"sequencer": (ok, msg)})

    def stop(self, robots: Sequence[str] | None = None, sequencer_wait_s: float | None = None) -> Outcome:
        """Stop every robot, then the sequencer's run (if a sequencer is found within sequencer_wait_s, default
        the service timeout); ok when every driver stopped."""
        from std_srvs.srv import Trigger

        robots = check_robots(robots)
        targets: dict[str, tuple[bool, str]] = {}
        # the drivers first: stopping must not wait on anything else
        clients = {r: self._client(Trigger, names.driver_service(r, "stop")) for r in robots}
        futs = {}
        for r, cli in clients.items():
            if self._wait(cli.service_is_ready, self.timeout_s):
                futs[r] = cli.call_async(Trigger.Request())
            else:
                targets[r] = (False, f"service {names.absolute(names.driver_service(r, 'stop'))} is not available")
        self._wait(lambda: all(f.done() for f in futs.values()), self.timeout_s)
        for r, f in futs.items():
            if f.done():
                res = f.result()
                targets[r] = (bool(res.success), str(res.message) or "stopped")
            else:
                f.cancel()
                targets[r] = (False, f"no answer within {self.timeout_s:g} s")
        out = _combine({r: targets[r] for r in robots}, "stop")
        seq = self._client(Trigger, names.SEQUENCER_STOP)
        if self._wait(seq.service_is_ready, self.timeout_s if sequencer_wait_s is None else sequencer_wait_s):
            out.targets["sequencer"] = self._call(Trigger, names.SEQUENCER_STOP, Trigger.Request())
        else:  # informational: the robots are what must stop
            out.targets["sequencer"] = (True, "no sequencer running")
        return out

    def scenario(self, scenario: str, carrying: str | None = None, reason: str = "operator",
                 robots: Sequence[str] | None = None, timeout_s: float | None = None) -> Outcome:
        """Publish a zone scenario and wait until the drivers report it; refusals come with their reason."""
        from std_msgs.msg import String

        robots = check_robots(robots)
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        try:
            msg = payloads.Scenario(stamp_s=time.time(), scenario=scenario, aubo_carrying=carrying,
                                    reason=reason)
        except payloads.PayloadError as exc:
            return Outcome(False, f"bad scenario: {exc}")
        with self._cond:
            n_rej = len(self._rejections)

        def adopted(r):
            st = self.status_of(r)
            return st is not None and st.scenario == scenario and (r != "aubo" or st.carrying == carrying)

        def refused(r):
            with self._cond:
                new = self._rejections[n_rej:]
            return next((x for x in new if f"{r}_driver" in x.node
                         and ("scenario" in x.topic or "scenario" in x.reason.lower())), None)

        try:
            with control.session(self.lease, robots, timeout_s):
                # a publisher for this command only: the drivers take the scenario from its one publisher
                pub = self.node.create_publisher(String, names.absolute(names.SCENARIO), qos.LATCHED_QOS)
                try:
                    pub.publish(String(data=msg.to_json()))
                    self._wait(lambda: all(adopted(r) or refused(r) for r in robots), timeout_s)
                finally:
                    self.node.destroy_publisher(pub)
        except control.ControlError as exc:
            return Outcome(False, f"control refused: {exc}", {r: (False, str(exc)) for r in robots})
        targets = {}
        for r in robots:
            rej = refused(r)
            if adopted(r):
                targets[r] = (True, f"in scenario {scenario}" + (f", carrying {carrying or 'nothing'}"
                                                                  if r == "aubo" else ""))
            elif rej is not None:
                targets[r] = (False, f"refused: {rej.reason}")
            else:
                st = self.status_of(r)
                targets[r] = (False, "no status from the driver" if st is None else
                              f"still reports scenario {st.scenario} after {timeout_s:g} s")
        return _combine(targets, "scenario")

    def claim(self, robots: Sequence[str] | None = None) -> Outcome:
        """Claim control of the robots' drivers (the lease is renewed until release)."""
        robots = check_robots(robots)
        ok, msg = self.lease.claim(robots, self.timeout_s)
        return Outcome(ok, msg, {r: (ok, msg) for r in robots})

    def release(self, robots: Sequence[str] | None = None) -> Outcome:
        """Release control of the robots' drivers."""
        robots = check_robots(robots)
        ok, msg = self.lease.release(robots, self.timeout_s)
        return Outcome(ok, msg, {r: (ok, msg) for r in robots})

    def run(self, action: str, robots: Sequence[str] | None = None, **kw) -> Outcome:
        """Any action of ACTIONS by name (what the panel's buttons and the CLI's subcommands call)."""
        if action == "enable":
            return self.enable(robots, True)
        if action == "disable":
            return self.enable(robots, False)
        if action in ("start", "pause", "resume"):
            return self.sequencer(action)
        if action == "stop":
            return self.stop(robots)
        if action == "scenario":
            return self.scenario(kw["scenario"], kw.get("carrying"), robots=robots)
        if action == "claim":
            return self.claim(robots)
        if action == "release":
            return self.release(robots)
        raise ValueError(f"unknown action {action!r}; expected one of {list(ACTIONS)}")
