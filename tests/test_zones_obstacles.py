"""The exact capsule-to-box distance the guard checks the table and the fixtures with (zones/obstacles.py)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.config import ConfigError, load_cell_config
from aliquot_planner.zones import obstacles

BOX = obstacles.Box("table", (-0.55, -0.75, -1.8), (0.55, 0.75, -1.05))
coord = st.floats(-1.5, 1.5, allow_nan=False)
point = st.tuples(coord, coord, st.floats(-2.0, 0.0, allow_nan=False))


def _brute(p0, p1, box, n=20001):
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.asarray(p0) + t * (np.asarray(p1) - np.asarray(p0))
    d = np.maximum(np.maximum(np.asarray(box.lo) - pts, 0.0), pts - np.asarray(box.hi))
    return float(np.min(np.linalg.norm(d, axis=1)))


@settings(max_examples=200, deadline=None)
@given(point, point, st.floats(0.0, 0.1))
def test_gap_is_the_distance_less_the_radius(p0, p1, r):
    seg = np.array([[[p0, p1]]], float)
    g = obstacles.capsule_box_gaps(seg, np.array([r]), BOX)[0, 0]
    want = _brute(p0, p1, BOX) - r
    # the brute force samples the axis 1/20000 apart: it may overstate the distance by that much
    step = np.linalg.norm(np.subtract(p1, p0)) / 20000
    assert want - step - 1e-9 <= g <= want + 1e-9


def test_a_link_above_the_table_by_its_radius_plus_the_clearance_passes():
    z = BOX.hi[2]
    h = z + 0.045 + 0.005 + 1e-6   # a micrometre above the limit (floating point)
    seg = np.array([[[[0.0, 0.0, h], [0.3, 0.1, h]]]])
    assert obstacles.first_violation(seg, np.array([0.045]), [BOX], 0.005) is None
    low = seg.copy()
    low[..., 2] -= 0.001
    hit = obstacles.first_violation(low, np.array([0.045]), [BOX], 0.005)
    assert hit is not None and hit[2] == "table" and hit[3] == pytest.approx(0.004 + 1e-6, abs=1e-9)


def test_beside_the_table_counts_the_corner_distance():
    # a vertical link 30 mm off the table's +x edge, reaching below its surface: 30 mm from the box
    x = BOX.hi[0] + 0.03
    seg = np.array([[[[x, 0.0, -1.2], [x, 0.0, -0.9]]]])
    assert obstacles.capsule_box_gaps(seg, np.array([0.0]), BOX)[0, 0] == pytest.approx(0.03, abs=1e-9)


def test_fixtures_come_from_cell_yaml_and_bad_ones_are_refused(tmp_path):
    import yaml

    raw = yaml.safe_load(open(load_cell_config().path))
    raw["table"]["fixtures"] = [{"name": "camera_post", "min_m": [0.3, 0.6, -1.04], "max_m": [0.35, 0.65, -0.5]}]
    p = tmp_path / "cell.yaml"
    p.write_text(yaml.safe_dump(raw))
    boxes = obstacles.static_obstacles(load_cell_config(p), -1.04)
    assert [b.name for b in boxes] == ["table", "camera_post"]
    raw["table"]["fixtures"] = [{"name": "bad", "min_m": [0.3, 0.6, -1.0], "max_m": [0.2, 0.65, -0.5]}]
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="fixtures\\[0\\]"):
        obstacles.static_obstacles(load_cell_config(p), -1.04)
