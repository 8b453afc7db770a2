"""Fuzz: >= 10,000 hypothesis-generated commands (NaN, inf, wrong names and lengths, out of range, stale and
future stamps, huge jumps, bursts, Cartesian targets, stops) through the REAL validation + ZoneGuard + Modbus
backend (TCP frames) into the emulator, while the control loop streams. Afterwards everything the emulator
recorded is re-checked against the zones independently: zero out-of-zone setpoints, and the core stayed up."""
from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.emulator import DeltaDevice
from aliquot_delta_driver.modbus_backend import ModbusBackend
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.streaming import platform_to_tool_tip
from aliquot_delta_driver.testing import axis_points_outside, find_test_poses, recheck_events
from aliquot_delta_driver.validation import JOINT_NAMES, Limits, TrajectoryCommand
from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()
RM = load_register_map()
G = CELL.delta
LIMITS = (G.joint_min, G.joint_max)
N_EXAMPLES = 4000         # each example is a burst of 2..4 commands: >= 10,000 commands in total
MIN_COMMANDS = 10_000

wild = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5.0, 5.0),
                 st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0]))
names = st.one_of(st.permutations(list(JOINT_NAMES)), st.lists(st.sampled_from(["theta1", "theta2", "theta3",
                  "theta4", "", "joint_1"]), min_size=0, max_size=4))
stamp = st.one_of(st.just(0.0), st.floats(-3.0, 3.0).map(lambda age: ("age", age)), wild)

raw_cmd = st.tuples(st.just("raw"), names, st.lists(st.lists(wild, min_size=0, max_size=4), min_size=0, max_size=5),
                    st.lists(wild, min_size=0, max_size=5), stamp)
# Points relative to the measured position: a first point near it (or a huge jump), then steps of up to
# 0.6 rad at sane to too-fast timing, so many reach the zone check and some break the speed limit.
vec = st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6))
near = st.one_of(st.tuples(st.floats(-0.04, 0.04), st.floats(-0.04, 0.04), st.floats(-0.04, 0.04)), vec)
# Mostly fresh stamps (0 = unstamped is refused, and is in `stamp`), so many reach the zone check.
rel_stamp = st.one_of(st.just(("age", 0.0)), st.floats(-0.3, 0.9).map(lambda age: ("age", age)), stamp)
rel_cmd = st.tuples(st.just("relative"), st.permutations(list(JOINT_NAMES)), near, st.floats(0.0, 0.3),
                    st.lists(st.tuples(vec, st.floats(0.05, 0.6)), min_size=0, max_size=4), rel_stamp)
cart_cmd = st.tuples(st.just("cartesian"), st.tuples(wild, wild, wild), st.floats(0.0, 1.0), stamp,
                     st.sampled_from(["cell", "cell", "world", ""]))
# Straight at a known out-of-zone pose, part or all of the way: the zone check decides.
toward_cmd = st.tuples(st.just("toward"), st.one_of(st.floats(0.6, 1.0), st.floats(0.02, 1.0)), st.floats(0.2, 2.0), st.integers(1, 6))
control = st.sampled_from([("stop",), ("enable",), ("wait",)])
command = st.one_of(raw_cmd, rel_cmd, rel_cmd, toward_cmd, cart_cmd, control)


class Rig:
    def __init__(self, guard, q_in, q_out):
        self.q_out = np.asarray(q_out)
        self.dev = DeltaDevice(RM, joint_limits=LIMITS, initial_theta=q_in)
        self.dev.start()
        port = self.dev.serve_tcp()
        be = ModbusBackend(RM, transport="tcp", host="127.0.0.1", port=port, timeout_s=0.2, retries=1)
        self.core = DriverCore(be, CELL, Limits(G.joint_min, G.joint_max, 3.0), CoreParams(), guard=guard)
        self.core.connect()
        self.core.start_loop()
        self.core.set_active(True)
        self.core.set_scenario("dosing", None)
        assert self.core.enable(True)[0]
        self.results = Counter()
        self.commands = 0

    def close(self):
        self.core.release()
        self.dev.close()


@pytest.fixture(scope="module")
def rig(zones_dir):
    guard = ZoneGuard.load(zones_dir, CELL)
    q_in, q_out = find_test_poses(guard, CELL, "dosing")
    r = Rig(guard, q_in, q_out)
    try:
        yield r
    finally:
        r.close()


def _stamp(s, now):
    return now - s[1] if isinstance(s, tuple) else s


def run_one(r: Rig, c) -> None:
    core = r.core
    now = time.time()
    kind = c[0]
    if kind == "stop":
        ok, why = core.stop()
    elif kind == "enable":
        ok, why = core.enable(True)
    elif kind == "wait":
        time.sleep(0.01)  # let the stream run
        ok, why = True, "waited"
    elif kind == "raw":
        _, nm, pts, ts, s = c
        ok, why = core.submit_trajectory(TrajectoryCommand(list(nm), pts, ts, _stamp(s, now), "raw"))
    elif kind == "toward":
        _, frac, duration, n = c
        q = np.asarray(core.snapshot()["theta"])
        goal = q + frac * (r.q_out - q)
        f = np.arange(1, n + 1) / n
        pts = [list(q + x * (goal - q)) for x in f]
        ok, why = core.submit_trajectory(TrajectoryCommand(list(JOINT_NAMES), pts, list(f * duration), time.time(), "tw"))
    elif kind == "relative":
        _, nm, first, t0, steps, s = c
        q = np.asarray(core.snapshot()["theta"])
        pos, times = [q + np.asarray(first)], [t0]
        for d, dt in steps:
            pos.append(pos[-1] + np.asarray(d))
            times.append(times[-1] + dt)
        order = [JOINT_NAMES.index(n) for n in nm]
        ok, why = core.submit_trajectory(TrajectoryCommand(list(nm), [[p[i] for i in order] for p in pos], times,
                                                           _stamp(s, now), "rel"))
    else:
        _, off, scale, s, frame = c
        q = np.asarray(core.snapshot()["theta"])
        tip = platform_to_tool_tip(dk.fk(q, G)[0], G)
        with np.errstate(all="ignore"):
            target = tip + scale * 0.1 * np.asarray(off, dtype=float)
        ok, why = core.submit_cartesian(target, _stamp(s, now), "cart", frame_id=frame)
    assert isinstance(ok, bool) and isinstance(why, str) and why
    assert "internal error" not in why, why
    r.commands += 1
    r.results[(kind, "accepted" if ok else why.split(":")[0][:40])] += 1


def test_fuzzed_commands_never_put_an_out_of_zone_setpoint_on_the_wire(rig, zones_dir):
    @settings(max_examples=N_EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
    @given(st.integers(0, 4).map(lambda i: i == 0), st.lists(command, min_size=2, max_size=4))
    def burst(stop_first, cmds):
        if stop_first and rig.core.motion is not None:
            rig.core.stop()  # free the arm so more commands reach validation and the guard
        for c in cmds:
            run_one(rig, c)

    burst()
    core, dev = rig.core, rig.dev
    deadline = time.monotonic() + 5.0
    while core.motion is not None and time.monotonic() < deadline:
        time.sleep(0.02)
    # The core stayed up: loop alive, link up, no fault (a fault would mean something bad reached the arm).
    assert core._thread is not None and core._thread.is_alive()
    assert core.backend.connected and core.fault is None, core.fault
    assert dev.alarm == 0
    assert rig.commands >= MIN_COMMANDS, rig.commands
    accepted = sum(v for (k, res), v in rig.results.items()
                   if res == "accepted" and k in ("raw", "relative", "toward", "cartesian"))
    zone_refusals = sum(v for (_, res), v in rig.results.items() if res.startswith("zone check failed"))
    assert accepted >= 20 and zone_refusals >= 20, rig.results.most_common(25)
    # Independent re-check of everything the emulated arm received, with a freshly loaded guard.
    n, problems = recheck_events(list(dev.events), ZoneGuard.load(zones_dir, CELL), "dosing", LIMITS)
    assert n == len(dev.setpoints) and n > 150   # most motions are stopped by the next burst: 1-2 setpoints each
    assert problems == [], problems[:5]
    outside = axis_points_outside(list(dev.events), zones_dir, "dosing", CELL)
    assert outside == [], outside[:5]
    print(f"\nfuzz: {rig.commands} commands, {accepted} motions accepted, {zone_refusals} refused by the zones, "
          f"{n} setpoints re-checked; top results {rig.results.most_common(8)}")
