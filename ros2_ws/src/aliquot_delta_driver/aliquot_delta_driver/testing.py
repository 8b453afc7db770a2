"""Helpers for tests and benchmarks: start delta_emulator as a process and talk to its control socket,
and re-check recorded setpoints against the zones independently of the driver.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from aliquot_delta_driver.emulator import ControlClient
from aliquot_delta_driver.register_map import default_map_path


def start_emulator(procs, log: Path, *, tcp: bool = False, serial: str | None = None,
                   record: Path | None = None, register_map: Path | None = None, timeout: float = 60.0,
                   initial_theta=None, extra_args: list[str] | None = None) -> tuple[object, dict, ControlClient]:
    """Start delta_emulator (TCP on a free port, or RTU on `serial`) with a control socket; extra_args are
    appended (e.g. ["--arm-model", "dynamic"]).

    procs is an aliquot_msgs_py.testing.Processes; returns (process, ready info, control client).
    """
    argv = ["delta_emulator", "--register-map", str(register_map or default_map_path()),
            "--control", "127.0.0.1:0"]
    argv += ["--tcp", "127.0.0.1:0"] if tcp else ["--serial", str(serial)]
    if record is not None:
        argv += ["--record", str(record)]
    if initial_theta is not None:
        argv += ["--initial-theta=" + ",".join(f"{float(v):.9f}" for v in initial_theta)]
    argv += list(extra_args or [])
    proc = procs.start(argv, log=log)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists():
            for line in log.read_text().splitlines():
                if line.startswith("{") and '"ready"' in line:
                    info = json.loads(line)
                    return proc, info, ControlClient("127.0.0.1", info["control_port"])
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f"delta_emulator did not start: {log.read_text() if log.exists() else '(no log)'}")


def read_record(path: Path) -> list[dict]:
    """Every event of an emulator --record file."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def recheck_events(events: list[dict], guard, scenario: str, joint_limits) -> tuple[int, list[str]]:
    """Independently re-check what reached the emulated arm: (setpoints checked, violations).

    Every setpoint must be finite and inside the joint limits, and the joint-space segment the arm was
    told to travel must stay in the scenario's zone: from the previous accepted setpoint, or, at the start
    and after a stop, alarm or servo change, from the measured position the emulator logged with it.
    """
    problems: list[str] = []
    lo, hi = joint_limits
    prev = None
    n = 0
    for rec in events:
        if rec.get("event") != "setpoint":
            if rec.get("event") in ("quick_stop", "alarm", "servo_on", "servo_off", "alarm_reset"):
                prev = None
            continue
        n += 1
        q = np.asarray(rec["theta"], dtype=float)
        if not np.all(np.isfinite(q)) or np.any(q < lo) or np.any(q > hi):
            problems.append(f"setpoint seq {rec.get('seq')} {q.tolist()} outside the joint limits")
            prev = None
            continue
        if not rec.get("accepted", False):
            continue
        start = np.asarray(rec["actual"], dtype=float) if prev is None else prev
        res = guard.check_path("delta", np.vstack([start, q]), scenario, carrying=None)
        if not res.ok:
            problems.append(f"setpoint seq {rec.get('seq')} {q.tolist()} (from {start.tolist()}): {res.reason}")
        prev = q
    return n, problems


def find_test_poses(guard, cell, scenario: str = "dosing"):
    """(q_in, q_out): joint angles of a pose whose neighbourhood (±0.03 rad) passes `scenario`, and of a
    reachable pose that fails it, found by scanning tool-tip positions (robust to zone rebuilds)."""
    from aliquot_planner.kinematics import delta as dk

    g = cell.delta
    q_in = q_out = None
    # the dosing zone is the delta's work at the layout's sites (zones/dosing_work.py): try those first
    lay = cell.section("layout")
    sites = [np.asarray(lay[k], float) + [0.0, 0.0, g.tool_length] for k in ("new_tips_m", "used_tips_m",
                                                                           "small_tubes_m") if k in lay]
    grid = [np.array([x, y, z]) for x in (0.15, 0.20, 0.10, 0.25, 0.05) for z in (-0.80, -0.75, -0.85, -0.70, -0.90)
            for y in (0.0, 0.05, -0.05, 0.10, -0.10)]
    for p in [*sites, *grid]:
        th, ok = dk.ik(p, g)
        if not ok or not dk.within_limits(th, g):
            continue
        box = th + 0.03 * np.array([[0, 0, 0], [1, 1, 1], [-1, -1, -1], [1, -1, 0], [0, 1, -1]])
        if guard.check_path("delta", box, scenario).ok:
            q_in = th
            break
    for x in (-0.25, -0.30, -0.20, -0.35):
        for z in (-0.80, -0.85, -0.75):
            th, ok = dk.ik(np.array([x, 0.0, z]), g)
            if ok and dk.within_limits(th, g) and not guard.check_path("delta", th[None], scenario).ok:
                q_out = th
                break
        if q_out is not None:
            break
    if q_in is None or q_out is None:
        raise RuntimeError(f"no test poses found for scenario {scenario} (in={q_in}, out={q_out})")
    return q_in, q_out


def axis_points_outside(events: list[dict], zones_dir: Path, scenario: str, cell, step_m: float = 0.01) -> list[str]:
    """A second, guard-independent oracle: every point (every step_m) of every link axis of every accepted
    setpoint pose must fall in a cell of the scenario's keep-in zone read straight from zones.npz.

    Weaker than ZoneGuard (radii ignored) but shares none of its code: it catches a guard that lets an
    axis leave the zone. Cells are centred on integer multiples of δ (Eq. 18).
    """
    from aliquot_planner.kinematics import delta as dk

    with np.load(Path(zones_dir) / "zones.npz") as z:
        zone = z[f"guard_delta_{scenario}"]
        lo = np.asarray(z["grid_lo"], dtype=int)
        delta = float(z["delta_m"])
    qs = np.array([r["theta"] for r in events if r.get("event") == "setpoint" and r.get("accepted")], dtype=float)
    if len(qs) == 0:
        return []
    p, ok = dk.fk(qs, cell.delta)
    seg, _ = dk.link_segments(qs, p, cell.delta)                      # (N, L, 2, 3)
    length = float(np.max(np.linalg.norm(seg[..., 1, :] - seg[..., 0, :], axis=-1)))
    t = np.linspace(0.0, 1.0, max(2, int(np.ceil(length / step_m)) + 1))
    pts = seg[..., 0, None, :] + t[:, None] * (seg[..., 1, None, :] - seg[..., 0, None, :])  # (N, L, T, 3)
    idx = np.rint(pts / delta).astype(int) - lo
    inside = np.all((idx >= 0) & (idx < np.asarray(zone.shape)), axis=-1)
    idx_c = np.clip(idx, 0, np.asarray(zone.shape) - 1)
    in_zone = inside & zone[idx_c[..., 0], idx_c[..., 1], idx_c[..., 2]]
    bad = ~np.all(in_zone, axis=(1, 2)) | ~ok
    return [f"setpoint pose {qs[i].tolist()}: a link axis leaves the {scenario} zone" for i in np.flatnonzero(bad)]
