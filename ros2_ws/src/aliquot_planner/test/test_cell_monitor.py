"""The contact monitor's core (aliquot_planner.cell.monitor): online (sample by sample) = offline (whole
series), episodes counted once, the payload switched by the Scenario in force, per-pair and per-scenario figures."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aliquot_planner.cell import monitor
from aliquot_planner.cell.contact import ClearanceModel
from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import delta as dk

CELL = load_cell_config()
BASE = np.array([-0.25, 0.0, -1.13])
MODEL = ClearanceModel(CELL, BASE, 0.010)
Q_UP = np.array([0.0, 1.2, -1.0, 0.0, 0.0, 0.0])
Q_AWAY = np.array([math.pi, 0.6, -0.5, 0.0, 0.0, 0.0])     # folded toward -x: 45 mm under a tip at (-0.25, 0, -0.85)


def _theta(tip):
    th, ok = dk.ik(np.asarray(tip, float) + [0.0, 0.0, CELL.delta.tool_length], CELL.delta)
    assert bool(ok)
    return th


def _series(td, ta, x_of_t, z_of_t=lambda t: -0.85, q=Q_UP):
    """The delta's tip sweeping (x_of_t, 0, z_of_t), the AUBO still at q."""
    qd = np.array([_theta([x_of_t(t), 0.0, z_of_t(t)]) for t in td])
    return {"delta": (np.asarray(td, float), qd), "aubo": (np.asarray(ta, float), np.repeat(q[None], len(ta), 0))}


@settings(max_examples=15, deadline=None)
@given(phase=st.floats(0.0, 0.019), switch=st.floats(0.2, 1.8))
def test_online_equals_offline(phase, switch):
    td = np.arange(0.0, 2.0, 0.02)
    ta = np.arange(phase, 2.0, 0.05)
    sr = _series(td, ta, lambda t: 0.35 - 0.25 * t)
    sc = monitor.Scenarios()
    sc.add(-1.0, "interaction", None)
    sc.add(switch, "interaction", "tube")
    off, _gaps = monitor.analyse(MODEL, sr, sc, 0.1)
    core = monitor.MonitorCore(MODEL, 0.1)
    core.set_scenario(-1.0, "interaction", None)
    core.set_scenario(switch, "interaction", "tube")
    for t, robot, i in sorted([(t, "delta", i) for i, t in enumerate(td)] + [(t, "aubo", i) for i, t in enumerate(ta)]):
        core.add(robot, t, sr[robot][1][i])
    on = core.tally
    assert on.samples == off.samples and on.uncovered == off.uncovered
    assert math.isclose(on.least.gap_m, off.least.gap_m, abs_tol=1e-12) and on.least.t_s == off.least.t_s
    assert on.by_pair == off.by_pair and on.contacts == off.contacts and on.breaches == off.breaches
    assert {k: v.gap_m for k, v in on.by_scenario.items()} == {k: v.gap_m for k, v in off.by_scenario.items()}


def test_episodes_are_counted_once_and_the_payload_follows_the_scenario():
    """The tip dips twice onto the AUBO's base (45 mm above it, 100 mm down): two breach and two contact episodes."""
    td = np.arange(0.0, 4.0, 0.02)
    ta = np.arange(0.0, 4.0, 0.05)
    sr = _series(td, ta, lambda t: -0.25, lambda t: -0.85 - 0.1 * math.sin(math.pi * t / 2.0) ** 2, Q_AWAY)
    sc = monitor.Scenarios()
    sc.add(0.0, "dosing", None)
    sc.add(3.0, "interaction", "rack")
    tally, gaps = monitor.analyse(MODEL, sr, sc, 0.1)
    assert gaps == {"delta": [], "aubo": []}
    assert tally.least.gap_m < -0.05 and tally.contacts == 2 and tally.breaches == 2
    kinds = [e.kind for e in tally.events]
    assert kinds.count("breach") == tally.breaches and kinds.count("contact") == tally.contacts
    # a breach starts no later than the contact it leads to, above the contact's gap
    first_b = next(e for e in tally.events if e.kind == "breach")
    first_c = next(e for e in tally.events if e.kind == "contact")
    assert first_b.t_s <= first_c.t_s and first_b.where.gap_m < MODEL.min_separation_m
    assert set(tally.by_scenario) <= {"dosing", "interaction"}
    assert set(tally.by_scenario) == {"dosing", "interaction"}
    assert any(k.endswith("/rack") for k in tally.by_pair) and tally.by_scenario["interaction"].carrying == "rack"
    assert tally.by_scenario["dosing"].carrying == "none"
    assert tally.by_pair[f"{tally.least.delta_link}/{tally.least.aubo_link}"] == tally.least.gap_m


def test_uncovered_instants_are_counted_not_evaluated():
    td = np.concatenate([np.arange(0.0, 0.5, 0.02), np.arange(1.3, 2.0, 0.02)])   # the delta silent 0.5..1.3 s
    ta = np.arange(0.0, 2.0, 0.05)
    sr = _series(td, ta, lambda t: 0.3)
    tally, gaps = monitor.analyse(MODEL, sr, monitor.Scenarios(), 0.1)
    assert len(gaps["delta"]) == 1 and gaps["delta"][0][1] - gaps["delta"][0][0] > 0.79
    assert tally.uncovered == int(np.count_nonzero((ta > 0.48) & (ta < 1.3)))
    u = np.union1d(td, ta)
    in_span = np.count_nonzero((u >= max(td[0], ta[0])) & (u <= min(td[-1], ta[-1])))
    assert tally.samples == in_span - tally.uncovered
    assert tally.by_scenario and set(tally.by_scenario) == {monitor.UNKNOWN}


def test_a_scenario_arriving_after_its_instants_is_counted():
    core = monitor.MonitorCore(MODEL, 0.1)
    assert core.set_scenario(0.0, "interaction", None)
    for k in range(20):
        core.add("delta", 0.02 * k, _theta([0.3, 0.0, -0.85]))
        core.add("aubo", 0.02 * k + 0.001, Q_AWAY)
    assert core.pairer.t_done > 0.3
    assert not core.set_scenario(0.1, "interaction", "tube")
    assert core.late_scenarios == 1 and core.max_scenario_late_s > 0.2
