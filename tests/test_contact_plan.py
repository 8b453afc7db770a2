"""The demo's cycle, simulated (DES) on its layout and measured as the contact monitor measures the cell: both
robots' joints sampled as the drivers publish them (delta 50 Hz, AUBO 20 Hz), paired by stamp, the AUBO's payload
switched by the scenario, the meeting rule. Every strategy keeps the payload clear by the configured separation,
also with the AUBO's stamps off by 50 ms. The AUBO leaves the line once the delta has reached the small tubes
(aubo_leaves_after_delta): needed on the substitute layout the demo once ran, a margin on Figure 26's."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from aliquot_planner.cell import experiments as ex
from aliquot_planner.cell import monitor, pairing, plancheck
from aliquot_planner.cell.contact import ClearanceModel, min_separation
from aliquot_planner.config import load_cell_config

ROOT = Path(__file__).resolve().parents[1]
RATE_S = {"delta": 0.02, "aubo": 0.05}


@pytest.fixture(scope="module")
def demo_setup(zones_dir):
    demo = yaml.safe_load((ROOT / "config" / "demo.yaml").read_text())
    p = ROOT / "config" / "cell.yaml"      # the demo runs cell.yaml's layout (Figure 26)
    cell = load_cell_config(p)
    return cell, ex.load_setup(p, None, zones_dir, float(demo["time_scale"]), cell=cell), demo


def simulated(setup, cell, demo, strategy, params=None):
    """Both robots' joint series as the drivers would publish them, and the scenarios in force (DES times)."""
    if params is not None:
        setup = dataclasses.replace(setup, params=params)
    model = setup.model(strategy, 4.0, 2)
    a = demo.get("aubo_driver", {})
    v, acc = float(a.get("max_joint_speed_rad_s", 1.0)), float(a.get("max_joint_accel_rad_s2", 3.0))
    sim = plancheck.des.simulate(model, ex.tube_list(2))
    seeds = {"delta": None, "aubo": None}
    pts = {"delta": [], "aubo": []}
    for iv in sorted(sim.intervals, key=lambda i: (i.robot, i.t0)):
        t, q = plancheck.motion_joints(iv.robot, iv.motion, cell, model, seeds[iv.robot], v, acc)
        seeds[iv.robot] = q[-1]
        pts[iv.robot].append((t + iv.t0, q))
    series = {}
    for r in pairing.ROBOTS:
        T, Q = pairing.clean(np.concatenate([x[0] for x in pts[r]]), np.concatenate([x[1] for x in pts[r]]),
                             pts[r][0][1].shape[1])
        grid = np.arange(T[0], T[-1], RATE_S[r])
        series[r] = (grid, np.stack([np.interp(grid, T, Q[:, j]) for j in range(Q.shape[1])], axis=1))
    sc = monitor.Scenarios()
    for t, s, c in sim.scenarios:
        sc.add(t, s, c)
    return series, sc, np.asarray(model.params.aubo_base_m, float)


@pytest.mark.parametrize("strategy", ["photo", "stop", "photo_motion", "motion"])
def test_every_strategy_keeps_the_payload_clear_by_the_separation(demo_setup, strategy):
    cell, setup, demo = demo_setup
    series, sc, base = simulated(setup, cell, demo, strategy)
    model = ClearanceModel(cell, base)
    assert model.min_separation_m == min_separation(cell)
    for shift in (0.0, -0.05, 0.05):
        s = dict(series, aubo=(series["aubo"][0] + shift, series["aubo"][1]))
        tally, _gaps = monitor.analyse(model, s, sc, 0.1)
        d = tally.to_dict()
        assert tally.breaches == 0 and tally.contacts == 0, (shift, d["min_at"], [e.where for e in tally.events])
        assert d["min_gap_m"] >= model.min_separation_m and d["min_bore_clearance_m"] >= 0.0
        assert tally.meeting_samples > 0 and any(k.endswith("/tube") for k in d["by_pair"])
        print(f"{strategy} shift {shift:+.2f} s: least gap {d['min_gap_m'] * 1e3:.1f} mm "
              f"({d['min_at']['delta_link']}/{d['min_at']['aubo_link']}), bore {d['min_bore_clearance_m'] * 1e3:.2f} mm")


def test_leaving_together_keeps_the_separation_on_figure_26(demo_setup):
    """On cell.yaml's layout (Figure 26) the departures' order is a margin, not what keeps them apart.

    On the substitute layout the demo used before, the delta's departure to the small tubes and the AUBO's to the
    spent rack, started together, brought the tool within the separation of the held tube's mouth; hence
    aubo_leaves_after_delta. Measured on Figure 26, both orders keep the same least gap (the tool at the tube's
    mouth during the meeting itself, 10.1-10.7 mm over the strategies), so leaving together must stay clear too.
    """
    cell, setup, demo = demo_setup
    gaps = {}
    for together in (False, True):
        params = dataclasses.replace(setup.params, aubo_leaves_after_delta=not together)
        series, sc, base = simulated(setup, cell, demo, "photo", params)
        model = ClearanceModel(cell, base)
        tally, _ = monitor.analyse(model, series, sc, 0.1)
        d = tally.to_dict()
        assert tally.breaches == 0 and tally.contacts == 0, (together, d["min_at"])
        assert (d["min_at"]["delta_link"], d["min_at"]["aubo_link"]) == ("tool", "tube")
        gaps[together] = d["min_gap_m"]
    assert min(gaps.values()) >= model.min_separation_m
    assert abs(gaps[True] - gaps[False]) < 0.002, gaps


def separation_refusals(cell, series, sc, base, age_s=0.05):
    """Every pair the drivers' separation check (guarded.separation, the other robot's state age_s old) refuses
    along the simulated cycle: {(checking robot, own link, other link): (least clearance beyond the limit [m], t)}."""
    from aliquot_planner.guarded.peer import safety_params
    from aliquot_planner.guarded.separation import SeparationCheck

    sep = SeparationCheck(cell, base, safety_params(cell))
    td, qd = series["delta"]
    ta, qa = series["aubo"]
    stamps = np.array([c[0] for c in sc.changes])
    out = {}
    for i in range(0, len(td), 2):
        j = min(int(np.searchsorted(ta, td[i])), len(ta) - 1)
        k = int(np.searchsorted(stamps, td[i], side="right")) - 1
        if k < 0 or sc.changes[k][1] != "interaction":
            continue
        carrying = None if sc.changes[k][2] in (None, "none") else sc.changes[k][2]
        for robot, q, oq in (("delta", qd[i], qa[j]), ("aubo", qa[j], qd[i])):
            g = sep.check(robot, q[None], carrying if robot == "aubo" else None, oq,
                          carrying if robot == "delta" else None, age_s)
            key = (robot, g.own_link, g.other_link)
            if not g.ok and (key not in out or g.clearance_m < out[key][0]):
                out[key] = (g.clearance_m, float(td[i]))
    return out


@pytest.mark.xfail(strict=True, reason=(
    "issue 15 against this layout: the separation check grows the other robot by its link-speed cap x (state "
    "age + stopping time), 30-45 mm for the AUBO, while the meeting brings the delta's platform within ~25 mm of "
    "the AUBO's flange and wrist and the waiting tool within ~40 mm of the arriving tube; the cycle is refused "
    "(the measured pairs are in the issue's note). Strict: it fails the suite once the layout or the model is fixed."))
@pytest.mark.parametrize("strategy", ["photo", "motion"])
def test_the_cycle_passes_the_drivers_separation_check(demo_setup, strategy):
    cell, setup, demo = demo_setup
    series, sc, base = simulated(setup, cell, demo, strategy)
    refused = separation_refusals(cell, series, sc, base)
    assert refused == {}, {k: (round(v[0] * 1e3, 1), round(v[1], 2)) for k, v in refused.items()}
