"""Numerical IK of the AUBO-i5: round trip through flange_frame, with and without the normal, within limits."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import aubo_ik as ik
from aliquot_planner.kinematics.aubo import flange_frame, within_limits

G = load_cell_config().aubo


@settings(max_examples=40, deadline=None)
@given(q=st.lists(st.floats(-2.8, 2.8), min_size=6, max_size=6), noise=st.floats(0.0, 0.4),
       use_normal=st.booleans())
def test_round_trip(q, noise, use_normal):
    q = np.array(q)
    P, R = flange_frame(q, G)
    seed = q + noise * np.sin(np.arange(6) + 1.0)
    r = ik.solve(P, G, normal=R[:, 2] if use_normal else None, seed=seed)
    assert r.ok, r
    P2, R2 = flange_frame(r.q, G)
    assert np.linalg.norm(P2 - P) <= 1e-4
    if use_normal:
        assert np.arccos(np.clip(R2[:, 2] @ R[:, 2], -1, 1)) <= 1e-3
    assert within_limits(r.q, G)


def test_base_offset_is_applied():
    O = np.array([-0.25, 0.0, -1.13])
    q = np.array([0.3, 0.6, -1.2, 0.2, 1.4, 0.0])
    P, _ = flange_frame(q, G, O)
    r = ik.solve(P, G, base=O, seed=q + 0.2)
    assert r.ok and np.linalg.norm(flange_frame(r.q, G, O)[0] - P) <= 1e-4


def test_unreachable_target_is_not_ok():
    r = ik.solve([5.0, 0.0, 0.0], G, seed=np.zeros(6), restarts=2)
    assert not r.ok and r.position_error_m > 1.0
    assert within_limits(r.q, G)
