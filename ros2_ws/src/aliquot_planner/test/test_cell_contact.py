"""Robot-robot contact geometry (aliquot_planner.cell.contact) against brute force, and the episode counter."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from aliquot_planner.cell import contact
from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk

CELL = load_cell_config()
BASE = np.array([-0.307, 0.0, -1.08])


def _brute_gap(theta, q):
    p, _ = dk.fk(theta, CELL.delta)
    sd, rd = dk.link_segments(theta, p, CELL.delta)
    sa, ra = ak.link_segments(q, CELL.aubo, BASE)
    u = np.linspace(0.0, 1.0, 121)
    best = np.inf
    for i in range(len(rd)):
        pd = sd[i, 0] + u[:, None] * (sd[i, 1] - sd[i, 0])
        for j in range(len(ra)):
            pa = sa[j, 0] + u[:, None] * (sa[j, 1] - sa[j, 0])
            d = np.min(np.linalg.norm(pd[:, None, :] - pa[None, :, :], axis=-1))
            best = min(best, d - rd[i] - ra[j])
    return best


@settings(max_examples=15, deadline=None)
@given(tip=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-1.05, -0.8)),
       q=st.lists(st.floats(-2.5, 2.5), min_size=6, max_size=6))
def test_gap_matches_dense_sampling(tip, q):
    th, ok = dk.ik(np.array(tip) + [0, 0, CELL.delta.tool_length], CELL.delta)
    if not ok:
        return
    c = contact.closest(th, np.array(q), CELL, BASE)
    brute = _brute_gap(th, np.array(q))
    # sampling can only overestimate the true distance (by at most half a sample step per segment)
    assert c.gap_m <= brute + 1e-9
    assert brute - c.gap_m < 0.02


def test_touching_links_are_a_contact_and_far_ones_are_not():
    th, _ = dk.ik(np.array([0.0, 0.0, -0.8]), CELL.delta)
    # AUBO base right under the delta's tool, arm pointing up: the tool tip sits inside the AUBO's links
    under = np.array([0.0, 0.0, -1.2])
    q_up = np.array([0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0])
    assert contact.closest(th, q_up, CELL, under).gap_m < 0
    far = np.array([3.0, 3.0, -1.08])
    assert contact.closest(th, q_up, CELL, far).gap_m > 1.0


def test_counter_counts_episodes_once():
    c = contact.ContactCounter()
    seq = [0.05, 0.01, -0.002, -0.01, 0.003, 0.02, -0.001, 0.04]
    starts = [c.update(contact.Clearance(g, "tool", "flange")) for g in seq]
    assert c.count == 2 and starts.count(True) == 2
    assert c.min_gap_m == -0.01 and c.samples == len(seq)
    assert not c.update(contact.Clearance(math.nan, "", ""))
    assert c.samples == len(seq)


def test_bad_joint_input_is_refused():
    import pytest

    with pytest.raises(ValueError):
        contact.gaps(np.array([np.nan, 0, 0]), np.zeros(6), CELL, BASE)
    with pytest.raises(ValueError):
        contact.gaps(np.zeros(3), np.zeros(5), CELL, BASE)


# ----------------------------------------------------------------------- payload and meeting (ClearanceModel)
from aliquot_planner.cell.params import CycleParams  # noqa: E402
from aliquot_planner.kinematics import payload as pl  # noqa: E402

PARAMS = CycleParams(aubo_base_m=tuple(BASE), gripper_offset_m=CELL.aubo.payload.gripper_length_m,
                     grip_below_mouth_m=CELL.aubo.payload.grip_below_mouth_m)
MOUTH = np.array([0.05, 0.25, -0.85])
MODEL = contact.ClearanceModel(CELL, BASE, 0.010)


def _holding_tube(mouth=MOUTH):
    """AUBO joints holding a tube with its mouth at `mouth` (flange normal horizontal: the tube vertical)."""
    from aliquot_planner.cell import joints

    return joints.aubo_joints(np.asarray(mouth, float)[None, :], np.zeros(1), CELL, PARAMS, None)[0]


def _theta_for_tip(tip):
    th, ok = dk.ik(np.asarray(tip, float) + [0.0, 0.0, CELL.delta.tool_length], CELL.delta)
    assert bool(ok)
    return th


Q_TUBE = _holding_tube()
M_TUBE = pl.tube_mouth_axis(Q_TUBE, CELL.aubo, BASE)[0]     # the mouth where the IK put it (within 0.2 mm)


def _brute_payload_gap(theta, q, carrying):
    p, _ = dk.fk(theta, CELL.delta)
    sd, rd = dk.link_segments(theta, p, CELL.delta)
    sa, ra, _ = pl.all_segments(q, CELL.aubo, BASE, carrying)
    u = np.linspace(0.0, 1.0, 161)
    pd = sd[:, None, 0] + u[None, :, None] * (sd[:, None, 1] - sd[:, None, 0])      # (13, S, 3)
    pa = sa[:, None, 0] + u[None, :, None] * (sa[:, None, 1] - sa[:, None, 0])      # (K, S, 3)
    d = np.linalg.norm(pd[:, None, :, None] - pa[None, :, None, :], axis=-1).min(axis=(2, 3))
    return d - rd[:, None] - ra[None, :]


def test_mouth_of_the_held_tube_is_where_the_ik_put_it():
    m, u = pl.tube_mouth_axis(Q_TUBE, CELL.aubo, BASE)
    assert np.allclose(m, MOUTH, atol=3e-4) and np.allclose(u, [0, 0, 1], atol=3e-4)   # the IK tol_m, 0.2 mm


@settings(max_examples=12, deadline=None)
@given(off=st.tuples(st.floats(-0.25, 0.25), st.floats(-0.25, 0.25), st.floats(-0.12, 0.15)),
       carrying=st.sampled_from(["none", "tube", "rack"]))
def test_payload_gaps_match_dense_sampling(off, carrying):
    th, ok = dk.ik(MOUTH + np.array(off) + [0.0, 0.0, CELL.delta.tool_length], CELL.delta)
    assume(bool(ok))
    ev = MODEL.evaluate(th[None], Q_TUBE[None], carrying)
    brute = _brute_payload_gap(th, Q_TUBE, carrying)
    g = ev.gaps[0]
    fin = np.isfinite(g)
    assert np.all(g[fin] <= brute[fin] + 1e-9) and np.all(brute[fin] - g[fin] < 0.01)
    if not ev.meeting[0]:
        assert fin.all()
    # the arm's 8 links are the old model's gaps
    assert np.allclose(g[:, :8], contact.gaps(th, Q_TUBE, CELL, BASE))


def test_tip_in_the_bore_is_the_meeting_and_its_wall_clearance_is_reported():
    pg = CELL.aubo.payload
    for depth, radial in ((0.0005, 0.0), (0.03, 0.002), (0.06, 0.005), (0.099, 0.0)):   # 0.5 mm: inside, not on the mouth plane
        th = _theta_for_tip(M_TUBE + [radial, 0.0, -depth])
        ev = MODEL.evaluate(th[None], Q_TUBE[None], "tube")
        assert ev.meeting[0]
        want = min(pg.tube_bore_radius_m - radial, pg.tube_length_m - depth)
        assert ev.bore_m[0] == pytest.approx(want, abs=1e-5)   # the IK tilts the tube axis <= 1e-4 rad
        tool = dk.LINK_NAMES.index("tool")
        for name in ("tube", "gripper"):
            assert np.isinf(ev.gaps[0, tool, ev.aubo_links.index(name)])
        assert np.isfinite(ev.least[0])
    # the same tip beside the bore (through the wall) is a contact of the tool with the tube
    th = _theta_for_tip(MOUTH + [0.012, 0.0, -0.03])
    ev = MODEL.evaluate(th[None], Q_TUBE[None], "tube")
    assert not ev.meeting[0] and np.isnan(ev.bore_m[0]) and ev.least[0] < -0.03
    assert ev.least_pair(0)[0] == "tool" and ev.least_pair(0)[1] in ("tube", "gripper")
    # without a tube in the gripper there is no meeting: the tip there touches the gripper
    ev = MODEL.evaluate(_theta_for_tip(MOUTH + [0.0, 0.0, -0.05])[None], Q_TUBE[None], "none")
    assert not ev.meeting[0] and ev.least[0] < 0


@settings(max_examples=25, deadline=None)
@given(h=st.floats(0.0, 1.0), ang=st.floats(0.0, 2 * math.pi), side=st.booleans())
def test_leaving_the_approach_corridor_never_jumps_past_the_separation_limit(h, ang, side):
    """On the corridor's boundary above the mouth (its side or its top) the tool is at least min_separation from
    the tube: the exemption ends where the link gap is already above the limit."""
    R = MODEL.corridor_m
    if side:
        off = np.array([R * math.cos(ang), R * math.sin(ang), h * R])
    else:
        off = np.array([h * R * math.cos(ang), h * R * math.sin(ang), R])
    th = _theta_for_tip(M_TUBE + off * (1 + 1e-3))          # just outside
    ev = MODEL.evaluate(th[None], Q_TUBE[None], "tube")
    assert not ev.meeting[0]
    tube = ev.aubo_links.index("tube")
    assert ev.gaps[0, dk.LINK_NAMES.index("tool"), tube] >= MODEL.min_separation_m - 1e-6


def test_model_refuses_bad_input():
    with pytest.raises(ValueError):
        MODEL.evaluate(np.array([[np.nan, 0, 0]]), np.zeros((1, 6)), "tube")
    with pytest.raises(ValueError):
        MODEL.evaluate(np.zeros((2, 3)), np.zeros((1, 6)), "tube")
    with pytest.raises(ValueError):
        MODEL.evaluate(np.zeros((1, 3)), np.zeros((1, 6)), "bucket")
    with pytest.raises(ValueError):
        contact.ClearanceModel(CELL, [np.nan, 0, 0])
