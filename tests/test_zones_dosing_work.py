"""The guard's dosing zone from the layout (zones/dosing_work.py): a site the delta cannot admit, one too near
the table, or one whose links reach the AUBO's pedestal stops the build with a message naming the site."""
import json

import numpy as np
import pytest

from aliquot_planner.config import load_cell_config
from aliquot_planner.zones import artifact, dosing_work, obstacles, serial
from aliquot_planner.zones.build import mounted_sweep_cells, zone_params


def _cell_with(site, value):
    cell = load_cell_config()
    raw = json.loads(json.dumps(cell.raw))
    raw["layout"][site] = value
    import dataclasses
    return dataclasses.replace(cell, raw=raw)


@pytest.fixture(scope="module")
def parts(zones_dir):
    a = artifact.load(zones_dir)
    cell = load_cell_config()
    O = np.array(a.meta["placement_O_m"])
    keep_off = mounted_sweep_cells(a.grid, cell.aubo, O, serial.MOUNTED_LINKS)
    box = obstacles.static_obstacles(cell, a.meta["table_surface_z_m"])[0]
    return a, keep_off, box, a.meta["table_surface_z_m"]


def _build(cell, parts):
    a, keep_off, box, _ = parts
    prm = zone_params(cell)
    return dosing_work.dosing_work_zone(a.grid, cell, None, prm["dosing_work_tolerance_m"], box,
                                        obstacles.table_clearance(cell), keep_off, prm["ball_joint_max_skew_rad"])


def test_the_configured_layout_builds_the_guards_dosing_zone(parts):
    zone, n = _build(load_cell_config(), parts)
    assert n > 50 and zone.any()
    a = parts[0]
    # without the path to home (None here) the zone is a part of the artifact's
    assert not (zone & ~a.arrays["guard_delta_dosing"]).any()


@pytest.mark.parametrize("site, value, match", [
    ("small_tubes_m", [0.9, 0.0, -0.85], r"small_tubes_m.*outside the delta's admissible workspace"),
    ("used_tips_m", [0.25, -0.04, "low"], r"used_tips_m.*from the table"),
    ("new_tips_m", [-0.2, 0.05, -0.85], r"new_tips_m.*(pedestal|admissible)"),
    ("new_tips_m", [0.1, np.nan, -0.85], r"new_tips_m: must be finite"),
])
def test_a_site_the_zones_cannot_admit_is_named(parts, site, value, match):
    if value[2] == "low":
        value = [value[0], value[1], parts[3] + 0.03]   # the tip 30 mm above the table
    cell = _cell_with(site, [float(v) for v in value])
    with pytest.raises(dosing_work.LayoutError, match=match):
        _build(cell, parts)
