"""Stamp pairing of both robots' joint states (aliquot_planner.cell.pairing): by stamp, never by arrival."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.cell import pairing

N = {"delta": 3, "aubo": 6}


def _series(draw_stamps, robot, f):
    t = np.asarray(sorted(set(draw_stamps)), dtype=float)
    return t, f(t)[:, : N[robot]]


def _linear(t):
    t = np.asarray(t, float)
    return np.stack([0.3 * t + k * 0.1 for k in range(6)], axis=1)


stamps = st.lists(st.floats(0.0, 5.0, allow_nan=False), min_size=2, max_size=60, unique=True)


@settings(max_examples=60, deadline=None)
@given(ta=stamps, tb=stamps, gap=st.floats(0.05, 2.0))
def test_linear_motion_is_interpolated_exactly_and_coverage_is_the_bracketing_gap(ta, tb, gap):
    series = {"delta": _series(ta, "delta", _linear), "aubo": _series(tb, "aubo", _linear)}
    p = pairing.pair(series, gap)
    lo = max(series["delta"][0][0], series["aubo"][0][0])
    hi = min(series["delta"][0][-1], series["aubo"][0][-1])
    want = np.union1d(series["delta"][0], series["aubo"][0])
    assert np.array_equal(p.t, want[(want >= lo) & (want <= hi)])
    for r in pairing.ROBOTS:
        assert np.allclose(p.q[r], _linear(p.t)[:, : N[r]], atol=1e-9)
        ts = series[r][0]
        for t, g in zip(p.t, p.gap_s[r], strict=True):
            if t in ts:
                assert g == 0.0
            else:
                j = np.searchsorted(ts, t) - 1
                assert g == pytest.approx(ts[j + 1] - ts[j])
    assert np.array_equal(p.covered, (p.gap_s["delta"] <= gap) & (p.gap_s["aubo"] <= gap))


@settings(max_examples=60, deadline=None)
@given(ta=stamps, tb=stamps, order=st.lists(st.booleans(), min_size=120, max_size=120),
       late=st.floats(0.0, 0.5))
def test_online_pairing_equals_the_offline_one_whatever_the_arrival_order(ta, tb, order, late):
    """Samples delivered interleaved in any order between the robots (each robot's own in stamp order), one robot
    up to `late` s behind: the same instants and joints as pairing the whole series at once."""
    series = {"delta": _series(ta, "delta", lambda t: np.sin(_linear(t))),
              "aubo": _series(tb, "aubo", lambda t: np.cos(_linear(t)))}
    offline = pairing.pair(series, 0.3)
    # arrival: the aubo's samples arrive `late` s after their stamps, the delta's at their stamps; which robot
    # goes first on equal arrival times is drawn (`order`), each robot's own samples stay in stamp order
    arrivals = [(t, 0, "delta", i) for i, t in enumerate(series["delta"][0])]
    arrivals += [(t + late, 1, "aubo", i) for i, t in enumerate(series["aubo"][0])]
    arrivals.sort(key=lambda a: (a[0], order[int(a[0] * 1000) % len(order)] ^ (a[1] == 1), a[3]))
    pr = pairing.StampPairer(dict(N), 0.3)
    got_t, got_q = [], {r: [] for r in pairing.ROBOTS}
    for _arr, _k, robot, i in arrivals:
        out = pr.add(robot, series[robot][0][i], series[robot][1][i])
        if out is not None:
            got_t.append(out.t)
            for r in pairing.ROBOTS:
                got_q[r].append(out.q[r])
    assert pr.late == 0
    t = np.concatenate(got_t) if got_t else np.zeros(0)
    assert np.array_equal(t, offline.t)
    for r in pairing.ROBOTS:
        q = np.concatenate(got_q[r]) if got_q[r] else np.zeros((0, N[r]))
        assert np.allclose(q, offline.q[r], atol=1e-12)


def test_gaps_beyond_the_bound_are_uncovered_and_reported():
    ta = np.array([0.0, 0.02, 0.04, 0.76, 0.78])          # the delta silent for 0.72 s
    tb = np.arange(0.0, 0.8, 0.05)
    series = {"delta": (ta, np.zeros((5, 3))), "aubo": (tb, np.zeros((len(tb), 6)))}
    p = pairing.pair(series, 0.1)
    inside = (p.t > 0.04) & (p.t < 0.76)
    assert inside.any() and not p.covered[inside].any() and p.covered[~inside].all()
    assert pairing.uncovered_intervals(ta, 0.1) == [(0.04, 0.76)]
    pr = pairing.StampPairer(dict(N), 0.1)
    for t in tb:
        pr.add("aubo", t, np.zeros(6))
    for t in ta:
        pr.add("delta", t, np.zeros(3))
    assert pr.gaps == [("delta", 0.04, 0.76)]


def test_bad_and_late_samples_are_counted_not_used():
    pr = pairing.StampPairer(dict(N), 0.1)
    assert pr.add("delta", 1.0, [np.nan, 0, 0]) is None and pr.bad == 1
    assert pr.add("aubo", 1.0, np.zeros(5)) is None and pr.bad == 2
    assert pr.add("delta", 1.0, np.zeros(3)) is None                     # nothing of the aubo's yet
    assert pr.add("aubo", 1.05, np.zeros(6)) is None                      # 1.0 is before the aubo's first
    out = pr.add("delta", 1.1, np.zeros(3))
    assert out is not None and list(out.t) == [1.05]
    assert pr.add("aubo", 1.02, np.zeros(6)) is None and pr.late == 1      # before what was evaluated
    with pytest.raises(ValueError):
        pairing.StampPairer(dict(N), 0.0)
    with pytest.raises(ValueError):
        pairing.pair({"delta": (np.zeros(1), np.zeros((1, 3))), "aubo": (np.zeros(1), np.zeros((1, 6)))}, -1.0)


def test_clean_orders_by_stamp_and_drops_duplicates_and_non_finite():
    t, q = pairing.clean([2.0, 1.0, 1.0, np.nan, 3.0], [[2] * 3, [1] * 3, [9] * 3, [0] * 3, [np.inf, 0, 0]], 3)
    assert list(t) == [1.0, 2.0] and q[0, 0] == 1 and q[1, 0] == 2
