"""The per-cell existence search (zones/reach.py) behind Table 1's AUBO workspaces: every cell it admits has a
witness configuration that the literal Fig. 11 admits with P exactly at the cell's centre, and its volumes
converge (halving the redundancy step changes no entry by more than 2 %)."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.zones import reach, serial
from aliquot_planner.zones.grid import Grid

_spec = importlib.util.spec_from_file_location("zones_literal", Path(__file__).with_name("zones_literal.py"))
lit = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lit)

O = np.array([-0.3, 0.0, -1.08])


@pytest.fixture(scope="module")
def problem():
    """A reduced problem: δ = 100 mm around the AUBO, one obstacle box (bit HOME) in front of it."""
    cell = load_cell_config()
    g = cell.aubo
    grid = Grid.covering(O - 1.5, O + 1.5, 0.1)
    centres = grid.centres(np.ones(grid.shape, bool))
    box = np.all(np.abs(centres - (O + [0.55, 0.1, 0.6])) <= [0.2, 0.25, 0.3], axis=1)
    ctx = np.where(box, serial.BIT_HOME, 0).astype(np.uint8).reshape(grid.shape)
    return g, grid, ctx


def _volumes(g, grid, ctx, ctx_bits, step):
    W, wit = reach.workspace_bits(g, O, grid, ctx, ctx_bits, step, cells=reach.candidate_cells(g, O, grid))
    n = len(ctx_bits)
    return {(m, c): int(np.count_nonzero((W >> serial.bit(m, c, n)) & 1)) for m in serial.MODES
            for c in range(n)}, W, wit


def test_witnesses_are_admitted_by_the_literal_fig11(problem):
    g, grid, ctx = problem
    cells = reach.candidate_cells(g, O, grid)
    W, wit = reach.workspace_bits(g, O, grid, ctx, np.array([serial.BIT_HOME]), math.radians(30), cells=cells)
    found = np.flatnonzero(W[cells])
    assert len(found) > 300
    C = {tuple(int(v) for v in c) for c in grid.cells(ctx > 0)}
    rng = np.random.default_rng(1)
    for i in rng.choice(found, 25, replace=False):
        q = np.r_[wit[i], 0.0]
        centre = grid.centres(np.isin(np.arange(grid.size), cells[i]).reshape(grid.shape))[0]
        np.testing.assert_allclose(ak.anchors(q, g, O)[-1], centre, atol=1e-9)   # P at the cell centre
        W_lit, _ = lit.fig11_aubo([q], g, O, grid.delta, C, exempt=None)
        assert W_lit == {tuple(int(v) for v in np.round(centre / grid.delta))}
    # cells whose centre lies in the obstacle, or beyond the reach, are refused in that context
    flat_obst = np.flatnonzero(ctx.reshape(-1))
    assert not np.any(W[flat_obst])
    far = np.setdiff1d(np.arange(grid.size), cells)
    assert not np.any(W[far])


def test_volumes_converge_on_halving_the_step(problem):
    g, grid, ctx = problem
    bits = np.array([0, serial.BIT_HOME])
    coarse, _, _ = _volumes(g, grid, ctx, bits, math.radians(20))
    fine, _, _ = _volumes(g, grid, ctx, bits, math.radians(10))
    for k, v in coarse.items():
        assert v > 100, k
        assert abs(fine[k] / v - 1.0) <= 0.02, (k, v, fine[k])
    # 'rack' does not sample the redundancy lattice (α = 0 and the cone's offsets fix θ5 and φ): identical
    assert all(coarse[("rack", c)] == fine[("rack", c)] for c in range(2))
    # orientation limits and the obstacle only remove cells
    for c in range(2):
        assert coarse[("rack", c)] <= coarse[("none", c)] and coarse[("tube", c)] <= coarse[("none", c)]
    for m in serial.MODES:
        assert coarse[(m, 1)] < coarse[(m, 0)]


def test_coarse_then_boundary_search_equals_the_full_search(problem):
    # The build searches every cell on a 3x coarser lattice, then only the cells that lack a bit a face
    # neighbour has, on the fine one. Its lattice is a subset of the fine one, so it can only miss cells whose
    # whole neighbourhood lacks the bit on the coarse lattice; here it misses none, and never adds one.
    g, grid, ctx = problem
    bits = np.array([0, serial.BIT_HOME])
    cells = reach.candidate_cells(g, O, grid)
    full, _ = reach.workspace_bits(g, O, grid, ctx, bits, math.radians(20), cells=cells)
    fast, wit = reach.workspace_bits(g, O, grid, ctx, bits, math.radians(20), cells=cells,
                                     coarse_step=math.radians(60))
    assert np.count_nonzero(full) > 300
    np.testing.assert_array_equal(fast, full)
    # every witness of the fast search still puts P at its cell's centre
    idx = np.flatnonzero(fast[cells])
    q = np.c_[wit[idx], np.zeros(len(idx))]
    assert np.all(np.isfinite(q))
    centres = (grid.cells(np.ones(grid.shape, bool)) * grid.delta)[cells[idx]]
    np.testing.assert_allclose(ak.anchors(q, g, O)[:, -1], centres, atol=1e-9)


def test_reach_bound_holds_for_every_configuration():
    # The search skips every cell beyond reach_bound of the shoulder D: it must bound |P - D| for all q.
    g = load_cell_config().aubo
    rng = np.random.default_rng(7)
    q = rng.uniform(-math.pi, math.pi, (200_000, 6))
    a = ak.anchors(q, g)
    d = np.linalg.norm(a[:, -1] - a[:, 1], axis=-1)
    b = reach.reach_bound(g)
    assert d.max() <= b + 1e-12 and d.max() > 0.97 * b      # sound, and not loose


# ------------------------------------------------------------------------------- touching membership
# Table 1's W counts the cells that touch the workspace (the paper's W holds the cells of lattice P's, Eq. 18,
# which for a fine lattice are the cells the workspace meets): a cell's centre or one of its corners admissible.

def test_corner_witnesses_put_p_at_the_corner_and_pass_the_literal_fig11(problem):
    g, grid, ctx = problem
    half = np.full(3, 0.5 * grid.delta)
    cells = reach.candidate_cells(g, O, grid, half)
    K, wit = reach.workspace_bits(g, O, grid, ctx, np.array([serial.BIT_HOME]), math.radians(30), cells=cells,
                                  offset=half)
    found = np.flatnonzero(K[cells])
    assert len(found) > 300
    C = {tuple(int(v) for v in c) for c in grid.cells(ctx > 0)}
    corners = grid.cells(np.ones(grid.shape, bool)) * grid.delta + half
    rng = np.random.default_rng(2)
    for i in rng.choice(found, 25, replace=False):
        q = np.r_[wit[i], 0.0]
        np.testing.assert_allclose(ak.anchors(q, g, O)[-1], corners[cells[i]], atol=1e-9)
        W_lit, _ = lit.fig11_aubo([q], g, O, grid.delta, C, exempt=None)   # admitted beside the obstacle
        assert len(W_lit) == 1     # P sits on a corner: Eq. 18 rounds it to one of the 8 cells around it
        S = np.array(next(iter(W_lit)), float)
        assert np.all(np.abs(S * grid.delta - corners[cells[i]]) <= 0.5 * grid.delta + 1e-9)
    with pytest.raises(ValueError, match="half diagonal"):
        reach.workspace_bits(g, O, grid, ctx, np.array([0]), math.radians(30), cells=cells[:3],
                             offset=np.full(3, 0.6 * grid.delta))


def test_touching_bits_give_a_corner_to_its_eight_cells():
    centre = np.zeros((4, 4, 4), np.int64)
    corner = np.zeros((4, 4, 4), np.int64)
    corner[1, 2, 1] = 0b10                   # the point (1.5, 2.5, 1.5)·δ: corner of cells 1..2, 2..3, 1..2
    centre[0, 0, 0] = 0b01
    T = reach.touching_bits(centre, corner)
    expect = np.zeros_like(T)
    expect[1:3, 2:4, 1:3] = 0b10
    expect[0, 0, 0] = 0b01
    np.testing.assert_array_equal(T, expect)


def test_pruned_touching_search_equals_the_full_corner_search(problem):
    # The build searches a corner only for the bits some but not all of its 8 cells have (until nothing
    # changes); against searching every corner for every bit it may miss a corner whose 8 cells all lack a
    # bit (a sliver of the workspace passing between the centres), and it never adds one.
    g, grid, ctx = problem
    bits = np.array([0, serial.BIT_HOME])
    full = reach.touching_workspace_bits(g, O, grid, ctx, bits, math.radians(20), prune=False)
    fast = reach.touching_workspace_bits(g, O, grid, ctx, bits, math.radians(20))
    centre, _ = reach.workspace_bits(g, O, grid, ctx, bits, math.radians(20),
                                     cells=reach.candidate_cells(g, O, grid))
    assert not np.any(fast & ~full)
    assert np.count_nonzero(full) > 300
    for b in range(6):
        nf, nq, nc = (int(np.count_nonzero((x >> b) & 1)) for x in (full, fast, centre))
        assert nq >= 0.995 * nf, (b, nq, nf)
        assert nc <= nq                       # touching holds every centre cell ...
        if nc:
            assert nq > 1.05 * nc             # ... and a boundary layer more
    assert not np.any(centre & ~fast)


def test_touching_volumes_converge_on_halving_the_step(problem):
    g, grid, ctx = problem
    bits = np.array([0, serial.BIT_HOME])
    coarse = reach.touching_workspace_bits(g, O, grid, ctx, bits, math.radians(20))
    fine = reach.touching_workspace_bits(g, O, grid, ctx, bits, math.radians(10))
    for b in range(6):
        nc, nf = (int(np.count_nonzero((x >> b) & 1)) for x in (coarse, fine))
        assert nc > 100 and abs(nf / nc - 1.0) <= 0.02, (b, nc, nf)


def test_rack_cone_samples_lie_in_eq16_and_converge(problem):
    # 'rack' admits α ≤ δα (Eq. 16), not only α = 0: the search also tries offsets of (θ5, φ) from ±π/2 on the
    # cone's rim and inside it. Every offset lies in the cone, every witness satisfies Eq. 16, the cone only
    # adds cells to α = 0, and doubling its samples changes the rack volumes by ≤ 1 %.
    g, grid, ctx = problem
    off = reach.rack_cone_offsets(g.delta_alpha, 8)
    assert len(off) == 13 and np.all(off[0] == 0)
    assert np.all(np.arccos(np.cos(off[:, 0]) * np.cos(off[:, 1])) <= g.delta_alpha)
    bits = np.array([0, serial.BIT_HOME])
    cells = reach.candidate_cells(g, O, grid)
    vols = {}
    for ring in (0, 8, 16):
        W, wit = reach.workspace_bits(g, O, grid, ctx, bits, math.radians(20), cells=cells, rack_cone_ring=ring)
        vols[ring] = W
    rack = [serial.bit("rack", c, 2) for c in range(2)]
    for b in rack:
        n0, n8, n16 = (int(np.count_nonzero((vols[r] >> b) & 1)) for r in (0, 8, 16))
        assert n8 > n0 > 100 and abs(n16 / n8 - 1.0) <= 0.01, (b, n0, n8, n16)
        assert not np.any(((vols[0] & ~vols[8]) >> b) & 1)
    # the cells that only the cone admits have a witness with P at their centre (_admit checks α ≤ δα on it)
    W8, wit8 = reach.workspace_bits(g, O, grid, ctx, np.array([0]), math.radians(20), cells=cells,
                                    rack_cone_ring=8)
    W0, _ = reach.workspace_bits(g, O, grid, ctx, np.array([0]), math.radians(20), cells=cells)
    b = serial.bit("rack", 0, 1)
    only = np.flatnonzero((((W8[cells] & ~W0[cells]) >> b) & 1).astype(bool))
    assert len(only) > 0
    q = np.c_[wit8[only], np.zeros(len(only))]
    centres = (grid.cells(np.ones(grid.shape, bool)) * grid.delta)[cells[only]]
    np.testing.assert_allclose(ak.anchors(q, g, O)[:, -1], centres, atol=1e-9)


@pytest.mark.parametrize("key, value, message", [
    ("aubo_workspace_membership", "corners", "must be 'centre' or 'touch'"),
    ("aubo_rack_cone_ring", -1, "aubo_rack_cone_ring must be >= 0"),
])
def test_zone_params_refuse_bad_membership_and_cone(tmp_path, key, value, message):
    import yaml

    from aliquot_planner.zones.build import zone_params
    raw = yaml.safe_load((Path(__file__).resolve().parents[4] / "config" / "cell.yaml").read_text())
    assert zone_params(load_cell_config())["aubo_workspace_membership"] == "touch"
    raw["zones"][key] = value
    p = tmp_path / "cell.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError, match=message):
        zone_params(load_cell_config(p))
