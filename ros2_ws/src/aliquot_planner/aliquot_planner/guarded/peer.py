"""What a driver knows of the other robot: its latest measured joints and its scenario-switch answer, with
the monotonic times they arrived [s]. Pure; the node fills it from the other driver's joint_states and status.

`safety_params(cell)` reads cell.yaml `safety:` (the separation limit, the meeting corridor, how recent the
other robot's state must be, each robot's link-speed bound and stopping time).
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import CellConfig, ConfigError

ROBOTS = ("delta", "aubo")


def other_robot(robot: str) -> str:
    return {"delta": "aubo", "aubo": "delta"}[robot]


@dataclass(frozen=True)
class SafetyParams:
    """cell.yaml `safety:`; lengths [m], times [s], speeds [m/s]."""

    min_separation_m: float = 0.010
    peer_state_max_age_s: float = 1.0
    scenario_confirm_timeout_s: float = 4.0
    meeting_corridor_radius_m: float = 0.04
    link_speed_m_s: tuple[tuple[str, float], ...] = (("delta", 0.3), ("aubo", 0.3))
    stop_time_s: tuple[tuple[str, float], ...] = (("delta", 0.05), ("aubo", 0.12))
    brake_time_s: tuple[tuple[str, float], ...] = (("delta", 0.025), ("aubo", 0.10))
    joint_speed_rad_s: tuple[tuple[str, float], ...] = (("delta", 3.0), ("aubo", 3.0))

    def speed(self, robot: str) -> float:
        return dict(self.link_speed_m_s)[robot]

    def stop(self, robot: str) -> float:
        return dict(self.stop_time_s)[robot]

    def brake(self, robot: str) -> float:
        return dict(self.brake_time_s)[robot]

    def joint_speed(self, robot: str) -> float:
        return dict(self.joint_speed_rad_s)[robot]

    def growth_m(self, robot: str, age_s: float, link_speed_m_s=None):
        """How far `robot`'s links can travel before it stops when its state is age_s old [m]: the speed v
        (link_speed_m_s, or per link the smaller kinematic bound given) over the age and the reaction part of
        the stopping time, and v t_brake / 2 while braking at constant deceleration from v to rest."""
        v = self.speed(robot) if link_speed_m_s is None else np.minimum(self.speed(robot), link_speed_m_s)
        brake = min(self.brake(robot), self.stop(robot))
        return v * (max(age_s, 0.0) + self.stop(robot) - 0.5 * brake)


def safety_params(cell: CellConfig) -> SafetyParams:
    """The `safety:` section, every value finite and >= 0 (ConfigError otherwise)."""
    sec = cell.section("safety")
    d = SafetyParams()

    def num(v, key):
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"safety.{key} must be a number, got {v!r}") from None
        if not math.isfinite(x) or x < 0:
            raise ConfigError(f"safety.{key} must be finite and >= 0, got {v!r}")
        return x

    def per_robot(key, default):
        raw = sec.get(key, dict(default))
        if not isinstance(raw, dict) or set(raw) != set(ROBOTS):
            raise ConfigError(f"safety.{key} needs a value for each of {ROBOTS}")
        return tuple((r, num(raw[r], f"{key}.{r}")) for r in ROBOTS)

    return SafetyParams(
        min_separation_m=num(sec.get("min_separation_m", d.min_separation_m), "min_separation_m"),
        peer_state_max_age_s=num(sec.get("peer_state_max_age_s", d.peer_state_max_age_s), "peer_state_max_age_s"),
        scenario_confirm_timeout_s=num(sec.get("scenario_confirm_timeout_s", d.scenario_confirm_timeout_s),
                                       "scenario_confirm_timeout_s"),
        meeting_corridor_radius_m=num(sec.get("meeting_corridor_radius_m", d.meeting_corridor_radius_m),
                                      "meeting_corridor_radius_m"),
        link_speed_m_s=per_robot("link_speed_m_s", d.link_speed_m_s),
        stop_time_s=per_robot("stop_time_s", d.stop_time_s),
        brake_time_s=per_robot("brake_time_s", d.brake_time_s),
        joint_speed_rad_s=per_robot("joint_speed_rad_s", d.joint_speed_rad_s))


@dataclass
class PeerState:
    """The other robot as last heard: joints [rad] at q_t, its status (scenario, switch answer) at status_t."""

    robot: str
    q: np.ndarray | None = None
    q_t: float = -math.inf
    scenario: str | None = None
    carrying: str | None = None
    switch: dict | None = None
    status_t: float = -math.inf

    def __post_init__(self) -> None:
        # joints and their time are written and read as a pair under this lock only, never the core's: the
        # core's lock is held through a control tick or a command's checks, and a measurement waiting on it
        # would age (the growth of the other robot is its speed times this age)
        self._q_lock = threading.Lock()

    def update(self, q, t: float) -> None:
        """The other robot's joints q [rad], received at t [s, monotonic]."""
        q = np.asarray(q, float)
        with self._q_lock:
            self.q, self.q_t = q, float(t)

    def sample(self) -> tuple[np.ndarray | None, float]:
        """(joints, time received) as one pair."""
        with self._q_lock:
            return self.q, self.q_t

    def q_age(self, now: float) -> float:
        """Age of the measured joints [s] (inf when never heard)."""
        return now - self.sample()[1]

    def stale(self, now: float, max_age_s: float) -> str | None:
        """Why the other robot's state cannot be relied on, or None."""
        if self.q is None:
            return f"no state of the {self.robot} robot received"
        age = self.q_age(now)
        if age > max_age_s:
            return f"the {self.robot} robot's state is {age:.3f} s old (limit {max_age_s} s)"
        return None
