"""The single point of control, as the HMI tools see it: claim a driver's control with a lease, keep it
renewed, release it; and who holds it, from a driver's status. A clearly named interface (ControlLease),
chosen in one place (`lease_for`): `GuardedLease` over the guarded-driver framework's client helper
(`aliquot_planner.guarded.client.ControlClient`, the drivers' `<robot>_driver/claim_control` service) where
that framework is installed, else `NoLeaseService`, which says there is nothing to claim.

Every command that needs control (enable, disable, scenario) runs inside `ControlLease.session`, the only
place the tools touch control; stop never needs it (stopping is always allowed).
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any, Protocol

from aliquot_msgs_py import payloads


class ControlError(RuntimeError):
    """Control could not be had (another holder, no answer); str(err) says why, naming the holder."""


class ControlLease(Protocol):
    """What the tools need from the drivers' single point of control."""

    #: the name this client claims control under (shown to other clients as the holder)
    holder: str

    def claim(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        """Claim control of the robots' drivers and keep the lease renewed until release(); (ok, message)."""

    def release(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        """Give control of the robots' drivers back; (ok, message)."""

    def available(self) -> bool:
        """True when the running drivers offer the single point of control."""


class NoLeaseService:
    """Stand-in until the drivers' lease client is wired in: drivers without the single point of control take
    commands from anyone, so a session needs no claim; claim/release themselves report that there is nothing
    to claim (they fail, so a script cannot believe it holds control)."""

    REASON = ("the drivers offer no single point of control on this install (no lease service): commands are "
              "taken from any client")

    def __init__(self, holder: str) -> None:
        self.holder = holder

    def claim(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        return False, self.REASON

    def release(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        return False, self.REASON

    def available(self) -> bool:
        return False


class GuardedLease:
    """ControlLease over the framework's ControlClient: one client per set of robots, renewed by its timer
    while the node spins (the CLI spins while it holds; the panel's executor always does)."""

    def __init__(self, node: Any, client_cls: Any, spin: Any = None, lease_s: float = 2.0) -> None:
        self.node, self._cls, self.lease_s = node, client_cls, float(lease_s)
        self.holder = node.get_fully_qualified_name()
        self._spin = (lambda: spin(0.02)) if spin is not None else None
        self._held: dict[tuple[str, ...], Any] = {}

    def available(self) -> bool:
        return True

    def claim(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        key = tuple(robots)
        cli = self._held.get(key) or self._cls(self.node, key, lease_s=self.lease_s)
        ok, msg = cli.claim(timeout=timeout_s, spin=self._spin)
        if ok:
            self._held[key] = cli
        else:
            cli.close()
        return ok, msg

    def release(self, robots: Sequence[str], timeout_s: float) -> tuple[bool, str]:
        key = tuple(robots)
        cli = self._held.pop(key, None) or self._cls(self.node, key, lease_s=self.lease_s)
        try:
            return cli.release(timeout=timeout_s, spin=self._spin)
        finally:
            cli.close()


def lease_for(node: Any, holder: str, spin: Any = None, lease_s: float = 2.0) -> ControlLease:
    """The control client for an rclpy node (the one place the lease helper is chosen); spin(timeout_s) is
    called while waiting when the caller spins the node itself (None: another thread spins it); lease_s [s]:
    how long a claim lasts unrenewed (renewed every lease_s / 3)."""
    try:
        from aliquot_planner.guarded.client import ControlClient
    except ImportError:  # drivers without the single point of control
        return NoLeaseService(holder)
    return GuardedLease(node, ControlClient, spin, lease_s=lease_s)


@contextlib.contextmanager
def session(lease: ControlLease, robots: Sequence[str], timeout_s: float) -> Iterator[None]:
    """Hold control of the robots for the commands in the block: claim (unless the drivers have no control
    service), run, release. Raises ControlError when the claim is refused (the message names the holder)."""
    if not lease.available():
        yield
        return
    ok, msg = lease.claim(robots, timeout_s)
    if not ok:
        raise ControlError(msg)
    try:
        yield
    finally:
        lease.release(robots, timeout_s)


def holder_of(status: payloads.RobotStatus | None) -> str | None:
    """Who holds a driver's control, from its status (`extra.control.holder`, or `extra.holder`); None when
    nobody does or the driver does not say."""
    if status is None:
        return None
    extra = status.extra or {}
    ctl = extra.get("control")
    if isinstance(ctl, dict):
        h = ctl.get("holder")
        return str(h) if h else None
    h = extra.get("holder")
    return str(h) if h else None
