"""Validation of a joint trajectory before the zone check, for any number of joints. Pure numpy; angles in
rad, times in s, stamps in s of the driver's `SteadyWallClock`.

Order: names (a permutation of the driver's), counts, finiteness, timing (strictly increasing, bounded
duration), the stamp, joint limits (`check_static`, no arm read needed); then, against the measured position
q_now (`check_against_arm`): the first point's distance, the t = 0 point, and every segment's joint speed
from the measured position on.

Meaning of the limits (the same in every driver):
- `start_tolerance_rad`: a point at time_from_start 0 stands for the measured position; it must lie within
  this of it (per joint) and is replaced by it.
- `max_start_jump_rad`: the first point (at any time) lies at most this far from the measured position.
- Stamps: header.stamp 0 (unstamped) is refused unless `allow_unstamped`; otherwise a stamp older than
  `max_age_s` or more than `max_future_s` ahead of the driver's clock is refused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


class CommandRejected(ValueError):
    """A motion command was refused before anything reached the arm; str() is the reason."""


@dataclass(frozen=True)
class Limits:
    """What a trajectory may ask for; per-joint arrays (n,) in the driver's joint order."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray                      # [rad/s]
    max_start_jump_rad: float = 0.05
    start_tolerance_rad: float = 0.01
    max_age_s: float = 1.0
    max_future_s: float = 0.5
    max_points: int = 20000
    max_duration_s: float = 120.0
    allow_unstamped: bool = False


@dataclass
class TrajectoryCommand:
    """A JointTrajectory as plain data: names, positions (N, len(names)) [rad], time_from_start [s], stamp [s]."""

    joint_names: list[str]
    positions: list[list[float]]
    times_s: list[float]
    stamp_s: float = 0.0
    command_id: str = ""
    velocities: list[list[float]] = field(default_factory=list)


@dataclass(frozen=True)
class Motion:
    """A validated motion: knots (M, n) [rad] at times (M,) [s], the first the measured position at t = 0."""

    command_id: str
    times_s: np.ndarray
    knots: np.ndarray


@dataclass(frozen=True)
class Points:
    """The statically checked points: q (N, n) in the driver's joint order [rad], times (N,) [s]."""

    q: np.ndarray
    times_s: np.ndarray
    command_id: str


def _finite(x) -> bool:
    if isinstance(x, bool):
        return False
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError, OverflowError):
        return False


def check_stamp(stamp_s, now_s: float, lim: Limits) -> None:
    """The stamp policy (module docstring); raises CommandRejected."""
    if not _finite(stamp_s):
        raise CommandRejected(f"header.stamp is not a finite time ({stamp_s})")
    if stamp_s == 0.0:
        if not lim.allow_unstamped:
            raise CommandRejected("unstamped command (header.stamp 0) refused: its age cannot be judged; stamp it "
                                  "with the sender's clock (or set the driver's allow_unstamped)")
        return
    age = now_s - float(stamp_s)
    if age > lim.max_age_s:
        raise CommandRejected(f"stale command: header.stamp is {age:.3f} s old (limit {lim.max_age_s} s)")
    if -age > lim.max_future_s:
        raise CommandRejected(f"header.stamp is {-age:.3f} s in the future (limit {lim.max_future_s} s)")


def check_static(cmd: TrajectoryCommand, joint_names, lim: Limits, now_s: float) -> Points:
    """Every check that needs no arm read (malformed input costs no round trip); raises CommandRejected."""
    ref = list(joint_names)
    n_j = len(ref)
    names = list(cmd.joint_names)
    if len(names) != n_j or len(set(names)) != n_j or set(names) != set(ref):
        raise CommandRejected(f"joint_names must be a permutation of {ref}, got {names}")
    order = [names.index(n) for n in ref]
    n = len(cmd.positions)
    if n == 0:
        raise CommandRejected("the trajectory has no points")
    if n > lim.max_points:
        raise CommandRejected(f"{n} points exceed the limit of {lim.max_points} (max_points)")
    if len(cmd.times_s) != n:
        raise CommandRejected(f"{len(cmd.times_s)} times for {n} points")
    pts = np.empty((n, n_j))
    for i, p in enumerate(cmd.positions):
        if len(p) != n_j:
            raise CommandRejected(f"point {i}: {len(p)} positions for {n_j} joints")
        if not all(_finite(v) for v in p):
            raise CommandRejected(f"point {i}: positions must be finite numbers, got {list(p)}")
        pts[i] = [float(p[j]) for j in order]
    for i, v in enumerate(cmd.velocities):
        if len(v) not in (0, n_j) or not all(_finite(x) for x in v):
            raise CommandRejected(f"point {i}: velocities must be empty or {n_j} finite numbers")
    t = np.empty(n)
    for i, v in enumerate(cmd.times_s):
        if not _finite(v):
            raise CommandRejected(f"point {i}: time_from_start is not finite ({v})")
        t[i] = float(v)
    if t[0] < 0:
        raise CommandRejected(f"point 0: time_from_start {t[0]} s is negative")
    if n > 1 and np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) + 1
        raise CommandRejected(f"point {i}: time_from_start must increase strictly ({t[i - 1]} -> {t[i]} s)")
    if t[-1] > lim.max_duration_s:
        raise CommandRejected(f"duration {t[-1]:.3f} s exceeds {lim.max_duration_s} s (max_duration_s)")
    check_stamp(cmd.stamp_s, now_s, lim)
    q_min, q_max = np.broadcast_to(lim.q_min, (n_j,)), np.broadcast_to(lim.q_max, (n_j,))
    bad = np.argwhere((pts < q_min) | (pts > q_max))
    if bad.size:
        i, j = bad[0]
        raise CommandRejected(f"point {i}: {ref[j]} = {pts[i, j]:.6f} rad is outside the joint limits "
                              f"[{q_min[j]:.4f}, {q_max[j]:.4f}]")
    return Points(q=pts, times_s=t, command_id=cmd.command_id)


def check_against_arm(p: Points, q_now, joint_names, lim: Limits) -> Motion:
    """The checks that need the measured joints q_now [rad]; returns the Motion from q_now at t = 0."""
    ref = list(joint_names)
    pts, t = p.q, p.times_s
    q0 = np.asarray(q_now, dtype=float).reshape(len(ref))
    if not np.all(np.isfinite(q0)):
        raise CommandRejected("the measured position is unknown")
    dev = np.abs(pts[0] - q0)
    j = int(np.argmax(dev))
    if dev[j] > lim.max_start_jump_rad:
        raise CommandRejected(f"the first point is {dev[j]:.4f} rad from the measured {ref[j]} "
                              f"(max_start_jump_rad {lim.max_start_jump_rad}); start at the arm's position")
    if t[0] == 0.0:
        if dev[j] > lim.start_tolerance_rad:
            raise CommandRejected(f"point 0 at t = 0 is {dev[j]:.4f} rad from the measured {ref[j]} (must be "
                                  f"within start_tolerance_rad {lim.start_tolerance_rad}, or give it a later time)")
        knots, times = np.vstack([q0, pts[1:]]), np.concatenate([[0.0], t[1:]])
    else:
        knots, times = np.vstack([q0, pts]), np.concatenate([[0.0], t])
    if len(times) > 1:
        v_max = np.broadcast_to(lim.v_max, (len(ref),))
        with np.errstate(over="ignore"):   # a huge step over a tiny interval is inf rad/s: refused below
            speed = np.abs(np.diff(knots, axis=0)) / np.diff(times)[:, None]
        over = speed > v_max[None, :] * (1.0 + 1e-9)
        if np.any(over):
            k, j = np.argwhere(over)[0]
            what = "measured position -> first point" if k == 0 else f"segment {k}"
            raise CommandRejected(f"{what}: {ref[j]} needs {speed[k, j]:.3f} rad/s "
                                  f"(limit {v_max[j]:.3f} rad/s)")
    return Motion(command_id=p.command_id, times_s=times, knots=knots)


def validate(cmd: TrajectoryCommand, q_now, joint_names, lim: Limits, now_s: float) -> Motion:
    """check_static then check_against_arm."""
    return check_against_arm(check_static(cmd, joint_names, lim, now_s), q_now, joint_names, lim)
