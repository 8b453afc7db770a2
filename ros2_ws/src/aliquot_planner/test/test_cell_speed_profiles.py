"""Speed profiles of cell.yaml `timing:` (section6 and lab), the baseline fit and the paper's own figures."""
import copy
import dataclasses
import json

import pytest

from aliquot_planner.cell import experiments as ex
from aliquot_planner.cli.main import main
from aliquot_planner.config import ConfigError, load_cell_config
from aliquot_planner.interaction.timing import Timing, active_timing

CELL = load_cell_config()
LAB = CELL.section("timing")["profiles"]["lab"]


def test_section6_is_the_flat_section_and_lab_overlays_it():
    flat = Timing.from_config(CELL, "section6")
    lab = Timing.from_config(CELL, "lab")
    sec = CELL.section("timing")
    assert flat.tube_speed == sec["tube_speed_mps"] and flat.v_free == sec["delta_free_speed_mps"]
    assert lab.tube_speed == LAB["tube_speed_mps"] and lab.v_free == LAB["delta_free_speed_mps"]
    assert lab.photo_analysis == flat.photo_analysis        # not in the lab profile: Section 6's value
    s6 = ex.load_setup(cell=CELL, zones_dir=None, profile="section6")
    sl = ex.load_setup(cell=CELL, zones_dir=None, profile="lab")
    assert sl.profile == "lab" and s6.profile == "section6"
    assert sl.params.aubo_free_speed_mps == LAB["aubo_free_speed_mps"]
    assert s6.params.aubo_free_speed_mps != LAB["aubo_free_speed_mps"]


def test_bad_profiles_are_refused():
    with pytest.raises(ConfigError):
        Timing.from_config(CELL, "nonsense")
    with pytest.raises(ValueError):
        ex.load_setup(cell=CELL, zones_dir=None, profile="nonsense")
    raw = copy.deepcopy(CELL.raw)
    raw["timing"]["profiles"]["lab"]["tube_speeed_mps"] = 1.0
    with pytest.raises(ValueError, match="unknown keys"):
        ex.load_setup(cell=dataclasses.replace(CELL, raw=raw), zones_dir=None, profile="lab")
    raw = copy.deepcopy(CELL.raw)
    raw["timing"]["profiles"]["lab"]["tube_speed_mps"] = -1.0
    with pytest.raises(ConfigError):
        Timing.from_config(dataclasses.replace(CELL, raw=raw), "lab")


def test_the_coordinators_scaled_timing_is_the_profile_flattened():
    k = 2.0
    raw = ex.scaled_cell_raw(CELL.raw, k, "lab")
    assert "profiles" not in raw["timing"] and "profile" not in raw["timing"]
    assert not set(raw["timing"]) & {f.name for f in dataclasses.fields(ex.CycleParams)}
    tm = Timing.from_config(dataclasses.replace(CELL, raw=raw))
    lab = Timing.from_config(CELL, "lab")
    assert tm.tube_speed == pytest.approx(lab.tube_speed * k)
    assert tm.tube_accel == pytest.approx(lab.tube_accel * k * k)
    assert tm.photo_analysis == pytest.approx(lab.photo_analysis / k)
    assert active_timing(CELL.section("timing"))["tube_speed_mps"] == CELL.section("timing")["tube_speed_mps"]


def test_the_papers_inconsistencies_are_recomputed():
    text = "\n".join(ex.paper_inconsistencies())
    assert "31.9 %" in text            # Experiment 5 at its own delay: (9.1 - 6.2) / 9.1
    assert "44.1 %" in text            # what 6.2 s vs 11.1 s really is (the paper says 43.5 %)
    assert "7.9 s in the text, 7.1 s in Table 2" in text


def test_the_fit_uses_the_baseline_row_only_and_hits_it():
    setup = ex.load_setup(cell=CELL, zones_dir=None, profile="lab")
    tubes = ex.tube_list(3)
    v1, table = ex.fit_baseline(setup, tubes)
    base = [table["photo"][d]["cycle_s"] for d in (2.0, 4.0)]
    assert sum(base) / 2 == pytest.approx((9.1 + 11.1) / 2, abs=1e-3)
    assert 0 < v1 < setup.timing.v_free
    errs = ex.prediction_errors(table)
    assert sorted(errs) == sorted(f"{s}@{d:g}s" for s in ("stop", "photo_motion", "motion") for d in (2.0, 4.0))
    for key, e in errs.items():
        s, d = key.split("@")
        assert e == pytest.approx(table[s][float(d[:-1])]["cycle_s"] - ex.PAPER_TABLE2[s][0][float(d[:-1])])


def test_json_prints_cycle_and_throughput_beside_the_paper(tmp_path, capsys):
    assert main(["experiments", "--profile", "lab", "--tubes", "3", "--delays", "2", "4", "--zones",
                 str(tmp_path / "none"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["profile"] == "lab"
    for s in ("photo", "stop", "photo_motion", "motion"):
        for d in ("2", "4"):
            rec = data["strategies"][s][d]
            assert rec["cycle_s"] > 0 and rec["tubes_per_hour"] > 0
            assert rec["paper_cycle_s"] == ex.PAPER_TABLE2[s][0][float(d)]
    assert data["strategies"]["motion"]["2"]["paper_saving_pct"] == pytest.approx(100 * (9.1 - 6.2) / 9.1)


def test_a_fit_that_cannot_reach_the_baseline_says_so(tmp_path, capsys):
    """Section 6's speeds: the intake at 3 mm/s alone outlasts Table 2's 7.1 s after the delay."""
    assert main(["experiments", "--profile", "section6", "--tubes", "2", "--delays", "2", "4", "--zones",
                 str(tmp_path / "none"), "--fit"]) == 0
    assert "not possible with this profile" in capsys.readouterr().out


def test_what_if_layout_flags(tmp_path, capsys):
    none = str(tmp_path / "none")
    assert main(["experiments", "--profile", "lab", "--tubes", "2", "--delays", "2", "--zones", none,
                 "--segment-m", "0.85", "--spent-rack", "-0.05", "-0.45"]) == 0
    out = capsys.readouterr().out
    assert "red line 0.850 m" in out and "WHAT-IF" in out
    with pytest.raises(SystemExit):
        main(["experiments", "--tubes", "1", "--zones", none, "--segment-m", "-1"])
    with pytest.raises(SystemExit):
        main(["experiments", "--tubes", "1", "--zones", none, "--spent-rack", "nan", "0"])
