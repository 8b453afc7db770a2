"""`aliquot cell ... --json` against the real nodes over Fast DDS: both drivers (sim backends) and the
sequencer as processes, the CLI as a subprocess, a probe node checking what the CLI reports and does.

status shows both drivers; enable arms them; scenario is adopted by both drivers (and shown); stop stops both
robots mid-motion; disable disarms one; claim holds the drivers' lease (or says plainly that the drivers offer
no single point of control); bad arguments exit 2; start, pause, resume and stop reach the sequencer."""
from __future__ import annotations

import numpy as np
import pytest

from aliquot_msgs_py.testing import Processes
from aliquot_planner.hmi.control import holder_of
from aliquot_planner.hmi.testing import (
    SLOW_MOVE,
    Probe,
    demo_cell_config,
    run_cli,
    start_sequencer,
    start_sim_drivers,
)

pytestmark = pytest.mark.ros
ROBOTS = ("delta", "aubo")


def _show(probe):
    return {r: (s.state, s.fault, s.last_result, s.last_reason) for r, s in probe.status.items()}


def _seq_state(timeout_s=15.0):
    """The sequencer state `aliquot cell status` reports (waits for its 1 Hz diagnostics)."""
    rc, snap, text = run_cli("status", "--wait", "5")
    assert snap is not None, text
    return (snap["sequencer"] or {}).get("state"), snap


def test_the_cli_drives_the_running_cell(tmp_path, zones_dir):
    cell_cfg = demo_cell_config()
    with Processes() as procs:
        start_sim_drivers(procs, tmp_path, zones_dir)
        probe = Probe()
        try:
            logs = lambda: "\n".join(f.read_text()[-2000:] for f in tmp_path.glob("*.log"))  # noqa: E731
            assert probe.until(lambda: all(probe.state(r) == "DISABLED" for r in ROBOTS), 40), logs()
            rc, snap, text = run_cli("status")
            assert rc == 0, text
            assert {r: snap["robots"][r]["state"] for r in ROBOTS} == {"delta": "DISABLED", "aubo": "DISABLED"}
            assert snap["robots"]["aubo"]["joints"]["shoulder_joint"] == pytest.approx(
                probe.status["aubo"].joint_positions_rad[0], abs=1e-6)

            rc, out, text = run_cli("enable")
            assert rc == 0 and out["ok"], text
            assert set(out["targets"]) == set(ROBOTS)
            assert probe.until(lambda: all(probe.status[r].enabled for r in ROBOTS), 10)

            # dosing: the robots work apart (the power-on poses are too close for a delta motion in interaction
            # where the drivers check the other robot's links)
            rc, out, text = run_cli("scenario", "dosing")
            assert rc == 0 and out["ok"], text
            assert probe.until(lambda: all(probe.status[r].scenario == "dosing" for r in ROBOTS), 5)
            rc, out, text = run_cli("scenario")
            assert rc == 0 and out["drivers"] == {"delta": "dosing", "aubo": "dosing"}, text

            # stop (needs no control): both robots mid-motion, sent by the probe, come to rest short of their goals
            ok, why = probe.claim()
            assert ok, why
            q0 = {r: np.array(probe.status[r].joint_positions_rad) for r in ROBOTS}
            for r in ROBOTS:
                probe.move(r, SLOW_MOVE[r], 60.0)  # slow: a loaded machine takes seconds to start the CLI
            assert probe.until(lambda: all(probe.state(r) == "MOVING" for r in ROBOTS), 10), _show(probe)
            rc, out, text = run_cli("stop")
            assert rc == 0 and out["ok"], text
            assert out["targets"]["sequencer"] == {"ok": True, "message": "no sequencer running"}
            assert probe.until(lambda: all(probe.state(r) == "IDLE" and probe.status[r].last_result == "stopped"
                                           for r in ROBOTS), 10), _show(probe)
            for r in ROBOTS:
                moved = np.abs(np.array(probe.status[r].joint_positions_rad) - q0[r]).max()
                assert moved < 0.95 * np.abs(SLOW_MOVE[r]).max(), (r, moved)
            assert probe.release()[0]
            probe.quiet()  # the sequencer will be the one commander on the trajectory topics

            rc, out, text = run_cli("disable", "aubo")
            assert rc == 0 and list(out["targets"]) == ["aubo"], text
            assert probe.until(lambda: probe.state("aubo") == "DISABLED" and probe.state("delta") == "IDLE", 10), \
                _show(probe)
            rc, out, text = run_cli("enable", "aubo")
            assert rc == 0 and out["ok"], text

            if probe.lease.available():  # the drivers' single point of control: claim holds it, then gives it back
                rc, out, text = run_cli("claim", "--hold", "1")
                assert rc == 0 and out["action"] == "release" and out["ok"], text
            else:
                rc, out, text = run_cli("claim")
                assert rc == 1 and not out["ok"] and "no single point of control" in out["message"], text
            rc, _, text = run_cli("enable", "scara")
            assert rc == 2 and "unknown robot" in text
            # the CLI's leases are given back, or on a loaded machine lapse (a release that timed out): a lapse
            # disarms, so wait until no lease is held and arm again where one lapsed, before the sequencer claims
            assert probe.until(lambda: all(holder_of(probe.status[r]) is None for r in ROBOTS), 20), _show(probe)
            if not all(probe.status[r].enabled for r in ROBOTS):
                rc, out, text = run_cli("enable")
                assert rc == 0 and out["ok"], text

            # the sequencer: start, pause, resume, stop
            # (a long photograph timeout: with no camera the run stays RUNNING at the photography point)
            start_sequencer(procs, tmp_path, zones_dir, cell_cfg, "event_timeout_s:=300.0")
            rc, out, text = run_cli("start", "--timeout", "30")
            assert rc == 0 and out["ok"] and "started" in out["message"], text
            assert _seq_state()[0] == "RUNNING", (text, logs())
            rc, out, text = run_cli("pause")
            assert rc == 0 and out["ok"], text
            assert _seq_state()[0] == "PAUSED"
            rc, out, text = run_cli("pause")  # not running any more: refused, with the reason
            assert rc == 1 and not out["ok"] and "not running" in out["message"], text
            rc, out, text = run_cli("resume")
            assert rc == 0 and out["ok"], text
            assert _seq_state()[0] == "RUNNING"
            rc, out, text = run_cli("stop")
            assert rc == 0 and out["ok"] and out["targets"]["sequencer"]["ok"], text
            assert "stop requested" in out["targets"]["sequencer"]["message"]
            state, snap = _seq_state()
            # the run ends on the stop (the drivers are stopped first: the sequencer may see their stop first)
            assert state in ("FAULT", "IDLE") and "stop" in snap["sequencer"]["error"], snap["sequencer"]
            assert probe.until(lambda: all(probe.state(r) != "MOVING" for r in ROBOTS), 10)
            # ... and gives control back with the run: the operator re-arms the robots between runs
            assert probe.until(lambda: all(probe.status[r].extra.get("control", {}).get("holder") in (None, "")
                                           for r in ROBOTS), 15), {r: probe.status[r].extra for r in ROBOTS}
            rc, out, text = run_cli("enable", "--timeout", "30")
            assert rc == 0 and out["ok"], text
        finally:
            probe.close()
