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
from aliquot_planner.demo import time_scale_of

ROOT = Path(__file__).resolve().parents[1]
RATE_S = {"delta": 0.02, "aubo": 0.05}


@pytest.fixture(scope="module")
def demo_setup(zones_dir):
    demo = yaml.safe_load((ROOT / "config" / "demo.yaml").read_text())
    p = ROOT / "config" / "cell.yaml"      # the demo runs cell.yaml's layout (Figure 26)
    cell = load_cell_config(p)
    setups = {}

    def setup_for(strategy: str):
        """The strategy's setup at the time scale the demo runs it at (demo.time_scale_of)."""
        k = time_scale_of(demo, strategy)
        if k not in setups:
            setups[k] = ex.load_setup(p, None, zones_dir, k, cell=cell, link_speed_cap=True)
        return setups[k]
    return cell, setup_for, demo


def simulated(setup, cell, demo, strategy, params=None, intervals=None):
    """Both robots' joint series as the drivers would publish them, and the scenarios in force (DES times);
    each motion's DES interval is appended to `intervals` when given."""
    if params is not None:
        setup = dataclasses.replace(setup, params=params)
    model = setup.model(strategy, 4.0, 2)
    a = demo.get("aubo_driver", {})
    v, acc = float(a.get("max_joint_speed_rad_s", 1.0)), float(a.get("max_joint_accel_rad_s2", 3.0))
    sim = plancheck.des.simulate(model, ex.tube_list(2))
    if intervals is not None:
        intervals.extend(iv for iv in sim.intervals if iv.motion is not None)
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
    cell, setup_for, demo = demo_setup
    series, sc, base = simulated(setup_for(strategy), cell, demo, strategy)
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
    cell, setup_for, demo = demo_setup
    setup = setup_for("photo")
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


def separation_refusals(cell, series, sc, base, intervals, age_s=0.05):
    """Every pair the drivers' separation check (guarded.separation, the other robot's state age_s old) refuses
    along the simulated cycle, checked where the drivers check it: the delta each streamed setpoint while it
    moves; the AUBO each trajectory's whole path when it accepts it, then its measured pose at each poll while
    it moves. ({(check, own link, other link): (least clearance beyond the limit [m], t)}, [the least clearance
    found [m], where])."""
    from aliquot_planner.guarded.peer import safety_params
    from aliquot_planner.guarded.separation import SeparationCheck

    sep = SeparationCheck(cell, base, safety_params(cell))
    stamps = np.array([c[0] for c in sc.changes])
    out, least = {}, [np.inf, None]

    def check(name, robot, path, t, q_other):
        k = int(np.searchsorted(stamps, t, side="right")) - 1
        if k < 0 or sc.changes[k][1] != "interaction":
            return
        carrying = None if sc.changes[k][2] in (None, "none") else sc.changes[k][2]
        g = sep.check(robot, path, carrying if robot == "aubo" else None, q_other,
                      carrying if robot == "delta" else None, age_s)
        key = (name, g.own_link, g.other_link)
        if g.clearance_m < least[0]:
            least[:] = [g.clearance_m, (key, round(t, 2))]
        if not g.ok and (key not in out or g.clearance_m < out[key][0]):
            out[key] = (g.clearance_m, t)

    def other_at(robot, t):
        to, qo = series["aubo" if robot == "delta" else "delta"]
        return qo[min(int(np.searchsorted(to, t - age_s)), len(to) - 1)]

    for robot in ("delta", "aubo"):
        t, q = series[robot]
        moving = np.r_[np.max(np.abs(np.diff(q, axis=0)), axis=1) > 1e-9, False]
        for i in np.flatnonzero(moving):
            check(robot, robot, q[i][None], float(t[i]), other_at(robot, t[i]))
    ta, qa = series["aubo"]
    for iv in intervals:
        a, b = np.searchsorted(ta, iv.t0), np.searchsorted(ta, iv.t1)
        if iv.robot == "aubo" and b > a + 1:
            check("aubo accepts " + iv.name, "aubo", qa[a:b], float(iv.t0), other_at("aubo", iv.t0))
    return out, least


@pytest.mark.parametrize("strategy", ["photo", "stop", "photo_motion", "motion"])
def test_the_cycle_passes_the_drivers_separation_check(demo_setup, strategy):
    """On cell.yaml's layout every strategy's cycle passes the check the drivers run in `interaction`, with the
    other robot's state 50 ms old (both drivers publish at 50 Hz: up to 20 ms, plus a loaded machine's latency;
    a motion refused only for an older state waits for a newer one, up to separation_hold_s)."""
    cell, setup_for, demo = demo_setup
    intervals = []
    series, sc, base = simulated(setup_for(strategy), cell, demo, strategy, intervals=intervals)
    refused, least = separation_refusals(cell, series, sc, base, intervals)
    assert refused == {}, {k: (round(v[0] * 1e3, 1), round(v[1], 2)) for k, v in refused.items()}
    assert sum(iv.robot == "aubo" for iv in intervals) > 5 and np.isfinite(least[0])
    print(f"{strategy}: least clearance beyond the separation {least[0] * 1e3:.1f} mm at {least[1]}")


def test_the_check_refuses_the_layout_the_cell_ran_before(demo_setup, zones_dir, tmp_path):
    """The same check on the sites and gripper the cell ran before (photography point (0.067, 0.20), new tips
    (0.24, 0.13), a 0.10 m gripper) refuses the meeting: the dosing head inside the tube passed 25 mm from the
    AUBO's flange. So the check above can fail."""
    _cell, _setup, demo = demo_setup
    text = (ROOT / "config" / "cell.yaml").read_text()
    for new, old in (("gripper_length_m: 0.16", "gripper_length_m: 0.10"),
                     ("photo_point_m: [0.12, 0.25, -0.85]", "photo_point_m: [0.067, 0.20, -0.85]"),
                     ("new_tips_m: [0.30, 0.20, -0.85]", "new_tips_m: [0.24, 0.13, -0.85]")):
        assert new in text, new
        text = text.replace(new, old)
    p = tmp_path / "cell.yaml"
    p.write_text(text)
    cell = load_cell_config(p)
    setup = ex.load_setup(p, None, zones_dir, time_scale_of(demo, "photo"), cell=cell, link_speed_cap=True)
    intervals = []
    series, sc, base = simulated(setup, cell, demo, "photo", intervals=intervals)
    refused, _ = separation_refusals(cell, series, sc, base, intervals)
    assert ("delta", "tool", "flange") in refused, sorted(refused)
