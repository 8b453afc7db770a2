"""Fuzz: 10,000 hypothesis commands through the REAL validation + ZoneGuard + ARCS backend + emulator (TCP).

Afterwards EVERYTHING the emulator recorded is re-checked independently (zones.npz read directly, link axes
sampled densely, orientation and joint limits recomputed) and with the guard, each against the scenario that
was active when it was sent: zero out-of-zone motions may have reached the emulator.
"""
import os
import time

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from aliquot_aubo_driver.arcs_backend import ArcsBackend
from aliquot_aubo_driver.core import CoreParams, DriverCore
from aliquot_aubo_driver.testing import EmulatorProcess, clear_pose, independent_violations
from aliquot_aubo_driver.validation import TrajectoryCommand
from aliquot_planner.config import load_cell_config
from aliquot_planner.kinematics.aubo import JOINT_NAMES
from aliquot_planner.zones.guard import ZoneGuard

N_COMMANDS = int(os.environ.get("AUBO_FUZZ_N", "10000"))
CELL = load_cell_config()
SCEN = ["home", "dosing", "interaction"]
MUTATIONS = ["none"] * 15 + ["nan", "inf", "names_perm", "names_bad", "names_dup", "short", "times_back",
                            "times_dup", "stale", "future", "limit", "jump", "too_fast", "empty", "many"]

commands = st.fixed_dictionaries({
    "scenario": st.sampled_from(SCEN),
    "carrying": st.sampled_from([None, None, None, "rack", "tube"]),
    "first": st.tuples(*[st.floats(-0.45, 0.45)] * 6),     # step from the measured joints to point 0 [rad]
    "n": st.integers(1, 4),                                  # points
    "dt": st.floats(0.02, 0.6),                              # typical interval [s]
    "seed": st.integers(0, 2**32 - 1),                       # further steps and intervals (numpy, cheap)
    "mutation": st.sampled_from(MUTATIONS),
    "where": st.integers(0, 5),
})


def build(c, q_now, now, seq):
    """A TrajectoryCommand from the drawn recipe, relative to the measured joints."""
    rng = np.random.default_rng(c["seed"])
    steps = np.vstack([c["first"], rng.uniform(-0.45, 0.45, (c["n"] - 1, 6))])
    pts = [list(map(float, p)) for p in q_now + np.cumsum(steps, axis=0)]
    times = list(np.cumsum(c["dt"] * rng.uniform(0.5, 1.5, c["n"])))
    names = list(JOINT_NAMES)
    stamp = now
    m, w = c["mutation"], c["where"]
    if m == "nan":
        pts[-1][w] = float("nan")
    elif m == "inf":
        pts[0][w] = float("inf")
    elif m == "names_perm":                      # a valid permutation: positions permuted to match
        perm = [(i + w) % 6 for i in range(6)]
        names = [JOINT_NAMES[i] for i in perm]
        pts = [[p[i] for i in perm] for p in pts]
    elif m == "names_bad":
        names[w] = "elbow_joint"
    elif m == "names_dup":
        names[w] = names[(w + 1) % 6]
    elif m == "short":
        pts[-1] = pts[-1][:5]
    elif m == "times_back" and len(times) > 1:
        times[-1] = times[-2] - 0.01
    elif m == "times_dup" and len(times) > 1:
        times[-1] = times[-2]
    elif m == "stale":
        stamp = now - 30.0
    elif m == "future":
        stamp = now + 30.0
    elif m == "limit":
        pts[-1][w] = 3.2 if w % 2 else -3.2
    elif m == "jump":
        pts[0][w] += 1.0
    elif m == "too_fast":
        times = [t * 0.001 for t in times]
    elif m == "empty":
        pts, times = [], []
    elif m == "many":
        pts, times = pts * 40, [0.01 * (k + 1) for k in range(len(pts) * 40)]
    return TrajectoryCommand(names, pts, times, stamp_s=stamp, command_id=f"{seq}.0")


def test_fuzzed_commands_never_put_an_out_of_zone_motion_on_the_wire(zones_dir):
    guard = ZoneGuard.load(zones_dir, CELL)
    q0 = clear_pose(guard)
    # A fast arm (and near-instant braking) keeps 10,000 commands inside the test budget.
    fast = ["--v-max", *["10"] * 6, "--a-max", *["100000"] * 6]
    with EmulatorProcess("--q0", *map(str, q0), *fast) as emu:
        # 3 s: RPC timeouts have their own tests (test_aubo_driver_core); a loaded CI box stalled a 1 s one
        backend = ArcsBackend("127.0.0.1", emu.port, framing="sof", login=False, timeout_s=3.0)
        core = DriverCore(backend, guard, CELL.aubo, base=guard.base,
                          params=CoreParams(max_joint_speed_rad_s=10.0, max_joint_accel_rad_s2=1000.0,
                                            stop_accel_rad_s2=1e5, start_tolerance_rad=0.45))
        core.connect()
        core.set_scenario("dosing", None)
        ok, msg = core.enable(True)
        assert ok, msg
        sent: list[tuple[str, str | None, int]] = []       # (scenario, carrying, points) per accepted command
        tally = {"accepted": 0, "zone": 0, "other": 0, "aborted": 0}
        seq = [0]

        @settings(max_examples=N_COMMANDS, deadline=None, database=None, derandomize=True,
                  phases=[Phase.generate], suppress_health_check=list(HealthCheck))
        @given(c=commands)
        def one(c):
            seq[0] += 1
            core.set_scenario(c["scenario"], c["carrying"])
            snap = core.poll() if seq[0] % 50 == 1 else core.snapshot
            assert snap is not None and core.state != "FAULT", f"FAULT after {seq[0]} commands: {core.fault}"
            cmd = build(c, snap.q, time.time(), seq[0])
            out = core.handle_trajectory(cmd)
            if out.accepted:
                tally["accepted"] += 1
                sent.append((c["scenario"], c["carrying"], len(cmd.positions)))
                if tally["accepted"] % 250 == 1:        # some motions run to completion
                    deadline = time.monotonic() + 3.0
                    while core.state == "MOVING" and time.monotonic() < deadline:
                        core.poll()
                        time.sleep(0.005)
                core.stop("fuzz: next command")
            elif out.result == "aborted":
                tally["aborted"] += 1
            elif out.reason.startswith("zone check failed"):
                tally["zone"] += 1
            else:
                tally["other"] += 1

        t0 = time.perf_counter()
        one()
        elapsed = time.perf_counter() - t0
        assert core.state != "FAULT" and emu.proc.poll() is None
        rec = emu.motions()
        core.disconnect()
    print(f"\nfuzz: {seq[0]} commands in {elapsed:.1f} s: {tally}; {len(rec)} moveJoint recorded")
    assert seq[0] >= N_COMMANDS
    assert tally["accepted"] >= N_COMMANDS // 20 and tally["zone"] >= N_COMMANDS // 100, tally
    assert tally["aborted"] == 0
    # Split the record by accepted command (the driver sends one moveJoint per point, in order).
    assert len(rec) == sum(n for _, _, n in sent)
    k = 0
    bad = []
    groups: dict[tuple, list] = {}
    for scenario, carrying, n in sent:
        segs = [(r["q_from"], r["q"]) for r in rec[k:k + n]]
        k += n
        groups.setdefault((scenario, carrying), []).extend(segs)
        res = guard.check_path("aubo", np.array([segs[0][0]] + [s[1] for s in segs]), scenario, carrying=carrying)
        if not res.ok:
            bad.append(f"guard re-check: {res.reason}")
        for a, b in zip(segs, segs[1:], strict=False):
            if not np.allclose(a[1], b[0]):
                bad.append("recorded segments are not contiguous")
    for (scenario, carrying), segs in groups.items():
        bad += [f"{scenario}/{carrying}: {h}" for h in
                independent_violations(segs, scenario, carrying, zones_dir, CELL.aubo)]
    assert bad == []
