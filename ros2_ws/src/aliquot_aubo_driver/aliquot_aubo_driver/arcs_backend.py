"""`arcs` backend: the AUBO-i5 over our pure-Python ARCS JSON-RPC client (TCP 30004).

Connect = TCP, interface-version check, login (SOF only; user and secret from the environment variables the
config names), then the robot name. Every call's return code goes through backend.check_code; client errors
(timeout, lost link, JSON-RPC error) become BackendError so the driver stops and FAULTs.
"""
from __future__ import annotations

import os
import time
from collections import deque

import numpy as np

from aliquot_aubo_driver.arcs_client import ArcsClient, ArcsError, ConnectionLost
from aliquot_aubo_driver.backend import (
    AuboBackend,
    BackendError,
    ConnectionLostError,
    JointMap,
    Limits,
    RobotSnapshot,
    check_code,
)


def _six_floats(v) -> np.ndarray | None:
    """v as 6 finite floats, or None when it is anything else."""
    if not isinstance(v, list) or len(v) != 6 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return None
    arr = np.asarray(v, dtype=float)
    return arr if np.all(np.isfinite(arr)) else None


class ArcsBackend(AuboBackend):
    """AuboBackend over ArcsClient."""

    name = "arcs"

    def __init__(self, host: str, port: int = 30004, *, framing: str = "sof", timeout_s: float = 0.5,
                 login: bool = True, user_env: str = "AUBO_USER", secret_env: str = "AUBO_PASSWORD",
                 min_interface_version: int = 22000, max_interface_version: int = 999_999,
                 speed_fraction: float = 1.0, joint_map: JointMap | None = None) -> None:
        super().__init__(joint_map)
        self.client = ArcsClient(host, port, framing=framing, timeout_s=timeout_s)
        self.login_enabled = login
        self.user_env, self.secret_env = user_env, secret_env
        self.version_range = (int(min_interface_version), int(max_interface_version))
        self.speed_fraction = float(speed_fraction)
        self.robot = "rob1"
        self._rtt = deque(maxlen=2000)
        self.calls = 0
        self.errors = 0

    # ----------------------------------------------------------------- plumbing
    @property
    def connected(self) -> bool:
        return self.client.connected

    def _call(self, method: str, params=None):
        t0 = time.perf_counter()
        self.calls += 1
        try:
            result = self.client.call(method, params)
        except ConnectionLost as exc:
            self.errors += 1
            raise ConnectionLostError(str(exc), method=method) from exc
        except ArcsError as exc:
            self.errors += 1
            raise BackendError(str(exc), code=exc.code, method=method) from exc
        self._rtt.append(time.perf_counter() - t0)
        return result

    def _call_many(self, calls: list[tuple[str, object]]) -> list:
        """Several calls back to back, one round trip (ArcsClient.call_many), with _call's error mapping."""
        t0 = time.perf_counter()
        self.calls += len(calls)
        try:
            results = self.client.call_many(calls)
        except ConnectionLost as exc:
            self.errors += 1
            raise ConnectionLostError(str(exc), method=exc.method) from exc
        except ArcsError as exc:
            self.errors += 1
            raise BackendError(str(exc), code=exc.code, method=exc.method) from exc
        self._rtt.append(time.perf_counter() - t0)
        return results

    def _rob(self, method: str, params=None):
        return self._call(f"{self.robot}.{method}", params)

    def _six(self, method: str) -> np.ndarray:
        v = self._rob(method)
        arr = _six_floats(v)
        if arr is None:
            raise BackendError(f"{method}: expected 6 finite numbers, got {v!r}", method=method)
        return arr

    # ----------------------------------------------------------------- interface
    def connect(self) -> None:
        try:
            self.client.connect()
            self.client.check_version(*self.version_range)
            if self.login_enabled:
                user = os.environ.get(self.user_env, "")
                secret = os.environ.get(self.secret_env)
                if not user or secret is None:
                    raise BackendError(f"login needs the environment variables {self.user_env} and "
                                       f"{self.secret_env} (credentials are never stored in config or code)")
                self.client.login(user, secret)
            names = self._call("getRobotNames")
            if not isinstance(names, list) or not names or not isinstance(names[0], str):
                raise BackendError(f"getRobotNames returned {names!r}")
            self.robot = names[0]
            check_code("setSpeedFraction", self._rob("MotionControl.setSpeedFraction", [self.speed_fraction]))
        except ArcsError as exc:
            self.client.close()
            raise BackendError(f"connect to {self.client.host}:{self.client.port}: {exc}", code=exc.code) from exc
        except BackendError:
            self.client.close()
            raise

    def close(self) -> None:
        self.client.close()

    def startup(self, timeout_s: float) -> None:
        mode = self._rob("RobotState.getRobotModeType")
        if mode == "Running":
            return
        check_code("poweron", self._rob("RobotManage.poweron"))
        deadline = time.monotonic() + timeout_s
        started = False
        while time.monotonic() < deadline:
            mode = self._rob("RobotState.getRobotModeType")
            if mode == "Running":
                return
            if mode in ("Idle", "PowerOn") and not started:
                check_code("startup", self._rob("RobotManage.startup"))
                started = True
            time.sleep(0.05)
        raise BackendError(f"startup: robot mode still {mode!r} after {timeout_s:.1f} s")

    def read_state(self) -> RobotSnapshot:
        # The six getters go out back to back and are matched by id: one round trip per poll.
        names = ("RobotState.getJointPositions", "RobotState.getRobotModeType", "RobotState.getSafetyModeType",
                 "MotionControl.getExecId", "RobotState.isSteady", "RobotState.isCollisionOccurred")
        q, mode, safety, exec_id, steady, collision = self._call_many([(f"{self.robot}.{n}", None) for n in names])
        arr = _six_floats(q)
        if arr is None:
            raise BackendError(f"getJointPositions: expected 6 finite numbers, got {q!r}")
        q = self.joint_map.to_paper(arr)
        if not isinstance(mode, str) or not isinstance(safety, str):
            raise BackendError(f"modes must be strings, got {mode!r}, {safety!r}")
        if isinstance(exec_id, bool) or not isinstance(exec_id, int):
            raise BackendError(f"getExecId returned {exec_id!r}")
        return RobotSnapshot(q=q, robot_mode=mode, safety_mode=safety, exec_id=exec_id, steady=bool(steady),
                             collision=bool(collision))

    def limits(self) -> Limits:
        qmin, qmax = self.joint_map.limits_to_paper(self._six("RobotConfig.getLimitJointMinPositions"),
                                                    self._six("RobotConfig.getLimitJointMaxPositions"))
        return Limits(qmin, qmax, self._six("RobotConfig.getLimitJointMaxSpeeds"),
                      self._six("RobotConfig.getLimitJointMaxAccelerations"))

    def move_joint(self, q, a: float, v: float, duration: float) -> None:
        qc = [float(x) for x in self.joint_map.to_ctrl(q)]
        # Named params with sorted keys, as pyaubo_sdk sends them; blend 0 keeps the checked straight path.
        check_code("moveJoint", self._rob("MotionControl.moveJoint",
                                          {"a": float(a), "blend_radius": 0.0, "duration": float(duration),
                                           "q": qc, "v": float(v)}))

    def move_joints(self, points) -> None:
        """All the moves back to back in one exchange (call_many), their codes checked in order: a trajectory
        of N points costs one round trip, so the state poll that waits on the core's lock is not held off
        for N (a 40-point motion held the AUBO's joint_states for 0.5 s on a loaded machine, and the delta's
        separation check grows the AUBO by that age)."""
        calls = []
        for q, a, v, duration in points:
            qc = [float(x) for x in self.joint_map.to_ctrl(q)]
            calls.append((f"{self.robot}.MotionControl.moveJoint",
                          {"a": float(a), "blend_radius": 0.0, "duration": float(duration), "q": qc, "v": float(v)}))
        if not calls:
            return
        for code in self._call_many(calls):
            check_code("moveJoint", code)

    def stop(self, acc: float) -> None:
        check_code("stopJoint", self._rob("MotionControl.stopJoint", {"acc": float(acc)}))

    def set_speed_fraction(self, fraction: float) -> None:
        check_code("setSpeedFraction", self._rob("MotionControl.setSpeedFraction", [float(fraction)]))

    def unlock_protective_stop(self) -> None:
        check_code("setUnlockProtectiveStop", self._rob("RobotManage.setUnlockProtectiveStop"))

    @property
    def stats(self) -> dict:
        rtt = np.asarray(self._rtt) if self._rtt else np.zeros(1)
        return {"backend": self.name, "calls": self.calls, "errors": self.errors,
                "rtt_p50_ms": round(float(np.percentile(rtt, 50)) * 1e3, 3),
                "rtt_p99_ms": round(float(np.percentile(rtt, 99)) * 1e3, 3),
                "unmatched_replies": self.client.unmatched_replies,
                "interface_version": self.client.interface_version}
