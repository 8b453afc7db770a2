"""Single point of control: one commander at a time holds a driver's control under a lease it renews.

Pure logic on a monotonic clock [s]. The node resolves who sent a command (see node.py: rclpy gives no sender
identity, so the graph's publishers/clients of the command endpoint are used) and asks `refusal(sender)`.
This guards against mistakes (a second HMI, a forgotten script), not against an attacker.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Lease:
    """The holder's node (fully qualified name) and when its lease ends [s, monotonic]."""

    holder: str
    expires_s: float
    lease_s: float


class ControlLease:
    """Who holds control; claims, renewals, releases and lapses."""

    def __init__(self, mono: Callable[[], float], max_lease_s: float = 10.0, min_lease_s: float = 0.2) -> None:
        self.mono = mono
        self.max_lease_s, self.min_lease_s = float(max_lease_s), float(min_lease_s)
        self.lease: Lease | None = None

    @property
    def holder(self) -> str | None:
        return self.lease.holder if self.lease is not None else None

    def left_s(self) -> float:
        """Seconds left on the lease (0 with none)."""
        return max(0.0, self.lease.expires_s - self.mono()) if self.lease else 0.0

    def claim(self, holder: str, lease_s: float) -> tuple[bool, str]:
        """Claim or renew for lease_s [s]; refused while another holds an unexpired lease."""
        holder = (holder or "").strip()
        if not holder.startswith("/"):
            return False, f"holder must be a fully qualified node name (starting with '/'), got {holder!r}"
        if not (isinstance(lease_s, (int, float)) and math.isfinite(lease_s)
                and self.min_lease_s <= lease_s <= self.max_lease_s):
            return False, f"lease_s must be in [{self.min_lease_s}, {self.max_lease_s}] s, got {lease_s!r}"
        now = self.mono()
        if self.lease is not None and self.lease.holder != holder and now < self.lease.expires_s:
            return False, f"control is held by {self.lease.holder} ({self.lease.expires_s - now:.2f} s left)"
        renew = self.lease is not None and self.lease.holder == holder
        self.lease = Lease(holder, now + float(lease_s), float(lease_s))
        return True, f"{'renewed' if renew else 'granted'} to {holder} for {lease_s:g} s"

    def release(self, holder: str) -> tuple[bool, str]:
        """Give control back (only its holder can)."""
        if self.lease is None:
            return True, "no lease was held"
        if self.lease.holder != holder:
            return False, f"control is held by {self.lease.holder}, not {holder}"
        self.lease = None
        return True, f"released by {holder}"

    def lapsed(self) -> str | None:
        """The holder whose lease just ran out (and drop it), else None."""
        if self.lease is not None and self.mono() >= self.lease.expires_s:
            holder, self.lease = self.lease.holder, None
            return holder
        return None

    def refusal(self, sender: str | None, others: list[str] | None = None) -> str | None:
        """Why a command from sender must be refused (None: it is the holder's).

        sender None means the sender could not be told apart (others lists the nodes besides the holder that
        could have sent it)."""
        if self.lease is None or self.mono() >= self.lease.expires_s:
            return "no commander holds control (claim it first: <robot>_driver/claim_control)"
        if others:
            return (f"control is held by {self.lease.holder}; {', '.join(others)} also command(s) this endpoint: "
                    f"refused until only the holder does")
        if sender != self.lease.holder:
            return f"control is held by {self.lease.holder}, not {sender or 'an unknown sender'}"
        return None

    def as_dict(self) -> dict:
        return {"holder": self.holder, "left_s": round(self.left_s(), 3)}
