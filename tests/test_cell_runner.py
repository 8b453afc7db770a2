"""One runner interface: the DES and the cell's runner (the sequencer's, with its ROS side replaced by a
recorder of calls that plays the drivers in real time) execute the same cycle script as the same action
sequence; and bad actions are refused."""
import dataclasses
import threading
import time

import numpy as np
import pytest

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import des
from aliquot_planner.cell import experiments as ex
from aliquot_planner.cell.runner import CellRunner, Runner, Waiter, run_scripts
from aliquot_planner.cell.trajectories import DriverLimits, TrajectoryPlanner
from aliquot_planner.config import load_cell_config
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()   # cell.yaml's layout (Figure 26), the one the demo runs
K = 10.0          # the cell runs 10x faster (speeds x10, dwell times / 10), as the demo does


class RecorderPort:
    """The sequencer's ROS side replaced by a recorder: every call is logged; a trajectory takes its last
    sample time (a driver that keeps time) and leaves the robot at its last point; the photograph is the next
    tube, stamped now; the plan is the coordinator's computation."""

    def __init__(self, model, tubes, waiter):
        self.model, self.tubes, self.waiter = model, tubes, waiter
        self.calls: list[tuple] = []
        self.q: dict[str, np.ndarray] = {}
        self.lock = threading.Lock()
        self.t0 = time.monotonic()

    def now(self):
        return time.monotonic() - self.t0

    def joints(self, robot):
        return self.q[robot].copy()

    def execute(self, robot, t, q, name, duration, start_at=None):
        with self.lock:
            self.calls.append(("execute", robot, name, len(t)))
        assert np.all(np.diff(t) > 0) and np.all(np.isfinite(q))
        if start_at is not None:                     # the driver starts it at its stamp
            assert start_at >= self.now(), (name, start_at, self.now())
            self.waiter.sleep(start_at - self.now())
        self.waiter.sleep(float(t[-1]))
        self.q[robot] = np.asarray(q[-1], dtype=float)

    def publish_scenario(self, scenario, carrying):
        with self.lock:
            self.calls.append(("scenario", scenario, carrying))

    def scenario_adopted(self, scenario, carrying):
        return True

    def photograph(self, k, t_arrive):
        src = self.tubes[k]
        return cy.TubeInfo(src.tube_id, self.now(), tuple(src.levels_m), src.aliquot_count, src.aliquot_volume_m3)

    def plan(self, k, info):
        return self.model.plan(info), {"plan_mode": "recorded"}

    def publish_tip(self, k, position, tube_id):
        with self.lock:
            self.calls.append(("tip", k, tube_id))

    def publish_mark(self, name, tube, t, values):
        with self.lock:
            self.calls.append(("mark", name, tube))


@pytest.mark.parametrize("strategy,delay", [("photo", 4.0), ("motion", 4.0), ("pipeline", 2.0)])
def test_des_and_cell_runner_execute_the_same_actions(strategy, delay, zones_dir):
    setup = ex.load_setup(cell=CELL, zones_dir=zones_dir, time_scale=K)
    # the DES without the cell's measured software latencies: the recorder has none
    setup = dataclasses.replace(setup, params=dataclasses.replace(setup.params, motion_latency_s=0.0))
    model = setup.model(strategy, delay, 1)
    tubes = ex.tube_list(1)
    sim = des.DesRunner(model, tubes)
    des.simulate(model, tubes, sim)

    waiter = Waiter()
    port = RecorderPort(model, tubes, waiter)
    planner = TrajectoryPlanner(CELL, model, DriverLimits(aubo_joint_speed_rad_s=30.0, aubo_joint_accel_rad_s2=300.0,
                                                          aubo_max_points=64, sample_dt_s=0.05,
                                                          goto_speed_rad_s=2.0))
    # the robots start where the scripts start them (their first GoTo is then a no-op)
    port.q["delta"] = planner.goto("delta", model.layout.new_tips, None, np.zeros(3))[1][-1]
    port.q["aubo"] = planner.goto("aubo", model.aubo_start, model.params.grip_turn_spent_rack_rad,
                                  np.zeros(6))[1][-1]
    guard = ZoneGuard.load(zones_dir, CELL)      # the scenario switches are checked as in the cell
    cell = CellRunner(port, waiter, planner, guard, K, event_timeout_s=5.0, scenario_timeout_s=2.0)
    errors = run_scripts(cell, model, waiter)
    assert errors == []
    for robot in ("aubo", "delta"):
        assert cell.actions(robot) == sim.actions(robot), robot
    # what the recorder saw: one trajectory per moving Move, the marks, the tip, the scenario switches
    moves = [a for a in sim.log if a[1] == "move"]
    sent = [c for c in port.calls if c[0] == "execute"]
    assert {c[2] for c in sent} <= {a[2] for a in moves} | {"goto_delta", "goto_aubo"}
    assert ("mark", cy.CYCLE_END, 0) in port.calls and ("tip", 0, tubes[0].tube_id) in port.calls
    switches = [a[2] for a in sim.log if a[1] == "set_scenario"]
    assert [c[1] for c in port.calls if c[0] == "scenario"][:1] == [switches[0][0]]
    # the cell's cycle (photograph -> release) is never shorter than the DES's (its waits only add)
    c_des = sim.res.cycle_times()[0] * K
    c_cell = cell.tubes[0]["cycle_s"]
    assert c_cell >= c_des - 0.02 * K


def test_unknown_actions_are_refused():
    class Odd:
        pass

    class Named:
        kind = "teleport"

    for act in (Odd(), Named(), object()):
        with pytest.raises(TypeError):
            Runner().dispatch("aubo", act)
    with pytest.raises(NotImplementedError):
        Runner().dispatch("aubo", cy.Now())
