"""ControlClient over real Fast DDS against a claim_control server that answers a release slowly (a driver
whose link is down takes a second or more to stop the arm before it answers): no renewal may reach the driver
after the release, or the driver is claimed again and the commander renews that claim for ever (the soak's
delta_link_drop was never recovered so: every operator enable was refused, "control is held by
/aliquot/sequencer")."""
from __future__ import annotations

import threading
import time

import pytest

from aliquot_msgs_py import names
from aliquot_msgs_py.testing import wait_for

pytestmark = pytest.mark.ros

RELEASE_ANSWER_S = 1.2   # how long the server takes to answer a release [s]
LEASE_S = 0.6            # the client renews every LEASE_S / 3 = 0.2 s: several renewals fall in the wait
STALL_S = 1.0            # a renewal answered this late [s], longer than the lease


class SlowReleaseServer:
    """claim_control as the drivers serve it (one request at a time, in order), recording what arrives."""

    def __init__(self):
        import rclpy
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.executors import MultiThreadedExecutor

        self.node = rclpy.create_node("delta_driver", namespace=names.NAMESPACE)
        self.requests: list[tuple[str, str]] = []    # (holder, "claim" | "release") in processing order
        self.holder: str | None = None
        self.times: list[float] = []
        self.stall_claim: int | None = None       # the n-th request is answered STALL_S late
        self.node.create_service(SetParametersAtomically, names.driver_service("delta", "claim_control"),
                                 self._on_claim, callback_group=MutuallyExclusiveCallbackGroup())
        self.ex = MultiThreadedExecutor(num_threads=2)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self.ex.spin, daemon=True)
        self.thread.start()

    def _on_claim(self, req, res):
        vals = {p.name: p.value for p in req.parameters}
        holder, release = vals["holder"].string_value, vals["release"].bool_value
        self.requests.append((holder, "release" if release else "claim"))
        self.times.append(time.monotonic())
        if not release and self.stall_claim is not None and len(self.requests) == self.stall_claim:
            time.sleep(STALL_S)       # this renewal's answer comes late (as a lost one never comes)
        if release:
            time.sleep(RELEASE_ANSWER_S)
            self.holder = None
            res.result.successful, res.result.reason = True, "released"
        elif self.holder in (None, holder):
            self.holder = holder
            res.result.successful, res.result.reason = True, "granted"
        else:
            res.result.successful, res.result.reason = False, f"control is held by {self.holder}"
        return res

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()



@pytest.fixture()
def commander(rcl):
    """(the slow-release server, a ControlClient of /aliquot/commander for the delta). The commander's node
    spins on its own thread, as the sequencer's does: the renewal timer runs there while release() waits on
    the caller's thread."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from aliquot_planner.guarded.client import ControlClient

    server = SlowReleaseServer()
    node = rclpy.create_node("commander", namespace=names.NAMESPACE)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ctl = ControlClient(node, ("delta",), lease_s=LEASE_S)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)],
                               daemon=True)
    spinner.start()
    try:
        yield server, ctl
    finally:
        stop.set()
        spinner.join(timeout=5.0)
        ctl.close()
        ex.shutdown()
        node.destroy_node()
        server.close()


def test_a_slow_release_is_not_overtaken_by_a_renewal(commander):
    server, ctl = commander
    ok, why = ctl.claim(timeout=20.0)
    assert ok, why
    assert server.holder == "/aliquot/commander"
    assert wait_for(lambda: server.requests.count(("/aliquot/commander", "claim")) >= 3, 10.0), \
        server.requests                                                       # renewals do go out
    ok, why = ctl.release(timeout=10.0)
    assert ok, why
    assert not ctl.held["delta"]
    time.sleep(5 * LEASE_S / 3.0)          # any renewal still queued or timed would have arrived by now
    kinds = [k for _, k in server.requests]
    assert kinds.count("release") == 1, server.requests
    assert kinds[-1] == "release", f"a claim reached the driver after the release: {server.requests}"
    assert server.holder is None
    assert not ctl.held["delta"]


def test_an_unanswered_renewal_does_not_stop_the_renewals(commander):
    """A renewal left unanswered (a service answer lost on a loaded machine) must not hold the next ones back,
    or the lease lapses and the driver disarms the robot (the AUBO graph test's fuzz lost its lease so)."""
    server, ctl = commander
    server.stall_claim = 3
    assert ctl.claim(timeout=20.0)[0]
    assert wait_for(lambda: len(server.times) >= 5, 20.0), server.requests
    t_stalled_end = server.times[2] + STALL_S
    # renewals kept going out during the stall: they queue at the server, which takes them one by one right
    # after the stalled one (with renewals held back, the next would come a renewal period later)
    queued = [t for t in server.times[3:] if t - t_stalled_end < 0.05]
    assert len(queued) >= 2, [round(t - t_stalled_end, 3) for t in server.times[3:]]
