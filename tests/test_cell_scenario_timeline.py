"""The cycle's scenario timeline (Section 4.4): with the dosing scenario in use, interaction lasts from the
AUBO's arrival at the photography point (the meeting region) until it has carried the tube away, and the
rest of the cycle runs under dosing (or home); the shares come from the DES's switches."""
import dataclasses

import pytest

from aliquot_planner.cell import des
from aliquot_planner.cell import experiments as ex
from aliquot_planner.cell.plancheck import scenario_at, scenario_share


def test_share_and_state_of_a_timeline():
    tl = [(0.0, "dosing", None), (4.0, "interaction", "tube"), (6.0, "dosing", "tube"), (9.0, "home", None)]
    assert scenario_at(tl, -1.0) == ("interaction", None)
    assert scenario_at(tl, 5.0) == ("interaction", "tube")
    assert scenario_at(tl, 6.0) == ("dosing", "tube")
    assert scenario_share(tl, 10.0) == pytest.approx({"home": 0.1, "dosing": 0.7, "interaction": 0.2})
    assert scenario_share(tl, 5.0, 2.0) == pytest.approx({"home": 0.0, "dosing": 2 / 3, "interaction": 1 / 3})


@pytest.mark.parametrize("strategy", ["photo", "motion"])
def test_interaction_only_while_the_aubo_is_in_the_meeting_region(zones_dir, strategy):
    setup = ex.load_setup(None, None, zones_dir, 1.0)
    setup = dataclasses.replace(setup, params=dataclasses.replace(setup.params, use_dosing_scenario=True))
    model = setup.model(strategy, 4.0, 2)
    sim = des.simulate(model, ex.tube_list(2))
    t_end = max(iv.t1 for iv in sim.intervals)
    share = scenario_share(sim.scenarios, t_end)
    # the AUBO stays on the line until the delta has left it (aubo_leaves_after_delta): in `photo` the meeting
    # window is about half the cycle (50.9 % measured), the rest dosing (and home)
    assert 0.0 < share["interaction"] < 0.6 and share["dosing"] > 0.4, share
    # each interaction starts when the AUBO arrives at the photography point and ends after it left the line
    starts = [t for t, s, _ in sim.scenarios if s == "interaction"]
    arrivals = sorted(iv.t1 for iv in sim.intervals if iv.robot == "aubo" and iv.motion.name == "carry_to_photo")
    leaves = sorted(iv.t1 for iv in sim.intervals if iv.robot == "aubo" and iv.motion.name == "to_spent_rack")
    assert starts == pytest.approx(arrivals)
    ends = [t for t, s, _ in sim.scenarios if s == "dosing" and any(a < t for a in starts)]
    assert len(ends) >= len(leaves) and all(any(abs(e - x) < 1e-6 or e > x for e in ends) for x in leaves)
