"""The cycle's motions as functions of time: a tool point in `cell` [m] (the delta's tip, or the mouth of the
tube the AUBO holds) plus, for the AUBO, the grip turn [rad]: its horizontal flange normal (α = π/2, Eq. 17,
from the flange to the tube) points radially from the AUBO's base axis, turned by this about the tube axis.

Durations come from the profiles, so the DES and the sequencer share them exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aliquot_planner.cell import profiles
from aliquot_planner.cell.profiles import Profile


@dataclass(frozen=True)
class Motion:
    """One robot motion: tool point and turn at local time t ∈ [0, duration] (robot 'delta' or 'aubo')."""

    robot: str
    name: str
    duration: float
    _points: object = field(repr=False)          # t -> (..., 3)
    _turn: object = field(default=None, repr=False)  # t -> (...) grip turn [rad]
    carrying: str | None = None
    moving: bool | None = None                   # known by construction (False: a dwell); None: look at it

    def point(self, t) -> np.ndarray:
        """Tool point(s) [m] at local time(s) t [s] (clamped to the motion)."""
        return np.asarray(self._points(np.clip(np.asarray(t, dtype=float), 0.0, self.duration)), dtype=float)

    def turn(self, t) -> np.ndarray:
        """AUBO grip turn [rad] at local time(s) t (0 for the delta)."""
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        return np.zeros_like(tt) if self._turn is None else np.asarray(self._turn(tt), dtype=float)

    @property
    def start(self) -> np.ndarray:
        """Tool point at t = 0."""
        return self.point(0.0)

    @property
    def end(self) -> np.ndarray:
        """Tool point at the end."""
        return self.point(self.duration)

    def samples(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, points, turns) on a grid of step ≤ dt that includes both ends."""
        n = max(1, int(np.ceil(self.duration / dt - 1e-9)))
        t = np.linspace(0.0, self.duration, n + 1)
        return t, self.point(t), self.turn(t)


def _polyline_fn(pts: np.ndarray, prof: Profile):
    """Position along a polyline as a function of time for arclength law prof."""
    seg = np.diff(pts, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    total = cum[-1]

    def f(t):
        s, _ = prof.at(t)
        s = np.clip(np.asarray(s) * (total / prof.distance if prof.distance > 0 else 0.0), 0.0, total)
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1)
        frac = np.where(lens[k] > 0, (s - cum[k]) / np.where(lens[k] > 0, lens[k], 1.0), 0.0)
        return pts[k] + frac[..., None] * seg[k]

    return f, total


def path_motion(robot: str, name: str, pts, v_max: float, a_max: float, carrying: str | None = None,
                azimuth: tuple[float, float] | None = None) -> Motion:
    """Rest-to-rest travel along a polyline pts (N, 3) with a trapezoidal law (v_max, a_max); the grip
    azimuth turns linearly with the distance travelled from azimuth[0] to azimuth[1] (the short way)."""
    pts = np.asarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise ValueError("a path needs at least two points of 3 coordinates")
    total = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    if total < 1e-9:
        return hold(robot, name, pts[0], 0.0, carrying, azimuth[1] if azimuth else None)
    prof = profiles.trapezoid(total, v_max, a_max)
    f, _ = _polyline_fn(pts, prof)
    az = None
    if azimuth is not None:
        a0 = float(azimuth[0])
        da = (float(azimuth[1]) - a0 + np.pi) % (2 * np.pi) - np.pi

        def az(t):
            s, _ = prof.at(t)
            return a0 + da * np.asarray(s) / prof.distance
    return Motion(robot, name, prof.duration, f, az, carrying, True)


def _const(v: float | None):
    return None if v is None else (lambda t: np.full(np.shape(t), float(v)))


def line_motion(robot: str, name: str, start, direction, prof: Profile, carrying: str | None = None,
                azimuth: float | None = None) -> Motion:
    """Travel along a straight line from start in unit direction with the arclength law prof."""
    start = np.asarray(start, dtype=float)
    direction = np.asarray(direction, dtype=float)

    def f(t):
        s, _ = prof.at(t)
        return start + np.asarray(s)[..., None] * direction

    return Motion(robot, name, prof.duration, f, _const(azimuth), carrying, prof.distance > 0)


def hold(robot: str, name: str, point, duration: float, carrying: str | None = None,
         azimuth: float | None = None) -> Motion:
    """Standing still at point for duration [s] (dispensing, gripping, tip work)."""
    p = np.asarray(point, dtype=float)
    return Motion(robot, name, float(max(duration, 0.0)), lambda t: np.broadcast_to(p, np.shape(t) + (3,)).copy(),
                  _const(azimuth), carrying, False)


def turn_motion(name: str, point, angle: float, speed: float, azimuth: float,
                carrying: str | None = "tube") -> Motion:
    """The photograph: turn the tube about its axis by +angle, back through 0 to -angle, and back to azimuth."""
    p = np.asarray(point, dtype=float)
    t_q = angle / speed
    dur = 4.0 * t_q

    def turn(t):
        t = np.asarray(t, dtype=float)
        return azimuth + np.interp(t, [0.0, t_q, 3 * t_q, dur], [0.0, angle, -angle, 0.0])

    return Motion("aubo", name, dur, lambda t: np.broadcast_to(p, np.shape(t) + (3,)).copy(), turn, carrying,
                  angle > 0)


def arc_points(a, b, centre_xy, n: int = 40) -> np.ndarray:
    """Points from a to b interpolated in cylindrical coordinates (r, φ, z) about a vertical axis through
    centre_xy, through the front (φ in (-π, π], never across ±π): the path a serial arm sweeps by turning its
    shoulder."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    c = np.asarray(centre_xy, dtype=float)[:2]
    ra, rb = np.linalg.norm(a[:2] - c), np.linalg.norm(b[:2] - c)
    pa, pb = np.arctan2(*(a[:2] - c)[::-1]), np.arctan2(*(b[:2] - c)[::-1])
    dphi = pb - pa        # never across φ = ±π: the AUBO's shoulder (±175°) cannot turn behind its base
    u = np.linspace(0.0, 1.0, n)
    r = ra + (rb - ra) * u
    phi = pa + dphi * u
    z = a[2] + (b[2] - a[2]) * u
    return np.stack([c[0] + r * np.cos(phi), c[1] + r * np.sin(phi), z], axis=1)


def route(points, centre_xy, n: int = 40) -> np.ndarray:
    """A polyline through the given way points, each leg an arc about centre_xy (see arc_points)."""
    pts = [np.asarray(p, dtype=float) for p in points]
    out = [pts[0][None, :]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        horiz = np.linalg.norm(b[:2] - a[:2])
        if horiz < 1e-6:
            out.append(np.stack([a, b])[1:])
        else:
            out.append(arc_points(a, b, centre_xy, n)[1:])
    return np.concatenate(out, axis=0)


def track_motion(name: str, tube, t_offset: float, xy_offset, z_prof: Profile, z_start: float,
                 z_dir: np.ndarray | float) -> Motion:
    """The delta's tip following the tube: xy = tube mouth at (t + t_offset) [+ xy_offset], z = z_start + law.

    tube is the AUBO's Motion on the interaction line, t_offset the delta's start in the AUBO motion's time;
    z_prof is a signed vertical schedule given by pieces (see intake_schedule).
    """
    off = np.asarray(xy_offset, dtype=float)

    def f(t):
        t = np.asarray(t, dtype=float)
        mouth = tube.point(t + t_offset)
        z = np.asarray(z_prof(t), dtype=float)
        out = np.array(mouth, dtype=float, copy=True)
        out[..., 0] += off[0]
        out[..., 1] += off[1]
        out[..., 2] = z
        return out

    return Motion("delta", name, float(z_prof.duration), f, None, None, True)


class VerticalSchedule:
    """Tip height z(t) [m] through pieces (z_from, z_to, speed): descend, aspirate, withdraw (Section 6)."""

    def __init__(self, pieces: list[tuple[float, float, float]]):
        self.pieces = []
        t = 0.0
        for z0, z1, v in pieces:
            dur = abs(z1 - z0) / v if v > 0 else 0.0
            self.pieces.append((t, dur, z0, z1))
            t += dur
        self.duration = t

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        ts = [p[0] for p in self.pieces] + [self.duration]
        zs = [p[2] for p in self.pieces] + [self.pieces[-1][3] if self.pieces else 0.0]
        return np.interp(t, ts, zs)

    def time_of_piece(self, i: int) -> float:
        """Start time [s] of piece i (len(pieces) = the end)."""
        return self.pieces[i][0] if i < len(self.pieces) else self.duration


def chain(name: str, *parts: Motion) -> Motion:
    """Motions of one robot one after another as a single motion (one trajectory, one completion)."""
    if not parts:
        raise ValueError("chain needs at least one motion")
    robot = parts[0].robot
    if any(m.robot != robot for m in parts):
        raise ValueError("a chain belongs to one robot")
    ends = np.cumsum([m.duration for m in parts])
    starts = ends - np.array([m.duration for m in parts])

    def pick(t):
        t = np.asarray(t, dtype=float)
        return np.clip(np.searchsorted(ends, t, side="left"), 0, len(parts) - 1)

    def f(t):
        t = np.asarray(t, dtype=float)
        k = pick(t)
        out = np.empty(np.shape(t) + (3,))
        for i, m in enumerate(parts):
            sel = k == i
            if np.any(sel):
                out[sel] = m.point(t[sel] - starts[i])
        return out

    def tr(t):
        t = np.asarray(t, dtype=float)
        k = pick(t)
        out = np.empty(np.shape(t))
        for i, m in enumerate(parts):
            sel = k == i
            if np.any(sel):
                out[sel] = m.turn(t[sel] - starts[i])
        return out

    known = [m.moving for m in parts if m.duration > 0]
    moving = True if any(known) else (False if all(k is False for k in known) else None)
    return Motion(robot, name, float(ends[-1]), f, tr, parts[-1].carrying, moving)
