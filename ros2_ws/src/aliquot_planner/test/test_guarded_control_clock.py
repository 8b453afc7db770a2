"""The framework's lease (one holder, refusals naming it, lapse) and its stamp clock (a wall-clock step moves
neither a command's age nor the judgement: a delayed command stays stale)."""
import numpy as np
import pytest

from aliquot_planner.guarded.clock import SteadyWallClock
from aliquot_planner.guarded.control import ControlLease
from aliquot_planner.guarded.validation import CommandRejected, Limits, check_stamp

LIM = Limits(q_min=np.zeros(1), q_max=np.ones(1), v_max=np.ones(1), max_age_s=1.0, max_future_s=0.5)


class Clocks:
    """Settable wall and monotonic clocks [s]."""

    def __init__(self):
        self.wall, self.mono = 1000.0, 50.0


def test_a_second_commander_is_refused_with_the_holder_named_and_a_lease_lapses():
    c = Clocks()
    lease = ControlLease(lambda: c.mono, max_lease_s=10.0)
    assert "no commander holds control" in lease.refusal("/aliquot/sequencer")
    assert lease.claim("/aliquot/sequencer", 2.0)[0]
    assert lease.refusal("/aliquot/sequencer") is None
    ok, why = lease.claim("/aliquot/panel", 2.0)
    assert not ok and "/aliquot/sequencer" in why
    assert "/aliquot/sequencer" in lease.refusal("/aliquot/panel")
    assert "/aliquot/panel" in lease.refusal("/aliquot/sequencer", others=["/aliquot/panel"])
    c.mono += 1.5
    assert lease.claim("/aliquot/sequencer", 2.0)[1].startswith("renewed")
    c.mono += 1.9
    assert lease.lapsed() is None
    c.mono += 0.2
    assert lease.lapsed() == "/aliquot/sequencer" and lease.holder is None
    assert lease.claim("/aliquot/panel", 2.0)[0]


@pytest.mark.parametrize("holder, lease_s", [("sequencer", 2.0), ("/a", 0.0), ("/a", -1.0), ("/a", float("nan")),
                                             ("/a", 11.0)])
def test_bad_claims_are_refused(holder, lease_s):
    assert not ControlLease(lambda: 0.0, max_lease_s=10.0).claim(holder, lease_s)[0]


def test_only_the_holder_releases():
    lease = ControlLease(lambda: 0.0)
    lease.claim("/a", 1.0)
    assert not lease.release("/b")[0] and lease.holder == "/a"
    assert lease.release("/a")[0] and lease.holder is None


def test_a_wall_clock_step_back_does_not_make_a_delayed_command_fresh():
    c = Clocks()
    clock = SteadyWallClock(wall=lambda: c.wall, mono=lambda: c.mono)
    stamp = c.wall                   # sent now ...
    c.wall += 3.0
    c.mono += 3.0                    # ... arrives 3 s later
    c.wall -= 3.0                    # and the wall clock steps back by 3 s: a wall-clock check would see age 0
    assert abs(c.wall - stamp) < 1e-9
    with pytest.raises(CommandRejected, match="stale"):
        check_stamp(stamp, clock.now(), LIM)
    assert clock.skew_s() == pytest.approx(-3.0)


def test_a_wall_clock_step_forward_does_not_age_a_fresh_command():
    c = Clocks()
    clock = SteadyWallClock(wall=lambda: c.wall, mono=lambda: c.mono)
    c.mono += 0.1
    stamp = clock.now()
    c.wall += 3600.0
    check_stamp(stamp, clock.now(), LIM)
