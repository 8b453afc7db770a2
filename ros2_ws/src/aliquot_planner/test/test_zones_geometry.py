"""Geometry of the zones: Eq. 18 cells, the spherocylinder test (Eqs. 20-22), segment distances (ref. [26]),
placement (Eqs. 23-26)."""
from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from aliquot_planner.zones import placement
from aliquot_planner.zones.grid import Grid, cell_of
from aliquot_planner.zones.segments import seg_seg_dist2, segment_distance
from aliquot_planner.zones.spherocylinder import capsule_cells, rasterise, threshold

coord = st.floats(-0.8, 0.8, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)


def test_eq18_rounds_to_the_nearest_cell():
    d = 0.05
    assert cell_of([0.024, -0.026, 0.0], d).tolist() == [0, -1, 0]
    assert cell_of([0.025, -0.025, 1.0], d).tolist() == [1, 0, 20]   # halves round up
    g = Grid.covering([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1], d)
    cells = np.array([[0, 0, 0], [1, -2, 2]])
    assert {tuple(c) for c in g.cells(g.from_cells(cells))} == {(0, 0, 0), (1, -2, 2)}
    assert np.allclose(g.centres(g.from_cells(cells[:1])), [[0, 0, 0]])


@settings(max_examples=150, deadline=None)
@given(point, point, point, point)
@example(np.array([0.0, 0.0, 4.825658462875875e-09]), np.zeros(3), np.zeros(3), np.zeros(3))  # found by CI
def test_segment_distance_matches_brute_force(p1, q1, p2, q2):
    s = np.linspace(0, 1, 401)
    a = p1 + s[:, None] * (q1 - p1)
    b = p2 + s[:, None] * (q2 - p2)
    brute = np.sqrt(((a[:, None] - b[None]) ** 2).sum(-1)).min()
    d = segment_distance(p1, q1, p2, q2)
    step = max(np.linalg.norm(q1 - p1), np.linalg.norm(q2 - p2)) / 400
    assert d <= brute + 1e-9 and brute <= d + step + 1e-9
    assert np.isclose(np.sqrt(seg_seg_dist2(*p1, *q1, *p2, *q2)), d, atol=1e-9)


def test_segment_distance_degenerate_cases():
    o, x = np.zeros(3), np.array([1.0, 0, 0])
    assert np.isclose(segment_distance(o, x, o + [0, 1, 0], x + [0, 1, 0]), 1.0)   # parallel
    assert np.isclose(segment_distance(o, o, o + [0, 2, 0], x + [0, 2, 0]), 2.0)   # a point
    assert np.isclose(segment_distance(o, x, [2, 0, 0], [2, 0, 0]), 1.0)           # a point, beyond the end
    assert np.isclose(segment_distance(o, x, [0.5, -1, 1], [0.5, 1, 1]), 1.0)      # crossing above


@settings(max_examples=120, deadline=None)
@given(point, point, st.floats(0.0, 0.12), st.sampled_from([0.025, 0.05, 0.1]))
def test_compiled_cells_equal_the_numpy_path_and_are_conservative(p0, p1, r, delta):
    g = Grid.covering(np.minimum(p0, p1) - 0.5, np.maximum(p0, p1) + 0.5, delta)
    fast = rasterise(g, np.array([[[p0, p1]]]), np.array([r]))
    ref = g.from_cells(capsule_cells(p0, p1, r, delta))
    assert np.array_equal(fast, ref)
    # every point of the spherocylinder (its surface included) lies in a zone cell
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 1, (400, 1))
    u = rng.normal(size=(400, 3))
    u *= (r * rng.uniform(0, 1, (400, 1)) ** (1 / 3)) / np.linalg.norm(u, axis=1, keepdims=True)
    u[:200] *= r / np.maximum(np.linalg.norm(u[:200], axis=1, keepdims=True), 1e-12)  # surface
    pts = p0 + t * (p1 - p0) + u
    assert fast[tuple(g.local(cell_of(pts, delta)).T)].all()
    # and no cell is further than the Eq. 22 threshold
    c = g.centres(fast)
    if len(c):
        v = p1 - p0
        tt = np.clip(((c - p0) @ v) / max(v @ v, 1e-300), 0, 1)
        assert (np.linalg.norm(c - p0 - tt[:, None] * v, axis=1) <= threshold(r, delta) + 1e-12).all()


def test_placement_eqs_23_to_26():
    # W_d: a disc of radius 0.6 at z = -1.1 (its widest section) and a column up to z = -0.57 on the axis
    W_d = np.array([[0.6, 0.0, -1.1], [-0.6, 0.0, -1.1], [0.0, 0.0, -0.57], [0.0, 0.0, -1.3], [0.2, 0.1, -0.5]])
    O = placement.aubo_base(W_d, (-0.95, 0.95))
    assert np.allclose(O, [0.6 - 0.95, 0.0, -1.1])          # right extremes aligned (Eq. 23), z of max x (25)
    assert np.allclose(placement.delta_home(W_d), [0, 0, -0.57])   # the top of the axis (Eq. 26)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.3))
def test_compiled_link_intersection_equals_the_vectorised_one(seed, radius):
    """links_intersect's compiled kernel (positions (N, L, 2, 3)) answers as the vectorised path (any other
    leading shape), including pairs right at the threshold."""
    from aliquot_planner.zones.segments import links_intersect
    rng = np.random.default_rng(seed)
    seg = rng.uniform(-0.5, 0.5, (200, 5, 2, 3))
    seg[:20, 1] = seg[:20, 0] + rng.normal(0, 1e-13, (20, 2, 3))     # near-degenerate and touching links
    radii = rng.uniform(0.0, radius, 5)
    pairs = np.array([(i, j) for i in range(5) for j in range(i + 1, 5)])
    compiled = links_intersect(seg, radii, pairs)
    vectorised = links_intersect(seg[None], radii, pairs)[0]
    assert compiled.any() or radius < 0.05
    assert np.array_equal(compiled, vectorised)
