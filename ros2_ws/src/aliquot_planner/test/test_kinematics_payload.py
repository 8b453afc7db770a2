"""The AUBO's payload links (kinematics/payload.py): fixed to the flange, placed as the cycle and vision place the tube."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.config import ConfigError, load_cell_config, payload_from_mapping
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.vision.toolpoint import tube_mouth

CELL = load_cell_config()
G = CELL.aubo
BASE = np.array([-0.25, 0.0, -1.04])
joints = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6).map(np.array)


@settings(max_examples=200, deadline=None)
@given(joints, st.sampled_from(["none", "tube", "rack"]))
def test_payload_links_keep_their_lengths_and_hang_on_the_flange(q, carrying):
    seg, r, names = pl.payload_segments(q, G, BASE, carrying)
    P, R = ak.flange_frame(q, G, BASE)
    n = R[:, 2]
    pg = G.payload
    assert names == pl.link_names(carrying) and len(r) == len(names) == seg.shape[0]
    # the gripper starts at the flange centre and runs gripper_length along the normal
    np.testing.assert_allclose(seg[0, 0], P, atol=1e-12)
    np.testing.assert_allclose(seg[0, 1] - seg[0, 0], pg.gripper_length_m * n, atol=1e-12)
    if carrying == "tube":
        axis = seg[1, 0] - seg[1, 1]
        assert np.linalg.norm(axis) == pytest.approx(pg.tube_length_m)
        assert abs(float(axis @ n)) < 1e-9                       # the tube's axis is normal to the flange's
        assert axis[2] >= -1e-12                                 # mouth up
    if carrying == "rack":
        assert np.linalg.norm(seg[1, 1] - seg[1, 0]) == pytest.approx(pg.rack_length_m)


@settings(max_examples=100, deadline=None)
@given(joints)
def test_the_tube_mouth_is_where_the_vision_puts_it_when_the_flange_normal_is_horizontal(q):
    # the wrist's θ5 sets the normal's tilt; take configurations whose normal is horizontal within Eq. 17
    if abs(ak.alpha(q, G) - np.pi / 2) > G.delta_beta:
        q = q.copy()
        q[1:4] = [0.8, -1.6, 0.8]                                # θ2 + θ3 + θ4 = 0: wrist link hangs
        q[4] = -np.pi / 2                                        # flange normal horizontal
    P, _ = ak.flange_frame(q, G, BASE)
    mouth, u = pl.tube_mouth_axis(q, G, BASE)
    want = tube_mouth(P.tolist(), q.tolist(), G.payload.gripper_length_m, G.payload.grip_below_mouth_m, G)
    # the vision lifts the mouth along world z, the payload along the tube's axis: they differ by the tilt
    tilt = abs(float(ak.alpha(q, G)) - np.pi / 2)
    np.testing.assert_allclose(mouth, want, atol=G.payload.grip_below_mouth_m * tilt + 1e-9)
    seg, _, _ = pl.payload_segments(q, G, BASE, "tube")
    np.testing.assert_allclose(seg[1, 0], mouth, atol=1e-12)


def test_all_segments_appends_the_payload_to_the_arm():
    q = np.array([0.3, 0.8, -1.6, 0.8, -np.pi / 2, 0.0])
    seg, r, names = pl.all_segments(q, G, BASE, "tube")
    arm, ra = ak.link_segments(q, G, BASE)
    assert names == ak.LINK_NAMES + ("gripper", "tube")
    np.testing.assert_allclose(seg[:8], arm)
    np.testing.assert_allclose(r[:8], ra)
    assert r[8] == G.payload.gripper_radius_m and r[9] == G.payload.tube_radius_m


def test_bad_payload_config_is_refused_with_the_key_named():
    with pytest.raises(ConfigError, match="unknown keys"):
        payload_from_mapping({"gripper_lenght_m": 0.1})
    with pytest.raises(ConfigError, match="tube_radius_m"):
        payload_from_mapping({"tube_radius_m": -0.01})
    with pytest.raises(ConfigError, match="grip_below_mouth_m"):
        payload_from_mapping({"grip_below_mouth_m": 0.2})
    with pytest.raises(ValueError, match="carrying"):
        pl.payload_segments(np.zeros(6), G, BASE, "box")
