"""Pairing of two robots' joint-state samples by their header stamps (never by arrival). Pure numpy.

The instants evaluated are every stamp of either robot inside the span both cover; at each, each robot's
joints are interpolated linearly between its two samples that bracket the instant (a sample at the instant is
used as it is). An instant is *covered* only when, for both robots, the bracketing samples are at most
`max_gap_s` apart [s]; elsewhere the monitor has no measurement it may trust, and the instant is counted as
uncovered (a fault of the monitor), never silently skipped.

`pair` does it for whole series (the bag report); `StampPairer` does the same incrementally as samples arrive
(the node) and gives the same instants and joints: it evaluates up to the older of the two robots' latest
stamps, so a robot whose states arrive late only delays the evaluation. A sample that arrives stamped at or
before instants already evaluated cannot be used and is counted (`late`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ROBOTS = ("delta", "aubo")


@dataclass
class Paired:
    """Instants t (M,) [s], both robots' joints there (M, n), coverage (M,) and each robot's bracketing gap
    (M,) [s] (0 at its own sample)."""

    t: np.ndarray
    q: dict[str, np.ndarray]
    covered: np.ndarray
    gap_s: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.t)


def clean(t, q, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples ordered by stamp, finite only, one per stamp (the first given); t (N,) [s], q (N, n)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), n)
    ok = np.isfinite(t) & np.all(np.isfinite(q), axis=1)
    t, q = t[ok], q[ok]
    order = np.argsort(t, kind="stable")
    t, q = t[order], q[order]
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = np.diff(t) > 0.0
    return t[keep], q[keep]


def interpolate(ts: np.ndarray, qs: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joints (M, n) at instants t (M,) inside [ts[0], ts[-1]], linear between the bracketing samples, and the
    bracketing gap (M,) [s] (0 where t is a sample)."""
    j = np.searchsorted(ts, t, side="right") - 1          # ts[j] <= t
    j = np.clip(j, 0, len(ts) - 1)
    exact = ts[j] == t
    k = np.minimum(j + 1, len(ts) - 1)
    span = ts[k] - ts[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(exact | (span <= 0.0), 0.0, (t - ts[j]) / span)
    q = qs[j] + w[:, None] * (qs[k] - qs[j])
    return q, np.where(exact, 0.0, span)


def pair(series: dict[str, tuple[np.ndarray, np.ndarray]], max_gap_s: float,
         after: float = -np.inf, until: float = np.inf) -> Paired:
    """Pair two robots' cleaned series {robot: (t (N,), q (N, n))} at every stamp of either in their common span
    (and in (after, until]); see the module docstring."""
    if not max_gap_s > 0.0:
        raise ValueError(f"max_gap_s must be > 0, got {max_gap_s}")
    (ta, qa), (tb, qb) = (series[r] for r in ROBOTS)
    empty = Paired(np.zeros(0), {r: np.zeros((0, series[r][1].shape[1])) for r in ROBOTS}, np.zeros(0, bool),
                   {r: np.zeros(0) for r in ROBOTS})
    if len(ta) == 0 or len(tb) == 0:
        return empty
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1], until)
    t = np.union1d(ta, tb)
    t = t[(t >= lo) & (t <= hi) & (t > after)]
    if len(t) == 0:
        return empty
    q, gap = {}, {}
    for r in ROBOTS:
        q[r], gap[r] = interpolate(*series[r], t)
    covered = (gap["delta"] <= max_gap_s) & (gap["aubo"] <= max_gap_s)
    return Paired(t, q, covered, gap)


def uncovered_intervals(ts: np.ndarray, max_gap_s: float, lo: float = -np.inf,
                        hi: float = np.inf) -> list[tuple[float, float]]:
    """The intervals (t0, t1) [s] between consecutive samples more than max_gap_s apart, clipped to [lo, hi]."""
    out = []
    if len(ts) < 2:
        return out
    d = np.diff(ts)
    for i in np.nonzero(d > max_gap_s)[0]:
        a, b = max(float(ts[i]), lo), min(float(ts[i + 1]), hi)
        if b > a:
            out.append((a, b))
    return out


@dataclass
class StampPairer:
    """Incremental `pair`: add samples as they arrive; each add returns the instants it made evaluable."""

    joints: dict[str, int]
    max_gap_s: float
    t_done: float = -np.inf
    late: int = 0
    bad: int = 0
    gaps: list[tuple[str, float, float]] = field(default_factory=list)   # (robot, t0, t1): samples too far apart
    _t: dict[str, list[float]] = field(default_factory=lambda: {r: [] for r in ROBOTS})
    _q: dict[str, list[np.ndarray]] = field(default_factory=lambda: {r: [] for r in ROBOTS})

    def __post_init__(self) -> None:
        if not self.max_gap_s > 0.0:
            raise ValueError(f"max_gap_s must be > 0, got {self.max_gap_s}")

    def latest(self, robot: str) -> float | None:
        """The newest stamp received from a robot [s], None before its first."""
        return self._t[robot][-1] if self._t[robot] else None

    def add(self, robot: str, t: float, q) -> Paired | None:
        """One sample (stamp t [s], joints q); returns the newly evaluable instants (None if none)."""
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.joints[robot],) or not (np.isfinite(t) and np.all(np.isfinite(q))):
            self.bad += 1
            return None
        ts = self._t[robot]
        if t <= self.t_done or (ts and t <= ts[-1]):
            # stamped at or before what was already evaluated (or a stamp out of order): cannot be used
            self.late += 1
            return None
        if ts and t - ts[-1] > self.max_gap_s:
            self.gaps.append((robot, ts[-1], float(t)))
        ts.append(float(t))
        self._q[robot].append(q)
        if not all(self._t[r] for r in ROBOTS):
            return None
        horizon = min(self._t[r][-1] for r in ROBOTS)
        if horizon <= self.t_done:
            return None
        series = {r: (np.asarray(self._t[r]), np.asarray(self._q[r])) for r in ROBOTS}
        out = pair(series, self.max_gap_s, after=self.t_done, until=horizon)
        self.t_done = horizon
        self._trim()
        return out if len(out) else None

    def _trim(self) -> None:
        """Keep, per robot, the last sample at or before t_done (it brackets what comes next) and all later."""
        for r in ROBOTS:
            ts = self._t[r]
            j = int(np.searchsorted(np.asarray(ts), self.t_done, side="right")) - 1
            if j > 0:
                del ts[:j]
                del self._q[r][:j]
