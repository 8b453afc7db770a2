"""Scenario 2's position set (x > 0 of Section 4) is taken closed, x ≥ 0, so that every position lattice samples
its face toward the AUBO at the same place. With the open set the first layer sat at x = step: halving the
step moved the dosing zone's face toward the AUBO by step/2 and Table 1's dosing entries by 11-20 %."""
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from aliquot_planner.config import load_cell_config
from aliquot_planner.zones import workspace

CELL = load_cell_config()
SKEW = CELL.section("delta").get("ball_joint_max_skew_rad")


@given(st.floats(-2.0, 2.0, allow_nan=False), st.floats(-2.0, 2.0), st.floats(-2.0, 0.5))
def test_dosing_side_is_the_closed_half_space(x, y, z):
    assert bool(workspace.dosing_side(np.array([[x, y, z]]))[0]) == (x >= 0.0)
    assert workspace.dosing_side(np.array([[0.0, y, z]]))[0]


def _dosing_set(step: float) -> workspace.DeltaSet:
    """The admissible dosing positions of a lattice, in a window of the workspace next to x = 0."""
    p = workspace.delta_position_grid(CELL.delta, step)
    window = (p[:, 0] <= 0.1) & (np.abs(p[:, 1]) <= 0.1) & (p[:, 2] >= -0.95) & (p[:, 2] <= -0.85)
    p = p[window & workspace.dosing_side(p)]
    return workspace.delta_set(p, CELL.delta, SKEW)


def test_the_dosing_zone_reaches_toward_the_aubo_the_same_at_every_position_step():
    least = {}
    for step in (0.05, 0.025, 0.0125):
        ds = _dosing_set(step)
        assert len(ds.p) > 0
        assert ds.p[:, 0].min() == 0.0                     # the x = 0 layer is on every lattice
        assert ds.seg[:, 12, :, 0].min() == 0.0            # the dosing head's axis translates with P
        least[step] = ds.seg[..., 0].min(axis=(0, 2))     # every link's least x: the face the AUBO meets
    for step in (0.025, 0.0125):
        assert np.all(np.abs(least[step] - least[0.05]) <= 0.01), (step, least[step] - least[0.05])
