"""The commander's side of the single point of control: claim a driver's control, keep the lease renewed,
release it. Any rclpy node can use it (the sequencer, the demo, the `aliquot cell` CLI, tests).

    ctl = ControlClient(node, ("delta", "aubo"))
    ok, why = ctl.claim(spin=...)     # blocks; pass spin when nothing else spins the node
    ...                               # a timer renews every lease_s / 3 while the node spins
    ctl.release()

The driver takes enable, scenarios and motions only from the holder; a lapsed lease (the commander died or
stopped spinning) stops and disarms the robot.
"""
from __future__ import annotations

import threading
import time

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically

from aliquot_msgs_py import names


def claim_request(holder: str, lease_s: float, release: bool = False) -> SetParametersAtomically.Request:
    """The claim_control request: holder (fully qualified node name), lease_s [s], release."""
    req = SetParametersAtomically.Request()
    req.parameters = [
        Parameter(name="holder", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=holder)),
        Parameter(name="lease_s", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=lease_s)),
        Parameter(name="release", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=release)),
    ]
    return req


class ControlClient:
    """Claims and renews the control of the named robots' drivers for `node`.

    A release is not overtaken by a renewal: renewals stop before the release is sent, and the release goes
    out once the latest renewal has been answered (a driver answers one client in order) or a renewal period
    has passed, so a driver slow to answer a release (its link down, stopping the arm) is not claimed again
    behind it; a claim answered after the release does not count as held."""

    def __init__(self, node, robots=names.ROBOTS, lease_s: float = 2.0, callback_group=None) -> None:
        self.node, self.robots, self.lease_s = node, tuple(robots), float(lease_s)
        self.holder = node.get_fully_qualified_name()
        self.clients = {r: node.create_client(SetParametersAtomically,
                                              names.absolute(names.driver_service(r, "claim_control")),
                                              callback_group=callback_group) for r in self.robots}
        self.held: dict[str, bool] = dict.fromkeys(self.robots, False)
        self.last: dict[str, str] = dict.fromkeys(self.robots, "")
        self.wanted = False                     # the commander's intent: hold control (claim) or not (release)
        self._lock = threading.Lock()           # the renewal timer runs on an executor thread
        self._inflight: dict[str, tuple] = {}   # robot -> (the claim not yet answered, when it was sent [s])
        self._timer = node.create_timer(self.lease_s / 3.0, self._renew, callback_group=callback_group)

    def _call(self, robot: str, release: bool = False):
        fut = self.clients[robot].call_async(claim_request(self.holder, self.lease_s, release))
        fut.add_done_callback(lambda f, robot=robot, release=release: self._answer(robot, f, release))
        return fut

    def _answer(self, robot: str, fut, release: bool) -> None:
        res = fut.result() if fut.done() else None
        if res is not None:
            with self._lock:
                # a claim answered after the commander chose to release does not count as held
                self.held[robot] = bool(res.result.successful) and not release and self.wanted
                self.last[robot] = res.result.reason

    def _renew(self) -> None:
        with self._lock:
            if not self.wanted:
                return
            for r, held in self.held.items():
                if held and self.clients[r].service_is_ready():
                    # every period, whether the last renewal was answered or not (an answer can be lost on a
                    # loaded machine); the latest is kept for release() to wait on
                    self._inflight[r] = (self._call(r), time.monotonic())

    def _wait(self, futs, timeout: float, spin) -> bool:
        deadline = time.monotonic() + timeout
        while not all(f.done() for f in futs) and time.monotonic() < deadline:
            spin() if spin is not None else time.sleep(0.02)
        return all(f.done() for f in futs)

    def claim(self, timeout: float = 10.0, spin=None) -> tuple[bool, str]:
        """Claim every robot's control; (all granted, the drivers' answers). spin: called while waiting."""
        deadline = time.monotonic() + timeout
        with self._lock:
            self.wanted = True
        for r in self.robots:
            while not self.clients[r].service_is_ready() and time.monotonic() < deadline:
                spin() if spin is not None else time.sleep(0.05)
        with self._lock:
            futs = {r: self._call(r) for r in self.robots if self.clients[r].service_is_ready()}
            self._inflight.update({r: (f, time.monotonic()) for r, f in futs.items()})
        self._wait(list(futs.values()), max(0.1, deadline - time.monotonic()), spin)
        for r, f in futs.items():   # done callbacks run later, on the executor: read the answers now
            self._answer(r, f, False)
        ok = all(self.held.values())
        return ok, "; ".join(f"{r}: {self.last[r] or 'no answer'}" for r in self.robots)

    def release(self, timeout: float = 5.0, spin=None) -> tuple[bool, str]:
        """Give every robot's control back (a running motion stops; the arming stays)."""
        deadline = time.monotonic() + timeout
        with self._lock:
            self.wanted = False
            inflight = [f for f, _ in self._inflight.values() if not f.done()]
        # a release sent before a renewal's answer could be overtaken by it; one unanswered for a renewal
        # period is taken as lost
        self._wait(inflight, min(timeout, self.lease_s / 3.0), spin)
        futs = [self._call(r, release=True) for r in self.robots if self.clients[r].service_is_ready()]
        ok = self._wait(futs, max(0.1, deadline - time.monotonic()), spin)
        with self._lock:
            self.held = dict.fromkeys(self.robots, False)
            self._inflight.clear()
        return ok, "; ".join(f"{r}: {self.last[r]}" for r in self.robots)

    def close(self) -> None:
        """Stop renewing (the leases then lapse) and drop the clients."""
        self.node.destroy_timer(self._timer)
        for c in self.clients.values():
            self.node.destroy_client(c)
