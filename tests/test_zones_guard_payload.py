"""What the AUBO carries is part of its links in the guard, and the artifact is checked whole (its arrays'
hash; the config's keys named when it was built from another layout or payload)."""
from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from aliquot_planner.config import load_cell_config
from aliquot_planner.zones import artifact
from aliquot_planner.zones.guard import ZoneArtifactError, ZoneGuard


@pytest.fixture(scope="module")
def cell():
    return load_cell_config()


@pytest.fixture(scope="module")
def guard(zones_dir, cell):
    return ZoneGuard.load(zones_dir, cell)


def test_a_held_tube_is_checked_where_the_gripper_alone_passes(zones_dir, cell):
    """A keep-out holding only the cells the held tube adds: the empty gripper passes, the tube is refused by
    name; the same for a rack carried flange down (Eq. 16)."""
    from aliquot_planner.kinematics import aubo as ak
    from aliquot_planner.kinematics import payload as pl
    from aliquot_planner.zones.spherocylinder import rasterise

    a = artifact.load(zones_dir)
    O = np.array(a.meta["placement_O_m"])
    # both poses hold every moving link >= 65 mm above the table
    for carrying, q in (("tube", np.array([[0.5, 1.147, 0.218, -1.365, -np.pi / 2, -2.486]])),
                        ("rack", np.array([[0.5, 1.95, -2.035, -1.42, -1.54, 0.026]]))):
        assert ak.orientation_ok(q, cell.aubo, carrying).all()
        seg, r, names = pl.all_segments(q, cell.aubo, O, carrying)
        only = rasterise(a.grid, seg[:, -1:], r[-1:]) & ~rasterise(a.grid, seg[:, :-1], r[:-1])
        assert only.any()
        g = ZoneGuard(a.grid, {**a.arrays, "guard_aubo_home": only}, cell, a.meta)
        assert g.check_path("aubo", q, "home").ok
        assert g.check_path("aubo", q, "home", carrying="none").ok
        held = g.check_path("aubo", q, "home", carrying=carrying)
        assert not held.ok and held.link == carrying and carrying in held.reason


def test_the_payload_links_follow_carrying(guard):
    assert guard.aubo_names["none"][-1] == "gripper"
    assert guard.aubo_names["tube"][-2:] == ("gripper", "tube")
    assert guard.aubo_names["rack"][-2:] == ("gripper", "rack")
    q = np.zeros((1, 6))
    assert "unknown carrying" in guard.check_path("aubo", q, "home", carrying="bucket").reason


def _copy(zones_dir, tmp_path):
    d = tmp_path / "z"
    shutil.copytree(zones_dir, d, ignore=shutil.ignore_patterns("figures"))
    return d


def test_an_artifact_whose_arrays_changed_is_refused(zones_dir, cell, tmp_path):
    d = _copy(zones_dir, tmp_path)
    with np.load(d / artifact.NPZ) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["guard_aubo_dosing"] = np.zeros_like(arrays["guard_aubo_dosing"])   # the keep-out emptied
    np.savez_compressed(d / "zones.npz", **arrays)
    with pytest.raises(ZoneArtifactError, match="does not match zones.json"):
        ZoneGuard.load(d, cell)


def test_a_partial_or_truncated_artifact_is_refused(zones_dir, cell, tmp_path):
    d = _copy(zones_dir, tmp_path)
    meta = json.loads((d / artifact.JSON).read_text())
    del meta["arrays_sha256"]
    (d / artifact.JSON).write_text(json.dumps(meta))
    with pytest.raises(ZoneArtifactError, match="lacks arrays_sha256"):
        ZoneGuard.load(d, cell)
    d2 = tmp_path / "z2"
    shutil.copytree(zones_dir, d2, ignore=shutil.ignore_patterns("figures"))
    blob = (d2 / artifact.NPZ).read_bytes()
    (d2 / artifact.NPZ).write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ZoneArtifactError, match="unreadable"):
        ZoneGuard.load(d2, cell)
    (d2 / artifact.NPZ).unlink()
    with pytest.raises(ZoneArtifactError, match="missing"):
        ZoneGuard.load(d2, cell)
    (d2 / artifact.JSON).write_text("[1, 2]")
    with pytest.raises(ZoneArtifactError, match="not a JSON object"):
        ZoneGuard.load(d2, cell)


@pytest.mark.parametrize("section, key, value", [
    ("layout", "small_tubes_m", [0.40, -0.30, -0.95]),
    ("aubo", "payload", "longer tube"),
])
def test_an_artifact_of_another_layout_or_payload_is_refused_naming_the_key(zones_dir, cell, section, key, value):
    raw = json.loads(json.dumps(cell.raw))
    if value == "longer tube":
        raw["aubo"]["payload"]["tube_length_m"] = cell.aubo.payload.tube_length_m + 0.05
        want = "aubo.payload.tube_length_m"
    else:
        raw[section][key] = value
        want = f"{section}.{key}"
    other = dataclasses.replace(cell, raw=raw)
    with pytest.raises(ZoneArtifactError, match=want.replace(".", r"\.")):
        ZoneGuard.load(zones_dir, other)
