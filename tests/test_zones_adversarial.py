"""Adversarial property: any AUBO configuration the guard accepts in `home` or `dosing`, with what it carries,
and any delta pose the guard accepts in the same scenario never touch (exact capsule distances, no cells)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, target
from hypothesis import strategies as st

from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.zones import dosing_work
from aliquot_planner.zones.guard import ZoneGuard
from aliquot_planner.zones.segments import segment_distance


@pytest.fixture(scope="module")
def setup(zones_dir):
    cell = load_cell_config()
    guard = ZoneGuard.load(zones_dir, cell)
    home_tip = np.asarray(guard.meta["home_m"]) - [0.0, 0.0, cell.delta.tool_length]
    tips = np.concatenate([p for _, p in dosing_work.dosing_paths(cell, home_tip)])
    return cell, guard, tips


def _gap(cell, guard, theta, q, carrying):
    p, ok = dk.fk(theta, cell.delta)
    assert ok
    sd, rd = dk.link_segments(theta, p, cell.delta)
    sa, ra, _ = pl.all_segments(q, cell.aubo, guard.base, carrying)
    d = segment_distance(sd[:, None, 0], sd[:, None, 1], sa[None, :, 0], sa[None, :, 1])
    return float((d - rd[:, None] - ra[None, :]).min())


joint = st.floats(-3.0, 3.0, allow_nan=False)
offset = st.floats(-0.01, 0.01, allow_nan=False)


@settings(max_examples=400, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(joint, min_size=6, max_size=6), st.sampled_from(["none", "tube"]),
       st.sampled_from(["home", "dosing"]), st.integers(0, 10_000), st.tuples(offset, offset, offset))
def test_guard_accepted_pairs_keep_apart(setup, q, carrying, scenario, k, off):
    cell, guard, tips = setup
    q = np.asarray(q)
    if carrying == "tube":        # the held tube upright (Eq. 17): flange normal horizontal
        q[4], q[3] = -np.pi / 2, -(q[1] + q[2])
        assume(abs(q[3]) < 3.0)
    if scenario == "home":
        tip = np.asarray(guard.meta["home_m"]) - [0.0, 0.0, cell.delta.tool_length] + np.asarray(off) * 0.5
    else:
        tip = tips[k % len(tips)] + np.asarray(off)
    theta, ok = dk.ik(tip + [0.0, 0.0, cell.delta.tool_length], cell.delta)
    assume(bool(ok) and guard.check_path("delta", theta, scenario).ok)
    assume(guard.check_path("aubo", q, scenario, carrying=carrying).ok)
    gap = _gap(cell, guard, theta, q, carrying)
    target(-gap, label="least clearance [m], negated")   # hypothesis drives the search toward touching pairs
    assert gap > 0.0
