"""The fast zone build equals a literal implementation of Figs. 9 and 11 cell for cell (reduced problems)."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from aliquot_planner.config import load_cell_config
from aliquot_planner.zones import serial, workspace
from aliquot_planner.zones.grid import Grid, cell_of
from aliquot_planner.zones.spherocylinder import rasterise

_spec = importlib.util.spec_from_file_location("zones_literal", Path(__file__).with_name("zones_literal.py"))
lit = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lit)


@pytest.fixture(scope="module")
def cell():
    return load_cell_config()


def _cells(grid: Grid, mask: np.ndarray) -> set:
    return {tuple(int(v) for v in c) for c in grid.cells(mask)}


def test_fig9_delta_matches_literal(cell):
    g = cell.delta
    tilt = cell.section("delta").get("ball_joint_max_skew_rad")
    A = workspace.delta_position_grid(g, 0.1)
    A = A[(A[:, 0] > 0.15) & (A[:, 1] > 0.05) & (A[:, 2] < -0.7)]   # a reduced set A
    delta = 0.05
    W_lit, B_lit = lit.fig9_delta(A, g, delta, tilt)
    ds = workspace.delta_set(A, g, tilt)
    assert 20 < len(ds.p) < len(A)                  # some admitted, some refused: the metrics bite
    grid = Grid.covering(ds.seg.reshape(-1, 3).min(0) - 0.2, ds.seg.reshape(-1, 3).max(0) + 0.2, delta)
    assert _cells(grid, workspace.workspace_cells(grid, ds.p)) == W_lit
    assert _cells(grid, workspace.zone_fig9(grid, ds.seg, ds.radii)) == B_lit


def _aubo_problem(cell, delta=0.1):
    """A reduced AUBO problem: coarse lattices, a box obstacle in front of the arm and a table layer."""
    g = cell.aubo
    O = np.array([-0.3, 0.0, -1.08])
    grid = Grid.covering(O - 1.6, O + 1.6, delta)
    obstacle = np.zeros(grid.shape, np.uint8)
    box = grid.cells(np.ones(grid.shape, bool))
    centres = box * delta
    inside = np.all(np.abs(centres - (O + [0.45, 0.1, 0.55])) <= [0.2, 0.25, 0.3], axis=1)
    obstacle.reshape(-1)[grid.flat(box[inside])] |= serial.BIT_HOME
    table = np.abs(centres[:, 2] - (round(O[2] / delta) - 1) * delta) < 1e-9
    table &= np.all(np.abs(centres[:, :2]) <= [0.55, 0.75], axis=1)
    obstacle.reshape(-1)[grid.flat(box[table])] |= serial.BIT_TABLE
    return g, O, grid, obstacle


FAMILIES = [("none", 0, math.radians(60), slice(3, 4)), ("tube", 1, math.radians(60), slice(3, 4)),
            ("rack", 2, math.radians(30), slice(4, 7, 2))]


@pytest.mark.parametrize("mode,fi,step,q1", FAMILIES)
def test_fig11_aubo_matches_literal(cell, mode, fi, step, q1):
    g, O, grid, obstacle = _aubo_problem(cell)
    fam = serial.families(g, step, step, step)[fi]
    fam = serial.subfamily(fam, q1)                           # one or two θ1 values keep the literal quick
    if mode == "none":
        fam.q5opt = fam.q5opt[:, ::2]
    ctx_bits = np.array([0, serial.BIT_TABLE | serial.BIT_HOME], np.uint8)
    res = serial.enumerate_aubo(g, fam, O, grid, obstacle, ctx_bits)
    assert res.outside == 0
    configs = fam.configs(g)
    assert len(configs) > 50
    table_cells = _cells(grid, (obstacle & serial.BIT_TABLE) > 0)
    all_obst = _cells(grid, obstacle > 0)
    for ci, C, exempt in ((0, set(), {}), (1, all_obst, {0: table_cells, 1: table_cells})):
        W_lit, B_lit = lit.fig11_aubo(configs, g, O, grid.delta, C, None if mode == "none" else mode, exempt)
        b = serial.bit(mode, ci, 2)
        W = _cells(grid, ((res.W >> b) & 1).reshape(grid.shape) > 0)
        B = _cells(grid, ((res.B >> b) & 1).reshape(grid.shape) > 0)
        assert W == W_lit and B == B_lit
        assert len(W_lit) > 5
        if ci == 1:
            # Fig. 11's promise: the admitted zone never meets the other robot's zone; only the base, which
            # stands on the table, touches table cells
            assert not B & (all_obst - table_cells)
            D = O + np.array([0.0, 0.0, g.L0])
            base = set(lit.spherocylinder_cells(O, D, g.link_radius["base"], grid.delta))
            assert not (B & table_cells) - base
    assert res.counts[serial.bit(mode, 1, 2)] < res.counts[serial.bit(mode, 0, 2)]  # the obstacle bites


def test_fast_zone_is_conservative_for_admitted_delta_positions(cell):
    """Points sampled on the surface of every link of admitted positions fall in zone cells."""
    rng = np.random.default_rng(7)
    g = cell.delta
    A = workspace.delta_position_grid(g, 0.05)
    ds = workspace.delta_set(A[rng.choice(len(A), 60000, replace=False)], g,
                             cell.section("delta").get("ball_joint_max_skew_rad"))
    delta = 0.05
    grid = Grid.covering(ds.seg.reshape(-1, 3).min(0) - 0.2, ds.seg.reshape(-1, 3).max(0) + 0.2, delta)
    B = rasterise(grid, ds.seg, ds.radii)
    pts = surface_points(ds.seg[:200], ds.radii, rng, 64)
    assert np.all(B[tuple(grid.local(cell_of(pts, delta)).reshape(-1, 3).T)])


def surface_points(seg, radii, rng, n):
    """n random points on the surface of each spherocylinder of seg (N, L, 2, 3): (N*L*n, 3)."""
    out = []
    for j, r in enumerate(radii):
        p0, p1 = seg[:, j, 0], seg[:, j, 1]
        axis = p1 - p0
        length = np.linalg.norm(axis, axis=-1, keepdims=True)
        u = axis / np.where(length > 0, length, 1.0)
        # two unit vectors perpendicular to the axis
        a = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
        e1 = np.cross(u, a)
        e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
        e2 = np.cross(u, e1)
        t = rng.uniform(0, 1, (len(seg), n, 1))
        phi = rng.uniform(0, 2 * np.pi, (len(seg), n, 1))
        side = p0[:, None] + t * axis[:, None] + r * (np.cos(phi) * e1[:, None] + np.sin(phi) * e2[:, None])
        d = rng.normal(size=(len(seg), n, 3))
        d *= r / np.linalg.norm(d, axis=-1, keepdims=True)
        caps = np.where(rng.uniform(size=(len(seg), n, 1)) < 0.5, p0[:, None], p1[:, None]) + d
        out += [side.reshape(-1, 3), caps.reshape(-1, 3)]
    return np.concatenate(out)
