"""Contacts between the two robots: the spherocylinders (Fig. 8) of the delta's 13 links and the AUBO's 8
links plus what it carries (kinematics/payload.py), from measured joint positions. Pure numpy.

gap = distance between the link axes - (r_i + r_j) [m]; a contact is gap < 0. The counter counts each
contact once, from the first sample at which a pair touches until no pair touches any more.

The meeting (ClearanceModel): while the AUBO holds a tube, the dosing tip entering it is the designed
contact. The tip (the tool link's lower end, a point) is *in the meeting* while it is
- above the held tube's mouth, inside the approach corridor: within R = r_tool + r_tube + min_separation of
  the tube's axis and at most R above the mouth (at the corridor's boundary the tool's and the tube's
  capsules are at least min_separation apart, so leaving it never jumps past the separation limit), or
- inside the bore: at or below the mouth, above the bottom, within the bore radius of the axis; the tip's
  clearance there, min(bore radius - its distance from the axis, depth left to the bottom) [m], is reported
  instead of the link gaps. A tip below the mouth outside the bore is outside the meeting: its link gaps
  count, and the tool's capsule then overlaps the tube's (a contact).
In the meeting, the gaps of the tool and of the platform that carries it (the platform stays
tool_length - depth >= tool_length - tube_length above the mouth) to the tube and the gripper are not link
gaps; every other pair is.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.zones.segments import segment_distance

#: The delta's tool link, and the links exempt in the meeting (delta side, AUBO payload side).
TOOL = dk.LINK_NAMES.index("tool")
MEETING_DELTA = tuple(i for i, k in enumerate(dk.LINK_KIND) if k in ("tool", "platform"))
MEETING_PAYLOAD = ("tube", "gripper")
DEFAULT_MIN_SEPARATION_M = 0.010


def tip_in_meeting(tip, mouth, u, corridor_m: float, tube_length_m: float, bore_radius_m: float):
    """The meeting rule for dosing tips (..., 3) and held tubes (mouth (..., 3), unit axis u out of the mouth)
    [m]: (in the meeting, inside the bore, depth below the mouth [m], distance from the axis [m]). In the
    meeting: above the mouth within corridor_m of the axis and at most corridor_m above it, or inside the bore
    (at or below the mouth, above the bottom, within the bore radius). The contact monitor and the drivers'
    separation check share it, so the meeting is one thing in the whole cell."""
    rel = np.asarray(tip, float) - np.asarray(mouth, float)
    depth = -np.sum(rel * u, axis=-1)                       # below the mouth > 0 [m]
    radial = np.linalg.norm(rel + depth[..., None] * u, axis=-1)
    approach = (depth < 0.0) & (depth >= -corridor_m) & (radial <= corridor_m)
    inside = (depth >= 0.0) & (depth <= tube_length_m) & (radial <= bore_radius_m)
    return approach | inside, inside, depth, radial


def meeting_corridor(cell: CellConfig, min_separation_m: float) -> float:
    """The approach region's radius and height above the mouth [m]: at its boundary the tool's and the
    tube's capsules are at least min_separation_m apart."""
    return cell.delta.link_radius["tool"] + cell.aubo.payload.tube_radius_m + min_separation_m


def min_separation(cell: CellConfig) -> float:
    """cell.yaml safety.min_separation_m [m] (the least link clearance outside the meeting), 0.010 if absent."""
    v = float((cell.section("safety") or {}).get("min_separation_m", DEFAULT_MIN_SEPARATION_M))
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"safety.min_separation_m must be a finite number >= 0, got {v}")
    return v


@dataclass(frozen=True)
class Clearance:
    """The closest pair of links: gap [m] (negative = contact) and their names."""

    gap_m: float
    delta_link: str
    aubo_link: str


def gaps(theta: np.ndarray, q: np.ndarray, cell: CellConfig, base) -> np.ndarray:
    """Gaps (13, 8) [m] between every delta link and every AUBO link for drive angles theta (3,) [rad] and
    AUBO joints q (6,) [rad], the AUBO base at base (3,) [m, cell]. NaN when the delta pose cannot be assembled."""
    theta = np.asarray(theta, dtype=float)
    q = np.asarray(q, dtype=float)
    if theta.shape != (3,) or q.shape != (6,) or not (np.all(np.isfinite(theta)) and np.all(np.isfinite(q))):
        raise ValueError(f"need 3 finite delta angles and 6 finite AUBO angles, got {theta.shape}, {q.shape}")
    p, ok = dk.fk(theta, cell.delta)
    if not bool(ok):
        return np.full((len(dk.LINK_NAMES), len(ak.LINK_NAMES)), np.nan)
    seg_d, r_d = dk.link_segments(theta, p, cell.delta)
    seg_a, r_a = ak.link_segments(q, cell.aubo, np.asarray(base, dtype=float))
    dist = segment_distance(seg_d[:, None, 0], seg_d[:, None, 1], seg_a[None, :, 0], seg_a[None, :, 1])
    return dist - (r_d[:, None] + r_a[None, :])


def closest(theta, q, cell: CellConfig, base) -> Clearance:
    """The closest pair of links and their gap (gap = nan when the delta pose is not assemblable)."""
    g = gaps(theta, q, cell, base)
    if np.all(np.isnan(g)):
        return Clearance(math.nan, "", "")
    i, j = np.unravel_index(np.nanargmin(g), g.shape)
    return Clearance(float(g[i, j]), dk.LINK_NAMES[i], ak.LINK_NAMES[j])


@dataclass
class ContactCounter:
    """Counts contact episodes and keeps the smallest gap seen [m] and where."""

    count: int = 0
    samples: int = 0
    in_contact: bool = False
    min_gap_m: float = math.inf
    min_at: Clearance | None = None
    episodes: list[Clearance] = field(default_factory=list)

    def update(self, c: Clearance) -> bool:
        """Feed one sample; True when a new contact episode starts with it."""
        if math.isnan(c.gap_m):
            return False
        self.samples += 1
        if c.gap_m < self.min_gap_m:
            self.min_gap_m, self.min_at = c.gap_m, c
        touching = c.gap_m < 0.0
        new = touching and not self.in_contact
        if new:
            self.count += 1
            self.episodes.append(c)
        self.in_contact = touching
        return new


def carrying_key(carrying: str | None) -> str:
    """'none', 'tube' or 'rack' for a Scenario's aubo_carrying (None = the gripper alone)."""
    return "none" if carrying in (None, "none") else str(carrying)


@dataclass
class Evaluation:
    """Clearances at N instants for one payload: link gaps (N, 13, K) [m] with the meeting pairs set to +inf
    while the tip is in the corridor, the AUBO's K link names, meeting (N,) and bore clearance (N,) [m] (nan
    where the tip is not at or below the held tube's mouth inside the corridor); NaN rows: delta pose not
    assemblable."""

    gaps: np.ndarray
    aubo_links: tuple[str, ...]
    meeting: np.ndarray
    bore_m: np.ndarray

    @property
    def least(self) -> np.ndarray:
        """Least link gap (N,) [m] (nan where the delta pose is not assemblable)."""
        flat = self.gaps.reshape(len(self.gaps), -1)
        with np.errstate(invalid="ignore"):
            out = np.min(np.where(np.isnan(flat), np.inf, flat), axis=1)
        return np.where(np.all(np.isnan(flat), axis=1), np.nan, out)

    def least_pair(self, i: int) -> tuple[str, str]:
        """(delta link, AUBO link) of the least gap at instant i."""
        g = np.where(np.isnan(self.gaps[i]), np.inf, self.gaps[i])
        a, b = np.unravel_index(int(np.argmin(g)), g.shape)
        return dk.LINK_NAMES[a], self.aubo_links[b]


class ClearanceModel:
    """Both robots' links, the AUBO's payload and the meeting rule, for a cell and an AUBO base O [m, cell]."""

    def __init__(self, cell: CellConfig, base, min_separation_m: float | None = None):
        self.cell = cell
        self.base = np.asarray(base, dtype=float).reshape(3)
        if not np.all(np.isfinite(self.base)):
            raise ValueError(f"AUBO base must be finite, got {self.base}")
        self.min_separation_m = min_separation(cell) if min_separation_m is None else float(min_separation_m)
        self.corridor_m = meeting_corridor(cell, self.min_separation_m)

    def evaluate(self, theta, q, carrying: str | None) -> Evaluation:
        """Clearances for drive angles theta (N, 3) [rad] and AUBO joints q (N, 6) [rad] with a payload."""
        theta = np.asarray(theta, dtype=float).reshape(-1, 3)
        q = np.asarray(q, dtype=float).reshape(-1, 6)
        if len(theta) != len(q) or not (np.all(np.isfinite(theta)) and np.all(np.isfinite(q))):
            raise ValueError(f"need N x 3 finite delta angles and N x 6 finite AUBO angles, got "
                             f"{theta.shape}, {q.shape}")
        key = carrying_key(carrying)
        n = len(theta)
        p, ok = dk.fk(theta, self.cell.delta)
        p = np.where(ok[:, None], p, 0.0)
        seg_d, r_d = dk.link_segments(theta, p, self.cell.delta)
        seg_a, r_a, names = pl.all_segments(q, self.cell.aubo, self.base, key)
        dist = segment_distance(seg_d[:, :, None, 0], seg_d[:, :, None, 1], seg_a[:, None, :, 0], seg_a[:, None, :, 1])
        gaps = dist - (r_d[:, None] + r_a[None, :])
        meeting = np.zeros(n, dtype=bool)
        bore = np.full(n, np.nan)
        if key == "tube":
            pg = self.cell.aubo.payload
            tip = seg_d[:, TOOL, 1]
            mouth, u = pl.tube_mouth_axis(q, self.cell.aubo, self.base)
            meeting, inside, depth, radial = tip_in_meeting(tip, mouth, u, self.corridor_m, pg.tube_length_m,
                                                            pg.tube_bore_radius_m)
            bore = np.where(inside, np.minimum(pg.tube_bore_radius_m - radial, pg.tube_length_m - depth), np.nan)
            for name in MEETING_PAYLOAD:
                j = names.index(name)
                for i in MEETING_DELTA:
                    gaps[:, i, j] = np.where(meeting, np.inf, gaps[:, i, j])
        gaps[~ok] = np.nan
        return Evaluation(gaps, names, meeting & ok, np.where(ok, bore, np.nan))
