"""Conformance: AUBO's official pyaubo_sdk RpcClient talks to our emulator (so the emulator speaks ARCS).

Skipped only where pyaubo_sdk cannot import (it ships x86_64 wheels for Python <= 3.12). The emulator runs
as its own process: the SDK holds the GIL while it waits, so an in-process server could not answer.
"""
import os
import secrets
import time

import numpy as np
import pytest

from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_aubo_driver.testing import EmulatorProcess

sdk = pytest.importorskip("pyaubo_sdk")


def test_official_sdk_connects_logs_in_reads_and_moves():
    user, password = "lab", secrets.token_hex(6)          # made up per run; the emulator checks the user
    env = {**os.environ, "AUBO_CONF_USER": user}
    with EmulatorProcess("--user-env", "AUBO_CONF_USER", "--require-login", env=env) as emu:
        cl = sdk.RpcClient()
        cl.setRequestTimeout(2000)
        try:
            assert cl.connect("127.0.0.1", emu.port) == 0
            assert cl.login(user, password) == 0
            assert cl.hasLogined()
            names = cl.getRobotNames()
            assert names == ["rob1"]
            robot = cl.getRobotInterface(names[0])
            state = robot.getRobotState()
            q0 = state.getJointPositions()
            assert np.allclose(q0, READY_Q)
            assert state.getRobotModeType() == sdk.RobotModeType.Running
            assert state.getSafetyModeType() == sdk.SafetyModeType.Normal
            mc = robot.getMotionControl()
            target = [x + 0.05 for x in READY_Q]
            assert mc.moveJoint(target, 2.0, 1.0, 0.0, 0.0) == 0
            assert mc.getExecId() != -1
            deadline = time.monotonic() + 5
            while mc.getExecId() != -1 and time.monotonic() < deadline:
                time.sleep(0.02)
            assert state.isSteady()
            assert np.allclose(state.getJointPositions(), target)
            assert robot.getRobotConfig().getJointMaxSpeeds() == [3.89, 3.89, 3.89, 3.11, 3.11, 3.11]
        finally:
            cl.disconnect()
        logins = emu.state()["logins"]
        assert logins and logins[0]["user"] == user and logins[0]["ok"]
        # The SDK sends a hex token derived from the password, never the password itself (the package README, login).
        assert logins[0]["secret_is_hex"] and logins[0]["secret_len"] > 2 * len(password)
        assert logins[0]["version"] == "0.24.0"
        rec = emu.motions()
        assert len(rec) == 1 and np.allclose(rec[0]["q"], target)
        assert (rec[0]["a"], rec[0]["v"], rec[0]["blend_radius"], rec[0]["duration"]) == (2.0, 1.0, 0.0, 0.0)


def test_official_sdk_is_refused_a_wrong_user():
    env = {**os.environ, "AUBO_CONF_USER": "lab"}
    with EmulatorProcess("--user-env", "AUBO_CONF_USER", "--require-login", env=env) as emu:
        cl = sdk.RpcClient()
        cl.setRequestTimeout(1000)
        try:
            assert cl.connect("127.0.0.1", emu.port) == 0
            try:
                cl.login("intruder", secrets.token_hex(6))
            except sdk.AuboException:
                pass
            with pytest.raises(Exception):  # noqa: B017 - the SDK raises its own types once the link is gone
                cl.getRobotInterface("rob1").getRobotState().getJointPositions()
        finally:
            cl.disconnect()
        login = emu.state()["logins"][0]
        assert (login["user"], login["ok"]) == ("intruder", False)
        assert emu.motions() == []


def test_pyaubo_backend_drives_the_emulator(monkeypatch):
    """The optional `pyaubo_sdk` backend: connect, login, power-on/startup, read, move, stop, faults."""
    from aliquot_aubo_driver.backend import CommandNotExecuted
    from aliquot_aubo_driver.pyaubo_backend import PyauboBackend, available

    assert available()
    monkeypatch.setenv("AUBO_PY_USER", "lab")
    monkeypatch.setenv("AUBO_PY_SECRET", secrets.token_hex(4))
    with EmulatorProcess("--start-mode", "PowerOff", "--startup-delay-s", "0.1") as emu:
        b = PyauboBackend("127.0.0.1", emu.port, user_env="AUBO_PY_USER", secret_env="AUBO_PY_SECRET",
                          timeout_s=1.0)
        b.connect()
        try:
            assert b.read_state().robot_mode == "PowerOff"
            b.startup(5.0)
            s = b.read_state()
            assert s.robot_mode == "Running" and s.safety_mode == "Normal" and s.motion_allowed
            assert np.allclose(b.limits().v_max, [3.89, 3.89, 3.89, 3.11, 3.11, 3.11])
            target = s.q + 0.05
            b.move_joint(target, 3.0, 1.0, 0.2)
            deadline = time.monotonic() + 5
            while b.read_state().exec_id != -1 and time.monotonic() < deadline:
                time.sleep(0.02)
            assert np.allclose(b.read_state().q, target)
            emu.inject("protective_stop")
            assert b.read_state().safety_mode == "ProtectiveStop"
            with pytest.raises(CommandNotExecuted):
                b.move_joint(target, 1.0, 1.0, 0.0)
            b.stop(5.0)
            b.unlock_protective_stop()
            assert b.read_state().motion_allowed
        finally:
            b.close()
        assert len(emu.motions()) == 2 and emu.motions()[1]["code"] == 1
