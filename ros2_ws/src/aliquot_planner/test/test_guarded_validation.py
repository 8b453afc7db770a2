"""The framework's trajectory validation, for the delta's 3 joints and the AUBO's 6: every malformed,
out-of-limit, stale, unstamped or jumping command is refused with its reason; what passes obeys every limit."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.guarded.validation import CommandRejected, Limits, TrajectoryCommand, validate

NOW = 1000.0
DELTA = ("theta1", "theta2", "theta3")
AUBO = ("q1", "q2", "q3", "q4", "q5", "q6")
LIMS = {
    DELTA: Limits(q_min=np.full(3, -0.698), q_max=np.full(3, 1.658), v_max=np.full(3, 3.0), max_start_jump_rad=0.05,
                  start_tolerance_rad=0.01, max_age_s=1.0, max_future_s=0.5, max_points=64, max_duration_s=120.0),
    AUBO: Limits(q_min=np.full(6, -3.054), q_max=np.full(6, 3.054), v_max=np.full(6, 1.0), max_start_jump_rad=0.35,
                 start_tolerance_rad=0.05, max_age_s=2.0, max_future_s=0.5, max_points=64, max_duration_s=600.0),
}
Q0 = {DELTA: np.full(3, 0.35), AUBO: np.array([0.0, 0.5, -1.0, 0.0, 1.5708, 0.0])}
BOTH = pytest.mark.parametrize("names", [DELTA, AUBO], ids=["delta", "aubo"])


def cmd(names, points, times, stamp=NOW, order=None):
    order = order or list(names)
    idx = [list(names).index(n) for n in order]
    return TrajectoryCommand(list(order), [[float(p[i]) for i in idx] if len(p) == len(names) else list(p)
                                           for p in points], list(times), stamp, "c")


def run(names, c, now=NOW, lim=None):
    return validate(c, Q0[names], names, lim or LIMS[names], now)


@BOTH
def test_a_good_trajectory_starts_at_the_measured_position_in_driver_order(names):
    q0 = Q0[names]
    order = list(reversed(names))
    m = run(names, cmd(names, [q0 + 0.01, q0 + 0.05], [0.1, 0.3], order=order))
    assert m.knots.shape == (3, len(names)) and np.allclose(m.knots[0], q0)
    assert np.allclose(m.knots[1:], [q0 + 0.01, q0 + 0.05]) and np.allclose(m.times_s, [0.0, 0.1, 0.3])


@BOTH
def test_a_point_at_time_zero_stands_for_the_measured_position(names):
    q0, lim = Q0[names], LIMS[names]
    m = run(names, cmd(names, [q0 + lim.start_tolerance_rad / 2, q0 + 0.05], [0.0, 0.2]))
    assert np.allclose(m.knots[0], q0) and len(m.knots) == 2
    with pytest.raises(CommandRejected, match="start_tolerance_rad"):
        run(names, cmd(names, [q0 + 1.5 * lim.start_tolerance_rad], [0.0]))


@BOTH
@pytest.mark.parametrize("make, reason", [
    (lambda n, q: cmd(n, [q + 0.01], [0.1], order=list(n[:-1])), "permutation"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1], order=list(n[:-1]) + [n[0]]), "permutation"),
    (lambda n, q: cmd(n, [], []), "no points"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1, 0.2]), "times for"),
    (lambda n, q: cmd(n, [list(q[:-1] + 0.01)], [0.1]), "positions for"),
    (lambda n, q: cmd(n, [list(q[:-1]) + [math.nan]], [0.1]), "finite"),
    (lambda n, q: cmd(n, [list(q[:-1]) + [math.inf]], [0.1]), "finite"),
    (lambda n, q: cmd(n, [q + 0.01], [math.nan]), "not finite"),
    (lambda n, q: cmd(n, [q + 0.01], [-0.1]), "negative"),
    (lambda n, q: cmd(n, [q + 0.01, q + 0.02], [0.2, 0.2]), "increase strictly"),
    (lambda n, q: cmd(n, [q + 0.01, q + 0.02], [0.2, 0.1]), "increase strictly"),
    (lambda n, q: cmd(n, [q + 0.01, q + 4.0], [0.1, 50.0]), "joint limits"),
    (lambda n, q: cmd(n, [q + 0.01, q - 4.0], [0.1, 50.0]), "joint limits"),
    (lambda n, q: cmd(n, [q + 0.4], [5.0]), "max_start_jump_rad"),
    (lambda n, q: cmd(n, [q + 0.01, q + 0.8], [0.1, 0.2]), "rad/s"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1], stamp=NOW - 5.0), "stale"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1], stamp=NOW + 5.0), "future"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1], stamp=math.nan), "not a finite time"),
    (lambda n, q: cmd(n, [q + 0.01], [0.1], stamp=0.0), "unstamped"),
    (lambda n, q: cmd(n, [q + 0.01], [700.0]), "duration"),
    (lambda n, q: cmd(n, [q + 0.0001 * k for k in range(65)], [0.1 * (k + 1) for k in range(65)]), "max_points"),
])
def test_each_bad_command_is_refused_with_its_reason(names, make, reason):
    with pytest.raises(CommandRejected, match=reason):
        run(names, make(names, Q0[names]))


@BOTH
def test_fresh_stamps_pass_and_unstamped_only_when_allowed(names):
    q0 = Q0[names]
    run(names, cmd(names, [q0 + 0.01], [0.1], stamp=NOW - 0.2))
    run(names, cmd(names, [q0 + 0.01], [0.1], stamp=0.0),
        lim=Limits(**{**LIMS[names].__dict__, "allow_unstamped": True}))


point = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.0, 2.0)), min_size=2,
                 max_size=7)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([DELTA, AUBO]), st.lists(point, min_size=0, max_size=6),
       st.lists(st.floats(allow_nan=True), min_size=0, max_size=6), st.randoms(),
       st.one_of(st.just(0.0), st.floats(NOW - 3, NOW + 3), st.floats(allow_nan=True, allow_infinity=True)))
def test_whatever_is_accepted_obeys_every_limit(names, points, times, rnd, stamp):
    order = list(names)
    rnd.shuffle(order)
    lim = LIMS[names]
    try:
        m = validate(TrajectoryCommand(order, points, times, stamp, "h"), Q0[names], names, lim, NOW)
    except CommandRejected as exc:
        assert str(exc)
        return
    k, t = m.knots, m.times_s
    assert stamp != 0.0 and -lim.max_future_s <= NOW - stamp <= lim.max_age_s
    assert np.all(np.isfinite(k)) and np.all(np.isfinite(t))
    assert np.allclose(k[0], Q0[names]) and t[0] == 0.0
    assert np.all((k >= lim.q_min) & (k <= lim.q_max))
    assert np.max(np.abs(k[1] - k[0])) <= lim.max_start_jump_rad if len(k) > 1 else True
    if len(t) > 1:
        assert np.all(np.diff(t) > 0)
        assert np.all(np.abs(np.diff(k, axis=0)) / np.diff(t)[:, None] <= lim.v_max * (1 + 1e-9))
