"""The scene geometry of the operator panel and the robot markers (pure numpy): links equal the kinematics',
joints picked by name with bad samples refused, zone footprints covered exactly by their rectangles, and the
capsule primitives rebuild each spherocylinder's axis."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pk
from aliquot_planner.viz import capsules as cp
from aliquot_planner.viz import scene

CELL = load_cell_config()
BASE = np.array([-0.25, 0.0, -1.04])
THETA = np.array([0.3, 0.35, 0.25])
Q = np.array([-2.3562, 0.6, -0.5, 0.0, 0.0, 0.0])


def test_links_are_the_kinematics_links():
    d = scene.delta_links(THETA, CELL)
    p, ok = dk.fk(THETA, CELL.delta)
    assert ok
    seg, r = dk.link_segments(THETA, p, CELL.delta)
    assert d.names == dk.LINK_NAMES and set(d.groups) == {"delta"}
    np.testing.assert_array_equal(d.axes, seg)
    np.testing.assert_array_equal(d.radii, r)
    for carrying, extra in ((None, ("gripper",)), ("tube", ("gripper", "tube")), ("rack", ("gripper", "rack"))):
        a = scene.aubo_links(Q, CELL, BASE, carrying)
        seg, r, names = pk.all_segments(Q, CELL.aubo, BASE, carrying)
        assert a.names == ak.LINK_NAMES + extra
        assert a.groups == ("aubo",) * 8 + ("payload",) * len(extra)
        np.testing.assert_array_equal(a.axes, seg)
        np.testing.assert_array_equal(a.radii, r)
    both = scene.scene_links(CELL, BASE, THETA, Q, "tube")
    assert len(both) == 13 + 10
    assert both.of("payload").names == ("gripper", "tube")
    assert len(scene.scene_links(CELL, BASE, None, Q)) == 9
    assert len(scene.scene_links(CELL, BASE)) == 0


def test_a_delta_pose_that_does_not_assemble_shows_no_links():
    # rods of 0.2 m cannot close the chain with the arms horizontal (the real 0.96 m ones always do)
    short = dataclasses.replace(CELL, delta=dataclasses.replace(CELL.delta, e=0.2))
    flat = np.zeros(3)
    assert not bool(dk.fk(flat, short.delta)[1])
    assert len(scene.delta_links(flat, short)) == 0
    assert len(scene.scene_links(short, BASE, flat, Q)) == 9


@pytest.mark.parametrize("bad", [[math.nan, 0.1, 0.2], [0.1, math.inf, 0.2], [0.1, 0.2]])
def test_bad_joints_are_refused(bad):
    with pytest.raises(scene.SceneError):
        scene.delta_links(np.array(bad), CELL)
    with pytest.raises(scene.SceneError):
        scene.aubo_links(np.array(bad + [0.0] * 3), CELL, BASE)


def test_joints_by_name():
    q = scene.joints_by_name(["theta3", "theta1", "theta2"], [3.0, 1.0, 2.0], scene.DELTA_JOINTS)
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    with pytest.raises(scene.SceneError, match="missing"):
        scene.joints_by_name(["theta1", "theta2", "x"], [1.0, 2.0, 3.0], scene.DELTA_JOINTS)
    with pytest.raises(scene.SceneError, match="non-finite"):
        scene.joints_by_name(["theta1", "theta2", "theta3"], [1.0, math.nan, 3.0], scene.DELTA_JOINTS)
    with pytest.raises(scene.SceneError, match="positions"):
        scene.joints_by_name(["theta1", "theta2", "theta3"], [1.0, 2.0], scene.DELTA_JOINTS)


def _raster(rects: np.ndarray, lo, shape, delta) -> np.ndarray:
    """The cells whose centres the rectangles cover, counting how many cover each."""
    out = np.zeros(shape, int)
    for u0, v0, w, h in rects:
        i0 = int(round(u0 / delta + 0.5)) - lo[0]
        j0 = int(round(v0 / delta + 0.5)) - lo[1]
        out[i0:i0 + int(round(w / delta)), j0:j0 + int(round(h / delta))] += 1
    return out


@settings(max_examples=200, deadline=None)
@given(m=arrays(bool, st.tuples(st.integers(1, 9), st.integers(1, 9))),
       lo=st.tuples(st.integers(-20, 20), st.integers(-20, 20)))
@example(m=np.ones((3, 4), bool), lo=(0, 0))
@example(m=np.zeros((3, 4), bool), lo=(-2, 5))
def test_rectangles_cover_exactly_the_set_cells_once(m, lo):
    delta = 0.02
    rects = scene.rectangles(m, lo, delta)
    assert np.all(rects[:, 2:] > 0) if len(rects) else True
    np.testing.assert_array_equal(_raster(rects, lo, m.shape, delta), m.astype(int))


def test_footprints_of_a_zone():
    mask = np.zeros((4, 5, 6), bool)
    mask[1, 2, 3] = mask[1, 2, 4] = True
    lo, delta = (-2, 0, -5), 0.05
    top = scene.zone_view(mask, lo, delta, "top")    # x, y: one cell (the two lie above each other)
    np.testing.assert_allclose(top, [[(-2 + 1 - 0.5) * delta, (0 + 2 - 0.5) * delta, delta, delta]])
    side = scene.zone_view(mask, lo, delta, "side")  # x, z: two cells on top of each other, one rectangle
    np.testing.assert_allclose(side, [[(-1 - 0.5) * delta, (-5 + 3 - 0.5) * delta, delta, 2 * delta]])
    sc = scene.zones_scene(lo, mask.shape, delta, {"z": mask})
    assert sc["bounds"]["top"] == pytest.approx([-2.5 * delta, -0.5 * delta, 1.5 * delta, 4.5 * delta])
    assert sc["bounds"]["side"] == pytest.approx([-2.5 * delta, -5.5 * delta, 1.5 * delta, 0.5 * delta])
    np.testing.assert_allclose(sc["zones"]["z"]["side"], side, atol=1e-5)


def test_link_views_project_both_ends():
    links = scene.scene_links(CELL, BASE, THETA, Q, "rack")
    views = scene.link_views(links)
    assert [v["name"] for v in views] == list(links.names)
    i = links.names.index("rack")
    np.testing.assert_allclose(views[i]["top"], links.axes[i][:, :2], atol=1e-5)
    np.testing.assert_allclose(views[i]["side"], links.axes[i][:, [0, 2]], atol=1e-5)
    assert views[i]["radius_m"] == CELL.aubo.payload.rack_radius_m
    with pytest.raises(ValueError):
        scene.project(links.axes, "front")


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(d=st.tuples(unit, unit, unit).filter(lambda d: np.linalg.norm(d) > 1e-6))
@example(d=(0.0, 0.0, -1.0))
@example(d=(0.0, 0.0, 1.0))
@example(d=(1e-7, 0.0, -0.5))
def test_the_quaternion_turns_z_onto_the_axis(d):
    d = np.asarray(d)
    q = cp.quat_z_to(d)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(cp.rotate(q, [0.0, 0.0, 1.0]), d / np.linalg.norm(d), atol=1e-9)


def test_capsules_rebuild_each_link():
    links = scene.scene_links(CELL, BASE, THETA, Q, "tube")
    c = cp.capsules(links.axes, links.radii)
    z = cp.rotate(c.quat, np.broadcast_to([0.0, 0.0, 1.0], c.centre.shape))
    np.testing.assert_allclose(c.centre - 0.5 * c.length[:, None] * z, links.axes[:, 0], atol=1e-9)
    np.testing.assert_allclose(c.centre + 0.5 * c.length[:, None] * z, links.axes[:, 1], atol=1e-9)
    np.testing.assert_allclose(c.diameter, 2 * links.radii)
    np.testing.assert_array_equal(c.ends, links.axes)
    np.testing.assert_array_equal(cp.quat_z_to(np.zeros(3)), [0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        cp.capsules(np.full((1, 2, 3), np.nan), [0.1])
    with pytest.raises(ValueError):
        cp.capsules(np.zeros((2, 2, 3)), [0.1])
