"""Delta driver link figures (prints, asserts nothing): RTU setpoint round trip at 115200 baud over a paced
pty pair to delta_emulator (its own process), achieved streaming rate against the line's limit for the
frames used, the driver core's 100 Hz stream, and the ZoneGuard cost per motion.

Run: source scripts/env.sh && python bench/delta_link.py
"""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.modbus_backend import ModbusBackend
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.streaming import sample
from aliquot_delta_driver.testing import start_emulator
from aliquot_delta_driver.validation import Limits, TrajectoryCommand
from aliquot_msgs_py.pty_pair import PtyPair
from aliquot_msgs_py.testing import Processes
from aliquot_planner.config import load_cell_config, repo_root

BAUD = 115200


def frame_bytes(rm) -> dict[str, int]:
    """RTU frame sizes of one control tick: FC16 (targets+start+heartbeat) and FC04 (state block)."""
    n_write = rm.encode_block({**{n: 0.0 for n in rm.roles["targets"]}, rm.roles["start"]: 0,
                               rm.roles["heartbeat"]: 0})[1]
    names = [rm.roles[r] for r in ("status_enabled", "status_moving", "status_in_position", "status_alarm",
                                   "alarm_code", "start_ack", "device_heartbeat")] + rm.roles["actuals"]
    _, _, n_read = rm.block(names)
    return {"fc16_req": 9 + 2 * len(n_write), "fc16_resp": 8, "fc04_req": 8, "fc04_resp": 5 + 2 * n_read}


def line_time(nbytes: int, frames: int, char_bits: int) -> float:
    """Seconds on the wire for nbytes in `frames` frames, each followed by the 3.5-character silence."""
    return (nbytes + 3.5 * frames) * char_bits / BAUD


def pct(v, q):
    return float(np.percentile(v, q))


def main() -> None:
    rm = load_register_map()
    cell = load_cell_config()
    fb = frame_bytes(rm)
    cb = rm.link.char_bits
    print(f"frames per tick (bytes): {fb}; {cb} bits/char at {BAUD} baud")
    with tempfile.TemporaryDirectory() as tmp, PtyPair(baudrate=BAUD, char_bits=cb) as pp, Processes() as procs:
        start_emulator(procs, Path(tmp) / "emu.log", serial=pp.a)
        be = ModbusBackend(rm, transport="rtu", serial_port=pp.b, timeout_s=0.2, retries=1)
        be.connect()
        be.set_enabled(True)
        q = (0.35, 0.35, 0.35)
        hb = 1
        # 1. Round trips: one setpoint write (FC16) and one state read (FC04).
        w, r = [], []
        for seq in range(1, 401):
            hb += 1
            t0 = time.perf_counter()
            be._write({**dict(zip(rm.roles["targets"], q, strict=True)), rm.roles["start"]: seq,
                       rm.roles["heartbeat"]: hb})
            t1 = time.perf_counter()
            be.read_state()
            t2 = time.perf_counter()
            w.append(t1 - t0)
            r.append(t2 - t1)
        wl = line_time(fb["fc16_req"] + fb["fc16_resp"], 2, cb)
        rl = line_time(fb["fc04_req"] + fb["fc04_resp"], 2, cb)
        print(f"setpoint round trip FC16 over RTU: mean {statistics.mean(w)*1e3:.2f} ms, p50 {pct(w,50)*1e3:.2f}, "
              f"p99 {pct(w,99)*1e3:.2f} ms (line time {wl*1e3:.2f} ms)")
        print(f"state read FC04 over RTU: mean {statistics.mean(r)*1e3:.2f} ms, p50 {pct(r,50)*1e3:.2f}, "
              f"p99 {pct(r,99)*1e3:.2f} ms (line time {rl*1e3:.2f} ms)")
        # 2. Back-to-back streaming: full ticks (FC16 + FC04), then setpoints only (FC16).
        for label, with_read, limit_s in (("setpoint + state (FC16+FC04)", True, wl + rl),
                                          ("setpoints only (FC16)", False, wl)):
            n, t0, ticks = 0, time.perf_counter(), []
            while time.perf_counter() - t0 < 3.0:
                hb += 1
                n += 1
                ta = time.perf_counter()
                be._write({**dict(zip(rm.roles["targets"], q, strict=True)), rm.roles["start"]: (n + 1000) & 0xFFFF,
                           rm.roles["heartbeat"]: hb})
                if with_read:
                    be.read_state()
                ticks.append(time.perf_counter() - ta)
            rate = n / (time.perf_counter() - t0)
            med = 1.0 / pct(ticks, 50)
            print(f"streaming {label}: {rate:.1f} /s achieved ({med:.1f} /s at the median tick), line limit "
                  f"{1/limit_s:.1f} /s -> {100*rate*limit_s:.0f} % of the line ({100*med*limit_s:.0f} % at the median)")
        be.close()

        # 3. The driver core streaming a 2 s motion at 100 Hz over the same line (no zone check here:
        #    the guard figure is below).
        class _Pass:
            def check_path(self, *a, **k):
                from types import SimpleNamespace
                return SimpleNamespace(ok=True, reason="", sample_index=None, link=None, cell=None)
        be = ModbusBackend(rm, transport="rtu", serial_port=pp.b, timeout_s=0.2, retries=1)
        core = DriverCore(be, cell, Limits(cell.delta.joint_min, cell.delta.joint_max, 3.0), CoreParams(), guard=_Pass())
        core.connect()
        core.start_loop()
        core.set_active(True)
        core.set_scenario("home", None)
        print("enable:", core.enable(True))
        q0 = np.array(core.device.theta)
        pts = [list(q0 + s * np.array([0.3, 0.2, 0.1])) for s in np.linspace(0.05, 1.0, 40)]
        sp0 = be.stats().setpoints
        t0 = time.perf_counter()
        ok, why = core.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], pts,
                                                           list(np.linspace(0.05, 1.0, 40) * 2.0), time.time(), "bench"))
        while core.motion is not None and time.perf_counter() - t0 < 10:
            time.sleep(0.01)
        el = time.perf_counter() - t0
        n_sp = be.stats().setpoints - sp0
        print(f"core 100 Hz stream of a 2.0 s motion: {ok} {why}; {n_sp} setpoints written in {el:.2f} s "
              f"(200 planned), result {core.last_result}, loop overruns {core.loop_overruns} of {core.ticks} ticks, "
              f"link {be.stats().as_dict()}")
        core.release()

    # 4. ZoneGuard cost per motion (the check the driver runs on the sampled 100 Hz path, from q_now).
    try:
        from aliquot_planner.zones.guard import ZoneGuard
        t0 = time.perf_counter()
        guard = ZoneGuard.load(repo_root() / "build" / "zones", cell)
        print(f"ZoneGuard.load: {(time.perf_counter() - t0)*1e3:.0f} ms")
    except Exception as exc:  # noqa: BLE001
        print(f"ZoneGuard cost: not measured ({exc})")
        return
    from aliquot_delta_driver.testing import find_test_poses
    from aliquot_planner.kinematics import delta as dk
    q_in, q_out = find_test_poses(guard, cell, "dosing")
    p_in = dk.fk(q_in, cell.delta)[0]
    far = None
    for dp in ([0.1, 0.1, 0.05], [0.1, -0.1, 0.05], [0.05, 0.15, 0.0], [0.1, 0.0, -0.1], [0.05, 0.05, 0.05]):
        th, ok = dk.ik(p_in + np.array(dp), cell.delta)
        if ok and guard.check_path("delta", np.vstack([q_in, th]), "dosing").ok:
            far = th
            break
    cases = [("0.03 rad in 0.6 s", q_in + 0.03, 0.6), ("to the out-of-zone pose in 2 s (refused)", q_out, 2.0)]
    if far is not None:
        cases.insert(1, (f"{np.max(np.abs(far - q_in)):.2f} rad in 2 s", far, 2.0))
    for name, goal, dur in cases:
        knots = np.vstack([q_in, goal])
        path = np.vstack([knots[:1], sample(np.array([0.0, dur]), knots, 100.0)])
        dts = []
        for _ in range(30):
            t0 = time.perf_counter()
            res = guard.check_path("delta", path, "dosing")
            dts.append(time.perf_counter() - t0)
        print(f"ZoneGuard.check_path per motion, {name}: {len(path)} setpoints -> {res.n_samples} checked samples, "
              f"mean {statistics.mean(dts)*1e3:.2f} ms, max {max(dts)*1e3:.2f} ms, ok={res.ok}")


if __name__ == "__main__":
    main()
