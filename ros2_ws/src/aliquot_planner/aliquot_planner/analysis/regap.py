"""An independent re-analysis of a bag's least gap between the robots, to check the monitor's and the report's.

Written apart from cell/pairing.py, cell/contact.py and analysis/leastgap.py on purpose: the bag is read
with mcap + mcap-ros2-support (not rosbags), the Scenario JSON with json (not aliquot_msgs_py), each robot's
joints are interpolated joint by joint with numpy.interp on the merged stamps, the capsule distances are found
by golden-section search of the point-to-segment distance (not the closed form), and the meeting rule is
re-coded from its statement (cell/contact.py's docstring). Only the forward kinematics and the link and
payload placement are the project's (kinematics/*, tested against their references on their own).
Times are ROS times [s], lengths [m].
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl

_PHI = (math.sqrt(5.0) - 1.0) / 2.0
DELTA_NAMES = ("theta1", "theta2", "theta3")


@dataclass
class Recheck:
    """The independent figures: least link gap outside the meeting [m], where and when, least bore clearance,
    instants evaluated and left out (a robot's samples more than max_gap_s apart)."""

    min_gap_m: float
    t_s: float
    delta_link: str
    aubo_link: str
    min_bore_m: float
    evaluated: int
    left_out: int


def read(bag: Path | str) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], list[tuple[float, str]]]:
    """Both robots' (stamps, joints) by header stamp, and the (stamp, aubo_carrying) of every Scenario."""
    files = sorted(Path(bag).glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"{bag}: no .mcap file")
    rows = {"delta": [], "aubo": []}
    carrying: list[tuple[float, str]] = []
    want = {"/aliquot/delta/joint_states": ("delta", DELTA_NAMES),
            "/aliquot/aubo/joint_states": ("aubo", ak.JOINT_NAMES)}
    for f in files:
        with f.open("rb") as fh:
            for _s, ch, _m, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                if ch.topic in want:
                    robot, jn = want[ch.topic]
                    names = list(msg.name)
                    if not all(n in names for n in jn):
                        continue
                    t = msg.header.stamp.sec + msg.header.stamp.nanosec / 1e9
                    q = [msg.position[names.index(n)] for n in jn]
                    if t > 0 and all(math.isfinite(x) for x in q):
                        rows[robot].append((t, q))
                elif ch.topic == "/aliquot/scenario":
                    try:
                        d = json.loads(msg.data)
                    except ValueError:
                        continue
                    if isinstance(d, dict) and isinstance(d.get("stamp_s"), (int, float)):
                        carrying.append((float(d["stamp_s"]), d.get("aubo_carrying") or "none"))
    out = {}
    for r, n in (("delta", 3), ("aubo", 6)):
        rows[r].sort(key=lambda x: x[0])
        t = np.array([x[0] for x in rows[r]], float)
        q = np.array([x[1] for x in rows[r]], float).reshape(-1, n)
        keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
        out[r] = (t[keep], q[keep])
    carrying.sort(key=lambda x: x[0])
    return out, carrying


def _point_segment(p, a, b):
    """Distance from points p to segments ab (..., 3)."""
    ab = b - a
    L2 = np.sum(ab * ab, -1)
    s = np.clip(np.sum((p - a) * ab, -1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(a + s[..., None] * ab - p, axis=-1)


def capsule_axis_distance(a0, a1, b0, b1, iterations: int = 60) -> np.ndarray:
    """Least distance between segments a0a1 and b0b1 (..., 3) by golden-section search along the first (the
    distance from a point moving along one segment to the other segment is convex)."""
    shape = np.broadcast_shapes(a0.shape, a1.shape, b0.shape, b1.shape)[:-1]

    def f(s):
        return _point_segment(a0 + s[..., None] * (a1 - a0), b0, b1)

    lo, hi = np.zeros(shape), np.ones(shape)
    c, d = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        left = fc < fd                       # the minimum lies in [lo, d]
        lo, hi = np.where(left, lo, c), np.where(left, d, hi)
        new = np.where(left, hi - _PHI * (hi - lo), lo + _PHI * (hi - lo))
        fnew = f(new)
        c, fc, d, fd = (np.where(left, new, d), np.where(left, fnew, fd),
                        np.where(left, c, new), np.where(left, fc, fnew))
    ends = np.minimum(f(np.zeros(shape)), f(np.ones(shape)))
    return np.minimum(np.minimum(fc, fd), ends)


def recheck(bag: Path | str, cell: CellConfig, base, min_separation_m: float, max_gap_s: float,
            chunk: int = 2048) -> Recheck:
    """The least gap of a bag, computed independently (see the module docstring)."""
    series, carrying = read(bag)
    (td, qd), (ta, qa) = series["delta"], series["aubo"]
    if len(td) < 1 or len(ta) < 1:
        return Recheck(math.nan, math.nan, "", "", math.nan, 0, 0)
    t = np.unique(np.concatenate([td, ta]))
    t = t[(t >= max(td[0], ta[0])) & (t <= min(td[-1], ta[-1]))]

    def bracket_ok(ts, tt):
        i = np.searchsorted(ts, tt, side="left")
        at = (i < len(ts)) & (ts[np.minimum(i, len(ts) - 1)] == tt)
        span = ts[np.minimum(i, len(ts) - 1)] - ts[np.maximum(i - 1, 0)]
        return at | (span <= max_gap_s)

    ok = bracket_ok(td, t) & bracket_ok(ta, t)
    left_out = int(np.count_nonzero(~ok))
    t = t[ok]
    QD = np.stack([np.interp(t, td, qd[:, j]) for j in range(3)], axis=1)
    QA = np.stack([np.interp(t, ta, qa[:, j]) for j in range(6)], axis=1)
    stamps = np.array([c[0] for c in carrying])
    which = np.searchsorted(stamps, t, side="right") - 1 if len(stamps) else np.full(len(t), -1)
    carry = np.array(["none" if k < 0 else carrying[k][1] for k in which], dtype=object)
    pg = cell.aubo.payload
    r_tool = cell.delta.link_radius["tool"]
    corridor = r_tool + pg.tube_radius_m + min_separation_m
    best = (math.inf, math.nan, "", "")
    best_bore = math.inf
    for kind in ("none", "tube", "rack"):
        idx = np.nonzero(carry == kind)[0]
        for k in range(0, len(idx), chunk):
            rows = idx[k:k + chunk]
            p, assembled = dk.fk(QD[rows], cell.delta)
            rows, p = rows[assembled], p[assembled]
            if len(rows) == 0:
                continue
            sd, rd = dk.link_segments(QD[rows], p, cell.delta)
            sa, ra, an = pl.all_segments(QA[rows], cell.aubo, np.asarray(base, float), kind)
            d = capsule_axis_distance(sd[:, :, None, 0], sd[:, :, None, 1], sa[:, None, :, 0], sa[:, None, :, 1])
            gap = d - rd[None, :, None] - ra[None, None, :]
            if kind == "tube":
                tip = p - np.array([0.0, 0.0, cell.delta.tool_length])
                mouth, u = pl.tube_mouth_axis(QA[rows], cell.aubo, np.asarray(base, float))
                v = tip - mouth
                along = np.einsum("ij,ij->i", v, u)          # > 0 above the mouth
                radial = np.linalg.norm(v - along[:, None] * u, axis=1)
                depth = -along
                in_bore = (depth >= 0) & (depth <= pg.tube_length_m) & (radial <= pg.tube_bore_radius_m)
                approach = (along > 0) & (along <= corridor) & (radial <= corridor)
                meet = in_bore | approach
                exempt_d = [i for i, kd in enumerate(dk.LINK_KIND) if kd in ("tool", "platform")]
                exempt_a = [an.index("tube"), an.index("gripper")]
                for i in exempt_d:
                    for j in exempt_a:
                        gap[meet, i, j] = np.inf
                if np.any(in_bore):
                    bore = np.minimum(pg.tube_bore_radius_m - radial, pg.tube_length_m - depth)[in_bore]
                    best_bore = min(best_bore, float(bore.min()))
            flat = gap.reshape(len(rows), -1)
            m = int(np.argmin(flat))
            r, c = divmod(m, flat.shape[1])
            if flat[r, c] < best[0]:
                i, j = divmod(c, gap.shape[2])
                best = (float(flat[r, c]), float(t[rows[r]]), dk.LINK_NAMES[i], an[j])
    return Recheck(best[0], best[1], best[2], best[3], best_bore, len(t), left_out)
