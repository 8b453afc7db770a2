"""The placement's extremes refined off the lattices (extremes.py): the same for two lattice steps, never
worse than the lattice, and on the admissibility boundary (admissible, and not just beyond)."""
import numpy as np
import pytest

from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.zones import extremes, workspace

CELL = load_cell_config()
TILT = CELL.section("delta").get("ball_joint_max_skew_rad")


@pytest.fixture(scope="module")
def refined():
    out = {}
    for step in (0.05, 0.025):
        ds = workspace.delta_set(workspace.delta_position_grid(CELL.delta, step), CELL.delta, TILT)
        out[step] = (ds.p, extremes.delta_extremes(ds.p, CELL.delta, step, TILT))
    return out


def test_delta_extremes_do_not_depend_on_the_lattice_step(refined):
    (p50, e50), (p25, e25) = refined[0.05], refined[0.025]
    # the 50 mm lattice misses the extreme by up to a step; the refined values agree to a few mm
    assert abs(e50.x_max - e25.x_max) < 1e-3 and abs(e50.z_top - e25.z_top) < 1e-4
    # the table's height (Eq. 25, the bottom of the widest band) too; z_at_x_max, one point of a flat band of
    # heights, is not asked to agree
    assert abs(e50.z_widest_low - e25.z_widest_low) < 2e-3
    for p, e in ((p50, e50), (p25, e25)):
        assert e.x_max >= p[:, 0].max() - 1e-12
        axis = p[(np.abs(p[:, 0]) < 1e-9) & (np.abs(p[:, 1]) < 1e-9)]
        assert e.z_top >= axis[:, 2].max() - 1e-12


def test_the_table_height_is_the_bottom_of_the_widest_band(refined):
    # just above z_widest_low some section still reaches x_max - 1 mm; 2 mm below it none does (over all y)
    _, e = refined[0.025]
    ys = np.linspace(-0.5, 0.5, 801)

    def reaches(z):
        pts = np.stack([np.full(len(ys), e.x_max - 1e-3), ys, np.full(len(ys), z)], -1)
        return bool(workspace.delta_admissible(pts, CELL.delta, TILT)[0].any())
    assert reaches(e.z_widest_low + 2e-4) and not reaches(e.z_widest_low - 2e-3)
    assert e.z_widest_low <= e.z_at_x_max + 1e-9


def test_the_refined_home_is_on_the_axis_boundary(refined):
    _, e = refined[0.025]
    ok = workspace.delta_admissible(np.array([[0, 0, e.z_top], [0, 0, e.z_top + 1e-4]]), CELL.delta, TILT)[0]
    assert ok.tolist() == [True, False]


def test_aubo_x_range_is_no_worse_than_the_lattice_and_admissible():
    lat = (-0.9, 0.9)
    lo, hi = extremes.aubo_x_range(CELL.aubo, lat)
    assert lo <= lat[0] and hi >= lat[1]
    assert hi == pytest.approx(-lo, abs=1e-6)       # θ1's range is symmetric: so is the reach along x
    # the reach cannot exceed the stretched chain's horizontal extent
    g = CELL.aubo
    assert hi <= g.L2 + g.L3 + g.L4 + g.L6 + abs(g.L1 - g.L3b + g.L5) + 1e-9
    assert not extremes._aubo_admissible(np.full(6, 4.0), g)        # outside the joint limits
    assert extremes._aubo_admissible(np.array([0.0, 0.3, 1.0, 0.2, 0.5, 0.0]), g) == bool(
        ak.within_limits(np.array([0.0, 0.3, 1.0, 0.2, 0.5, 0.0]), g))
